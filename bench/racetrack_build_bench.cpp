// Build time and memory of the racetrack models (docs/worlds/racetrack.md, "Size").
//
//   racetrack_build_bench [--track default|small|tiny] [--rational] [--max-speed V]
//                         [--backward-laps B]
//
// Builds racetrack_mdp_double (and racetrack_mdp with --rational) of the chosen track and prints
// one "key: value" line per figure: states, pairs, entries, entries merged with a mixed
// collision flag, build wall-clock seconds, and VmHWM (peak resident set, from
// /proc/self/status) after each build. Single thread.
#include <fmt/core.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "bench_support.hpp"
#include "qdecomp/worlds/racetrack.hpp"

namespace {

void report(const char* kind, const qdecomp::RacetrackModelStats& s) {
  fmt::print("{}.states: {}\n", kind, s.states);
  fmt::print("{}.nonterminal_states: {}\n", kind, s.nonterminal_states);
  fmt::print("{}.pairs: {}\n", kind, s.pairs);
  fmt::print("{}.entries: {}\n", kind, s.entries);
  fmt::print("{}.mixed_collision_entries: {}\n", kind, s.mixed_collision_entries);
  fmt::print("{}.build_seconds: {:.3f}\n", kind, s.build_seconds);
  fmt::print("{}.peak_rss_mib: {:.1f}\n", kind, qdecomp::bench::peak_rss_kib() / 1024.0);
}

}  // namespace

int main(int argc, char** argv) {
  qdecomp::RacetrackOptions o;
  bool rational = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return qdecomp::bench::next_value(argc, argv, i); };
    if (a == "--track") {
      o = qdecomp::bench::track_preset(next());
    } else if (a == "--rational") {
      rational = true;
    } else if (a == "--max-speed") {
      o.max_speed = std::stoi(next());
    } else if (a == "--backward-laps") {
      o.max_backward_laps = std::stoi(next());
    } else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  try {
    const qdecomp::RacetrackWorld world(o);
    fmt::print("track_cells: {}\n", world.num_track_cells());
    fmt::print("lap_quanta: {}\n", world.lap_quanta());
    {
      qdecomp::RacetrackModelStats s;
      auto m = qdecomp::racetrack_mdp_double(world, &s);
      report("double", s);
    }
    if (rational) {
      qdecomp::RacetrackModelStats s;
      auto m = qdecomp::racetrack_mdp(world, &s);
      report("rational", s);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  return 0;
}

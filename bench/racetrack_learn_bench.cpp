// Learner speed on the racetrack world (docs/performance.md, "Racetrack learners").
//
//   racetrack_learn_bench [--track default|small|tiny] [--episodes N] [--method M]
//
// Builds the learning simulator (racetrack_learning_simulator: every raw outcome its own entry)
// and runs each learner (or only M) for N training episodes of the paper's protocol (exploration
// linear 0.25 -> 0.0625 over 2500 episodes, alpha linear 0.3 -> 0.01 over 4000, Q = 0, episodes
// truncated at 1000 steps), root seed 2003, run 0, on one thread. Prints one "key: value" line
// per figure: simulator build seconds, then per learner the transitions, seconds and million
// transitions per second, and the peak resident set (VmHWM).
#include <fmt/core.h>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>

#include "bench_support.hpp"
#include "qdecomp/learn/learner.hpp"
#include "qdecomp/learn/racetrack_simulator.hpp"
#include "qdecomp/worlds/racetrack.hpp"

int main(int argc, char** argv) {
  using namespace qdecomp;
  RacetrackOptions o;
  std::int64_t episodes = 1000;
  std::string only;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return qdecomp::bench::next_value(argc, argv, i); };
    if (a == "--track") {
      o = qdecomp::bench::track_preset(next());
    } else if (a == "--episodes") {
      episodes = std::stoll(next());
      if (episodes < 1) {
        std::fprintf(stderr, "--episodes: must be >= 1\n");
        return 2;
      }
    } else if (a == "--method") {
      only = next();
    } else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  try {
    const RacetrackWorld world(o);
    auto t0 = std::chrono::steady_clock::now();
    const learn::Simulator<double> sim = learn::racetrack_learning_simulator(world);
    fmt::print("simulator.build_seconds: {:.3f}\n", qdecomp::bench::seconds_since(t0));
    fmt::print("simulator.peak_rss_mib: {:.1f}\n", qdecomp::bench::peak_rss_kib() / 1024.0);
    for (learn::LearnMethod m : {learn::LearnMethod::local_q, learn::LearnMethod::local_sarsa,
                                 learn::LearnMethod::global_q, learn::LearnMethod::global_sarsa}) {
      if (!only.empty() && only != learn::method_name(m)) continue;
      learn::LearnerOptions<double> lo;
      lo.method = m;
      lo.step_size = learn::StepSize<double>::linear(0.3, 0.01, 4000);
      lo.exploration = learn::Exploration<double>::linear(0.25, 0.0625, 2500);
      lo.max_episode_steps = o.max_episode_steps;
      for (const auto& s : world.start_states()) lo.start_states.push_back(world.encode(s));
      learn::Learner<double> learner(sim, lo, 2003, 0);
      t0 = std::chrono::steady_clock::now();
      learner.run_episodes(episodes);
      const double secs = qdecomp::bench::seconds_since(t0);
      fmt::print("{}.episodes: {}\n", learn::method_name(m), episodes);
      fmt::print("{}.steps: {}\n", learn::method_name(m), learner.steps());
      fmt::print("{}.seconds: {:.3f}\n", learn::method_name(m), secs);
      fmt::print("{}.msteps_per_second: {:.2f}\n", learn::method_name(m),
                 learner.steps() / secs / 1e6);
    }
    fmt::print("peak_rss_mib: {:.1f}\n", qdecomp::bench::peak_rss_kib() / 1024.0);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  return 0;
}

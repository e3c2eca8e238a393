#pragma once
/// \file
/// What the bench drivers share: peak memory, wall-clock seconds, option values and the
/// racetrack presets (bad values: a message on stderr and exit 2, like the CLI).
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

#include "qdecomp/mdp/error.hpp"
#include "qdecomp/worlds/racetrack.hpp"

namespace qdecomp::bench {

/// VmHWM (peak resident set) from /proc/self/status, in KiB; -1 if unavailable.
inline long peak_rss_kib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// The value after option argv[i] (advancing i); exit 2 if there is none.
inline std::string next_value(int argc, char** argv, int& i) {
  if (i + 1 >= argc) {
    std::fprintf(stderr, "%s: missing value\n", argv[i]);
    std::exit(2);
  }
  return argv[++i];
}

/// RacetrackOptions::preset(name) for --track; exit 2 on an unknown name.
inline RacetrackOptions track_preset(const std::string& name) {
  try {
    return RacetrackOptions::preset(name, "--track");
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    std::exit(2);
  }
}

}  // namespace qdecomp::bench

#pragma once
/// \file
/// Upper limits of the counts a learning run takes, chosen so that a run within them can
/// finish (docs/cli.md); the command line and the Python module refuse values beyond them.
#include <cstdint>

namespace qdecomp::learn {

inline constexpr std::int64_t kMaxSteps = 1'000'000'000'000;  ///< transitions per run (1e12)
inline constexpr std::int64_t kMaxSeeds = 1'000'000;          ///< runs of one experiment
inline constexpr std::int64_t kMaxThreads = 1024;
inline constexpr std::int64_t kMaxEpisodes = 100'000'000;  ///< training episodes per run

}  // namespace qdecomp::learn

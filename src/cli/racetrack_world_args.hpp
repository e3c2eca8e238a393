#pragma once
/// \file
/// The racetrack's geometry and world options on the command line, shared by `reproduce
/// racetrack` and `export racetrack` (docs/cli.md): a preset (--track) and overrides.
#include <CLI/CLI.hpp>

#include <optional>
#include <string>
#include <vector>

#include "qdecomp/worlds/racetrack.hpp"

namespace qdecomp::cli {

struct RacetrackWorldArgs {
  std::string track = "default";
  // overrides (unset = the track's value)
  std::optional<int> grid_width, grid_height, max_speed, max_episode_steps, backward_laps;
  std::vector<int> infield;
  std::vector<std::string> noise;
  std::string shaping;
};

/// Registers --track, --grid-width, --grid-height, --infield, --max-speed,
/// --max-episode-steps, --backward-laps, --shaping and --noise on `cmd`.
void add_racetrack_world_options(CLI::App* cmd, RacetrackWorldArgs& a);

/// The world the options describe, validated: InputError naming the option.
RacetrackOptions racetrack_world(const RacetrackWorldArgs& a);

}  // namespace qdecomp::cli

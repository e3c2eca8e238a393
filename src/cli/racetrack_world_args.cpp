#include "qdecomp/cli/racetrack_world_args.hpp"

#include "qdecomp/cli/options.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/rational.hpp"

namespace qdecomp::cli {

using learn::kMaxSteps;

namespace {

Rational exact_option(const std::string& text, const std::string& option) {
  std::string why;
  auto q = parse_rational(text, &why);
  if (!q) throw InputError(option + ": '" + text + "' is not an exact number (" + why + ")");
  return *q;
}

}  // namespace

void add_racetrack_world_options(CLI::App* cmd, RacetrackWorldArgs& a) {
  cmd->add_option("--track", a.track, "default (35 x 40, paper), small (5 x 5) or tiny (3 x 3)")
      ->capture_default_str();
  cmd->add_option("--grid-width", a.grid_width, "override: grid width W")
      ->transform(decimal_integer_of<int>());
  cmd->add_option("--grid-height", a.grid_height, "override: grid height H")
      ->transform(decimal_integer_of<int>());
  cmd->add_option("--infield", a.infield, "override: infield X0,X1,Y0,Y1 (inclusive cells)")
      ->transform(decimal_integer_of<int>())
      ->delimiter(',');
  cmd->add_option("--max-speed", a.max_speed, "override: V_MAX")
      ->transform(decimal_integer_of<int>());
  cmd->add_option("--max-episode-steps", a.max_episode_steps,
                  "override: episode truncation (paper: 1000)")
      ->transform(decimal_integer(0, kMaxSteps));
  cmd->add_option("--backward-laps", a.backward_laps, "override: backward winding cap B")
      ->transform(decimal_integer_of<int>());
  cmd->add_option("--shaping", a.shaping, "override: shaping reward per radian (exact)");
  cmd->add_option("--noise", a.noise,
                  "override: P_INTENDED,P_ROTATE_45,P_ROTATE_90,P_ZERO (exact; P_INTENDED + 2 "
                  "P_ROTATE_45 + 2 P_ROTATE_90 + P_ZERO must be 1; paper 0.9,0.03,0.01,0.02)")
      ->delimiter(',');
}

RacetrackOptions racetrack_world(const RacetrackWorldArgs& a) {
  RacetrackOptions w = RacetrackOptions::preset(a.track, "--track");
  if (a.grid_width) w.grid_width = *a.grid_width;
  if (a.grid_height) w.grid_height = *a.grid_height;
  if (a.max_speed) w.max_speed = *a.max_speed;
  if (a.max_episode_steps) w.max_episode_steps = *a.max_episode_steps;
  if (a.backward_laps) w.max_backward_laps = *a.backward_laps;
  if (!a.infield.empty()) {
    if (a.infield.size() != 4)
      throw InputError("--infield: expected X0,X1,Y0,Y1 (4 integers), got " +
                       std::to_string(a.infield.size()));
    w.infield_x_min = a.infield[0];
    w.infield_x_max = a.infield[1];
    w.infield_y_min = a.infield[2];
    w.infield_y_max = a.infield[3];
  }
  if (!a.shaping.empty()) w.shaping_per_radian = exact_option(a.shaping, "--shaping");
  if (!a.noise.empty()) {
    if (a.noise.size() != 4)
      throw InputError(
          "--noise: expected P_INTENDED,P_ROTATE_45,P_ROTATE_90,P_ZERO (4 exact "
          "numbers), got " +
          std::to_string(a.noise.size()));
    w.p_intended = exact_option(a.noise[0], "--noise");
    w.p_rotate_45 = exact_option(a.noise[1], "--noise");
    w.p_rotate_90 = exact_option(a.noise[2], "--noise");
    w.p_zero = exact_option(a.noise[3], "--noise");
  }
  w.validate();  // InputError "RacetrackOptions.<field>: ..."
  return w;
}

}  // namespace qdecomp::cli

// qdecomp reproduce racetrack: the paper's Section 4 (exact references and Figure 2), alone.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>

#include "cli/commands.hpp"
#include "cli/interrupt.hpp"
#include "cli/learn_common.hpp"
#include "cli/options.hpp"
#include "experiments/gnuplot.hpp"
#include "experiments/racetrack_experiment.hpp"
#include "experiments/report.hpp"
#include "mdp/atomic_file.hpp"
#include "mdp/error.hpp"
#include "mdp/rational.hpp"

namespace qdecomp::cli {

namespace {

struct RacetrackArgs {
  std::string output = "racetrack-report";
  std::string track = "default";
  int seeds = 10;
  std::int64_t episodes = 4000;
  std::int64_t explore_over = -1, alpha_over = -1;  ///< -1: derived from episodes
  std::int64_t test_every = 10, exact_every = 1000;
  int test_episodes = 10;
  int threads = 2;
  std::string root_seed = "2003";
  std::vector<std::string> methods;
  bool quick = false, no_references = false, no_exact = false, force = false;
  // geometry and world overrides (unset = the track's value)
  std::optional<int> grid_width, grid_height, max_speed, max_episode_steps, backward_laps;
  std::vector<int> infield;
  std::vector<std::string> noise;
  std::string shaping;
};

Rational exact_option(const std::string& text, const std::string& option) {
  std::string why;
  auto q = parse_rational(text, &why);
  if (!q) throw InputError(option + ": '" + text + "' is not an exact number (" + why + ")");
  return *q;
}

/// Everything checked before any work: InputError naming the option.
experiments::RacetrackReportOptions make_options(const RacetrackArgs& a) {
  experiments::RacetrackReportOptions o;
  o.world = RacetrackOptions::preset(a.track, "--track");
  if (a.grid_width) o.world.grid_width = *a.grid_width;
  if (a.grid_height) o.world.grid_height = *a.grid_height;
  if (a.max_speed) o.world.max_speed = *a.max_speed;
  if (a.max_episode_steps) o.world.max_episode_steps = *a.max_episode_steps;
  if (a.backward_laps) o.world.max_backward_laps = *a.backward_laps;
  if (!a.infield.empty()) {
    if (a.infield.size() != 4)
      throw InputError("--infield: expected X0,X1,Y0,Y1 (4 integers), got " +
                       std::to_string(a.infield.size()));
    o.world.infield_x_min = a.infield[0];
    o.world.infield_x_max = a.infield[1];
    o.world.infield_y_min = a.infield[2];
    o.world.infield_y_max = a.infield[3];
  }
  if (!a.shaping.empty()) o.world.shaping_per_radian = exact_option(a.shaping, "--shaping");
  if (!a.noise.empty()) {
    if (a.noise.size() != 4)
      throw InputError(
          "--noise: expected P_INTENDED,P_ROTATE_45,P_ROTATE_90,P_ZERO (4 exact "
          "numbers), got " +
          std::to_string(a.noise.size()));
    o.world.p_intended = exact_option(a.noise[0], "--noise");
    o.world.p_rotate_45 = exact_option(a.noise[1], "--noise");
    o.world.p_rotate_90 = exact_option(a.noise[2], "--noise");
    o.world.p_zero = exact_option(a.noise[3], "--noise");
  }
  o.world.validate();  // InputError "RacetrackOptions.<field>: ..."

  auto& p = o.protocol;
  if (a.quick) {
    p.episodes = 300;
    p.seeds = 2;
  }
  // Explicit options win over --quick.
  if (a.episodes != 4000 || !a.quick) p.episodes = a.episodes;
  if (a.seeds != 10 || !a.quick) p.seeds = a.seeds;
  if (p.episodes < 1)
    throw InputError("--episodes: " + std::to_string(p.episodes) + " must be >= 1");
  if (p.seeds < 1) throw InputError("--seeds: " + std::to_string(p.seeds) + " must be >= 1");
  // The paper's schedules scale with the episode count: exploration decays over the first
  // 5/8 (2500 of 4000), the step size over all of them.
  p.explore_over =
      a.explore_over >= 0 ? a.explore_over : std::max<std::int64_t>(1, p.episodes * 5 / 8);
  p.alpha_over = a.alpha_over >= 0 ? a.alpha_over : p.episodes;
  p.test_every = a.test_every;
  p.test_episodes = a.test_episodes;
  p.exact_every = a.exact_every;
  p.threads = a.threads;
  p.root_seed = parse_seed(a.root_seed, "--root-seed");
  if (!a.methods.empty()) {
    p.methods.clear();
    for (const auto& m : a.methods) p.methods.push_back(parse_method(m));
  }
  auto named = [](const std::string& opt, const std::function<void()>& f) {
    try {
      f();
    } catch (const InputError& e) {
      throw InputError(opt + ": " + e.what());
    }
  };
  named("options", [&] { p.validate(); });
  o.references = !a.no_references;
  o.exact_greedy = !a.no_exact;
  o.force = a.force;
  return o;
}

}  // namespace

void add_reproduce_racetrack_command(CLI::App* reproduce, Runner& run) {
  auto a = std::make_shared<RacetrackArgs>();
  auto* cmd = reproduce->add_subcommand(
      "racetrack",
      "The racetrack (paper Section 4): exact references (pi*, Q*_j, Q~_j, pi~, truncated "
      "values) and Figure 2 (four learners, the paper's protocol) into a folder; resumable "
      "(finished runs are kept in DIR/runs/)");
  cmd->add_option("--output", a->output, "output directory (created; files replaced atomically)")
      ->capture_default_str();
  cmd->add_option("--seeds", a->seeds, "seeds per learner (runs 0..K-1 of the root seed)")
      ->transform(decimal_integer(1, kMaxSeeds))
      ->capture_default_str();
  cmd->add_option("--episodes", a->episodes, "training episodes per run")
      ->transform(decimal_integer(1, kMaxEpisodes))
      ->capture_default_str();
  cmd->add_option("--threads", a->threads, "runs in parallel; the output does not depend on it")
      ->transform(decimal_integer(1, kMaxThreads))
      ->capture_default_str();
  cmd->add_option("--root-seed", a->root_seed, "root seed, 0 .. 2^64-1")->capture_default_str();
  cmd->add_option("--methods", a->methods,
                  "learners (comma-separated; default local-q,local-sarsa,global-q,global-sarsa)")
      ->delimiter(',');
  cmd->add_flag("--quick", a->quick, "300 episodes, 2 seeds (explicit options win)");
  cmd->add_option("--explore-over", a->explore_over,
                  "episodes over which exploration decays 0.25 -> 0.0625 (default 5/8 of "
                  "--episodes: the paper's 2500 of 4000)")
      ->transform(decimal_integer(1, kMaxEpisodes));
  cmd->add_option("--alpha-over", a->alpha_over,
                  "episodes over which the step size decays 0.3 -> 0.01 (default --episodes)")
      ->transform(decimal_integer(1, kMaxEpisodes));
  cmd->add_option("--test-every", a->test_every, "training episodes between test blocks")
      ->transform(decimal_integer(1, kMaxEpisodes))
      ->capture_default_str();
  cmd->add_option("--test-episodes", a->test_episodes, "greedy test episodes per block")
      ->transform(decimal_integer_of<int>())
      ->capture_default_str();
  cmd->add_option("--exact-every", a->exact_every,
                  "exact evaluation of the greedy policy every N training episodes (a multiple "
                  "of --test-every; 0 = only at the end)")
      ->transform(decimal_integer(1, kMaxEpisodes))
      ->capture_default_str();
  cmd->add_option("--track", a->track, "default (35 x 40, paper), small (5 x 5) or tiny (3 x 3)")
      ->capture_default_str();
  cmd->add_option("--grid-width", a->grid_width, "override: grid width W")
      ->transform(decimal_integer_of<int>());
  cmd->add_option("--grid-height", a->grid_height, "override: grid height H")
      ->transform(decimal_integer_of<int>());
  cmd->add_option("--infield", a->infield, "override: infield X0,X1,Y0,Y1 (inclusive cells)")
      ->transform(decimal_integer_of<int>())
      ->delimiter(',');
  cmd->add_option("--max-speed", a->max_speed, "override: V_MAX")
      ->transform(decimal_integer_of<int>());
  cmd->add_option("--max-episode-steps", a->max_episode_steps,
                  "override: episode truncation (paper: 1000)")
      ->transform(decimal_integer(0, kMaxSteps));
  cmd->add_option("--backward-laps", a->backward_laps, "override: backward winding cap B")
      ->transform(decimal_integer_of<int>());
  cmd->add_option("--shaping", a->shaping, "override: shaping reward per radian (exact)");
  cmd->add_option("--noise", a->noise,
                  "override: P_INTENDED,P_ROTATE_45,P_ROTATE_90,P_ZERO (exact; P_INTENDED + 2 "
                  "P_ROTATE_45 + 2 P_ROTATE_90 + P_ZERO must be 1; paper 0.9,0.03,0.01,0.02)")
      ->delimiter(',');
  cmd->add_flag("--no-references", a->no_references, "skip the exact references");
  cmd->add_flag("--force", a->force,
                "recompute runs whose files were written with other settings or altered "
                "(otherwise refused)");
  cmd->add_flag("--no-exact", a->no_exact,
                "skip the exact evaluations of the learners' greedy policies");
  cmd->callback([&run, a] {
    run = [a] {
      experiments::RacetrackReportOptions o = make_options(*a);  // exit 2 before any work
      try {
        experiments::find_gnuplot();
      } catch (const experiments::ToolError& e) {
        std::cerr << "qdecomp: error: " << e.what() << "\n";
        return 3;
      }
      std::string command = "build/qdecomp reproduce racetrack --output " + a->output;
      if (a->track != "default") command += " --track " + a->track;
      command += " --seeds " + std::to_string(o.protocol.seeds) + " --episodes " +
                 std::to_string(o.protocol.episodes);
      o.command = command;
      o.prefix = "";
      o.progress = [](const std::string& m) { std::cerr << "qdecomp: " << m << std::endl; };
      catch_interrupts();
      o.interrupted = [] { return interrupt_requested(); };
      create_output_directory("--output", a->output);
      experiments::ReportContext ctx(a->output, false, experiments::default_source_dir());
      ctx.output_arg = a->output;
      bool interrupted = false;
      const experiments::ReportSection s = experiments::racetrack_section(ctx, o, &interrupted);
      release_interrupts();
      if (interrupted) {
        std::cerr << "qdecomp: interrupted; finished runs are kept in " << a->output
                  << "/runs/: rerun the same command to resume\n";
        return 130;
      }
      ctx.write("racetrack.md", "# " + s.title + "\n\n" + s.markdown);
      std::cout << "qdecomp reproduce racetrack: wrote " << ctx.files().size() << " files to "
                << a->output << "/; see " << a->output << "/racetrack.md\n";
      if (!s.internal_errors.empty()) {
        for (const auto& e : s.internal_errors)
          std::cerr << "qdecomp: internal error: " << e << "\n";
        return 3;
      }
      return s.converged ? 0 : 1;
    };
  });
}

}  // namespace qdecomp::cli

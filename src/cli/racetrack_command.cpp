// qdecomp reproduce racetrack: the paper's Section 4 (exact references and Figure 2), alone.
#include <atomic>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/cli/interrupt.hpp"
#include "qdecomp/cli/learn_common.hpp"
#include "qdecomp/cli/options.hpp"
#include "qdecomp/cli/racetrack_world_args.hpp"
#include "qdecomp/experiments/gnuplot.hpp"
#include "qdecomp/experiments/racetrack_experiment.hpp"
#include "qdecomp/experiments/report.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/solvers/parallel.hpp"

namespace qdecomp::cli {

using learn::kMaxEpisodes;
using learn::kMaxSeeds;
using learn::kMaxThreads;
using learn::parse_method;
using learn::parse_seed;

namespace {

struct RacetrackArgs {
  std::string output = "racetrack-report";
  RacetrackWorldArgs world;
  int seeds = 10;
  std::int64_t episodes = 4000;
  std::int64_t explore_over = -1, alpha_over = -1;  ///< -1: derived from episodes
  std::int64_t test_every = 10, exact_every = 1000;
  int test_episodes = 10;
  int threads = 2;
  std::string root_seed = "2003";
  std::vector<std::string> methods;
  bool quick = false, no_references = false, no_exact = false, force = false;
  std::string shard;  ///< "I/N": only shard I of N of the runs (merge_command.cpp)
};

/// Everything checked before any work: InputError naming the option.
experiments::RacetrackReportOptions make_options(const RacetrackArgs& a) {
  experiments::RacetrackReportOptions o;
  o.world = racetrack_world(a.world);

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
  set_solver_threads(a.threads);  // the references' sweeps too (the output does not change)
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
      ->transform(decimal_integer(0, kMaxEpisodes))
      ->capture_default_str();
  add_racetrack_world_options(cmd, a->world);
  cmd->add_flag("--no-references", a->no_references, "skip the exact references");
  cmd->add_flag("--force", a->force,
                "recompute runs whose files were written with other settings or altered "
                "(otherwise refused)");
  cmd->add_flag("--no-exact", a->no_exact,
                "skip the exact evaluations of the learners' greedy policies");
  cmd->add_option("--shard", a->shard,
                  "I/N: compute only shard I of N of the runs (run k, in (method, seed) order, "
                  "belongs to shard k mod N + 1) into --output, with a shard.txt; then 'qdecomp "
                  "merge OUT DIR...' finishes the run")
      ->check(shard_spec());
  cmd->callback([&run, a] {
    run = [a] {
      experiments::RacetrackReportOptions o = make_options(*a);  // exit 2 before any work
      if (!a->shard.empty()) {
        const auto [shard, shards] = parse_shard(a->shard);
        o.prefix = "";
        o.progress = [](const std::string& m) { std::cerr << "qdecomp: " << m << std::endl; };
        catch_interrupts();
        o.interrupted = [] { return interrupt_requested(); };
        create_output_directory("--output", a->output);
        const auto r = experiments::racetrack_shard(o, a->output, shard, shards);
        release_interrupts();
        return finish_shard("reproduce racetrack", a->output, shard, shards, r.runs.size(),
                            r.computed, r.resumed, r.interrupted);
      }
      try {
        experiments::find_gnuplot();
      } catch (const experiments::ToolError& e) {
        std::cerr << "qdecomp: error: " << e.what() << "\n";
        return 3;
      }
      std::string command = "build/qdecomp reproduce racetrack --output " + a->output;
      if (a->world.track != "default") command += " --track " + a->world.track;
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
      return finish_section("reproduce racetrack", "racetrack.md", ctx, s, interrupted);
    };
  });
}

}  // namespace qdecomp::cli

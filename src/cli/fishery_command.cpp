// `qdecomp fishery reference`: the fishery's exact references on one model
// (src/experiments/fishery_reference.hpp; docs/worlds/fishery.md).
#include <iostream>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/cli/interrupt.hpp"
#include "qdecomp/cli/options.hpp"
#include "qdecomp/cli/output.hpp"
#include "qdecomp/experiments/fishery_experiment.hpp"
#include "qdecomp/experiments/fishery_reference.hpp"
#include "qdecomp/experiments/gnuplot.hpp"
#include "qdecomp/experiments/report.hpp"
#include "qdecomp/learn/fishery_learner.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/solvers/parallel.hpp"

namespace qdecomp::cli {

using learn::kMaxThreads;
using learn::LearnMethod;
using learn::method_name;
using learn::parse_method;

namespace {

struct FisheryArgs {
  std::string world = "small";
  // Overrides of the world's parameters: only those given are applied.
  std::optional<int> boats, max_seasons;
  std::optional<std::int64_t> initial_stock, end_below;
  std::optional<double> growth_rate, carrying_capacity, efficiency, effort_cost, gamma;
  std::string growth;
  FisheryModelOptions model;
  std::string actions = "automatic";
  std::string csv;
  std::string output = "-";
};

FisheryOptions world_options(const FisheryArgs& a) {
  FisheryOptions o;
  if (a.world == "small")
    o = small_fishery_options();
  else if (a.world != "paper")
    throw InputError("--world: '" + a.world + "' (must be small or paper)");
  o.boats = a.boats.value_or(o.boats);
  o.initial_stock = a.initial_stock.value_or(o.initial_stock);
  o.growth_rate = a.growth_rate.value_or(o.growth_rate);
  o.carrying_capacity = a.carrying_capacity.value_or(o.carrying_capacity);
  o.efficiency = a.efficiency.value_or(o.efficiency);
  o.effort_cost = a.effort_cost.value_or(o.effort_cost);
  o.gamma = a.gamma.value_or(o.gamma);
  o.end_below = a.end_below.value_or(o.end_below);
  o.max_seasons = a.max_seasons.value_or(o.max_seasons);
  if (a.growth == "pre-harvest")
    o.growth = FisheryGrowth::pre_harvest;
  else if (!a.growth.empty() && a.growth != "escapement")
    throw InputError("--growth: '" + a.growth + "' (must be escapement or pre-harvest)");
  o.validate();
  return o;
}

/// The world overrides given, as command-line flags (for the "Regenerate:" line).
std::string world_flags(const FisheryArgs& a) {
  std::string out = " --world " + a.world;
  auto put = [&](const char* flag, const auto& v) {
    if (v) out += fmt::format(" --{} {}", flag, *v);
  };
  put("boats", a.boats);
  put("initial-stock", a.initial_stock);
  put("growth-rate", a.growth_rate);
  put("carrying-capacity", a.carrying_capacity);
  put("efficiency", a.efficiency);
  put("effort-cost", a.effort_cost);
  put("gamma", a.gamma);
  put("end-below", a.end_below);
  put("max-seasons", a.max_seasons);
  if (!a.growth.empty()) out += " --growth " + a.growth;
  return out;
}

/// The world options shared by the fishery subcommands.
void add_world_options(CLI::App* cmd, const std::shared_ptr<FisheryArgs>& a) {
  cmd->add_option("--world", a->world, "small (n = 2, f(0) = 1500, exact on every stock) or paper")
      ->capture_default_str();
  cmd->add_option("--boats", a->boats, "override: n")->transform(decimal_integer(1, 1000));
  cmd->add_option("--initial-stock", a->initial_stock, "override: f(0)")
      ->transform(decimal_integer(0, kFisheryMaxStock));
  cmd->add_option("--growth-rate", a->growth_rate, "override: R");
  cmd->add_option("--carrying-capacity", a->carrying_capacity, "override: f_max");
  cmd->add_option("--efficiency", a->efficiency, "override: eta");
  cmd->add_option("--effort-cost", a->effort_cost, "override: zeta");
  cmd->add_option("--gamma", a->gamma, "override: gamma");
  cmd->add_option("--end-below", a->end_below, "override: the episode ends below this stock")
      ->transform(decimal_integer(1, kFisheryMaxStock));
  cmd->add_option("--max-seasons", a->max_seasons, "override: seasons per episode")
      ->transform(decimal_integer(1, 1'000'000));
  cmd->add_option("--growth", a->growth, "escapement (default) or pre-harvest");
}

}  // namespace

void add_fishery_command(CLI::App& app, Runner& run) {
  auto* fishery = app.add_subcommand("fishery", "the fishery world of the paper (Section 5)");
  fishery->require_subcommand(1);
  auto* cmd = fishery->add_subcommand(
      "reference",
      "exact references on a stock grid: V*, pi*, Q*_j, the selfish Q~_j, pi~ and its value");
  auto a = std::make_shared<FisheryArgs>();
  add_world_options(cmd, a);
  cmd->add_option("--effort-levels", a->model.effort_levels, "effort levels per boat, 0..1")
      ->transform(decimal_integer(2, 1001))
      ->capture_default_str();
  a->model.stock_step = -1;  // the world's default, see run
  cmd->add_option("--stock-step", a->model.stock_step,
                  "stock grid spacing; 0 = every integer (default for small), 1000 for paper")
      ->transform(decimal_integer(0, kFisheryMaxStock));
  cmd->add_option("--actions", a->actions, "automatic, joint or symmetric-and-single")
      ->capture_default_str();
  cmd->add_option("--threads", a->model.threads, "model-building threads (0 = all cores)")
      ->transform(decimal_integer(0, kMaxThreads));
  cmd->add_option("--csv", a->csv, "write the policy and values per stock to this file");
  cmd->add_option("-o,--output", a->output, "the summary (Markdown); - = stdout")
      ->capture_default_str();
  cmd->callback([&run, a] {
    run = [a] {
      const FisheryOptions world = world_options(*a);
      FisheryModelOptions model = a->model;
      if (model.stock_step < 0) model.stock_step = a->world == "paper" ? 1000 : 0;
      if (a->actions == "joint")
        model.actions = FisheryActionSet::joint;
      else if (a->actions == "symmetric-and-single")
        model.actions = FisheryActionSet::symmetric_and_single;
      else if (a->actions != "automatic")
        throw InputError("--actions: '" + a->actions +
                         "' (must be automatic, joint or symmetric-and-single)");
      model.validate(world);  // exit 2 before any work
      // the references' independent solves side by side on the model's threads, and the
      // evaluations after them too (the values do not depend on it)
      set_solver_threads(model.thread_count());
      const experiments::FisheryReference r = experiments::fishery_reference(
          world, model, experiments::fishery_reference_request(world, model.thread_count()));
      std::string text = "# Fishery references (" + a->world +
                         " world, n = " + std::to_string(world.boats) + ")\n\n" +
                         r.summary_markdown();
      emit(a->output, text);
      if (!a->csv.empty()) emit(a->csv, r.policy_csv());
      // wall-clock times on stderr, so that the outputs are the same on every run
      std::cerr << fmt::format(
          "qdecomp fishery reference: model built in {:.3f} s, solved in {:.3f} s\n",
          r.model.build_seconds, r.solve_seconds);
      const bool ok = r.optimal.total.certificate.status == SolveStatus::converged &&
                      r.selfish.policy_values.certificate.status != SolveStatus::improper_policy;
      return ok ? 0 : 1;
    };
  });
  auto* learn_cmd = fishery->add_subcommand(
      "learn", "one run of a fishery learner under the paper's protocol (Figure 3)");
  auto la = std::make_shared<FisheryArgs>();
  struct LearnArgs {
    std::string method = "local-sarsa";
    int seed = 0;
    learn::FisheryProtocol protocol;
    learn::FisheryLearnerOptions learner;
  };
  auto l = std::make_shared<LearnArgs>();
  add_world_options(learn_cmd, la);
  learn_cmd->add_option("--method", l->method, "local-q, local-sarsa, global-q or global-sarsa")
      ->capture_default_str();
  learn_cmd->add_option("--seed", l->seed, "run seed")
      ->transform(decimal_integer(0, 1'000'000'000));
  learn_cmd->add_option("--root-seed", l->protocol.root_seed, "root of every stream")
      ->capture_default_str();
  learn_cmd->add_option("--episodes", l->protocol.episodes, "training episodes")
      ->transform(decimal_integer(1, 100'000'000))
      ->capture_default_str();
  learn_cmd->add_option("--test-every", l->protocol.test_every, "training episodes per test block")
      ->transform(decimal_integer(1, 100'000'000))
      ->capture_default_str();
  learn_cmd->add_option("--test-episodes", l->protocol.test_episodes, "greedy episodes per block")
      ->transform(decimal_integer(1, 1'000'000))
      ->capture_default_str();
  learn_cmd
      ->add_option("--effort-levels", l->learner.effort_levels,
                   "0 = continuous efforts (NLopt), L = the grid {0, 1/(L-1), .., 1}")
      ->transform(decimal_integer(0, 1001))
      ->capture_default_str();
  learn_cmd
      ->add_option("--check-every", l->learner.check_every,
                   "compare every k-th greedy decision with the exact grid maximiser")
      ->transform(decimal_integer(0, 1'000'000'000))
      ->capture_default_str();
  learn_cmd->add_flag("--shared", l->learner.shared, "one RBF for all boats (decomposed)");
  learn_cmd->add_option("-o,--output", la->output, "the run as text; - = stdout")
      ->capture_default_str();
  learn_cmd->callback([&run, la, l] {
    run = [la, l] {
      const FisheryOptions world = world_options(*la);
      const LearnMethod method = parse_method(l->method);
      l->protocol.validate();
      l->learner.validate(world);
      // learned values at f(0) for every boat at one effort level (the grid's levels, or
      // 0, 0.25, .., 1 on the continuum)
      std::vector<learn::FisheryProbe> probes;
      const int L = l->learner.effort_levels > 0 ? l->learner.effort_levels : 5;
      for (int k = 0; k < L; ++k)
        probes.push_back({static_cast<double>(world.initial_stock),
                          std::vector<double>(static_cast<std::size_t>(world.boats),
                                              static_cast<double>(k) / (L - 1))});
      const auto r =
          learn::run_fishery_learner(world, l->learner, l->protocol, method, l->seed, {}, probes);
      // the wall-clock time on stderr, so that the run's text is the same on every run
      std::cerr << fmt::format("qdecomp fishery learn: {} seed {} in {:.2f} s\n",
                               method_name(method), l->seed, r->seconds);
      std::string text =
          fmt::format("# {} seed {}: {} training + {} test seasons\n", method_name(method), l->seed,
                      r->train_seasons, r->test_seasons);
      text += fmt::format("# greedy decisions {}, {:.1f} objective evaluations each\n",
                          r->checks.decisions,
                          static_cast<double>(r->checks.evaluations) /
                              static_cast<double>(std::max<std::int64_t>(1, r->checks.decisions)));
      if (r->checks.checks > 0)
        text += fmt::format("# arbitration checks {} misses {} max shortfall {:.6g}\n",
                            r->checks.checks, r->checks.misses, r->checks.max_shortfall);
      text += "episode,train_seasons,value,value_sd,seasons,final_stock\n";
      for (const auto& c : r->checkpoints)
        text += fmt::format("{},{},{:.6g},{:.6g},{:.4g},{:.6g}\n", c.episode, c.train_seasons,
                            c.value, c.value_sd, c.seasons, c.final_stock);
      for (std::size_t p = 0; p < probes.size(); ++p) {
        text += fmt::format("# learned Q at f(0) = {}, every boat at {:.4g}:", world.initial_stock,
                            probes[p].efforts[0]);
        for (double v : r->probe_values[p]) text += fmt::format(" {:.6g}", v);
        text += "\n";
      }
      text += "# trajectory (stock, total effort):";
      for (std::size_t t = 0; t < r->trajectory_stock.size(); ++t)
        text += fmt::format(" {:.0f}/{:.3f}", r->trajectory_stock[t],
                            t < r->trajectory_effort.size() ? r->trajectory_effort[t] : 0.0);
      text += "\n";
      emit(la->output, text);
      return 0;
    };
  });
}

void add_reproduce_fishery_command(CLI::App* reproduce, Runner& run) {
  auto* cmd = reproduce->add_subcommand(
      "fishery",
      "The fishery (paper Section 5): exact references, Monte-Carlo checks, Figures 3 and 4 "
      "(four learners, the paper's protocol) and the verdicts into a folder; resumable");
  auto a = std::make_shared<FisheryArgs>();
  struct Args {
    std::string output = "fishery-report";
    experiments::FisheryReportOptions report;
    std::vector<std::string> methods;
    bool quick = false;
    std::string shard;  ///< "I/N" (merge_command.cpp)
  };
  auto r = std::make_shared<Args>();
  r->report.reference.effort_levels = 9;  // refinement study: small world ~0.04% from the limit
  add_world_options(cmd, a);
  auto& e = r->report.experiment;
  cmd->add_option("--output", r->output, "output directory (created; files replaced atomically)")
      ->capture_default_str();
  cmd->add_option("--seeds", e.seeds, "seeds per learner (runs 0..K-1 of the root seed)")
      ->transform(decimal_integer(1, 100000))
      ->capture_default_str();
  cmd->add_option("--episodes", e.protocol.episodes, "training episodes per run")
      ->transform(decimal_integer(1, 100'000'000))
      ->capture_default_str();
  cmd->add_option("--test-every", e.protocol.test_every, "training episodes between test blocks")
      ->transform(decimal_integer(1, 100'000'000))
      ->capture_default_str();
  cmd->add_option("--test-episodes", e.protocol.test_episodes, "greedy test episodes per block")
      ->transform(decimal_integer(1, 1'000'000))
      ->capture_default_str();
  cmd->add_option("--threads", e.threads, "runs in parallel; the output does not depend on it")
      ->transform(decimal_integer(1, kMaxThreads))
      ->capture_default_str();
  cmd->add_option("--root-seed", e.protocol.root_seed, "root seed, 0 .. 2^64-1")
      ->capture_default_str();
  cmd->add_option("--methods", r->methods,
                  "learners (comma-separated; default local-q,local-sarsa,global-q,global-sarsa)")
      ->delimiter(',');
  cmd->add_option("--effort-levels", e.learner.effort_levels,
                  "learners' efforts: 0 = continuous (NLopt, the paper), L = the L-level grid")
      ->transform(decimal_integer(0, 1001))
      ->capture_default_str();
  cmd->add_option("--check-every", e.learner.check_every,
                  "compare every k-th greedy decision of the decomposed learners with the exact "
                  "grid maximiser (0 = never)")
      ->transform(decimal_integer(0, 1'000'000'000))
      ->capture_default_str();
  cmd->add_flag("--shared", e.learner.shared, "one RBF for all boats");
  cmd->add_option("--reference-levels", r->report.reference.effort_levels,
                  "effort levels of the reference model")
      ->transform(decimal_integer(2, 1001))
      ->capture_default_str();
  r->report.reference.stock_step = -1;
  cmd->add_option("--stock-step", r->report.reference.stock_step,
                  "reference stock grid spacing; 0 = every integer (default for small), 2000 for "
                  "paper")
      ->transform(decimal_integer(0, kFisheryMaxStock));
  cmd->add_option("--shard", r->shard,
                  "I/N: compute only shard I of N of the runs (run k, in (method, seed) order, "
                  "belongs to shard k mod N + 1) into --output, with a shard.txt; then 'qdecomp "
                  "merge OUT DIR...' finishes the run")
      ->check(shard_spec());
  cmd->add_option("--monte-carlo", r->report.monte_carlo_episodes,
                  "episodes per reference policy in the Monte-Carlo check")
      ->transform(decimal_integer(2, 100'000'000))
      ->capture_default_str();
  cmd->add_flag("--force", e.force,
                "recompute runs whose files were written with other settings or altered");
  cmd->add_flag("--exact-greedy", e.exact_greedy,
                "value each run's final greedy policy exactly on the reference model's stock grid "
                "(minutes per run on the small world; figure3_exact_greedy.csv)");
  cmd->callback([&run, a, r] {
    run = [a, r] {
      experiments::FisheryReportOptions o = r->report;
      o.experiment.world = world_options(*a);
      if (!r->methods.empty()) {
        o.experiment.methods.clear();
        for (const auto& m : r->methods) o.experiment.methods.push_back(parse_method(m));
      }
      if (o.reference.stock_step < 0) o.reference.stock_step = a->world == "paper" ? 2000 : 0;
      o.experiment.greedy_model = o.reference;
      o.experiment.validate();
      o.reference.validate(o.experiment.world);  // exit 2 before any work
      try {
        experiments::find_gnuplot();
      } catch (const experiments::ToolError& err) {
        std::cerr << "qdecomp: error: " << err.what() << "\n";
        return 3;
      }
      // every setting that enters the run files' fingerprints, when it is not the default
      {
        const experiments::FisheryReportOptions d;
        const auto& e = o.experiment;
        std::string c = "build/qdecomp reproduce fishery" + world_flags(*a) + " --output " +
                        r->output + " --seeds " + std::to_string(e.seeds) + " --episodes " +
                        std::to_string(e.protocol.episodes);
        auto put = [&](const char* flag, auto v, auto dv) {
          if (v != dv) c += fmt::format(" --{} {}", flag, v);
        };
        put("test-every", e.protocol.test_every, d.experiment.protocol.test_every);
        put("test-episodes", e.protocol.test_episodes, d.experiment.protocol.test_episodes);
        put("root-seed", e.protocol.root_seed, d.experiment.protocol.root_seed);
        put("effort-levels", e.learner.effort_levels, d.experiment.learner.effort_levels);
        put("check-every", e.learner.check_every, d.experiment.learner.check_every);
        put("reference-levels", o.reference.effort_levels, 9);
        put("monte-carlo", o.monte_carlo_episodes, d.monte_carlo_episodes);
        if (!r->methods.empty()) {
          c += " --methods ";
          for (std::size_t i = 0; i < r->methods.size(); ++i) c += (i ? "," : "") + r->methods[i];
        }
        if (e.learner.shared) c += " --shared";
        if (e.exact_greedy) c += " --exact-greedy";
        if (r->report.reference.stock_step >= 0)
          c += " --stock-step " + std::to_string(o.reference.stock_step);
        o.command = c;
      }
      o.prefix = "";
      o.experiment.progress = [](const std::string& m) {
        std::cerr << "qdecomp: " << m << std::endl;
      };
      catch_interrupts();
      o.experiment.interrupted = [] { return interrupt_requested(); };
      create_output_directory("--output", r->output);
      // the reference's independent solves side by side too (all_references; the output does
      // not change)
      set_solver_threads(o.experiment.threads);
      if (!r->shard.empty()) {
        const auto [shard, shards] = parse_shard(r->shard);
        const auto runs = experiments::fishery_shard(o, r->output, shard, shards);
        release_interrupts();
        return finish_shard("reproduce fishery", r->output, shard, shards, runs.runs.size(),
                            runs.computed, runs.resumed, runs.interrupted);
      }
      experiments::ReportContext ctx(r->output, false, experiments::default_source_dir());
      ctx.output_arg = r->output;
      bool interrupted = false;
      const experiments::ReportSection s = experiments::fishery_section(ctx, o, &interrupted);
      release_interrupts();
      return finish_section("reproduce fishery", "fishery.md", ctx, s, interrupted);
    };
  });
}

}  // namespace qdecomp::cli

// The racetrack section of the report: exact references and Figure 2 (docs/report.md).
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <sstream>

#include "qdecomp/experiments/format.hpp"
#include "qdecomp/experiments/racetrack_experiment.hpp"
#include "qdecomp/experiments/report.hpp"

namespace qdecomp::experiments {

using learn::racetrack_learning_simulator;
using learn::Simulator;

namespace {

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string references_csv(const RacetrackReferences& r) {
  std::string out = "policy,quantity,value,bound\n";
  auto put = [&](const RacetrackPolicyValue& v) {
    auto row = [&](const char* q, double x, double b) {
      out += csv_row({v.name, q, fmt::format("{:.17g}", x), format_bound(b)});
    };
    row("truncated_unshaped_return", v.unshaped, v.unshaped_bound);
    row("truncated_shaped_return", v.shaped, v.shaped_bound);
    row("truncated_steps", v.steps, v.steps_bound);
    row("truncated_collisions", v.collisions, v.collisions_bound);
    row("truncated_lap_probability", v.lap_probability, v.lap_probability_bound);
    if (v.has_lap_values) {
      row("steps_per_lap", v.lap_steps, v.lap_steps_bound);
      row("collisions_per_lap", v.lap_collisions, v.lap_collisions_bound);
      row("unshaped_return_per_lap", v.lap_unshaped, v.lap_unshaped_bound);
    }
  };
  put(r.optimal_value);
  put(r.selfish_value);
  out += csv_row({"pi*", "v_star_start_mean", fmt::format("{:.17g}", r.v_star_start),
                  format_bound(r.v_star_start_bound)});
  out += csv_row({"pi~", "selfish_sum_start_mean", fmt::format("{:.17g}", r.selfish_sum_start),
                  format_bound(r.selfish_sum_start_bound)});
  return out;
}

}  // namespace

Figure2Result racetrack_shard(const RacetrackReportOptions& options,
                              const std::filesystem::path& dir, int shard, int shards) {
  const RacetrackWorld world(options.world);  // validates
  options.protocol.validate();
  Figure2Options fo;
  fo.protocol = options.protocol;
  fo.run_dir = dir / (options.prefix + options.runs_dir);
  fo.progress = options.progress;
  fo.interrupted = options.interrupted;
  fo.force = options.force;
  fo.shard = shard;
  fo.shards = shards;
  prepare_run_files(world, fo);
  std::optional<DecomposedMdp<double>> model;
  if (options.exact_greedy) model = racetrack_mdp_double(world);
  const Simulator<double> learning = racetrack_learning_simulator(world);
  return reproduce_figure2(world, learning, model ? &*model : nullptr, fo);
}

ReportSection racetrack_section(ReportContext& ctx, const RacetrackReportOptions& options,
                                bool* interrupted) {
  const auto t0 = std::chrono::steady_clock::now();
  ReportSection sec;
  sec.title = "The racetrack (paper Section 4, Figure 2)";
  const RacetrackWorld world(options.world);  // validates
  options.protocol.validate();
  auto say = [&](const std::string& m) {
    if (options.progress) options.progress(m);
  };
  const std::string& pre = options.prefix;
  std::ostringstream md;

  Figure2Options fo;
  fo.protocol = options.protocol;
  fo.run_dir = ctx.dir() / (pre + options.runs_dir);
  fo.progress = options.progress;
  fo.interrupted = options.interrupted;
  fo.force = options.force;
  prepare_run_files(world, fo);  // refuses stale or altered run files before any work
  say("racetrack: building the exact model (" + std::to_string(world.num_states()) + " states)");
  RacetrackModelStats stats;
  const DecomposedMdp<double> model = racetrack_mdp_double(world, &stats);
  md << "Track: " << world.options().grid_width << " x " << world.options().grid_height
     << " grid, infield x " << world.options().infield_x_min << ".."
     << world.options().infield_x_max << ", y " << world.options().infield_y_min << ".."
     << world.options().infield_y_max << ", V_MAX " << world.options().max_speed << ", episodes "
     << "truncated at " << world.options().max_episode_steps
     << " steps (every choice: docs/worlds/racetrack.md). Exact model: " << stats.states
     << " states, " << stats.entries << " transition entries.\n\n";
  sec.timings.push_back(fmt::format("racetrack model ({} states, {} entries) built in {:.1f} s",
                                    stats.states, stats.entries, stats.build_seconds));

  std::optional<RacetrackReferences> refs;
  if (options.references) {
    say("racetrack: exact references (V*, Q*_j, Q~_j, pi~, truncated values)");
    refs =
        racetrack_references(world, model, every_reference_request(1e-9, options.protocol.threads));
    const auto& r = *refs;
    ctx.write(pre + "references.csv", references_csv(r));
    sec.converged = sec.converged && r.optimal.certificate.has_values() &&
                    r.optimal.certificate.status == SolveStatus::converged;
    md << "### Exact references\n\n"
       << "What each learner converges to, computed exactly (certified double solvers, "
          "docs/solvers.md) on the whole state space, and what a test episode measures: the "
          "expected return from the start line under the "
       << world.options().max_episode_steps
       << "-step truncation (finite-horizon evaluation, docs/finite-horizon.md). Local Sarsa, "
          "global Sarsa and global Q converge to pi* (Theorem 2 and Watkins); local Q to the "
          "selfish pi~ (Theorem 1). Values are ± certified bounds.\n\n"
       << references_markdown(r, world) << "\n"
       << "Certificates. pi*, Q*_j: " << brief_report(r.optimal.certificate) << ".";
    for (std::size_t j = 0; j < r.selfish.selfish.size(); ++j)
      md << " Q~_" << model.component_names()[j] << ": "
         << brief_report(r.selfish.selfish[j].certificate) << ".";
    const Certificate& pv = r.selfish.policy_values.certificate;
    if (pv.status == SolveStatus::improper_policy)
      md << " pi~ is improper (it never finishes from " << pv.improper_states.size()
         << " states), so its untruncated per-component values do not exist; its truncated "
            "values above do.";
    else
      md << " Q_j^{pi~}: " << brief_report(pv) << ".";
    md << " Data: `" << pre << "references.csv`.\n\n";
    sec.timings.push_back(fmt::format("racetrack references solved in {:.1f} s", r.seconds));
    // Theorem (optimism, Section 3.3): sum_j Q~_j >= Q* everywhere, since each Q~_j is the best
    // any policy can do for component j. A violation beyond the bounds is a bug.
    if (r.selfish_sum_start + r.selfish_sum_start_bound < r.v_star_start - r.v_star_start_bound)
      sec.internal_errors.push_back(
          fmt::format("racetrack: sum_j Q~_j(s0) = {} < V*(s0) = {} beyond the certified bounds",
                      r.selfish_sum_start, r.v_star_start));
  }

  say("racetrack: building the learning simulator");
  const Simulator<double> learning = racetrack_learning_simulator(world);
  const Figure2Result result =
      reproduce_figure2(world, learning, options.exact_greedy ? &model : nullptr, fo);
  if (interrupted) *interrupted = result.interrupted;
  const RacetrackProtocol& p = options.protocol;
  if (result.interrupted) {
    md << "Interrupted: " << result.runs.size() << " of " << p.methods.size() * p.seeds
       << " runs are finished and kept in `" << pre << options.runs_dir
       << "/`; rerun the same command to resume.\n";
    sec.markdown = md.str();
    sec.converged = false;
    return sec;
  }
  ctx.write(pre + "figure2_curves.csv", figure2_curves_csv(result));
  const Figure2Summary sum = summarize_figure2(result, p, refs ? &*refs : nullptr);
  ctx.write(pre + "figure2_final.csv", sum.final_csv);
  const Figure2Plot plot = plot_figure2(result, p, refs ? &*refs : nullptr);
  ctx.write(pre + "figure2.png", plot.png);
  ctx.write(pre + "figure2.svg", plot.svg);
  std::int64_t train = 0, test = 0;
  for (const auto& r : result.runs) {
    train += r.train_steps;
    test += r.test_steps;
  }
  md << "### Figure 2: learning curves\n\n"
     << "The paper's protocol (Section 4.2): " << p.episodes << " training episodes; after every "
     << p.test_every << ", " << p.test_episodes
     << " greedy test episodes without learning; exploration uniform, rate linear "
     << p.explore_from << " -> " << p.explore_to << " over " << p.explore_over
     << " episodes, then constant; step size linear " << p.alpha_from << " -> " << p.alpha_to
     << " over " << p.alpha_over << " episodes; Q-tables initialised to " << p.initial_q
     << "; seeds 0.." << p.seeds - 1 << " of root seed " << p.root_seed
     << " (the four learners of a seed share the environment stream). Every "
     << (p.exact_every > 0 ? std::to_string(p.exact_every) : std::string("(final)"))
     << " training episodes the current greedy policy is also evaluated **exactly** (dots). "
     << result.runs.size() << " runs, " << train << " training and " << test
     << " test transitions.\n\n"
     << "![Figure 2](" << pre << "figure2.png)\n\n"
     << "Figure: `" << pre << "figure2.png` (also `.svg`); data `" << pre
     << "figure2_curves.csv` (mean and sd over seeds per test block), per-run CSVs in `" << pre
     << options.runs_dir << "/`.\n\n"
     << "Final values (unshaped return per test episode, the paper's \"value\"):\n\n"
     << sum.table_markdown << "\n"
     << "Data: `" << pre << "figure2_final.csv`.\n\n"
     << "### The paper's findings (Section 4.3)\n\n"
     << sum.findings_markdown << "\n"
     << "With common random numbers, local and global Sarsa take the same actions as long as "
        "the sum of the local tables equals the global table: the updates are linear, so in "
        "exact arithmetic they are identical (the paper's \"identical performance under "
        "identical representations\"); in double they differ by rounding only, and the curves "
        "coincide until a near-tie flips.\n\n";
  sec.timings.push_back(
      fmt::format("racetrack runs: {} computed, {} kept from an earlier invocation",
                  result.computed, result.resumed));
  if (!options.command.empty()) {
    md << "Regenerate: `" << options.command
       << "` (it writes its wall-clock times to `timings.txt` in its output folder).\n";
    sec.timings.push_back(fmt::format("racetrack section: {:.0f} s", since(t0)));
  }
  sec.markdown = md.str();
  return sec;
}

ReportSection racetrack_report_part(ReportContext& ctx) {
  RacetrackReportOptions o;
  if (ctx.quick()) {
    o.world = RacetrackOptions::small();
    o.protocol.episodes = 200;
    o.protocol.seeds = 2;
    o.protocol.exact_every = 50;
    o.protocol.explore_over = 125;
    o.protocol.alpha_over = 200;
  } else {
    o.protocol.seeds = 2;
  }
  o.prefix = "racetrack/";
  o.runs_dir = ctx.quick() ? "runs-quick" : "runs";
  o.force = ctx.force;
  o.command =
      "build/qdecomp reproduce --output " + ctx.output_arg + (ctx.quick() ? " --quick" : "");
  return racetrack_section(ctx, o);
}

}  // namespace qdecomp::experiments

// The fishery section of the report: references, Monte-Carlo checks, Figures 3 and 4, final
// values, learned values against Q*_j and Q~_j, and the paper's findings (docs/report.md).
#include <fmt/format.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include "qdecomp/experiments/fishery_experiment.hpp"
#include "qdecomp/experiments/format.hpp"
#include "qdecomp/experiments/gnuplot.hpp"
#include "qdecomp/experiments/learned_columns.hpp"
#include "qdecomp/experiments/report.hpp"

namespace qdecomp::experiments {
namespace {

using learn::FisheryRun;
using learn::is_local;
using learn::LearnMethod;
using learn::method_name;

double since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

template <class Get>
SeedSummary per_seed(const std::vector<const FisheryRun*>& runs, Get get) {
  std::vector<double> v;
  for (const auto* r : runs) v.push_back(get(*r));
  return summarize(v);
}

/// Mean of the last min(10, blocks) test blocks of a run (100 greedy episodes at the paper's
/// protocol) of a checkpoint field.
template <class Field>
double late(const FisheryRun& r, Field field) {
  const std::size_t n = std::min<std::size_t>(10, r.checkpoints.size());
  double s = 0;
  for (std::size_t i = r.checkpoints.size() - n; i < r.checkpoints.size(); ++i)
    s += field(r.checkpoints[i]);
  return s / static_cast<double>(n);
}
/// Mean test value over the first `fraction` of training (the area under the early curve).
double early(const FisheryRun& r, double fraction, std::int64_t episodes) {
  double s = 0;
  int n = 0;
  for (const auto& c : r.checkpoints)
    if (static_cast<double>(c.episode) <= fraction * static_cast<double>(episodes)) {
      s += c.value;
      ++n;
    }
  return n ? s / n : r.checkpoints.front().value;
}

std::string ci(const SeedSummary& s, int digits = 1) {
  if (s.runs == 0) return "n/a";
  if (s.runs == 1) return fmt::format("{:.{}f} (1 seed)", s.mean, digits);
  return fmt::format("{:.{}f} ± {:.{}f}", s.mean, digits, s.half_width, digits);
}

std::string g(double x) {
  return fmt::format("{:.6g}", x);
}

/// "Holds here" if the whole 95% interval satisfies the claim, "Does not hold here" if none of
/// it does, else "Not established here" (also with fewer than 2 seeds). `claim` must be
/// monotone (a threshold), so checking the interval's ends decides it.
template <class Claim>
std::string verdict(const SeedSummary& s, Claim claim) {
  if (s.runs < 2) return "**Not established here** (fewer than 2 seeds)";
  const bool lo = claim(s.lo()), hi = claim(s.hi());
  if (lo && hi) return "**Holds here**";
  if (!lo && !hi) return "**Does not hold here**";
  return "**Not established here** (the 95% interval straddles the threshold)";
}

const char* colour(LearnMethod m) {
  return learner_line_style(m).first;
}
const char* dash(LearnMethod m) {
  return learner_line_style(m).second;
}

std::string efforts_text(const std::vector<double>& a) {
  std::string out = "(";
  for (std::size_t i = 0; i < a.size(); ++i) out += (i ? ", " : "") + fmt::format("{:.3g}", a[i]);
  return out + ")";
}

/// A title for gnuplot's enhanced text: '~' (overprint) and '_' / '^' (sub/superscripts)
/// escaped.
std::string gp_title(const std::string& name) {
  std::string out;
  for (char c : name) {
    if (c == '~' || c == '_' || c == '^') out += "\\\\";
    out += c;
  }
  return out;
}

struct ReferenceTrajectory {
  std::string name;
  learn::FisheryEpisode episode;
};

}  // namespace

FisheryRuns fishery_shard(const FisheryReportOptions& options, const std::filesystem::path& dir,
                          int shard, int shards) {
  FisheryExperimentOptions exp = options.experiment;
  exp.validate();
  options.reference.validate(exp.world);
  exp.run_dir = dir / (options.prefix + options.runs_dir);
  exp.shard = shard;
  exp.shards = shards;
  // as fishery_section: the probes come from the same reference
  if (exp.progress) exp.progress("fishery: building and solving the reference model");
  const FisheryReference ref = fishery_reference(exp.world, options.reference,
                                                 fishery_reference_request(exp.world, exp.threads));
  const auto probes = fishery_probes(exp.world, &ref, exp.protocol.root_seed);
  return reproduce_fishery_runs(exp, probes);
}

namespace {

/// Figure 3: the learning curves (mean and sd over seeds per checkpoint) in
/// figure3_curves.csv and figure3.png/.svg, with the references' values as lines.
void write_figure3(ReportContext& ctx, const std::string& pre, const FisheryReportOptions& options,
                   const FisheryExperimentOptions& exp, const FisheryRuns& runs,
                   const std::vector<LearnMethod>& methods, const FisheryReference& ref) {
  const FisheryOptions& world = exp.world;
  const auto& p = exp.protocol;
  const int s0 = ref.initial_state;
  const double v_star = ref.optimal.total.v[static_cast<std::size_t>(s0)];
  const double v_selfish = ref.selfish.policy_values.total_v(s0);
  const bool has_independent = !ref.independent_policy.empty();
  const double v_independent = has_independent ? ref.independent.total_v(s0) : 0;
  std::string curves = "episode,method,seeds,value_mean,value_sd,seasons_mean,final_stock_mean\n";
  std::ostringstream dat;
  for (LearnMethod m : methods) {
    const auto rs = runs_of(runs.runs, m);
    for (std::size_t c = 0; c < rs.front()->checkpoints.size(); ++c) {
      const auto v = per_seed(rs, [&](const FisheryRun& r) { return r.checkpoints[c].value; });
      const auto s = per_seed(rs, [&](const FisheryRun& r) { return r.checkpoints[c].seasons; });
      const auto f =
          per_seed(rs, [&](const FisheryRun& r) { return r.checkpoints[c].final_stock; });
      const auto e = rs.front()->checkpoints[c].episode;
      curves += fmt::format("{},{},{},{},{},{},{}\n", e, method_name(m), v.runs, g(v.mean), g(v.sd),
                            g(s.mean), g(f.mean));
      dat << e << ' ' << fmt::format("{:.9g} {:.9g}", v.mean, v.sd) << '\n';
    }
    dat << "\n\n";
  }
  ctx.write(pre + "figure3_curves.csv", curves);
  {
    std::string plot = "plot ";
    bool first = true;
    auto add = [&](const std::string& x) {
      plot += (first ? "" : ", \\\n     ") + x;
      first = false;
    };
    for (std::size_t i = 0; i < methods.size(); ++i)
      if (is_local(methods[i]))
        add(
            fmt::format("\"curves.dat\" index {} using 1:($2-$3):($2+$3) with filledcurves fs "
                        "transparent solid 0.15 lc rgb \"{}\" title \"{} ± 1 sd\"",
                        i, colour(methods[i]), method_name(methods[i])));
    for (std::size_t i = 0; i < methods.size(); ++i)
      add(
          fmt::format("\"curves.dat\" index {} using 1:2 with lines lw 2 {} lc rgb \"{}\" title "
                      "\"{}\"",
                      i, dash(methods[i]), colour(methods[i]), method_name(methods[i])));
    add(
        fmt::format("{:.9g} with lines lw 1.5 lc rgb \"#000000\" title \"V* (reference, {} "
                    "levels): {:.6g}\"",
                    v_star, options.reference.effort_levels, v_star));
    add(
        fmt::format("{:.9g} with lines lw 1.5 dt 2 lc rgb \"#555555\" title \"V^{{pi\\\\~}} "
                    "(arbitrated selfish): {:.6g}\"",
                    v_selfish, v_selfish));
    if (has_independent)
      add(
          fmt::format("{:.9g} with lines lw 1 dt 3 lc rgb \"#999999\" title \"independent "
                      "selfish: {:.6g}\"",
                      v_independent, v_independent));
    const std::string body = fmt::format(
        R"GP(set xlabel "training episodes"
set ylabel "discounted return of greedy test episodes"
set title "Fishery (paper Figure 3): {} boats, mean over {} seeds"
set key outside right top vertical box opaque font ",10"
set grid lc rgb "#c0c0c0" lw 0.5
set xrange [0:{}]
)GP",
        world.boats, exp.seeds, p.episodes);
    auto out = plot_png_and_svg("figure3", 1300, 800, body + plot, {{"curves.dat", dat.str()}});
    ctx.write(pre + "figure3.png", out.png);
    ctx.write(pre + "figure3.svg", out.svg);
  }
}

/// Figure 4: one greedy episode's stock after training (seed 0 of each learner) beside the
/// references' episodes on the same random numbers: figure4.csv and figure4.png/.svg.
void write_figure4(ReportContext& ctx, const std::string& pre, const FisheryExperimentOptions& exp,
                   const FisheryRuns& runs, const std::vector<LearnMethod>& methods,
                   const FisheryReference& ref) {
  const FisheryOptions& world = exp.world;
  const auto& p = exp.protocol;
  std::vector<ReferenceTrajectory> refs;
  {
    auto episode = [&](const std::vector<int>& policy) {
      Rng stream = derive_stream(p.root_seed, 0, "fishery-trajectory");
      return learn::fishery_episode(world, reference_policy(ref.model, policy), stream, true);
    };
    refs.push_back({"pi* (reference)", episode(ref.optimal.total.policy)});
    refs.push_back({"pi~ (arbitrated selfish)", episode(ref.selfish.policy)});
    if (!ref.independent_policy.empty())
      refs.push_back({"independent selfish", episode(ref.independent_policy)});
  }
  {
    std::string csv = "series,season,stock,total_effort\n";
    std::ostringstream d;
    std::string plot = "plot ";
    int index = 0;
    bool first = true;
    auto series = [&](const std::string& name, const std::vector<double>& stock,
                      const std::vector<double>& effort, const std::string& style) {
      for (std::size_t t = 0; t < stock.size(); ++t) {
        csv += csv_row({name, std::to_string(t), g(stock[t]),
                        t < effort.size() ? g(effort[t]) : std::string()});
        d << t << ' ' << fmt::format("{:.9g}", stock[t]) << '\n';
      }
      d << "\n\n";
      plot += (first ? "" : ", \\\n     ") +
              fmt::format("\"stock.dat\" index {} using 1:2 with lines {} title \"{}\"", index++,
                          style, gp_title(name));
      first = false;
    };
    for (LearnMethod m : methods) {
      const auto rs = runs_of(runs.runs, m);
      series(std::string(method_name(m)) + " (seed 0)", rs.front()->trajectory_stock,
             rs.front()->trajectory_effort,
             fmt::format("lw 2 {} lc rgb \"{}\"", dash(m), colour(m)));
    }
    const char* ref_styles[] = {"lw 1.5 lc rgb \"#000000\"", "lw 1.5 dt 2 lc rgb \"#555555\"",
                                "lw 1 dt 3 lc rgb \"#999999\""};
    for (std::size_t i = 0; i < refs.size(); ++i)
      series(refs[i].name, refs[i].episode.stock, refs[i].episode.effort, ref_styles[i]);
    ctx.write(pre + "figure4.csv", csv);
    const std::string body = fmt::format(
        R"GP(set xlabel "season"
set ylabel "fish stock at the start of the season"
set title "Fishery (paper Figure 4): one greedy episode after training (seed 0; references on the same random numbers)"
set key outside right top vertical box opaque font ",10"
set grid lc rgb "#c0c0c0" lw 0.5
set yrange [0:*]
)GP");
    auto out = plot_png_and_svg("figure4", 1300, 800, body + plot, {{"stock.dat", d.str()}});
    ctx.write(pre + "figure4.png", out.png);
    ctx.write(pre + "figure4.svg", out.svg);
  }
}

}  // namespace

ReportSection fishery_section(ReportContext& ctx, const FisheryReportOptions& options,
                              bool* interrupted) {
  const auto t0 = std::chrono::steady_clock::now();
  ReportSection sec;
  sec.title = "The fishery (paper Section 5, Figures 3 and 4)";
  FisheryExperimentOptions exp = options.experiment;
  exp.validate();
  options.reference.validate(exp.world);
  const FisheryOptions& world = exp.world;
  const std::string& pre = options.prefix;
  exp.run_dir = ctx.dir() / (pre + options.runs_dir);
  exp.force = exp.force || ctx.force;
  auto say = [&](const std::string& m) {
    if (exp.progress) exp.progress(m);
  };

  // ---- references ----
  say("fishery: building and solving the reference model");
  const FisheryReference ref =
      fishery_reference(world, options.reference, fishery_reference_request(world, exp.threads));
  if (ref.optimal.total.certificate.status != SolveStatus::converged) sec.converged = false;
  const auto mc = fishery_reference_check(ref, options.monte_carlo_episodes, exp.protocol.root_seed,
                                          options.monte_carlo_level);
  for (const auto& m : mc)
    if (!m.contains())
      sec.internal_errors.push_back("fishery: the Monte-Carlo interval of " + m.name +
                                    " does not contain the reference value");
  ctx.write(pre + "references.csv", ref.policy_csv());
  const int s0 = ref.initial_state;
  const double v_star = ref.optimal.total.v[static_cast<std::size_t>(s0)];
  const double v_selfish = ref.selfish.policy_values.total_v(s0);
  const bool has_independent = !ref.independent_policy.empty();
  const double v_independent = has_independent ? ref.independent.total_v(s0) : 0;

  // ---- runs ----
  const auto probes = fishery_probes(world, &ref, exp.protocol.root_seed);
  say("fishery: learners");
  const FisheryRuns runs = reproduce_fishery_runs(exp, probes);
  if (interrupted) *interrupted = runs.interrupted;
  std::ostringstream md;
  md << "World: " << world.boats << " boats, f(0) = " << world.initial_stock
     << ", f_max = " << g(world.carrying_capacity) << ", R = " << g(world.growth_rate)
     << ", eta = " << g(world.efficiency) << ", zeta = " << g(world.effort_cost)
     << ", gamma = " << g(world.gamma) << ", at most " << world.max_seasons
     << " seasons, the episode ends below " << world.end_below << " fish.\n\n";
  md << "### Exact references\n\n" << ref.summary_markdown() << "\n";
  sec.timings.push_back(fmt::format("fishery reference model built in {:.3f} s, solved in {:.3f} s",
                                    ref.model.build_seconds, ref.solve_seconds));
  md << "Monte Carlo in the simulator (the same season law), " << options.monte_carlo_episodes
     << " episodes per policy from f(0), t-interval at level 1 - "
     << fmt::format("{:.3g}", 1 - options.monte_carlo_level)
     << "; the reference holds if the interval "
        "widened by the reference's bound (certificate, model error, 100-season horizon) "
        "contains it:\n\n| policy | reference value | bound | simulated mean ± half-width | "
        "contains |\n|---|---|---|---|---|\n";
  for (const auto& m : mc)
    md << "| " << m.name << " | " << g(m.reference) << " | " << format_bound(m.reference_bound)
       << " | " << g(m.mean) << " ± " << g(m.half_width) << " | "
       << (!m.contains() ? "**no**"
           : m.vacuous   ? "vacuously (the bound is void)"
                         : "yes")
       << " |\n";
  md << "\nData: `" << pre << "references.csv` (policy and values per grid stock).\n\n";
  if (runs.interrupted) {
    md << "Interrupted: " << runs.runs.size() << " finished runs are kept in `" << pre
       << options.runs_dir << "/`; run the same command again to resume.\n";
    sec.markdown = md.str();
    return sec;
  }
  const auto methods = methods_in(runs.runs);
  const auto& p = exp.protocol;

  write_figure3(ctx, pre, options, exp, runs, methods, ref);
  write_figure4(ctx, pre, exp, runs, methods, ref);

  // ---- final values ----
  auto late_value = [](const FisheryRun& r) {
    return late(r, [](const learn::FisheryCheckpoint& c) { return c.value; });
  };
  auto late_seasons = [](const FisheryRun& r) {
    return late(r, [](const learn::FisheryCheckpoint& c) { return c.seasons; });
  };
  auto late_stock = [](const FisheryRun& r) {
    return late(r, [](const learn::FisheryCheckpoint& c) { return c.final_stock; });
  };
  auto early_value = [&](const FisheryRun& r) { return early(r, 0.3, p.episodes); };
  std::string final_csv =
      "method,seeds,late_value_mean,late_value_ci95,seasons_mean,final_stock_mean,"
      "early_value_mean,arbitration_checks,arbitration_misses,max_shortfall\n";
  std::ostringstream table;
  table << "| learner | value, last 10 test blocks (95% CI over seeds) | seasons survived | "
           "stock when the episode stops | value over the first 30% of training | "
           "arbitration vs grid (misses / checks, worst shortfall) |\n"
           "|---|---|---|---|---|---|\n";
  for (LearnMethod m : methods) {
    const auto rs = runs_of(runs.runs, m);
    const auto v = per_seed(rs, late_value), s = per_seed(rs, late_seasons),
               f = per_seed(rs, late_stock), e = per_seed(rs, early_value),
               t = per_seed(rs, [](const FisheryRun&r) { return r.seconds; });
    std::int64_t checks = 0, misses = 0;
    double shortfall = 0;
    for (const auto* r : rs) {
      checks += r->checks.checks;
      misses += r->checks.misses;
      shortfall = std::max(shortfall, r->checks.max_shortfall);
    }
    final_csv +=
        fmt::format("{},{},{},{},{},{},{},{},{},{}\n", method_name(m), v.runs, g(v.mean),
                    g(v.half_width), g(s.mean), g(f.mean), g(e.mean), checks, misses, g(shortfall));
    table << "| " << method_name(m) << " | " << ci(v) << " | " << ci(s) << " | " << ci(f, 0)
          << " | " << ci(e) << " | "
          << (checks ? fmt::format("{} / {}, {:.3g}", misses, checks, shortfall)
                     : std::string("not checked"))
          << " |\n";
    // wall-clock: timings.txt, not the report (the same command writes the same report)
    sec.timings.push_back(
        std::all_of(rs.begin(), rs.end(), [](const FisheryRun* r) { return r->resumed; })
            ? fmt::format("fishery {}: runs kept from an earlier invocation", method_name(m))
            : fmt::format("fishery {}: {:.1f} s per run (mean over {} seeds)", method_name(m),
                          t.mean, t.runs));
  }
  ctx.write(pre + "figure3_final.csv", final_csv);
  std::ostringstream exact_md;
  if (exp.exact_greedy) {
    // the exact value at f(0) of each run's final greedy policy (issue 27)
    std::string csv = "method,seed,exact_greedy_value,bound\n";
    exact_md << "\n**The learners' final greedy policies, valued exactly** (each run's greedy "
                "efforts at every grid stock, a stationary policy, evaluated on the reference "
                "model's grid: `"
             << pre << "figure3_exact_greedy.csv`), beside V* = " << g(v_star)
             << " and V^pi~ = " << g(v_selfish)
             << ":\n\n| learner | exact value at f(0) (95% CI over seeds) | largest bound | "
                "V* minus it | V^pi~ minus it |\n|---|---|---|---|---|\n";
    for (LearnMethod m : methods) {
      const auto rs = runs_of(runs.runs, m);
      double bound = 0;
      for (const auto* r : rs) {
        csv += fmt::format("{},{},{},{}\n", method_name(m), r->seed, g17(r->exact_greedy_value),
                           g17(r->exact_greedy_bound));
        bound = std::max(bound, r->exact_greedy_bound);
      }
      const auto v = per_seed(rs, [](const FisheryRun& r) { return r.exact_greedy_value; });
      exact_md << "| " << method_name(m) << " | " << ci(v) << " | " << format_bound(bound) << " | "
               << g(v_star - v.mean) << " | " << g(v_selfish - v.mean) << " |\n";
    }
    ctx.write(pre + "figure3_exact_greedy.csv", csv);
  }

  // ---- the representation floor ----
  std::ostringstream probes_md;
  const FisheryProjection floor = fishery_rbf_floor(ref, exp.learner, 20, p.root_seed);
  probes_md << fmt::format(
      "The floor of the decomposed learners' basis ({}x{}x{} RBF): boat 1's Q~_1 and Q*_1 "
      "(pi*_sym) at every profile and the {} grid stocks that pi* and pi~ visit in 20 "
      "simulated episodes ({} points), projected by least squares onto the basis, leave an "
      "RMS residual of {} for Q~_1 (max {}; the targets' RMS {}) and {} for Q*_1 (max {}; "
      "RMS {}). No learner with this basis can come closer on these points. The points lie "
      "on the reference's effort grid only, so this floor is a lower bound of the floor over "
      "all efforts{}.\n\n",
      exp.learner.stock_centres, exp.learner.own_centres, exp.learner.others_centres, floor.stocks,
      floor.rows, g(floor.selfish_rms), g(floor.selfish_max), g(floor.selfish_scale),
      g(floor.optimal_rms), g(floor.optimal_max), g(floor.optimal_scale),
      floor.rows < exp.learner.stock_centres * exp.learner.own_centres * exp.learner.others_centres
          ? " (here fewer points than basis functions: the fit nearly interpolates)"
          : "");

  // ---- learned values against the references ----
  // Compared as fleet totals: sum_j Q_j against Q* = sum_j Q*_j (the limit of local Sarsa) and
  // sum_j Q~_j (the limit of local Q). The totals are unique, while Q*_j of one boat depends
  // on how pi* breaks its exact ties between permuted profiles (docs/worlds/fishery.md).
  // Band at a probe: the 95% t-interval over seeds of the learned total, widened by n times
  // the basis floor's largest residual (no learner with this basis represents the limit
  // better), for each limit.
  {
    const int P = static_cast<int>(ref.model.profiles.size());
    probes_md << fmt::format(
        "At {} probes (every profile of the reference model at f(0) and at the next grid stocks "
        "of pi*'s recorded episode, {} stocks): the learned fleet total sum_j Q_j against Q* "
        "(the limit of local Sarsa) and sum_j Q~_j (the limit of local Q, optimistic by eq. 7). "
        "Band: the 95% t-interval over seeds widened by n times the basis floor's largest "
        "residual (above).\n\n"
        "| learner | probes whose band holds Q* | holds sum_j Q~_j | mean learned - Q* | mean "
        "learned - sum_j Q~_j |\n|---|---|---|---|---|\n",
        probes.size(), probes.size() / static_cast<std::size_t>(P));
    for (LearnMethod m : methods) {
      if (!is_local(m)) continue;
      const auto rs = runs_of(runs.runs, m);
      int hold_star = 0, hold_selfish = 0;
      double d_star = 0, d_selfish = 0;
      for (std::size_t q = 0; q < probes.size(); ++q) {
        const SeedSummary learned = per_seed(rs, [&](const FisheryRun& r) {
          return std::accumulate(r.probe_values[q].begin(), r.probe_values[q].end(), 0.0);
        });
        const int s = ref.model.state_of(static_cast<std::int64_t>(probes[q].stock));
        const int action = static_cast<int>(q) % P;
        const double qs = ref.optimal.total.Q(s, action);
        const double qt = ref.selfish.selfish_sum(s, action);
        const double hw = learned.runs >= 2 ? learned.half_width : 0;
        if (std::abs(learned.mean - qs) <= hw + world.boats * floor.optimal_max) ++hold_star;
        if (std::abs(learned.mean - qt) <= hw + world.boats * floor.selfish_max) ++hold_selfish;
        d_star += learned.mean - qs;
        d_selfish += learned.mean - qt;
      }
      const double Q = static_cast<double>(probes.size());
      probes_md << "| " << method_name(m) << " | " << hold_star << " of " << probes.size() << " | "
                << hold_selfish << " of " << probes.size() << " | " << g(d_star / Q) << " | "
                << g(d_selfish / Q) << " |\n";
    }
  }

  // ---- the paper's findings ----
  std::ostringstream findings;
  {
    const auto lq = runs_of(runs.runs, LearnMethod::local_q),
               ls = runs_of(runs.runs, LearnMethod::local_sarsa),
               gq = runs_of(runs.runs, LearnMethod::global_q),
               gs = runs_of(runs.runs, LearnMethod::global_sarsa);
    const double T = world.max_seasons;
    if (!lq.empty()) {
      const auto s = per_seed(lq, late_seasons);
      // "within a couple of years": at most 5 seasons; judged on the 95% interval over seeds
      findings << "1. *Local Q falls into a tragedy of the commons: the stock crashes within a "
                  "couple of years.* "
               << verdict(s, [](double x) { return x <= 5; })
               << fmt::format(
                      ": local Q's greedy test episodes last {} seasons on average (last 10 "
                      "blocks, mean over seeds; the cap is {}), ending with {} fish. ",
                      ci(s), world.max_seasons, ci(per_seed(lq, late_stock), 0))
               << fmt::format(
                      "The exact selfish fixed point's arbitrated policy pi~ has value {} at "
                      "f(0) (efforts {} there) against V* = {}.\n",
                      g(v_selfish),
                      efforts_text(ref.model.profiles[static_cast<std::size_t>(
                          ref.selfish.policy[static_cast<std::size_t>(s0)])]),
                      g(v_star));
      const auto& a0 =
          ref.model
              .profiles[static_cast<std::size_t>(ref.selfish.policy[static_cast<std::size_t>(s0)])];
      if (std::all_of(a0.begin(), a0.end(), [](double x) { return x == 0; }))
        findings << "   The limit of local Q does not crash the stock: pi~ waits at f(0), because "
                    "each boat's Q~_j counts on fishing alone later (the optimism of eq. 7, as "
                    "NoOp in the dollars-and-euros world). The crash the paper describes is the "
                    "independent-selfish baseline's (every boat at its own selfish maximiser"
                 << (has_independent ? ", value " + g(v_independent) : std::string()) << ").\n";
    }
    if (!ls.empty()) {
      const auto s = per_seed(ls, late_seasons);
      // sustainable: its greedy episodes reach 90% of the season cap
      findings << "2. *Local Sarsa harvests sustainably.* "
               << verdict(s, [&](double x) { return x >= 0.9 * T; })
               << fmt::format(
                      ": its greedy episodes last {} seasons (cap {}), ending with {} "
                      "fish; its value {} against V* = {}.\n",
                      ci(s), world.max_seasons, ci(per_seed(ls, late_stock), 0),
                      ci(per_seed(ls, late_value)), g(v_star));
    }
    if (!ls.empty() && (!gq.empty() || !gs.empty())) {
      findings << "3. *The monolithic learners improve more slowly than local Sarsa.* Mean test "
                  "value over the first 30% of training, local Sarsa minus each (paired over "
                  "seeds, 95% CI): ";
      bool all_above = true, all_below = true;
      std::string parts;
      for (const auto* other : {&gq, &gs}) {
        if (other->empty()) continue;
        const auto d = paired(ls, *other, early_value);
        all_above = all_above && d.runs >= 2 && d.lo() > 0;
        all_below = all_below && d.runs >= 2 && d.hi() < 0;
        parts += fmt::format("{} {}; ", method_name(other->front()->method), ci(d));
      }
      findings << parts
               << (all_above   ? "**holds here** (every interval above 0).\n"
                   : all_below ? "**does not hold here** (every interval below 0: the "
                                 "monolithic learners improve faster).\n"
                               : "**not established here** (some interval contains 0, or too "
                                 "few seeds).\n");
    }
    if (!gq.empty() && !lq.empty()) {
      const auto d = paired(gq, lq, late_value);
      const auto sg = per_seed(gq, late_seasons), sl = per_seed(lq, late_seasons);
      findings << "4. *Global Q does not suffer like local Q.* "
               << (d.runs >= 2 && d.lo() > 0   ? "**Holds here**"
                   : d.runs >= 2 && d.hi() < 0 ? "**Does not hold here** (global Q does worse)"
                                               : "**Not established here**")
               << fmt::format(
                      ": global Q minus local Q, final value (paired, 95% CI) {}; "
                      "seasons survived {} against {}.\n",
                      ci(d), ci(sg), ci(sl));
    }
  }

  long train = 0, test = 0;
  for (const auto& r : runs.runs) {
    train += r.train_seasons;
    test += r.test_seasons;
  }
  md << "### Figure 3\n\nThe four learners of the paper (docs/worlds/fishery.md, \"Learners\"): "
     << (exp.learner.effort_levels == 0
             ? std::string("continuous efforts (NLopt arbitration)")
             : fmt::format("efforts on {} levels (exact grid arbitration)",
                           exp.learner.effort_levels))
     << "; " << p.episodes << " training episodes, after every " << p.test_every << " of them "
     << p.test_episodes << " greedy test episodes without learning; alpha " << g(p.alpha_initial)
     << " for " << p.alpha_switch << " episodes then " << g(p.alpha_after) << "; exploration "
     << g(p.explore_from) << " -> " << g(p.explore_to) << " over " << p.explore_over
     << " episodes; seeds 0.." << exp.seeds - 1 << " of root seed " << p.root_seed << ". "
     << runs.runs.size() << " runs, " << train << " training and " << test << " test seasons.\n\n"
     << "![Figure 3](" << pre << "figure3.png)\n\nFigure: `" << pre
     << "figure3.png` (also `.svg`); data `" << pre << "figure3_curves.csv`, per-run CSVs in `"
     << pre << options.runs_dir << "/`. The reference lines are values of the reference model's "
     << options.reference.effort_levels
     << "-level effort grid; learners with continuous efforts can exceed V* of the grid.\n\n"
     << table.str() << "\nData: `" << pre << "figure3_final.csv`.\n"
     << exact_md.str() << "\n"
     << "### Figure 4\n\n![Figure 4](" << pre << "figure4.png)\n\nFigure: `" << pre
     << "figure4.png` (also `.svg`); data `" << pre << "figure4.csv`.\n\n"
     << "### Learned values against the exact limits\n\n"
     << probes_md.str() << "\n### The paper's findings (Section 5.3)\n\n"
     << findings.str() << "\n";
  if (!options.command.empty()) {
    md << "Regenerate: `" << options.command
       << "` (it writes its wall-clock times to `timings.txt` in its output folder).\n";
    sec.timings.push_back(fmt::format("fishery section: {:.0f} s", since(t0)));
  }
  sec.timings.push_back(fmt::format("fishery runs: {} computed, {} kept from an earlier invocation",
                                    runs.computed, runs.resumed));
  sec.markdown = md.str();
  return sec;
}

ReportSection fishery_report_part(ReportContext& ctx) {
  FisheryReportOptions o;
  o.experiment.seeds = 2;
  // 5 levels keep the main job's memory near 1 GB (9 levels: 3.8 GB); V* within 0.15% of its
  // limit (docs/worlds/fishery.md, "Refinement study")
  o.reference.effort_levels = 5;
  if (ctx.quick()) {
    o.experiment.world.initial_stock = 400;
    o.experiment.world.carrying_capacity = 500;
    o.experiment.protocol.episodes = 100;
    o.experiment.protocol.alpha_switch = 10;
    o.experiment.protocol.explore_over = 40;
    o.monte_carlo_episodes = 500;
  }
  o.runs_dir = ctx.quick() ? "runs-quick" : "runs";
  o.command =
      "build/qdecomp reproduce --output " + ctx.output_arg + (ctx.quick() ? " --quick" : "");
  return fishery_section(ctx, o);
}

}  // namespace qdecomp::experiments

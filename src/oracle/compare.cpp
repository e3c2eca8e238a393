#include "qdecomp/oracle/compare.hpp"

#include <atomic>

#include "qdecomp/learn/runner.hpp"

#include <boost/math/distributions/students_t.hpp>

#include <cmath>

namespace qdecomp::oracle {

using learn::is_local;
using learn::LearnerOptions;
using learn::run_seeds_with_progress;
using learn::Simulator;

LearnedTables own_runs(const Simulator<double>& sim, const LearnerOptions<double>& options,
                       std::uint64_t root, int runs, std::int64_t steps, int threads,
                       const std::atomic<bool>* cancel) {
  std::atomic<std::int64_t> done{0};
  const auto results =
      run_seeds_with_progress(sim, options, root, runs, steps, threads, &done, 1 << 16, cancel);
  if (cancel && cancel->load()) throw Interrupted();
  LearnedTables ours;
  ours.runs = static_cast<int>(results.size());
  ours.components = is_local(options.method) ? sim.num_components() : 1;  // T tables
  ours.states = sim.num_states();
  ours.actions = sim.num_actions();
  ours.value.resize(static_cast<std::size_t>(ours.runs) * ours.components * ours.states *
                    ours.actions);
  ours.visits.resize(ours.value.size());
  for (int r = 0; r < ours.runs; ++r)
    for (int j = 0; j < ours.components; ++j)
      for (int s = 0; s < ours.states; ++s)
        for (int a = 0; a < ours.actions; ++a) {
          ours.at(r, j, s, a) = results[static_cast<std::size_t>(r)].Q(j, s, a);
          ours.visits[((static_cast<std::size_t>(r) * ours.components + j) * ours.states + s) *
                          ours.actions +
                      a] =
              static_cast<double>(results[static_cast<std::size_t>(r)]
                                      .visits[static_cast<std::size_t>(s) * ours.actions + a]);
        }
  return ours;
}

void CompareOptions::validate() const {
  if (!(alpha > 0 && alpha < 1))
    throw InputError("alpha: " + ScalarTraits<double>::format(alpha) + " must be in (0, 1)");
  if (!(min_visits >= 0) || !std::isfinite(min_visits))
    throw InputError("min-visits: must be finite and >= 0");
}

namespace {

struct Sample {
  int n = 0;
  double mean = 0, sd = 0;
};

Sample sample(const LearnedTables& t, int j, int s, int a, double min_visits) {
  Sample out;
  double sum = 0;
  auto usable = [&](int r) {
    const std::size_t i =
        ((static_cast<std::size_t>(r) * t.components + j) * t.states + s) * t.actions + a;
    return std::isfinite(t.value[i]) && (t.visits.empty() || t.visits[i] >= min_visits);
  };
  for (int r = 0; r < t.runs; ++r)
    if (usable(r)) {
      sum += t.get(r, j, s, a);
      ++out.n;
    }
  if (out.n == 0) return out;
  out.mean = sum / out.n;
  double ss = 0;
  for (int r = 0; r < t.runs; ++r)
    if (usable(r)) ss += std::pow(t.get(r, j, s, a) - out.mean, 2);
  out.sd = out.n >= 2 ? std::sqrt(ss / (out.n - 1)) : 0.0;
  return out;
}

}  // namespace

CompareResult compare_tables(const DecomposedMdp<double>& mdp, const LearnedTables& theirs,
                             const LearnedTables& ours, const CompareOptions& o) {
  o.validate();
  const int S = mdp.num_states(), A = mdp.num_actions();
  const int K = ours.components;  // T: the model's K, or 1 for a global learner
  if (theirs.components != ours.components)
    throw InputError("check-finite: your tables have " + std::to_string(theirs.components) +
                     " table(s) per run, the method has " + std::to_string(ours.components) +
                     (ours.components == 1 ? " (a global learner: one table of the total)"
                                           : " (one per component)"));
  for (const LearnedTables* t : {&theirs, &ours})
    if (t->states != S || t->actions != A || t->runs < 1 ||
        (t->components != mdp.num_components() && t->components != 1))
      throw InputError("check-finite: tables of another size than the model's");
  CompareResult res;
  res.partial = o.partial;
  for (int j = 0; j < K; ++j)
    for (int s = 0; s < S; ++s) {
      if (mdp.is_terminal(s)) continue;
      for (int a = 0; a < A; ++a) {
        if (!mdp.is_available(s, a)) continue;
        CompareEntry e;
        e.component = j;
        e.state = s;
        e.action = a;
        const Sample x = sample(theirs, j, s, a, o.min_visits);
        const Sample y = sample(ours, j, s, a, o.min_visits);
        e.n_theirs = x.n;
        e.n_ours = y.n;
        e.mean_theirs = x.mean;
        e.mean_ours = y.mean;
        e.sd_theirs = x.sd;
        e.sd_ours = y.sd;
        e.tested = x.n >= 2 && y.n >= 2;
        res.entries.push_back(e);
        res.tested += e.tested;
      }
    }
  res.untested = static_cast<int>(res.entries.size()) - res.tested;
  res.threshold = res.tested > 0 ? o.alpha / res.tested : o.alpha;
  for (auto& e : res.entries) {
    if (!e.tested) continue;
    const double vx = e.sd_theirs * e.sd_theirs / e.n_theirs;
    const double vy = e.sd_ours * e.sd_ours / e.n_ours;
    const double se = std::sqrt(vx + vy);
    if (se == 0) {
      e.p_value = e.mean_theirs == e.mean_ours ? 1.0 : 0.0;
    } else {
      const double t = (e.mean_theirs - e.mean_ours) / se;
      // Welch-Satterthwaite degrees of freedom (at least 1)
      const double df = std::max(
          1.0, (vx + vy) * (vx + vy) / ((vx * vx) / (e.n_theirs - 1) + (vy * vy) / (e.n_ours - 1)));
      e.p_value =
          2 * boost::math::cdf(boost::math::complement(boost::math::students_t(df), std::abs(t)));
    }
    e.pass = e.p_value >= res.threshold;
    (e.pass ? res.passed : res.failed) += 1;
  }
  res.statement =
      "Welch's two-sample t-test per entry, two-sided, an entry fails when p < alpha/M = " +
      ScalarTraits<double>::format(res.threshold) +
      " (alpha = " + ScalarTraits<double>::format(o.alpha) + ", M = " + std::to_string(res.tested) +
      " entries tested, Bonferroni): if your learner and qdecomp's give tables of the same law "
      "after these steps (each entry roughly normal), the probability that any entry fails is "
      "at most alpha";
  return res;
}

}  // namespace qdecomp::oracle

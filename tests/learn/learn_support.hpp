#pragma once
// Shared helpers and the named statistical bands of the learner tests (docs/learners.md,
// "How the tests' bands were derived").
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "qdecomp/learn/learner.hpp"
#include "qdecomp/learn/runner.hpp"
#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/rational.hpp"

namespace qdecomp::testing {

/// Two-sided Student-t quantiles t_{nu}(1 - p/2): P(|T_nu| > t) computed by numerical
/// integration of the t density (script in docs/learners.md):
///   nu = 29: t = 10 -> p = 6.6e-11;   nu = 99: t = 7 -> p = 3.1e-10.
inline constexpr double kT29 = 10.0;
inline constexpr double kT99 = 7.0;
inline double t_quantile(int runs) {
  return runs >= 100 ? kT99 : kT29;
}
inline double t_tail(int runs) {
  return runs >= 100 ? 3.1e-10 : 6.6e-11;
}

/// Across-seed mean and sample standard deviation of one table entry.
struct SeedStats {
  double mean = 0, sd = 0;
  int runs = 0;
  double se() const { return sd / std::sqrt(static_cast<double>(runs)); }
};
template <class F>
SeedStats seed_stats(const std::vector<learn::LearnResult<double>>& results, F&& value) {
  SeedStats st;
  st.runs = static_cast<int>(results.size());
  for (const auto& r : results) st.mean += value(r);
  st.mean /= st.runs;
  double ss = 0;
  for (const auto& r : results) ss += (value(r) - st.mean) * (value(r) - st.mean);
  st.sd = std::sqrt(ss / (st.runs - 1));
  return st;
}

/// The band of a convergence check: bias allowance b (a stated accuracy claim, calibrated on
/// other root seeds: docs/learners.md) plus t standard errors of the across-seed mean.
inline double band(const SeedStats& st, double bias_allowance) {
  return bias_allowance + t_quantile(st.runs) * st.se();
}

/// Local Sarsa and global Sarsa run in lockstep from one seed in double (paper Section 3.2.1:
/// sum_j Q_j of local Sarsa is the global table, "in algebraic disguise").
///
/// Bound. Let D(s,a) = sum_j Q^L_j(s,a) - Q^G(s,a) with the sum taken exactly, and M the
/// largest magnitude of any table entry or reward seen so far (local or global). In exact
/// arithmetic one update maps D to (1-alpha) D(s,a) + alpha gamma D(s',a') + alpha (sum_j r_j -
/// R), R = fl(sum_j r_j) the simulator's total (error <= (K-1) u K M), so max|D| does not grow
/// (alpha <= 1, gamma <= 1) except by rounding. Each rounded update x + alpha (r + gamma b - x)
/// has five operations whose results are at most M, 2M, 3M, 3M, M in magnitude, so it errs by
/// at most 10 u M (u = 2^-53, first order); K local and one global update per step give
/// max|D_t| <= t (10 K + 10 + K^2) u M. Comparing fl(sum_j Q_j) adds (K-1) u K M. We test
/// twice that (second-order terms). The paths agree as long as the two arbitrators pick the
/// same action; in double their sums may differ by rounding, so the first disagreement must be
/// a near tie (the two actions' local sums within 2 * bound) and ends the comparison.
struct SarsaLockstep {
  std::int64_t steps = 0;     ///< steps compared
  bool diverged = false;      ///< the arbitrators disagreed (at a near tie when `ok`)
  bool actions_agree = true;  ///< every step before any divergence took the same action
  bool ok = true;             ///< every comparison within its bound (and any divergence a near tie)
  double worst_ratio = 0;     ///< max over steps and entries of |sum_j Q^L_j - Q^G| / bound
};
inline SarsaLockstep sarsa_lockstep(const DecomposedMdp<double>& mdp,
                                    const learn::Simulator<double>& sim,
                                    learn::LearnerOptions<double> o, std::uint64_t seed,
                                    std::int64_t steps) {
  o.method = learn::LearnMethod::local_sarsa;
  learn::Learner<double> local(sim, o, seed);
  o.method = learn::LearnMethod::global_sarsa;
  learn::Learner<double> global(sim, o, seed);
  const int S = mdp.num_states(), A = mdp.num_actions(), K = mdp.num_components();
  double M = std::abs(o.initial_q) * K;
  for (auto r : mdp.rewards()) M = std::max(M, std::abs(r) * K);  // |R| <= K max|r_j|
  const double u = 0x1p-53;
  double bound = 2 * K * K * u * M;  // before the first step: only the final summation
  std::vector<double> before(static_cast<std::size_t>(S) * A);
  SarsaLockstep out;
  for (std::int64_t t = 1; t <= steps; ++t) {
    for (int s = 0; s < S; ++s)
      for (int a = 0; a < A; ++a) before[s * A + a] = local.total_q(s, a);
    int la = -1, ga = -1, s2 = -1, ls = -1, gs = -1, lx = -1, gx = -1;
    local.run(1, [&](const learn::StepRecord<double>& r) {
      la = r.next_action, s2 = r.next_state, ls = r.state, lx = r.action;
    });
    global.run(1, [&](const learn::StepRecord<double>& r) {
      ga = r.next_action, gs = r.state, gx = r.action;
    });
    if (ls != gs || lx != gx) {  // the same step from different states or actions: a bug
      out.actions_agree = out.ok = false;
      return out;
    }
    if (la != ga && la >= 0 && ga >= 0) {
      // Both chose a' at s2 with the values before this step's update (Sarsa), where the two
      // tables differed by at most `bound`: a disagreement must be a near tie there.
      const double d = std::abs(before[s2 * A + la] - before[s2 * A + ga]);
      out.diverged = true;
      out.ok = d <= 2 * bound;
      return out;
    }
    if (la != ga) {
      out.actions_agree = out.ok = false;
      return out;
    }
    for (int s = 0; s < S; ++s)
      for (int a = 0; a < A; ++a) {
        M = std::max(M, std::abs(global.Q(0, s, a)));
        for (int j = 0; j < K; ++j) M = std::max(M, std::abs(local.Q(j, s, a)));
      }
    bound = 2 * (static_cast<double>(t) * (10.0 * K + 10 + K * K) + K * K) * u * M;
    for (int s = 0; s < S; ++s)
      for (int a = 0; a < A; ++a) {
        const double d = std::abs(local.total_q(s, a) - global.Q(0, s, a));
        out.worst_ratio = std::max(out.worst_ratio, bound > 0 ? d / bound : (d > 0 ? 1e300 : 0));
        if (d > bound) out.ok = false;
      }
    out.steps = t;
    if (!out.ok) return out;
  }
  return out;
}

}  // namespace qdecomp::testing

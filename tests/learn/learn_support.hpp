#pragma once
// Shared helpers and the named statistical bands of the learner tests (docs/learners.md,
// "How the tests' bands were derived").
#include <cmath>
#include <vector>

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

}  // namespace qdecomp::testing

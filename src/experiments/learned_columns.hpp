#pragma once
/// \file
/// Learned values beside the exact references: multi-seed runs with progress, across-seed
/// means with Student-t 95% confidence intervals, the solver reference each learner should
/// converge to, and the learned greedy policy (majority over seeds). Used by `qdecomp learn`,
/// the learned columns of `qdecomp table dollars-euros` and the convergence part of
/// `qdecomp reproduce` (docs/learners.md, "Learned values on the command line").
///
/// References (the fixed point the theory names for each learner):
///   local-sarsa   Q*_j = Q_j^{pi*}   (paper eq. 4, Theorem 2)
///   local-q       Q~_j               (paper eq. 3, Theorem 1)
///   global-sarsa  Q*                 (eq. 1; global Sarsa with GLIE converges to Q*)
///   global-q      Q*                 (Watkins' Q-learning converges to Q*)
///
/// Confidence interval of the across-seed mean of R runs: mean +- t_{R-1}(0.975) s / sqrt(R),
/// s the sample standard deviation and t the Student-t quantile (Boost.Math). It is a 95%
/// interval for E[estimate after N steps]; the reference lies inside it only when the
/// finite-time bias is small compared with the interval (it need not be: the learners are
/// biased at finite N).
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "qdecomp/experiments/run_file.hpp"
#include "qdecomp/learn/learner.hpp"
#include "qdecomp/learn/runner.hpp"
#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/solvers/certificate.hpp"

namespace qdecomp::experiments {

/// t_{dof}(0.975), the two-sided 95% Student-t quantile (Boost.Math); dof >= 1.
double t_quantile_95(int dof);

/// Across-seed statistics of one quantity.
struct SeedSummary {
  int runs = 0;
  double mean = 0, sd = 0;  ///< sd: sample standard deviation (0 when runs = 1)
  double half_width = 0;    ///< t_{R-1}(0.975) sd / sqrt(R); +inf when runs = 1
  double lo() const { return mean - half_width; }
  double hi() const { return mean + half_width; }
  bool covers(double x) const { return runs >= 2 && std::fabs(mean - x) <= half_width; }
};
/// Mean, sample sd and 95% half-width, summed in the given (run) order.
SeedSummary summarize(std::span<const double> values);

/// The runs (any type with `method` and `seed`) of one method, in their order.
template <class Run>
std::vector<const Run*> runs_of(const std::vector<Run>& runs, learn::LearnMethod m) {
  std::vector<const Run*> out;
  for (const auto& run : runs)
    if (run.method == m) out.push_back(&run);
  return out;
}
/// The methods present, in order of first appearance.
template <class Run>
std::vector<learn::LearnMethod> methods_in(const std::vector<Run>& runs) {
  std::vector<learn::LearnMethod> out;
  for (const auto& run : runs)
    if (std::find(out.begin(), out.end(), run.method) == out.end()) out.push_back(run.method);
  return out;
}
/// Paired per-seed differences get(a) - get(b) of a per-run quantity (seeds present in both;
/// NaN values skipped), with a t-interval.
template <class Run, class Get>
SeedSummary paired(const std::vector<const Run*>& a, const std::vector<const Run*>& b, Get get) {
  std::vector<double> d;
  for (const auto* x : a)
    for (const auto* y : b)
      if (x->seed == y->seed) {
        const double u = get(*x), v = get(*y);
        if (!std::isnan(u) && !std::isnan(v)) d.push_back(u - v);
      }
  return summarize(d);
}

/// The exact reference a learner is compared with (see the file comment), per learned table t
/// (t = component j for local learners, t = 0 = the total for global ones).
struct LearnReference {
  std::string target;  ///< "Q*_j", "Q~_j" or "Q*"
  std::string solver;  ///< "exact rational solver" or "double solver (certified bound ...)"
  int num_states = 0, num_actions = 0, num_tables = 0;
  std::vector<double> q;               ///< [(s * T + t) * A + a], nearest double of the value
  std::vector<std::string> q_text;     ///< same index: exact "p/q" or shortest double
  std::vector<double> bound;           ///< per table: certified |double - exact| (0 when exact)
  std::vector<int> pi_star, pi_tilde;  ///< -1 at terminal states
  std::vector<std::vector<int>> pi_star_tied, pi_tilde_tied;
  /// V*(s) and V^{pi~}(s) = sum_j V_j^{pi~}(s) (the true value of the arbitrated selfish
  /// policy: the limit of local Q's greedy policy), nearest double and exact text ("" and NaN
  /// when pi~ has no value: an improper pi~ at gamma = 1); with their certified bounds.
  std::vector<double> v_star, v_pi_tilde;
  std::vector<std::string> v_star_text, v_pi_tilde_text;
  double v_star_bound = 0, v_pi_tilde_bound = 0;
  std::vector<Certificate> certificates;
  bool converged = true;
  double Q(int t, int s, int a) const {
    return q[(static_cast<std::size_t>(s) * num_tables + t) * num_actions + a];
  }
  const std::string& Q_text(int t, int s, int a) const {
    return q_text[(static_cast<std::size_t>(s) * num_tables + t) * num_actions + a];
  }
};
LearnReference learn_reference(const DecomposedMdp<Rational>& mdp, learn::LearnMethod method);
LearnReference learn_reference(const DecomposedMdp<double>& mdp, learn::LearnMethod method);

/// One reported (state, table, action).
struct LearnedEntry {
  int state = 0, table = 0, action = 0;
  SeedSummary stats;
  double reference = 0;
  std::string reference_text;
  bool inside = false;  ///< the reference lies inside the 95% interval
};
struct LearnedPolicy {
  int state = 0;
  int majority = -1;  ///< most frequent greedy action over seeds (lowest index on ties)
  int agreeing = 0;   ///< seeds whose greedy action is `majority`
  int runs = 0;
  int pi_star = -1, pi_tilde = -1;
};
struct LearnSummary {
  std::vector<LearnedEntry> entries;
  std::vector<LearnedPolicy> policy;
  int inside = 0;  ///< entries whose reference is inside the interval
};

/// The exact value of each run's final greedy policy (issue 27, section 1): pi_r(s) =
/// results[r].greedy[s] at every non-terminal state, evaluated on the model (exact: in
/// rationals, `exact_model`; otherwise in double with a certified bound, `model`), and its
/// total sum_j V_j^{pi_r}(s) at each shown state, beside V* and the limit the theory names for
/// the learner's greedy policy: V^{pi~} for local Q (Theorem 1: its greedy policy tends to
/// pi~), V* for the others. Runs with the same greedy policy share one evaluation.
struct GreedyPolicyValues {
  std::string limit;        ///< "V^pi~" (local-q) or "V*"
  std::string evaluation;   ///< "exact rational evaluation" or "double evaluation (certified ...)"
  std::vector<int> states;  ///< the shown non-terminal states
  /// per shown state: V^{pi_r}(s) over the runs whose policy has a value
  std::vector<SeedSummary> value;
  /// per shown state: runs whose greedy value equals V*(s), and V^{pi~}(s) (exact: equal;
  /// double: within the two certified bounds, i.e. not shown to differ)
  std::vector<int> runs_at_v_star, runs_at_v_pi_tilde;
  std::vector<std::vector<double>> per_run;  ///< [run][shown state]; NaN: improper policy
  int improper_runs = 0;  ///< gamma = 1: runs whose greedy policy is improper (no value)
  /// runs whose policy's evaluation was not certified (no value reported: unchecked)
  int unchecked_runs = 0;
  int distinct_policies = 0;
  double bound = 0;  ///< the largest certified |value - exact| (0 in rationals)
};
GreedyPolicyValues greedy_policy_values(const DecomposedMdp<Rational>* exact_model,
                                        const DecomposedMdp<double>& model,
                                        const LearnReference& ref, learn::LearnMethod method,
                                        const std::vector<learn::LearnResult<double>>& results,
                                        const std::vector<int>& states);

/// Statistics at `states` (every available action, every table), in state, action, table order.
LearnSummary summarize_learners(const std::vector<learn::LearnResult<double>>& results,
                                const LearnReference& ref, const learn::Simulator<double>& sim,
                                const std::vector<int>& states);

}  // namespace qdecomp::experiments

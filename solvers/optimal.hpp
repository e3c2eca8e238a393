#pragma once
/// \file
/// Optimal action values of one reward column r_w = sum_j w_j r_j (paper eq. 1 for the total
/// reward, w = 1; paper eq. 3 -- the selfish fixed point Q~_j -- for w = e_j):
///
///   Q(s,a) = sum_{s'} P(s'|s,a) [ r_w(s,a,s') + gamma max_{a'} Q(s',a') ].
///
/// Methods: Howard policy iteration (exact evaluation each step) and value iteration
/// (Jacobi with Porteus bounds, or Gauss-Seidel), in double; exact policy iteration in
/// rationals. Every double result is certified a posteriori: the interval of T*V - V gives
/// V* within [V + c_lo, V + c_hi] (gamma < 1, solvers/bellman.hpp), so the bound is sound
/// whatever the iteration did.
///
/// Ties. The optimal policy need not be unique. `tied[s]` lists the actions whose certified Q
/// interval overlaps that of the best action (in exact arithmetic: whose Q equals the max);
/// `policy[s]` is chosen from tied[s] by the tie rule, which is named: "lowest-index" (the
/// smallest action index). `policy_certified_optimal` says that every state has exactly one
/// action in tied[s], i.e. the optimal action is proven unique everywhere.
///
/// gamma = 1 (stochastic shortest path convention). Q* is the best value over *proper*
/// policies. Policy iteration starts from a proper policy (found by graph analysis); if it
/// is driven to an improper policy the model violates the SSP assumption and the status is
/// improper_policy. The value equals the optimum over all policies when every improper
/// policy earns -infinity from some state; `ssp_certified` says whether that was proven
/// (every policy proper, or every non-terminal transition's reward r_w negative).
#include <string>
#include <utility>
#include <vector>

#include "mdp/decomposed_mdp.hpp"
#include "solvers/certificate.hpp"
#include "solvers/policy_evaluation.hpp"

namespace qdecomp {

enum class OptimalMethod { policy_iteration, value_iteration };
enum class ValueIterationScheme { jacobi, gauss_seidel };

struct OptimalOptions {
  OptimalMethod method = OptimalMethod::policy_iteration;
  /// Value iteration: Jacobi allows the tight Porteus bounds; Gauss-Seidel uses the
  /// classical gamma/(1-gamma) ||V_k - V_{k-1}|| rule to decide when to certify.
  ValueIterationScheme scheme = ValueIterationScheme::jacobi;
  /// Target certified bound (absolute) for value iteration and iterative evaluations.
  double tolerance = 1e-9;
  /// Policy-iteration steps, or value-iteration sweeps.
  long max_iterations = 100000;
  EvaluationOptions evaluation;
  /// Policy iteration: keep V after every evaluation in OptimalValues::step_values.
  bool record_steps = false;
  void validate() const;
};

template <class Scalar>
struct OptimalValues {
  int num_states = 0, num_actions = 0;
  std::vector<Scalar> q;    ///< q[s*A + a]; 0 for terminal states and unavailable actions
  std::vector<Scalar> v;    ///< v[s]
  std::vector<int> policy;  ///< chosen optimal action (tie rule), -1 at terminal states
  std::vector<std::vector<int>> tied;  ///< per state, the actions tied with the best (see above)
  bool policy_certified_optimal = false;
  bool ssp_certified = true;  ///< gamma = 1 only, see above
  std::string tie_rule = "lowest-index";
  long improvement_steps = 0;  ///< policy-iteration steps taken
  std::vector<std::vector<Scalar>>
      step_values;  ///< V after each policy-iteration step (record_steps)
  /// Wall-clock seconds of the solver's phases, in order (double solver only; for profiling,
  /// e.g. bench/racetrack_solve_bench.cpp).
  std::vector<std::pair<std::string, double>> phase_seconds;
  Certificate certificate;

  const Scalar& Q(int s, int a) const { return q[static_cast<std::size_t>(s) * num_actions + a]; }
  std::vector<int> tied_states() const {
    std::vector<int> out;
    for (int s = 0; s < num_states; ++s)
      if (tied[s].size() > 1) out.push_back(s);
    return out;
  }
};

/// Optimal values of sum_j weights[j] r_j.
OptimalValues<double> solve_optimal(const DecomposedMdp<double>& mdp,
                                    const std::vector<double>& weights,
                                    const OptimalOptions& options = {});
OptimalValues<Rational> solve_optimal(const DecomposedMdp<Rational>& mdp,
                                      const std::vector<Rational>& weights,
                                      const OptimalOptions& options = {});

/// Convenience: the total reward (all weights 1).
inline OptimalValues<double> solve_optimal_total(const DecomposedMdp<double>& mdp,
                                                 const OptimalOptions& o = {}) {
  return solve_optimal(mdp, std::vector<double>(mdp.num_components(), 1.0), o);
}
inline OptimalValues<Rational> solve_optimal_total(const DecomposedMdp<Rational>& mdp,
                                                   const OptimalOptions& o = {}) {
  return solve_optimal(mdp, std::vector<Rational>(mdp.num_components(), Rational(1)), o);
}

}  // namespace qdecomp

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
/// (every policy proper, every non-terminal transition's reward r_w negative, or a shaping
/// potential, see docs/solvers.md).
///
/// gamma = 1, double: V* despite ties (`TieCertificate`). Let pi be the policy evaluated
/// last by policy iteration (not necessarily `policy`, which is chosen from `tied`); the
/// reported V and Q are pi's, certified: |V - V^pi| <= e_V, |Q - Q^pi| <= e_Q (exact model).
/// If the SSP assumption is proven (ssp_certified) and policy iteration converged:
///   0 <= V* - V^pi <= value_gap  (one-sided: the reported V is not shifted),
///   |Q - Q*| <= e_Q + value_gap;  accuracy certified_bound, bound max(e_V, e_Q) + value_gap.
/// value_gap = max_gain * visits_bound (rounded up): max_gain = max_s h(s), h(s) >= max_a
/// Q^pi(s,a) - V^pi(s) a certified gain (0 where every other action is certified worse than
/// pi(s); identical_row_gap for an action whose row is identical to pi(s)'s), and visits_bound
/// a certified bound on the expected visits to the tie states (tie_states of them) of every
/// policy choosing among the actions within a guess Delta_0 of pi(s), all proven proper
/// (expected_visits_bound, solvers/bellman.hpp; Delta_0 is raised at most 5 times). If
/// max_gain = 0 (no ties, or only identical rows in an exact model), value_gap = 0: V^pi = V*.
/// If the visits bound is not proven, the guess is never met, policy iteration did not
/// converge or the SSP assumption is not proven: accuracy `estimated`, candidates empty, and
/// the message says why. Otherwise
///   candidates[s] = { pi(s) } u { a : q_hi(s,a) + value_gap >= q_lo(s,pi(s)) }
/// (q_hi/lo: the reported Q with its certified error) contains pi*(s) for *every* optimal
/// policy pi*, and visits_bound bounds the expected visits of every policy choosing from
/// candidates to the states where candidates[s] != {policy(s)}; optimal_components uses both
/// for Q*_j (solvers/components.hpp). gamma < 1: candidates = tied (Q* is certified directly);
/// visits_bound bounds the discounted visits to those states: 1/(1 - gamma'), gamma rounded up
/// by the representation error, or discounted_visits_bound where a candidate's row may differ.
/// Proof: docs/solvers.md, "Ties: certifying V*, Q* and Q*_j when the optimal action is not
/// unique", paragraphs "V* at gamma = 1" and "gamma < 1".
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/solvers/certificate.hpp"
#include "qdecomp/solvers/policy_evaluation.hpp"

namespace qdecomp {

enum class OptimalMethod { policy_iteration, value_iteration };
/// jacobi: every state from the previous sweep (parallel over states; Porteus/MacQueen
///   extrapolation with stochastic rows). gauss_seidel: in place, states in index order (later
///   states see the new values; serial). topological: the strongly connected components in
///   reverse topological order (graph.hpp, topological_components), each swept in place until
///   its own estimate meets the target, from the final values of the components it reaches.
/// automatic: Jacobi, and after its first 32 sweeps Gauss-Seidel instead if the measured
///   per-sweep rate of the Jacobi estimate over sweeps 16-32 is at least 1 - 2 (1 - gamma)
///   (slow mixing: docs/performance.md, "--method auto: which value-iteration scheme") with at
///   least 32 more sweeps predicted; the certificate's method says which ran.
/// Whatever the scheme, the bound reported is the a-posteriori certificate of the final
/// iterate (Porteus bounds on one Jacobi backup, bellman.hpp): the scheme changes how fast the
/// iterate gets there, never what is proven.
enum class ValueIterationScheme { jacobi, gauss_seidel, topological, automatic };

struct OptimalOptions {
  OptimalMethod method = OptimalMethod::policy_iteration;
  /// Value iteration's scheme (above). Jacobi stops on the Porteus interval's width; the
  /// in-place schemes on the classical gamma/(1-gamma) ||V_k - V_{k-1}|| rule, then certify.
  ValueIterationScheme scheme = ValueIterationScheme::jacobi;
  /// The requested accuracy: target certified bound (absolute) of every value reported, for
  /// value iteration and for every evaluation made on the way (evaluation.tolerance is not
  /// used here). A result whose bound exceeds it has status not_converged (certificate.hpp).
  double tolerance = 1e-9;
  /// Policy-iteration steps, or value-iteration sweeps.
  long max_iterations = 100000;
  EvaluationOptions evaluation;
  /// Policy iteration: keep V after every evaluation in OptimalValues::step_values.
  bool record_steps = false;
  /// Policy iteration: the initial policy (one available action per non-terminal state, e.g.
  /// value iteration's greedy policy), instead of the greedy policy of the immediate rewards;
  /// with gamma = 1 used only if it is proper. Only where the iteration starts changes: the
  /// result is certified by the evaluations as always. Empty: the default start.
  std::vector<int> initial_policy;
  /// selfish_components / selfish_values: initial_policy for component j's problem, if given.
  std::vector<std::vector<int>> initial_component_policies;
  void validate() const;
};

/// What the tie rule proves (double solver; see "V* despite ties" above).
struct TieCertificate {
  /// Per state, a set containing pi*(s) for every optimal policy pi* (empty if not proven).
  /// Rational solver: = tied.
  std::vector<std::vector<int>> candidates;
  /// An upper bound on the expected number of visits to the tie states (candidates[s] !=
  /// {policy[s]}) of every policy that chooses from `candidates` (gamma = 1; infinity if not
  /// proven, or not needed: no candidate whose row differs), or on their discounted visits, at
  /// most 1/(1 - gamma') (gamma < 1).
  double visits_bound = std::numeric_limits<double>::infinity();
  /// gamma = 1: the number of tie states M of the visits bound (those where some action within
  /// Delta_0 of pi(s) is not policy[s]; a superset of candidates[s] != {policy[s]}; see above)
  int tie_states = 0;
  /// gamma = 1: 0 <= V* - V^pi <= value_gap, included in certificate.bound (0 for gamma < 1).
  double value_gap = 0;
  /// gamma = 1: max over states of the bound h(s) on max_a Q^pi(s,a) - V^pi(s).
  double max_gain = 0;
  /// Tied states (tied[s].size() > 1) whose tied actions all have rows identical to that of
  /// policy[s] (identical_rows), and those with a tied action whose row differs.
  int identical_row_states = 0, distinct_row_states = 0;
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
  TieCertificate tie_certificate;
  long improvement_steps = 0;  ///< policy-iteration steps taken
  /// gamma = 1: the number of zero-reward end components collapsed before solving (then the
  /// values are the optimum over all policies, the policy walks inside each component to its
  /// exit, and tie_certificate.candidates is empty: docs/solvers.md, "Zero-reward end
  /// components"); 0 otherwise.
  int collapsed_end_components = 0;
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

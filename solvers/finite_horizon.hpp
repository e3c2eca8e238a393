#pragma once
/// \file
/// Exact finite-horizon (truncated-episode) evaluation of a deterministic policy from a start
/// distribution, with certified error bounds (docs/finite-horizon.md has the full derivation).
///
/// What is computed. An episode starts in s_0 ~ start, follows pi, and stops at the
/// termination time T (the first step at which the state is terminal; T = 0 if s_0 is) or
/// after H steps, whichever comes first; s_stop = s_{min(T, H)}. With d_t the distribution of
/// s_t on the non-terminal states (the mass not yet terminated at step t, m_t = sum_s d_t(s)),
///   d_{t+1}(s') = sum_{s non-terminal} d_t(s) P(s'|s, pi(s))      (forward propagation),
///   G_j      = E[sum_{t < min(T,H)} gamma^t r_j] = sum_{t=0}^{H-1} gamma^t sum_s d_t(s) R_j(s),
///              R_j(s) = sum_{s'} P(s'|s, pi(s)) r_j(s, pi(s), s'),
///   E[min(T, H)] = sum_{t=0}^{H-1} m_t,
///   P(s_stop = z) for a terminal z = start(z) + sum_{t=0}^{H-1} sum_s d_t(s) P(z|s, pi(s)),
///   E[f_k(s_stop)] = sum_{z terminal} P(s_stop = z) f_k(z) + sum_{s non-terminal} d_H(s) f_k(s).
/// This exists for every policy (an improper one too): nothing here needs termination.
/// gamma^t is the discount; with gamma = 1 (the racetrack) G_j is the undiscounted truncated
/// episode return that a test episode of length H measures.
///
/// Algorithm (double). Breadth-first search from the start support over the policy's rows
/// gives the N reachable states, numbered locally in order of discovery, with a local CSR of
/// the policy's rows and, per state, R~_j and A~_j(s) = sum_{s'} P |r_j| (the same
/// propagation of |r| that bounds the reward error). Each step visits the states where d_t is
/// non-zero (a bitmap, in local order), accumulates m_t, sum_s d_t R~_j and sum_s d_t A~_j, and
/// scatters d_t(s) P(.|s) into d_{t+1}; every sum is in long double.
///
/// Certified bound (double), against the exact model the double model was rounded from
/// (representation error rho = mdp.representation_error(), as everywhere in solvers/). All of
/// d_t, P and A are non-negative, so errors are relative: write x~ ~_E x for
/// |x~ - x| <= E x. With u = 2^-63 (the long-double unit roundoff, doubled as in bellman.hpp),
/// D = the largest in-degree and n = the longest row of the local chain, and
/// phi_k = (1+u)^k - 1 (a long-double sum of k non-negative rounded products is ~_{phi_k} the
/// exact sum):
///   d~_0 ~_{e0} d_0,  e0 = |sum start - 1| (rounded up): the start is certified for the given
///                     probabilities and for them normalised to sum 1;
///   d~_t ~_{Theta_t} d_t,  1 + Theta_t = (1 + e0) ((1 + rho)(1 + u)^D)^t;
///   gamma~^t ~_{Omega_t} gamma^t,  1 + Omega_t = ((1 + rho)(1 + u))^t;
///   |R~_j(s) - R_j(s)| <= c_R A_j(s),  A~_j ~_{c_R} A_j,
///                     1 + c_R = (1 + rho)^2 (1 + u)^n (1 + 2^-53)  (stored as doubles).
/// The step-t term X_t = gamma^t sum_s d_t R_j has the exact absolute weight
/// Z_t = gamma^t sum_s d_t A_j >= |X_t|, and (docs/finite-horizon.md, section "Rewards")
///   |X~_t - X_t| <= E_t Z_t <= E_t / (1 - E_t) Z~_t,
///   1 + E_t = (1 + Omega_t)(1 + Theta_t)(1 + c_R)(1 + u)^{N+1};
/// the bound of G_j is sum_t E_t/(1 - E_t) Z~_t plus the rounding of the sum over steps
/// (phi_steps sum_t |X~_t|) and of the final conversion to double. The steps, probabilities and
/// E[f_k] are sums of non-negative terms with envelopes Theta (and the f_k's own relative
/// error final_function_error). Underflow (long double, below 2^-16382) adds absolute errors
/// of at most 2^-16445 per operation, far below 2^-1074 in total even weighted by H max |r|,
/// which the final rounding up of every bound by one ulp of a double covers.
///
/// Truncation (tail_tolerance > 0). Exact mass never grows (up to sigma >= 1, the largest
/// exact row sum, 1 for a stochastic model up to rounding): a unit of exact mass at a state at
/// step t, rem = H - t steps before the horizon, adds at most
///   A-bar_j gamma^t min(rem, 1/(1 - gamma)) sigma^rem  to G_j  (A-bar_j = max_s A_j(s)),
///   rem sigma^rem  to E[min(T, H)],   sigma^rem  to every probability,
///   sigma^rem range f_k + dev max |f_k|  to E[f_k] if counted as stopping where it is
///   (dev = max(sigma^rem - 1, 1 - sigma_lo^rem)), max and range over the reachable states.
/// Two uses, both charged to the bounds with the exact mass (computed / (1 - Theta_t)):
///  - pruning: at step t, mass below tail_tolerance / (2 H |active| max unit cost) at a state
///    is dropped (and counted as stopping there for E[f_k]); all drops together cost at most
///    tail_tolerance / 2 per quantity, usually far less (the actual cost is what is charged);
///  - early stop: after step t, when the drops so far plus all the mass left (<= sigma m-bar_t,
///    m-bar_t the computed m_t over (1 - its envelope)) cost at most tail_tolerance for every
///    quantity (each G_j, the steps, every probability, each E[f_k]), propagation stops; the
///    mass left is counted as stopping where it is for E[f_k].
/// So truncation adds at most tail_tolerance to each bound (K tail_tolerance to total_bound). A
/// computed mass of exactly 0 also ends the propagation (every later term is exactly 0, so the
/// results are those of all H steps).
///
/// Rational. The same propagation in exact arithmetic, all H steps (tail_tolerance ignored;
/// only an exactly zero mass ends it early), exact results, bounds 0. Numbers grow with t
/// (denominators like den^t), so it is meant for small models: above exact_max_states
/// reachable states the status is too_large and no values are returned.
#include <concepts>
#include <utility>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/solvers/certificate.hpp"

namespace qdecomp {

struct HorizonOptions {
  int horizon = 1000;  ///< H >= 1 steps (an episode stops at termination or after H steps)
  /// Early stop: once the probability mass not yet terminated at step t, m_t, makes the
  /// certified tail bound  m_t * sum_{u=t}^{H-1} gamma^u * max_(s in support) sum P |r_j|  (per
  /// component; m_t*(H-t) for steps; m_t * range f_k for each final function) at most
  /// tail_tolerance, stop and add the tail bound to the certified bound. Also the budget of
  /// pruning negligible mass at single states (see the file comment): the truncation adds at
  /// most tail_tolerance to each bound. 0 = never stop early, never prune. Double only (the
  /// Rational evaluation always takes all H steps).
  double tail_tolerance = 1e-12;
  /// Optional state functions f_k (each of size num_states): reports E[f_k(s_stop)], s_stop the
  /// state where the episode stops (the terminal state reached, or the state after H steps).
  /// (The racetrack uses this for the shaping potential, so unshaped return = shaped return -
  /// E[Phi(s_stop)] + E[Phi(s_0)].) The Rational evaluation converts them exactly, unless
  /// given as rationals (the overload with final_state_functions).
  std::vector<std::vector<double>> final_state_functions;
  /// Relative error of every f_k(s) with respect to an exact function it was rounded from
  /// (e.g. 2^-53 for the nearest doubles of a rational potential); 0 = the f_k given are exact.
  /// The final bounds cover it. In [0, 2^-20].
  double final_function_error = 0;
  /// Rational only: refuse (status too_large, no values) above this many reachable states.
  int exact_max_states = 400;

  /// Throws InputError naming the bad field (horizon < 1, tail_tolerance negative or NaN, a
  /// non-finite f_k(s), final_function_error out of range, exact_max_states < 1). The sizes of
  /// the f_k are checked by evaluate_horizon, which knows the model.
  void validate() const;
};

template <class Scalar>
struct HorizonValues {
  int horizon = 0;
  int steps_computed = 0;  ///< steps actually propagated (< horizon after an early stop)
  /// states reachable from the start support under the policy (terminal ones included); for
  /// status too_large, the count at which the search stopped (exact_max_states + 1)
  int reachable_states = 0;
  std::vector<Scalar> component_return;  ///< [j] E[sum_{t<min(T,H)} gamma^t r_j]
  Scalar total_return{0};                ///< sum_j component_return[j]
  Scalar expected_steps{0};              ///< E[min(T, H)]
  Scalar termination_probability{0};     ///< P(T <= H)
  /// [s] P(stop in terminal state s), 0 for non-terminal s (size S)
  std::vector<Scalar> terminal_probability;
  std::vector<Scalar> final_expectation;  ///< [k] E[f_k(s_stop)]
  /// Certified bounds |reported - exact| (double; all 0 for Rational). "exact" = the value in
  /// the exact model the double model was rounded from (mdp.representation_error()), as in
  /// docs/solvers.md.
  std::vector<double> component_bound;
  double total_bound = 0, steps_bound = 0;
  double probability_bound = 0;  ///< for termination_probability and every terminal_probability
  std::vector<double> final_bound;
  /// accuracy certified_bound (double) or exact (Rational); bound = max of the bounds;
  /// iterations = steps_computed; method and message say what was done (early stop, ...).
  /// Status too_large (Rational above exact_max_states): no values (vectors empty).
  Certificate certificate;
};

/// Deterministic policy: policy[s] = action at non-terminal s (ignored at terminal states; every
/// non-terminal state's action is checked, reachable or not).
/// Start distribution: (state, probability) pairs, non-terminal or terminal states allowed,
/// each state at most once, probabilities in (0, 1] summing to 1 (exactly for Rational, within
/// kProbabilitySumTolerance = 1e-12 otherwise). Any gamma in (0, 1] (discount gamma^t).
/// Bad input: InputError naming the argument and the index.
HorizonValues<double> evaluate_horizon(const DecomposedMdp<double>& mdp,
                                       const std::vector<int>& policy,
                                       const std::vector<std::pair<int, double>>& start,
                                       const HorizonOptions& options = {});
HorizonValues<Rational> evaluate_horizon(const DecomposedMdp<Rational>& mdp,
                                         const std::vector<int>& policy,
                                         const std::vector<std::pair<int, Rational>>& start,
                                         const HorizonOptions& options = {});
/// Rational with exact final state functions (options.final_state_functions must then be
/// empty).
HorizonValues<Rational> evaluate_horizon(
    const DecomposedMdp<Rational>& mdp, const std::vector<int>& policy,
    const std::vector<std::pair<int, Rational>>& start, const HorizonOptions& options,
    const std::vector<std::vector<Rational>>& final_state_functions);

/// The uniform distribution over `states` as start pairs (InputError if empty).
std::vector<std::pair<int, double>> uniform_start_double(const std::vector<int>& states);
std::vector<std::pair<int, Rational>> uniform_start_rational(const std::vector<int>& states);

/// Uniform start over a list of distinct states (a std::vector<int>): probability 1/n each (in
/// double the nearest double; the bound covers the exact uniform distribution, see e0 above).
/// A template only so that a braced list {{s, p}, ...} always means (state, probability) pairs.
template <class States>
requires std::same_as<States, std::vector<int>> HorizonValues<double> evaluate_horizon(
    const DecomposedMdp<double>& mdp, const std::vector<int>& policy, const States& start_states,
    const HorizonOptions& options = {}) {
  return evaluate_horizon(mdp, policy, uniform_start_double(start_states), options);
}
template <class States>
requires std::same_as<States, std::vector<int>> HorizonValues<Rational> evaluate_horizon(
    const DecomposedMdp<Rational>& mdp, const std::vector<int>& policy, const States& start_states,
    const HorizonOptions& options = {}) {
  return evaluate_horizon(mdp, policy, uniform_start_rational(start_states), options);
}

}  // namespace qdecomp

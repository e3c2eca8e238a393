#pragma once
/// \file
/// The two reference fixed points of the paper, per reward component.
///
/// optimal_components (paper eq. 4, the limit of local Sarsa):
///   pi* optimal for the total reward r = sum_j r_j (eq. 1), then
///   Q*_j = Q_j^{pi*}:  Q*_j(s,a) = sum_{s'} P(s'|s,a) [ r_j + gamma Q*_j(s', pi*(s')) ],
///   so sum_j Q*_j = Q*. When pi* is not unique, Q*_j depends on the choice: pi* is chosen by
///   the named tie rule ("lowest-index" among the actions tied within the certified error),
///   the tied (s, a) are reported, and range_lo/range_hi give, at each state s and component j,
///   the range of Q*_j(s, a) over the tied optimal actions a at s.
///
/// selfish_components (paper eq. 3, the limit of local Q-learning):
///   Q~_j solves component j's own Bellman optimality equation, as if it controlled every
///   decision; pi~(s) = argmax_a sum_j Q~_j(s,a) (the arbitrated policy, same tie rule, ties
///   within the summed certified errors reported); Q_j^{pi~}, V_j^{pi~} its true per-component
///   value (what local Q-learning really earns); loss(s) = V*(s) - V^{pi~}(s) >= 0.
///   With gamma = 1, pi~ may be improper: then policy_values has status improper_policy and
///   no numbers, and `loss` is empty.
#include <vector>

#include "solvers/optimal.hpp"
#include "solvers/policy_evaluation.hpp"

namespace qdecomp {

template <class Scalar>
struct OptimalComponents {
  OptimalValues<Scalar> total;             ///< Q*, V*, pi* (chosen), ties
  ComponentValues<Scalar> components;      ///< Q*_j = Q_j^{pi*}, V*_j
  std::vector<Scalar> range_lo, range_hi;  ///< [j*S + s]: min/max of Q*_j(s,a) over tied optimal a
  Certificate certificate;                 ///< combined: weakest accuracy, largest bound
};

template <class Scalar>
struct SelfishComponents {
  std::vector<OptimalValues<Scalar>> selfish;  ///< Q~_j, one per component
  std::vector<int> policy;                     ///< pi~, -1 at terminal states
  std::vector<std::vector<int>> tied;          ///< actions tied with the best sum at each state
  ComponentValues<Scalar> policy_values;       ///< Q_j^{pi~}, V_j^{pi~}
  OptimalValues<Scalar> optimal_total;         ///< V*, for the loss
  std::vector<Scalar> loss;                    ///< V*(s) - V^{pi~}(s); empty if pi~ is improper
  Certificate certificate;                     ///< combined

  /// sum_j Q~_j(s, a)
  Scalar selfish_sum(int s, int a) const {
    Scalar t(0);
    for (const auto& c : selfish) t += c.Q(s, a);
    return t;
  }
};

OptimalComponents<double> optimal_components(const DecomposedMdp<double>& mdp,
                                             const OptimalOptions& options = {});
OptimalComponents<Rational> optimal_components(const DecomposedMdp<Rational>& mdp,
                                               const OptimalOptions& options = {});
/// `optimal_total`, if given, is the total problem already solved with the same options (e.g.
/// optimal_components' `total`); it is reused for V* and the loss instead of solved again.
SelfishComponents<double> selfish_components(const DecomposedMdp<double>& mdp,
                                             const OptimalOptions& options = {},
                                             const OptimalValues<double>* optimal_total = nullptr);
SelfishComponents<Rational> selfish_components(
    const DecomposedMdp<Rational>& mdp, const OptimalOptions& options = {},
    const OptimalValues<Rational>* optimal_total = nullptr);

/// Combines certificates: first non-converged status, weakest accuracy, largest bound.
Certificate combine(const Certificate& a, const Certificate& b);

}  // namespace qdecomp

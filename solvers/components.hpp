#pragma once
/// \file
/// The two reference fixed points of the paper, per reward component.
///
/// optimal_components (paper eq. 4, the limit of local Sarsa):
///   pi* optimal for the total reward r = sum_j r_j (eq. 1), then
///   Q*_j = Q_j^{pi*}:  Q*_j(s,a) = sum_{s'} P(s'|s,a) [ r_j + gamma Q*_j(s', pi*(s')) ],
///   so sum_j Q*_j = Q*. When pi* is not unique, Q*_j depends on the choice: the convention is
///   the tie rule "lowest-index" among the *exactly* tied optimal actions (what the rational
///   solver computes). In double the reported Q*_j are those of the chosen policy pi_c
///   (lowest index among the actions tied within the certified error), the tied (s, a) are
///   reported, and range_lo/range_hi give, at each state s and component j, the range of
///   Q*_j(s, a) over the tied actions a at s.
///
///   Certificate with ties (double). With Q_j = components.Q (pi_c's evaluation), e_j its bound
///   (evaluation_bound[j]) and
///     D_j >= max over states s and candidates a in total.tie_certificate.candidates[s] of
///            |Q_j(s,a) - Q_j(s,pi_c(s))| + 2 e_j  (identical_row_gap where the rows of a and
///            pi_c(s) are identical, 0 in an exact model; 0 for a = pi_c(s)),
///   tie_gap[j] = visits_bound D_j (visits_bound = total.tie_certificate.visits_bound), and
///     |components.Q(j,s,a) - Q_j^{pi*}(s,a)|, |components.V(j,s) - V_j^{pi*}(s)|
///        <= components.component_bound[j] = e_j + tie_gap[j]
///   for *every* optimal policy pi* (proper, see optimal.hpp), in particular the lowest-index
///   convention, which double arithmetic cannot decide. It is large when tied actions
///   genuinely differ in their components (then distinct_candidate_states > 0 and the message
///   says so); with no candidates besides pi_c (or only identical rows in an exact model) it is
///   the evaluation bound. If the candidates are not proven (total estimated), or a needed
///   visits bound is not, the accuracy is `estimated` (component_bound infinite).
///   Proof: docs/solvers.md, "Ties: certifying V*, Q* and Q*_j when the optimal action is not
///   unique", paragraphs "Q*_j = Q_j^{pi*} (optimal_components)" and "gamma < 1".
///
///   One component (K = 1). r_1 = r, so Q_1^pi = Q^pi for every policy and Q*_1 = Q* for
///   every optimal policy, whichever the tie rule picks: Q*'s values and certificate are also
///   Q*_1's. So when Q* is certified, `components` is Q*'s values with Q*'s bound and no
///   evaluation of pi* is made (no tie gap: tie_gap = {0}; the message says so); otherwise
///   pi*'s evaluation as for K >= 2.
///
/// selfish_components (paper eq. 3, the limit of local Q-learning):
///   Q~_j solves component j's own Bellman optimality equation, as if it controlled every
///   decision; pi~(s) = argmax_a sum_j Q~_j(s,a) (the arbitrated policy, same tie rule, ties
///   within the summed certified errors reported); Q_j^{pi~}, V_j^{pi~} its true per-component
///   value (what local Q-learning really earns); loss(s) = V*(s) - V^{pi~}(s) >= 0.
///   With gamma = 1, pi~ may be improper: then policy_values has status improper_policy and
///   no numbers, and `loss` is empty.
///
///   Ties of pi~ (double). pi~ is defined by the exact sums with the lowest-index rule; the
///   double solver chooses from `tied` (sums within their certified errors, with rounding),
///   which contains the exact pi~(s) when every Q~_j is certified. pi~ is not optimal for anything,
///   so no optimality argument applies, but the same identity bounds V_j of the exact pi~
///   against the evaluated pi~: every policy choosing from `tied` is proven proper, visiting
///   the states with several tied actions at most visits_bound times in expectation
///   (expected_visits_bound; for gamma < 1 the discounted visits, discounted_visits_bound, at
///   most 1/(1 - gamma')), and policy_values.component_bound[j] = e_j + tie_gap[j], tie_gap[j] =
///   visits_bound D_j, D_j as above over `tied`. Without that proof (a policy choosing among
///   tied actions may be improper), the accuracy is `estimated`.
///   Proof: docs/solvers.md, "Selfish components", paragraph "Ties of pi~".
#include <limits>
#include <string>
#include <vector>

#include "qdecomp/solvers/optimal.hpp"
#include "qdecomp/solvers/policy_evaluation.hpp"

namespace qdecomp {

template <class Scalar>
struct OptimalComponents {
  OptimalValues<Scalar> total;             ///< Q*, V*, pi* (chosen), ties
  ComponentValues<Scalar> components;      ///< Q*_j = Q_j^{pi*}, V*_j
  std::vector<Scalar> range_lo, range_hi;  ///< [j*S + s]: min/max of Q*_j(s,a) over tied optimal a
  /// components.component_bound[j] (double) bounds |components.Q(j,s,a) - Q*_j(s,a)| and
  /// |components.V(j,s) - V*_j(s)| for *every* optimal pi* (see above): the evaluation's own
  /// bound (kept in evaluation_bound) plus tie_gap[j]; components.certificate says the same.
  /// If the optimal actions are not pinned down, component_bound is infinite and the accuracy
  /// `estimated`. Empty in rationals (the values are exact).
  std::vector<double> evaluation_bound, tie_gap;
  /// Double: states where some candidate optimal action's row differs from pi_c's.
  int distinct_candidate_states = 0;
  Certificate certificate;  ///< combined: weakest accuracy, largest bound
};

template <class Scalar>
struct SelfishComponents {
  std::vector<OptimalValues<Scalar>> selfish;  ///< Q~_j, one per component
  std::vector<int> policy;                     ///< pi~, -1 at terminal states
  std::vector<std::vector<int>> tied;          ///< actions tied with the best sum at each state
  /// "lowest-index"; at gamma = 1, if that policy is improper, the choice among the tied
  /// actions of proper_policy (src/mdp/graph.hpp), proper wherever some choice among them is
  std::string tie_rule = "lowest-index";
  ComponentValues<Scalar> policy_values;  ///< Q_j^{pi~}, V_j^{pi~}
  OptimalValues<Scalar> optimal_total;    ///< V*, for the loss
  std::vector<Scalar> loss;               ///< V*(s) - V^{pi~}(s); empty if pi~ is improper
  /// policy_values.component_bound[j] (double) bounds |policy_values - V_j, Q_j of the exact
  /// pi~| (see above): the evaluation's own bound (evaluation_bound) plus tie_gap[j]; infinite
  /// (accuracy `estimated`) if not proven. Empty in rationals.
  std::vector<double> evaluation_bound, tie_gap;
  double visits_bound = std::numeric_limits<double>::infinity();  ///< for the policies on `tied`
  int distinct_tied_states = 0;  ///< states where a tied action's row differs from pi~'s
  Certificate certificate;       ///< combined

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

/// The first part of selfish_components alone: Q~_j (each certified) and pi~ with its ties and
/// tie rule; no evaluation of pi~, no loss (policy_values, optimal_total and loss are empty).
/// For callers that need only the fixed point and the arbitrated policy (qdecomp check).
SelfishComponents<double> selfish_values(const DecomposedMdp<double>& mdp,
                                         const OptimalOptions& options = {});

/// Both references of a model.
struct AllReferences {
  OptimalComponents<double> optimal;
  SelfishComponents<double> selfish;
};
/// Bitwise `optimal = optimal_components(mdp, options)` and `selfish = selfish_components(mdp,
/// options, &optimal.total)`. With solver_threads() >= 2 the independent solves run side by
/// side on up to solver_threads() threads: each Q~_j, then the total problem, and, as their
/// inputs are ready, pi~'s arbitration and evaluation and Q*_j's evaluation. Each is the serial
/// computation (its solver loops on its own thread: SerialLoopsHere), so nothing depends on
/// the thread count or on which finishes first (tests/solvers/parallel_test.cpp).
AllReferences all_references(const DecomposedMdp<double>& mdp, const OptimalOptions& options = {});

/// Combines certificates: first non-converged status, weakest accuracy, largest bound.
Certificate combine(const Certificate& a, const Certificate& b);

}  // namespace qdecomp

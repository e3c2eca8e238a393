#pragma once
/// \file
/// Closed forms for the dollars-and-euros world (paper Figure 1, Sections 1, 3.1.2, 3.2.2),
/// derived by hand (docs/worlds/dollars-euros.md) and written once over a generic scalar T
/// (double, mpq_class, GiNaC::ex), so that proofs/ checks the very formulas the tests use.
///
/// World. One decision state s0, three absorbing terminals S_L, S_U, S_R (value 0). A movement
/// action a in {Left, Up, Right} succeeds with probability 1 - eps and then pays r_j(a) on the
/// transition into its terminal; with probability eps it fails, pays 0 and the agent is back in
/// s0. NoOp stays in s0 and pays 0. Components j in {dollars, euros}:
///   r_d(Left) = L, r_d(Up) = U_d, r_d(Right) = 0;  r_e(Left) = 0, r_e(Up) = U_e, r_e(Right) = R
/// (paper: L = R = 1, U_d = U_e = 3/5). Domain: eps in [0, 1], gamma in (0, 1); then
/// 1 - eps*gamma > 0 and every formula below is a rational function without poles.
///
/// Every value function of this world has the same shape. If c_j is the value of component j
/// at s0 under the continuation policy (selfish: c_j = V~_j; policy b: c_j = V_j^b), then
///   Q_j(s0, a)    = (1 - eps) r_j(a) + eps*gamma*c_j     (a a movement action)
///   Q_j(s0, NoOp) = gamma*c_j.
/// Fixed points (derivations in docs/worlds/dollars-euros.md):
///   V~_j   = (1 - eps) m_j / (1 - eps*gamma),  m_j = max(0, max_a r_j(a))      (eq. 3)
///   V_j^b  = (1 - eps) r_j(b) / (1 - eps*gamma) for a movement b;  V_j^NoOp = 0
///   V*     = (1 - eps) r+ / (1 - eps*gamma),   r+ = max(0, max_a sum_j r_j(a))   (eq. 1)
///   Q*_j   = Q_j^{pi*} with pi*(s0) the tie-broken argmax of Q*(s0, .)         (eq. 4)
/// Selfish NoOp region (eps < 1): with M = m_d + m_e,
///   Q~(s0,NoOp) - Q~(s0,a) = (1-eps) [gamma((1-eps) M + eps r(a)) - r(a)] / (1 - eps*gamma),
/// so NoOp is the unique selfish argmax iff eps < 1 and gamma > g(eps) where
///   g(eps) = r_max / ((1 - eps) M + eps r_max), r_max = max_a r(a) over moves (paper: 3 / (5 - 2
///   eps)).
///
/// Tie rule (named): argmax sets are returned in full (ActionSet); the single action chosen
/// is the lowest index in the order Left < Up < Right < NoOp ("first in declaration order").
///
/// Comparisons go through ScalarOrder<T>::less. For double and mpq_class it is operator<.
/// For GiNaC::ex (specialisation below, active when <ginac/ginac.h> is included first) it is
/// defined only when the difference evaluates to a real number and throws std::domain_error
/// otherwise: the argmax / region / max functions need numeric arguments, while the value
/// formulas (selfish_q, policy_q, ...) are symbolic in eps and gamma as long as the reward
/// parameters are numbers (m_j and r+ are maxima over rewards only).
#include <array>
#include <bit>
#include <stdexcept>
#include <string>

namespace qdecomp::analytic {

/// Order of a scalar type, the single customisation point for comparisons.
template <class T>
struct ScalarOrder {
  static bool less(const T& a, const T& b) { return a < b; }
};

#if defined(GINACLIB_MAJOR_VERSION)
template <>
struct ScalarOrder<GiNaC::ex> {
  static bool less(const GiNaC::ex& a, const GiNaC::ex& b) {
    const GiNaC::ex d = (b - a).normal();
    if (!GiNaC::is_a<GiNaC::numeric>(d) || !GiNaC::ex_to<GiNaC::numeric>(d).is_real())
      throw std::domain_error("ScalarOrder<GiNaC::ex>: cannot compare non-numeric expressions");
    return GiNaC::ex_to<GiNaC::numeric>(d).is_positive();
  }
};
#endif

namespace dollars_euros {

enum class Action : int { Left = 0, Up = 1, Right = 2, NoOp = 3 };
inline constexpr std::array<Action, 4> kActions = {Action::Left, Action::Up, Action::Right,
                                                   Action::NoOp};
inline constexpr std::array<Action, 3> kMoves = {Action::Left, Action::Up, Action::Right};
enum class Component : int { Dollars = 0, Euros = 1 };
inline constexpr std::array<Component, 2> kComponents = {Component::Dollars, Component::Euros};

inline const char* action_name(Action a) {
  switch (a) {
    case Action::Left:
      return "Left";
    case Action::Up:
      return "Up";
    case Action::Right:
      return "Right";
    case Action::NoOp:
      return "NoOp";
  }
  return "?";
}
inline const char* component_name(Component j) {
  return j == Component::Dollars ? "dollars" : "euros";
}

/// A set of actions (the argmax, with all ties).
struct ActionSet {
  unsigned bits = 0;
  bool contains(Action a) const { return (bits >> static_cast<int>(a)) & 1u; }
  void insert(Action a) { bits |= 1u << static_cast<int>(a); }
  int size() const { return std::popcount(bits); }
  bool operator==(const ActionSet&) const = default;
  /// The tie rule: lowest index in the order Left < Up < Right < NoOp. Requires non-empty.
  Action first() const {
    for (Action a : kActions)
      if (contains(a)) return a;
    throw std::logic_error("ActionSet::first: empty set");
  }
  std::string str() const {
    std::string s = "{";
    for (Action a : kActions)
      if (contains(a)) s += std::string(s.size() > 1 ? "," : "") + action_name(a);
    return s + "}";
  }
};

/// Parameters. Defaults are the paper's rewards, built exactly (3/5, not the double 0.6).
/// epsilon and gamma have no defaults here (the paper gives none).
template <class T>
struct DollarsEurosParams {
  T epsilon, gamma;
  T left_dollars = T(1);
  T up_dollars = T(3) / T(5);
  T up_euros = T(3) / T(5);
  T right_euros = T(1);
};

template <class T>
T max_of(const T& a, const T& b) {
  return ScalarOrder<T>::less(a, b) ? b : a;
}

/// r_j(a): the reward of component j paid when movement a succeeds (0 for NoOp).
template <class T>
T reward(const DollarsEurosParams<T>& p, Component j, Action a) {
  const bool d = j == Component::Dollars;
  switch (a) {
    case Action::Left:
      return d ? p.left_dollars : T(0);
    case Action::Up:
      return d ? p.up_dollars : p.up_euros;
    case Action::Right:
      return d ? T(0) : p.right_euros;
    case Action::NoOp:
      return T(0);
  }
  return T(0);
}

/// r(a) = r_d(a) + r_e(a).
template <class T>
T total_reward(const DollarsEurosParams<T>& p, Action a) {
  return T(reward(p, Component::Dollars, a) + reward(p, Component::Euros, a));
}

/// m_j = max(0, max over movements of r_j(a)): the best one-step reward of component j
/// (0 = staying forever). Paper: m_d = m_e = 1.
template <class T>
T best_component_reward(const DollarsEurosParams<T>& p, Component j) {
  T m = T(0);
  for (Action a : kMoves) m = max_of(m, reward(p, j, a));
  return m;
}

/// r+ = max(0, max over movements of r(a)). Paper: 6/5 (Up).
template <class T>
T best_total_reward(const DollarsEurosParams<T>& p) {
  T m = T(0);
  for (Action a : kMoves) m = max_of(m, total_reward(p, a));
  return m;
}

/// max over movements of r(a), not clamped at 0 (the NoOp region compares NoOp with moves).
template <class T>
T best_move_reward(const DollarsEurosParams<T>& p) {
  T m = total_reward(p, Action::Left);
  for (Action a : kMoves) m = max_of(m, total_reward(p, a));
  return m;
}

/// Q_j(s0, a) when the continuation value of component j at s0 is c.
template <class T>
T q_with_continuation(const DollarsEurosParams<T>& p, Component j, Action a, const T& c) {
  if (a == Action::NoOp) return T(p.gamma * c);
  return T((T(1) - p.epsilon) * reward(p, j, a) + p.epsilon * p.gamma * c);
}

// ---------------------------------------------------------------- selfish (eq. 3) --------

/// V~_j(s0) = max_a Q~_j(s0, a) = (1 - eps) m_j / (1 - eps gamma).
template <class T>
T selfish_value(const DollarsEurosParams<T>& p, Component j) {
  return T((T(1) - p.epsilon) * best_component_reward(p, j) / (T(1) - p.epsilon * p.gamma));
}

/// Q~_j(s0, a), the fixed point of eq. (3). Paper's rewards, dollars:
///   Left (1-eps)/(1-eps g), Up (1-eps)(3/5 + eps g/(1-eps g)), Right eps g (1-eps)/(1-eps g),
///   NoOp g (1-eps)/(1-eps g).
template <class T>
T selfish_q(const DollarsEurosParams<T>& p, Component j, Action a) {
  return q_with_continuation(p, j, a, selfish_value(p, j));
}

/// Q~(s0, a) = sum_j Q~_j(s0, a), what the selfish arbitrator maximises.
template <class T>
T selfish_sum(const DollarsEurosParams<T>& p, Action a) {
  return T(selfish_q(p, Component::Dollars, a) + selfish_q(p, Component::Euros, a));
}

// ---------------------------------------------------------------- fixed policies ---------

/// V_j^b(s0) for the stationary policy pi(s0) = b.
template <class T>
T policy_value(const DollarsEurosParams<T>& p, Component j, Action b) {
  if (b == Action::NoOp) return T(0);
  return T((T(1) - p.epsilon) * reward(p, j, b) / (T(1) - p.epsilon * p.gamma));
}

/// Q_j^b(s0, a) for the stationary policy pi(s0) = b (eq. 4 with pi* replaced by b).
template <class T>
T policy_q(const DollarsEurosParams<T>& p, Component j, Action b, Action a) {
  return q_with_continuation(p, j, a, policy_value(p, j, b));
}

template <class T>
T policy_total_value(const DollarsEurosParams<T>& p, Action b) {
  return T(policy_value(p, Component::Dollars, b) + policy_value(p, Component::Euros, b));
}

// ---------------------------------------------------------------- optimal (eq. 1, 4) -----

/// V*(s0) = (1 - eps) r+ / (1 - eps gamma). Paper: (6/5)(1-eps)/(1-eps g).
template <class T>
T optimal_value(const DollarsEurosParams<T>& p) {
  return T((T(1) - p.epsilon) * best_total_reward(p) / (T(1) - p.epsilon * p.gamma));
}

/// Q*(s0, a) = sum_j Q*_j(s0, a), the fixed point of eq. (1).
template <class T>
T optimal_q(const DollarsEurosParams<T>& p, Action a) {
  const T v = optimal_value(p);
  if (a == Action::NoOp) return T(p.gamma * v);
  return T((T(1) - p.epsilon) * total_reward(p, a) + p.epsilon * p.gamma * v);
}

template <class T, class F>
ActionSet argmax_set(F&& value) {
  std::array<T, 4> q;
  for (Action a : kActions) q[static_cast<int>(a)] = value(a);
  T best = q[0];
  for (const T& x : q) best = max_of(best, x);
  ActionSet s;
  for (Action a : kActions)
    if (!ScalarOrder<T>::less(q[static_cast<int>(a)], best)) s.insert(a);
  return s;
}

/// argmax_a Q*(s0, a), all ties. Paper's rewards: {Up} for eps < 1, everything for eps = 1.
template <class T>
ActionSet optimal_action_set(const DollarsEurosParams<T>& p) {
  return argmax_set<T>([&](Action a) { return optimal_q(p, a); });
}

/// pi*(s0) with the tie rule (lowest index).
template <class T>
Action pi_star(const DollarsEurosParams<T>& p) {
  return optimal_action_set(p).first();
}

/// Q*_j(s0, a) = Q_j^{pi*}(s0, a) (eq. 4) for the tie-broken pi*. Paper's rewards, dollars:
///   Left (1-eps) + (3/5) g eps (1-eps)/(1-g eps), Up (3/5)(1-eps)/(1-g eps),
///   Right (3/5) g eps (1-eps)/(1-g eps), NoOp (3/5) g (1-eps)/(1-g eps).
template <class T>
T component_optimal_q(const DollarsEurosParams<T>& p, Component j, Action a) {
  return policy_q(p, j, pi_star(p), a);
}

/// Same, with pi*(s0) = b given (for symbolic eps, gamma where pi* cannot be computed).
template <class T>
T component_optimal_q_given(const DollarsEurosParams<T>& p, Component j, Action b, Action a) {
  return policy_q(p, j, b, a);
}

// ---------------------------------------------------------------- selfish arbitration ----

/// argmax_a sum_j Q~_j(s0, a), all ties.
template <class T>
ActionSet selfish_action_set(const DollarsEurosParams<T>& p) {
  return argmax_set<T>([&](Action a) { return selfish_sum(p, a); });
}

/// pi~(s0) with the tie rule (lowest index): on the boundary gamma = g(eps) the tie
/// {Up, NoOp} resolves to Up; at eps = 1 every action ties and Left is chosen.
template <class T>
Action pi_tilde(const DollarsEurosParams<T>& p) {
  return selfish_action_set(p).first();
}

/// The true value V_j^{pi~}(s0) of the selfish policy for component j.
template <class T>
T selfish_policy_value(const DollarsEurosParams<T>& p, Component j) {
  return policy_value(p, j, pi_tilde(p));
}

/// V*(s0) - V^{pi~}(s0) >= 0. Paper's rewards: (6/5)(1-eps)/(1-eps g) inside the NoOp region,
/// 0 outside it (there pi~ = Up = pi*).
template <class T>
T selfish_loss(const DollarsEurosParams<T>& p) {
  return T(optimal_value(p) - policy_total_value(p, pi_tilde(p)));
}

// ---------------------------------------------------------------- NoOp region ------------

/// The sign-carrying factor of Q~(s0,NoOp) - Q~(s0,a) for a movement a:
///   Q~(NoOp) - Q~(a) = (1 - eps) * noop_margin(p, a) / (1 - eps gamma),
///   noop_margin(p, a) = gamma ((1 - eps) M + eps r(a)) - r(a),   M = m_d + m_e.
template <class T>
T noop_margin(const DollarsEurosParams<T>& p, Action a) {
  const T M =
      T(best_component_reward(p, Component::Dollars) + best_component_reward(p, Component::Euros));
  const T r = total_reward(p, a);
  return T(p.gamma * ((T(1) - p.epsilon) * M + p.epsilon * r) - r);
}

/// Boundary of NoOp against movement a: gamma_a(eps) = r(a) / ((1 - eps) M + eps r(a)).
/// Paper's rewards: Left, Right 1/(2 - eps); Up 3/(5 - 2 eps). Precondition: denominator
/// non-zero (true for the paper's rewards on eps in [0, 1]). p.gamma is ignored.
template <class T>
T noop_boundary_vs(const DollarsEurosParams<T>& p, Action a) {
  const T M =
      T(best_component_reward(p, Component::Dollars) + best_component_reward(p, Component::Euros));
  const T r = total_reward(p, a);
  return T(r / ((T(1) - p.epsilon) * M + p.epsilon * r));
}

/// The boundary curve of the selfish-NoOp region: g(eps) = r_max / ((1 - eps) M + eps r_max)
/// with r_max = max_a r(a) over movements; it is the largest gamma_a, because noop_margin is
/// decreasing in r(a) (its coefficient gamma eps - 1 is negative). Paper's rewards:
/// 3 / (5 - 2 eps), from 3/5 at eps = 0 to 1 at eps = 1. Precondition: (1-eps) M + eps r_max
/// > 0 (true when r_max > 0 and rewards are non-negative). p.gamma is ignored.
template <class T>
T noop_boundary_gamma(const DollarsEurosParams<T>& p) {
  const T M =
      T(best_component_reward(p, Component::Dollars) + best_component_reward(p, Component::Euros));
  const T r = best_move_reward(p);
  return T(r / ((T(1) - p.epsilon) * M + p.epsilon * r));
}

/// Closed-form membership: pi~(s0) = NoOp uniquely (strict region) iff
///   eps < 1 and gamma ((1 - eps) M + eps r_max) > r_max   (r_max over movements, unclamped),
/// since NoOp beats every move iff it beats the move with the largest r(a).
/// On equality with eps < 1, NoOp ties with the best movement; at
/// eps = 1 all four actions tie at 0.
template <class T>
bool in_noop_region(const DollarsEurosParams<T>& p) {
  using O = ScalarOrder<T>;
  if (!O::less(p.epsilon, T(1))) return false;
  const T M =
      T(best_component_reward(p, Component::Dollars) + best_component_reward(p, Component::Euros));
  const T r = best_move_reward(p);
  return O::less(r, T(p.gamma * ((T(1) - p.epsilon) * M + p.epsilon * r)));
}

}  // namespace dollars_euros
}  // namespace qdecomp::analytic

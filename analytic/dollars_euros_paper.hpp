#pragma once
/// \file
/// The paper's printed formulas for the dollars-and-euros world, transcribed ONCE, exactly as
/// printed (Russell & Zimdars 2003, Sections 3.1.2 and 3.2.2), over a generic scalar T
/// (double, mpq_class, GiNaC::ex). These are the paper's claims, NOT correct values: several
/// are wrong (docs/errata.md E1, E2, E4, E5). The correct closed forms are in
/// analytic/dollars_euros.hpp. Users: proofs/dollars_euros_paper_check.cpp (symbolic verdicts)
/// and the `qdecomp table dollars-euros` column "paper" (src/experiments/dollars_euros_table).
///
/// Conventions of the transcription:
///  * only the FINAL printed line of each display is transcribed here (the intermediate lines
///    such as "gamma Q~_d(s0,Left)" or "((1-eps)+eps)/(1-eps gamma)" are checked in the proof
///    program itself);
///  * "0.6" is the exact decimal 3/5;
///  * the printed formulas hold only for the paper's rewards (L = R = 1, U_d = U_e = 0.6);
///  * Q~_e is not printed: the paper says "The values are symmetric for Q~_e, with the optimal
///    action for Q~_e from s0 being Right", which we read as Q~_e(Left) = Q~_d(Right),
///    Q~_e(Right) = Q~_d(Left), Q~_e(Up) = Q~_d(Up), Q~_e(NoOp) = Q~_d(NoOp);
///  * Q~(s0, Up) and the sums Q*(s0, a) are never printed: std::nullopt ("prints nothing").
///
/// Printed text (Section 3.1.2), final lines:
///   Q~_d(s0,Left)  = (1-eps)/(1-gamma eps)
///   Q~_d(s0,NoOp)  = (1-eps) gamma/(1-eps gamma)
///   Q~_d(s0,Right) = gamma eps (1-eps)/(1-eps gamma)
///   Q~_d(s0,Up)    = (1-eps)(0.6 + gamma eps (1-eps)/(1-eps gamma))          [wrong, E1]
///   Q~(s0,Left)    = 1/(1-eps gamma) = Q~(s0,Right)                           [wrong, E2]
///   Q~(s0,NoOp)    = 2(1-eps) gamma/(1-eps gamma)
///   "When the discount factor is sufficiently large (gamma > 0.5), the sum of selfish
///    action-value estimates indicate that the agent is better off doing nothing"   [wrong, E3]
/// Printed text (Section 3.2.2):
///   Q*_d(s0,Left)  = Q*_e(s0,Right) = (1-eps) + 0.6 gamma eps (1-eps)/(1-gamma eps)
///   Q*_d(s0,Right) = Q*_e(s0,Left)  = 0.6 gamma eps (1-eps)/(1-gamma eps)
///   Q*_d(s0,Up)    = Q*_e(s0,Up)    = 0.6 eps/(1-gamma eps)                   [wrong, E4]
///   Q*_d(s0,NoOp)  = Q*_e(s0,NoOp)  = 0.6 gamma eps (1-eps)/(1-gamma eps)     [wrong, E5]
///   "The optimal policy is to choose Up from s0"; "Up is optimal for all eps in [0,1] and all
///    gamma in (0,1)".
#include <optional>
#include <string>

#include "qdecomp/analytic/dollars_euros.hpp"

namespace qdecomp::analytic::dollars_euros::paper {

/// The paper's "0.6", read as the exact decimal 3/5.
template <class T>
T point_six() {
  return T(T(3) / T(5));
}

// ------------------------------------------------------------ Section 3.1.2, dollars

template <class T>
T selfish_dollars_left(const T& eps, const T& gamma) {
  return T((T(1) - eps) / (T(1) - gamma * eps));
}
template <class T>
T selfish_dollars_noop(const T& eps, const T& gamma) {
  return T((T(1) - eps) * gamma / (T(1) - eps * gamma));
}
template <class T>
T selfish_dollars_right(const T& eps, const T& gamma) {
  return T(gamma * eps * (T(1) - eps) / (T(1) - eps * gamma));
}
template <class T>
T selfish_dollars_up(const T& eps, const T& gamma) {
  return T((T(1) - eps) * (point_six<T>() + gamma * eps * (T(1) - eps) / (T(1) - eps * gamma)));
}

/// Q~_j(s0, a) as printed (dollars) or by the printed symmetry (euros). Always printed.
template <class T>
T selfish_q(Component j, Action a, const T& eps, const T& gamma) {
  // the symmetry Left <-> Right maps the euros values onto the printed dollars values
  if (j == Component::Euros) {
    if (a == Action::Left)
      a = Action::Right;
    else if (a == Action::Right)
      a = Action::Left;
  }
  switch (a) {
    case Action::Left:
      return selfish_dollars_left(eps, gamma);
    case Action::Up:
      return selfish_dollars_up(eps, gamma);
    case Action::Right:
      return selfish_dollars_right(eps, gamma);
    case Action::NoOp:
      return selfish_dollars_noop(eps, gamma);
  }
  throw std::logic_error("paper::selfish_q: bad action");
}

/// Q~(s0, Left) = Q~(s0, Right) = 1/(1-eps gamma), as printed (final line).
template <class T>
T selfish_sum_left_right(const T& eps, const T& gamma) {
  return T(T(1) / (T(1) - eps * gamma));
}
/// Q~(s0, NoOp) = 2(1-eps) gamma/(1-eps gamma), as printed.
template <class T>
T selfish_sum_noop(const T& eps, const T& gamma) {
  return T(T(2) * (T(1) - eps) * gamma / (T(1) - eps * gamma));
}

/// Q~(s0, a) as printed; Up is never printed (nullopt).
template <class T>
std::optional<T> selfish_sum(Action a, const T& eps, const T& gamma) {
  switch (a) {
    case Action::Left:
    case Action::Right:
      return selfish_sum_left_right(eps, gamma);
    case Action::NoOp:
      return selfish_sum_noop(eps, gamma);
    case Action::Up:
      return std::nullopt;
  }
  return std::nullopt;
}

/// The stated NoOp region: "sufficiently large (gamma > 0.5)". The paper states no condition
/// on eps; read as: gamma > 1/2 => the selfish arbitrator (strictly) prefers NoOp.
template <class T>
bool states_selfish_noop(const T& gamma) {
  return ScalarOrder<T>::less(T(T(1) / T(2)), gamma);
}

/// The paper's threshold on gamma, 0.5 (for plotting).
template <class T>
T stated_noop_threshold() {
  return T(T(1) / T(2));
}

// ------------------------------------------------------------ Section 3.2.2

template <class T>
T optimal_own_best(const T& eps, const T& gamma) {  // Q*_d(Left) = Q*_e(Right)
  return T((T(1) - eps) + point_six<T>() * gamma * eps * (T(1) - eps) / (T(1) - gamma * eps));
}
template <class T>
T optimal_other_best(const T& eps, const T& gamma) {  // Q*_d(Right) = Q*_e(Left)
  return T(point_six<T>() * gamma * eps * (T(1) - eps) / (T(1) - gamma * eps));
}
template <class T>
T optimal_up(const T& eps, const T& gamma) {  // Q*_d(Up) = Q*_e(Up)
  return T(point_six<T>() * eps / (T(1) - gamma * eps));
}
template <class T>
T optimal_noop(const T& eps, const T& gamma) {  // Q*_d(NoOp) = Q*_e(NoOp)
  return T(point_six<T>() * gamma * eps * (T(1) - eps) / (T(1) - gamma * eps));
}

/// Q*_j(s0, a) as printed (both components are printed, by the stated equalities).
template <class T>
T optimal_q(Component j, Action a, const T& eps, const T& gamma) {
  const bool d = j == Component::Dollars;
  switch (a) {
    case Action::Left:
      return d ? optimal_own_best(eps, gamma) : optimal_other_best(eps, gamma);
    case Action::Right:
      return d ? optimal_other_best(eps, gamma) : optimal_own_best(eps, gamma);
    case Action::Up:
      return optimal_up(eps, gamma);
    case Action::NoOp:
      return optimal_noop(eps, gamma);
  }
  throw std::logic_error("paper::optimal_q: bad action");
}

/// The stated optimal action: "The optimal policy is to choose Up from s0" (for all eps in
/// [0,1] and gamma in (0,1)).
inline constexpr Action kStatedOptimalAction = Action::Up;

/// The printed text of each transcribed formula (for tables and reports).
inline std::string selfish_q_text(Component j, Action a) {
  const bool d = j == Component::Dollars;
  const char* sym = d ? "" : " (by the printed symmetry)";
  switch (a) {
    case Action::Left:
      return d ? "(1-eps)/(1-gamma eps)" : std::string("gamma eps (1-eps)/(1-eps gamma)") + sym;
    case Action::Right:
      return d ? "gamma eps (1-eps)/(1-eps gamma)" : std::string("(1-eps)/(1-gamma eps)") + sym;
    case Action::Up:
      return std::string("(1-eps)(0.6 + gamma eps (1-eps)/(1-eps gamma))") + sym;
    case Action::NoOp:
      return std::string("(1-eps) gamma/(1-eps gamma)") + sym;
  }
  return "";
}
inline std::string selfish_sum_text(Action a) {
  switch (a) {
    case Action::Left:
    case Action::Right:
      return "1/(1-eps gamma)";
    case Action::NoOp:
      return "2(1-eps) gamma/(1-eps gamma)";
    case Action::Up:
      return "";
  }
  return "";
}
inline std::string optimal_q_text(Component j, Action a) {
  const bool d = j == Component::Dollars;
  switch (a) {
    case Action::Left:
      return d ? "(1-eps) + 0.6 gamma eps (1-eps)/(1-gamma eps)"
               : "0.6 gamma eps (1-eps)/(1-gamma eps)";
    case Action::Right:
      return d ? "0.6 gamma eps (1-eps)/(1-gamma eps)"
               : "(1-eps) + 0.6 gamma eps (1-eps)/(1-gamma eps)";
    case Action::Up:
      return "0.6 eps/(1-gamma eps)";
    case Action::NoOp:
      return "0.6 gamma eps (1-eps)/(1-gamma eps)";
  }
  return "";
}

}  // namespace qdecomp::analytic::dollars_euros::paper

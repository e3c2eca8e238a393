#pragma once
/// \file
/// Step-size and exploration schedules as values (docs/learners.md, "Schedules").
///
/// Step sizes alpha (paper eq. 2, 5, 6: alpha_j^(t)):
///   constant      alpha = value                               value in (0, 1]
///   linear        alpha = from + (to - from) * min(t, over) / over, t = episodes or steps
///                 completed before this update (0-based)      from, to in (0, 1], over >= 1
///   visit_count   alpha = c / n(s,a)^omega, n(s,a) >= 1 the number of updates of (s,a)
///                 including this one                          c in (0, 1], omega in (0.5, 1]
/// visit_count satisfies the Robbins-Monro conditions sum alpha = inf, sum alpha^2 < inf per
/// (s,a) that the convergence theorems (Theorem 1, Lemma 1, Theorem 2) need; omega = 1, c = 1
/// is the sample average.
///
/// Exploration rates epsilon (probability that the arbitrator takes a uniformly random
/// available action instead of the greedy one):
///   constant      epsilon = value                             value in [0, 1]
///   linear        as above                                    from, to in [0, 1], over >= 1
///   glie          epsilon = c / (c + n(s)), n(s) >= 0 the number of earlier decisions at s
///                                                              c > 0 finite
/// glie is "greedy in the limit with infinite exploration" (Singh et al. 2000): epsilon -> 0,
/// and sum_n epsilon_n = inf (harmonic), so by the conditional Borel-Cantelli lemma every
/// available action at every recurrently visited state is tried infinitely often. We chose
/// c/(c + n) over c/n capped at 1 because it is defined at n = 0 (epsilon = 1 on the first
/// visit), lies in (0, 1] for every c > 0 without a cap, and is rational for rational c.
///
/// Scalar is double or Rational. In Rational ("exact") mode every schedule must yield
/// rationals: constant, linear and glie always do (for rational parameters); visit_count
/// does only for omega = 1 (c / n), and is refused otherwise by validate().
#include <cmath>
#include <cstdint>
#include <string>

#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/mdp/scalar.hpp"

namespace qdecomp::learn {

/// Whether a linear schedule counts episodes or steps.
enum class ScheduleUnit { episodes, steps };

namespace detail {
template <class Scalar>
std::string fmt_scalar(const Scalar& x) {
  return ScalarTraits<Scalar>::format(x);
}
/// from + (to - from) * min(t, over) / over.
template <class Scalar>
Scalar linear_value(const Scalar& from, const Scalar& to, std::int64_t over, std::int64_t t) {
  if (t >= over) return to;
  if constexpr (ScalarTraits<Scalar>::is_exact) {
    Scalar f(Rational(static_cast<long>(t)) / Rational(static_cast<long>(over)));
    return Scalar(from + (to - from) * f);
  } else {
    return from + (to - from) * (static_cast<double>(t) / static_cast<double>(over));
  }
}
}  // namespace detail

/// Step-size schedule alpha (see the file comment).
template <class Scalar>
struct StepSize {
  enum class Kind { constant, linear, visit_count };
  Kind kind = Kind::visit_count;
  Scalar value{1};  ///< constant: alpha
  Scalar from{1}, to{1};
  std::int64_t over = 1;                       ///< linear: length in `unit`s
  ScheduleUnit unit = ScheduleUnit::episodes;  ///< linear
  Scalar c{1};                                 ///< visit_count: numerator
  double omega = 1.0;                          ///< visit_count: exponent, in (0.5, 1]

  static StepSize constant(Scalar v) {
    StepSize s;
    s.kind = Kind::constant;
    s.value = std::move(v);
    return s;
  }
  static StepSize linear(Scalar from, Scalar to, std::int64_t over,
                         ScheduleUnit unit = ScheduleUnit::episodes) {
    StepSize s;
    s.kind = Kind::linear;
    s.from = std::move(from);
    s.to = std::move(to);
    s.over = over;
    s.unit = unit;
    return s;
  }
  static StepSize visit_count(Scalar c = Scalar(1), double omega = 1.0) {
    StepSize s;
    s.kind = Kind::visit_count;
    s.c = std::move(c);
    s.omega = omega;
    return s;
  }

  /// Throws InputError naming the bad field, prefixed by `what` (e.g. "LearnerOptions.step_size").
  void validate(const std::string& what = "StepSize") const {
    auto in01 = [&](const Scalar& x, const char* field) {
      if constexpr (!ScalarTraits<Scalar>::is_exact)
        if (!std::isfinite(x)) throw InputError(what + "." + field + ": not finite");
      if (!(x > 0 && x <= 1))
        throw InputError(what + "." + field + ": " + detail::fmt_scalar(x) +
                         " not in (0, 1] (a step size)");
    };
    switch (kind) {
      case Kind::constant:
        in01(value, "value");
        break;
      case Kind::linear:
        in01(from, "from");
        in01(to, "to");
        if (!(over >= 1))
          throw InputError(what + ".over: " + std::to_string(over) + " must be >= 1");
        break;
      case Kind::visit_count:
        in01(c, "c");
        if (!(omega > 0.5 && omega <= 1))
          throw InputError(what + ".omega: " + ScalarTraits<double>::format(omega) +
                           " not in (0.5, 1] (Robbins-Monro)");
        if constexpr (ScalarTraits<Scalar>::is_exact)
          if (omega != 1.0)
            throw InputError(what + ".omega: " + ScalarTraits<double>::format(omega) +
                             " must be 1 in exact (rational) mode: c / n^omega is irrational");
        break;
      default:
        throw InputError(what + ".kind: unknown schedule kind");
    }
  }

  /// alpha for an update that is the n-th of its (s,a) (n >= 1), after `episodes` completed
  /// episodes and `steps` completed steps.
  Scalar at(std::int64_t n, std::int64_t episodes, std::int64_t steps) const {
    switch (kind) {
      case Kind::constant:
        return value;
      case Kind::linear:
        return detail::linear_value(from, to, over,
                                    unit == ScheduleUnit::episodes ? episodes : steps);
      case Kind::visit_count:
      default:
        if constexpr (ScalarTraits<Scalar>::is_exact) {
          return Scalar(c / Rational(static_cast<long>(n)));
        } else {
          const double nd = static_cast<double>(n);
          return omega == 1.0 ? c / nd : c / std::pow(nd, omega);
        }
    }
  }
  std::string describe() const {
    switch (kind) {
      case Kind::constant:
        return "constant(" + detail::fmt_scalar(value) + ")";
      case Kind::linear:
        return "linear(" + detail::fmt_scalar(from) + " -> " + detail::fmt_scalar(to) + " over " +
               std::to_string(over) + (unit == ScheduleUnit::episodes ? " episodes)" : " steps)");
      case Kind::visit_count:
      default:
        return "visit_count(c=" + detail::fmt_scalar(c) +
               ", omega=" + ScalarTraits<double>::format(omega) + ")";
    }
  }
};

/// Exploration schedule epsilon (see the file comment).
template <class Scalar>
struct Exploration {
  enum class Kind { constant, linear, glie };
  Kind kind = Kind::glie;
  Scalar value{0};  ///< constant: epsilon
  Scalar from{1}, to{0};
  std::int64_t over = 1;                       ///< linear: length in `unit`s
  ScheduleUnit unit = ScheduleUnit::episodes;  ///< linear
  Scalar c{1};                                 ///< glie: epsilon = c / (c + n(s))

  static Exploration constant(Scalar v) {
    Exploration e;
    e.kind = Kind::constant;
    e.value = std::move(v);
    return e;
  }
  static Exploration linear(Scalar from, Scalar to, std::int64_t over,
                            ScheduleUnit unit = ScheduleUnit::episodes) {
    Exploration e;
    e.kind = Kind::linear;
    e.from = std::move(from);
    e.to = std::move(to);
    e.over = over;
    e.unit = unit;
    return e;
  }
  static Exploration glie(Scalar c = Scalar(1)) {
    Exploration e;
    e.kind = Kind::glie;
    e.c = std::move(c);
    return e;
  }

  void validate(const std::string& what = "Exploration") const {
    auto in01 = [&](const Scalar& x, const char* field) {
      if constexpr (!ScalarTraits<Scalar>::is_exact)
        if (!std::isfinite(x)) throw InputError(what + "." + field + ": not finite");
      if (!(x >= 0 && x <= 1))
        throw InputError(what + "." + field + ": " + detail::fmt_scalar(x) +
                         " not in [0, 1] (an exploration rate)");
    };
    switch (kind) {
      case Kind::constant:
        in01(value, "value");
        break;
      case Kind::linear:
        in01(from, "from");
        in01(to, "to");
        if (!(over >= 1))
          throw InputError(what + ".over: " + std::to_string(over) + " must be >= 1");
        break;
      case Kind::glie:
        if constexpr (!ScalarTraits<Scalar>::is_exact)
          if (!std::isfinite(c)) throw InputError(what + ".c: not finite");
        if (!(c > 0)) throw InputError(what + ".c: " + detail::fmt_scalar(c) + " must be > 0");
        break;
      default:
        throw InputError(what + ".kind: unknown schedule kind");
    }
  }

  /// epsilon for a decision at a state with n earlier decisions (n >= 0).
  Scalar at(std::int64_t n, std::int64_t episodes, std::int64_t steps) const {
    switch (kind) {
      case Kind::constant:
        return value;
      case Kind::linear:
        return detail::linear_value(from, to, over,
                                    unit == ScheduleUnit::episodes ? episodes : steps);
      case Kind::glie:
      default:
        if constexpr (ScalarTraits<Scalar>::is_exact)
          return Scalar(c / (c + Rational(static_cast<long>(n))));
        else
          return c / (c + static_cast<double>(n));
    }
  }
  std::string describe() const {
    switch (kind) {
      case Kind::constant:
        return "constant(" + detail::fmt_scalar(value) + ")";
      case Kind::linear:
        return "linear(" + detail::fmt_scalar(from) + " -> " + detail::fmt_scalar(to) + " over " +
               std::to_string(over) + (unit == ScheduleUnit::episodes ? " episodes)" : " steps)");
      case Kind::glie:
      default:
        return "glie(c=" + detail::fmt_scalar(c) + ")";
    }
  }
};

}  // namespace qdecomp::learn

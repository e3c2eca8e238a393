#pragma once
/// \file
/// What the solvers need to know about a scalar type. Two are supported: `double` (fast,
/// certified by error bounds) and `Rational` (GMP mpq, exact; comparisons are exact).
#include <charconv>
#include <cmath>
#include <string>

#include "qdecomp/mdp/rational.hpp"

namespace qdecomp {

/// Magnitude above which double values are refused as overflowing (2^1000, about 1.07e301:
/// sums and error bounds of such values stay far from the largest double, 1.8e308). Solvers
/// report status overflow, learners stop with an InputError.
inline constexpr double kMaxDoubleMagnitude = 0x1p1000;

template <class Scalar>
struct ScalarTraits;

template <>
struct ScalarTraits<double> {
  static constexpr bool is_exact = false;
  static constexpr const char* name = "double";
  /// Unit roundoff of one conversion from an exact rational (round to nearest).
  static constexpr double conversion_error = 0x1p-53;
  static double from_rational(const Rational& q) { return to_double_nearest(q); }
  static double to_double(double x) { return x; }
  static bool is_finite(double x) { return std::isfinite(x); }
  /// Shortest text that reads back to the same double.
  static std::string format(double x) {
    char buf[64];
    auto r = std::to_chars(buf, buf + sizeof buf, x);
    return std::string(buf, r.ptr);
  }
};

template <>
struct ScalarTraits<Rational> {
  static constexpr bool is_exact = true;
  static constexpr const char* name = "rational";
  static constexpr double conversion_error = 0.0;
  static Rational from_rational(const Rational& q) { return q; }
  static double to_double(const Rational& x) { return to_double_nearest(x); }
  static bool is_finite(const Rational&) { return true; }
  static std::string format(const Rational& x) { return format_rational(x); }
};

}  // namespace qdecomp

#include "solvers/certificate.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "mdp/rational.hpp"

namespace qdecomp {

const char* to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::converged:
      return "converged";
    case SolveStatus::max_iterations:
      return "max-iterations";
    case SolveStatus::singular:
      return "singular";
    case SolveStatus::improper_policy:
      return "improper-policy";
    case SolveStatus::too_large:
      return "too-large";
    case SolveStatus::not_converged:
      return "not-converged";
    case SolveStatus::not_proven:
      return "not-proven";
    case SolveStatus::unbounded:
      return "unbounded";
  }
  return "?";
}

const char* to_string(Accuracy a) {
  switch (a) {
    case Accuracy::exact:
      return "exact";
    case Accuracy::certified_bound:
      return "certified-bound";
    case Accuracy::estimated:
      return "estimated";
    case Accuracy::none:
      return "none";
  }
  return "?";
}

std::string format_bound(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  if (x == 0) return "0";
  // d.dd e E in decimal, rounded up in magnitude's direction for positive x (bounds are >= 0;
  // a negative x is rounded toward +infinity as well, which is the safe side for an upper bound).
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2e", x);
  // The printed decimal is >= x if its nearest double is > x (rounding is monotone and x is a
  // double); if that double equals x, compare exactly (1 prints as "1", not "1.01").
  const double near = std::strtod(buf, nullptr);
  if (near < x || (near == x && *parse_rational(buf) < from_double_exact(x))) {
    // increment the last printed digit: parse "D.DDe[+-]EE"
    const int sign = buf[0] == '-' ? -1 : 1;
    const char* m = buf + (sign < 0 ? 1 : 0);
    int mant = (m[0] - '0') * 100 + (m[2] - '0') * 10 + (m[3] - '0');
    int exp = std::atoi(m + 5);
    mant += sign;  // toward +infinity
    if (mant == 1000) {
      mant = 100;
      ++exp;
    } else if (mant == 99) {  // only for negative x: -1.00e+k + 0.01e+k = -9.99e+(k-1)
      mant = 999;
      --exp;
    }
    std::snprintf(buf, sizeof buf, "%s%d.%02de%+03d", sign < 0 ? "-" : "", mant / 100, mant % 100,
                  exp);
  }
  // Print the (rounded-up) decimal in %g style; it has 3 significant digits, so %.3g of the
  // nearest double reproduces it exactly.
  char out[64];
  std::snprintf(out, sizeof out, "%.3g", std::strtod(buf, nullptr));
  return out;
}

namespace {
std::string shortest(double x) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}
}  // namespace

void require_tolerance(Certificate& c, double tolerance, const std::string& advice) {
  if (!c.has_values() || c.accuracy == Accuracy::exact) return;
  if (c.accuracy == Accuracy::certified_bound && c.bound <= tolerance) return;
  const std::string reached =
      c.accuracy == Accuracy::certified_bound
          ? "certified bound " + format_bound(c.bound) +
                " does not reach the requested tolerance " + shortest(tolerance)
          : "no bound proven (accuracy estimated) for the requested tolerance " +
                shortest(tolerance);
  if (c.status == SolveStatus::converged) c.status = SolveStatus::not_converged;
  if (c.message.find(reached) == std::string::npos)
    c.message = reached + (advice.empty() ? "" : "; to reach it: " + advice) +
                (c.message.empty() ? "" : "; " + c.message);
}

}  // namespace qdecomp

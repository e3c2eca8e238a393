#include "qdecomp/random/pmf.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace qdecomp {
namespace {

constexpr double kUnitRoundoff = 0x1p-53;
const double kLogSqrt2Pi = 0.5 * std::log(2 * std::numbers::pi);

/// Extends a window from the mode with the ratio recurrences `up(x)` = p(x+1)/p(x) and
/// `down(x)` = p(x-1)/p(x), within [min_x, max_x], until each geometric tail bound is below
/// `tail` (see the file comment of pmf.hpp).
template <class Up, class Down>
PmfWindow extend_from_mode(std::int64_t mode, double p_mode, std::int64_t min_x, std::int64_t max_x,
                           double tail, Up up, Down down) {
  std::vector<double> right{p_mode}, left;
  double tail_right = 0, tail_left = 0;
  for (std::int64_t x = mode;; ++x) {
    if (x == max_x) break;
    const double r = up(x);
    const double p = right.back();
    if (r < 1) {
      const double bound = p * r / (1 - r);
      if (bound < tail) {
        tail_right = bound;
        break;
      }
    }
    right.push_back(p * r);
  }
  double p = p_mode;
  for (std::int64_t x = mode;; --x) {
    if (x == min_x) break;
    const double r = down(x);
    if (r < 1) {
      const double bound = p * r / (1 - r);
      if (bound < tail) {
        tail_left = bound;
        break;
      }
    }
    p *= r;
    left.push_back(p);
  }
  PmfWindow w;
  w.lo = mode - static_cast<std::int64_t>(left.size());
  w.p.reserve(left.size() + right.size());
  w.p.assign(left.rbegin(), left.rend());
  w.p.insert(w.p.end(), right.begin(), right.end());
  const double steps = static_cast<double>(std::max(left.size(), right.size()));
  w.neglected = tail_left + tail_right + 2 * kUnitRoundoff * (steps + 4);
  return w;
}

}  // namespace

double stirling_error(double n) {
  if (n <= 15) {
    if (n == 0) return 0;
    return std::lgamma(n + 1) - (n + 0.5) * std::log(n) + n - kLogSqrt2Pi;
  }
  constexpr double S0 = 1.0 / 12, S1 = 1.0 / 360, S2 = 1.0 / 1260, S3 = 1.0 / 1680, S4 = 1.0 / 1188;
  const double nn = n * n;
  if (n > 500) return (S0 - S1 / nn) / n;
  if (n > 80) return (S0 - (S1 - S2 / nn) / nn) / n;
  if (n > 35) return (S0 - (S1 - (S2 - S3 / nn) / nn) / nn) / n;
  return (S0 - (S1 - (S2 - (S3 - S4 / nn) / nn) / nn) / nn) / n;
}

double deviance_term(double x, double m) {
  if (std::fabs(x - m) < 0.1 * (x + m)) {
    double v = (x - m) / (x + m);
    double s = (x - m) * v;
    double ej = 2 * x * v;
    v *= v;
    for (int j = 1; j < 1000; ++j) {
      ej *= v;
      const double s1 = s + ej / (2 * j + 1);
      if (s1 == s) return s1;
      s = s1;
    }
    return s;
  }
  return x * std::log(x / m) + m - x;
}

double poisson_pmf(std::int64_t x, double mean) {
  if (!(mean >= 0) || !std::isfinite(mean))
    throw std::invalid_argument("poisson_pmf: mean " + std::to_string(mean) + " is not >= 0");
  if (x < 0) return 0;
  if (mean == 0) return x == 0 ? 1 : 0;
  if (x == 0) return std::exp(-mean);
  const double xd = static_cast<double>(x);
  return std::exp(-stirling_error(xd) - deviance_term(xd, mean)) /
         std::sqrt(2 * std::numbers::pi * xd);
}

double binomial_pmf(std::int64_t x, std::int64_t n, double p) {
  if (!(p >= 0 && p <= 1) || n < 0)
    throw std::invalid_argument("binomial_pmf: needs n >= 0 and 0 <= p <= 1");
  if (x < 0 || x > n) return 0;
  const double q = 1 - p;
  if (p == 0) return x == 0 ? 1 : 0;
  if (q == 0) return x == n ? 1 : 0;
  const double nd = static_cast<double>(n), xd = static_cast<double>(x);
  if (x == 0) return std::exp(nd * std::log1p(-p));
  if (x == n) return std::exp(nd * std::log(p));
  const double lc = stirling_error(nd) - stirling_error(xd) - stirling_error(nd - xd) -
                    deviance_term(xd, nd * p) - deviance_term(nd - xd, nd * q);
  const double lf = std::log(2 * std::numbers::pi) + std::log(xd) + std::log1p(-xd / nd);
  return std::exp(lc - 0.5 * lf);
}

PmfWindow poisson_window(double mean, double tail) {
  if (!(mean >= 0) || !std::isfinite(mean))
    throw std::invalid_argument("poisson_window: mean must be finite and >= 0");
  if (mean == 0) return PmfWindow{0, {1.0}, 0.0};
  const auto mode = static_cast<std::int64_t>(std::floor(mean));
  return extend_from_mode(
      mode, poisson_pmf(mode, mean), 0, std::numeric_limits<std::int64_t>::max(), tail,
      [mean](std::int64_t x) { return mean / static_cast<double>(x + 1); },
      [mean](std::int64_t x) { return static_cast<double>(x) / mean; });
}

PmfWindow binomial_window(std::int64_t n, double p, double tail) {
  if (!(p >= 0 && p <= 1) || n < 0)
    throw std::invalid_argument("binomial_window: needs n >= 0 and 0 <= p <= 1");
  if (p == 0 || n == 0) return PmfWindow{0, {1.0}, 0.0};
  if (p == 1) return PmfWindow{n, {1.0}, 0.0};
  const double q = 1 - p, odds = p / q;
  auto mode = static_cast<std::int64_t>(std::floor(static_cast<double>(n + 1) * p));
  if (mode > n) mode = n;
  return extend_from_mode(
      mode, binomial_pmf(mode, n, p), 0, n, tail,
      [n, odds](std::int64_t x) {
        return static_cast<double>(n - x) / static_cast<double>(x + 1) * odds;
      },
      [n, odds](std::int64_t x) {
        return static_cast<double>(x) / static_cast<double>(n - x + 1) / odds;
      });
}

}  // namespace qdecomp

#pragma once
/// \file
/// Probability mass functions of the Poisson and binomial laws, accurate to a few ulps at any
/// size, and their truncation to a window with a rigorous bound on the mass left out.
///
/// Point values use Loader's saddle-point form (C. Loader, "Fast and accurate computation of
/// binomial probabilities", 2000; the algorithm of R's dpois_raw / dbinom_raw):
///   Poisson(x; mu)     = exp(-stirlerr(x) - bd0(x, mu)) / sqrt(2 pi x),
///   Binomial(x; n, p)  = exp(stirlerr(n) - stirlerr(x) - stirlerr(n-x)
///                            - bd0(x, n p) - bd0(n-x, n q)) * sqrt(n / (2 pi x (n-x))),
/// where stirlerr(n) = log n! - log(sqrt(2 pi n) (n/e)^n) and bd0(x, m) = x log(x/m) + m - x
/// (computed by a series when x is near m). The naive exp(x log mu - mu - lgamma(x+1)) loses
/// about 1e-10 relatively at mu = 1e5 through cancellation; this form does not.
///
/// Windows. A window [lo, hi] holds p(lo..hi), computed from the mode outward by the ratio
/// recurrences
///   Poisson:  p(x+1)/p(x) = mu/(x+1),            p(x-1)/p(x) = x/mu,
///   binomial: p(x+1)/p(x) = (n-x)/(x+1) * p/q,   p(x-1)/p(x) = x/(n-x+1) * q/p.
/// Both ratios decrease monotonically away from the mode, so once the ratio r at the edge is
/// below 1 the tail beyond the edge is at most p(edge) r / (1 - r) (a geometric series). The
/// window is extended until this bound is below `tail` on each side; `neglected` is the sum of
/// the two bounds plus the recurrence's rounding (each step multiplies by one rounded ratio:
/// relative error <= 2 u per step, u = 2^-53, charged as 2 u * steps * sum p).
#include <cstdint>
#include <vector>

namespace qdecomp {

/// log n! - log(sqrt(2 pi n) (n / e)^n), n >= 0 (stirlerr(0) = 0 by convention).
double stirling_error(double n);
/// x log(x / m) + m - x >= 0 for x >= 0, m > 0, without cancellation near x = m.
double deviance_term(double x, double m);

/// P(X = x) for X ~ Poisson(mean), mean >= 0.
double poisson_pmf(std::int64_t x, double mean);
/// P(X = x) for X ~ Binomial(n, p), 0 <= p <= 1.
double binomial_pmf(std::int64_t x, std::int64_t n, double p);

/// Probabilities p(lo), ..., p(lo + size - 1) of an integer law, and a bound on the mass
/// outside the window (and on the rounding of the probabilities inside it, see above).
struct PmfWindow {
  std::int64_t lo = 0;
  std::vector<double> p;
  double neglected = 0;
  std::int64_t hi() const { return lo + static_cast<std::int64_t>(p.size()) - 1; }
  double at(std::int64_t x) const {
    return x < lo || x > hi() ? 0.0 : p[static_cast<std::size_t>(x - lo)];
  }
};

/// Poisson(mean) on the smallest window from the mode whose tails are each below `tail`.
PmfWindow poisson_window(double mean, double tail);
/// Binomial(n, p) likewise.
PmfWindow binomial_window(std::int64_t n, double p, double tail);

}  // namespace qdecomp

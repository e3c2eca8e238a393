// Out-of-line parts of random/rng.hpp: table construction and sampler set-up.
#include "qdecomp/random/rng.hpp"

#include <algorithm>
#include <string>

#include "qdecomp/mdp/error.hpp"

namespace qdecomp {

namespace {
constexpr double kHalfLog2Pi = 0.91893853320467274178;  // log(2 pi) / 2
}

double log_factorial(std::int64_t k) {
  if (k < 0) throw InputError("log_factorial: k must be >= 0, got " + std::to_string(k));
  if (k <= 20) {
    double f = 1;  // k! is exact in double for k <= 22
    for (std::int64_t i = 2; i <= k; ++i) f *= static_cast<double>(i);
    return std::log(f);
  }
  // Stirling series for log Gamma(x), x = k + 1 >= 22 (coefficients B_2j / (2j (2j-1))).
  const double x = static_cast<double>(k) + 1;
  const double x2 = 1 / (x * x);
  const double series =
      (1.0 / 12 + x2 * (-1.0 / 360 + x2 * (1.0 / 1260 + x2 * (-1.0 / 1680 + x2 * (1.0 / 1188))))) /
      x;
  return (x - 0.5) * std::log(x) - x + kHalfLog2Pi + series;
}

namespace detail {
double stirling_tail(double k) {
  const double k1 = k + 1;
  if (k <= 9) {
    double f = 1;
    for (int i = 2; i <= static_cast<int>(k); ++i) f *= i;
    return std::log(f) - ((k + 0.5) * std::log(k1) - k1 + kHalfLog2Pi);
  }
  const double k1sq = k1 * k1;
  return (1.0 / 12 - (1.0 / 360 - 1.0 / 1260 / k1sq) / k1sq) / k1;
}
}  // namespace detail

AliasTable::AliasTable(std::span<const double> weights) {
  const std::size_t n = weights.size();
  if (n == 0) throw InputError("AliasTable: no weights");
  if (n > static_cast<std::size_t>(1) << 31) throw InputError("AliasTable: too many weights");
  double total = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!(weights[i] >= 0) || !std::isfinite(weights[i]))
      throw InputError("AliasTable: weight " + std::to_string(i) + " is negative or not finite");
    total += weights[i];
  }
  if (!(total > 0) || !std::isfinite(total))
    throw InputError("AliasTable: weights must have a positive finite sum");
  threshold_.assign(n, 1.0);
  alias_.resize(n);
  for (std::size_t i = 0; i < n; ++i) alias_[i] = static_cast<int>(i);
  // Vose: scaled[i] = n w_i / total; pair each small (< 1) column with a large one.
  std::vector<double> scaled(n);
  std::vector<int> small, large;
  small.reserve(n);
  large.reserve(n);
  const double nd = static_cast<double>(n);
  for (std::size_t i = 0; i < n; ++i) {
    scaled[i] = weights[i] * nd / total;
    (scaled[i] < 1 ? small : large).push_back(static_cast<int>(i));
  }
  while (!small.empty() && !large.empty()) {
    const int s = small.back(), l = large.back();
    small.pop_back();
    threshold_[s] = scaled[s];
    alias_[s] = l;
    scaled[l] = (scaled[l] + scaled[s]) - 1;
    if (scaled[l] < 1) {
      large.pop_back();
      small.push_back(l);
    }
  }
  // Whatever is left is 1 up to rounding: keep threshold 1 (column never aliases).
}

double AliasTable::probability(int i) const {
  const std::size_t n = threshold_.size();
  double p = threshold_[i];
  for (std::size_t j = 0; j < n; ++j)
    if (alias_[j] == i && static_cast<int>(j) != i) p += 1 - threshold_[j];
  return p / static_cast<double>(n);
}

PoissonSampler::PoissonSampler(double mean) : mean_(mean) {
  if (!(mean >= 0) || !(mean <= 1e15))
    throw InputError("PoissonSampler: mean must be in [0, 1e15], got " + std::to_string(mean));
  if (mean < 10) {
    exp_neg_mean_ = std::exp(-mean);
    bound_ = mean + 10 * std::sqrt(mean) + 10;
  } else {
    const double slam = std::sqrt(mean);
    b_ = 0.931 + 2.53 * slam;
    a_ = -0.059 + 0.02483 * b_;
    inv_alpha_ = 1.1239 + 1.1328 / (b_ - 3.4);
    vr_ = 0.9277 - 3.6224 / (b_ - 2);
  }
}

BinomialSampler::BinomialSampler(std::int64_t n, double p) : n_(n) {
  if (n < 0) throw InputError("BinomialSampler: n must be >= 0, got " + std::to_string(n));
  if (n > (std::int64_t{1} << 52)) throw InputError("BinomialSampler: n must be <= 2^52");
  if (!(p >= 0 && p <= 1))
    throw InputError("BinomialSampler: p must be in [0, 1], got " + std::to_string(p));
  flip_ = p > 0.5;
  p_ = flip_ ? 1 - p : p;
  const double nd = static_cast<double>(n);
  const double q = 1 - p_;
  if (nd * p_ < 10) {
    q_pow_n_ = std::exp(nd * std::log1p(-p_));
    bound_ = std::min(nd, nd * p_ + 10 * std::sqrt(nd * p_ * q + 1));
  } else {
    const double spq = std::sqrt(nd * p_ * q);
    b_ = 1.15 + 2.53 * spq;
    a_ = -0.0873 + 0.0248 * b_ + 0.01 * p_;
    c_ = nd * p_ + 0.5;
    vr_ = 0.92 - 4.2 / b_;
    r_ = p_ / q;
    alpha_ = (2.83 + 5.1 / b_) * spq;
    m_ = std::floor((nd + 1) * p_);
    tail_m_ = detail::stirling_tail(m_) + detail::stirling_tail(nd - m_);
  }
}

}  // namespace qdecomp

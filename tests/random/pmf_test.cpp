// Tests of src/random/pmf: Loader's point values against Boost.Math (an independent
// implementation through the incomplete gamma / beta derivatives), and the windows' mass
// accounting: sum of the window + neglected covers 1, and neglected is small.
#include <catch2/catch.hpp>

#include <boost/math/distributions/binomial.hpp>
#include <boost/math/distributions/poisson.hpp>
#include <cmath>
#include <numeric>

#include "qdecomp/random/pmf.hpp"

using namespace qdecomp;

namespace {
// Both implementations are accurate to a few hundred ulps (Boost documents its pdf to within
// ~ 100 eps for these ranges); 1e-12 relative is far above either and far below what a wrong
// formula (or the naive exp(x log mu - mu - lgamma(x + 1)), off by ~1e-10 at mu = 1e5) gives.
constexpr double kRelative = 1e-12;

double relative_difference(double a, double b) {
  return std::fabs(a - b) / std::max(std::fabs(b), 1e-300);
}
}  // namespace

TEST_CASE("poisson_pmf agrees with Boost.Math from tiny to large means", "[random][pmf]") {
  for (double mean : {0.3, 4.5, 17.0, 980.0, 14700.0, 147000.0}) {
    boost::math::poisson_distribution<double> d(mean);
    const double sd = std::sqrt(mean);
    for (double z : {-6.0, -2.0, -0.5, 0.0, 0.7, 3.0, 8.0}) {
      const auto x = static_cast<std::int64_t>(std::max(0.0, std::floor(mean + z * sd)));
      INFO("mean " << mean << " x " << x);
      CHECK(relative_difference(poisson_pmf(x, mean), boost::math::pdf(d, static_cast<double>(x))) <
            kRelative);
    }
  }
  CHECK(poisson_pmf(0, 0.0) == 1.0);
  CHECK(poisson_pmf(3, 0.0) == 0.0);
  CHECK(poisson_pmf(-1, 2.0) == 0.0);
}

TEST_CASE("binomial_pmf agrees with Boost.Math - including the edges", "[random][pmf]") {
  for (auto [n, p] : std::vector<std::pair<std::int64_t, double>>{
           {10, 0.5}, {1500, 0.5}, {150000, 0.1}, {200000, 0.01}, {37, 0.93}}) {
    boost::math::binomial_distribution<double> d(static_cast<double>(n), p);
    const double sd = std::sqrt(static_cast<double>(n) * p * (1 - p));
    for (double z : {-5.0, -1.0, 0.0, 0.4, 2.5, 6.0}) {
      auto x = static_cast<std::int64_t>(std::floor(static_cast<double>(n) * p + z * sd));
      x = std::clamp<std::int64_t>(x, 0, n);
      INFO("n " << n << " p " << p << " x " << x);
      CHECK(relative_difference(binomial_pmf(x, n, p),
                                boost::math::pdf(d, static_cast<double>(x))) < kRelative);
    }
    CHECK(relative_difference(binomial_pmf(0, n, p), std::pow(1 - p, static_cast<double>(n))) <
          1e-11);
  }
}

TEST_CASE("windows carry their mass: sum + neglected >= 1 and neglected <= 2 tail + rounding",
          "[random][pmf]") {
  const double tail = 1e-13;
  auto check = [&](const PmfWindow& w) {
    const double sum = std::accumulate(w.p.begin(), w.p.end(), 0.0);
    // sum is the mass inside (up to the recurrence's rounding, part of neglected);
    // 1 - sum must be covered by the bound.
    CHECK(1 - sum <= w.neglected + 1e-15 * static_cast<double>(w.p.size()));
    CHECK(w.neglected < 2 * tail + 1e-11);
  };
  for (double mean : {0.0, 0.01, 3.0, 50.0, 1e4, 2e5}) check(poisson_window(mean, tail));
  for (auto [n, p] : std::vector<std::pair<std::int64_t, double>>{
           {0, 0.3}, {5, 0.0}, {5, 1.0}, {1, 0.5}, {2000, 0.5}, {200000, 0.1}, {30, 0.999}})
    check(binomial_window(n, p, tail));
  // The window is the smallest from the mode: its edges are not negligible far inside.
  const PmfWindow w = poisson_window(1e4, tail);
  CHECK(w.lo > 1e4 - 10 * 100);
  CHECK(w.hi() < 1e4 + 10 * 100);
  CHECK(w.lo < 1e4 - 6 * 100);
}

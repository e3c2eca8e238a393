// Known-answer and distribution tests for random/rng.hpp.
//
// Statistical tests use fixed seeds, so each is deterministic; the stated false-failure
// probability is over the choice of seed, i.e. the chance that a correct implementation would
// fail for a seed picked at random. Chi-square thresholds are the (1 - 1e-9) quantile of the
// chi-square distribution with (bins - 1) degrees of freedom. The statistic is chi-square only
// asymptotically; every bin has expected count >= 1000 here, where the approximation error is
// negligible against the margin between a correct sampler (statistic ~ df) and the threshold
// (~ df + 6 sqrt(2 df) + 40). Mean/variance tests use Hoeffding's inequality, which is exact.
#include <gmpxx.h>
#include <catch2/catch.hpp>

#include <bit>
#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <set>
#include <sstream>
#include <vector>

#include "qdecomp/mdp/error.hpp"
#include "qdecomp/random/rng.hpp"

using namespace qdecomp;

namespace {

// ---- independent straightforward transcriptions of the reference C code ----------------
// splitmix64.c and xoshiro256starstar.c by S. Vigna (public domain), copied statement by
// statement with globals turned into struct members.
struct RefSplitMix64 {
  uint64_t x;
  uint64_t next() {
    uint64_t z = (x += 0x9e3779b97f4a7c15);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9;
    z = (z ^ (z >> 27)) * 0x94d049bb133111eb;
    return z ^ (z >> 31);
  }
};
struct RefXoshiro256ss {
  uint64_t s[4];
  static inline uint64_t rotl(const uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  uint64_t next(void) {
    const uint64_t result = rotl(s[1] * 5, 7) * 9;
    const uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
  }
  static RefXoshiro256ss seeded(uint64_t seed) {
    RefSplitMix64 sm{seed};
    RefXoshiro256ss r;
    for (int i = 0; i < 4; ++i) r.s[i] = sm.next();
    return r;
  }
};

/// A generator that replays given words (and fails the test if asked for more).
struct Scripted {
  std::vector<uint64_t> words;
  std::size_t used = 0;
  uint64_t operator()() {
    REQUIRE(used < words.size());
    return words[used++];
  }
};

double chi_square_threshold(int df) {
  boost::math::chi_squared dist(df);
  return boost::math::quantile(boost::math::complement(dist, 1e-9));
}

/// Pearson statistic of observed counts against probabilities (summing to 1).
double chi_square(const std::vector<std::int64_t>& observed, const std::vector<double>& prob) {
  std::int64_t n = 0;
  for (auto c : observed) n += c;
  double stat = 0;
  for (std::size_t i = 0; i < observed.size(); ++i) {
    const double e = prob[i] * static_cast<double>(n);
    const double d = static_cast<double>(observed[i]) - e;
    stat += d * d / e;
  }
  return stat;
}

/// Merges the cells of a pmf over 0..K-1 (the last cell holding the upper tail) from the left
/// into bins of probability >= min_prob each; returns the bin of every value.
std::vector<int> bin_pmf(const std::vector<double>& pmf, double min_prob,
                         std::vector<double>& bin_prob) {
  std::vector<int> bin(pmf.size());
  bin_prob.clear();
  double acc = 0;
  for (std::size_t k = 0; k < pmf.size(); ++k) {
    bin[k] = static_cast<int>(bin_prob.size());
    acc += pmf[k];
    if (acc >= min_prob) {
      bin_prob.push_back(acc);
      acc = 0;
    }
  }
  if (acc > 0) {  // leftover joins the last bin
    if (bin_prob.empty()) bin_prob.push_back(0);
    bin_prob.back() += acc;
    for (auto& b : bin)
      if (b == static_cast<int>(bin_prob.size())) b = static_cast<int>(bin_prob.size()) - 1;
  }
  return bin;
}

/// Chi-square test of an integer sampler against a pmf on 0..pmf.size()-1 (the last cell is
/// P(X >= size-1)), with bins of expected count >= 1000.
template <class Draw>
void check_pmf(const char* what, uint64_t seed, int n, const std::vector<double>& pmf, Draw draw) {
  std::vector<double> bin_prob;
  const std::vector<int> bin = bin_pmf(pmf, 1000.0 / n, bin_prob);
  std::vector<std::int64_t> observed(bin_prob.size(), 0);
  Rng g(seed);
  for (int i = 0; i < n; ++i) {
    std::int64_t k = draw(g);
    REQUIRE(k >= 0);
    if (k >= static_cast<std::int64_t>(pmf.size())) k = static_cast<std::int64_t>(pmf.size()) - 1;
    observed[bin[k]]++;
  }
  const double stat = chi_square(observed, bin_prob);
  const double thr = chi_square_threshold(static_cast<int>(bin_prob.size()) - 1);
  INFO(what << " seed " << seed << " draws " << n << " bins " << bin_prob.size() << " chi2 " << stat
            << " threshold " << thr);
  REQUIRE(bin_prob.size() >= 2);
  CHECK(stat < thr);
}

/// Poisson pmf on 0..K-1, last cell = upper tail, by lgamma (independent of the sampler).
std::vector<double> poisson_pmf(double mean) {
  const int K = static_cast<int>(mean + 12 * std::sqrt(mean) + 30);
  std::vector<double> pmf(K);
  double sum = 0;
  for (int k = 0; k + 1 < K; ++k) {
    pmf[k] = std::exp(-mean + k * std::log(mean) - std::lgamma(k + 1.0));
    sum += pmf[k];
  }
  pmf[K - 1] = std::max(0.0, 1 - sum);
  return pmf;
}

std::vector<double> binomial_pmf(int n, double p) {
  std::vector<double> pmf(n + 1);
  for (int k = 0; k <= n; ++k)
    pmf[k] = std::exp(std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0) +
                      k * std::log(p) + (n - k) * std::log1p(-p));
  return pmf;
}

}  // namespace

// ======================================================================================
// Generators: known answers
// ======================================================================================

TEST_CASE("SplitMix64 matches the reference code and published values", "[random]") {
  // Literal values: output of the reference splitmix64.c (compiled separately with gcc); the
  // seed-0 first output 0xe220a8397b1dcdaf and the seed-1234567 sequence are also the values
  // published in other implementations' test suites (e.g. Java SplittableRandom tests).
  SplitMix64 a(0);
  CHECK(a() == 0xe220a8397b1dcdafULL);
  CHECK(a() == 0x6e789e6aa1b965f4ULL);
  CHECK(a() == 0x06c45d188009454fULL);
  CHECK(a() == 0xf88bb8a8724c81ecULL);
  CHECK(a() == 0x1b39896a51a8749bULL);
  SplitMix64 b(1234567);
  for (uint64_t v : {6457827717110365317ULL, 3203168211198807973ULL, 9817491932198370423ULL,
                     4593380528125082431ULL, 16408922859458223821ULL})
    CHECK(b() == v);
  for (uint64_t seed : {0ULL, 1ULL, 42ULL, 0xdeadbeefULL, ~0ULL}) {
    SplitMix64 mine(seed);
    RefSplitMix64 ref{seed};
    for (int i = 0; i < 1000; ++i) REQUIRE(mine() == ref.next());
  }
  static_assert(SplitMix64(0)() == 0xe220a8397b1dcdafULL, "constexpr evaluation");
}

TEST_CASE("xoshiro256** matches the reference code and published values", "[random]") {
  // State {1,2,3,4}: the reference xoshiro256starstar.c output, also the published test vector
  // of Rust's rand_xoshiro (first value 11520 = rotl(2*5, 7) * 9 by hand).
  Xoshiro256ss x(std::array<uint64_t, 4>{1, 2, 3, 4});
  for (uint64_t v : {11520ULL, 0ULL, 1509978240ULL, 1215971899390074240ULL, 1216172134540287360ULL,
                     607988272756665600ULL, 16172922978634559625ULL, 8476171486693032832ULL,
                     10595114339597558777ULL, 2904607092377533576ULL})
    CHECK(x() == v);
  // Seeded through SplitMix64(42) (reference C code, compiled separately).
  Xoshiro256ss y(42);
  for (uint64_t v : {0x15780b2e0c2ec716ULL, 0x6104d9866d113a7eULL, 0xae17533239e499a1ULL,
                     0xecb8ad4703b360a1ULL, 0xfde6dc7fe2ec5e64ULL, 0xc50da53101795238ULL})
    CHECK(y() == v);
  // jump() from state {1,2,3,4}: reference jump() (compiled separately).
  Xoshiro256ss z(std::array<uint64_t, 4>{1, 2, 3, 4});
  z.jump();
  CHECK(z.state() == std::array<uint64_t, 4>{0x8c7a153956b5f3d1ULL, 0x701f1a713401d85eULL,
                                             0x6527f66a65469085ULL, 0x8386b786c4408050ULL});
  CHECK(z() == 0xbbd2f312298443d8ULL);
  for (uint64_t seed : {0ULL, 1ULL, 7ULL, 0x123456789abcdefULL, ~0ULL}) {
    Rng mine(seed);
    RefXoshiro256ss ref = RefXoshiro256ss::seeded(seed);
    for (int i = 0; i < 10000; ++i) REQUIRE(mine() == ref.next());
  }
  static_assert(std::uniform_random_bit_generator<Rng>);
}

// ======================================================================================
// Samplers: known answers derived independently from the reference stream
// ======================================================================================

TEST_CASE("uniform01 is the top 53 bits times 2^-53", "[random]") {
  Rng g(2024);
  RefXoshiro256ss ref = RefXoshiro256ss::seeded(2024);
  for (int i = 0; i < 1000; ++i) {
    const double expect = std::ldexp(static_cast<double>(ref.next() >> 11), -53);
    REQUIRE(uniform01(g) == expect);
  }
  Scripted extremes{{0, ~0ULL, 1ULL << 11, (1ULL << 11) - 1}};
  CHECK(uniform01(extremes) == 0.0);
  CHECK(uniform01(extremes) == 1.0 - 0x1p-53);
  CHECK(uniform01(extremes) == 0x1p-53);
  CHECK(uniform01(extremes) == 0.0);
}

TEST_CASE("uniform_below follows Lemire's method word by word", "[random]") {
  // Independent model with GMP: a word x is accepted iff (x*n mod 2^64) >= (2^64 mod n), and
  // then the result is floor(x*n / 2^64).
  const mpz_class two64 = mpz_class(1) << 64;
  auto reference = [&](RefXoshiro256ss& ref, uint64_t n, int& words) {
    const mpz_class N(static_cast<unsigned long>(n));
    const mpz_class t = two64 % N;
    for (;;) {
      const mpz_class prod = mpz_class(static_cast<unsigned long>(ref.next())) * N;
      ++words;
      if (mpz_class(prod % two64) >= t) return mpz_class(prod / two64).get_ui();
    }
  };
  for (uint64_t n : {1ULL, 2ULL, 3ULL, 7ULL, 1000ULL, (1ULL << 32) + 1, 3ULL << 62, ~0ULL}) {
    Rng g(99);
    RefXoshiro256ss ref = RefXoshiro256ss::seeded(99);
    int words = 0;
    for (int i = 0; i < 2000; ++i) {
      const uint64_t got = uniform_below(g, n);
      REQUIRE(got < n);
      REQUIRE(got == reference(ref, n, words));
    }
    // same number of words consumed: the streams are still in step
    REQUIRE(g() == ref.next());
    if (n == (3ULL << 62)) CHECK(words > 2000);  // rejection happened (probability 1/4 each)
  }
  // scripted rejection: n = 3*2^62, 2^64 mod n = 2^62; x = 1 gives low word 3*2^62 >= 2^62
  // (accept, 0); x = 2^62 gives low word 0 < 2^62 (reject).
  Scripted s{{1ULL << 62, 1ULL << 62, 1, ~0ULL}};
  CHECK(uniform_below(s, 3ULL << 62) == 0);
  CHECK(s.used == 3);
  CHECK(uniform_below(s, 3ULL << 62) == (3ULL << 62) - 1);
  // uniform_int(-10, 10) = -10 + floor(x * 21 / 2^64)
  Scripted lo{{5}}, hi{{~0ULL}};
  CHECK(uniform_int(lo, -10, 10) == -10);
  CHECK(uniform_int(hi, -10, 10) == 10);
  Scripted full{{0x8000000000000000ULL}};
  CHECK(uniform_int(full, INT64_MIN, INT64_MAX) == 0);
}

TEST_CASE("bernoulli and categorical known answers", "[random]") {
  Rng g(5);
  RefXoshiro256ss ref = RefXoshiro256ss::seeded(5);
  for (int i = 0; i < 1000; ++i) {
    const double u = std::ldexp(static_cast<double>(ref.next() >> 11), -53);
    REQUIRE(bernoulli(g, 0.3) == (u < 0.3));
  }
  Rng h(6);
  for (int i = 0; i < 100; ++i) {
    CHECK_FALSE(bernoulli(h, 0.0));
    CHECK(bernoulli(h, 1.0));
  }
  // weights 1,2,3,4: index i iff u*10 in [c_i, c_{i+1}) with c = 0,1,3,6,10 (all exact).
  const std::vector<double> w{1, 2, 3, 4};
  Rng c(7);
  RefXoshiro256ss cref = RefXoshiro256ss::seeded(7);
  for (int i = 0; i < 1000; ++i) {
    const double u = std::ldexp(static_cast<double>(cref.next() >> 11), -53) * 10;
    const int expect = u < 1 ? 0 : u < 3 ? 1 : u < 6 ? 2 : 3;
    REQUIRE(categorical(c, w) == expect);
  }
  // zero weights are never chosen, even when rounding would run past the end
  const std::vector<double> z{0, 1, 0};
  Scripted top{{~0ULL}};
  CHECK(categorical(top, z) == 1);
}

TEST_CASE("Poisson inversion equals an independent inversion of the CDF", "[random]") {
  // For mean < 10 the sampler inverts the CDF with one uniform: k = min{k : u < F(k)}.
  // Recompute with a long double CDF from the reference stream; rounding can only matter
  // when u is within ~1e-15 of some F(k), which the fixed seed shows does not happen here.
  for (double mean : {0.25, 3.5, 9.5}) {
    PoissonSampler ps(mean);
    Rng g(11);
    RefXoshiro256ss ref = RefXoshiro256ss::seeded(11);
    for (int i = 0; i < 2000; ++i) {
      const long double u = std::ldexp(static_cast<long double>(ref.next() >> 11), -53);
      long double p = std::exp(-static_cast<long double>(mean)), F = p;
      int k = 0;
      while (!(u < F)) {
        ++k;
        p *= mean / k;
        F += p;
      }
      REQUIRE(ps(g) == k);
    }
  }
}

TEST_CASE("sampler regression pins (frozen outputs of this implementation)", "[random]") {
  // These values are NOT derived independently: they freeze the stream contract of PTRS,
  // BTRS, the alias table and multinomial so that any change of algorithm (which would change
  // every published experiment) is noticed. Their correctness is established by the
  // chi-square tests below; see docs/random.md before changing them.
  Rng g(derive_seed(2003, 0, Purpose::kTest));
  std::ostringstream os;
  PoissonSampler big(47.3);
  for (int i = 0; i < 8; ++i) os << big(g) << ' ';
  BinomialSampler bt(1000, 0.4);
  for (int i = 0; i < 8; ++i) os << bt(g) << ' ';
  const std::vector<double> w{0.1, 0.2, 0.3, 0.4, 1.5};
  AliasTable at(w);
  for (int i = 0; i < 8; ++i) os << at(g) << ' ';
  for (auto c : multinomial(g, 100, w)) os << c << ' ';
  CHECK(os.str() ==
        "53 55 41 55 45 46 50 42 388 411 409 396 421 411 427 393 4 2 4 4 4 4 2 4 1 11 10 13 65 ");
}

// ======================================================================================
// Distribution tests
// ======================================================================================

TEST_CASE("uniform01 mean and variance (Hoeffding bounds)", "[random]") {
  // X = u in [0,1): P(|mean - 1/2| >= t) <= 2 exp(-2 N t^2); Y = (u - 1/2)^2 in [0, 1/4]:
  // P(|mean(Y) - 1/12| >= t) <= 2 exp(-2 N t^2 / (1/4)^2). Each set to 5e-10 (total 1e-9).
  // E[u] for the 53-bit grid is 1/2 - 2^-54 and E[(u-1/2)^2] = 1/12 + 2^-106/6: both far
  // inside the bounds.
  const uint64_t seed = 314159;
  const int N = 4'000'000;
  Rng g(seed);
  double s1 = 0, s2 = 0;
  for (int i = 0; i < N; ++i) {
    const double u = uniform01(g);
    REQUIRE(u >= 0.0);
    REQUIRE(u < 1.0);
    s1 += u;
    s2 += (u - 0.5) * (u - 0.5);
  }
  const double log_term = std::log(2 / 5e-10);
  const double t1 = std::sqrt(log_term / (2.0 * N));
  const double t2 = std::sqrt(log_term / (2.0 * N) / 16);
  INFO("seed " << seed << " mean " << s1 / N << " second moment " << s2 / N);
  CHECK(std::abs(s1 / N - 0.5) < t1);
  CHECK(std::abs(s2 / N - 1.0 / 12) < t2);
}

TEST_CASE("uniform_below chi-square - and the test detects modulo bias", "[random]") {
  const int N = 600'000;
  for (uint64_t n : {2ULL, 7ULL, 100ULL}) {
    std::vector<double> pmf(n, 1.0 / static_cast<double>(n));
    check_pmf("uniform_below", 1000 + n, N, pmf,
              [&](Rng& g) { return static_cast<int64_t>(uniform_below(g, n)); });
  }
  // n = 3*2^62 in three equal thirds: Lemire must be uniform, while x mod n (which maps
  // [0, 2^62) twice) gives probabilities 1/2, 1/4, 1/4 and must be rejected: this shows the
  // statistic has power against the classic bias.
  const uint64_t n = 3ULL << 62;
  const std::vector<double> thirds{1.0 / 3, 1.0 / 3, 1.0 / 3};
  check_pmf("uniform_below 3*2^62", 77, N, thirds,
            [&](Rng& g) { return static_cast<int64_t>(uniform_below(g, n) >> 62); });
  Rng g(77);
  std::vector<int64_t> biased(3, 0);
  for (int i = 0; i < N; ++i) biased[(g() % n) >> 62]++;
  CHECK(chi_square(biased, thirds) > chi_square_threshold(2));
}

TEST_CASE("categorical and alias table chi-square", "[random]") {
  const std::vector<double> w{1, 2, 3, 4, 0.5, 7.25};
  double total = 0;
  for (double x : w) total += x;
  std::vector<double> pmf;
  for (double x : w) pmf.push_back(x / total);
  check_pmf("categorical", 21, 500'000, pmf, [&](Rng& g) { return categorical(g, w); });
  check_pmf("alias(6)", 22, 500'000, pmf, [&](Rng& g) { return AliasTable(w)(g); });
  // 200 uneven weights from a fixed generator; probabilities from the weights themselves.
  Rng wg(23);
  std::vector<double> big(200);
  double bt = 0;
  for (auto& x : big) bt += (x = 1 + 50 * uniform01(wg));
  std::vector<double> bpmf;
  for (double x : big) bpmf.push_back(x / bt);
  AliasTable at(big);
  for (int i = 0; i < 200; ++i) CHECK(at.probability(i) == Approx(bpmf[i]).epsilon(1e-12));
  check_pmf("alias(200)", 24, 2'000'000, bpmf, [&](Rng& g) { return at(g); });
  CHECK_THROWS_AS(AliasTable(std::vector<double>{0, 0}), InputError);
  CHECK_THROWS_AS(AliasTable(std::vector<double>{1, -1}), InputError);
}

TEST_CASE("Poisson chi-square (inversion and PTRS)", "[random]") {
  for (double mean : {0.3, 3.5, 9.99, 10.0, 47.3, 1234.5}) {
    PoissonSampler ps(mean);
    check_pmf("poisson", 31, 1'000'000, poisson_pmf(mean), [&](Rng& g) { return ps(g); });
  }
  Rng g(1);
  CHECK(PoissonSampler(0)(g) == 0);
  // a huge mean: mean and variance both ~ 1e12 (z-test at 7 sigma for 1000 draws: CLT).
  PoissonSampler huge(1e12);
  double s = 0;
  for (int i = 0; i < 1000; ++i) s += static_cast<double>(huge(g)) - 1e12;
  CHECK(std::abs(s / 1000) < 7 * std::sqrt(1e12 / 1000));
  CHECK_THROWS_AS(PoissonSampler(-1), InputError);
  CHECK_THROWS_AS(PoissonSampler(NAN), InputError);
}

TEST_CASE("binomial chi-square (inversion and BTRS) and multinomial", "[random]") {
  for (auto [n, p] :
       {std::pair{20, 0.3}, {20, 0.8}, {1000, 0.4}, {1000, 0.9}, {50, 0.5}, {100000, 0.01}}) {
    BinomialSampler bs(n, p);
    check_pmf("binomial", 41, 1'000'000, binomial_pmf(n, p), [&](Rng& g) { return bs(g); });
  }
  // multinomial(5; 0.2, 0.3, 0.5): joint chi-square over all 21 outcomes (pmf multinomial).
  const std::vector<double> p{0.2, 0.3, 0.5};
  std::vector<double> pmf;
  std::vector<std::array<int, 2>> outcome;
  for (int a = 0; a <= 5; ++a)
    for (int b = 0; a + b <= 5; ++b) {
      const int c = 5 - a - b;
      const double coef =
          std::tgamma(6.0) / (std::tgamma(a + 1.0) * std::tgamma(b + 1.0) * std::tgamma(c + 1.0));
      pmf.push_back(coef * std::pow(0.2, a) * std::pow(0.3, b) * std::pow(0.5, c));
      outcome.push_back({a, b});
    }
  check_pmf("multinomial", 43, 1'000'000, pmf, [&](Rng& g) {
    const auto c = multinomial(g, 5, p);
    REQUIRE(c[0] + c[1] + c[2] == 5);
    for (std::size_t i = 0; i < outcome.size(); ++i)
      if (outcome[i][0] == c[0] && outcome[i][1] == c[1]) return static_cast<int64_t>(i);
    FAIL("impossible outcome");
    return int64_t{0};
  });
  Rng g(3);
  const auto big = multinomial(g, 1'000'000'000, std::vector<double>{1, 0, 2, 1});
  CHECK(big[0] + big[1] + big[2] + big[3] == 1'000'000'000);
  CHECK(big[1] == 0);
  CHECK_THROWS_AS(BinomialSampler(-1, 0.5), InputError);
  CHECK_THROWS_AS(BinomialSampler(5, 1.5), InputError);
}

TEST_CASE("log_factorial and the Stirling tail", "[random]") {
  for (int k : {0, 1, 5, 20, 21, 22, 50, 1000, 1000000})
    CHECK(log_factorial(k) == Approx(std::lgamma(k + 1.0)).epsilon(1e-14).margin(1e-14));
  // Reference: lgamma(k+1) minus Stirling's formula, which loses ~1e-16 * lgamma(k+1) to
  // cancellation; the 3-term series has truncation error < 1/(1680 (k+1)^7) <= 3.4e-11 at k >= 10.
  for (int k : {0, 3, 9, 10, 11, 100, 100000}) {
    const double k1 = k + 1;
    const double expect =
        std::lgamma(k1) - ((k + 0.5) * std::log(k1) - k1 + 0.5 * std::log(2 * std::numbers::pi));
    const double tol = 1 / (1680 * std::pow(k1, 7)) + 4e-16 * (std::lgamma(k1) + 1);
    CHECK(std::abs(detail::stirling_tail(k) - expect) < tol);
  }
}

// ======================================================================================
// Stream derivation
// ======================================================================================

TEST_CASE("derive_stream: same triple same stream - different triples differ", "[random]") {
  Rng a = derive_stream(17, 3, Purpose::kExploration),
      b = derive_stream(17, 3, Purpose::kExploration);
  for (int i = 0; i < 100; ++i) REQUIRE(a() == b());
  CHECK(derive_stream(17, 3, "exploration")() ==
        derive_stream(17, 3, purpose_tag("exploration"))());
  static_assert(purpose_tag("") == 0xcbf29ce484222325ULL);   // FNV-1a offset basis
  static_assert(purpose_tag("a") == 0xaf63dc4c8601ec8cULL);  // published FNV-1a 64 test vector
  // first outputs of 20 seeds x 50 runs x 6 purposes: all 6000 distinct
  std::set<uint64_t> firsts;
  for (uint64_t seed = 0; seed < 20; ++seed)
    for (uint64_t run = 0; run < 50; ++run)
      for (uint64_t p = 1; p <= 6; ++p)
        firsts.insert(derive_stream(seed, run, static_cast<Purpose>(p))());
  CHECK(firsts.size() == 6000);
  // Bit independence of neighbouring streams: popcount(x_r ^ x_{r+1}) over many first words
  // has mean 32 for independent streams; Hoeffding over M pairs of values in [0,64]:
  // P(|mean - 32| >= t) <= 2 exp(-2 M t^2 / 64^2) = 1e-9.
  const int M = 100000;
  double s = 0;
  for (int r = 0; r < M; ++r)
    s += std::popcount(derive_stream(5, r, Purpose::kModel)() ^
                       derive_stream(5, r + 1, Purpose::kModel)());
  const double t = 64 * std::sqrt(std::log(2 / 1e-9) / (2.0 * M));
  CHECK(std::abs(s / M - 32) < t);
  // streams of one seed and neighbouring purposes, and neighbouring seeds
  double s2 = 0;
  for (int r = 0; r < M; ++r)
    s2 += std::popcount(derive_stream(r, 0, Purpose::kModel)() ^
                        derive_stream(r + 1, 0, Purpose::kModel)());
  CHECK(std::abs(s2 / M - 32) < t);
}

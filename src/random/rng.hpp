#pragma once
/// \file
/// Reproducible randomness: a fixed published generator, stream derivation, and samplers with
/// fixed algorithms (never `std::` distributions, whose output is implementation-defined).
///
///   Xoshiro256ss    xoshiro256** 1.0 (Blackman & Vigna 2018), state seeded by SplitMix64.
///   derive_stream   (root_seed, run, purpose) -> independent generator; results never depend on
///                   thread count or scheduling because every consumer derives its own stream.
///   uniform01       double in [0,1) from the top 53 bits.
///   uniform_below   unbiased integer in [0,n), Lemire's nearly-divisionless method (2019).
///   bernoulli, categorical (linear scan), AliasTable (Vose 1991),
///   poisson         inversion for mean < 10, PTRS (Hoermann 1993) otherwise,
///   binomial        inversion for n*min(p,1-p) < 10, BTRS (Hoermann 1993) otherwise,
///   multinomial     sequential conditional binomials.
///
/// The integer samplers and uniform01 are bitwise reproducible everywhere (integer arithmetic
/// and exact double operations only). The Poisson and binomial samplers also call std::log,
/// std::exp and std::sqrt; sqrt is correctly rounded by IEEE 754, log/exp are not required to
/// be, so on a libm that differs from glibc's in the last bit a draw could differ, but only
/// when an acceptance comparison falls within one ulp of its threshold. See docs/random.md.
#include <array>
#include <cmath>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

namespace qdecomp {

// ---------------------------------------------------------------------------------------
// Generators
// ---------------------------------------------------------------------------------------

/// SplitMix64 (Steele, Lea & Flood 2014; reference C code by Vigna, public domain): used to
/// expand one 64-bit seed into generator state and as the mixing function of derive_stream.
class SplitMix64 {
 public:
  using result_type = std::uint64_t;
  explicit constexpr SplitMix64(std::uint64_t seed) : state_(seed) {}
  constexpr std::uint64_t operator()() {
    state_ += 0x9e3779b97f4a7c15ULL;
    return mix(state_);
  }
  /// The output function alone (a bijection of 64-bit words; Stafford's "Mix13").
  static constexpr std::uint64_t mix(std::uint64_t z) {
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    return z ^ (z >> 31);
  }
  static constexpr std::uint64_t min() { return 0; }
  static constexpr std::uint64_t max() { return ~std::uint64_t{0}; }

 private:
  std::uint64_t state_;
};

/// xoshiro256** 1.0 (Blackman & Vigna, "Scrambled linear pseudorandom number generators",
/// 2018; reference code https://prng.di.unimi.it/xoshiro256starstar.c). Period 2^256 - 1.
/// Satisfies std::uniform_random_bit_generator.
class Xoshiro256ss {
 public:
  using result_type = std::uint64_t;

  /// State = the first four outputs of SplitMix64(seed), as recommended by the authors.
  explicit constexpr Xoshiro256ss(std::uint64_t seed) : s_{} {
    SplitMix64 sm(seed);
    for (auto& w : s_) w = sm();
  }
  /// Raw state (must not be all zero).
  explicit constexpr Xoshiro256ss(const std::array<std::uint64_t, 4>& state) : s_(state) {}

  constexpr std::uint64_t operator()() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  /// Equivalent to 2^128 calls (the reference jump()): gives 2^128 non-overlapping blocks.
  constexpr void jump() {
    constexpr std::uint64_t kJump[] = {0x180ec6d33cfd0abaULL, 0xd5a61266f0c9392cULL,
                                       0xa9582618e03fc9aaULL, 0x39abdc4529b1661cULL};
    std::array<std::uint64_t, 4> t{};
    for (std::uint64_t j : kJump)
      for (int b = 0; b < 64; ++b) {
        if (j & (std::uint64_t{1} << b))
          for (int i = 0; i < 4; ++i) t[i] ^= s_[i];
        (*this)();
      }
    s_ = t;
  }

  constexpr const std::array<std::uint64_t, 4>& state() const { return s_; }
  static constexpr std::uint64_t min() { return 0; }
  static constexpr std::uint64_t max() { return ~std::uint64_t{0}; }
  friend constexpr bool operator==(const Xoshiro256ss&, const Xoshiro256ss&) = default;

 private:
  static constexpr std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::array<std::uint64_t, 4> s_;
};

/// The project's generator.
using Rng = Xoshiro256ss;

// ---------------------------------------------------------------------------------------
// Stream derivation
// ---------------------------------------------------------------------------------------

/// What a stream is used for. The numeric values are part of the reproducibility contract:
/// never renumber; add new purposes with new values (or use purpose_tag("name")).
enum class Purpose : std::uint64_t {
  kModel = 1,        ///< generating a random MDP
  kEnvironment = 2,  ///< sampling transitions while acting
  kExploration = 3,  ///< exploration choices of a learner (epsilon-greedy etc.)
  kLearner = 4,      ///< other randomness inside a learner (initialisation, tie breaking)
  kEvaluation = 5,   ///< evaluation rollouts
  kTest = 6,         ///< tests
};

/// A 64-bit tag for a purpose named by a string: FNV-1a 64 of its bytes (fixed algorithm).
constexpr std::uint64_t purpose_tag(std::string_view name) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (char c : name) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return h;
}

/// The 64-bit seed of stream (root_seed, run, purpose_tag):
///   h = mix(mix(mix(root_seed ^ K1) ^ run ^ K2) ^ purpose_tag ^ K3), mix = SplitMix64::mix.
/// For fixed root (and run) the map is a bijection of run (of the tag), so streams of one root
/// differ in seed for all distinct runs of one purpose and all distinct purposes of one run;
/// other pairs collide with probability about 2^-64 each.
constexpr std::uint64_t derive_seed(std::uint64_t root_seed, std::uint64_t run,
                                    std::uint64_t purpose_tag) {
  std::uint64_t h = SplitMix64::mix(root_seed ^ 0x6a09e667f3bcc908ULL);
  h = SplitMix64::mix(h ^ run ^ 0xbb67ae8584caa73bULL);
  return SplitMix64::mix(h ^ purpose_tag ^ 0x3c6ef372fe94f82bULL);
}
constexpr std::uint64_t derive_seed(std::uint64_t root_seed, std::uint64_t run, Purpose purpose) {
  return derive_seed(root_seed, run, static_cast<std::uint64_t>(purpose));
}

/// The generator of stream (root_seed, run, purpose): Xoshiro256ss(derive_seed(...)).
constexpr Rng derive_stream(std::uint64_t root_seed, std::uint64_t run, Purpose purpose) {
  return Rng(derive_seed(root_seed, run, purpose));
}
constexpr Rng derive_stream(std::uint64_t root_seed, std::uint64_t run, std::uint64_t purpose_tag) {
  return Rng(derive_seed(root_seed, run, purpose_tag));
}
inline Rng derive_stream(std::uint64_t root_seed, std::uint64_t run, std::string_view purpose) {
  return Rng(derive_seed(root_seed, run, purpose_tag(purpose)));
}

// ---------------------------------------------------------------------------------------
// Samplers. G is any generator with `std::uint64_t operator()()` returning 64 uniform bits.
// ---------------------------------------------------------------------------------------

/// Uniform double in [0, 1): the top 53 bits times 2^-53 (all values k * 2^-53, k < 2^53).
template <class G>
inline double uniform01(G& g) {
  return static_cast<double>(g() >> 11) * 0x1.0p-53;
}

/// Unbiased uniform integer in [0, n), n >= 1: Lemire, "Fast random integer generation in an
/// interval", ACM TOMACS 2019 (nearly divisionless). Consumes one word except with probability
/// (2^64 mod n) / 2^64, when it rejects and draws again.
template <class G>
inline std::uint64_t uniform_below(G& g, std::uint64_t n) {
  __extension__ using u128 = unsigned __int128;
  std::uint64_t x = g();
  u128 m = static_cast<u128>(x) * n;
  std::uint64_t l = static_cast<std::uint64_t>(m);
  if (l < n) {
    const std::uint64_t t = (0 - n) % n;  // 2^64 mod n
    while (l < t) {
      x = g();
      m = static_cast<u128>(x) * n;
      l = static_cast<std::uint64_t>(m);
    }
  }
  return static_cast<std::uint64_t>(m >> 64);
}

/// Uniform integer in [lo, hi] (inclusive; lo <= hi), via uniform_below(hi - lo + 1). The full
/// range [INT64_MIN, INT64_MAX] takes one raw word.
template <class G>
inline std::int64_t uniform_int(G& g, std::int64_t lo, std::int64_t hi) {
  const std::uint64_t span = static_cast<std::uint64_t>(hi) - static_cast<std::uint64_t>(lo);
  const std::uint64_t off = span == ~std::uint64_t{0} ? g() : uniform_below(g, span + 1);
  return static_cast<std::int64_t>(static_cast<std::uint64_t>(lo) + off);
}

/// True with probability p (uniform01(g) < p; one word; p <= 0 never, p >= 1 always).
template <class G>
inline bool bernoulli(G& g, double p) {
  return uniform01(g) < p;
}

/// Index i with probability weights[i] / sum(weights) by a linear scan (one word). Weights
/// must be finite, non-negative, with a positive sum; best for small vectors (use AliasTable
/// for large ones). Draw: u = uniform01 * total (total summed left to right), return the first
/// i with u < w_0 + ... + w_i; if rounding leaves none, the last index of positive weight.
template <class G>
inline int categorical(G& g, std::span<const double> weights) {
  double total = 0;
  for (double w : weights) total += w;
  const double u = uniform01(g) * total;
  double cum = 0;
  int last = 0;
  for (std::size_t i = 0; i < weights.size(); ++i) {
    if (weights[i] > 0) last = static_cast<int>(i);
    cum += weights[i];
    if (u < cum) return static_cast<int>(i);
  }
  return last;
}

/// Walker's alias method with Vose's O(n) construction ("A linear algorithm for generating
/// random numbers with a given distribution", IEEE TSE 1991). Sampling: i = uniform_below(n),
/// then i if uniform01 < threshold[i] else alias[i] (two words). Construction is a fixed
/// sequence of double operations, so the table is the same on every IEEE platform.
class AliasTable {
 public:
  AliasTable() = default;
  /// Throws InputError unless weights are finite, non-negative, not all zero.
  explicit AliasTable(std::span<const double> weights);
  int size() const { return static_cast<int>(threshold_.size()); }
  template <class G>
  int operator()(G& g) const {
    const auto i = static_cast<std::size_t>(uniform_below(g, threshold_.size()));
    return uniform01(g) < threshold_[i] ? static_cast<int>(i) : alias_[i];
  }
  /// Probability of choosing i implied by the table (for tests).
  double probability(int i) const;

 private:
  std::vector<double> threshold_;
  std::vector<int> alias_;
};

/// log(k!) for k >= 0: exact products for k <= 20 (then one correctly rounded log), the
/// Stirling series (as in NumPy's random_loggam) above. Avoids std::lgamma, whose accuracy
/// differs between C libraries.
double log_factorial(std::int64_t k);

namespace detail {
/// Stirling tail log(k!) - [(k+1/2) log(k+1) - (k+1) + log(2 pi)/2] (k >= 0 integral), used by
/// PTRS and BTRS: exact for k <= 9, the asymptotic series 1/12k' - 1/360k'^3 + 1/1260k'^5 (k' =
/// k+1) above..
double stirling_tail(double k);
}  // namespace detail

/// Poisson(mean) sampler for a fixed mean >= 0 (precomputes constants; cheap to copy).
///   mean < 10: inversion by sequential search from k = 0 (one word per draw, except that a
///     draw that reaches k > mean + 10 sqrt(mean) + 10 without success restarts; the ignored
///     tail has probability < 1e-20);
///   mean >= 10: PTRS, transformed rejection with squeeze (Hoermann, "The transformed rejection
///     method for generating Poisson random variables", Insurance: Math. & Econ. 12, 1993),
///     constants as in the paper and NumPy's random_poisson_ptrs; two words per trial.
class PoissonSampler {
 public:
  /// Throws InputError unless 0 <= mean <= 1e15 (finite).
  explicit PoissonSampler(double mean);
  double mean() const { return mean_; }
  template <class G>
  std::int64_t operator()(G& g) const;

 private:
  double mean_;
  // inversion
  double exp_neg_mean_ = 0, bound_ = 0;
  // PTRS
  double b_ = 0, a_ = 0, inv_alpha_ = 0, vr_ = 0;
};

template <class G>
std::int64_t PoissonSampler::operator()(G& g) const {
  if (mean_ < 10) {
    if (mean_ == 0) return 0;
    for (;;) {
      double u = uniform01(g);
      double p = exp_neg_mean_;
      std::int64_t k = 0;
      while (u >= p) {
        u -= p;
        ++k;
        if (k > bound_) break;
        p *= mean_ / static_cast<double>(k);
      }
      if (k <= bound_) return k;
    }
  }
  for (;;) {
    const double u = uniform01(g) - 0.5;
    const double v = uniform01(g);
    const double us = 0.5 - std::fabs(u);
    const double kd = std::floor((2 * a_ / us + b_) * u + mean_ + 0.43);
    if (us >= 0.07 && v <= vr_) return static_cast<std::int64_t>(kd);
    if (kd < 0 || (us < 0.013 && v > us)) continue;
    // log f(k) = log(mean^k e^-mean / k!) with log k! = Stirling's formula + stirling_tail(k),
    // rearranged so that the large terms cancel analytically (log1p of the relative distance).
    const double k1 = kd + 1;
    const double log_pk = (k1 - mean_) + kd * std::log1p((mean_ - k1) / k1) - 0.5 * std::log(k1) -
                          0.91893853320467274178 - detail::stirling_tail(kd);
    if (std::log(v * inv_alpha_ / (a_ / (us * us) + b_)) <= log_pk)
      return static_cast<std::int64_t>(kd);
  }
}

/// One Poisson(mean) draw (constructs a PoissonSampler; hoist it out of loops).
template <class G>
inline std::int64_t poisson(G& g, double mean) {
  return PoissonSampler(mean)(g);
}

/// Binomial(n, p) sampler for fixed n >= 0, p in [0, 1]. With q = min(p, 1-p) (the draw for
/// p > 1/2 is n minus a draw for 1 - p):
///   n*q < 10: inversion by sequential search from 0 (as NumPy's random_binomial_inversion,
///     restarting past bound n*q + 10 sqrt(n*q*(1-q) + 1));
///   n*q >= 10: BTRS, transformed rejection with squeeze (Hoermann, "The generation of binomial
///     random variates", J. Stat. Comput. Simul. 46, 1993), two words per trial.
class BinomialSampler {
 public:
  /// Throws InputError unless n >= 0 and 0 <= p <= 1.
  BinomialSampler(std::int64_t n, double p);
  template <class G>
  std::int64_t operator()(G& g) const;

 private:
  std::int64_t n_;
  double p_;  // min(p, 1-p)
  bool flip_;
  // inversion
  double q_pow_n_ = 0, bound_ = 0;
  // BTRS
  double b_ = 0, a_ = 0, c_ = 0, vr_ = 0, alpha_ = 0, r_ = 0, m_ = 0, tail_m_ = 0;
  template <class G>
  std::int64_t draw(G& g) const;
};

template <class G>
std::int64_t BinomialSampler::operator()(G& g) const {
  const std::int64_t k = draw(g);
  return flip_ ? n_ - k : k;
}

template <class G>
std::int64_t BinomialSampler::draw(G& g) const {
  if (n_ == 0 || p_ == 0) return 0;
  const double nd = static_cast<double>(n_);
  if (nd * p_ < 10) {
    const double q = 1 - p_;
    for (;;) {
      double u = uniform01(g);
      double px = q_pow_n_;
      std::int64_t x = 0;
      while (u >= px) {
        u -= px;
        ++x;
        if (x > bound_) break;
        px = px * (static_cast<double>(n_ - x + 1) * p_) / (static_cast<double>(x) * q);
      }
      if (x <= bound_) return x;
    }
  }
  for (;;) {
    const double u = uniform01(g) - 0.5;
    double v = uniform01(g);
    const double us = 0.5 - std::fabs(u);
    const double kd = std::floor((2 * a_ / us + b_) * u + c_);
    if (kd < 0 || kd > nd) continue;
    if (us >= 0.07 && v <= vr_) return static_cast<std::int64_t>(kd);
    // log acceptance ratio log f(k)/f(m) (Hoermann's step 3.3), with the factorials written as
    // Stirling's formula plus detail::stirling_tail so that no large terms cancel.
    v = std::log(v * alpha_ / (a_ / (us * us) + b_));
    const double bound = (m_ + 0.5) * std::log((m_ + 1) / (r_ * (nd - m_ + 1))) +
                         (nd + 1) * std::log((nd - m_ + 1) / (nd - kd + 1)) +
                         (kd + 0.5) * std::log(r_ * (nd - kd + 1) / (kd + 1)) + tail_m_ -
                         detail::stirling_tail(kd) - detail::stirling_tail(nd - kd);
    if (v <= bound) return static_cast<std::int64_t>(kd);
  }
}

/// One Binomial(n, p) draw (constructs a BinomialSampler; hoist it out of loops).
template <class G>
inline std::int64_t binomial(G& g, std::int64_t n, double p) {
  return BinomialSampler(n, p)(g);
}

/// Multinomial(n, probabilities): counts[i] for i = 0..K-1 summing to n, by sequential
/// conditional binomials: counts[i] ~ Binomial(n - counts[0..i-1], p_i / (1 - p_0 - ... -
/// p_{i-1})), stopping when nothing remains; the last category with positive probability takes
/// the rest. Probabilities must be non-negative with a positive sum (they are normalised;
/// the remaining mass is recomputed as a suffix sum so that rounding cannot make it negative).
template <class G>
void multinomial(G& g, std::int64_t n, std::span<const double> probabilities,
                 std::span<std::int64_t> counts);

template <class G>
inline std::vector<std::int64_t> multinomial(G& g, std::int64_t n,
                                             std::span<const double> probabilities) {
  std::vector<std::int64_t> counts(probabilities.size());
  multinomial(g, n, probabilities, std::span<std::int64_t>(counts));
  return counts;
}

template <class G>
void multinomial(G& g, std::int64_t n, std::span<const double> probabilities,
                 std::span<std::int64_t> counts) {
  const std::size_t K = probabilities.size();
  std::vector<double> suffix(K + 1, 0.0);
  for (std::size_t i = K; i-- > 0;) suffix[i] = suffix[i + 1] + probabilities[i];
  std::size_t last = 0;
  for (std::size_t i = 0; i < K; ++i)
    if (probabilities[i] > 0) last = i;
  std::int64_t left = n;
  for (std::size_t i = 0; i < K; ++i) {
    counts[i] = 0;
    if (left == 0 || probabilities[i] <= 0) continue;
    if (i == last) {
      counts[i] = left;
      left = 0;
      continue;
    }
    double q = probabilities[i] / suffix[i];
    if (q > 1) q = 1;
    counts[i] = BinomialSampler(left, q)(g);
    left -= counts[i];
  }
}

}  // namespace qdecomp

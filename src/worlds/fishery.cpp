#include "qdecomp/worlds/fishery.hpp"

#include <algorithm>
#include <cmath>
#include <complex>
#include <map>
#include <stdexcept>
#include <string>

#include <unsupported/Eigen/FFT>

#include "qdecomp/mdp/error.hpp"

namespace qdecomp {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw InputError("fishery: " + what);
}

double ricker(const FisheryOptions& o, double x) {
  return x * std::exp(o.growth_rate * (1 - x / o.carrying_capacity));
}

std::int64_t rounded_ricker(const FisheryOptions& o, std::int64_t x) {
  return std::llround(ricker(o, static_cast<double>(x)));
}

/// Upper tail of P ~ Poisson(mean) beyond n (mean <= n): P(P > n) and E[(P - n)^+], summed
/// upward from n + 1 with the ratio recurrence until the geometric bound of the rest is below
/// `tail`; `error` bounds what is left out (of the probability and of the mean).
struct UpperTail {
  double probability = 0, excess = 0, error = 0;
};
UpperTail poisson_upper_tail(std::int64_t n, double mean, double tail) {
  UpperTail out;
  if (mean == 0) return out;
  double p = poisson_pmf(n + 1, mean);
  for (std::int64_t c = n + 1;; ++c) {
    out.probability += p;
    out.excess += static_cast<double>(c - n) * p;
    const double r = mean / static_cast<double>(c + 1);  // < 1 since c >= n >= mean
    // sum_{i>=1} p r^i = p r/(1-r); sum_{i>=1} (c - n + i) p r^i <= (c - n + 1/(1-r)) p r/(1-r)
    const double rest = p * r / (1 - r);
    const double rest_excess = (static_cast<double>(c - n) + 1 / (1 - r)) * rest;
    if (rest_excess < tail || p == 0) {
      out.error = rest_excess + rest;
      break;
    }
    p *= r;
  }
  out.error += 0x1p-50 * (out.probability + out.excess);
  return out;
}

/// One region's count N ~ Bin(f, 1/n) mixed over the upper tail of P ~ Poisson(lambda N)
/// beyond N: P(P > N) and E[(P - N)^+], with `error` (the tails' left-out part, bounding both)
/// and `neglected` (the binomial's left-out mass, on which either can be up to 1 resp. f).
struct RegionOverflow {
  double probability = 0, excess = 0, error = 0, neglected = 0;
};
RegionOverflow region_overflow(const FisheryOptions& o, std::int64_t f, double lambda,
                               double tail) {
  const PmfWindow counts = binomial_window(f, 1.0 / o.boats, tail);
  RegionOverflow out;
  out.neglected = counts.neglected;
  for (std::size_t i = 0; i < counts.p.size(); ++i) {
    const std::int64_t N = counts.lo + static_cast<std::int64_t>(i);
    const UpperTail t = poisson_upper_tail(N, lambda * static_cast<double>(N), tail);
    out.probability += counts.p[i] * t.probability;
    out.excess += counts.p[i] * t.excess;
    out.error += counts.p[i] * t.error;
  }
  return out;
}

/// Adds weight * law shifted by `shift` into out (out.lo fixed, out.p large enough).
void add_shifted(PmfWindow& out, const PmfWindow& law, std::int64_t shift, double weight) {
  const std::int64_t start = law.lo + shift - out.lo;
  for (std::size_t i = 0; i < law.p.size(); ++i)
    out.p[static_cast<std::size_t>(start) + i] += weight * law.p[i];
}

/// Drops exact zeros at both ends of a window.
void trim(PmfWindow& w) {
  std::size_t a = 0, b = w.p.size();
  while (a + 1 < b && w.p[a] == 0) ++a;
  while (b > a + 1 && w.p[b - 1] == 0) --b;
  w.p = std::vector<double>(w.p.begin() + static_cast<std::ptrdiff_t>(a),
                            w.p.begin() + static_cast<std::ptrdiff_t>(b));
  w.lo += static_cast<std::int64_t>(a);
}

/// One boat fishing at rate lambda, the others idle: e = (f - N) + max(N - P, 0).
PmfWindow single_boat_law(const FisheryOptions& o, std::int64_t f, double lambda, double tail) {
  const PmfWindow counts = binomial_window(f, 1.0 / o.boats, tail);
  std::vector<PmfWindow> regions;
  regions.reserve(counts.p.size());
  std::int64_t lo = f, hi = 0;
  for (std::size_t i = 0; i < counts.p.size(); ++i) {
    const std::int64_t N = counts.lo + static_cast<std::int64_t>(i);
    regions.push_back(region_escapement(N, lambda, tail));
    lo = std::min(lo, f - N + regions.back().lo);
    hi = std::max(hi, f - N + regions.back().hi());
  }
  PmfWindow out{lo, std::vector<double>(static_cast<std::size_t>(hi - lo + 1), 0.0),
                counts.neglected};
  for (std::size_t i = 0; i < counts.p.size(); ++i) {
    const std::int64_t N = counts.lo + static_cast<std::int64_t>(i);
    add_shifted(out, regions[i], f - N, counts.p[i]);
    out.neglected += counts.p[i] * regions[i].neglected;
  }
  return out;
}

}  // namespace

/// n = 2, both fishing: mixture over f_1 ~ Bin(f, 1/2) of L(f_1, lambda_1) * L(f - f_1, lambda_2).
PmfWindow two_boat_law_direct(std::int64_t f, double lambda1, double lambda2, double tail) {
  const PmfWindow counts = binomial_window(f, 0.5, tail);
  std::vector<PmfWindow> first, second;
  std::int64_t lo = f, hi = 0;
  for (std::size_t i = 0; i < counts.p.size(); ++i) {
    const std::int64_t k = counts.lo + static_cast<std::int64_t>(i);
    first.push_back(region_escapement(k, lambda1, tail));
    second.push_back(region_escapement(f - k, lambda2, tail));
    lo = std::min(lo, first.back().lo + second.back().lo);
    hi = std::max(hi, first.back().hi() + second.back().hi());
  }
  PmfWindow out{lo, std::vector<double>(static_cast<std::size_t>(hi - lo + 1), 0.0),
                counts.neglected};
  for (std::size_t i = 0; i < counts.p.size(); ++i) {
    const PmfWindow& a = first[i];
    const PmfWindow& b = second[i];
    const double w = counts.p[i];
    double* dst = out.p.data() + (a.lo + b.lo - lo);
    for (std::size_t x = 0; x < a.p.size(); ++x) {
      const double wa = w * a.p[x];
      double* d = dst + x;
      for (std::size_t y = 0; y < b.p.size(); ++y) d[y] += wa * b.p[y];
    }
    out.neglected += w * (a.neglected + b.neglected);
  }
  return out;
}

std::int64_t two_boat_law_width(std::int64_t f, double lambda1, double lambda2, double tail) {
  const PmfWindow counts = binomial_window(f, 0.5, tail);
  std::int64_t lo = f, hi = 0;
  for (std::size_t i = 0; i < counts.p.size(); ++i) {
    const std::int64_t k = counts.lo + static_cast<std::int64_t>(i);
    // the windows of the laws themselves (the probabilities are a by-product here)
    const PmfWindow a = region_escapement(k, lambda1, tail);
    const PmfWindow b = region_escapement(f - k, lambda2, tail);
    lo = std::min(lo, a.lo + b.lo);
    hi = std::max(hi, a.hi() + b.hi());
  }
  return hi - lo + 1;
}

struct TwoBoatLawTable::Impl {
  /// One region's escapement law and its transform (split real and imaginary parts).
  struct Spectrum {
    std::int64_t lo = 0, hi = 0;
    double neglected = 0;
    std::vector<double> re, im;
  };
  std::int64_t n;
  double tail;
  Eigen::FFT<double> fft;
  std::map<double, std::map<std::int64_t, Spectrum>> cache;  // lambda -> k -> spectrum
  long fallbacks = 0;
  std::vector<double> time;
  std::vector<std::complex<double>> freq;

  Impl(std::int64_t size, double t) : n(size), tail(t) {
    fft.SetFlag(Eigen::FFT<double>::HalfSpectrum);
    time.resize(static_cast<std::size_t>(n));
    freq.resize(static_cast<std::size_t>(n / 2 + 1));
  }

  const Spectrum& spectrum(std::int64_t k, double lambda) {
    auto& by_k = cache[lambda];
    auto it = by_k.find(k);
    if (it != by_k.end()) return it->second;
    const PmfWindow law = region_escapement(k, lambda, tail);
    Spectrum s{law.lo, law.hi(), law.neglected, {}, {}};
    std::fill(time.begin(), time.end(), 0.0);
    for (std::size_t i = 0; i < law.p.size(); ++i)
      time[static_cast<std::size_t>((law.lo + static_cast<std::int64_t>(i)) % n)] += law.p[i];
    fft.fwd(freq, time);
    s.re.resize(freq.size());
    s.im.resize(freq.size());
    for (std::size_t w = 0; w < freq.size(); ++w) {
      s.re[w] = freq[w].real();
      s.im[w] = freq[w].imag();
    }
    return by_k.emplace(k, std::move(s)).first->second;
  }
};

TwoBoatLawTable::TwoBoatLawTable(std::int64_t transform_size, double tail) {
  if (transform_size < 2 || (transform_size & (transform_size - 1)) != 0)
    throw std::invalid_argument("TwoBoatLawTable: the transform size must be a power of two");
  impl_ = std::make_unique<Impl>(transform_size, tail);
}
TwoBoatLawTable::~TwoBoatLawTable() = default;
TwoBoatLawTable::TwoBoatLawTable(TwoBoatLawTable&&) noexcept = default;
TwoBoatLawTable& TwoBoatLawTable::operator=(TwoBoatLawTable&&) noexcept = default;
long TwoBoatLawTable::direct_fallbacks() const {
  return impl_->fallbacks;
}

void TwoBoatLawTable::forget_below(std::int64_t k) {
  for (auto& [lambda, by_k] : impl_->cache) by_k.erase(by_k.begin(), by_k.lower_bound(k));
}

EscapementLaw TwoBoatLawTable::law(std::int64_t f, double lambda1, double lambda2) {
  Impl& t = *impl_;
  const PmfWindow counts = binomial_window(f, 0.5, t.tail);
  // The region transforms (cached), and the law's window from theirs. A region wider than N
  // is wrapped in its transform, but then so is every law using it, and those are computed
  // directly.
  std::vector<const Impl::Spectrum*> first, second;
  std::int64_t lo = f, hi = 0;
  for (std::size_t i = 0; i < counts.p.size(); ++i) {
    const std::int64_t k = counts.lo + static_cast<std::int64_t>(i);
    first.push_back(&t.spectrum(k, lambda1));
    second.push_back(&t.spectrum(f - k, lambda2));
    lo = std::min(lo, first.back()->lo + second.back()->lo);
    hi = std::max(hi, first.back()->hi + second.back()->hi);
  }
  const std::int64_t width = hi - lo + 1;
  EscapementLaw out;
  if (width > t.n) {
    ++t.fallbacks;
    out.law = two_boat_law_direct(f, lambda1, lambda2, t.tail);
    return out;
  }
  const std::size_t m = static_cast<std::size_t>(t.n / 2 + 1);
  std::vector<double> re(m, 0.0), im(m, 0.0);
  double neglected = counts.neglected;
  for (std::size_t i = 0; i < counts.p.size(); ++i) {
    const Impl::Spectrum& a = *first[i];
    const Impl::Spectrum& b = *second[i];
    const double w = counts.p[i];
    const double *ar = a.re.data(), *ai = a.im.data(), *br = b.re.data(), *bi = b.im.data();
    for (std::size_t x = 0; x < m; ++x) {
      re[x] += w * (ar[x] * br[x] - ai[x] * bi[x]);
      im[x] += w * (ar[x] * bi[x] + ai[x] * br[x]);
    }
    neglected += w * (a.neglected + b.neglected);
  }
  for (std::size_t x = 0; x < m; ++x) t.freq[x] = {re[x], im[x]};
  t.fft.inv(t.time, t.freq, static_cast<Eigen::Index>(t.n));  // scaled by 1/N
  out.law.lo = lo;
  out.law.p.resize(static_cast<std::size_t>(width));
  for (std::int64_t e = lo; e <= hi; ++e)
    out.law.p[static_cast<std::size_t>(e - lo)] =
        std::max(0.0, t.time[static_cast<std::size_t>(e % t.n)]);
  // The rounding bound of the header comment.
  const double u = 0x1p-53, mu = 4 * u, gamma4 = 4 * u / (1 - 4 * u);
  const double eta = mu + gamma4 * (std::sqrt(2.0) + mu);
  const double eps = 2 * (std::log2(static_cast<double>(t.n)) + 1) * eta;
  const double growth = 1 + eps * std::sqrt(static_cast<double>(t.n));
  const double l2 =
      3 * eps * growth * growth + 2.02 * (static_cast<double>(counts.p.size()) + 4) * u + u;
  out.law.neglected = neglected + std::sqrt(static_cast<double>(width)) * l2;
  return out;
}

const char* to_string(FisheryGrowth g) {
  return g == FisheryGrowth::escapement ? "escapement" : "pre-harvest";
}

void FisheryOptions::validate() const {
  require(boats >= 1 && boats <= 1000,
          "boats = " + std::to_string(boats) + " (must be in [1, 1000])");
  require(end_below >= 1, "end-below = " + std::to_string(end_below) + " (must be >= 1)");
  require(initial_stock >= end_below && initial_stock <= kFisheryMaxStock,
          "initial stock f(0) = " + std::to_string(initial_stock) + " (must be in [end-below = " +
              std::to_string(end_below) + ", " + std::to_string(kFisheryMaxStock) + "])");
  require(growth_rate > 0 && growth_rate <= 3,
          "growth rate R = " + std::to_string(growth_rate) + " (must be in (0, 3])");
  require(carrying_capacity >= 1 && carrying_capacity <= static_cast<double>(kFisheryMaxStock),
          "carrying capacity f_max = " + std::to_string(carrying_capacity) + " (must be in [1, " +
              std::to_string(kFisheryMaxStock) + "])");
  require(efficiency > 0 && efficiency <= 1,
          "efficiency eta = " + std::to_string(efficiency) + " (must be in (0, 1])");
  require(effort_cost >= 0 && std::isfinite(effort_cost),
          "effort cost zeta = " + std::to_string(effort_cost) + " (must be finite and >= 0)");
  require(gamma > 0 && gamma < 1, "gamma = " + std::to_string(gamma) + " (must be in (0, 1))");
  require(max_seasons >= 1, "max seasons = " + std::to_string(max_seasons) + " (must be >= 1)");
}

FisheryOptions small_fishery_options() {
  FisheryOptions o;
  o.boats = 2;
  o.initial_stock = 1500;
  o.carrying_capacity = 2000;
  o.effort_cost = 10;
  return o;
}

std::int64_t fishery_next_stock(const FisheryOptions& o, std::int64_t f, std::int64_t e) {
  if (o.growth == FisheryGrowth::escapement) return rounded_ricker(o, e);
  return std::max<std::int64_t>(rounded_ricker(o, f) - (f - e), 0);
}

std::int64_t fishery_stock_bound(const FisheryOptions& o) {
  // The next stock from any stock <= F is <= max_{x <= F} round(G(x)) (G of the escapement,
  // or of the pre-harvest stock minus a catch >= 0). G increases up to f_max / R and decreases
  // after it, so the maximum over x <= F is at min(F, f_max / R) or at an integer next to it.
  const double peak = o.carrying_capacity / o.growth_rate;
  std::int64_t F = o.initial_stock;
  for (int round = 0; round < 1000; ++round) {
    const double x = std::min(static_cast<double>(F), peak);
    std::int64_t best = 0;
    for (std::int64_t c :
         {static_cast<std::int64_t>(std::floor(x)), static_cast<std::int64_t>(std::ceil(x))})
      if (c <= F) best = std::max(best, rounded_ricker(o, c));
    if (best <= F) return F;
    F = best;
  }
  return F;
}

FisherySeason sample_fishery_season(const FisheryOptions& o, std::int64_t f,
                                    std::span<const double> efforts, Rng& rng) {
  if (static_cast<int>(efforts.size()) != o.boats)
    throw std::invalid_argument("sample_fishery_season: one effort per boat needed");
  FisherySeason s;
  const std::vector<double> equal(static_cast<std::size_t>(o.boats), 1.0 / o.boats);
  s.region_stock = multinomial(rng, f, std::span<const double>(equal));
  s.catches.resize(efforts.size());
  s.rewards.resize(efforts.size());
  std::int64_t caught = 0;
  for (std::size_t j = 0; j < efforts.size(); ++j) {
    const double mean = o.efficiency * efforts[j] * static_cast<double>(s.region_stock[j]);
    const std::int64_t draw = mean > 0 ? poisson(rng, mean) : 0;
    s.catches[j] = std::min(draw, s.region_stock[j]);
    s.rewards[j] = static_cast<double>(s.catches[j]) - o.effort_cost * efforts[j] * efforts[j];
    caught += s.catches[j];
  }
  s.escapement = f - caught;
  s.next_stock = fishery_next_stock(o, f, s.escapement);
  s.ends = s.next_stock < o.end_below;
  return s;
}

PmfWindow region_escapement(std::int64_t k, double lambda, double tail) {
  if (k == 0 || lambda == 0) return PmfWindow{k, {1.0}, 0.0};
  const PmfWindow catches = poisson_window(lambda * static_cast<double>(k), tail);
  // e = k - c for c < k, and e = 0 for every c >= k (the cap).
  const std::int64_t hi = std::max<std::int64_t>(k - catches.lo, 0);
  const std::int64_t lo = std::max<std::int64_t>(k - catches.hi(), 0);
  PmfWindow out{lo, std::vector<double>(static_cast<std::size_t>(hi - lo + 1), 0.0),
                catches.neglected};
  for (std::size_t i = 0; i < catches.p.size(); ++i) {
    const std::int64_t c = catches.lo + static_cast<std::int64_t>(i);
    const std::int64_t e = std::max<std::int64_t>(k - c, 0);
    out.p[static_cast<std::size_t>(e - lo)] += catches.p[i];
  }
  return out;
}

EscapementLaw escapement_law(const FisheryOptions& o, std::int64_t f,
                             std::span<const double> efforts, double tail) {
  if (static_cast<int>(efforts.size()) != o.boats)
    throw std::invalid_argument("escapement_law: one effort per boat needed");
  if (f < 0) throw std::invalid_argument("escapement_law: negative stock");
  std::vector<int> fishing;
  for (int j = 0; j < o.boats; ++j) {
    if (!(efforts[j] >= 0 && efforts[j] <= 1))
      throw std::invalid_argument("escapement_law: effort outside [0, 1]");
    if (efforts[j] > 0) fishing.push_back(j);
  }
  EscapementLaw out;
  if (fishing.empty() || f == 0) {
    out.law = PmfWindow{f, {1.0}, 0.0};
  } else if (fishing.size() == 1) {  // also n = 1: N = f
    out.law = single_boat_law(o, f, o.efficiency * efforts[fishing[0]], tail);
  } else if (o.boats == 2) {
    out.law = two_boat_law_direct(f, o.efficiency * efforts[0], o.efficiency * efforts[1], tail);
  } else {
    const bool equal =
        std::all_of(efforts.begin(), efforts.end(), [&](double a) { return a == efforts[0]; });
    if (!equal)
      throw std::invalid_argument(
          "escapement_law: for n >= 3 only profiles with one boat fishing or all boats at "
          "the same effort are supported");
    // Without capped regions the total catch is Poisson(lambda f): e = max(f - P, 0), the law
    // of one region holding all f fish. P(some region capped) <= n P(Poisson(lambda N) > N).
    const double lambda = o.efficiency * efforts[0];
    out.law = region_escapement(f, lambda, tail);
    const RegionOverflow capped = region_overflow(o, f, lambda, tail);
    out.overflow_charge =
        std::min(1.0, o.boats * (capped.probability + capped.error + capped.neglected));
  }
  trim(out.law);
  return out;
}

ExpectedCatch expected_catch(const FisheryOptions& o, std::int64_t f, double effort, double tail) {
  if (!(effort >= 0 && effort <= 1))
    throw std::invalid_argument("expected_catch: effort outside [0, 1]");
  ExpectedCatch out;
  if (effort == 0 || f == 0) return out;
  // E[min(P, N)] = E[P] - E[(P - N)^+] and E[P] = lambda E[N] = lambda f / n exactly.
  const double lambda = o.efficiency * effort;
  const RegionOverflow capped = region_overflow(o, f, lambda, tail);
  out.mean = lambda * static_cast<double>(f) / o.boats - capped.excess;
  out.error =
      capped.error + capped.neglected * static_cast<double>(f) + 0x1p-50 * static_cast<double>(f);
  return out;
}

}  // namespace qdecomp

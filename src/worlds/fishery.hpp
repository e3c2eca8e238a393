#pragma once
/// \file
/// The fishery world of the paper (Section 5): ONE season law, from which the simulator draws
/// and the reference model (src/worlds/fishery_model.hpp) takes its outcome distributions.
/// Every modelling choice, with its reason, is in docs/worlds/fishery.md.
///
/// One season from stock f (an integer, f >= end_below) with efforts a in [0,1]^n:
///   (f_1..f_n) ~ Multinomial(f; 1/n, ..., 1/n)              the fish assigned to the regions
///   c_j | f_j ~ min(Poisson(eta a_j f_j), f_j)  independently  boat j's catch (paper 5.1)
///   r_j = c_j - zeta a_j^2                                     boat j's reward
///   e = f - sum_j c_j                                          escapement
///   f' = G(e) = round(e exp(R (1 - e / f_max)))                growth (Ricker 1954) acting on
///        the escapement (growth = escapement, default), or
///   f' = max(round(f exp(R (1 - f / f_max))) - (f - e), 0)    growth of the pre-harvest stock
///        minus the catch (growth = pre_harvest)
/// The episode ends when f' < end_below (the next state is terminal) or after max_seasons.
/// round() is half away from zero (std::llround).
///
/// The law of the escapement, P(e | f, a), is what the reference model needs (rewards enter
/// only through their means). It is computed exactly in three cases and approximated with a
/// charged error in the fourth (EscapementLaw::neglected and ::overflow_charge):
///   n = 1:               e = max(f - P, 0), P ~ Poisson(eta a f)                   exact
///   one boat j fishing:  e = f - min(P, N), N ~ Bin(f, 1/n), P | N ~ Poisson(lambda N)  exact
///   n = 2:               e = e_1 + e_2, f_1 ~ Bin(f, 1/2), e_i = max(f_i - P_i, 0)  exact
///                        (a mixture over f_1 of convolutions)
///   n >= 3, all boats at the same effort: without a capped region the total catch is
///                        Poisson(lambda f) exactly (a sum of Poisson catches over the regions,
///                        whatever the assignment), so P(e) is taken as the law of
///                        max(f - Poisson(lambda f), 0); the two laws differ in total variation
///                        by at most P(some region is capped) <= n P(Poisson(lambda N) > N),
///                        N ~ Bin(f, 1/n), computed and reported as overflow_charge.
/// Other profiles for n >= 3 are refused (std::invalid_argument). Windows are truncated where
/// the mass left out is below `tail`; the mass left out is summed into `neglected`.
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "qdecomp/random/pmf.hpp"
#include "qdecomp/random/rng.hpp"

namespace qdecomp {

enum class FisheryGrowth { escapement, pre_harvest };
const char* to_string(FisheryGrowth g);

/// Parameters of the world (paper Section 5.2 defaults). validate() names a bad field.
struct FisheryOptions {
  int boats = 10;                       ///< n >= 1
  std::int64_t initial_stock = 150000;  ///< f(0), in [end_below, kFisheryMaxStock]
  double growth_rate = 0.5;             ///< R in (0, 3]
  double carrying_capacity = 200000;    ///< f_max in [1, kFisheryMaxStock]
  double efficiency = 0.98;             ///< eta in (0, 1]
  double effort_cost = 1000;            ///< zeta >= 0
  double gamma = 0.9;                   ///< discount in (0, 1)
  int max_seasons = 100;                ///< episode length cap (seasons), >= 1
  std::int64_t end_below = 200;         ///< the episode ends when fewer fish than this remain, >= 1
  FisheryGrowth growth = FisheryGrowth::escapement;
  void validate() const;
};

/// The paper's world scaled down for exact references and tests (docs/worlds/fishery.md, "Small
/// world"): n = 2, f(0) = 1500, f_max = 2000, zeta = 10, the rest as the paper.
FisheryOptions small_fishery_options();

/// Largest stock accepted (f(0) and f_max), so that every count fits comfortably.
inline constexpr std::int64_t kFisheryMaxStock = 100'000'000;

/// Next stock from escapement e (with the season's starting stock f, for pre_harvest).
std::int64_t fishery_next_stock(const FisheryOptions& o, std::int64_t f, std::int64_t e);

/// The smallest stock bound F >= f(0) closed under the season: every next stock reachable
/// from a stock <= F is <= F.
std::int64_t fishery_stock_bound(const FisheryOptions& o);

/// One sampled season (the simulator). Draw order, fixed: the multinomial assignment (
/// sequential conditional binomials, src/random/rng.hpp), then c_1, ..., c_n.
struct FisherySeason {
  std::vector<std::int64_t> region_stock;  ///< f_j
  std::vector<std::int64_t> catches;       ///< c_j
  std::vector<double> rewards;             ///< r_j = c_j - zeta a_j^2
  std::int64_t escapement = 0;             ///< e
  std::int64_t next_stock = 0;             ///< f'
  bool ends = false;                       ///< f' < end_below
};
FisherySeason sample_fishery_season(const FisheryOptions& o, std::int64_t f,
                                    std::span<const double> efforts, Rng& rng);

/// P(e | f, a) on [lo, lo + p.size()), see the file comment.
struct EscapementLaw {
  PmfWindow law;
  double overflow_charge = 0;  ///< total-variation bound of the approximation (0 if exact)
};
EscapementLaw escapement_law(const FisheryOptions& o, std::int64_t f,
                             std::span<const double> efforts, double tail = 1e-13);

/// The n = 2 law with both boats fishing, for many stocks, in the Fourier domain (the
/// reference model at many effort levels; docs/worlds/fishery.md, "The n = 2 law in the
/// Fourier domain"). The direct mixture
///   P(e | f; lambda_1, lambda_2) = sum_k Bin(k; f, 1/2) (L(k, lambda_1) * L(f - k, lambda_2))(e),
/// L(k, lambda) = region_escapement(k, lambda), costs K W_1 W_2 per law (K the binomial window,
/// W_i the region laws' widths). With hat the length-N DFT, N a power of two not below the
/// law's width W (so that the circular convolution is the linear one on the window),
///   hat P = sum_k Bin(k; f, 1/2) hat L(k, lambda_1) . hat L(f - k, lambda_2)
/// pointwise, and one inverse DFT gives P. The region transforms do not depend on f and are
/// cached (per lambda, per k), so a law costs K (N/2 + 1) complex products.
///
/// Rounding, charged to EscapementLaw::law.neglected (u = 2^-53). A computed DFT of length N
/// (Eigen's kissfft, radix 4 and 2, twiddles accurate to mu <= 4u) is taken to satisfy
/// ||fl(DFT x) - DFT x||_2 <= eps ||DFT x||_2 with eps = 2 (log2 N + 1) eta,
/// eta = mu + gamma_4 (sqrt 2 + mu): Higham's bound for radix-2 Cooley-Tukey (Accuracy and
/// Stability of Numerical Algorithms, 2nd ed., Thm. 24.2) with one stage added for the
/// real-input post-processing and a factor 2 for the radix-4 butterflies. Each region law
/// has mass <= 1, so |hat L| <= 1 pointwise and ||hat L||_2 <= sqrt N; the K-term sum of
/// products adds <= 2.02 (K + 4) u sqrt N in 2-norm; the inverse DFT eps again. The computed
/// law p^ then satisfies ||p^ - p||_2 <= 3 eps (1 + eps sqrt N)^2 + 2.02 (K + 4) u + u, and
/// on the W entries kept ||p^ - p||_1 <= sqrt W times that (negative entries are set to 0,
/// which only moves them towards p >= 0). tests/worlds/fishery_test.cpp checks the computed
/// laws against the direct mixture within this bound.
class TwoBoatLawTable {
 public:
  /// N = transform_size, a power of two >= 2. Laws wider than N are computed directly.
  explicit TwoBoatLawTable(std::int64_t transform_size, double tail = 1e-13);
  ~TwoBoatLawTable();
  TwoBoatLawTable(TwoBoatLawTable&&) noexcept;
  TwoBoatLawTable& operator=(TwoBoatLawTable&&) noexcept;

  /// P(e | f; lambda_1 = eta a_1, lambda_2 = eta a_2), both > 0.
  EscapementLaw law(std::int64_t f, double lambda1, double lambda2);
  /// Laws computed by the direct mixture because their width exceeded N.
  long direct_fallbacks() const;
  /// Drops the cached region transforms of regions smaller than k fish (a caller walking
  /// the stocks upwards never needs them again).
  void forget_below(std::int64_t k);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The width of the window of P(e | f; lambda_1, lambda_2) for n = 2 (both > 0), from the
/// windows alone: what TwoBoatLawTable needs N to be at least.
std::int64_t two_boat_law_width(std::int64_t f, double lambda1, double lambda2, double tail);

/// The direct mixture of convolutions for n = 2 with both boats fishing (the oracle of
/// TwoBoatLawTable).
PmfWindow two_boat_law_direct(std::int64_t f, double lambda1, double lambda2, double tail);

/// Escapement of one region holding k fish fished at catch rate lambda = eta a:
/// max(k - Poisson(lambda k), 0).
PmfWindow region_escapement(std::int64_t k, double lambda, double tail);

/// E[c_j | f, a_j] = E[min(Poisson(lambda N), N)], N ~ Bin(f, 1/n), and a bound on its error
/// (the truncated mass times f).
struct ExpectedCatch {
  double mean = 0;
  double error = 0;
};
ExpectedCatch expected_catch(const FisheryOptions& o, std::int64_t f, double effort,
                             double tail = 1e-13);

}  // namespace qdecomp

#pragma once
/// \file
/// The fishery's reference model: a DecomposedMdp on a grid of stock levels and an effort
/// grid, built from the season law of src/worlds/fishery.hpp (the same code the simulator
/// draws from), so that the certified solvers give V*, Q*_j, Q~_j, pi~ unchanged.
///
/// States. 0 = "ended" (terminal: fewer than end_below fish), then the stock grid
/// x_1 < ... < x_K: every integer in [end_below, F] when stock_step = 0 (no grid error), else
/// the points f(0) + i h inside [end_below, F] plus both ends, F = fishery_stock_bound.
/// Transitions. From x_i under profile a, each escapement e of P(e | x_i, a) leads to
/// f' = fishery_next_stock(x_i, e): to "ended" if f' < end_below, else to the grid: with
/// x_k <= f' <= x_{k+1}, to x_k with probability (x_{k+1} - f')/(x_{k+1} - x_k) and to x_{k+1}
/// with the rest (linear interpolation of the value; exact when f' is a grid point, hence
/// always exact on the integer grid). Rewards: E[r_j | x_i, a] = E[c_j | x_i, a_j] - zeta a_j^2
/// on every transition of the row (Q-values depend on rewards only through their means).
/// Each row is renormalised to sum 1; the law's truncated mass and its approximation charge
/// (EscapementLaw) bound its total-variation distance from the true law (row_law_error).
///
/// Actions (effort profiles). Effort levels k / (L - 1), k = 0..L-1. `joint`: every profile
/// (L^n actions, profile index = sum_j k_j L^j). `symmetric_and_single`: all boats at level k
/// (L actions), then boat j alone at level k > 0 and the others idle (n (L - 1) actions).
/// The second set is closed under permutations of the boats, which is what makes the
/// selfish values of the boats equal (docs/worlds/fishery.md, "Symmetry").
///
/// Model error. If every row's law is within total variation delta of the true law and every
/// mean reward within rho, the values of any policy on the model differ from those on the
/// exact (same-grid) model by at most (rho + gamma delta span_j) / (1 - gamma) per component,
/// span_j = max V_j - min V_j <= the component's reward range / (1 - gamma) (a simulation
/// lemma; docs/worlds/fishery.md). law_error = max delta and reward_error = max rho are
/// reported with the model.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/worlds/fishery.hpp"

namespace qdecomp {

enum class FisheryActionSet { automatic, joint, symmetric_and_single };
const char* to_string(FisheryActionSet a);

struct FisheryModelOptions {
  int effort_levels = 11;       ///< L >= 2: efforts 0, 1/(L-1), ..., 1
  std::int64_t stock_step = 0;  ///< h; 0 = every integer stock (no grid error)
  FisheryActionSet actions = FisheryActionSet::automatic;  ///< automatic: joint iff n <= 2
  double tail = 1e-13;  ///< truncation target of every window (pmf.hpp)
  int threads = 0;      ///< 0 = hardware concurrency; results do not depend on it
  /// n = 2, both boats fishing: the law in the Fourier domain (TwoBoatLawTable, N the power of
  /// two >= the widest law at the top stock) instead of the direct mixture; both are exact up
  /// to their charged bounds, the Fourier one is ~10 times faster at 11 levels.
  bool fourier_two_boat = true;
  long max_rows = 50'000'000;  ///< refuse models with more (state, action) rows
  void validate(const FisheryOptions& world) const;
  /// `threads`, with 0 resolved to the hardware concurrency (at least 1).
  int thread_count() const;
};

struct FisheryModel {
  FisheryOptions world;
  FisheryModelOptions options;
  DecomposedMdp<double> mdp;
  std::vector<std::int64_t> stocks;           ///< per state; -1 for "ended"
  std::vector<double> levels;                 ///< effort levels
  std::vector<std::vector<double>> profiles;  ///< per action: the efforts a_1..a_n
  double law_error = 0;                       ///< max over rows of the total-variation bound
  double overflow_charge = 0;  ///< max over rows of the capped-region approximation's share
  double reward_error = 0;     ///< max over rows and boats of the mean-reward error
  double build_seconds = 0;

  /// The state of a grid stock (exact match), or -1.
  int state_of(std::int64_t stock) const;
  /// The action whose profile equals `efforts` exactly, or -1.
  int action_of(const std::vector<double>& efforts) const;
  /// Value interpolated linearly in the stock between grid points (0 below end_below).
  double interpolate(const std::vector<double>& v_by_state, double stock) const;
};

FisheryModel fishery_model(const FisheryOptions& world, const FisheryModelOptions& options = {});

/// The model's stock grid (the states after "ended", increasing; see the file comment).
std::vector<std::int64_t> fishery_stock_grid(const FisheryOptions& world, std::int64_t stock_step);

/// The Markov chain of a stationary effort policy on the same stock grid (issue 27: the exact
/// value of a learner's greedy policy, whose efforts are continuous): one action, "policy",
/// whose efforts at grid stock x are efforts(x) (each in [0, 1]), built from the same rows as
/// fishery_model (the season law, the mean rewards, the interpolation, the errors), so that a
/// profile of the effort grid gives bitwise the row fishery_model gives it. `profiles[s]` is
/// then state s's profile (empty for "ended"); options.effort_levels and actions are unused
/// but validated. n <= 2 boats (the law of an arbitrary profile is exact only there).
FisheryModel fishery_policy_model(const FisheryOptions& world, const FisheryModelOptions& options,
                                  const std::function<std::vector<double>(std::int64_t)>& efforts);

}  // namespace qdecomp

#pragma once
/// \file
/// The four fishery learners of the paper (Section 5.2) and the protocol of Figure 3.
///
/// Representations (docs/worlds/fishery.md, "Learners"):
///   decomposed (local Q, local Sarsa): boat j owns Q_j(f, a_j, a_-j), a NormalizedRbf3 with
///     centres on [0, F] x [0, 1] x [0, n - 1] (F = fishery_stock_bound; 9 x 9 x 25 by
///     default, footnote 4), fed r_j; with `shared`, one network for all boats (symmetry),
///     updated by every boat's TD error in boat order;
///   monolithic (global Q, global Sarsa): one SigmoidNetwork Q(f, a_1..a_n) with `hidden`
///     units, inputs on the box [0, F] x [0,1]^n, output scale F, fed r = sum_j r_j.
/// Targets (terminal: the next stock is below end_below: no bootstrap; the 100-season cap is a
/// truncation and bootstraps):
///   local Q      y_j = r_j + gamma max_{a_j, b} Q_j(f', a_j, b)       (eq. 2, own maximum)
///   local Sarsa  y_j = r_j + gamma Q_j(f', a'_j, A' - a'_j)           (eq. 5)
///   global Q     y   = r   + gamma max_a Q(f', a)
///   global Sarsa y   = r   + gamma Q(f', a')                          (eq. 6)
/// with a' the efforts executed next (chosen before the update for Sarsa, after it for Q, as
/// in the tabular learners).
/// Bounded steps. delta = clip(y - Q(x), +-D), D = (F + n zeta) / (1 - gamma) (the span of
/// any TD error between values in their true range; it stops divergence without acting on
/// in-range values). RBF: w += alpha delta phi(x): Q moves by alpha delta phi(x).phi(y) in
/// [0, alpha delta] everywhere (rbf.hpp). Network: normalised LMS, theta += alpha delta g /
/// ||g||^2 with g = dQ(x)/dtheta, so that Q(x) moves by alpha delta to first order, as a
/// tabular entry would.
/// Decisions. With probability epsilon (one uniform01 < epsilon from the exploration stream)
/// the efforts are uniform on [0,1]^n (n more draws), or uniform on the effort grid when
/// effort_levels > 0; otherwise greedy: fishery_arbitrator.hpp (NLopt on the continuum, or the
/// exact grid maximiser when effort_levels > 0).
///
/// Protocol (paper Section 5.2, FisheryProtocol defaults): 1000 training episodes from f(0);
/// after every 10, 10 greedy test episodes without learning, whose mean discounted return
/// sum_t gamma^t sum_j r_j is the curve's point; alpha 0.1 for the first 100 episodes, then
/// 0.05; epsilon linear 0.4 -> 0.05 over the first 400 episodes, then constant. After the
/// last block one more greedy episode is recorded season by season (Figure 4).
/// Randomness. Run (method, seed): learner initialisation derive_stream(root, seed, kLearner),
/// training environment kEnvironment, exploration kExploration, test episodes kEvaluation (one
/// stream, in order), the recorded episode "fishery-trajectory" (the same for every method:
/// common random numbers). Runs are independent: results do not depend on thread counts.
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "qdecomp/learn/fishery_arbitrator.hpp"
#include "qdecomp/learn/learner.hpp"
#include "qdecomp/worlds/fishery.hpp"

namespace qdecomp::learn {

struct FisheryProtocol {
  std::int64_t episodes = 1000;
  std::int64_t test_every = 10;
  int test_episodes = 10;
  double alpha_initial = 0.1;
  std::int64_t alpha_switch = 100;  ///< episodes at alpha_initial, then alpha_after
  double alpha_after = 0.05;
  double explore_from = 0.4, explore_to = 0.05;
  std::int64_t explore_over = 400;
  std::uint64_t root_seed = 2003;
  void validate() const;  ///< InputError naming the field
  /// alpha and epsilon of training episode e (0-based).
  double alpha(std::int64_t episode) const;
  double epsilon(std::int64_t episode) const;
};

struct FisheryLearnerOptions {
  int stock_centres = 9, own_centres = 9, others_centres = 25;
  double rbf_width = 1.0;  ///< sigma / spacing
  bool shared = false;     ///< one RBF for all boats
  int hidden = 100;
  /// 0 = continuous efforts (NLopt); L >= 2 = efforts on {0, 1/(L-1), .., 1} (exact grid
  /// maximiser), the action set of the reference model with the same L.
  int effort_levels = 0;
  ArbitrationOptions arbitration;
  /// Every this many greedy decisions (0 = never) the continuous arbitrator's choice is
  /// compared with the exact grid maximiser on check_levels levels (decomposed learners).
  std::int64_t check_every = 0;
  int check_levels = 11;
  void validate(const FisheryOptions& world) const;
};

/// A learner's value functions and decisions; one per run.
class FisheryAgent {
 public:
  FisheryAgent(const FisheryOptions& world, const FisheryLearnerOptions& options,
               LearnMethod method, Rng& init);
  ~FisheryAgent();
  FisheryAgent(FisheryAgent&&) noexcept;

  LearnMethod method() const;
  /// argmax of the arbitrated value at stock f (warm-started from the previous greedy choice).
  std::vector<double> greedy(double stock);
  /// epsilon-greedy.
  std::vector<double> decide(double stock, double epsilon, Rng& explore);
  /// One update of every value function on the transition.
  void update(double stock, const std::vector<double>& efforts, const std::vector<double>& rewards,
              double next_stock, bool terminal, const std::vector<double>& next_efforts,
              double alpha);
  /// Boat j's Q_j(f, a_j, a_-j) (decomposed) or the total Q(f, a) (monolithic; j ignored).
  double q_value(int boat, double stock, const std::vector<double>& efforts) const;
  /// The greedy policy as a stationary policy (issue 27: its exact value): the efforts at each
  /// of `stocks` (in the order given), each decision warm-started from the previous one's and
  /// the first cold; the agent's own warm start and counters are untouched. (A run's greedy
  /// episodes warm-start from the episode's previous decision, so where NLopt's local search
  /// depends on its start their efforts may differ from these.)
  std::vector<std::vector<double>> greedy_policy(const std::vector<std::int64_t>& stocks) const;
  /// The arbitrated total at f: sum_j Q_j or Q at the greedy efforts.
  double greedy_value(double stock);
  /// The exact grid maximiser on `levels` levels over the current value functions (decomposed
  /// learners; a check of the continuous arbitrator).
  Arbitration grid_arbitration(double stock, int levels) const;

  struct CheckStats {
    std::int64_t checks = 0, misses = 0;  ///< misses: grid optimum better by > 1e-9 |value|
    double max_shortfall = 0;             ///< largest (grid - continuous) value
    std::int64_t decisions = 0;           ///< greedy decisions
    std::int64_t evaluations = 0;         ///< objective evaluations they took
  };
  const CheckStats& check_stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

struct FisheryCheckpoint {
  std::int64_t episode = 0;  ///< training episodes completed
  std::int64_t train_seasons = 0;
  double value = 0;        ///< mean discounted return of the block's test episodes
  double value_sd = 0;     ///< their sample sd
  double seasons = 0;      ///< mean seasons survived
  double final_stock = 0;  ///< mean stock when the episode stopped
};

/// A point (stock, efforts) at which a run reports its learned values when it ends.
struct FisheryProbe {
  double stock = 0;
  std::vector<double> efforts;
};

struct FisheryRun {
  LearnMethod method = LearnMethod::local_q;
  int seed = 0;
  std::vector<FisheryCheckpoint> checkpoints;
  /// The recorded greedy episode after training: stock at the start of each season (and the
  /// stock it ended with), the total effort of each season.
  std::vector<double> trajectory_stock, trajectory_effort;
  std::int64_t train_seasons = 0, test_seasons = 0;
  FisheryAgent::CheckStats checks;
  /// Per probe: Q_1..Q_n (decomposed) or the single total Q (monolithic), after training.
  std::vector<std::vector<double>> probe_values;
  /// The exact value at f(0) of the final greedy policy and its bound (issue 27; NaN unless
  /// the experiment asked for it: FisheryExperimentOptions::exact_greedy).
  double exact_greedy_value = std::numeric_limits<double>::quiet_NaN();
  double exact_greedy_bound = std::numeric_limits<double>::quiet_NaN();
  double seconds = 0;
  bool resumed = false;
};

/// One greedy episode of `policy` from f(0) (no learning): discounted return, and the stocks and
/// total efforts season by season when asked.
struct FisheryEpisode {
  double discounted_return = 0;
  int seasons = 0;
  double final_stock = 0;
  std::vector<double> stock, effort;
};
FisheryEpisode fishery_episode(const FisheryOptions& world,
                               const std::function<std::vector<double>(std::int64_t)>& policy,
                               Rng& env, bool record = false);

/// One run of the protocol; `stop()` polled between blocks (nullopt if it returned true).
/// `at_end` (optional) sees the trained agent and the finished run last (e.g. to value its
/// greedy policy exactly); its time counts in run.seconds.
std::optional<FisheryRun> run_fishery_learner(
    const FisheryOptions& world, const FisheryLearnerOptions& options,
    const FisheryProtocol& protocol, LearnMethod method, int seed,
    const std::function<bool()>& stop = {}, const std::vector<FisheryProbe>& probes = {},
    const std::function<void(const FisheryAgent&, FisheryRun&)>& at_end = {});

}  // namespace qdecomp::learn

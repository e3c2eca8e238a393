#pragma once
/// \file
/// Convergence of local Q-learning to Q~_j and local Sarsa to Q*_j on dollars-and-euros
/// (docs/report.md, "Convergence of the learners"): for each learner, component j and
/// checkpoint N (steps), the error
///     e_j(N) = max_a |Q_j(s0, a) - reference_j(s0, a)|      (four actions)
/// of each run, summarised over runs 0..R-1 of one root seed as the mean with a Student-t 95%
/// confidence band (experiments/learned_columns.hpp). The references are the exact rational
/// solver's Q~_j (local Q) and Q*_j (local Sarsa); the schedules are de_learn_options().
/// Each run is one learner advanced from checkpoint to checkpoint (Learner::run continues), so
/// the value at the last checkpoint is exactly that of a run of that many steps.
#include <cstdint>
#include <string>
#include <vector>

#include "qdecomp/experiments/learned_columns.hpp"
#include "qdecomp/learn/learner.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"

namespace qdecomp::experiments {

struct ConvergenceOptions {
  DollarsEurosOptions world;              ///< default (1/10, 9/10): inside the NoOp region
  std::vector<std::int64_t> checkpoints;  ///< increasing, >= 1
  int seeds = 30;                         ///< runs per learner, >= 2
  std::uint64_t root_seed = 1;
  int threads = 2;  ///< >= 1; the numbers do not depend on it
  void validate() const;
};

/// round(10^(lo + i / per_decade)) for i = 0.. while <= 10^hi, duplicates removed.
std::vector<std::int64_t> log_checkpoints(int lo_decade, int hi_decade, int per_decade);

struct ConvergenceSeries {
  learn::LearnMethod method{};
  int component = 0;               ///< j (0 dollars, 1 euros)
  std::string target;              ///< "Q~_j" or "Q*_j"
  std::vector<SeedSummary> error;  ///< per checkpoint, over runs
  /// Runs whose greedy action at s0 after the last checkpoint is the theory's (pi~ or pi*).
  int greedy_expected = 0;
  int expected_action = -1;
};

/// The exact value at s0 of a learner's greedy policy at each checkpoint (issue 27, section
/// 1): pi_N = the run's greedy action at every non-terminal state after N steps, evaluated in
/// exact rationals; summarised over runs beside the theory's limit (V^{pi~}(s0) for local Q,
/// V*(s0) for local Sarsa).
struct GreedyValueSeries {
  learn::LearnMethod method{};
  std::string limit;                         ///< "V^pi~" or "V*"
  double limit_value = 0;                    ///< nearest double
  std::string limit_text;                    ///< exact
  std::vector<SeedSummary> value;            ///< per checkpoint, over runs
  std::vector<int> runs_at_limit;            ///< per checkpoint: runs whose value equals it exactly
  std::vector<std::vector<double>> per_run;  ///< [run][checkpoint]
};

struct ConvergenceData {
  ConvergenceOptions options;
  std::vector<GreedyValueSeries> greedy;  ///< local-q, local-sarsa
  double v_star = 0, v_pi_tilde = 0;      ///< at s0, nearest doubles
  std::string v_star_text, v_pi_tilde_text;
  std::vector<ConvergenceSeries> series;  ///< local-q j = 0, 1; local-sarsa j = 0, 1
  /// per_run[series][run][checkpoint]: the raw errors (for tests and the CSV).
  std::vector<std::vector<std::vector<double>>> per_run;
};

ConvergenceData dollars_euros_convergence(const ConvergenceOptions& options);

/// Columns: method, component, target, steps, runs, mean_error, ci_half_width, ci_lo, ci_hi.
std::string convergence_csv(const ConvergenceData& d);

/// Columns: method, steps, runs, mean_greedy_value, ci_half_width, ci_lo, ci_hi, limit,
/// limit_value, runs_at_limit, v_star, v_pi_tilde.
std::string convergence_greedy_csv(const ConvergenceData& d);

struct ConvergenceFigure {
  std::string png, svg;
};
/// Log-log plot of the mean error with its band (gnuplot; ToolError if it is missing).
ConvergenceFigure plot_convergence(const ConvergenceData& d);
/// The exact greedy values against steps (log x) with their bands, and V* and V^pi~ as lines.
ConvergenceFigure plot_convergence_greedy(const ConvergenceData& d);

}  // namespace qdecomp::experiments

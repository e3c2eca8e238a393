#pragma once
/// \file
/// The fishery's Figures 3 and 4 (paper Section 5.3): the four learners of
/// src/learn/fishery_learner.hpp over seeds, checked against the exact references of
/// src/experiments/fishery_reference.hpp. docs/worlds/fishery.md, "Figures 3 and 4".
///
/// Runs are resumable like the racetrack's (experiments/run_file.hpp): one file per (method,
/// seed) with a fingerprint of every setting and a checksum; runs are independent jobs, so the
/// results do not depend on the thread count (bitwise).
///
/// Checks against the references (on the reference's effort grid; the learners' efforts are
/// continuous unless FisheryLearnerOptions::effort_levels says otherwise):
///  - Monte Carlo: returns of pi*, pi~ and the independent-selfish policy in the simulator
///    from f(0), with 99.9% t-intervals widened by the model's error bound, must contain the
///    reference values (fishery_reference_check);
///  - the learned Q_j of the local learners at probe points (f(0), every effort profile of the
///    reference model) against Q*_j and Q~_j: which reference each is closer to;
///  - the paper's four findings, judged on the final test values and the stock trajectories.
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "qdecomp/experiments/fishery_reference.hpp"
#include "qdecomp/experiments/run_file.hpp"
#include "qdecomp/learn/fishery_learner.hpp"

namespace qdecomp::experiments {

struct FisheryExperimentOptions {
  FisheryOptions world = small_fishery_options();
  learn::FisheryLearnerOptions learner;
  learn::FisheryProtocol protocol;
  std::vector<learn::LearnMethod> methods{
      learn::LearnMethod::local_q, learn::LearnMethod::local_sarsa, learn::LearnMethod::global_q,
      learn::LearnMethod::global_sarsa};
  int seeds = 10;  ///< seeds 0 .. seeds-1
  /// Value each run's final greedy policy exactly (FisheryAgent::greedy_policy on the grid of
  /// `greedy_model`, fishery_policy_value): run.exact_greedy_value and _bound. Off by default:
  /// on the small world (every integer stock) one evaluation takes minutes on one thread.
  bool exact_greedy = false;
  FisheryModelOptions greedy_model;
  int threads = 2;                ///< runs in parallel (results independent of it)
  std::filesystem::path run_dir;  ///< per-run CSV files (created)
  bool force = false;             ///< recompute run files that cannot be resumed
  /// Shard `shard` of `shards` (0-based): only the runs whose index k in (method, seed) order
  /// has k mod shards == shard (`reproduce fishery --shard`, merged by `qdecomp merge`).
  int shard = 0, shards = 1;
  std::function<void(const std::string&)> progress;
  std::function<bool()> interrupted;
  void validate() const;  ///< InputError naming the field
  /// Every setting of a run, written as its file's first line.
  std::string fingerprint(learn::LearnMethod method, int seed) const;
};

struct FisheryRuns {
  std::vector<learn::FisheryRun> runs;  ///< (method, seed) order; only complete runs
  int computed = 0, resumed = 0;
  bool interrupted = false;
};

/// The probes at which the runs report their learned values. With a reference: every profile
/// of the reference model's action set at f(0) and at the next `trajectory_stocks` distinct
/// grid stocks of pi*'s recorded episode (stream "fishery-trajectory" of run 0 of root_seed,
/// the nearest grid stock of each season's stock), stock-major: probe p is (stock p / P,
/// action p % P) for P profiles. Without: f(0) with every boat at 0, 0.25, .., 1.
std::vector<learn::FisheryProbe> fishery_probes(const FisheryOptions& world,
                                                const FisheryReference* reference,
                                                std::uint64_t root_seed = 2003,
                                                int trajectory_stocks = 4);

FisheryRuns reproduce_fishery_runs(const FisheryExperimentOptions& options,
                                   const std::vector<learn::FisheryProbe>& probes);

/// A run as CSV and back (nullopt unless the fingerprint matches and the checksum holds).
std::string fishery_run_csv(const learn::FisheryRun& run, const std::string& fingerprint);
std::optional<learn::FisheryRun> parse_fishery_run_csv(const std::string& text,
                                                       const std::string& fingerprint,
                                                       learn::LearnMethod method, int seed);

/// A policy of the reference model as a function of the stock (the grid stock nearest to f,
/// the lower one on a tie), for the simulator.
std::function<std::vector<double>(std::int64_t)> reference_policy(const FisheryModel& model,
                                                                  const std::vector<int>& policy);

/// Monte-Carlo check of a reference policy's value at f(0).
struct FisheryMonteCarlo {
  std::string name;
  double reference = 0;             ///< the model's value at f(0)
  double reference_bound = 0;       ///< certificate + model error + horizon
  double mean = 0, half_width = 0;  ///< t-interval of the simulated returns at `level`
  double level = 0.999;
  int episodes = 0;
  bool contains() const;  ///< |mean - reference| <= half_width + reference_bound
  /// The bound is void: above a tenth of the value scale (F + n zeta) / (1 - gamma), so that
  /// contains() says nothing (the paper world's full-effort laws).
  bool vacuous = false;
};
/// `level`: two-sided confidence of each interval (a correct reference falls outside one of
/// the k intervals with probability at most k (1 - level)).
std::vector<FisheryMonteCarlo> fishery_reference_check(const FisheryReference& reference,
                                                       int episodes, std::uint64_t root_seed,
                                                       double level = 0.999);

/// The representation floor of the decomposed learners' basis: boat 1's reference values
/// Q~_1(f, a) and Q*_1(f, a) under pi*_sym, at every profile of the reference model and every
/// grid stock that pi* or pi~ visits in `episodes` simulated episodes from f(0), projected by
/// least squares onto the RBF basis of `learner` (features phi(f, a_1, A - a_1); normal
/// equations with a ridge of 1e-12 of their trace, Eigen's LDLT). The residuals are what no
/// learner with this basis can remove (boat 2..n are boat 1 permuted, by symmetry).
struct FisheryProjection {
  int rows = 0, stocks = 0;
  double selfish_rms = 0, selfish_max = 0;      ///< residual of Q~_1
  double optimal_rms = 0, optimal_max = 0;      ///< residual of Q*_1 under pi*_sym
  double selfish_scale = 0, optimal_scale = 0;  ///< RMS of the targets themselves
};
FisheryProjection fishery_rbf_floor(const FisheryReference& reference,
                                    const learn::FisheryLearnerOptions& learner, int episodes,
                                    std::uint64_t root_seed);

/// The report section: references, Monte-Carlo checks, Figure 3 and 4 (PNG/SVG and CSV), final
/// values with 95% t-intervals, learned values against Q*_j and Q~_j, and the verdicts.
struct FisheryReportOptions {
  FisheryExperimentOptions experiment;
  FisheryModelOptions reference;  ///< the reference model's grid
  int monte_carlo_episodes = 2000;
  /// Level of each Monte-Carlo interval: a miss is reported as an internal error (exit 3), so
  /// a correct reference must miss with negligible probability (3 policies x 1e-7).
  double monte_carlo_level = 1 - 1e-7;
  std::string prefix = "fishery/";
  std::string runs_dir = "runs";
  std::string command;  ///< the command that regenerates the section, quoted in it
};

class ReportContext;
struct ReportSection;
/// One shard of the runs (`reproduce fishery --shard I/N`): the reference (its probes are part
/// of every run file), then the runs of shard `shard` of `shards` into dir/runs_dir; no report.
FisheryRuns fishery_shard(const FisheryReportOptions& options, const std::filesystem::path& dir,
                          int shard, int shards);

ReportSection fishery_section(ReportContext& ctx, const FisheryReportOptions& options,
                              bool* interrupted = nullptr);
/// The report part: the small world, 2 seeds, the paper's protocol (quick: the tiny world
/// f(0) = 400, f_max = 500, 2 seeds, 100 episodes).
ReportSection fishery_report_part(ReportContext& ctx);

}  // namespace qdecomp::experiments

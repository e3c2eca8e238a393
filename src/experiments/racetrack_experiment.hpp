#pragma once
/// \file
/// The racetrack experiments of the paper (Section 4): the exact references (what each learner
/// converges to, and what test episodes measure under the 1000-step truncation) and the
/// reproduction of Figure 2 (learning curves of the four learners). docs/worlds/racetrack.md,
/// "References" and "Figure 2".
///
/// Returns. An episode stops at the lap (terminal) or after H = max_episode_steps steps. Its
///   shaped return   = sum of the progress and collision rewards the learners see,
///   unshaped return = step_reward * steps + lap_reward * [lap] + collision_reward * collisions,
/// the paper's "value" without the shaping term (which telescopes: shaped - unshaped =
/// Phi(s_stop) - Phi(s_0)). The exact expected unshaped return of a policy under the
/// truncation is E[shaped] - E[Phi(s_stop)] + E[Phi(s_0)], from the finite-horizon evaluation
/// (solvers/finite_horizon.hpp) with Phi as a final-state function.
///
/// Figure 2 protocol (paper Section 4.2; RacetrackProtocol defaults): 4000 training episodes;
/// after every 10 training episodes, 10 greedy test episodes without learning; exploration
/// uniformly at random with rate linear 0.25 -> 0.0625 over the first 2500 episodes, then
/// constant; step size linear 0.3 -> 0.01 over the 4000 episodes; Q-tables initialised to 0;
/// training and test episodes truncated at 1000 steps (a truncation bootstraps). Every
/// exact_every training episodes the current greedy policy is also evaluated exactly.
///
/// Randomness. Run (method, seed) is determined by (root_seed, seed, method): the learner uses
/// the streams of (root_seed, run = seed) (learn/learner.hpp), so the four learners of one
/// seed see common random numbers; test episodes use derive_stream(root_seed, seed,
/// Purpose::kEvaluation), one stream consumed in order. Runs are independent jobs handed to
/// threads, so the results do not depend on the thread count (bitwise).
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "qdecomp/experiments/run_file.hpp"
#include "qdecomp/learn/learner.hpp"
#include "qdecomp/learn/racetrack_simulator.hpp"
#include "qdecomp/learn/simulator.hpp"
#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/finite_horizon.hpp"
#include "qdecomp/solvers/references.hpp"
#include "qdecomp/worlds/racetrack.hpp"

namespace qdecomp::experiments {

// ---------------------------------------------------------------------------------------
// Exact references
// ---------------------------------------------------------------------------------------

/// What a policy earns from the start distribution.
struct RacetrackPolicyValue {
  std::string name;  ///< "pi*", "pi~", ...
  /// Truncated at H steps (what test episodes measure): exact expectations with certified
  /// bounds (|reported - exact| <= bound).
  HorizonValues<double> truncated;
  double unshaped = 0, unshaped_bound = 0;                ///< E[unshaped return]
  double shaped = 0, shaped_bound = 0;                    ///< E[shaped return]
  double collisions = 0, collisions_bound = 0;            ///< E[collisions]
  double steps = 0, steps_bound = 0;                      ///< E[min(T, H)]
  double lap_probability = 0, lap_probability_bound = 0;  ///< P(lap within H steps)
  /// Without truncation, when the policy is proper from every start state (termination with
  /// probability 1): per lap (= per episode) expectations, computed by the same evaluation
  /// with a long horizon and a certified tail bound. Empty otherwise.
  bool proper_from_start = false;
  double lap_unshaped = 0, lap_unshaped_bound = 0;
  double lap_steps = 0, lap_steps_bound = 0;
  double lap_collisions = 0, lap_collisions_bound = 0;
  bool has_lap_values = false;
};

/// Evaluates a deterministic policy of the racetrack model from the start distribution.
/// `model` must be racetrack_mdp_double(world) (or the same world's model).
RacetrackPolicyValue racetrack_policy_value(const RacetrackWorld& world,
                                            const DecomposedMdp<double>& model,
                                            const std::vector<int>& policy, std::string name,
                                            bool with_lap_values = true);

struct RacetrackReferences {
  RacetrackModelStats stats;
  OptimalComponents<double> optimal;  ///< Q*, V*, pi*, Q*_j (limits of the Sarsa learners)
  SelfishComponents<double> selfish;  ///< Q~_j, pi~, Q_j^{pi~} (limit of local Q)
  RacetrackPolicyValue optimal_value, selfish_value;
  /// Means over the start states (uniform start distribution).
  double v_star_start = 0, v_star_start_bound = 0;  ///< V*(s0)
  /// max_a sum_j Q~_j(s0, a) = sum_j Q~_j(s0, pi~(s0)): the optimism of Section 3.3.
  double selfish_sum_start = 0, selfish_sum_start_bound = 0;
  double seconds = 0;  ///< wall clock of the solves and evaluations
};

/// All references of a world. `model` = racetrack_mdp_double(world); `request` (solvers/
/// references.hpp): its method, tolerance and threads are used, and every part is solved.
RacetrackReferences racetrack_references(
    const RacetrackWorld& world, const DecomposedMdp<double>& model,
    const ReferenceRequest& request = every_reference_request());

// ---------------------------------------------------------------------------------------
// Figure 2
// ---------------------------------------------------------------------------------------

struct RacetrackProtocol {
  std::int64_t episodes = 4000;  ///< training episodes
  std::int64_t test_every = 10;  ///< a test block after every test_every training episodes
  int test_episodes = 10;        ///< greedy test episodes per block, without learning
  double explore_from = 0.25, explore_to = 0.0625;
  std::int64_t explore_over = 2500;  ///< episodes (then constant)
  double alpha_from = 0.3, alpha_to = 0.01;
  std::int64_t alpha_over = 4000;  ///< episodes
  double initial_q = 0;
  /// Exact evaluation of the current greedy policy every this many training episodes (a
  /// multiple of test_every), and always after the last episode; 0 = only after the last.
  /// An evaluation of a learner's greedy policy on the default track takes about 1-3 s (its
  /// probability mass stays spread over ~10^5 states for all 1000 steps; docs/performance.md),
  /// hence 1000 by default (5 evaluations per run).
  std::int64_t exact_every = 1000;
  /// tail_tolerance of those evaluations (solvers/finite_horizon.hpp): their certified bounds
  /// grow by at most about K times this, and the pruning it allows saves time.
  double exact_tolerance = 1e-6;
  std::vector<learn::LearnMethod> methods{
      learn::LearnMethod::local_q, learn::LearnMethod::local_sarsa, learn::LearnMethod::global_q,
      learn::LearnMethod::global_sarsa};
  int seeds = 10;                  ///< seeds 0 .. seeds-1
  std::uint64_t root_seed = 2003;  ///< root of every stream
  int threads = 2;                 ///< runs in parallel (results independent of it)

  /// InputError naming the field (negative or zero counts, rates outside [0, 1], step sizes
  /// outside (0, 1], exact_every not a multiple of test_every, no methods, ...).
  void validate() const;
  /// One line naming every field (with the world's description), written into each run's
  /// CSV: a run file is resumed only if its line matches.
  std::string fingerprint(const RacetrackWorld& world, learn::LearnMethod method, int seed) const;
};

/// One test block (after `episode` training episodes).
struct RacetrackCheckpoint {
  std::int64_t episode = 0;      ///< training episodes completed
  std::int64_t train_steps = 0;  ///< training transitions so far
  /// Means over the block's test episodes.
  double unshaped = 0, shaped = 0, collisions = 0, steps = 0;
  int laps = 0;  ///< test episodes that completed the lap
  /// Exact truncated expectations of the greedy policy at this point (NaN if not evaluated).
  double exact_unshaped = std::numeric_limits<double>::quiet_NaN();
  double exact_bound = std::numeric_limits<double>::quiet_NaN();
  double exact_lap_probability = std::numeric_limits<double>::quiet_NaN();
  double exact_collisions = std::numeric_limits<double>::quiet_NaN();
};

struct RacetrackRun {
  learn::LearnMethod method = learn::LearnMethod::local_q;
  int seed = 0;
  std::vector<RacetrackCheckpoint> checkpoints;
  std::int64_t train_steps = 0, test_steps = 0;
  double seconds = 0;    ///< wall clock (not part of the CSV's comparable content)
  bool resumed = false;  ///< loaded from an existing run file
};

/// One run of the protocol. `learning` = racetrack_learning_simulator(world); `model` (for
/// the exact greedy evaluations) = racetrack_mdp_double(world), or null to skip them.
/// `stop()` is polled between blocks: if it returns true the run is abandoned (nullopt).
std::optional<RacetrackRun> run_racetrack_learner(const RacetrackWorld& world,
                                                  const learn::Simulator<double>& learning,
                                                  const DecomposedMdp<double>* model,
                                                  const RacetrackProtocol& protocol,
                                                  learn::LearnMethod method, int seed,
                                                  const std::function<bool()>& stop = {});

/// A run as CSV: the fingerprint as the first line "# ...", the checkpoints, "# end ...", and
/// a last line "# checksum fnv1a64=<16 hex digits>" of every byte before it. And back: nullopt
/// if the file does not start with `fingerprint`, is incomplete, or fails its checksum (a
/// number edited by hand); check_run_file says which.
std::string racetrack_run_csv(const RacetrackRun& run, const std::string& fingerprint);
std::optional<RacetrackRun> parse_racetrack_run_csv(const std::string& text,
                                                    const std::string& fingerprint,
                                                    learn::LearnMethod method, int seed);
/// Whether an existing run file can be resumed: check_run_file (experiments/run_file.hpp).

struct Figure2Options {
  RacetrackProtocol protocol;
  /// Directory of the per-run CSV files (created). A run whose file exists with a matching
  /// fingerprint is loaded instead of recomputed (resume); each finished run is written at
  /// once, atomically.
  std::filesystem::path run_dir;
  /// Progress lines ("[3/40] local-q seed 2: 41 s"), from any thread, serialised.
  std::function<void(const std::string&)> progress;
  /// Polled between test blocks; true = stop (finished runs are kept on disk).
  std::function<bool()> interrupted;
  /// Existing run files that cannot be resumed (other settings, altered, malformed) are an
  /// InputError naming the file and the problem, before any work, unless `force` (then they
  /// are recomputed). Run files of runs that are not part of the protocol (e.g. seeds beyond
  /// --seeds) are removed in either case, and said so.
  bool force = false;
  /// Shard `shard` of `shards` (0-based): only the runs whose index k in (method, seed) order
  /// has k mod shards == shard are computed (or resumed); the result holds those alone.
  int shard = 0, shards = 1;
};

struct Figure2Result {
  std::vector<RacetrackRun> runs;  ///< in (method, seed) order; only complete runs
  int computed = 0, resumed = 0;
  bool interrupted = false;
};

/// The file name of a run in Figure2Options::run_dir: "<method>-seed<NNN>.csv".
std::string run_file_name(learn::LearnMethod method, int seed);

/// Before any work (also called by reproduce_figure2): creates run_dir, removes the run files
/// that are not part of the protocol, and throws an InputError naming the first existing run
/// file that cannot be resumed (other settings, altered, malformed), unless `force`.
void prepare_run_files(const RacetrackWorld& world, const Figure2Options& options);

/// Every (method, seed) run of the protocol, in parallel.
Figure2Result reproduce_figure2(const RacetrackWorld& world,
                                const learn::Simulator<double>& learning,
                                const DecomposedMdp<double>* model, const Figure2Options& options);

/// Across-seed curves: one row per (checkpoint, method) with the mean and sample sd of the
/// block means (unshaped, shaped, collisions, steps, laps) and of the exact greedy value.
std::string figure2_curves_csv(const Figure2Result& result);

/// Final values (after the last training episode) per method, with 95% t-intervals over
/// seeds, and the paper's three findings judged on them; Markdown.
struct Figure2Summary {
  std::string table_markdown;
  std::string findings_markdown;
  std::string final_csv;
};
Figure2Summary summarize_figure2(const Figure2Result& result, const RacetrackProtocol& protocol,
                                 const RacetrackReferences* references);

/// The figure (PNG and SVG) with gnuplot: mean curves of the four learners, one-sd bands for
/// local Q and local Sarsa, and the exact reference lines (unshaped value under truncation of
/// pi* and of pi~) when given.
struct Figure2Plot {
  std::string png, svg;
};
Figure2Plot plot_figure2(const Figure2Result& result, const RacetrackProtocol& protocol,
                         const RacetrackReferences* references);

/// The references as a Markdown table (pi* and pi~: unshaped return, steps, collisions, lap
/// probability under truncation; per lap without truncation; sum_j Q~_j(s0) vs V*(s0)).
std::string references_markdown(const RacetrackReferences& r, const RacetrackWorld& world);

}  // namespace qdecomp::experiments

namespace qdecomp::experiments {

class ReportContext;
struct ReportSection;

// ---------------------------------------------------------------------------------------
// The racetrack part of a report (`qdecomp reproduce`, `qdecomp reproduce racetrack`)
// ---------------------------------------------------------------------------------------

struct RacetrackReportOptions {
  RacetrackOptions world;      ///< the track (validated first)
  RacetrackProtocol protocol;  ///< Figure 2's protocol (validated first)
  bool force = false;          ///< Figure2Options::force
  bool references = true;      ///< compute the exact references (and the reference lines)
  bool exact_greedy = true;    ///< exact evaluations of the learners' greedy policies
  /// Files go to DIR/prefix... (e.g. "racetrack/"); runs to DIR/prefix runs_dir "/".
  std::string prefix = "racetrack/";
  /// The run files' folder under prefix: runs of different protocols (the report's --quick and
  /// full parts) keep apart, so that neither refuses the other's files.
  std::string runs_dir = "runs";
  /// The command that regenerates the section, quoted in it.
  std::string command;
  std::function<void(const std::string&)> progress;
  std::function<bool()> interrupted;
};

/// Computes the references and the Figure 2 runs, writes the files (references.csv,
/// figure2.png/svg, figure2_curves.csv, figure2_final.csv, runs/*.csv) through ctx, and
/// returns the report section. If interrupted, `*interrupted` is set and the section says
/// which runs are kept.
ReportSection racetrack_section(ReportContext& ctx, const RacetrackReportOptions& options,
                                bool* interrupted = nullptr);

/// One shard of the Figure 2 runs (`reproduce racetrack --shard I/N`): the runs of shard
/// `shard` (0-based) of `shards`, written to dir/runs_dir as the full command writes them;
/// no references, no report. `qdecomp merge` then gathers the shards' run files and runs the
/// full command, which resumes them all (docs/scaling.md, "Shards").
Figure2Result racetrack_shard(const RacetrackReportOptions& options,
                              const std::filesystem::path& dir, int shard, int shards);

/// The report part: the default track with `seeds` = 2 and the paper's protocol (quick: the
/// small track, 2 seeds, 200 episodes).
ReportSection racetrack_report_part(ReportContext& ctx);

}  // namespace qdecomp::experiments

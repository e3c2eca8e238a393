#pragma once
/// \file
/// Multi-seed tabular learner runs that keep each finished run in a run file (experiments/
/// run_file.hpp: fingerprint line, content, checksum), so that `qdecomp learn` and the learned
/// columns of `qdecomp table dollars-euros` resume an interrupted invocation and split across
/// machines (`--shard I/N`, then `qdecomp merge`; docs/scaling.md, "Shards").
///
/// A run file, `<name>-seed<NNN>.csv` (NNN the run index, at least 3 digits):
///
///   # <kind> v1; run=<i>; <settings>
///   learn-run,<method>,<root seed>,<run>,<steps>,<episodes>,<states>,<actions>,<tables>
///   <s>,<Q_t(s,a) for t, a>,<n(s,a) for a>,<greedy action>     (one line per state)
///   # checksum fnv1a64=<16 hex digits>
///
/// Q values are written as shortest round-trip decimals, so a run read back is bitwise the run
/// computed (tested: tests/experiments/learn_runs_test.cpp).
#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "qdecomp/learn/learner.hpp"
#include "qdecomp/learn/simulator.hpp"

namespace qdecomp::experiments {

/// Where and how the runs are kept.
struct RunFileOptions {
  std::filesystem::path dir;  ///< the run files' folder (created); empty = no files
  /// The fingerprint's first part, naming the command ("qdecomp learn run"); " v1" is appended.
  std::string kind = "qdecomp learn run";
  /// Everything besides the run index that determines a run (model, method, schedules, steps,
  /// root seed): a run file is resumed only if its fingerprint matches exactly.
  std::string settings;
  std::string name = "run";  ///< file name prefix
  /// Compute only the runs i with i % shards == shard (0-based); the others are left out.
  int shard = 0, shards = 1;
  bool force = false;  ///< recompute run files that cannot be resumed instead of refusing
  /// The caller has run prepare_run_files over every run file of `dir` (planned_run_files of
  /// each method sharing the folder); otherwise run_seeds_kept does, with its own runs only,
  /// and removes any other run file there.
  bool prepared = false;
  std::function<void(const std::string&)> say;  ///< progress messages (may be empty)
};

/// The runs of run_seeds_with_progress, each loaded from its run file when one matches and
/// computed (then written atomically) otherwise.
struct KeptRuns {
  std::vector<std::optional<learn::LearnResult<double>>> runs;  ///< [i]; nullopt outside the shard
  int computed = 0, resumed = 0;
};
KeptRuns run_seeds_kept(const learn::Simulator<double>& sim,
                        const learn::LearnerOptions<double>& options, std::uint64_t root_seed,
                        int runs, std::int64_t steps, int threads,
                        std::atomic<std::int64_t>* progress, const RunFileOptions& files);

/// The (file name, fingerprint) of every run, for prepare_run_files: of every shard, so that
/// shards sharing one folder (a shared file system) keep each other's files.
std::vector<std::pair<std::string, std::string>> planned_run_files(const RunFileOptions& files,
                                                                   int runs);

/// The text of a run file, and its inverse (nullopt unless the checksum holds, the fingerprint
/// is `fingerprint` and every line parses).
std::string learn_run_text(const learn::LearnResult<double>& run, const std::string& fingerprint);
std::optional<learn::LearnResult<double>> parse_learn_run(const std::string& text,
                                                          const std::string& fingerprint);
/// "<kind> v1; run=<i>; <settings>".
std::string learn_run_fingerprint(const RunFileOptions& files, int run);
/// "<name>-seed<NNN>.csv".
std::string learn_run_file_name(const RunFileOptions& files, int run);

}  // namespace qdecomp::experiments

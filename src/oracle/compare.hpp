#pragma once
/// \file
/// Finite-time verdicts (`qdecomp check-finite`, docs/oracle.md): a learner is judged after N
/// steps, when its limit is still far, by comparing the user's K runs' tables with R runs of
/// qdecomp's own learner under the same settings (the same method, schedules, initial values
/// and step count; docs/learners.md), entry by entry.
///
/// Test. For each entry (j, s, a) with at least 2 usable values on both sides (finite, and
/// visited at least min_visits times where visits are known), Welch's two-sample t statistic
///   t = (m_1 - m_2) / sqrt(s_1^2 / n_1 + s_2^2 / n_2),
/// with the Welch-Satterthwaite degrees of freedom, gives a two-sided p-value; the entry fails
/// when p < alpha / M (Bonferroni over the M entries tested). If both samples have sd 0 the
/// entry fails exactly when the means differ. If the two learners' tables after N steps have
/// the same law and each entry is roughly normal, the probability that any entry fails is at
/// most alpha (Welch's test is approximate for small, skewed samples: say so when quoting).
/// Entries with too few usable values on either side are `untested`.
#include <atomic>
#include <stdexcept>
#include <string>
#include <vector>

#include "qdecomp/learn/learner.hpp"
#include "qdecomp/learn/simulator.hpp"
#include "qdecomp/oracle/check.hpp"

namespace qdecomp::oracle {

struct CompareOptions {
  double alpha = 1e-3;
  double min_visits = 1;
  bool partial = false;  ///< untested entries do not stop a pass (CheckOptions::partial)
  void validate() const;
};

struct CompareEntry {
  int component = 0, state = 0, action = 0;
  int n_theirs = 0, n_ours = 0;
  double mean_theirs = 0, mean_ours = 0, sd_theirs = 0, sd_ours = 0;
  double p_value = 1;
  bool tested = false, pass = true;
};

struct CompareResult {
  std::vector<CompareEntry> entries;  ///< (j, s, a) with s non-terminal and a available
  int tested = 0, passed = 0, failed = 0, untested = 0;
  double threshold = 0;  ///< alpha / M
  std::string statement;
  bool partial = false;
  Verdict verdict() const { return verdict_of(passed, failed, untested, partial); }
  bool pass() const { return verdict() == Verdict::pass; }
};

/// qdecomp's own sample for the comparison: runs 0..runs-1 of root seed `root` of the learner
/// `options` (docs/random.md), `steps` steps each, as tables with their visit counts. The result
/// does not depend on `threads`.
/// `cancel` (optional): set it to stop the runs early (Ctrl-C in Python); the function then
/// throws Interrupted instead of returning partial tables.
LearnedTables own_runs(const learn::Simulator<double>& sim,
                       const learn::LearnerOptions<double>& options, std::uint64_t root, int runs,
                       std::int64_t steps, int threads, const std::atomic<bool>* cancel = nullptr);
/// own_runs stopped by its cancel flag.
struct Interrupted : std::runtime_error {
  Interrupted() : std::runtime_error("interrupted") {}
};

/// `theirs` and `ours` have the model's sizes (any numbers of runs).
CompareResult compare_tables(const DecomposedMdp<double>& mdp, const LearnedTables& theirs,
                             const LearnedTables& ours, const CompareOptions& options);

}  // namespace qdecomp::oracle

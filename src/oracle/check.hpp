#pragma once
/// \file
/// Verdicts on someone else's learned Q-tables (`qdecomp check`, `qdecomp.check`;
/// docs/oracle.md): one or many runs' tables Q_j(s, a) of a decomposed learner against the
/// exact references of the model: Q~_j (selfish, local Q-learning's limit, eq. 3), Q*_j =
/// Q_j^{pi*} (local Sarsa's, eq. 4) or Q_j^pi of a given policy.
///
/// Entries. The judged entries are the (j, s, a) with s non-terminal and a available. A run's
/// value of an entry is used when it is finite and, if visit counts are given, the run visited
/// (s, a) at least min_visits times; an entry with fewer than `min_runs` usable runs (1 for a
/// single run) is reported `unvisited`, never failed.
///
/// Many runs (R >= 2 usable values; the runs are taken as independent draws, e.g. seeds).
/// With n usable runs, mean m and sample sd s, the entry passes when
///   |m - ref| <= t_{n-1}(1 - alpha / (2 M)) s / sqrt(n) + allowance + bound,
/// M = the number of entries judged this way and `bound` the reference's certified error.
/// If every run's value were drawn from a normal law with mean ref, each entry would fail with
/// probability at most alpha / M and so (Bonferroni, no independence between entries needed)
/// any entry with probability at most alpha: the false-failure probability stated in the
/// output. For a learner that has not yet converged, `allowance` (absolute) is the distance to
/// the limit that the user accepts; with 0 the test asks for convergence. The normal model is
/// an approximation for few runs of a skewed law: say so when quoting the result.
/// One run. The entry passes when |value - ref| <= tolerance + bound (tolerance absolute; the
/// default -1 means 1e-2 max(1, max |ref|), printed with the verdict). There is no statistical
/// statement for one run.
/// Which limit. The same test is also run against the other limit (Q*_j when checking Q~_j and
/// vice versa; both when checking a policy) and the root-mean-square distance of the means to
/// each, over the entries where the two limits differ beyond their bounds, is reported, so that "my
/// local Q learned Q*_j" (a Sarsa target in Q-learning) shows as "closer to Q*_j". Greedy policy.
/// Per run and non-terminal state, argmax_a sum_j Q_j(s, a) over the available actions whose values
/// are finite (lowest index on ties); the majority over runs (lowest index on ties) is compared
/// with pi* and pi~.
#include <cstddef>
#include <string>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/policy.hpp"

namespace qdecomp::oracle {

/// The verdict over judged and unjudged entries (docs/oracle.md, "The verdict"), for check and
/// check-finite alike: PASS when every entry was judged and none failed; FAIL when one failed;
/// INCOMPLETE when none failed but some were not judged (unvisited, untested): a pass only when
/// the caller asked for a partial check; NOTHING JUDGED when no entry was judged, never a pass.
enum class Verdict { pass, fail, incomplete, nothing_judged };
Verdict verdict_of(int passed, int failed, int unjudged, bool partial);
/// "PASS", "FAIL", "INCOMPLETE", "NOTHING JUDGED"; a partial pass is "PASS (partial)".
std::string to_string(Verdict v, int unjudged, bool partial);
/// The first line of a report when something was not judged, or empty: "not judged: U of M
/// entries (WHY); ..." saying what the verdict then is.
std::string unjudged_line(int passed, int failed, int unjudged, bool partial,
                          const std::string& why);

enum class CheckTarget { selfish, optimal, policy };
const char* to_string(CheckTarget t);

/// The most entries (runs x tables x states x actions) the readers hold: beyond, the tables
/// are refused with the size before anything is allocated (about 20 bytes per entry).
inline constexpr std::size_t kMaxTableEntries = std::size_t{1} << 27;

/// Tables of R runs: value[((r T + t) S + s) A + a]; NaN where a run gives no value. T is the
/// model's K for a decomposed learner (t = j), or 1 for a global learner's one table of the
/// total (Q(s, a), whose limit is Q* = sum_j Q*_j for global Q-learning and global Sarsa).
struct LearnedTables {
  int runs = 0, components = 0, states = 0, actions = 0;
  std::vector<double> value;
  std::vector<double> visits;  ///< same layout, or empty (not given)
  double& at(int r, int j, int s, int a) {
    return value[((static_cast<std::size_t>(r) * components + j) * states + s) * actions + a];
  }
  double get(int r, int j, int s, int a) const {
    return value[((static_cast<std::size_t>(r) * components + j) * states + s) * actions + a];
  }
};

/// Reads the CSV form: a header naming the columns run, component, state, action, value and
/// optionally visits (any order; `#` lines are comments; a UTF-8 byte-order mark is skipped),
/// one line per (run, component, state, action). component, state and action are names of the
/// model or indices; component `total` on every line (when no component has that name) is a
/// global learner's one table; run is any integer (runs are numbered in increasing order).
/// InputError "SOURCE:LINE: field ..." on any problem, including a repeated entry.
LearnedTables read_tables_csv(const std::string& text, const std::string& source,
                              const DecomposedMdp<double>& mdp);

/// The same from arrays (e.g. `.npy` files, npy.hpp): `values` of shape (R, T, S, A) or
/// (T, S, A) (one run) in C order, T = K or 1 (global), NaN where a run has no value; `visits`
/// (optional) of the same shape, finite integers >= 0. InputError naming `source` for other
/// shapes, infinite values or bad counts.
LearnedTables tables_from_arrays(const std::vector<std::int64_t>& shape, std::vector<double> values,
                                 const std::vector<double>* visits,
                                 const std::vector<std::int64_t>* visits_shape,
                                 const DecomposedMdp<double>& mdp, const std::string& source);

/// The bytes of the regular file `path` (InputError "PATH: cannot open for reading: ..." or
/// "PATH: not a regular file"); the readers of check, check-finite and the traces use it.
std::string read_text_file(const std::string& path);

/// The tables of `path`: CSV (read_tables_csv), or `.npy` (npy.hpp, tables_from_arrays) when
/// the name ends in ".npy", with the visit counts of `visits_path` (empty: none; only with a
/// `.npy`). The files must be regular files. InputError naming the file on any problem.
LearnedTables read_tables_file(const std::string& path, const std::string& visits_path,
                               const DecomposedMdp<double>& mdp);

struct CheckOptions {
  CheckTarget against = CheckTarget::selfish;
  double alpha = 1e-3;    ///< family-wise false-failure probability, in (0, 1)
  double allowance = 0;   ///< >= 0, absolute
  double tolerance = -1;  ///< one run: absolute >= 0, or -1 = 1e-2 max(1, max |ref|)
  double min_visits = 1;  ///< with visit counts: fewer visits and the run's value is unused
  int min_runs = 2;       ///< many runs: fewer usable runs and the entry is `unvisited`
  double solver_tolerance = 1e-9;  ///< certified bound asked of the reference solvers
  bool value_iteration = false;    ///< references by value iteration (default: policy iteration)
  /// Unvisited entries do not stop a pass (a partial check, said on the verdict's line); without
  /// it they make the verdict INCOMPLETE. Zero judged entries are never a pass.
  bool partial = false;
  void validate() const;
};

enum class EntryStatus { pass, fail, unvisited };
const char* to_string(EntryStatus s);

struct CheckEntry {
  int component = 0, state = 0, action = 0;
  int runs = 0;  ///< usable runs
  double mean = 0, sd = 0, half_width = 0;
  double reference = 0, other = 0;  ///< the target and the other limit
  EntryStatus status = EntryStatus::unvisited;
  bool inside_other = false;  ///< the same test against the other limit passes
};

struct CheckResult {
  CheckTarget against = CheckTarget::selfish;
  /// One table of the total (a global learner) on a model of K > 1 components: the entries are
  /// (0, s, a) against the summed references, Q* = sum_j Q*_j (or Q^pi), the other limit
  /// sum_j Q~_j (what summed local Q-learners report).
  bool global = false;
  std::string reference_name, other_name;  ///< "Q~_j", "Q*_j", "Q_j^pi"
  int runs = 0;
  bool many_runs = false;
  std::vector<CheckEntry> entries;  ///< judged entries, in (j, s, a) order
  int passed = 0, failed = 0, unvisited = 0;
  int inside_other = 0;
  double level = 0;       ///< per-entry two-sided level 1 - alpha / M (many runs)
  double t_quantile = 0;  ///< at the smallest n (for the text)
  double tolerance = 0;   ///< one run: the tolerance used
  double reference_bound = 0, other_bound = 0;  ///< certified errors of the references
  /// Over the `distinguishing` entries: with a mean, and where the two limits differ by more
  /// than their bounds (with one component, or where Q~_j = Q*_j, none do).
  double rms_reference = 0, rms_other = 0;
  int distinguishing = 0;
  double max_deviation = 0;
  /// reference_name, other_name, "equally close", or "either (the two limits agree here)"
  std::string closer_to;
  /// When the means fit the references with their components permuted far better (root-mean-
  /// square distance under half the unpermuted one, K <= 6, some entry failing): table j looks
  /// like the reference's component permutation[j] (swapped components); else empty.
  std::vector<int> permutation;
  double rms_permuted = 0;
  std::vector<int> greedy, pi_star, pi_tilde;  ///< per state (-1 terminal / none)
  std::vector<int> greedy_agreeing;            ///< runs whose greedy action is the majority
  int greedy_equals_pi_star = 0, greedy_equals_pi_tilde = 0, policy_states = 0;
  std::string statement;  ///< the false-failure statement or the single-run rule
  bool partial = false;   ///< CheckOptions::partial
  /// On a model with terminal states or unavailable actions: an initial value above every
  /// reference (floor(max |reference| + bound) + 1, per table) from which a learner's terminal
  /// and unavailable-action bugs show; 0 when the model has neither.
  double suggested_initial_q = 0;
  Verdict verdict() const { return verdict_of(passed, failed, unvisited, partial); }
  bool pass() const { return verdict() == Verdict::pass; }
};

/// The references a check needs (the target and the other limit, [(j S + s) A + a], their
/// certified bounds, pi* and pi~), computed once: solving them is most of a check's time on a
/// large model, so callers that judge many tables (the Python module) keep them.
struct CheckReferences {
  CheckTarget against = CheckTarget::selfish;
  double solver_tolerance = 0;
  bool value_iteration = false;
  std::vector<double> target, other;
  double target_bound = 0, other_bound = 0;
  std::string target_name, other_name;
  std::vector<int> pi_star, pi_tilde;
};
/// `policy` is needed for CheckTarget::policy. A reference that cannot be certified (the
/// solvers' status) is an InputError naming it.
CheckReferences check_references(const DecomposedMdp<double>& mdp, const CheckOptions& options,
                                 const Policy<double>* policy = nullptr);

/// Judges `tables` (whose sizes must be the model's) against the references of `mdp`.
/// InputError on mismatched sizes or options.
CheckResult check_tables(const DecomposedMdp<double>& mdp, const LearnedTables& tables,
                         const CheckOptions& options, const Policy<double>* policy = nullptr);
/// The same with references computed before (for the same against and solver_tolerance).
CheckResult check_tables(const DecomposedMdp<double>& mdp, const LearnedTables& tables,
                         const CheckOptions& options, const CheckReferences& references);

}  // namespace qdecomp::oracle

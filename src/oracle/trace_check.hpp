#pragma once
/// \file
/// Replaying someone else's learner trace (`qdecomp check-trace`, docs/oracle.md): a trace in
/// the golden-trace format (docs/trace-format.md: header, one line per step with s, a, r_j, s',
/// a', each table's Q(s, a) before and after, alpha, flags) is replayed in exact rationals on
/// the model under the method its header names. Every field a verdict depends on is checked;
/// a header the checker cannot read completely (an unknown schedule, key or value) is refused,
/// never half-checked.
///
/// The header: every key of the format once (a duplicate or unknown key is refused), each value
/// in its grammar: seed and run decimal integers, the schedules in the one schedule grammar
/// (learn/schedule_text.hpp), start_states `default` or non-terminal state indices,
/// truncation_bootstraps 0 or 1; the sizes and gamma those of the model.
///
/// Checked at every step line:
///   numbering  `step` is the line's position (0, 1, ...); `episode` counts the episodes ended
///              before it; the trace holds exactly the header's `steps` step lines;
///   episode    a new episode starts at a start state; a continuing one from the previous s'
///              with the previous a'; `truncated` is 1 exactly when the episode reaches
///              max_episode_steps (> 0) at a non-terminal s';
///   transition s non-terminal, a available at s, P(s'|s,a) > 0, the rewards are the model's
///              r_j(s, a, s'), `terminal` is 1 exactly when s' is terminal; a' is an action
///              available at s' when the method chooses one there (Sarsa: whenever it
///              bootstraps; Q-learning: whenever the episode continues) and -1 otherwise;
///   action     a decision with explored = 0 takes a greedy action: a maximiser of
///              sum_t Q_t(s, .) over the available actions, with the tables as they were when
///              it was made (the episode's first action: before this step's update; Sarsa's
///              a': before the update of the step that chose it; Q-learning's a': after it),
///              the lowest index among ties (header `ties=any`: any maximiser); in double
///              traces the sums are formed in double, fl(Q_0 + Q_1) with 2 tables (the same in
///              any order), and with 3 or more any action within the tolerance of the maximum
///              is accepted (the rounding then depends on the order); explored = 1 where
///              epsilon is 0, or explored = 0 where epsilon is 1, is a mismatch;
///   alpha      the header's step-size schedule at this update (visit counts n(s, a) include
///              this update; linear schedules count the episodes or steps completed before it);
///   update     each table's `before` equals the replayed Q_t(s, a) (tables start at
///              initial_q, a global table at K initial_q; terminal states' values are 0) and
///              `after` equals before + alpha (y - before) with the method's target
///                local Q      y_j = r_j + gamma max_{a''} Q_j(s', a'')
///                local Sarsa  y_j = r_j + gamma Q_j(s', a')
///                global Q     y   = sum_j r_j + gamma max_{a''} Q(s', a'')
///                global Sarsa y   = sum_j r_j + gamma Q(s', a'),
///              with 0 for the bootstrap when s' is terminal, or at a truncation that does not
///              bootstrap (header `truncation_bootstraps=0`);
///   snapshot   with snapshot_every = N, T snapshot lines (tables 0..T-1 in order) follow the
///              step line of every step kN - 1 and nowhere else, each equal to the replayed
///              table.
/// At the end, the count of explored decisions is tested against the exploration schedule:
/// with eps_i the schedule's epsilon at observed decision i (glie counts n(s) as qdecomp's
/// arbitrator does: every decision at s, docs/learners.md), X = #explored and
/// W = sum_i eps_i (1 - eps_i), the check fails when |X - sum_i eps_i| > L/3 + sqrt(L^2/9 +
/// 2 v L), v the least power of two >= max(W, 1), L = ln(2 * 63 / risk). By Freedman's
/// inequality for the martingale X - sum eps_i (increments bounded by 1), peeled over the 63
/// dyadic levels of v, a learner that explores as its header says fails with probability at
/// most `risk` (default 1e-9).
///
/// Exact traces are compared exactly; double traces within `tolerance` (absolute plus
/// relative to the magnitude of the values involved). The replay continues from the trace's
/// own values (its `after`, its s' and a'), so one rounding does not cascade and, with
/// `keep_going`, one bug does not hide the next: every mismatch is counted by kind, the first
/// few of each kind are kept, and the likely causes are tallied.
///
/// Hints (the `cause` of a mismatch, when one candidate explains the value): Sarsa's target in
/// a Q-learner or the reverse, a terminal value that is not zeroed, the target at a terminal
/// transition scaled by gamma, a max over actions unavailable at s', another component's
/// reward, an update applied twice, alpha counted off by one, per state, per step or in the
/// other unit, Sarsa's a' chosen after the update, an episode reset that keeps the last state,
/// epsilon decayed per step instead of per state visit.
#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"

namespace qdecomp::oracle {

struct TraceCheckOptions {
  double tolerance = 1e-9;  ///< double traces: |got - expected| <= tol (1 + |expected|)
  /// Report every mismatch (continuing from the trace's own values) instead of stopping at
  /// the first one.
  bool keep_going = false;
  int examples_per_kind = 3;  ///< with keep_going: the mismatches kept of each kind
  /// False-failure probability of the exploration count test (in (0, 1)).
  double exploration_risk = 1e-9;
  /// Double traces: each `after` must be the IEEE double of the documented update computed
  /// in its order, fl(x + fl(alpha fl(fl(r + fl(gamma boot)) - x))) (r of a global table summed
  /// j = 0..K-1 in double), bit for bit, instead of within `tolerance`: the strength of an exact
  /// trace at the size of a double one, for a learner that implements the update in this form
  /// (qdecomp's learners do).
  bool bitwise = false;
};

struct TraceMismatch {
  std::int64_t step = -1;  ///< the step (the last step line before it, for end checks)
  int line = 0;            ///< the file line (0: the end of the trace)
  /// numbering | episode | transition | action | exploration | alpha | update | snapshot |
  /// length
  std::string kind;
  std::string field, got, expected, why;
  std::string cause;            ///< a short name of the likely bug, or empty
  std::string message() const;  ///< "step 37 (line 39): q1_after = ..., expected ... (why)"
};

struct TraceCheckResult {
  std::int64_t steps = 0;      ///< step lines replayed
  std::int64_t snapshots = 0;  ///< snapshot lines checked (full tables, trace-format.md)
  bool pass = true;
  /// The first mismatch (when !pass): its step, line, field and values, as in `examples[0]`.
  std::int64_t step = -1;
  int line = 0;
  std::string field, got, expected, why;
  std::int64_t mismatches = 0;  ///< all mismatches seen (1 when the replay stopped at the first)
  std::vector<TraceMismatch> examples;  ///< the first few of each kind, in trace order
  std::vector<std::pair<std::string, std::int64_t>> kinds;   ///< count per kind, first seen first
  std::vector<std::pair<std::string, std::int64_t>> causes;  ///< count per likely cause
  bool stopped = false;  ///< the replay stopped at the first mismatch (no keep_going)
  /// What was checked: greedy decisions, decisions whose explored flag was seen, explored
  /// ones, and the exploration test's expectation and allowed deviation (0 when every seen
  /// decision had epsilon 0 or 1, so that the flags were checked exactly).
  std::int64_t greedy_checked = 0, decisions = 0, explored = 0;
  double exploration_expected = 0, exploration_allowed = 0;
  std::string method, arithmetic;
  bool bitwise = false;  ///< a double trace checked bit for bit (TraceCheckOptions)
  /// When the header's initial_q could hide bugs on this model (it has terminal states or
  /// unavailable actions, and initial_q is not above every |Q| it can reach): a note naming a
  /// value that exposes them (above max |r| / (1 - gamma)); else empty. Not part of the
  /// verdict.
  std::string advice;
  std::string message() const;  ///< one line
  std::string report() const;   ///< the lines to print: the message, then (keep_going) the
                                ///< kinds with their examples and the likely causes
};

/// A trace fed line by line (the logic of `check-trace`; Python's qdecomp.TraceChecker).
/// `header` is the first line (without its line end); InputError (SOURCE:LINE: field) for a
/// malformed header or line, or one of another model's sizes. The model must outlive it.
class TraceChecker {
 public:
  TraceChecker(const DecomposedMdp<Rational>& mdp, const std::string& header, std::string source,
               const TraceCheckOptions& options = {});
  ~TraceChecker();
  TraceChecker(TraceChecker&&) noexcept;
  TraceChecker& operator=(TraceChecker&&) noexcept;
  /// The next line after the header, without its line end ("\n"; a trailing '\r' is taken for
  /// the rest of a CRLF line end, as by LineReader): a step line, a snapshot line, a comment
  /// (`#...`) or a blank line. Returns false once the replay has stopped (a mismatch
  /// without keep_going); later lines are then ignored.
  bool feed(const std::string& line);
  /// The end checks (step count, a missing last snapshot, the exploration test) and the
  /// verdict. Call once, after the last line. `declared_steps` >= 0 replaces the header's
  /// `steps` (an in-process checker that learns the count only at the end).
  TraceCheckResult finish(std::int64_t declared_steps = -1);
  /// The verdict so far (without the end checks).
  const TraceCheckResult& result() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// `text`: the whole trace; `source` names it in messages.
TraceCheckResult check_trace(const DecomposedMdp<Rational>& mdp, const std::string& text,
                             const std::string& source, const TraceCheckOptions& options = {});

/// Two traces compared line by line (`qdecomp diff-trace`): the header fields other than
/// `model` must be equal, and each trace must have every key of the other; then the step and
/// snapshot lines of each (comments and blank lines skipped in each trace on its own) field by
/// field, as numbers (exactly, or within `tolerance` x (1 + |value|) when either trace is
/// double). The first difference names the step, both file lines, the field (by the column
/// names of the format) and both values; `same` when none.
struct TraceDiff {
  bool same = true;
  int line = 0;            ///< the line in the first trace
  int line_b = 0;          ///< and in the second
  std::int64_t step = -1;  ///< the differing step (-1: the header)
  std::string field, a, b;
  std::int64_t lines = 0;  ///< step lines compared
  std::string message() const;
};
TraceDiff diff_traces(const std::string& a, const std::string& b, const std::string& source_a,
                      const std::string& source_b, double tolerance = 1e-9);

}  // namespace qdecomp::oracle

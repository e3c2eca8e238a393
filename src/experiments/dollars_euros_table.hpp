#pragma once
/// \file
/// The analytic-versus-exact table of the dollars-and-euros world at one (epsilon, gamma):
/// for every (component, action) of Q~ (selfish, eq. 3) and Q* (optimal, eq. 1 and 4), and for
/// V*, pi*(s0), pi~(s0), V^{pi~} and the loss, five columns:
///   paper   the paper's printed formula (analytic/dollars_euros_paper.hpp), blank where the
///           paper prints nothing (and everywhere when the rewards are not the paper's);
///   closed  the closed form of analytic/dollars_euros.hpp in exact rationals;
///   exact   the exact rational solver (optimal_components / selfish_components) on the
///           DecomposedMdp<Rational> from dollars_euros_mdp();
///   double  the double solver on the same model .convert<double>(), with its certified bound;
///   flag    "DIFFERS" when paper != exact.
/// Internal consistency (never expected to fail; checked on every run): closed == exact, the
/// double value within its certified bound of the exact value, the exact argmax inside the
/// double solver's tie set. A failure is reported in `internal_errors` (the CLI exits 3).
///
/// Bounds of sums. The solvers certify each component separately; for a sum of components
/// (sum_j Q~_j, V^{pi~}) and for the loss (V* - V^{pi~}) this table adds the bounds of the
/// terms plus the rounding of the double addition (|result| * 2^-52), which is sound.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "qdecomp/learn/learner.hpp"

#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/solvers/certificate.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"

namespace qdecomp::experiments {

/// Learned columns (docs/cli.md, `table dollars-euros --learn-steps`): `seeds` runs of local Q
/// (beside Q~_j, sum_j Q~_j and pi~) and of local Sarsa (beside Q*_j, Q* and pi*), runs
/// 0..seeds-1 of `root_seed`, schedules de_learn_options(); the across-seed mean with a
/// Student-t 95% confidence interval (experiments/learned_columns.hpp). Off when steps = 0.
struct DeLearnOptions {
  std::int64_t steps = 0;  ///< transitions per run; 0 = no learned columns
  int seeds = 10;          ///< runs per learner, >= 2 (an interval needs two)
  std::uint64_t root_seed = 1;
  int threads = 1;  ///< >= 1; the numbers do not depend on it
  /// Keep each finished run in runs_dir/runs/ (experiments/learn_runs.hpp; empty = none); a
  /// rerun resumes them. With shards > 1 only the runs i with i % shards == shard are computed
  /// (add_learned_columns then adds nothing: the table is made by `qdecomp merge`).
  std::string runs_dir;
  int shard = 0, shards = 1;
  bool force = false;  ///< recompute run files that cannot be resumed
  bool enabled() const { return steps > 0; }
  /// Throws InputError naming the option (--learn-steps, --learn-seeds, --threads).
  void validate() const;
};

/// The runs of the learned columns (local Q, then local Sarsa): every run, or only the shard's
/// (then `computed + resumed` of them), kept in runs_dir when given.
struct DeLearnRuns {
  std::vector<std::optional<learn::LearnResult<double>>> local_q, local_sarsa;
  int computed = 0, resumed = 0;
};
DeLearnRuns de_learned_runs(const DollarsEurosOptions& world, const DeLearnOptions& learn);

/// The learners' schedules for the learned columns and the convergence figure: alpha =
/// n(s,a)^-0.7 (visit_count(1, 0.7)) and epsilon = 100 / (100 + n(s)) (glie(100)), the
/// schedules of tests/learn/convergence_test.cpp.
learn::LearnerOptions<double> de_learn_options(learn::LearnMethod method);

/// A learned cell of a row (present only for the rows named in DeLearnOptions).
struct DeLearnedCell {
  bool present = false;
  std::string method;  ///< "local-q" or "local-sarsa"
  int runs = 0;
  double mean = 0, half_width = 0;  ///< numeric rows
  bool inside = false;              ///< exact value inside mean +- half_width
  std::string text;                 ///< policy rows: "NoOp (10/10 seeds)"
};

/// One row of the table. Numeric rows have `closed`, `exact`; policy rows (pi*, pi~) have the
/// *_text fields instead (the chosen action and, if there is a tie, the tied set).
struct DeTableRow {
  std::string block;      ///< "selfish" (Q~) or "optimal" (Q*)
  std::string quantity;   ///< "Q~_j", "Q~", "V^pi~_j", "V^pi~", "loss", "Q*_j", "Q*", "V*_j", ...
  std::string component;  ///< "dollars", "euros", "sum" or "" (policy rows)
  std::string action;     ///< "Left", "Up", "Right", "NoOp" or "" (state values)
  bool is_policy = false;
  std::optional<Rational> paper;  ///< numeric value of the printed formula, if printed
  std::string paper_formula;      ///< the printed text (or statement), "" if nothing printed
  std::string paper_text;         ///< policy rows: the paper's statement, e.g. "Up"
  Rational closed, exact;
  double value_double = 0, bound = 0;
  bool double_comparable = true;  ///< false if the double solver chose another policy (ties)
  std::string closed_text, exact_text, double_text;  ///< policy rows
  bool paper_differs = false;  ///< the paper's value/statement disagrees with exact
  DeLearnedCell learned;       ///< learned column (add_learned_columns)
};

struct DeTable {
  DollarsEurosOptions options;
  bool paper_rewards = true;  ///< the printed formulas apply (rewards are the paper's)
  std::vector<DeTableRow> rows;
  /// Certificates of the four solver runs (exact/double x optimal/selfish), labelled.
  std::vector<std::pair<std::string, Certificate>> certificates;
  bool all_converged = true;
  std::vector<std::string> internal_errors;   ///< closed != exact etc.: must stay empty
  std::optional<DeLearnOptions> learn;        ///< set by add_learned_columns
  int learn_computed = 0, learn_resumed = 0;  ///< runs computed / loaded from run files
  int paper_differences() const;
};

/// Computes the table. Validates the options (InputError).
DeTable dollars_euros_table(const DollarsEurosOptions& options);

/// Fills the learned columns (dollars_euros_learned.cpp). Validates `learn` (InputError).
void add_learned_columns(DeTable& t, const DeLearnOptions& learn);

/// The command line that regenerates this table (`qdecomp table dollars-euros ...`), with the
/// learned-column options when `learn` is enabled.
std::string dollars_euros_table_command(const DollarsEurosOptions& options,
                                        const std::string& format = "",
                                        const std::string& output = "",
                                        const DeLearnOptions& learn = {});

std::string render_markdown(const DeTable& t, int heading_level = 1);
std::string render_csv(const DeTable& t);
std::string render_json(const DeTable& t);

/// "1/10" or "0" (canonical) -- the exact text used in command lines and tables.
std::string exact_text(const Rational& x);

}  // namespace qdecomp::experiments

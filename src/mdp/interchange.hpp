#pragma once
/// \file
/// Other tools' model formats, read and written exactly (docs/formats.md): Storm's explicit DRN
/// (`@type: MDP`, one reward model per component, plus `total` when K > 1) and PRISM's explicit
/// files (`.tra`, `.lab`, one `.trew` per component, plus the `total` structure when K > 1).
/// `qdecomp convert IN OUT` and the Python module use them.
///
/// What the formats cannot hold, and what is done about it (each is also said in the notes the
/// writers return, which the CLI prints):
/// - the discount: neither format has one. It is kept in a comment, `// qdecomp-gamma 9/10` in
///   DRN and `# qdecomp-gamma 9/10` in the PRISM .tra, read back by qdecomp; the model checkers
///   ignore it. `discount_as_sink` turns a discounted model into an undiscounted one with the
///   same values on every original state, which the checkers' total-reward properties then
///   compute (docs/formats.md, "Checking the numbers in Storm and PRISM").
/// - terminal states: written as absorbing states (one self-loop, zero reward) labelled
///   `terminal`; read back as terminal states (a `terminal` state that is not absorbing with
///   zero reward is refused).
/// - per-transition rewards (both formats' rewards belong to the state or the choice): written
///   as the expected reward of the choice, sum_{s'} P(s'|s,a) r_j(s,a,s'). Every discounted
///   value qdecomp computes depends on the rewards only through these expectations, so the
///   references are unchanged; a learner that samples rewards from the file sees less noise.
/// - names: choices carry the action names as labels (PRISM: only when every name is an
///   identifier, else a0, a1, ... by index with `# qdecomp-action-labels index`); the action,
///   state, component and model names are kept in `qdecomp-...` comments.
/// Numbers are exact: a rational is written as its exact decimal when it has one (denominator
/// 2^a 5^b) and as "p/q" otherwise (Storm reads both; PRISM's default engines read decimals
/// only, so write_prism refuses other fractions, naming DRN). Reading, every number is parsed
/// exactly; rows must sum to exactly 1 unless snapping is asked for (array_model.hpp's rule).
/// A PRISM model is written as one set of files, checked on reading (`# qdecomp-files`).
#include <iosfwd>
#include <optional>
#include <string>
#include <vector>

#include "qdecomp/mdp/array_model.hpp"
#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/policy.hpp"
#include "qdecomp/mdp/rational.hpp"

namespace qdecomp {

/// The exact decimal of x when its denominator is 2^a 5^b ("0.375", "-12", "1.5e-30" never:
/// plain digits only), else "p/q".
std::string exact_number_text(const Rational& x);

/// The undiscounted model with the same values: every row of a non-terminal state keeps its
/// successors with probability gamma P(s'|s,a) and goes to a new terminal state `sink` with
/// probability 1 - gamma, and every transition of the row carries the row's expected reward
/// sum_{s'} P(s'|s,a) r_j(s,a,s'). For any policy pi, V^pi_j of the new model on the original
/// states equals V^pi_j of the old (the Bellman equation V = r_pi + gamma P_pi V is the same
/// equation), so Q*, Q*_j, Q~_j and every Q_j^pi agree. gamma = 1 models are returned as they
/// are. `notes` (if given) receives one line saying what was done.
DecomposedMdp<Rational> discount_as_sink(const DecomposedMdp<Rational>& mdp,
                                         std::vector<std::string>* notes = nullptr);

/// The Markov chain a policy induces, as a model with one action "pi" at every non-terminal
/// state: P(s'|s) = sum_a pi(a|s) P(s'|s,a) and, per successor, the reward whose expectation is
/// the policy's expected reward, r_j(s, s') = sum_a pi(a|s) P(s'|s,a) r_j(s,a,s') / P(s'|s).
/// Its V_j are the policy's V_j^pi exactly (the same equation V = r_pi + gamma P_pi V), so a
/// model checker's total reward of each reward model on it gives qdecomp's V_j^pi, e.g. of pi*
/// (Q*_j's V) or pi~ (docs/formats.md). The policy must be valid for the model (read_policy).
DecomposedMdp<Rational> induced_by_policy(const DecomposedMdp<Rational>& mdp,
                                          const Policy<Rational>& policy);

/// A discount given as text ("9/10", "0.99"): exact, in (0, 1]; InputError naming `option`.
Rational parse_discount(const std::string& text, const std::string& option);

struct InterchangeReadOptions {
  std::optional<Rational> gamma;  ///< overrides the file's qdecomp-gamma comment
  ArrayModelOptions rows;         ///< snapping of rows that do not sum to 1
};

/// Storm's DRN. Writing: `@type: MDP`, `@reward_models` = the component names, one `action`
/// per available action (its name as the choice label) with the expected rewards
/// `[r_1, ..., r_K]`, successors by increasing index; state 0 is labelled `init`. Notes (what
/// the format could not hold) are appended to `notes`.
void write_drn(std::ostream& out, const DecomposedMdp<Rational>& mdp,
               std::vector<std::string>* notes = nullptr);
/// Reads `@type: MDP` (or DTMC) DRN without parameters or placeholders: rewards of a choice =
/// the state's reward + the choice's; choices named by their labels (`__NOLABEL__` or none:
/// "c<k>", k the choice's position in its state); action names in order of first appearance,
/// an action unavailable where a state has no such choice. Errors name `source`, the line and
/// the field. The discount: options.gamma, else the file's `// qdecomp-gamma G` comment, else
/// an InputError asking for it.
DecomposedMdp<Rational> read_drn(std::istream& in, const std::string& source,
                                 const InterchangeReadOptions& options = {},
                                 ArrayModelReport* report = nullptr);

/// PRISM's explicit files (see write_prism / read_prism in the PRISM section below).
void write_prism(const std::string& tra_path, const DecomposedMdp<Rational>& mdp,
                 std::vector<std::string>* notes = nullptr);
DecomposedMdp<Rational> read_prism(const std::string& tra_path,
                                   const InterchangeReadOptions& options = {},
                                   ArrayModelReport* report = nullptr);

/// The model formats of `qdecomp convert` (and the Python module's read/write with a format).
enum class ModelFormat { qdm, drn, prism };
/// "qdm", "drn" or "prism"; InputError naming `option` for anything else.
ModelFormat parse_model_format(const std::string& name, const std::string& option);
/// From the file name: .qdm, .drn, .tra (PRISM: the other files beside it share the stem).
/// InputError naming `option` when the extension says nothing.
ModelFormat model_format_of(const std::string& path, const std::string& option);
const char* to_string(ModelFormat f);

/// Reads a model in any of the formats (PRISM: `path` is the .tra file).
DecomposedMdp<Rational> read_model_as(const std::string& path, ModelFormat format,
                                      const InterchangeReadOptions& options = {},
                                      ArrayModelReport* report = nullptr);
/// The text of a one-file format (.qdm, DRN) for a stream (`-` = standard output); PRISM,
/// several files, is refused with an InputError. `notes` and `comment` as for write_model_as.
std::string model_text_as(const DecomposedMdp<Rational>& mdp, ModelFormat format,
                          const std::string& comment = "",
                          std::vector<std::string>* notes = nullptr);
/// Writes atomically (every file of a PRISM model); `notes` receives what the format could not
/// hold. `comment` goes into the file's header where the format has comments.
void write_model_as(const std::string& path, const DecomposedMdp<Rational>& mdp, ModelFormat format,
                    const std::string& comment = "", std::vector<std::string>* notes = nullptr);

}  // namespace qdecomp

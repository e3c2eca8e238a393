#pragma once
/// \file
/// A finite MDP whose reward is a vector of components (paper Section 2).
///
///   states s in {0..S-1}, actions a in {0..A-1}, components j in {0..K-1},
///   P(s'|s,a) sparse, r(s,a,s') = sum_j r_j(s,a,s'), discount gamma in (0,1].
///
/// Terminal states are absorbing with value 0: they have no actions and no transitions, and a
/// reward for reaching one is paid on the transition into it. Every non-terminal state has at
/// least one available action; an action is available at s exactly when it has transitions
/// (an optional mask declares actions unavailable explicitly, and then they must have none).
///
/// Storage is CSR over (s,a) pairs, pair index s*A + a: the entries of pair p are
/// [row_begin(p), row_end(p)), sorted by next state, each with a probability and K rewards.
/// Objects are immutable once built; build them with DecomposedMdpBuilder, which validates.
#include <algorithm>
#include <cstdint>
#include <numeric>
#include <span>
#include <string>
#include <vector>

#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/scalar.hpp"

namespace qdecomp {

/// Tolerance of the sum-to-one check for double models (exact models are checked exactly).
inline constexpr double kProbabilitySumTolerance = 1e-12;

template <class Scalar>
class DecomposedMdpBuilder;

template <class Scalar>
class DecomposedMdp {
 public:
  using Index = std::int64_t;

  int num_states() const { return num_states_; }
  int num_actions() const { return num_actions_; }
  int num_components() const { return static_cast<int>(component_names_.size()); }
  Index num_pairs() const { return static_cast<Index>(num_states_) * num_actions_; }
  Index num_entries() const { return static_cast<Index>(next_.size()); }
  const Scalar& gamma() const { return gamma_; }

  Index pair(int s, int a) const { return static_cast<Index>(s) * num_actions_ + a; }
  bool is_terminal(int s) const { return terminal_[s] != 0; }
  bool is_available(int s, int a) const {
    return row_offset_[pair(s, a) + 1] > row_offset_[pair(s, a)];
  }
  Index row_begin(Index p) const { return row_offset_[p]; }
  Index row_end(Index p) const { return row_offset_[p + 1]; }
  int next_state(Index e) const { return next_[e]; }
  const Scalar& probability(Index e) const { return probability_[e]; }
  const Scalar& reward(Index e, int j) const { return reward_[e * num_components() + j]; }
  /// The CSR arrays themselves, for hot loops: row_offsets() has num_pairs() + 1 entries,
  /// next_states() and probabilities() num_entries(), rewards() num_entries() * K (entry-major).
  std::span<const Index> row_offsets() const { return row_offset_; }
  std::span<const int> next_states() const { return next_; }
  std::span<const Scalar> probabilities() const { return probability_; }
  std::span<const Scalar> rewards() const { return reward_; }

  const std::string& name() const { return name_; }
  const std::vector<std::string>& component_names() const { return component_names_; }
  const std::vector<std::string>& action_names() const { return action_names_; }
  const std::vector<std::string>& state_names() const { return state_names_; }
  std::string state_label(int s) const {
    return state_names_.empty() ? std::to_string(s) : state_names_[s];
  }
  std::string action_label(int a) const { return action_names_[a]; }
  /// Whether the file declared this (s,a) unavailable explicitly (for a faithful rewrite).
  bool declared_unavailable(int s, int a) const {
    return !declared_unavailable_.empty() && declared_unavailable_[pair(s, a)] != 0;
  }

  /// Relative error of every probability, reward and gamma of this model with respect to the
  /// exact model it was converted from: 0 when built directly, 2^-53 after rational -> double.
  double representation_error() const { return representation_error_; }

  /// Why this (exact) model cannot be converted to double without changing a number, e.g.
  /// "m.qdm:7: transition (s=0, a=0) -> 1: reward of component 'c': 1e-400 underflows double
  /// ..." (empty if it can). Set by the model reader, which knows the file, line and field;
  /// convert<double>() refuses with this message. Exact solvers do not need it.
  const std::string& double_conversion_issue() const { return double_conversion_issue_; }

  /// Actions available at s, increasing.
  std::vector<int> available_actions(int s) const {
    std::vector<int> out;
    for (int a = 0; a < num_actions_; ++a)
      if (is_available(s, a)) out.push_back(a);
    return out;
  }

  /// The same model in another scalar type. Rational -> double rounds each number to nearest
  /// and records the rounding in representation_error(); double -> Rational is exact.
  template <class To>
  DecomposedMdp<To> convert() const;

 private:
  friend class DecomposedMdpBuilder<Scalar>;
  template <class>
  friend class DecomposedMdp;

  int num_states_ = 0, num_actions_ = 0;
  Scalar gamma_{1};
  std::string name_;
  std::vector<std::string> component_names_, action_names_, state_names_;
  std::vector<char> terminal_;
  std::vector<char> declared_unavailable_;  // empty when no mask was declared
  std::vector<Index> row_offset_;
  std::vector<int> next_;
  std::vector<Scalar> probability_;
  std::vector<Scalar> reward_;
  double representation_error_ = 0.0;
  std::string double_conversion_issue_;
};

/// Collects a model and validates it in build(). Indices are checked as they are added;
/// sums, duplicates, availability and terminal rules are checked in build(). Every error is
/// an InputError whose message names the state, action and value (and the source line, when
/// the caller passed one).
template <class Scalar>
class DecomposedMdpBuilder {
 public:
  DecomposedMdpBuilder(int num_states, int num_actions, std::vector<std::string> component_names);

  DecomposedMdpBuilder& set_name(std::string name);
  DecomposedMdpBuilder& set_gamma(const Scalar& gamma);
  DecomposedMdpBuilder& set_action_names(std::vector<std::string> names);
  DecomposedMdpBuilder& set_state_names(std::vector<std::string> names);
  DecomposedMdpBuilder& set_terminal(int s, bool terminal = true);
  DecomposedMdpBuilder& set_unavailable(int s, int a);
  /// Relative rounding of each probability, reward and gamma of this model with respect to an
  /// exact model it approximates (e.g. 2^-53 when each number is the double nearest an exact
  /// rational); 0 (the default) when the numbers given are the model. Solvers widen their
  /// certificates by it, so that they cover the exact model. Must be in [0, 2^-20].
  DecomposedMdpBuilder& set_representation_error(double relative_error);
  /// See DecomposedMdp::double_conversion_issue (the first such number, named by its source).
  DecomposedMdpBuilder& set_double_conversion_issue(std::string why) {
    model_.double_conversion_issue_ = std::move(why);
    return *this;
  }
  /// Adds P(next|s,a) = probability with reward vector r_j(s,a,next). `line` (> 0) is the
  /// source line for messages. The probability is taken by value (pass an rvalue to move it
  /// in); the rewards are copied, or moved from an rvalue vector.
  DecomposedMdpBuilder& add_transition(int s, int a, int next, Scalar probability,
                                       std::span<const Scalar> rewards, int line = 0);
  DecomposedMdpBuilder& add_transition(int s, int a, int next, Scalar probability,
                                       std::vector<Scalar>&& rewards, int line = 0);
  DecomposedMdpBuilder& add_transition(int s, int a, int next, Scalar probability,
                                       std::initializer_list<Scalar> rewards, int line = 0) {
    return add_transition(s, a, next, std::move(probability),
                          std::span<const Scalar>(rewards.begin(), rewards.size()), line);
  }
  /// All transitions at once, as the model's own CSR arrays (see DecomposedMdp): `row_offset`
  /// has num_pairs() + 1 entries, starting at 0 and non-decreasing; the entries of each pair
  /// are sorted by next state; `reward` is entry-major (K per entry). Instead of add_transition
  /// (not both): the arrays are moved into the model, so a reader that fills them in order
  /// holds no second copy. build() checks every rule that add_transition and build() check
  /// (its messages name no source line).
  DecomposedMdpBuilder& set_rows(std::vector<std::int64_t> row_offset, std::vector<int> next,
                                 std::vector<Scalar> probability, std::vector<Scalar> reward);
  /// Sizes of the model so far.
  int num_states() const { return model_.num_states_; }
  int num_actions() const { return model_.num_actions_; }
  int num_components() const { return static_cast<int>(model_.component_names_.size()); }
  void reserve(std::size_t entries);

  DecomposedMdp<Scalar> build();

 private:
  struct Pending {
    std::int64_t pair;
    int next;
    int line;
    std::int64_t index;  // into pending probability/reward storage
  };
  std::string where(int s, int a, int line) const;
  /// Validates indices, probability and rewards of a transition about to be added.
  void check_transition(int s, int a, int next, const Scalar& probability,
                        std::span<const Scalar> rewards, int line) const;
  /// Records a transition whose probability and rewards were already appended to storage.
  void push_pending(int s, int a, int next, int line);
  /// The rows given by set_rows: shapes, each entry as check_transition, sorted and distinct
  /// next states, terminal states and declared-unavailable pairs without entries.
  void check_rows() const;
  DecomposedMdp<Scalar> model_;
  std::vector<Pending> pending_;
  std::vector<Scalar> pending_probability_;
  std::vector<Scalar> pending_reward_;
  bool gamma_set_ = false;
  bool rows_set_ = false;
};

}  // namespace qdecomp

#include "qdecomp/mdp/decomposed_mdp_impl.hpp"

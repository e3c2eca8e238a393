#pragma once
/// \file
/// A simulator that samples transitions from a DecomposedMdp<Scalar>: the very model the
/// solvers use (one source of truth), copied once into flat arrays for the learners' loop.
///
/// Sampling (fixed algorithm, docs/learners.md "Simulator"). For the pair p = (s, a) with
/// entries e_0 < ... < e_{k-1} in the model's stored order (sorted by next state) and
/// cumulative probabilities C_i = P(e_0) + ... + P(e_i), one 53-bit draw k = g() >> 11 (the
/// same word uniform01 uses: u = k / 2^53) selects the first entry i with u < C_i. The
/// comparison is made exactly: u < C_i <=> k < ceil(C_i * 2^53) for an integer k, so every
/// threshold T_i = ceil(C_i * 2^53) is precomputed as an integer.
///   - Rational models: C_i is the exact partial sum, T_i = ceil(C_i 2^53) in GMP integers,
///     i.e. the dyadic u = k/2^53 of the draw is compared exactly with the rational C_i.
///   - double models: C_i is the partial sum in double, left to right; C_i * 2^53 is exact,
///     so the integer test is the same as the double test uniform01(g) < C_i.
///   The last entry of positive probability gets T = 2^53 (always taken if reached): in
///   exact models C = 1 there anyway; in double models it absorbs any mass lost to rounding
///   (as `categorical` in src/random/rng.hpp). A double model converted from a rational one
///   therefore takes the same path as the rational model for the same stream, except when a
///   draw falls between a rounded and an exact cumulative sum (probability <= 2^-52 per step).
///
/// Start states are drawn uniformly from a list: one uniform_below(n) draw when n > 1, none
/// when n = 1. The default list is every non-terminal state (for dollars-and-euros: s0).
///
/// Simulators can also be built from SimulatorRows: entries given directly with their
/// thresholds, where one row may list the same next state more than once (a world's raw,
/// unmerged outcomes, e.g. the racetrack's, whose collision flag differs between outcomes
/// reaching the same state). The sampling rule is the same.
#include <cstdint>
#include <memory>
#include <numeric>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/scalar.hpp"
#include "qdecomp/random/rng.hpp"

namespace qdecomp::learn {

/// Entries of a simulator given directly (see the file comment). Pair p = s * A + a owns
/// entries [row_offset[p], row_offset[p+1]); entry i has threshold[i] (non-decreasing within
/// a row, the last entry of a non-empty row 2^53), next[i], and rewards
/// reward[i * K .. i * K + K - 1]. A non-terminal state's available actions are its
/// non-empty rows; terminal states have empty rows.
template <class Scalar>
struct SimulatorRows {
  int num_states = 0, num_actions = 0, num_components = 0;
  Scalar gamma{1};
  std::vector<char> terminal;            ///< [s]
  std::vector<std::int64_t> row_offset;  ///< size S * A + 1
  std::vector<std::uint64_t> threshold;
  std::vector<int> next;
  std::vector<Scalar> reward;
};

template <class Scalar>
class Simulator {
 public:
  using Index = std::int64_t;
  static constexpr std::uint64_t kOne = std::uint64_t{1} << 53;

  /// From rows given directly (checked: sizes, thresholds, next states; std::invalid_argument
  /// on a malformed table, which is a bug of the caller, not user input).
  explicit Simulator(const SimulatorRows<Scalar>& rows)
      : num_states_(rows.num_states),
        num_actions_(rows.num_actions),
        num_components_(rows.num_components),
        gamma_(rows.gamma) {
    const int S = num_states_, A = num_actions_, K = num_components_;
    const Index pairs = static_cast<Index>(S) * A;
    if (S < 1 || A < 1 || K < 1 || static_cast<Index>(rows.terminal.size()) != S ||
        static_cast<Index>(rows.row_offset.size()) != pairs + 1 || rows.row_offset[0] != 0)
      throw std::invalid_argument("SimulatorRows: inconsistent sizes");
    const Index entries = rows.row_offset[pairs];
    if (static_cast<Index>(rows.threshold.size()) != entries ||
        static_cast<Index>(rows.next.size()) != entries ||
        static_cast<Index>(rows.reward.size()) != entries * K)
      throw std::invalid_argument("SimulatorRows: entry arrays do not match row_offset");
    row_offset_ = rows.row_offset;
    entry_.resize(entries);
    reward_.resize(entries * (K + 1));
    for (Index p = 0; p < pairs; ++p) {
      const Index b = row_offset_[p], e = row_offset_[p + 1];
      if (e < b) throw std::invalid_argument("SimulatorRows: row_offset decreases");
      if (e > b && rows.threshold[e - 1] != kOne)
        throw std::invalid_argument("SimulatorRows: a row's last threshold is not 2^53");
      for (Index i = b; i < e; ++i) {
        if (i > b && rows.threshold[i] < rows.threshold[i - 1])
          throw std::invalid_argument("SimulatorRows: thresholds decrease within a row");
        const int t = rows.next[i];
        if (t < 0 || t >= S) throw std::invalid_argument("SimulatorRows: next state out of range");
        entry_[i] = {rows.threshold[i], t, rows.terminal[t] ? 1 : 0};
        Scalar total(0);
        for (int j = 0; j < K; ++j) {
          reward_[i * (K + 1) + j] = rows.reward[i * K + j];
          total += rows.reward[i * K + j];
        }
        reward_[i * (K + 1) + K] = total;
      }
    }
    std::vector<std::vector<int>> available(S);
    for (int s = 0; s < S; ++s)
      if (!rows.terminal[s])
        for (int a = 0; a < A; ++a)
          if (row_offset_[pair(s, a) + 1] > row_offset_[pair(s, a)]) available[s].push_back(a);
    finish_states(rows.terminal, std::move(available), "rows");
  }

  explicit Simulator(const DecomposedMdp<Scalar>& mdp)
      : num_states_(mdp.num_states()),
        num_actions_(mdp.num_actions()),
        num_components_(mdp.num_components()),
        gamma_(mdp.gamma()) {
    const Index pairs = mdp.num_pairs();
    row_offset_.assign(mdp.row_offsets().begin(), mdp.row_offsets().end());
    const Index entries = mdp.num_entries();
    entry_.resize(entries);
    const int K = num_components_;
    reward_.resize(entries * (K + 1));
    for (Index p = 0; p < pairs; ++p) {
      const Index b = mdp.row_begin(p), e = mdp.row_end(p);
      Scalar cum(0);
      Index last_positive = -1;
      for (Index i = b; i < e; ++i) {
        cum += mdp.probability(i);
        if (mdp.probability(i) > 0) last_positive = i;
        entry_[i].threshold = scaled_ceiling(cum);
        entry_[i].next = mdp.next_state(i);
        entry_[i].next_terminal = mdp.is_terminal(mdp.next_state(i)) ? 1 : 0;
        Scalar total(0);
        for (int j = 0; j < K; ++j) {
          reward_[i * (K + 1) + j] = mdp.reward(i, j);
          total += mdp.reward(i, j);
        }
        reward_[i * (K + 1) + K] = total;
      }
      if (last_positive >= 0)
        for (Index i = last_positive; i < e; ++i) entry_[i].threshold = kOne;
    }
    std::vector<char> terminal(num_states_);
    std::vector<std::vector<int>> available(num_states_);
    for (int s = 0; s < num_states_; ++s) {
      terminal[s] = mdp.is_terminal(s) ? 1 : 0;
      if (!terminal[s]) available[s] = mdp.available_actions(s);
    }
    finish_states(terminal, std::move(available), "model '" + mdp.name() + "'");
  }

  int num_states() const { return num_states_; }
  int num_actions() const { return num_actions_; }
  int num_components() const { return num_components_; }
  const Scalar& gamma() const { return gamma_; }
  bool is_terminal(int s) const { return terminal_[s] != 0; }
  bool has_terminal_states() const { return has_terminal_; }
  Index pair(int s, int a) const { return static_cast<Index>(s) * num_actions_ + a; }
  /// Available actions at s, increasing (empty at terminal states).
  const std::vector<int>& actions(int s) const { return *actions_[s]; }
  /// Every non-terminal state, increasing.
  const std::vector<int>& default_start_states() const { return default_start_; }

  /// Draws the entry of pair p (one word of g); see the file comment.
  template <class G>
  Index sample(Index p, G& g) const {
    const std::uint64_t k = g() >> 11;
    Index e = row_offset_[p];
    while (k >= entry_[e].threshold) ++e;
    return e;
  }
  /// A start state from `starts` (uniform; no draw if there is only one).
  template <class G>
  static int sample_start(const std::vector<int>& starts, G& g) {
    if (starts.size() == 1) return starts[0];
    return starts[static_cast<std::size_t>(uniform_below(g, starts.size()))];
  }

  int next_state(Index e) const { return entry_[e].next; }
  /// is_terminal(next_state(e)), stored with the entry.
  bool next_is_terminal(Index e) const { return entry_[e].next_terminal != 0; }
  /// r_0(e), ..., r_{K-1}(e), then the total r(e) = sum_j r_j(e) (summed j = 0..K-1).
  const Scalar* rewards(Index e) const { return &reward_[e * (num_components_ + 1)]; }
  const Scalar& total_reward(Index e) const {
    return reward_[e * (num_components_ + 1) + num_components_];
  }
  Index row_begin(Index p) const { return row_offset_[p]; }
  Index row_end(Index p) const { return row_offset_[p + 1]; }
  /// T_e = ceil(C_e 2^53) (2^53 for the last entry of positive probability).
  std::uint64_t threshold(Index e) const { return entry_[e].threshold; }

  /// ceil(x * 2^53) clamped to [0, 2^53], exactly.
  static std::uint64_t scaled_ceiling(const Scalar& x) {
    if constexpr (ScalarTraits<Scalar>::is_exact) {
      if (x >= 1) return kOne;
      if (x <= 0) return 0;
      mpz_class num = x.get_num();
      num <<= 53;
      mpz_class q;
      mpz_cdiv_q(q.get_mpz_t(), num.get_mpz_t(), x.get_den().get_mpz_t());
      return static_cast<std::uint64_t>(q.get_ui());
    } else {
      if (!(x < 1)) return kOne;
      if (!(x > 0)) return 0;
      return static_cast<std::uint64_t>(std::ceil(x * 0x1p53));
    }
  }

 private:
  void finish_states(const std::vector<char>& terminal, std::vector<std::vector<int>> available,
                     const std::string& what) {
    terminal_.assign(terminal.begin(), terminal.end());
    all_actions_.resize(num_actions_);
    std::iota(all_actions_.begin(), all_actions_.end(), 0);
    actions_.assign(num_states_, &no_actions_);
    for (int s = 0; s < num_states_; ++s) {
      if (!terminal_[s]) {
        if (available[s].empty())
          throw InputError("Simulator: " + what + ": non-terminal state " + std::to_string(s) +
                           " has no action");
        if (available[s] == all_actions_) {
          actions_[s] = &all_actions_;  // shared: one cache-resident list for most states
        } else {
          partial_actions_.push_back(std::make_unique<std::vector<int>>(std::move(available[s])));
          actions_[s] = partial_actions_.back().get();
        }
        default_start_.push_back(s);
      } else {
        has_terminal_ = true;
      }
    }
    if (default_start_.empty())
      throw InputError("Simulator: " + what + " has no non-terminal state");
  }

  int num_states_, num_actions_, num_components_;
  Scalar gamma_;
  /// Everything the sampler reads about an entry, in one 16-byte record.
  struct Entry {
    std::uint64_t threshold;
    std::int32_t next;
    std::int32_t next_terminal;
  };
  std::vector<Index> row_offset_;
  std::vector<Entry> entry_;
  std::vector<Scalar> reward_;
  std::vector<char> terminal_;
  std::vector<int> all_actions_, no_actions_;
  std::vector<std::unique_ptr<std::vector<int>>> partial_actions_;
  std::vector<const std::vector<int>*> actions_;
  std::vector<int> default_start_;
  bool has_terminal_ = false;
};

}  // namespace qdecomp::learn

#pragma once
/// \file
/// Models from lists of transitions whose numbers come from arrays (the Python module's path,
/// docs/python.md), read with the exactness rules of the model file (docs/model-format.md).
///
/// Numbers. Each number is an exact rational: a double is read as its shortest round-trip
/// decimal (shortest_decimal: 0.1 means 1/10, as if the user had written the file by hand),
/// text by parse_rational (e.g. "1/3", or str() of a Python Fraction). Never renormalised.
/// Rows. For each (s, a), after merging, the probabilities must sum to exactly 1. A row that
/// does not is refused with an InputError naming (s, a), the sum and the number of entries,
/// unless `snap` is set and |sum - 1| <= snap_tolerance: then its largest probability (the
/// first one, by increasing next state) is replaced by 1 minus the others, exactly, and the
/// report counts the row and the largest change. Duplicates (the same s, a, s') are merged:
/// probabilities summed and each reward replaced by the probability-weighted mean,
///   p = p_1 + p_2,   r_j = (p_1 r_{1,j} + p_2 r_{2,j}) / p,
/// so every expected reward sum_{s'} P(s'|s,a) r_j(s,a,s') is unchanged (the values depend on
/// nothing else). Entries with probability 0 are dropped (their rewards cannot matter).
/// Terminal states are absorbing with value 0 (decomposed_mdp.hpp): entries leaving them are
/// dropped and counted (array formats commonly give them a self-loop). A non-terminal state
/// with no entries for an action has that action unavailable; one with none at all is refused
/// by the builder.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"

namespace qdecomp {

/// The exact value of the shortest decimal that reads back as x (std::to_chars). InputError for
/// NaN and infinities, naming `what`.
Rational shortest_decimal(double x, const std::string& what = "number");

struct ArrayTransitions {
  int num_states = 0, num_actions = 0;
  std::vector<std::string> components;
  Rational gamma{1};
  /// One entry per transition: s[i], a[i], next[i], probability[i] and rewards
  /// reward[i K .. i K + K - 1].
  std::vector<int> s, a, next;
  std::vector<Rational> probability, reward;
  std::vector<char> terminal;  ///< empty, or one flag per state
  std::string name;
  std::vector<std::string> state_names, action_names;  ///< empty = defaults
};

struct ArrayModelOptions {
  bool snap = false;
  double snap_tolerance = 1e-9;  ///< largest |sum - 1| a snapped row may have
  void validate() const;
};

struct ArrayModelReport {
  std::int64_t entries = 0;           ///< given
  std::int64_t merged = 0;            ///< merged into an earlier entry with the same (s, a, s')
  std::int64_t zero_dropped = 0;      ///< probability 0
  std::int64_t terminal_dropped = 0;  ///< leaving a terminal state
  std::int64_t snapped_rows = 0;
  double max_snap = 0;  ///< largest |change| of a snapped probability
  /// One line, e.g. "1200 entries: 0 merged, 14 with probability 0 dropped, 4 leaving terminal
  /// states dropped, 0 rows snapped".
  std::string text() const;
};

/// Validates and builds (InputError naming what and where on any problem).
DecomposedMdp<Rational> build_array_model(const ArrayTransitions& in,
                                          const ArrayModelOptions& options = {},
                                          ArrayModelReport* report = nullptr);

/// The same transitions with the numbers as doubles (the Python module's float64 arrays).
struct DoubleTransitions {
  int num_states = 0, num_actions = 0;
  std::vector<std::string> components;
  Rational gamma{1};
  std::vector<int> s, a, next;
  std::vector<double> probability, reward;
  std::vector<char> terminal;
  std::string name;
  std::vector<std::string> state_names, action_names;
};

/// build_array_model of the doubles' shortest decimals, converted to double, built without
/// rationals: bitwise `build_array_model(decimals).convert<double>()` (tested), when nothing
/// needs them: no duplicate to merge, every row's decimals sum to exactly 1 in fixed point at
/// scale 10^-19 (decimal.hpp; so no snapping either), every number finite and normal or 0. On
/// anything else nullopt, and the caller takes the exact path (which decides and names any
/// problem). The exact model of the result is then its numbers' shortest decimals, e.g.
/// `read_model(write_model(result))`.
std::optional<DecomposedMdp<double>> build_array_model_fast(const DoubleTransitions& in,
                                                            ArrayModelReport* report = nullptr);

}  // namespace qdecomp

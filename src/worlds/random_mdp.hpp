#pragma once
/// \file
/// Random decomposed MDPs with exact rational numbers, deterministic in a seed.
///
/// Model (all randomness from derive_stream(seed, 0, Purpose::kModel), in this fixed order):
///   states 0..S-1; the last `terminal_states` of them are terminal (no transitions, value 0).
///   For each non-terminal s = 0..S-1, for each action a = 0..A-1:
///     1. a set of `successors` distinct next states, uniform over all k-subsets of {0..S-1}
///        (self loops and moves into terminal states allowed), by Floyd's algorithm: for
///        j = S-k .. S-1, t = uniform_below(j+1); take t, or j if t was already taken;
///     2. the set sorted increasingly; for each next state in that order an integer weight
///        w_i = 1 + uniform_below(weight_max); P(next_i | s, a) = w_i / (w_1 + ... + w_k);
///     3. for each next state in that order, for each component j = 0..K-1, an integer
///        n = uniform_int(-reward_max, reward_max); r_j(s, a, next_i) = n / reward_denominator.
///   Components are named "r0".."r{K-1}", actions "a0".."a{A-1}"; the model is named
///   "random(S=..,A=..,k=..,K=..,seed=..)".
/// Only integer samplers are used, so the model is bitwise the same on every platform.
#include <cstdint>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/rational.hpp"

namespace qdecomp {

struct RandomMdpOptions {
  int states = 10;          ///< S >= 1
  int actions = 2;          ///< A >= 1
  int successors = 2;       ///< k, 1 <= k <= S: distinct next states per (s, a)
  int components = 2;       ///< K >= 1 reward components
  std::uint64_t seed = 1;   ///< root seed (stream: run 0, Purpose::kModel)
  Rational gamma{9, 10};    ///< discount, in (0, 1]
  int terminal_states = 0;  ///< the last this many states are terminal; 0 <= . < S
  int weight_max =
      1000;  ///< integer weights in [1, weight_max]; weight_max >= 1, * successors <= 2^53
  int reward_max = 100;          ///< reward numerators in [-reward_max, reward_max]; 0 <= . <= 10^6
  int reward_denominator = 100;  ///< >= 1
  /// n > 0: the last action is unavailable at the non-terminal states n - 1, 2n - 1, ...
  /// (actions >= 2). Its row is drawn all the same and dropped, so the other rows are those of
  /// the model without it. 0: every action available everywhere.
  int unavailable_every = 0;

  /// Throws InputError naming the first bad field, e.g. "RandomMdpOptions.successors: ...".
  void validate() const;
};

/// The model described in the file comment, with exact probabilities summing exactly to 1.
/// Calls opts.validate().
DecomposedMdp<Rational> random_mdp(const RandomMdpOptions& opts);

/// The same model generated directly in double (same draws): each probability is the double
/// nearest w_i / W, each reward the double nearest n / reward_denominator, gamma the double
/// nearest opts.gamma, i.e. equal entry by entry to random_mdp(opts).convert<double>(), with
/// the same representation_error(): 2^-53 when any of those numbers was rounded, 0 when all
/// are exact, so that certificates computed on it cover the exact model random_mdp(opts).
/// For large sizes, where the rational path is slow.
DecomposedMdp<double> random_mdp_double(const RandomMdpOptions& opts);

}  // namespace qdecomp

#pragma once
/// \file
/// The dollars-and-euros world of the paper (Figure 1, Sections 1, 3.1.2, 3.2.2) as an exact
/// DecomposedMdp. Closed forms for its values are in analytic/dollars_euros.hpp; the world and
/// its modelling choices are described in docs/worlds/dollars-euros.md.
///
/// States (indices): 0 = s0, 1 = S_L, 2 = S_U, 3 = S_R (1..3 terminal, absorbing, value 0).
/// Actions: 0 = Left, 1 = Up, 2 = Right, 3 = NoOp. Components: 0 = dollars, 1 = euros.
/// From s0 a movement action reaches its terminal with probability 1 - epsilon, paying its
/// reward vector on that transition, and stays in s0 with probability epsilon, paying 0.
/// NoOp stays in s0 with probability 1 and pays 0. Entries of probability 0 (epsilon = 0 or
/// epsilon = 1) are omitted, so at epsilon = 1 every movement is a pure self-loop.
#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/rational.hpp"

namespace qdecomp {

struct DollarsEurosOptions {
  /// Failure probability of a movement action. The paper gives no value; 1/10 is our
  /// default (inside the paper's range [0, 1]; with gamma = 9/10 it lies in the selfish-NoOp
  /// region gamma > 3/(5 - 2 eps) = 5/8, so the default shows the paper's effect).
  Rational epsilon{1, 10};
  /// Discount factor, in (0, 1) as in the paper's Figure 1. The paper gives no value; 9/10.
  Rational gamma{9, 10};
  Rational left_dollars{1};   ///< dollars paid on reaching S_L (paper: 1)
  Rational up_dollars{3, 5};  ///< dollars paid on reaching S_U (paper: 0.6)
  Rational up_euros{3, 5};    ///< euros paid on reaching S_U (paper: 0.6)
  Rational right_euros{1};    ///< euros paid on reaching S_R (paper: 1)

  /// Throws InputError naming the field: epsilon in [0, 1], gamma in (0, 1), rewards >= 0.
  /// (Rationals are always finite.)
  void validate() const;
};

inline constexpr int kDollarsEurosS0 = 0, kDollarsEurosSL = 1, kDollarsEurosSU = 2,
                     kDollarsEurosSR = 3;
inline constexpr int kDollarsEurosLeft = 0, kDollarsEurosUp = 1, kDollarsEurosRight = 2,
                     kDollarsEurosNoOp = 3;

/// The exact model. Validates the options first.
DecomposedMdp<Rational> dollars_euros_mdp(const DollarsEurosOptions& options = {});

}  // namespace qdecomp

#pragma once
/// \file
/// The arbitrator of Q-decomposition (paper Section 1): given each subagent's action values at
/// the current state, choose an action maximising the *sum*,
///     a = argmax_a sum_j Q_j(s, a),
/// over the available actions, with the tie rule "lowest-index" (the smallest action index
/// among the maximisers). Exact for rationals; for doubles the sums are formed in a fixed
/// order (j = 0..K-1), so the choice is reproducible.
#include <vector>

namespace qdecomp {

/// `q[j][a]` = Q_j(s, a) for the available actions listed in `actions` (increasing).
/// Returns the chosen action, or -1 if `actions` is empty.
template <class Scalar, class Rows>
int arbitrate(const Rows& q, const std::vector<int>& actions) {
  int best = -1;
  Scalar best_sum{};
  for (int a : actions) {
    Scalar sum(0);
    for (const auto& row : q) sum += row[a];
    if (best < 0 || sum > best_sum) {
      best = a;
      best_sum = sum;
    }
  }
  return best;
}

}  // namespace qdecomp

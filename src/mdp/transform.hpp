#pragma once
/// \file
/// Model transformations used by the solvers.
#include <vector>

#include "mdp/decomposed_mdp.hpp"

namespace qdecomp {

/// The same model with `states` made terminal: their transitions are dropped (value 0), all
/// else (names, gamma, representation error) is kept.
template <class Scalar>
DecomposedMdp<Scalar> with_terminal_states(const DecomposedMdp<Scalar>& m,
                                           const std::vector<int>& states) {
  std::vector<char> make(m.num_states(), 0);
  for (int s : states) make.at(s) = 1;
  DecomposedMdpBuilder<Scalar> b(m.num_states(), m.num_actions(), m.component_names());
  b.set_gamma(m.gamma())
      .set_name(m.name())
      .set_action_names(m.action_names())
      .set_state_names(m.state_names());
  b.set_representation_error(m.representation_error());
  b.reserve(static_cast<std::size_t>(m.num_entries()));
  std::vector<Scalar> r(m.num_components());
  for (int s = 0; s < m.num_states(); ++s) {
    if (m.is_terminal(s) || make[s]) {
      b.set_terminal(s);
      continue;
    }
    for (int a = 0; a < m.num_actions(); ++a) {
      const auto p = m.pair(s, a);
      if (m.row_begin(p) == m.row_end(p)) {
        b.set_unavailable(s, a);
        continue;
      }
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
        for (int j = 0; j < m.num_components(); ++j) r[j] = m.reward(e, j);
        b.add_transition(s, a, m.next_state(e), m.probability(e), std::span<const Scalar>(r));
      }
    }
  }
  return b.build();
}

}  // namespace qdecomp

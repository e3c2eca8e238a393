#pragma once
/// \file
/// Model transformations used by the solvers.
#include <algorithm>
#include <string>
#include <utility>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/graph.hpp"

namespace qdecomp {

namespace detail {

/// The model rebuilt with discount `gamma`, the states s with make_terminal[s] != 0 (besides
/// its own) made terminal; all else (names, representation error) is kept.
template <class Scalar>
DecomposedMdp<Scalar> rebuilt(const DecomposedMdp<Scalar>& m, const Scalar& gamma,
                              const std::vector<char>& make_terminal) {
  DecomposedMdpBuilder<Scalar> b(m.num_states(), m.num_actions(), m.component_names());
  b.set_gamma(gamma)
      .set_name(m.name())
      .set_action_names(m.action_names())
      .set_state_names(m.state_names());
  b.set_representation_error(m.representation_error());
  b.reserve(static_cast<std::size_t>(m.num_entries()));
  std::vector<Scalar> r(m.num_components());
  for (int s = 0; s < m.num_states(); ++s) {
    if (m.is_terminal(s) || (!make_terminal.empty() && make_terminal[s])) {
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

}  // namespace detail

/// The same model with `states` made terminal: their transitions are dropped (value 0), all
/// else (names, gamma, representation error) is kept.
template <class Scalar>
DecomposedMdp<Scalar> with_terminal_states(const DecomposedMdp<Scalar>& m,
                                           const std::vector<int>& states) {
  std::vector<char> make(m.num_states(), 0);
  for (int s : states) make.at(s) = 1;
  return detail::rebuilt(m, m.gamma(), make);
}

/// The same model with discount `gamma` (e.g. `convert --gamma` over a file's own).
template <class Scalar>
DecomposedMdp<Scalar> with_gamma(const DecomposedMdp<Scalar>& m, const Scalar& gamma) {
  return detail::rebuilt(m, gamma, {});
}

/// gamma = 1: the model with each zero-reward end component C (graph.hpp) collapsed, the
/// standard reduction that restores the stochastic-shortest-path assumption when improper
/// policies can earn 0 forever (de Alfaro 1999; Haddad & Monmege 2018, "interval iteration").
/// Inside C any state reaches any other at zero reward with probability 1, so all of C has one
/// optimal value, that of the best *exit* (an action of a state of C that is not internal: it
/// earns a non-zero reward or may leave C) or 0 by staying forever. The quotient has the same
/// states plus one terminal state `stop_state` ("stopped forever"), and:
///   - at the representative of C (its first state), action k < exits[c].size() is the exit
///     exits[c][k] = (s, a), its row copied; action exits[c].size() is "stop": to stop_state
///     with probability 1 and reward 0;
///   - at the other states of C, one action (index 0): to the representative, reward 0;
///   - every other state keeps its rows.
/// No zero-reward end component is left (one would lift to a larger one of the model), so the
/// SSP check can succeed on the quotient. Values: V(s) = V_quotient(representative of C) on C,
/// V_quotient(s) elsewhere; a quotient policy lifts by walking inside C to the exit's state
/// (lift_walk). Exits are ordered by (state, action), stop last, so the lowest-index tie rule
/// of the quotient prefers exits (proper) to stopping.
template <class Scalar>
struct EndComponentQuotient {
  DecomposedMdp<Scalar> model;
  std::vector<EndComponent> components;
  std::vector<int> component_of;                        ///< per model state: index or -1
  std::vector<std::vector<std::pair<int, int>>> exits;  ///< per component, (state, action)
  int stop_state = -1;
  int representative(int c) const { return components[c].states.front(); }
};

template <class Scalar>
EndComponentQuotient<Scalar> collapse_end_components(const DecomposedMdp<Scalar>& m,
                                                     std::vector<EndComponent> components) {
  EndComponentQuotient<Scalar> q;
  const int S = m.num_states(), A = m.num_actions(), K = m.num_components();
  q.components = std::move(components);
  q.component_of.assign(S, -1);
  int width = A;
  for (std::size_t c = 0; c < q.components.size(); ++c) {
    const EndComponent& ec = q.components[c];
    for (int s : ec.states) q.component_of[s] = static_cast<int>(c);
    std::vector<std::pair<int, int>> ex;
    for (std::size_t i = 0; i < ec.states.size(); ++i)
      for (int a = 0; a < A; ++a)
        if (m.is_available(ec.states[i], a) &&
            !std::binary_search(ec.actions[i].begin(), ec.actions[i].end(), a))
          ex.emplace_back(ec.states[i], a);
    width = std::max(width, static_cast<int>(ex.size()) + 1);
    q.exits.push_back(std::move(ex));
  }
  q.stop_state = S;
  std::vector<std::string> actions = m.action_names();
  for (int k = A; k < width; ++k) actions.push_back("exit" + std::to_string(k));
  DecomposedMdpBuilder<Scalar> b(S + 1, width, m.component_names());
  b.set_gamma(m.gamma()).set_name(m.name()).set_action_names(actions);
  if (!m.state_names().empty()) {
    std::vector<std::string> names = m.state_names();
    std::string stop = "stopped";
    while (std::find(names.begin(), names.end(), stop) != names.end()) stop += "_";
    names.push_back(stop);
    b.set_state_names(names);
  }
  b.set_representation_error(m.representation_error());
  b.reserve(static_cast<std::size_t>(m.num_entries()) + S);
  b.set_terminal(S);
  std::vector<Scalar> r(K), zero(K, Scalar(0));
  const auto copy_row = [&](int s, int a, int to_s, int to_a) {
    const auto p = m.pair(s, a);
    for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
      for (int j = 0; j < K; ++j) r[j] = m.reward(e, j);
      b.add_transition(to_s, to_a, m.next_state(e), m.probability(e), std::span<const Scalar>(r));
    }
  };
  for (int s = 0; s < S; ++s) {
    if (m.is_terminal(s)) {
      b.set_terminal(s);
      continue;
    }
    const int c = q.component_of[s];
    int used = 0;
    if (c < 0) {
      for (int a = 0; a < A; ++a)
        if (m.is_available(s, a)) copy_row(s, a, s, a);
      for (int a = 0; a < width; ++a)
        if (a >= A || !m.is_available(s, a)) b.set_unavailable(s, a);
      continue;
    }
    if (s == q.representative(c)) {
      for (const auto& [xs, xa] : q.exits[c]) copy_row(xs, xa, s, used++);
      b.add_transition(s, used++, S, Scalar(1), std::span<const Scalar>(zero));
    } else {
      b.add_transition(s, used++, q.representative(c), Scalar(1), std::span<const Scalar>(zero));
    }
    for (int a = used; a < width; ++a) b.set_unavailable(s, a);
  }
  q.model = b.build();
  return q;
}

/// Inside end component c, the lowest-index internal action at each of its states that moves
/// one step closer (in the layers of a backward breadth-first search over internal actions) to
/// `target`, a state of c; -1 at target. Every outcome stays in c and one gets closer, so the
/// walk reaches target with probability 1.
inline std::vector<int> lift_walk(const auto& m, const EndComponent& ec, int target) {
  const std::size_t n = ec.states.size();
  const auto slot = [&](int s) {
    return static_cast<std::size_t>(std::lower_bound(ec.states.begin(), ec.states.end(), s) -
                                    ec.states.begin());
  };
  std::vector<int> layer(n, -1), action(n, -1);
  layer[slot(target)] = 0;
  for (int depth = 1, found = 1; found; ++depth) {
    found = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (layer[i] >= 0) continue;
      for (int a : ec.actions[i]) {
        const auto p = m.pair(ec.states[i], a);
        bool closer = false;
        for (auto e = m.row_begin(p); e < m.row_end(p) && !closer; ++e) {
          const int l = layer[slot(m.next_state(e))];
          closer = l >= 0 && l == depth - 1;
        }
        if (closer) {
          action[i] = a;
          found = 1;
          break;
        }
      }
    }
    for (std::size_t i = 0; i < n; ++i)
      if (action[i] >= 0 && layer[i] < 0) layer[i] = depth;
  }
  return action;
}

}  // namespace qdecomp

#include "qdecomp/mdp/graph.hpp"

#include <algorithm>
#include <cstdint>
#include <deque>

namespace qdecomp {
namespace {

// Reverse adjacency of a successor relation given as CSR (offset, target).
struct Csr {
  std::vector<std::int64_t> offset;
  std::vector<int> target;
};

Csr reverse(int n, const Csr& fwd) {
  Csr rev;
  rev.offset.assign(n + 1, 0);
  for (int s = 0; s < n; ++s)
    for (auto i = fwd.offset[s]; i < fwd.offset[s + 1]; ++i) rev.offset[fwd.target[i] + 1]++;
  for (int s = 0; s < n; ++s) rev.offset[s + 1] += rev.offset[s];
  rev.target.resize(fwd.target.size());
  std::vector<std::int64_t> fill(rev.offset.begin(), rev.offset.end() - 1);
  for (int s = 0; s < n; ++s)
    for (auto i = fwd.offset[s]; i < fwd.offset[s + 1]; ++i) rev.target[fill[fwd.target[i]]++] = s;
  return rev;
}

// Marks every state that can reach a seed (backward search on `rev`).
std::vector<char> backward_closure(int n, const Csr& rev, std::vector<char> mark) {
  std::deque<int> queue;
  for (int s = 0; s < n; ++s)
    if (mark[s]) queue.push_back(s);
  while (!queue.empty()) {
    int t = queue.front();
    queue.pop_front();
    for (auto i = rev.offset[t]; i < rev.offset[t + 1]; ++i) {
      int s = rev.target[i];
      if (!mark[s]) {
        mark[s] = 1;
        queue.push_back(s);
      }
    }
  }
  return mark;
}

/// The successor graph (CSR) of the pairs that pairs_of(s, add) passes to add(p) for each
/// state s (every next state of each such pair, duplicates kept).
template <class Scalar, class PairsOf>
Csr successor_graph(const DecomposedMdp<Scalar>& mdp, PairsOf pairs_of) {
  const int n = mdp.num_states();
  Csr fwd;
  fwd.offset.assign(n + 1, 0);
  for (int s = 0; s < n; ++s) {
    pairs_of(s, [&](std::int64_t p) {
      for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e)
        fwd.target.push_back(mdp.next_state(e));
    });
    fwd.offset[s + 1] = static_cast<std::int64_t>(fwd.target.size());
  }
  return fwd;
}

}  // namespace

template <class Scalar>
std::vector<int> improper_states(const DecomposedMdp<Scalar>& mdp, const Policy<Scalar>& policy) {
  const int n = mdp.num_states();
  const Csr fwd = successor_graph(mdp, [&](int s, auto add) {
    for (auto k = policy.offset[s]; k < policy.offset[s + 1]; ++k)
      add(mdp.pair(s, policy.action[k]));
  });
  Csr rev = reverse(n, fwd);
  std::vector<char> terminal(n, 0);
  for (int s = 0; s < n; ++s) terminal[s] = mdp.is_terminal(s);
  std::vector<char> can_terminate = backward_closure(n, rev, terminal);
  std::vector<char> stuck(n, 0);
  for (int s = 0; s < n; ++s) stuck[s] = !can_terminate[s];
  std::vector<char> improper = backward_closure(n, rev, stuck);
  std::vector<int> out;
  for (int s = 0; s < n; ++s)
    if (improper[s]) out.push_back(s);
  return out;
}

template <class Scalar>
std::vector<int> states_with_improper_policy(const DecomposedMdp<Scalar>& mdp) {
  const int n = mdp.num_states(), A = mdp.num_actions();
  std::vector<char> in(n, 0);
  for (int s = 0; s < n; ++s) in[s] = !mdp.is_terminal(s);
  bool changed = true;
  while (changed) {
    changed = false;
    for (int s = 0; s < n; ++s) {
      if (!in[s]) continue;
      bool keep = false;
      for (int a = 0; a < A && !keep; ++a) {
        const auto p = mdp.pair(s, a);
        if (mdp.row_begin(p) == mdp.row_end(p)) continue;
        bool inside = true;
        for (auto e = mdp.row_begin(p); e < mdp.row_end(p) && inside; ++e)
          inside = in[mdp.next_state(e)];
        keep = inside;
      }
      if (!keep) {
        in[s] = 0;
        changed = true;
      }
    }
  }
  // States that can be steered into C with positive probability also have an improper policy.
  Csr fwd;
  fwd.offset.assign(n + 1, 0);
  for (int s = 0; s < n; ++s) {
    if (!mdp.is_terminal(s))
      for (int a = 0; a < A; ++a) {
        const auto p = mdp.pair(s, a);
        for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e)
          fwd.target.push_back(mdp.next_state(e));
      }
    fwd.offset[s + 1] = static_cast<std::int64_t>(fwd.target.size());
  }
  std::vector<char> reach = backward_closure(n, reverse(n, fwd), in);
  std::vector<int> out;
  for (int s = 0; s < n; ++s)
    if (reach[s]) out.push_back(s);
  return out;
}

template <class Scalar>
std::vector<int> proper_policy(const DecomposedMdp<Scalar>& mdp, std::vector<int>* no_proper,
                               const std::vector<std::vector<int>>* allowed) {
  const int n = mdp.num_states();
  std::vector<std::vector<int>> all;
  if (!allowed) {
    all.resize(n);
    for (int s = 0; s < n; ++s)
      if (!mdp.is_terminal(s)) all[s] = mdp.available_actions(s);
    allowed = &all;
  }
  // W: candidate winning set; shrink until the states that can reach a terminal using only
  // actions whose support stays inside W are exactly W (almost-sure reachability).
  std::vector<char> win(n, 1);
  std::vector<int> choice(n, -1), layer(n, -1);
  for (;;) {
    std::vector<int> frontier;
    std::fill(layer.begin(), layer.end(), -1);
    for (int s = 0; s < n; ++s)
      if (mdp.is_terminal(s)) {
        layer[s] = 0;
        frontier.push_back(s);
      }
    // Layered search: s joins layer k+1 if some action stays in W and reaches layer <= k.
    int k = 0;
    std::vector<char> reached(n, 0);
    for (int s = 0; s < n; ++s) reached[s] = mdp.is_terminal(s);
    bool grew = true;
    while (grew) {
      grew = false;
      ++k;
      for (int s = 0; s < n; ++s) {
        if (reached[s] || !win[s]) continue;
        for (const int a : (*allowed)[s]) {
          const auto p = mdp.pair(s, a);
          if (mdp.row_begin(p) == mdp.row_end(p)) continue;
          bool inside = true, closer = false;
          for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
            const int t = mdp.next_state(e);
            inside = inside && win[t];
            closer = closer || (reached[t] && layer[t] < k);
          }
          if (inside && closer) {
            layer[s] = k;
            choice[s] = a;
            grew = true;
            break;
          }
        }
      }
      for (int s = 0; s < n; ++s)
        if (layer[s] == k) reached[s] = 1;
    }
    bool shrunk = false;
    for (int s = 0; s < n; ++s)
      if (win[s] && !reached[s]) {
        win[s] = 0;
        shrunk = true;
      }
    if (!shrunk) break;
  }
  if (no_proper) no_proper->clear();
  for (int s = 0; s < n; ++s) {
    if (mdp.is_terminal(s)) continue;
    if (!win[s]) {
      if (no_proper) no_proper->push_back(s);
      choice[s] = (*allowed)[s].empty() ? -1 : (*allowed)[s].front();
    }
  }
  return choice;
}

template <class Scalar>
std::vector<int> zero_reward_closed_states(const DecomposedMdp<Scalar>& mdp,
                                           const std::vector<Scalar>& w) {
  const int n = mdp.num_states(), A = mdp.num_actions(), K = mdp.num_components();
  // actions whose every outcome earns exactly 0
  std::vector<char> zero(mdp.num_pairs(), 0);
  for (std::int64_t p = 0; p < mdp.num_pairs(); ++p) {
    if (mdp.row_begin(p) == mdp.row_end(p)) continue;
    bool z = true;
    for (auto e = mdp.row_begin(p); e < mdp.row_end(p) && z; ++e) {
      Scalar r(0);
      for (int j = 0; j < K; ++j) r += w[j] * mdp.reward(e, j);
      z = r == 0;
    }
    zero[p] = z;
  }
  std::vector<char> in(n, 0);
  for (int s = 0; s < n; ++s) in[s] = !mdp.is_terminal(s);
  auto ok = [&](int t) { return mdp.is_terminal(t) || in[t]; };
  bool changed = true;
  while (changed) {
    changed = false;
    for (int s = 0; s < n; ++s) {
      if (!in[s]) continue;
      bool keep = false;
      for (int a = 0; a < A && !keep; ++a) {
        const auto p = mdp.pair(s, a);
        if (!zero[p]) continue;
        bool inside = true;
        for (auto e = mdp.row_begin(p); e < mdp.row_end(p) && inside; ++e)
          inside = ok(mdp.next_state(e));
        keep = inside;
      }
      if (!keep) {
        in[s] = 0;
        changed = true;
      }
    }
  }
  std::vector<int> out;
  for (int s = 0; s < n; ++s)
    if (in[s]) out.push_back(s);
  return out;
}

namespace {

/// Strongly connected components (iterative Tarjan) of the graph s -> successors of the
/// allowed actions; comp[s] = component index, -1 for states not in `active`.
template <class Scalar>
std::vector<int> strongly_connected(const DecomposedMdp<Scalar>& mdp,
                                    const std::vector<std::vector<int>>& acts) {
  const int n = mdp.num_states();
  std::vector<int> index(n, -1), low(n, 0), comp(n, -1), stack;
  std::vector<char> on_stack(n, 0);
  int counter = 0, ncomp = 0;
  struct Frame {
    int s;
    std::size_t action;
    std::int64_t entry;
  };
  std::vector<Frame> call;
  for (int root = 0; root < n; ++root) {
    if (index[root] >= 0 || acts[root].empty()) continue;
    call.push_back({root, 0, -1});
    index[root] = low[root] = counter++;
    stack.push_back(root);
    on_stack[root] = 1;
    while (!call.empty()) {
      Frame& f = call.back();
      const int s = f.s;
      bool descended = false;
      while (f.action < acts[s].size()) {
        const auto p = mdp.pair(s, acts[s][f.action]);
        if (f.entry < 0) f.entry = mdp.row_begin(p);
        if (f.entry >= mdp.row_end(p)) {
          ++f.action;
          f.entry = -1;
          continue;
        }
        const int t = mdp.next_state(f.entry++);
        if (index[t] < 0) {
          if (acts[t].empty()) continue;  // no outgoing allowed edges: a component of its own
          index[t] = low[t] = counter++;
          stack.push_back(t);
          on_stack[t] = 1;
          call.push_back({t, 0, -1});
          descended = true;
          break;
        }
        if (on_stack[t]) low[s] = std::min(low[s], index[t]);
      }
      if (descended) continue;
      if (low[s] == index[s]) {
        int t;
        do {
          t = stack.back();
          stack.pop_back();
          on_stack[t] = 0;
          comp[t] = ncomp;
        } while (t != s);
        ++ncomp;
      }
      call.pop_back();
      if (!call.empty()) {
        const int parent = call.back().s;
        low[parent] = std::min(low[parent], low[s]);
      }
    }
  }
  return comp;
}

}  // namespace

template <class Scalar>
std::vector<std::vector<int>> topological_components(const DecomposedMdp<Scalar>& mdp) {
  const int n = mdp.num_states();
  std::vector<std::vector<int>> acts(n);
  for (int s = 0; s < n; ++s) {
    if (mdp.is_terminal(s)) continue;
    for (int a = 0; a < mdp.num_actions(); ++a)
      if (mdp.is_available(s, a)) acts[s].push_back(a);
  }
  // Tarjan completes a component after every component reachable from it: its numbering is
  // already a reverse topological order. Terminal successors have no actions (comp -1).
  const std::vector<int> comp = strongly_connected(mdp, acts);
  int count = 0;
  for (const int c : comp) count = std::max(count, c + 1);
  std::vector<std::vector<int>> out(static_cast<std::size_t>(count));
  for (int s = 0; s < n; ++s)
    if (comp[s] >= 0) out[static_cast<std::size_t>(comp[s])].push_back(s);
  return out;
}

template <class Scalar, class Allowed>
std::vector<EndComponent> maximal_end_components(const DecomposedMdp<Scalar>& mdp,
                                                 Allowed allowed) {
  const int n = mdp.num_states();
  std::vector<std::vector<int>> acts(n);
  for (int s = 0; s < n; ++s) {
    if (mdp.is_terminal(s)) continue;
    for (int a = 0; a < mdp.num_actions(); ++a) {
      if (!mdp.is_available(s, a) || !allowed(s, a)) continue;
      const auto p = mdp.pair(s, a);
      bool inside = true;
      for (auto e = mdp.row_begin(p); e < mdp.row_end(p) && inside; ++e)
        inside = !mdp.is_terminal(mdp.next_state(e));
      if (inside) acts[s].push_back(a);
    }
  }
  std::vector<int> comp;
  for (bool changed = true; changed;) {
    changed = false;
    comp = strongly_connected(mdp, acts);
    for (int s = 0; s < n; ++s) {
      auto& as = acts[s];
      const auto keep_end = std::remove_if(as.begin(), as.end(), [&](int a) {
        const auto p = mdp.pair(s, a);
        for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
          const int t = mdp.next_state(e);
          if (acts[t].empty() || comp[t] != comp[s]) return true;
        }
        return false;
      });
      if (keep_end != as.end()) {
        as.erase(keep_end, as.end());
        changed = true;
      }
    }
  }
  std::vector<int> slot(n, -1);
  std::vector<EndComponent> out;
  for (int s = 0; s < n; ++s) {
    if (acts[s].empty()) continue;
    int& k = slot[comp[s]];
    if (k < 0) {
      k = static_cast<int>(out.size());
      out.emplace_back();
    }
    out[k].states.push_back(s);
    out[k].actions.push_back(acts[s]);
  }
  return out;
}

template <class Scalar>
bool zero_reward_pair(const DecomposedMdp<Scalar>& mdp, std::int64_t p,
                      const std::vector<Scalar>& w) {
  for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e)
    for (int j = 0; j < mdp.num_components(); ++j)
      if (!(w[j] == 0) && !(mdp.reward(e, j) == 0)) return false;
  return true;
}

template <class Scalar>
std::vector<EndComponent> zero_reward_end_components(const DecomposedMdp<Scalar>& mdp,
                                                     const std::vector<Scalar>& w) {
  return maximal_end_components(
      mdp, [&](int s, int a) { return zero_reward_pair(mdp, mdp.pair(s, a), w); });
}

template <class Scalar>
std::vector<int> positive_cycle_states(const DecomposedMdp<Scalar>& mdp,
                                       const std::vector<Scalar>& w) {
  const int n = mdp.num_states(), K = mdp.num_components();
  const auto reward = [&](std::int64_t e) {
    Scalar r(0);
    for (int j = 0; j < K; ++j) r += w[j] * mdp.reward(e, j);
    return r;
  };
  const auto ecs = maximal_end_components(mdp, [&](int s, int a) {
    const auto p = mdp.pair(s, a);
    for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e)
      if (reward(e) < 0) return false;
    return true;
  });
  std::vector<char> mark(n, 0);
  for (const auto& c : ecs) {
    bool positive = false;
    for (std::size_t i = 0; i < c.states.size() && !positive; ++i)
      for (int a : c.actions[i]) {
        const auto p = mdp.pair(c.states[i], a);
        for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e)
          if (reward(e) > 0) positive = true;
      }
    if (positive)
      for (int s : c.states) mark[s] = 1;
  }
  // every state that can reach a marked one under some action
  const Csr fwd = successor_graph(mdp, [&](int s, auto add) {
    if (!mdp.is_terminal(s))
      for (int a = 0; a < mdp.num_actions(); ++a) add(mdp.pair(s, a));
  });
  mark = backward_closure(n, reverse(n, fwd), std::move(mark));
  std::vector<int> out;
  for (int s = 0; s < n; ++s)
    if (mark[s]) out.push_back(s);
  return out;
}

template <class Scalar>
std::vector<EndComponent> maximal_end_components(const DecomposedMdp<Scalar>& mdp) {
  return maximal_end_components(mdp, [](int, int) { return true; });
}

template std::vector<std::vector<int>> topological_components(const DecomposedMdp<double>&);
template std::vector<std::vector<int>> topological_components(const DecomposedMdp<Rational>&);
template std::vector<EndComponent> maximal_end_components(const DecomposedMdp<double>&);
template std::vector<EndComponent> maximal_end_components(const DecomposedMdp<Rational>&);
template std::vector<EndComponent> zero_reward_end_components(const DecomposedMdp<double>&,
                                                              const std::vector<double>&);
template std::vector<EndComponent> zero_reward_end_components(const DecomposedMdp<Rational>&,
                                                              const std::vector<Rational>&);
template bool zero_reward_pair(const DecomposedMdp<double>&, std::int64_t,
                               const std::vector<double>&);
template bool zero_reward_pair(const DecomposedMdp<Rational>&, std::int64_t,
                               const std::vector<Rational>&);
template std::vector<int> positive_cycle_states(const DecomposedMdp<double>&,
                                                const std::vector<double>&);
template std::vector<int> positive_cycle_states(const DecomposedMdp<Rational>&,
                                                const std::vector<Rational>&);

template std::vector<int> zero_reward_closed_states(const DecomposedMdp<double>&,
                                                    const std::vector<double>&);
template std::vector<int> zero_reward_closed_states(const DecomposedMdp<Rational>&,
                                                    const std::vector<Rational>&);
template std::vector<int> improper_states(const DecomposedMdp<double>&, const Policy<double>&);
template std::vector<int> improper_states(const DecomposedMdp<Rational>&, const Policy<Rational>&);
template std::vector<int> states_with_improper_policy(const DecomposedMdp<double>&);
template std::vector<int> states_with_improper_policy(const DecomposedMdp<Rational>&);
template std::vector<int> proper_policy(const DecomposedMdp<double>&, std::vector<int>*,
                                        const std::vector<std::vector<int>>*);
template std::vector<int> proper_policy(const DecomposedMdp<Rational>&, std::vector<int>*,
                                        const std::vector<std::vector<int>>*);

}  // namespace qdecomp

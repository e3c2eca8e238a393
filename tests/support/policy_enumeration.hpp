#pragma once
// An independent reference for gamma = 1: the optimum of the expected total reward over every
// deterministic stationary policy of a tiny model, improper ones included, each valued directly
// from its chain in exact rationals:
//  - a closed (recurrent) class whose internal rewards are all 0 is worth 0;
//  - a closed class with a non-zero reward has an average reward per step m (from its
//    stationary distribution): m < 0 gives -infinity, m > 0 gives +infinity, m = 0 leaves the
//    total reward undefined (its partial sums oscillate);
//  - a state reaching such a class with positive probability inherits +-infinity (undefined
//    if both signs, or an undefined class, are reachable); the other transient states are worth
//    the exact solution of the absorbing chain.
#include <optional>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"

namespace qdecomp::testing {

struct TotalValue {
  enum Kind { finite, plus_inf, minus_inf, undefined } kind = finite;
  Rational value = 0;  ///< when finite
};

namespace detail_enum {

/// Solves a (k x k+1) augmented system in place by Gauss-Jordan (nonsingular by construction).
inline std::vector<Rational> solve(std::vector<std::vector<Rational>> a) {
  const int k = static_cast<int>(a.size());
  for (int c = 0; c < k; ++c) {
    int piv = c;
    while (a[piv][c] == 0) ++piv;
    std::swap(a[piv], a[c]);
    for (int r = 0; r < k; ++r) {
      if (r == c || a[r][c] == 0) continue;
      const Rational f = a[r][c] / a[c][c];
      for (int j = c; j <= k; ++j) a[r][j] -= f * a[c][j];
    }
  }
  std::vector<Rational> x(k);
  for (int i = 0; i < k; ++i) x[i] = a[i][k] / a[i][i];
  return x;
}

}  // namespace detail_enum

/// Value of the deterministic policy `pol` for the reward sum_j w_j r_j, for every state.
inline std::vector<TotalValue> total_reward_value(const DecomposedMdp<Rational>& m,
                                                  const std::vector<int>& pol,
                                                  const std::vector<Rational>& w) {
  const int n = m.num_states();
  const auto reward = [&](std::int64_t e) {
    Rational r(0);
    for (int j = 0; j < m.num_components(); ++j) r += w[j] * m.reward(e, j);
    return r;
  };
  std::vector<std::vector<char>> reach(n, std::vector<char>(n, 0));
  for (int s = 0; s < n; ++s) {
    reach[s][s] = 1;
    if (m.is_terminal(s)) continue;
    const auto p = m.pair(s, pol[s]);
    for (auto e = m.row_begin(p); e < m.row_end(p); ++e) reach[s][m.next_state(e)] = 1;
  }
  for (int k = 0; k < n; ++k)
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        if (reach[i][k] && reach[k][j]) reach[i][j] = 1;
  // class kind per recurrent non-terminal state: 0 = all-zero rewards, else the sign of its mean
  std::vector<int> klass(n, 2);  // 2 = not recurrent (or terminal)
  std::vector<char> undefined_class(n, 0);
  for (int s = 0; s < n; ++s) {
    if (m.is_terminal(s)) continue;
    bool rec = true;
    for (int t = 0; t < n; ++t)
      if (reach[s][t] && !reach[t][s]) rec = false;
    if (!rec) continue;
    std::vector<int> cls;
    bool nonzero = false;
    for (int t = 0; t < n; ++t)
      if (reach[s][t]) {
        cls.push_back(t);
        const auto p = m.pair(t, pol[t]);
        for (auto e = m.row_begin(p); e < m.row_end(p); ++e) nonzero = nonzero || reward(e) != 0;
      }
    if (!nonzero) {
      klass[s] = 0;
      continue;
    }
    // stationary distribution mu of the class: mu (P - I) = 0 with sum mu = 1 (the last
    // balance equation replaced by the normalisation)
    const int k = static_cast<int>(cls.size());
    std::vector<int> idx(n, -1);
    for (int i = 0; i < k; ++i) idx[cls[i]] = i;
    std::vector<std::vector<Rational>> a(k, std::vector<Rational>(k + 1, Rational(0)));
    for (int i = 0; i < k; ++i) {  // column i of (P - I)^T: row i of the system
      const auto p = m.pair(cls[i], pol[cls[i]]);
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
        const int t = idx[m.next_state(e)];
        a[t][i] += m.probability(e);
      }
      a[i][i] -= 1;
    }
    for (int i = 0; i < k; ++i) a[k - 1][i] = 1;
    a[k - 1][k] = 1;
    const std::vector<Rational> mu = detail_enum::solve(a);
    Rational mean = 0;
    for (int i = 0; i < k; ++i) {
      const auto p = m.pair(cls[i], pol[cls[i]]);
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e)
        mean += mu[i] * m.probability(e) * reward(e);
    }
    klass[s] = mean > 0 ? 1 : mean < 0 ? -1 : 3;  // 3: mean 0, non-zero rewards
    undefined_class[s] = klass[s] == 3;
  }
  std::vector<TotalValue> v(n);
  std::vector<int> transient;
  for (int s = 0; s < n; ++s) {
    if (m.is_terminal(s) || klass[s] == 0) continue;  // value 0
    bool plus = false, minus = false, undef = false;
    for (int t = 0; t < n; ++t) {
      if (!reach[s][t]) continue;
      plus = plus || klass[t] == 1;
      minus = minus || klass[t] == -1;
      undef = undef || klass[t] == 3;
    }
    if (undef || (plus && minus))
      v[s].kind = TotalValue::undefined;
    else if (plus)
      v[s].kind = TotalValue::plus_inf;
    else if (minus)
      v[s].kind = TotalValue::minus_inf;
    else
      transient.push_back(s);
  }
  // (I - P) V = r on the transient states (absorbed into value-0 states with probability 1)
  const int k = static_cast<int>(transient.size());
  std::vector<int> index(n, -1);
  for (int i = 0; i < k; ++i) index[transient[i]] = i;
  std::vector<std::vector<Rational>> a(k, std::vector<Rational>(k + 1, Rational(0)));
  for (int i = 0; i < k; ++i) {
    a[i][i] = 1;
    const auto p = m.pair(transient[i], pol[transient[i]]);
    for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
      a[i][k] += m.probability(e) * reward(e);
      if (index[m.next_state(e)] >= 0) a[i][index[m.next_state(e)]] -= m.probability(e);
    }
  }
  const std::vector<Rational> x = detail_enum::solve(a);
  for (int i = 0; i < k; ++i) v[transient[i]].value = x[i];
  return v;
}

/// The optimum over every deterministic stationary policy (all actions must be available):
/// +infinity if some policy earns it; undefined if some policy's value is undefined and none
/// earns +infinity; else the largest finite value (-infinity if none is finite).
inline std::vector<TotalValue> optimum_over_policies(const DecomposedMdp<Rational>& m,
                                                     const std::vector<Rational>& w) {
  const int n = m.num_states(), A = m.num_actions();
  std::vector<TotalValue> best(n);
  std::vector<char> seen(n, 0), has_undef(n, 0), has_plus(n, 0), has_finite(n, 0);
  std::vector<int> pol(n, 0);
  for (;;) {
    const auto v = total_reward_value(m, pol, w);
    for (int s = 0; s < n; ++s) {
      if (v[s].kind == TotalValue::plus_inf) has_plus[s] = 1;
      if (v[s].kind == TotalValue::undefined) has_undef[s] = 1;
      if (v[s].kind == TotalValue::finite && (!has_finite[s] || v[s].value > best[s].value)) {
        best[s].value = v[s].value;
        has_finite[s] = 1;
      }
    }
    int s = 0;  // next policy (odometer over non-terminal states)
    while (s < n && (m.is_terminal(s) || ++pol[s] == A)) {
      if (!m.is_terminal(s)) pol[s] = 0;
      ++s;
    }
    if (s == n) break;
  }
  for (int s = 0; s < n; ++s) {
    if (m.is_terminal(s)) continue;
    if (has_plus[s])
      best[s].kind = TotalValue::plus_inf;
    else if (has_undef[s])
      best[s].kind = TotalValue::undefined;
    else if (!has_finite[s])
      best[s].kind = TotalValue::minus_inf;
  }
  return best;
}

}  // namespace qdecomp::testing

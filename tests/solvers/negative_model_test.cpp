// gamma = 1 with rewards <= 0 (a "negative" model, e.g. a cost component that standing still
// avoids): the solvers' V* must be the optimum over ALL deterministic policies, improper ones
// included. The independent reference enumerates every deterministic policy of a small model
// and values it directly from its chain: 0 on closed classes whose internal rewards are all
// 0, -infinity wherever a closed class with a negative reward is reachable, and otherwise the
// exact solution of the absorbing chain (Gaussian elimination in rationals).
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <optional>

#include "solvers/optimal.hpp"
#include "support/random_models.hpp"

using namespace qdecomp;

namespace {

rc::Gen<DecomposedMdp<Rational>> gen_negative_model() {
  return rc::gen::exec([] {
    const int S = *rc::gen::inRange(1, 5), T = *rc::gen::inRange(0, 2), A = *rc::gen::inRange(1, 3);
    DecomposedMdpBuilder<Rational> b(S + T, A, {"cost"});
    b.set_gamma(Rational(1));
    for (int t = 0; t < T; ++t) b.set_terminal(S + t);
    for (int s = 0; s < S; ++s)
      for (int a = 0; a < A; ++a) {
        const int support = *rc::gen::inRange(1, std::min(2, S + T) + 1);
        const auto next = *rc::gen::unique<std::vector<int>>(support, rc::gen::inRange(0, S + T));
        std::vector<int> w;
        int total = 0;
        for (std::size_t i = 0; i < next.size(); ++i)
          total += w.emplace_back(*rc::gen::inRange(1, 4));
        for (std::size_t i = 0; i < next.size(); ++i) {
          // rewards in {0, -1/2, -1, -2}: zeros are frequent, so zero-reward loops occur
          const int k = *rc::gen::inRange(0, 4);
          Rational r = k == 0 ? Rational(0) : k == 1 ? Rational(-1, 2) : Rational(-(k - 1));
          r.canonicalize();
          Rational p(w[i], total);
          p.canonicalize();
          b.add_transition(s, a, next[i], p, {r});
        }
      }
    return b.build();
  });
}

/// Value of one deterministic policy for every state; nullopt = -infinity.
std::vector<std::optional<Rational>> policy_value(const DecomposedMdp<Rational>& m,
                                                  const std::vector<int>& pol) {
  const int n = m.num_states();
  // reach[s][t]: t reachable from s under pol (Floyd-Warshall on a tiny graph)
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
  // s is recurrent iff every state reachable from s reaches s back; its closed class is then
  // {t : reach[s][t]}. A recurrent non-terminal state is "negative" if a negative reward occurs
  // inside its class.
  std::vector<char> recurrent(n, 0), negative(n, 0);
  for (int s = 0; s < n; ++s) {
    if (m.is_terminal(s)) continue;
    bool rec = true;
    for (int t = 0; t < n; ++t)
      if (reach[s][t] && !reach[t][s]) rec = false;
    recurrent[s] = rec;
    if (!rec) continue;
    for (int t = 0; t < n; ++t) {
      if (!reach[s][t]) continue;
      const auto p = m.pair(t, pol[t]);
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e)
        if (m.reward(e, 0) < 0) negative[s] = 1;
    }
  }
  std::vector<std::optional<Rational>> v(n, Rational(0));
  std::vector<int> transient;
  for (int s = 0; s < n; ++s) {
    if (m.is_terminal(s) || (recurrent[s] && !negative[s])) continue;  // value 0
    bool minus_inf = false;
    for (int t = 0; t < n; ++t)
      if (reach[s][t] && recurrent[t] && negative[t]) minus_inf = true;
    if (minus_inf)
      v[s] = std::nullopt;
    else
      transient.push_back(s);
  }
  // (I - P) V = r on the transient states (absorbed into value-0 states with probability 1).
  const int k = static_cast<int>(transient.size());
  std::vector<int> index(n, -1);
  for (int i = 0; i < k; ++i) index[transient[i]] = i;
  std::vector<std::vector<Rational>> a(k, std::vector<Rational>(k + 1, Rational(0)));
  for (int i = 0; i < k; ++i) {
    a[i][i] = 1;
    const auto p = m.pair(transient[i], pol[transient[i]]);
    for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
      a[i][k] += m.probability(e) * m.reward(e, 0);
      if (index[m.next_state(e)] >= 0) a[i][index[m.next_state(e)]] -= m.probability(e);
    }
  }
  for (int c = 0; c < k; ++c) {
    int piv = c;
    while (a[piv][c] == 0) ++piv;  // nonsingular: absorption is certain from transient states
    std::swap(a[piv], a[c]);
    for (int r = 0; r < k; ++r) {
      if (r == c || a[r][c] == 0) continue;
      const Rational f = a[r][c] / a[c][c];
      for (int j = c; j <= k; ++j) a[r][j] -= f * a[c][j];
    }
  }
  for (int i = 0; i < k; ++i) v[transient[i]] = a[i][k] / a[i][i];
  return v;
}

}  // namespace

TEST_CASE("negative models: V* is the best over all deterministic policies",
          "[solvers][property]") {
  rc::prop("exact solver equals policy enumeration", [] {
    const auto m = *gen_negative_model();
    const int n = m.num_states(), A = m.num_actions();
    std::vector<std::optional<Rational>> best(n);
    std::vector<char> any(n, 0);
    std::vector<int> pol(n, 0);
    for (;;) {
      const auto v = policy_value(m, pol);
      for (int s = 0; s < n; ++s)
        if (v[s] && (!any[s] || !best[s] || *v[s] > *best[s])) {
          best[s] = v[s];
          any[s] = 1;
        } else if (!any[s]) {
          any[s] = 1;
          best[s] = v[s];
        }
      int s = 0;  // next policy (odometer over non-terminal states)
      while (s < n && (m.is_terminal(s) || ++pol[s] == A)) {
        if (!m.is_terminal(s)) pol[s] = 0;
        ++s;
      }
      if (s == n) break;
    }
    bool finite = true;
    for (int s = 0; s < n; ++s) finite = finite && best[s].has_value();
    const auto r = solve_optimal_total(m);
    if (!finite) {
      // some state has V* = -infinity: the solver must not report numbers for it
      RC_ASSERT(!r.certificate.has_values());
      return;
    }
    RC_ASSERT(r.certificate.accuracy == Accuracy::exact);
    for (int s = 0; s < n; ++s) RC_ASSERT(r.v[s] == *best[s]);
    const auto d = solve_optimal_total(m.convert<double>());
    RC_ASSERT(d.certificate.has_values());
    for (int s = 0; s < n; ++s)
      RC_ASSERT(qdecomp::testing::within(d.v[s], *best[s], d.certificate.bound));
  });
}

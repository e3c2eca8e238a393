// The tie rule of the double solvers (solvers/optimal.hpp "V* despite ties", solvers/components.hpp
// "Certificate with ties"): with tied optimal actions, V*, Q* and Q*_j are still certified, and
// every certified bound holds against the exact rational solution -- for Q*_j against *every*
// exactly optimal policy, since the double solver cannot know which one the lowest-index rule
// picks.
#include <catch2/catch.hpp>

#include <functional>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/references.hpp"
#include "qdecomp/worlds/random_mdp.hpp"
#include "support/random_models.hpp"

using namespace qdecomp;
using qdecomp::testing::within;

namespace {

// gamma = 1, components (cost, bonus); s0, s1 non-terminal, T = 2 terminal. Every action ends
// with positive probability, so every policy is proper (the SSP assumption holds).
//   s0: a0 and a1 have IDENTICAL rows: -> s1 w.p. p (rewards (-1, 1/2)), -> T w.p. 1 - p
//       (rewards (-2, 0)); a2 -> T w.p. 1, rewards (-5, 0) (worse).
//   s1: a0 -> s0 w.p. q (rewards (-1, 0)), -> T w.p. 1 - q (rewards (1, -1)); a1 -> T, (-3, 0).
// The double solver cannot separate a0 and a1 at s0 (their Q are equal), so pi* is not unique;
// the identical rows make V_j the same for either choice.
DecomposedMdp<Rational> identical_rows_model(const Rational& p, const Rational& q) {
  DecomposedMdpBuilder<Rational> b(3, 3, {"cost", "bonus"});
  b.set_gamma(Rational(1)).set_terminal(2).set_action_names({"a0", "a1", "a2"});
  for (int a = 0; a < 2; ++a) {
    b.add_transition(0, a, 1, p, {Rational(-1), Rational(1, 2)});
    b.add_transition(0, a, 2, 1 - p, {Rational(-2), Rational(0)});
  }
  b.add_transition(0, 2, 2, Rational(1), {Rational(-5), Rational(0)});
  b.add_transition(1, 0, 0, q, {Rational(-1), Rational(0)});
  b.add_transition(1, 0, 2, 1 - q, {Rational(1), Rational(-1)});
  b.add_transition(1, 1, 2, Rational(1), {Rational(-3), Rational(0)});
  b.set_unavailable(1, 2);
  return b.build();
}

// An exact tie between actions with different rows and different components, at s0:
//   a0 -> T w.p. 1/3 with rewards (3, 0), w.p. 2/3 with rewards (0, 0): total 1, Q_0 = 1, Q_1 = 0;
//   a1 -> T w.p. 1 with rewards (0, 1): total 1, Q_0 = 0, Q_1 = 1.
// s1 -> s0 (reward (0, 0)), or a1: -> T with rewards (-1, -1). s2 -> s1 w.p. 1/2 (reward (0, 0))
// or stays (reward (-1/10, 0)). So V*(s0) = V*(s1) = 1, and V*_j depends on pi*(s0): the lowest
// index rule gives a0 (V*_0 = 1, V*_1 = 0), the other optimal policy (0, 1).
DecomposedMdp<Rational> distinct_tie_model(const Rational& gamma) {
  DecomposedMdpBuilder<Rational> b(5, 2, {"first", "second"});
  b.set_gamma(gamma).set_terminal(4).set_terminal(3);
  b.add_transition(0, 0, 3, Rational(1, 3), {Rational(3), Rational(0)});
  b.add_transition(0, 0, 4, Rational(2, 3), {Rational(0), Rational(0)});
  b.add_transition(0, 1, 4, Rational(1), {Rational(0), Rational(1)});
  b.add_transition(1, 0, 0, Rational(1), {Rational(0), Rational(0)});
  b.add_transition(1, 1, 4, Rational(1), {Rational(-1), Rational(-1)});
  b.add_transition(2, 0, 1, Rational(1, 2), {Rational(0), Rational(0)});
  b.add_transition(2, 0, 2, Rational(1, 2), {Rational(-1, 10), Rational(0)});
  b.set_unavailable(2, 1);
  return b.build();
}

// gamma = 1, a chain s_0 -> s_1 -> ... -> s_{N-1} -> T, one component; at each state a0 earns
// -10^6 and a1 earns -10^6 + 3 10^-8: a1 is better by 3 10^-8, below the certified error of
// Q values of size 10^7 (~9 10^-8 here, mostly the representation error), so the double solver
// sees a tie, keeps its first proper policy (a0 everywhere), and V^pi is *not* V*:
// V*(s_0) - V^pi(s_0) = 3 10^-7 N / 10, more than the error bound of V^pi. Only the tie rule's
// value gap covers it.
DecomposedMdp<Rational> sub_tolerance_chain(int N) {
  DecomposedMdpBuilder<Rational> b(N + 1, 2, {"r"});
  b.set_gamma(Rational(1)).set_terminal(N);
  const Rational big(-1000000), tiny(3, 100000000);
  for (int s = 0; s < N; ++s) {
    b.add_transition(s, 0, s + 1, Rational(1), {big});
    b.add_transition(s, 1, s + 1, Rational(1), {big + tiny});
  }
  return b.build();
}

/// Every deterministic policy choosing from exact.tied (all exactly optimal policies); calls f
/// with each (stops after `limit`).
void for_each_optimal_policy(const OptimalValues<Rational>& exact,
                             const std::function<void(const std::vector<int>&)>& f,
                             long limit = 256) {
  const int S = exact.num_states;
  std::vector<int> pol(S, -1);
  long count = 0;
  std::function<void(int)> rec = [&](int s) {
    if (count >= limit) return;
    if (s == S) {
      ++count;
      f(pol);
      return;
    }
    if (exact.tied[s].empty()) {
      pol[s] = -1;
      rec(s + 1);
      return;
    }
    for (int a : exact.tied[s]) {
      pol[s] = a;
      rec(s + 1);
    }
  };
  rec(0);
}

/// The double V*, Q* (and, if certified, Q*_j of every exactly optimal proper policy) lie
/// within their certified bounds. Returns the number of optimal policies checked.
int check_components_against_exact(const DecomposedMdp<Rational>& mdp,
                                   const OptimalComponents<double>& d,
                                   const OptimalValues<Rational>& exact) {
  const int S = mdp.num_states(), A = mdp.num_actions(), K = mdp.num_components();
  for (int s = 0; s < S; ++s) {
    REQUIRE(within(d.total.v[s], exact.v[s], d.total.certificate.bound));
    for (int a = 0; a < A; ++a)
      if (mdp.is_available(s, a))
        REQUIRE(within(d.total.Q(s, a), exact.Q(s, a), d.total.certificate.bound));
  }
  if (d.certificate.accuracy != Accuracy::certified_bound) return 0;
  REQUIRE(d.components.component_bound.size() == static_cast<std::size_t>(K));
  int checked = 0;
  for_each_optimal_policy(exact, [&](const std::vector<int>& pol) {
    const auto ev = evaluate_policy(mdp, Policy<Rational>::deterministic(mdp, pol));
    if (!ev.certificate.has_values()) return;  // an improper optimal policy: not a Q*_j
    ++checked;
    for (int j = 0; j < K; ++j)
      for (int s = 0; s < S; ++s) {
        REQUIRE(within(d.components.V(j, s), ev.V(j, s), d.components.component_bound[j]));
        for (int a = 0; a < A; ++a)
          if (mdp.is_available(s, a))
            REQUIRE(
                within(d.components.Q(j, s, a), ev.Q(j, s, a), d.components.component_bound[j]));
      }
  });
  return checked;
}

/// The same model with `shift` added to every reward of component 0.
DecomposedMdp<Rational> shifted(const DecomposedMdp<Rational>& m, const Rational& shift) {
  const int S = m.num_states(), A = m.num_actions(), K = m.num_components();
  DecomposedMdpBuilder<Rational> b(S, A, m.component_names());
  b.set_gamma(m.gamma());
  for (int s = 0; s < S; ++s) {
    if (m.is_terminal(s)) b.set_terminal(s);
    for (int a = 0; a < A; ++a) {
      const auto p = m.pair(s, a);
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
        std::vector<Rational> r;
        for (int j = 0; j < K; ++j) r.push_back(m.reward(e, j) + (j == 0 ? shift : Rational(0)));
        b.add_transition(s, a, m.next_state(e), m.probability(e), std::move(r));
      }
    }
  }
  return b.build();
}

}  // namespace

TEST_CASE("ties: identical rows at gamma = 1 are certified", "[solvers][ties]") {
  // p = q = 1/2: every number is a double (no representation error): the identical rows are
  // identical in the exact model too, and V* = V^pi is proven with no visits bound at all.
  // p = 1/3, q = 2/3: rounded, so the rows are identical only up to the representation error.
  // generated parameters: a failure names the model and the method
  const int p_denominator = GENERATE(2, 3);
  const OptimalMethod method =
      GENERATE(OptimalMethod::policy_iteration, OptimalMethod::value_iteration);
  const Rational p(1, p_denominator), q = 1 - p;
  {
    const auto mdp = identical_rows_model(p, q);
    const auto exact = optimal_components(mdp);
    REQUIRE(exact.certificate.accuracy == Accuracy::exact);
    REQUIRE(exact.total.tied[0] == std::vector<int>{0, 1});
    const auto md = mdp.convert<double>();
    CHECK((md.representation_error() == 0) == (p == Rational(1, 2)));
    {
      OptimalOptions o;
      o.method = method;
      const auto d = optimal_components(md, o);
      INFO("p = " << p.get_str() << ", method " << to_string(method) << ": "
                  << d.certificate.message);
      CHECK_FALSE(d.total.policy_certified_optimal);  // the ties are still reported
      CHECK(d.total.tied[0] == std::vector<int>{0, 1});
      REQUIRE(d.total.certificate.accuracy == Accuracy::certified_bound);
      REQUIRE(d.certificate.accuracy == Accuracy::certified_bound);
      const TieCertificate& tc = d.total.tie_certificate;
      CHECK(tc.identical_row_states == 1);
      CHECK(tc.distinct_row_states == 0);
      CHECK(d.distinct_candidate_states == 0);
      if (md.representation_error() == 0) {
        CHECK(tc.max_gain == 0);
        CHECK(tc.value_gap == 0);
        CHECK(d.tie_gap == std::vector<double>{0, 0});
      }
      CHECK(d.total.certificate.bound < 1e-12);
      CHECK(d.certificate.bound < 1e-12);
      CHECK(check_components_against_exact(mdp, d, exact.total) == 2);
    }
  }
}

TEST_CASE("ties: a near-tie below the certified error - V* - V^pi covered by the value gap",
          "[solvers][ties]") {
  const int N = 10;
  const auto mdp = sub_tolerance_chain(N);
  const auto exact = solve_optimal_total(mdp);
  REQUIRE(exact.certificate.accuracy == Accuracy::exact);
  REQUIRE(exact.policy[0] == 1);
  const auto md = mdp.convert<double>();
  const auto d = solve_optimal_total(md);
  INFO(d.certificate.message);
  REQUIRE(d.certificate.accuracy == Accuracy::certified_bound);
  CHECK_FALSE(d.policy_certified_optimal);
  CHECK(d.tie_certificate.distinct_row_states == N);
  const double gap = d.tie_certificate.value_gap;
  CHECK(gap > 0);
  for (int s = 0; s < N; ++s) {
    REQUIRE(within(d.v[s], exact.v[s], d.certificate.bound));
    for (int a = 0; a < 2; ++a) REQUIRE(within(d.Q(s, a), exact.Q(s, a), d.certificate.bound));
  }
  // The test is meaningful: V^pi falls short of V* by more than the bound without the gap.
  CHECK_FALSE(within(d.v[0], exact.v[0], d.certificate.bound - gap));
}

TEST_CASE("ties: an exact tie with distinct components - bound covers both choices",
          "[solvers][ties]") {
  for (const Rational& gamma : {Rational(1), Rational(9, 10)}) {
    const auto mdp = distinct_tie_model(gamma);
    const auto exact = optimal_components(mdp);
    REQUIRE(exact.certificate.accuracy == Accuracy::exact);
    REQUIRE(exact.total.tied[0] == std::vector<int>{0, 1});
    REQUIRE(exact.total.policy[0] == 0);  // the lowest-index convention
    const auto md = mdp.convert<double>();
    const auto d = optimal_components(md);
    INFO("gamma = " << gamma.get_str() << ": " << d.certificate.message);
    REQUIRE(d.total.certificate.accuracy == Accuracy::certified_bound);
    CHECK(d.total.certificate.bound < 1e-12);  // V*, Q* are unaffected by the tie
    REQUIRE(d.certificate.accuracy == Accuracy::certified_bound);
    CHECK(d.total.tie_certificate.distinct_row_states == 1);
    CHECK(d.distinct_candidate_states == 1);
    // both optimal policies' components lie within the bound, which is honest (not tiny):
    // the two choices differ by 1 in each component at s0.
    CHECK(check_components_against_exact(mdp, d, exact.total) == 2);
    for (int j = 0; j < 2; ++j) {
      CHECK(d.tie_gap[j] >= 1);
      CHECK(d.components.component_bound[j] >= 1);
      CHECK(d.components.component_bound[j] <=
            1.01 * (gamma == 1 ? 1 : 10));  // visits <= 1, or 1/(1-gamma)
    }
    if (gamma == 1) CHECK(d.total.tie_certificate.visits_bound <= 1.01);  // s0 is visited once
  }
}

TEST_CASE("ties: selfish pi~ with tied sums - V_j of either choice within the bound",
          "[solvers][ties]") {
  // Component j's own optimum at s0 is the same for both actions ((1, 1) vs (1, 0) + (0, 1)
  // summed: Q~_0 = (1, 0), Q~_1 = (0, 1): sums tie), so pi~(s0) is not unique.
  for (const Rational& gamma : {Rational(1), Rational(1, 2)}) {
    const auto mdp = distinct_tie_model(gamma);
    const auto exact = selfish_components(mdp);
    REQUIRE(exact.certificate.accuracy == Accuracy::exact);
    const auto md = mdp.convert<double>();
    const auto d = selfish_components(md);
    INFO("gamma = " << gamma.get_str() << ": " << d.certificate.message);
    REQUIRE(d.certificate.accuracy == Accuracy::certified_bound);
    REQUIRE(d.policy_values.component_bound.size() == 2);
    for (int s = 0; s < mdp.num_states(); ++s)
      for (int a : exact.tied[s])
        CHECK(std::find(d.tied[s].begin(), d.tied[s].end(), a) != d.tied[s].end());
    // every policy choosing among the exactly tied sums (the exact pi~ is one of them)
    OptimalValues<Rational> sums;
    sums.num_states = mdp.num_states();
    sums.tied = exact.tied;
    int checked = 0;
    for_each_optimal_policy(sums, [&](const std::vector<int>& pol) {
      const auto ev = evaluate_policy(mdp, Policy<Rational>::deterministic(mdp, pol));
      REQUIRE(ev.certificate.has_values());
      ++checked;
      for (int j = 0; j < 2; ++j)
        for (int s = 0; s < mdp.num_states(); ++s)
          REQUIRE(within(d.policy_values.V(j, s), ev.V(j, s), d.policy_values.component_bound[j]));
    });
    CHECK(checked >= 1);
  }
}

TEST_CASE("ties: random gamma = 1 models - every certified bound holds against the exact solver",
          "[solvers][ties][property]") {
  // Small integer rewards, few successors and uniform probabilities make exact ties common.
  int certified_with_ties = 0, components_with_ties = 0, distinct = 0, cases = 0, estimated = 0;
  for (std::uint64_t seed = 1; seed <= 300; ++seed) {
    RandomMdpOptions ro;
    ro.states = 6 + static_cast<int>(seed % 5) * 4;
    ro.actions = 2 + static_cast<int>(seed % 3);
    ro.successors = 1 + static_cast<int>(seed % 2);
    ro.components = 2;
    ro.seed = seed;
    ro.gamma = Rational(1);
    ro.terminal_states = 2 + static_cast<int>(seed % 3);
    ro.weight_max = 1 + static_cast<int>(seed % 2);
    ro.reward_max = 1;
    ro.reward_denominator = 1;
    const auto mdp = shifted(random_mdp(ro), Rational(-1));
    const auto exact = optimal_components(mdp);
    if (exact.total.certificate.accuracy != Accuracy::exact) continue;  // no proper policy
    if (!exact.total.ssp_certified) continue;
    ++cases;
    const auto md = mdp.convert<double>();
    const auto d = optimal_components(md);
    INFO("seed " << seed << ": " << d.certificate.message);
    REQUIRE(d.total.certificate.has_values());
    if (d.total.certificate.accuracy != Accuracy::certified_bound) {
      ++estimated;
      continue;
    }
    if (!d.total.policy_certified_optimal) ++certified_with_ties;
    if (d.total.tie_certificate.distinct_row_states > 0) ++distinct;
    const int checked = check_components_against_exact(mdp, d, exact.total);
    if (checked > 1) ++components_with_ties;
    // the exact optimal actions are among the candidates
    if (!d.total.tie_certificate.candidates.empty())
      for (int s = 0; s < mdp.num_states(); ++s)
        for (int a : exact.total.tied[s]) {
          const auto& c = d.total.tie_certificate.candidates[s];
          REQUIRE(std::find(c.begin(), c.end(), a) != c.end());
        }
    // selfish: V_j of the exact pi~ within the policy bound
    const auto xs = selfish_components(mdp);
    const auto ds = selfish_components(md, {}, &d.total);
    if (xs.certificate.accuracy == Accuracy::exact &&
        ds.certificate.accuracy == Accuracy::certified_bound) {
      REQUIRE(ds.policy_values.component_bound.size() == 2);
      for (int j = 0; j < 2; ++j)
        for (int s = 0; s < mdp.num_states(); ++s)
          REQUIRE(within(ds.policy_values.V(j, s), xs.policy_values.V(j, s),
                         ds.policy_values.component_bound[j]));
    }
  }
  INFO(cases << " SSP cases, " << estimated << " estimated, " << certified_with_ties
             << " certified with ties, " << distinct << " with distinct-row ties, "
             << components_with_ties << " with several optimal policies checked");
  CHECK(cases >= 60);
  CHECK(certified_with_ties >= 20);
  CHECK(distinct >= 10);
  CHECK(components_with_ties >= 10);
}

TEST_CASE("ties: random gamma < 1 models - Q*_j bound covers every optimal policy",
          "[solvers][ties][property]") {
  int with_ties = 0;
  for (std::uint64_t seed = 1; seed <= 60; ++seed) {
    RandomMdpOptions ro;
    ro.states = 5 + static_cast<int>(seed % 4) * 3;
    ro.actions = 3;
    ro.successors = 1;
    ro.components = 2;
    ro.seed = seed;
    ro.gamma = Rational(1, 2);
    ro.reward_max = 1;
    ro.reward_denominator = 1;
    const auto mdp = random_mdp(ro);
    const auto exact = optimal_components(mdp);
    REQUIRE(exact.certificate.accuracy == Accuracy::exact);
    const auto d = optimal_components(mdp.convert<double>());
    INFO("seed " << seed << ": " << d.certificate.message);
    REQUIRE(d.certificate.accuracy == Accuracy::certified_bound);
    if (check_components_against_exact(mdp, d, exact.total) > 1) ++with_ties;
  }
  CHECK(with_ties >= 10);
}

// One component (components.hpp, "One component"): Q*_1 = Q* for every optimal policy, so
// Q*_1's bound never exceeds twice Q*'s, however many tied optimal actions have distinct rows
// (where Q*'s is at least twice tighter, Q*_1 is Q*'s values and bound, bit for bit); and it
// holds against the exact Q*. Models with small integer rewards and weights have many exact
// ties; at gamma = 1 the rewards are shifted by -1 so that proper policies are the optimal ones
// (as above).
TEST_CASE("ties: one component - Q*_1's values and certificate are Q*'s",
          "[solvers][ties][property]") {
  int cases = 0, with_distinct_ties = 0, by_total = 0;
  for (std::uint64_t seed = 1; seed <= 80; ++seed) {
    RandomMdpOptions ro;
    ro.states = 5 + static_cast<int>(seed % 4) * 3;
    ro.actions = 2 + static_cast<int>(seed % 2);
    ro.successors = 1 + static_cast<int>(seed % 2);
    ro.components = 1;
    ro.seed = seed;
    const bool total_reward = seed % 2 == 0;
    ro.gamma = total_reward ? Rational(1) : Rational(1, 2);
    ro.terminal_states = total_reward ? 2 : 0;
    ro.weight_max = 1 + static_cast<int>(seed % 2);
    ro.reward_max = 1;
    ro.reward_denominator = 1;
    const auto mdp = total_reward ? shifted(random_mdp(ro), Rational(-1)) : random_mdp(ro);
    const auto exact = optimal_components(mdp);
    if (exact.total.certificate.accuracy != Accuracy::exact) continue;  // no proper policy
    const auto d = optimal_components(mdp.convert<double>());
    INFO("seed " << seed << ": " << d.certificate.message);
    const Certificate& t = d.total.certificate;
    if (t.accuracy != Accuracy::certified_bound) continue;
    if (!d.components.certificate.has_values()) continue;  // pi_c not evaluated (improper)
    ++cases;
    if (d.total.tie_certificate.distinct_row_states > 0) ++with_distinct_ties;
    const Certificate& c = d.components.certificate;
    // Q* certified: Q*_1 is Q* (values and bound), whatever the ties (components.hpp)
    CHECK(c.accuracy == Accuracy::certified_bound);
    CHECK(c.bound == t.bound);
    CHECK(d.components.component_bound[0] == t.bound);
    CHECK(d.components.q == d.total.q);
    CHECK(d.components.v == d.total.v);
    CHECK(d.tie_gap == std::vector<double>{0.0});
    if (c.message.find("K = 1: Q*_1 = Q*") != std::string::npos) ++by_total;
    for (int s = 0; s < mdp.num_states(); ++s)
      for (int a = 0; a < mdp.num_actions(); ++a)
        if (mdp.is_available(s, a))
          REQUIRE(within(d.components.Q(0, s, a), exact.total.Q(s, a), c.bound));
  }
  CHECK(cases >= 40);
  CHECK(with_distinct_ties >= 5);  // the situation where a tie gap used to widen the bound
  CHECK(by_total == cases);        // and the certificate says where the values come from
}

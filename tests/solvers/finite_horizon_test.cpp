// Finite-horizon (truncated-episode) evaluation, solvers/finite_horizon.hpp: hand-derived
// chains in exact arithmetic (==) and in double (within the certified bound), agreement of the
// double and the exact evaluation on random models and the tiny racetrack, the limit of a
// large horizon, early stop, bad input, and one Monte Carlo check with a Hoeffding band.
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>
#include <string>

#include "qdecomp/learn/simulator.hpp"
#include "qdecomp/random/rng.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/finite_horizon.hpp"
#include "qdecomp/solvers/policy_evaluation.hpp"
#include "qdecomp/worlds/racetrack.hpp"
#include "qdecomp/worlds/random_mdp.hpp"
#include "support/random_models.hpp"

using namespace qdecomp;
using learn::Simulator;
using qdecomp::testing::within;

namespace {

// The bound of a double evaluation of these small models: rounding (2^-63 per operation) and
// the model's representation error (2^-53 per number) over <= 1000 steps give ~1e-13 relative;
// anything above this is a loose bound, not a tight one.
constexpr double kTightBound = 1e-9;

Rational pow_r(const Rational& x, int k) {
  Rational out(1);
  for (int i = 0; i < k; ++i) out *= x;
  return out;
}

Rational abs_r(const Rational& x) {
  return x < 0 ? Rational(-x) : x;
}

// Every reported double value within its certified bound of the exact values, and the bounds
// tight (<= kTightBound).
void require_within(const HorizonValues<double>& h, const HorizonValues<Rational>& x,
                    double tight = kTightBound) {
  REQUIRE(h.certificate.accuracy == Accuracy::certified_bound);
  REQUIRE(x.certificate.accuracy == Accuracy::exact);
  REQUIRE(h.component_return.size() == x.component_return.size());
  for (std::size_t j = 0; j < h.component_return.size(); ++j) {
    CHECK(within(h.component_return[j], x.component_return[j], h.component_bound[j]));
    CHECK(h.component_bound[j] <= tight);
  }
  CHECK(within(h.total_return, x.total_return, h.total_bound));
  CHECK(within(h.expected_steps, x.expected_steps, h.steps_bound));
  CHECK(within(h.termination_probability, x.termination_probability, h.probability_bound));
  REQUIRE(h.terminal_probability.size() == x.terminal_probability.size());
  for (std::size_t s = 0; s < h.terminal_probability.size(); ++s)
    CHECK(within(h.terminal_probability[s], x.terminal_probability[s], h.probability_bound));
  REQUIRE(h.final_expectation.size() == x.final_expectation.size());
  for (std::size_t k = 0; k < h.final_expectation.size(); ++k) {
    CHECK(within(h.final_expectation[k], x.final_expectation[k], h.final_bound[k]));
    CHECK(h.final_bound[k] <= tight);
  }
  CHECK(h.total_bound <= tight);
  CHECK(h.steps_bound <= tight);
  CHECK(h.probability_bound <= tight);
  CHECK(h.certificate.bound <= tight);
}

// Two components, gamma given. States: 0 = g (geometric), 1 = L (loop), 2 = T (terminal).
//   g, action 0: g -> g w.p. q = 2/3, reward (1, -2);  g -> T w.p. 1/3, reward (5, 3).
//   g, action 1: g -> T w.p. 1, reward (0, 1).
//   L, action 0: L -> L w.p. 1, reward (c1, c2) = (-1/10, 1/4)   (improper: never terminates).
//   L, action 1: unavailable (no transitions).
// From g under action 0 (derivation): T is geometric, P(T > t) = q^t, so m_t = q^t and
//   E[min(T, H)] = sum_{t<H} q^t = (1 - q^H) / (1 - q),
//   G_j = sum_{t<H} gamma^t q^t R_j,  R = q (1, -2) + (1 - q)(5, 3) = (7/3, -1/3),
//       = R_j (1 - (gamma q)^H) / (1 - gamma q),
//   P(T <= H) = 1 - q^H,  E[f(s_stop)] = (1 - q^H) f(T) + q^H f(g).
// From L: never terminates; G_j = c_j sum_{t<H} gamma^t, steps H, P(T <= H) = 0,
//   E[f(s_stop)] = f(L).
DecomposedMdp<Rational> geometric_model(const Rational& gamma) {
  DecomposedMdpBuilder<Rational> b(3, 2, {"a", "b"});
  b.set_gamma(gamma).set_terminal(2).set_action_names({"stay", "leave"}).set_unavailable(1, 1);
  b.add_transition(0, 0, 0, Rational(2, 3), {Rational(1), Rational(-2)});
  b.add_transition(0, 0, 2, Rational(1, 3), {Rational(5), Rational(3)});
  b.add_transition(0, 1, 2, Rational(1), {Rational(0), Rational(1)});
  b.add_transition(1, 0, 1, Rational(1), {Rational(-1, 10), Rational(1, 4)});
  return b.build();
}

// f(g) = 3/4, f(L) = -2, f(T) = 5: exact as doubles.
const std::vector<double> kF = {0.75, -2.0, 5.0};

Rational geometric_sum(const Rational& x, int H) {  // sum_{t<H} x^t
  if (x == 1) return Rational(H);
  Rational out = (1 - pow_r(x, H)) / (1 - x);
  return out;
}

}  // namespace

TEST_CASE("horizon: geometric chain and improper loop - closed forms", "[horizon]") {
  const Rational gamma = GENERATE(Rational(9, 10), Rational(1));
  const int H = GENERATE(1, 7, 40);
  CAPTURE(format_rational(gamma), H);
  const auto mdp = geometric_model(gamma);
  const auto mdp_d = mdp.convert<double>();
  const std::vector<int> policy = {0, 0, -1};
  const Rational q(2, 3);
  HorizonOptions o;
  o.horizon = H;
  o.final_state_functions = {kF};

  SECTION("from g: truncated geometric") {
    const std::vector<std::pair<int, Rational>> start = {{0, Rational(1)}};
    const auto x = evaluate_horizon(mdp, policy, start, o);
    REQUIRE(x.certificate.accuracy == Accuracy::exact);
    CHECK(x.steps_computed == H);
    CHECK(x.reachable_states == 2);
    const Rational gs = geometric_sum(gamma * q, H), qH = pow_r(q, H);
    CHECK(x.component_return[0] == Rational(7, 3) * gs);
    CHECK(x.component_return[1] == Rational(-1, 3) * gs);
    CHECK(x.total_return == Rational(2) * gs);
    CHECK(x.expected_steps == (1 - qH) / (1 - q));
    CHECK(x.termination_probability == 1 - qH);
    CHECK(x.terminal_probability == std::vector<Rational>{0, 0, 1 - qH});
    CHECK(x.final_expectation[0] == (1 - qH) * 5 + qH * Rational(3, 4));
    const auto h = evaluate_horizon(mdp_d, policy, {{0, 1.0}}, o);
    require_within(h, x);
  }
  SECTION("from L: the improper loop has finite truncated values") {
    const std::vector<std::pair<int, Rational>> start = {{1, Rational(1)}};
    const auto x = evaluate_horizon(mdp, policy, start, o);
    const Rational gs = geometric_sum(gamma, H);
    CHECK(x.component_return[0] == Rational(-1, 10) * gs);
    CHECK(x.component_return[1] == Rational(1, 4) * gs);
    CHECK(x.expected_steps == H);
    CHECK(x.termination_probability == 0);
    CHECK(x.final_expectation[0] == -2);
    CHECK(x.steps_computed == H);
    const auto h = evaluate_horizon(mdp_d, policy, {{1, 1.0}}, o);
    CHECK(h.steps_computed == H);  // no early stop: the mass never shrinks
    require_within(h, x);
  }
  SECTION("mixture with a terminal start state: linear in the start") {
    // 1/2 at g, 1/4 at L, 1/4 at T (stops at once: 0 steps, no reward, f(T)).
    const std::vector<std::pair<int, Rational>> start = {
        {0, Rational(1, 2)}, {1, Rational(1, 4)}, {2, Rational(1, 4)}};
    const auto x = evaluate_horizon(mdp, policy, start, o);
    CHECK(x.reachable_states == 3);
    const Rational gs = geometric_sum(gamma * q, H), gl = geometric_sum(gamma, H), qH = pow_r(q, H);
    CHECK(x.component_return[0] ==
          Rational(1, 2) * Rational(7, 3) * gs + Rational(1, 4) * Rational(-1, 10) * gl);
    CHECK(x.expected_steps == Rational(1, 2) * (1 - qH) / (1 - q) + Rational(1, 4) * H);
    CHECK(x.termination_probability == Rational(1, 2) * (1 - qH) + Rational(1, 4));
    CHECK(x.final_expectation[0] == Rational(1, 2) * ((1 - qH) * 5 + qH * Rational(3, 4)) +
                                        Rational(1, 4) * (-2) + Rational(1, 4) * 5);
    const auto h = evaluate_horizon(mdp_d, policy, {{0, 0.5}, {1, 0.25}, {2, 0.25}}, o);
    require_within(h, x);
  }
}

TEST_CASE("horizon: start at a terminal state stops at once", "[horizon]") {
  const auto mdp = geometric_model(Rational(1));
  HorizonOptions o;
  o.final_state_functions = {kF};
  const auto x =
      evaluate_horizon(mdp, {0, 0, -1}, std::vector<std::pair<int, Rational>>{{2, 1}}, o);
  CHECK(x.steps_computed == 0);
  CHECK(x.reachable_states == 1);
  CHECK(x.expected_steps == 0);
  CHECK(x.total_return == 0);
  CHECK(x.termination_probability == 1);
  CHECK(x.final_expectation[0] == 5);
  const auto h = evaluate_horizon(mdp.convert<double>(), {0, 0, -1}, {{2, 1.0}}, o);
  require_within(h, x);
  CHECK(h.expected_steps == 0);
  CHECK(h.termination_probability == 1);
}

TEST_CASE("horizon: double within the certified bound of the exact value - random models",
          "[horizon]") {
  const int seed = GENERATE(1, 2, 3, 4, 5, 6);
  const Rational gamma = GENERATE(Rational(9, 10), Rational(1));
  RandomMdpOptions ro;
  ro.states = 25;
  ro.actions = 3;
  ro.successors = 3;
  ro.components = 2;
  ro.terminal_states = 2;
  ro.seed = static_cast<std::uint64_t>(seed);
  ro.gamma = gamma;
  const auto mdp = random_mdp(ro);
  const auto mdp_d = random_mdp_double(ro);
  REQUIRE(mdp_d.representation_error() > 0);
  std::vector<int> policy(mdp.num_states(), -1);
  for (int s = 0; s < mdp.num_states(); ++s)
    if (!mdp.is_terminal(s)) policy[s] = (7 * s + seed) % ro.actions;
  std::vector<double> f(mdp.num_states());
  for (int s = 0; s < mdp.num_states(); ++s) f[s] = s / 8.0 - 1;  // exact in double
  HorizonOptions o;
  o.horizon = 30;
  o.final_state_functions = {f};
  const std::vector<std::pair<int, Rational>> start = {
      {0, Rational(1, 2)}, {3, Rational(1, 3)}, {24, Rational(1, 6)}};  // 24 is terminal
  const auto x = evaluate_horizon(mdp, policy, start, o);
  CAPTURE(seed, format_rational(gamma));
  // the doubles nearest 1/2, 1/3, 1/6: the bound covers the exact distribution (e0)
  const std::vector<std::pair<int, double>> start_d = {{0, 0.5}, {3, 1.0 / 3}, {24, 1.0 / 6}};
  SECTION("all steps") {
    o.tail_tolerance = 0;
    const auto h = evaluate_horizon(mdp_d, policy, start_d, o);
    CHECK(h.steps_computed == o.horizon);
    require_within(h, x);
  }
  SECTION("default early stop") {
    const auto h = evaluate_horizon(mdp_d, policy, start_d, o);
    require_within(h, x);
  }
}

TEST_CASE("horizon: tiny racetrack - double within the bound of the exact value", "[horizon]") {
  const RacetrackWorld world(RacetrackOptions::tiny());
  const auto mdp = racetrack_mdp(world);
  const auto mdp_d = racetrack_mdp_double(world);
  std::vector<int> starts;
  for (const auto& st : world.start_states()) starts.push_back(world.encode(st));
  // the shaping potential, exact and as the nearest doubles (relative error 2^-53)
  std::vector<Rational> phi(mdp.num_states());
  std::vector<double> phi_d(mdp.num_states());
  for (int s = 0; s < mdp.num_states(); ++s) {
    phi[s] = world.potential(s);
    phi_d[s] = to_double_nearest(phi[s]);
  }
  const auto pi_star = optimal_components(mdp_d).total.policy;
  std::vector<int> fixed(mdp.num_states(), racetrack_action(1, 0));  // improper in places
  const bool use_star = GENERATE(true, false);
  const auto& policy = use_star ? pi_star : fixed;
  const int H = GENERATE(1, 12, 60);
  CAPTURE(use_star, H);
  HorizonOptions o;
  o.horizon = H;
  const auto x = evaluate_horizon(mdp, policy, uniform_start_rational(starts), o, {phi});
  REQUIRE(x.certificate.accuracy == Accuracy::exact);
  o.final_state_functions = {phi_d};
  o.final_function_error = 0x1p-53;
  const auto h = evaluate_horizon(mdp_d, policy, starts, o);
  CHECK(h.reachable_states == x.reachable_states);
  require_within(h, x);
  // Exact identity (gamma = 1): the shaping Phi(s'') - Phi(s) telescopes along every
  // episode, so the progress return of the unshaped world (shaping_per_radian = 0, same
  // states and transitions) is the shaped one - E[Phi(s_stop)] + E[Phi(s_0)].
  RacetrackOptions unshaped = RacetrackOptions::tiny();
  unshaped.shaping_per_radian = 0;
  const auto mdp_u = racetrack_mdp(unshaped);
  o.final_state_functions.clear();
  const auto xu = evaluate_horizon(mdp_u, policy, uniform_start_rational(starts), o);
  Rational phi0(0);
  for (const int s : starts) phi0 += phi[s];
  phi0 /= static_cast<long>(starts.size());
  CHECK(xu.component_return[0] == x.component_return[0] - x.final_expectation[0] + phi0);
  CHECK(xu.component_return[1] == x.component_return[1]);
  CHECK(xu.expected_steps == x.expected_steps);
}

TEST_CASE("horizon: a large horizon gives the infinite-horizon value of a proper policy",
          "[horizon]") {
  // Every row sends probability exactly 1/2 to the terminal state, so m_t = 2^-t exactly
  // (T ~ Geometric(1/2) from any start): E[min(T, H)] = 2 - 2^{1-H}, P(T <= H) = 1 - 2^-H,
  // and |V^pi(start) - G_H| = |sum_{t >= H} gamma^t sum_s d_t R| <= sum_{t>=H} 2^-t max|R|
  //   = 2^{1-H} max_s |R(s)|.
  const Rational gamma = GENERATE(Rational(9, 10), Rational(1));
  const int S = 12;
  DecomposedMdpBuilder<Rational> b(S + 1, 2, {"x", "y"});
  b.set_gamma(gamma).set_terminal(S);
  for (int s = 0; s < S; ++s)
    for (int a = 0; a < 2; ++a) {
      const int n1 = (s + 1 + a) % S, n2 = (3 * s + 2 * a + 5) % S;
      b.add_transition(s, a, S, Rational(1, 2), {Rational(s - 4, 3), Rational(2)});
      if (n1 == n2) {
        b.add_transition(s, a, n1, Rational(1, 2), {Rational(1, 7), Rational(-a, 5)});
      } else {
        b.add_transition(s, a, n1, Rational(1, 4), {Rational(1, 7), Rational(-a, 5)});
        b.add_transition(s, a, n2, Rational(1, 4), {Rational(-3, 2), Rational(s, 10)});
      }
    }
  const auto mdp = b.build();
  const auto mdp_d = mdp.convert<double>();
  std::vector<int> policy(S + 1, -1);
  for (int s = 0; s < S; ++s) policy[s] = s % 2;
  const auto pol = Policy<Rational>::deterministic(mdp, policy);
  const auto v = evaluate_policy(mdp, pol);
  REQUIRE(v.certificate.accuracy == Accuracy::exact);
  Rational max_R(0);  // max_s |R_j(s)| over both components
  for (int s = 0; s < S; ++s)
    for (int j = 0; j < 2; ++j) {
      Rational R(0);
      const auto p = mdp.pair(s, policy[s]);
      for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e)
        R += mdp.probability(e) * mdp.reward(e, j);
      if (abs_r(R) > max_R) max_R = abs_r(R);
    }
  const std::vector<std::pair<int, Rational>> start = {{0, Rational(1, 3)}, {5, Rational(2, 3)}};
  auto v_start = [&](int j) -> Rational {
    return Rational(1, 3) * v.V(j, 0) + Rational(2, 3) * v.V(j, 5);
  };

  SECTION("exact, H = 64") {
    HorizonOptions o;
    o.horizon = 64;
    const auto x = evaluate_horizon(mdp, policy, start, o);
    const Rational tail = 2 * pow_r(Rational(1, 2), o.horizon) * max_R;
    for (int j = 0; j < 2; ++j) CHECK(abs_r(x.component_return[j] - v_start(j)) <= tail);
    CHECK(x.expected_steps == 2 - 2 * pow_r(Rational(1, 2), o.horizon));
    CHECK(x.termination_probability == 1 - pow_r(Rational(1, 2), o.horizon));
  }
  SECTION("double, H = 1000 with early stop, against the double infinite-horizon evaluation") {
    const auto vd = evaluate_policy(mdp_d, Policy<double>::deterministic(mdp_d, policy));
    HorizonOptions o;  // H = 1000, tail_tolerance 1e-12
    const auto h = evaluate_horizon(mdp_d, policy, {{0, 1.0 / 3}, {5, 2.0 / 3}}, o);
    CHECK(h.steps_computed < 100);  // 2^-t (H - t) max|R| <= 1e-12 well before t = 100
    CHECK(h.certificate.message.find("early stop") != std::string::npos);
    // the truncation beyond H = 1000 is < 2^-999 max|R|, far below the bounds
    for (int j = 0; j < 2; ++j) {
      const double vs = (1.0 / 3) * vd.V(j, 0) + (2.0 / 3) * vd.V(j, 5);
      const double vs_bound = vd.component_bound[j] + 1e-15;  // + rounding of the mix
      CHECK(std::abs(h.component_return[j] - vs) <= h.component_bound[j] + vs_bound);
      CHECK(within(h.component_return[j], v_start(j), h.component_bound[j] + 1e-290));
      CHECK(h.component_bound[j] <= 1e-11);
    }
    CHECK(within(h.expected_steps, Rational(2), h.steps_bound + 1e-290));
    CHECK(within(h.termination_probability, Rational(1), h.probability_bound + 1e-290));
  }
}

TEST_CASE("horizon: early stop changes values by at most the reported bound", "[horizon]") {
  RandomMdpOptions ro;
  ro.states = 40;
  ro.actions = 2;
  ro.successors = 3;
  ro.components = 2;
  ro.terminal_states = 8;  // termination is frequent: early stop happens
  ro.weight_max = 10;      // small denominators: the exact 300-step evaluation stays fast
  ro.gamma = Rational(1);
  ro.seed = GENERATE(11, 13, 14, 15);  // policies that terminate (seed 12's does not)
  const auto mdp_d = random_mdp_double(ro);
  const auto mdp = random_mdp(ro);
  std::vector<int> policy(mdp_d.num_states(), -1);
  for (int s = 0; s < mdp_d.num_states(); ++s)
    if (!mdp_d.is_terminal(s)) policy[s] = s % 2;
  std::vector<double> f(mdp_d.num_states());
  for (int s = 0; s < mdp_d.num_states(); ++s) f[s] = (s % 5) - 2.5;
  HorizonOptions full;
  full.horizon = 300;
  full.tail_tolerance = 0;
  full.final_state_functions = {f};
  const auto a = evaluate_horizon(mdp_d, policy, std::vector<int>{0, 1, 2}, full);
  const auto x = evaluate_horizon(mdp, policy, std::vector<int>{0, 1, 2}, full);  // exact
  CHECK(a.steps_computed == full.horizon);
  require_within(a, x);
  for (const double tol : {1e-12, 1e-6, 1e-2}) {
    HorizonOptions early = full;
    early.tail_tolerance = tol;
    const auto b = evaluate_horizon(mdp_d, policy, std::vector<int>{0, 1, 2}, early);
    CAPTURE(ro.seed, tol, b.steps_computed, b.certificate.message);
    CHECK(b.steps_computed < full.horizon);
    CHECK(b.certificate.message.find("early stop") != std::string::npos);
    for (int j = 0; j < 2; ++j)
      CHECK(std::abs(a.component_return[j] - b.component_return[j]) <=
            a.component_bound[j] + b.component_bound[j]);
    CHECK(std::abs(a.expected_steps - b.expected_steps) <= a.steps_bound + b.steps_bound);
    CHECK(std::abs(a.termination_probability - b.termination_probability) <=
          a.probability_bound + b.probability_bound);
    CHECK(std::abs(a.final_expectation[0] - b.final_expectation[0]) <=
          a.final_bound[0] + b.final_bound[0]);
    // the early-stop bound is the tolerance plus rounding (~1e-13), the total's the sum of the
    // two components'
    CHECK(b.certificate.bound <= 2 * tol + 1e-9);
    // and against the exact (all 300 steps) values
    require_within(b, x, 2 * tol + 1e-9);
  }
}

TEST_CASE("horizon: pruned mass is within the bound", "[horizon]") {
  // 0 -> 1 w.p. 1 - 2^-100, 0 -> 2 w.p. 2^-100; 1 -> 1 and 1 -> T w.p. 1/2
  // each, reward 1; 2 -> 2 w.p. 1, reward 5 (improper). The 2^-100 at state 2 is far below the
  // pruning threshold (~ tail_tolerance / (2 H |active| H max A)), so the double evaluation
  // drops it (changing G by 5 * 99 * 2^-100 ~ 4e-28) and stops early once the mass at 1 is
  // small; the exact evaluation takes all H steps. Exact values: mass at 1 at step t >= 1 is
  // (1 - 2^-100) 2^{1-t}.
  DecomposedMdpBuilder<Rational> b(4, 1, {"r"});
  b.set_gamma(Rational(1)).set_terminal(3);
  const Rational eps = pow_r(Rational(1, 2), 100);
  b.add_transition(0, 0, 1, 1 - eps, {Rational(0)});
  b.add_transition(0, 0, 2, eps, {Rational(0)});
  b.add_transition(1, 0, 1, Rational(1, 2), {Rational(1)});
  b.add_transition(1, 0, 3, Rational(1, 2), {Rational(1)});
  b.add_transition(2, 0, 2, Rational(1), {Rational(5)});
  const auto mdp = b.build();
  const auto mdp_d = mdp.convert<double>();
  // (1 - 2^-100 rounds to 1 in double: the bound covers that through representation_error)
  REQUIRE(mdp_d.representation_error() > 0);
  HorizonOptions o;
  o.horizon = 100;
  const std::vector<int> policy = {0, 0, 0, -1};
  const auto x = evaluate_horizon(mdp, policy, std::vector<int>{0}, o);
  const auto h = evaluate_horizon(mdp_d, policy, std::vector<int>{0}, o);
  CAPTURE(h.certificate.message);
  CHECK(h.certificate.message.find("pruned mass") != std::string::npos);
  CHECK(h.certificate.message.find("early stop") != std::string::npos);
  CHECK(h.steps_computed < o.horizon);
  // G = sum_{t=1}^{99} (1 - eps) 2^{1-t} + 5 * 99 * eps = 2 (1 - eps)(1 - 2^-99) + 495 eps
  CHECK(x.component_return[0] == 2 * (1 - eps) * (1 - pow_r(Rational(1, 2), 99)) + 495 * eps);
  require_within(h, x);
}

TEST_CASE("horizon: Monte Carlo episodes agree within a Hoeffding band", "[horizon]") {
  // Tiny racetrack, pi*, H = 6, n = 200000 episodes from the simulator of the double model
  // (fixed seed). For a statistic X in [lo, hi] per episode, Hoeffding:
  //   P(|mean - E X| >= eps) <= 2 exp(-2 n eps^2 / (hi - lo)^2);
  // with eps = (hi - lo) sqrt(ln(2 / delta) / (2 n)) and delta = 2.5e-10 for each of the
  // four statistics (the termination indicator in [0, 1], min(T, H) in [0, 6], the collision
  // return in [-6, 0], the progress return in [-6 rmax, 6 rmax]), the probability of a false
  // failure is < 1e-9 (and the exact value differs from the double one by < 1e-12).
  const RacetrackWorld world(RacetrackOptions::tiny());
  const auto mdp = racetrack_mdp_double(world);
  std::vector<int> starts;
  for (const auto& st : world.start_states()) starts.push_back(world.encode(st));
  const auto policy = optimal_components(mdp).total.policy;
  const int H = 6;
  HorizonOptions o;
  o.horizon = H;
  const auto h = evaluate_horizon(mdp, policy, starts, o);
  double rmax = 0;
  for (std::int64_t e = 0; e < mdp.num_entries(); ++e)
    rmax = std::max(rmax, std::abs(mdp.reward(e, 0)));
  const Simulator<double> sim(mdp);
  auto g = derive_stream(20240611, 0, Purpose::kTest);
  const long n = 200000;
  double term = 0, steps = 0, ret0 = 0, ret1 = 0;
  for (long i = 0; i < n; ++i) {
    int s = Simulator<double>::sample_start(starts, g);
    int t = 0;
    for (; t < H && !sim.is_terminal(s); ++t) {
      const auto e = sim.sample(sim.pair(s, policy[s]), g);
      ret0 += sim.rewards(e)[0];
      ret1 += sim.rewards(e)[1];
      s = sim.next_state(e);
    }
    steps += t;
    term += sim.is_terminal(s) ? 1 : 0;
  }
  const double c = std::sqrt(std::log(2 / 2.5e-10) / (2.0 * n));
  CHECK(std::abs(term / n - h.termination_probability) <= c * 1);
  CHECK(std::abs(steps / n - h.expected_steps) <= c * H);
  CHECK(std::abs(ret1 / n - h.component_return[1]) <= c * H);
  CHECK(std::abs(ret0 / n - h.component_return[0]) <= c * 2 * H * rmax);
  CHECK(h.termination_probability > 0.01);  // the check is not vacuous
}

TEST_CASE("horizon: bad input is refused with InputError naming the field", "[horizon]") {
  const auto mdp = geometric_model(Rational(1));
  const auto mdp_d = mdp.convert<double>();
  const std::vector<int> policy = {0, 0, -1};
  const std::vector<std::pair<int, double>> start = {{0, 1.0}};
  using Catch::Matchers::Contains;
  auto bad = [&](HorizonOptions o, const std::string& what) {
    REQUIRE_THROWS_WITH(evaluate_horizon(mdp_d, policy, start, o), Contains(what));
  };
  HorizonOptions o;
  o.horizon = 0;
  bad(o, "HorizonOptions.horizon");
  o = {};
  o.tail_tolerance = -1;
  bad(o, "HorizonOptions.tail_tolerance");
  o.tail_tolerance = std::numeric_limits<double>::quiet_NaN();
  bad(o, "HorizonOptions.tail_tolerance");
  o = {};
  o.final_function_error = 0.5;
  bad(o, "HorizonOptions.final_function_error");
  o = {};
  o.final_state_functions = {{1.0, 2.0}};
  bad(o, "HorizonOptions.final_state_functions[0]: has 2 entries");
  o.final_state_functions = {{1.0, std::numeric_limits<double>::quiet_NaN(), 0.0}};
  bad(o, "HorizonOptions.final_state_functions[0][1]: not finite");
  o = {};
  o.exact_max_states = 0;
  bad(o, "HorizonOptions.exact_max_states");

  REQUIRE_THROWS_WITH(evaluate_horizon(mdp_d, {0, 0}, start), Contains("policy has 2 entries"));
  REQUIRE_THROWS_WITH(evaluate_horizon(mdp_d, {0, 7, -1}, start),
                      Contains("policy (s=1): action 7 out of range"));
  REQUIRE_THROWS_WITH(evaluate_horizon(mdp_d, {0, 1, -1}, start),
                      Contains("policy (s=1): action 1 (leave) is not available"));
  REQUIRE_THROWS_WITH(evaluate_horizon(mdp_d, {-1, 0, -1}, start),
                      Contains("policy (s=0): action -1 out of range"));
  REQUIRE_THROWS_WITH(evaluate_horizon(mdp_d, policy, std::vector<std::pair<int, double>>{}),
                      Contains("start: empty"));
  REQUIRE_THROWS_WITH(evaluate_horizon(mdp_d, policy, {{3, 1.0}}),
                      Contains("start[0]: state 3 out of range"));
  REQUIRE_THROWS_WITH(
      evaluate_horizon(mdp_d, policy, {{0, std::numeric_limits<double>::quiet_NaN()}}),
      Contains("start[0] (s=0): probability"));
  REQUIRE_THROWS_WITH(evaluate_horizon(mdp_d, policy, {{0, 1.0}, {1, 0.0}}),
                      Contains("start[1] (s=1): probability 0 not in (0, 1]"));
  REQUIRE_THROWS_WITH(evaluate_horizon(mdp_d, policy, {{0, 0.5}, {1, 0.4}}),
                      Contains("start: probabilities sum to 0.9"));
  REQUIRE_THROWS_WITH(evaluate_horizon(mdp_d, policy, {{0, 0.5}, {0, 0.5}}),
                      Contains("start[0] and start[1]: state 0 listed twice"));
  REQUIRE_THROWS_WITH(evaluate_horizon(mdp_d, policy, std::vector<int>{}),
                      Contains("uniform_start: empty"));
  // Rational: exact sum, both sources of final functions
  REQUIRE_THROWS_WITH(evaluate_horizon(mdp, policy,
                                       std::vector<std::pair<int, Rational>>{{0, Rational(1, 2)},
                                                                             {1, Rational(1, 3)}}),
                      Contains("start: probabilities sum to 5/6 (must be exactly 1)"));
  HorizonOptions of;
  of.final_state_functions = {kF};
  REQUIRE_THROWS_WITH(
      evaluate_horizon(mdp, policy, std::vector<std::pair<int, Rational>>{{0, Rational(1)}}, of,
                       {{Rational(0), Rational(0), Rational(0)}}),
      Contains("final state functions given twice"));
}

TEST_CASE("horizon: the exact evaluation refuses large models with status too_large", "[horizon]") {
  const auto mdp = geometric_model(Rational(1));
  HorizonOptions o;
  o.exact_max_states = 2;
  const auto x = evaluate_horizon(
      mdp, {0, 0, -1},
      std::vector<std::pair<int, Rational>>{{0, Rational(1, 2)}, {1, Rational(1, 2)}},
      o);  // 3 reachable
  CHECK(x.certificate.status == SolveStatus::too_large);
  CHECK(x.certificate.accuracy == Accuracy::none);
  CHECK_FALSE(x.certificate.has_values());
  CHECK(x.component_return.empty());
  CHECK(x.certificate.message.find("exact_max_states = 2") != std::string::npos);
}

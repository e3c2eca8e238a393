// The projected TD fixed point (solvers/td_fixed_point.hpp): a hand-derived case, the tabular
// identity (one-hot features: TD's fixed point is Q^pi itself), the Tsitsiklis-Van Roy bound
// over generated models, the refusals, and linear Sarsa(0) evaluation converging to theta*.
#include <rapidcheck.h>
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <cmath>

#include <cstdlib>
#include <iostream>

#include "qdecomp/learn/linear_evaluation.hpp"
#include "qdecomp/random/rng.hpp"
#include "qdecomp/solvers/td_fixed_point.hpp"
#include "qdecomp/worlds/random_mdp.hpp"
#include "support/random_models.hpp"

using namespace qdecomp;

namespace {

/// State 0: a0 pays 1 and ends with probability 1/2 (else back to 0), a1 pays 0 and ends.
DecomposedMdp<Rational> two_action_model(const Rational& gamma) {
  DecomposedMdpBuilder<Rational> b(2, 2, {"r"});
  b.set_gamma(gamma);
  b.set_terminal(1);
  b.add_transition(0, 0, 0, Rational(1, 2), {Rational(1)});
  b.add_transition(0, 0, 1, Rational(1, 2), {Rational(1)});
  b.add_transition(0, 1, 1, Rational(1), {Rational(0)});
  return b.build();
}

Policy<Rational> uniform_policy(const DecomposedMdp<Rational>& mdp) {
  Policy<Rational> p;
  p.offset.assign(mdp.num_states() + 1, 0);
  for (int s = 0; s < mdp.num_states(); ++s) {
    if (!mdp.is_terminal(s)) {
      const auto acts = mdp.available_actions(s);
      for (int a : acts) {
        p.action.push_back(a);
        p.probability.push_back(Rational(1, static_cast<int>(acts.size())));
      }
    }
    p.offset[s + 1] = static_cast<std::int64_t>(p.action.size());
  }
  return p;
}

template <class Scalar>
FeatureMatrix<Scalar> constant_feature(const DecomposedMdp<Scalar>& mdp) {
  FeatureMatrix<Scalar> phi;
  phi.num_features = 1;
  phi.values.assign(mdp.num_pairs(), Scalar(0));
  for (int s = 0; s < mdp.num_states(); ++s)
    if (!mdp.is_terminal(s))
      for (int a : mdp.available_actions(s)) phi.values[mdp.pair(s, a)] = Scalar(1);
  return phi;
}

}  // namespace

TEST_CASE("td fixed point: a hand-derived case - visits and discounted weightings",
          "[solvers][td]") {
  // pi uniform, phi = 1. Visits: P_pi(0 -> 0) = 1/4, rho(0) = 1/(1 - 1/4) = 4/3, d = (2/3, 2/3).
  // m(a0) = P(0|a0) * 1 = 1/2, m(a1) = 0. gamma = 1: A = 2/3 (1 - 1/2) + 2/3 (1 - 0) = 1,
  // b = 2/3 * 1 + 2/3 * 0 = 2/3, theta = 2/3. Q^pi: V = 1/2 (1 + V/2) -> V = 2/3, Q(a0) = 1 +
  // V/2 = 4/3, Q(a1) = 0; the D-projection on the constants is their d-mean 2/3; every
  // distance is 2/3 (rms and max).
  {
    const auto mdp = two_action_model(Rational(1));
    const auto td = td_fixed_point(mdp, uniform_policy(mdp), constant_feature(mdp));
    REQUIRE(td.certificate.status == SolveStatus::converged);
    CHECK(td.certificate.accuracy == Accuracy::exact);
    CHECK(td.weighting == "visits");
    CHECK(td.state_weight[0] == Rational(4, 3));
    CHECK(td.pair_weight[mdp.pair(0, 0)] == Rational(2, 3));
    CHECK(td.theta == std::vector<Rational>{Rational(2, 3)});
    CHECK(td.policy_values.Q(0, 0, 0) == Rational(4, 3));
    CHECK(td.q_projection[mdp.pair(0, 1)] == Rational(2, 3));
    CHECK(td.td_bias[0].rms == Approx(2.0 / 3).epsilon(1e-15));
    CHECK(td.floor[0].max == Approx(2.0 / 3).epsilon(1e-15));
  }
  // Discounted, gamma = 1/2: rho = 1/(1 - gamma/4) = 8/7, d = 4/7 each; m as above; A = 4/7 (1 -
  // 1/4) + 4/7 = 1, b = 4/7, theta = 4/7; V = 1/2 (1 + V/4) -> V = 4/7, Q(a0) = 8/7.
  {
    const auto mdp = two_action_model(Rational(1, 2));
    TdFixedPointOptions o;
    o.weighting = TdWeighting::discounted;
    const auto td = td_fixed_point(mdp, uniform_policy(mdp), constant_feature(mdp), o);
    REQUIRE(td.certificate.status == SolveStatus::converged);
    CHECK(td.state_weight[0] == Rational(8, 7));
    CHECK(td.theta == std::vector<Rational>{Rational(4, 7)});
    CHECK(td.policy_values.Q(0, 0, 0) == Rational(8, 7));
    // double agrees
    const auto md = mdp.convert<double>();
    const auto tdd =
        td_fixed_point(md, epsilon_soft(md, Policy<double>::deterministic(md, {0, -1}), 1.0),
                       constant_feature(md), o);
    REQUIRE(tdd.certificate.status == SolveStatus::converged);
    CHECK(tdd.certificate.accuracy == Accuracy::estimated);
    CHECK(tdd.theta[0] == Approx(4.0 / 7).epsilon(1e-14));
    CHECK(tdd.residual <= 1e-15);
  }
}

TEST_CASE("td fixed point: one-hot features - the fixed point is Q^pi itself",
          "[solvers][td][property]") {
  rc::prop("tabular", [] {
    const auto mdp = *qdecomp::testing::gen_model(true, 4);
    // every state reachable (default start: all), every action taken: epsilon-soft pi
    const auto pi = epsilon_soft(mdp, *qdecomp::testing::gen_policy(mdp), Rational(1, 3));
    FeatureMatrix<Rational> phi;
    std::vector<std::int64_t> pairs;
    for (int s = 0; s < mdp.num_states(); ++s)
      if (!mdp.is_terminal(s))
        for (int a : mdp.available_actions(s)) pairs.push_back(mdp.pair(s, a));
    phi.num_features = static_cast<int>(pairs.size());
    phi.values.assign(mdp.num_pairs() * phi.num_features, Rational(0));
    for (std::size_t f = 0; f < pairs.size(); ++f)
      phi.values[pairs[f] * phi.num_features + static_cast<std::int64_t>(f)] = Rational(1);
    TdFixedPointOptions o;
    o.weighting = mdp.gamma() < 1 && *rc::gen::arbitrary<bool>() ? TdWeighting::discounted
                                                                 : TdWeighting::visits;
    const auto td = td_fixed_point(mdp, pi, phi, o);
    if (td.certificate.status == SolveStatus::improper_policy) {
      // visits are infinite only if pi does not terminate: then its evaluation at gamma = 1
      // fails too, or gamma < 1 and some reachable closed class has no terminal state
      RC_ASSERT(o.weighting == TdWeighting::visits);
      RC_TAG("pi does not terminate");
      return;
    }
    RC_ASSERT(td.certificate.status == SolveStatus::converged);
    for (int j = 0; j < mdp.num_components(); ++j)
      for (auto p : pairs) {
        const int s = static_cast<int>(p / mdp.num_actions()),
                  a = static_cast<int>(p % mdp.num_actions());
        RC_ASSERT(td.q_td[j * mdp.num_pairs() + p] == td.policy_values.Q(j, s, a));
        RC_ASSERT(td.q_projection[j * mdp.num_pairs() + p] == td.policy_values.Q(j, s, a));
      }
    for (const auto& x : td.td_bias) RC_ASSERT(x.rms == 0.0);
  });
}

TEST_CASE("td fixed point: within the Tsitsiklis-Van Roy bound of the projection floor",
          "[solvers][td][property]") {
  // With the visits weighting, sum_{s,a} d(s,a) P(s'|s,a) pi(a'|s') <= d(s',a') (rho^T P_pi =
  // rho^T - mu_0^T), so ||P_pi x||_D <= ||x||_D and the projected Bellman operator is a
  // gamma-contraction in the D-norm; hence (Tsitsiklis & Van Roy 1997, Thm. 1; Pythagoras in the
  // D-norm) ||Phi theta - Q^pi||_D <= ||Pi_D Q^pi - Q^pi||_D / sqrt(1 - gamma^2). Decided in
  // double on exact rational inputs, with a relative slack of 1e-12 for the square roots.
  // (fixed size 100: rc::gen::inRange scales with RapidCheck's size, and size-0 models, which
  // never terminate, would be discarded until RapidCheck gives up)
  rc::prop("random features", [] {
    const auto mdp = *rc::gen::resize(100, qdecomp::testing::gen_model(true, 4));
    RC_PRE(mdp.gamma() < 1);
    const auto pi = epsilon_soft(mdp, *qdecomp::testing::gen_policy(mdp), Rational(1, 2));
    FeatureMatrix<Rational> phi;
    phi.num_features = *rc::gen::resize(100, rc::gen::inRange(1, 3));
    phi.values.assign(mdp.num_pairs() * phi.num_features, Rational(0));
    for (auto& v : phi.values)
      v = Rational(*rc::gen::resize(100, rc::gen::inRange(-3, 4)),
                   *rc::gen::resize(100, rc::gen::inRange(1, 3)));
    for (auto& v : phi.values) v.canonicalize();
    const auto td = td_fixed_point(mdp, pi, phi);
    // singular features or a policy that never ends: discarded
    RC_PRE(td.certificate.status == SolveStatus::converged);
    RC_TAG(phi.num_features == 1 ? "one feature" : "two features");
    const double g = to_double_nearest(mdp.gamma());
    for (int j = 0; j < mdp.num_components(); ++j)
      RC_ASSERT(td.td_bias[j].rms <= td.floor[j].rms / std::sqrt(1 - g * g) * (1 + 1e-12) + 1e-300);
    for (int j = 0; j < mdp.num_components(); ++j)
      RC_ASSERT(td.floor[j].rms <= td.td_bias[j].rms * (1 + 1e-12));
    RC_CLASSIFY(td.td_bias[0].rms > td.floor[0].rms * (1 + 1e-9), "TD fixed point != projection");
  });
}

TEST_CASE("td fixed point: refusals name the problem", "[solvers][td]") {
  const auto mdp = two_action_model(Rational(1));
  // a deterministic policy never takes a1: its feature is not determined
  FeatureMatrix<Rational> phi;
  phi.num_features = 2;
  phi.values.assign(mdp.num_pairs() * 2, Rational(0));
  phi.values[mdp.pair(0, 0) * 2 + 0] = 1;
  phi.values[mdp.pair(0, 1) * 2 + 1] = 1;
  const auto det = Policy<Rational>::deterministic(mdp, {0, -1});
  const auto td = td_fixed_point(mdp, det, phi);
  CHECK(td.certificate.status == SolveStatus::singular);
  CHECK_THAT(td.certificate.message, Catch::Contains("exploring policy"));
  CHECK(td_fixed_point(mdp, epsilon_soft(mdp, det, Rational(1, 10)), phi).certificate.status ==
        SolveStatus::converged);
  // a policy that never ends: infinite visits
  DecomposedMdpBuilder<Rational> b(2, 1, {"r"});
  b.set_gamma(Rational(1, 2));
  b.set_terminal(1);
  b.add_transition(0, 0, 0, Rational(1), {Rational(1)});
  const auto loop = b.build();
  const auto one = constant_feature(loop);
  const auto pl = Policy<Rational>::deterministic(loop, {0, -1});
  CHECK(td_fixed_point(loop, pl, one).certificate.status == SolveStatus::improper_policy);
  TdFixedPointOptions o;
  o.weighting = TdWeighting::discounted;
  const auto disc = td_fixed_point(loop, pl, one, o);
  REQUIRE(disc.certificate.status == SolveStatus::converged);
  CHECK(disc.theta[0] == Rational(2));  // Q = 1 / (1 - 1/2)
  FeatureMatrix<Rational> bad;
  bad.num_features = 1;
  CHECK_THROWS_WITH(td_fixed_point(mdp, det, bad), Catch::Contains("features"));
  CHECK_THROWS_WITH(epsilon_soft(mdp, det, Rational(3, 2)), Catch::Contains("epsilon"));
}

// Linear Sarsa(0) evaluation (learn/linear_evaluation.hpp) converges to theta*, not to the
// projection weights. Model: random_mdp(S = 6 with 1 terminal, A = 2, k = 2, K = 2, gamma =
// 9/10, seed 3), pi uniform, phi(s, a) = (1, s/5, a). R = 30 runs of N = 4e5 steps (alpha0 =
// 0.05, decay 1000, omega 0.8). Check per weight: |mean - theta*| <= b + t s/sqrt(R), t = 10
// (P(|T_29| > 10) = 6.6e-11; 6 weights: < 4e-10), b = 0.009 the stated accuracy of the finite-
// time bias after N steps, calibrated as 3 times the largest |mean - theta*| over root seeds
// 12345 and 777 (R = 100, `QDECOMP_TD_CALIBRATION=1 build/tests/qdecomp_tests "td fixed point:
// linear*"`: 0.00072 and 0.0029). Power: the projection's weights w (the
// best D-norm fit of Q^pi) differ from theta* by more than twice the band at some weight, so a
// learner converging to w fails.
TEST_CASE("td fixed point: linear Sarsa(0) evaluation converges to theta*",
          "[solvers][td][learn]") {
  RandomMdpOptions ro;
  ro.states = 6;
  ro.actions = 2;
  ro.successors = 2;
  ro.components = 2;
  ro.seed = 3;
  ro.gamma = Rational(9, 10);
  ro.terminal_states = 1;
  const auto exact = random_mdp(ro);
  const auto pi = uniform_policy(exact);
  FeatureMatrix<Rational> phi;
  phi.num_features = 3;
  phi.values.assign(exact.num_pairs() * 3, Rational(0));
  for (int s = 0; s < exact.num_states(); ++s)
    if (!exact.is_terminal(s))
      for (int a : exact.available_actions(s)) {
        const auto p = exact.pair(s, a);
        phi.values[p * 3 + 0] = 1;
        phi.values[p * 3 + 1] = Rational(s, 5);
        phi.values[p * 3 + 2] = a;
      }
  const auto td = td_fixed_point(exact, pi, phi);
  REQUIRE(td.certificate.status == SolveStatus::converged);
  const auto mdp = exact.convert<double>();
  const auto pid = policy_to_double(pi);
  std::vector<double> features;
  for (const auto& v : phi.values) features.push_back(to_double_nearest(v));
  learn::Simulator<double> sim(mdp);
  const bool calibrate = std::getenv("QDECOMP_TD_CALIBRATION") != nullptr;
  constexpr double kBias = 0.009;
  const int R = calibrate ? 100 : 30;
  for (std::uint64_t root :
       calibrate ? std::vector<std::uint64_t>{12345, 777} : std::vector<std::uint64_t>{2003}) {
    std::vector<std::vector<double>> thetas;
    for (int r = 0; r < R; ++r) {
      learn::LinearEvaluationOptions o;
      o.alpha0 = 0.05;
      o.omega = 0.8;
      learn::LinearSarsaEvaluation learner(sim, pid, features, 3, o, root, r);
      learner.run(400000);
      thetas.push_back(learner.theta());
    }
    double worst = 0, separation = 0;
    for (std::size_t i = 0; i < td.theta.size(); ++i) {
      double mean = 0, ss = 0;
      for (const auto& t : thetas) mean += t[i];
      mean /= R;
      for (const auto& t : thetas) ss += (t[i] - mean) * (t[i] - mean);
      const double se = std::sqrt(ss / (R - 1) / R);
      const double want = to_double_nearest(td.theta[i]);
      worst = std::max(worst, std::fabs(mean - want));
      INFO("weight " << i << ": mean " << mean << " se " << se << " theta* " << want);
      if (!calibrate) CHECK(std::fabs(mean - want) <= kBias + 10 * se);
      separation =
          std::max(separation, std::fabs(want - to_double_nearest(td.projection_weights[i])) -
                                   2 * (kBias + 10 * se));
    }
    CHECK(separation > 0);  // power: a learner converging to w would fail
    if (calibrate)
      std::cerr << "td calibration root " << root << ": largest |mean - theta*| " << worst << "\n";
  }
}

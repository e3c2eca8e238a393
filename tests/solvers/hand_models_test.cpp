// Small models whose exact answers were derived by hand (derivations in the comments), compared
// with == in exact mode and within the certificate in double.
#include <catch2/catch.hpp>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/references.hpp"
#include "support/random_models.hpp"

using namespace qdecomp;
using qdecomp::testing::within;

namespace {

// "Illusion of control" in two states. s0 non-terminal, T terminal, gamma = 1/2.
//   a0 (stay): s0 -> s0, reward (1, 0);   a1 (leave): s0 -> T, reward (0, 3).
// Total: V*(s0) = max(3, 1 + V*/2); staying forever is worth 2 < 3, so pi*(s0) = a1, V* = 3,
//   Q*(s0,a0) = 1 + 3/2 = 5/2, Q*(s0,a1) = 3.
// Q*_j under pi* (leave): V*_1 = 0, V*_2 = 3; Q*_1(a0) = 1 + 0 = 1, Q*_1(a1) = 0;
//   Q*_2(a0) = 0 + 3/2 = 3/2, Q*_2(a1) = 3. (sums 5/2 and 3.)
// Selfish: V~_1 = max(1 + V~_1/2, 0) = 2 so Q~_1 = (2, 0); V~_2 = max(V~_2/2, 3) = 3 so
//   Q~_2 = (3/2, 3). Sums: a0 7/2 > a1 3, so pi~(s0) = a0 (stay forever): V^{pi~} = (2, 0),
//   total 2, loss 3 - 2 = 1.
DecomposedMdp<Rational> illusion_model() {
  DecomposedMdpBuilder<Rational> b(2, 2, {"first", "second"});
  b.set_gamma(Rational(1, 2)).set_terminal(1).set_action_names({"stay", "leave"});
  b.add_transition(0, 0, 0, Rational(1), {Rational(1), Rational(0)});
  b.add_transition(0, 1, 1, Rational(1), {Rational(0), Rational(3)});
  return b.build();
}

// A stochastic two-state chain for evaluation, gamma = 9/10, one component.
//   s0 --a0--> s0 w.p. 1/3 (reward 1), s1 w.p. 2/3 (reward 0); s1 --a0--> T w.p. 1 (reward 6).
// V(s1) = 6; V(s0) = 1/3 (1 + 9/10 V(s0)) + 2/3 (9/10 * 6) = 1/3 + 3/10 V(s0) + 18/5
//   => (7/10) V(s0) = 59/15 => V(s0) = 118/21.
DecomposedMdp<Rational> chain_model() {
  DecomposedMdpBuilder<Rational> b(3, 1, {"r"});
  b.set_gamma(Rational(9, 10)).set_terminal(2);
  b.add_transition(0, 0, 0, Rational(1, 3), {Rational(1)});
  b.add_transition(0, 0, 1, Rational(2, 3), {Rational(0)});
  b.add_transition(1, 0, 2, Rational(1), {Rational(6)});
  return b.build();
}

// gamma = 1 with an improper policy: s0 --loop--> s0 (reward 0), s0 --exit--> T (reward -1).
DecomposedMdp<Rational> loop_model() {
  DecomposedMdpBuilder<Rational> b(2, 2, {"r"});
  b.set_gamma(Rational(1)).set_terminal(1).set_action_names({"loop", "exit"});
  b.add_transition(0, 0, 0, Rational(1), {Rational(0)});
  b.add_transition(0, 1, 1, Rational(1), {Rational(-1)});
  return b.build();
}

// gamma = 1, one cost component, a negative model with a zero-reward loop and a negative one.
//   s0: wait -> s0 (0); go -> s1 (-1).   s1: wait -> s1 (-1); exit -> T (-2).
// Waiting at s0 forever earns 0, the most possible: V*(s0) = 0, Q*(s0, go) = -1 + V*(s1).
// At s1 waiting costs 1 per step forever (-infinity), so exit: V*(s1) = -2, Q*(s1, wait) = -3,
// Q*(s0, go) = -3. (The best *proper* policy would give V(s0) = -3: go, then exit.)
DecomposedMdp<Rational> negative_model() {
  DecomposedMdpBuilder<Rational> b(3, 2, {"cost"});
  b.set_gamma(Rational(1)).set_terminal(2).set_action_names({"wait", "move"});
  b.add_transition(0, 0, 0, Rational(1), {Rational(0)});
  b.add_transition(0, 1, 1, Rational(1), {Rational(-1)});
  b.add_transition(1, 0, 1, Rational(1), {Rational(-1)});
  b.add_transition(1, 1, 2, Rational(1), {Rational(-2)});
  return b.build();
}

}  // namespace

TEST_CASE("gamma = 1 negative model: optimum over all policies - improper included",
          "[solvers][exact]") {
  const auto mdp = negative_model();
  const auto r = solve_optimal_total(mdp);
  REQUIRE(r.certificate.accuracy == Accuracy::exact);
  CHECK(r.v[0] == Rational(0));
  CHECK(r.v[1] == Rational(-2));
  CHECK(r.Q(0, 0) == Rational(0));
  CHECK(r.Q(0, 1) == Rational(-3));
  CHECK(r.Q(1, 0) == Rational(-3));
  CHECK(r.Q(1, 1) == Rational(-2));
  CHECK(r.policy == std::vector<int>{0, 1, -1});
  CHECK(r.ssp_certified);
  const auto d = solve_optimal_total(mdp.convert<double>());
  REQUIRE(d.certificate.accuracy == Accuracy::certified_bound);
  CHECK(d.policy == std::vector<int>{0, 1, -1});
  CHECK(within(d.Q(0, 1), Rational(-3), d.certificate.bound));
  CHECK(within(d.v[0], Rational(0), d.certificate.bound));
}

TEST_CASE("illusion of control: exact references by hand", "[solvers][exact]") {
  const auto mdp = illusion_model();
  const auto opt = optimal_components(mdp);
  REQUIRE(opt.certificate.accuracy == Accuracy::exact);
  CHECK(opt.total.v[0] == Rational(3));
  CHECK(opt.total.Q(0, 0) == Rational(5, 2));
  CHECK(opt.total.Q(0, 1) == Rational(3));
  CHECK(opt.total.policy[0] == 1);
  CHECK(opt.total.policy_certified_optimal);
  CHECK(opt.components.Q(0, 0, 0) == Rational(1));
  CHECK(opt.components.Q(0, 0, 1) == Rational(0));
  CHECK(opt.components.Q(1, 0, 0) == Rational(3, 2));
  CHECK(opt.components.Q(1, 0, 1) == Rational(3));

  const auto self = selfish_components(mdp);
  REQUIRE(self.certificate.accuracy == Accuracy::exact);
  CHECK(self.selfish[0].Q(0, 0) == Rational(2));
  CHECK(self.selfish[0].Q(0, 1) == Rational(0));
  CHECK(self.selfish[1].Q(0, 0) == Rational(3, 2));
  CHECK(self.selfish[1].Q(0, 1) == Rational(3));
  CHECK(self.policy[0] == 0);
  CHECK(self.policy_values.V(0, 0) == Rational(2));
  CHECK(self.policy_values.V(1, 0) == Rational(0));
  CHECK(self.loss[0] == Rational(1));
}

TEST_CASE("illusion of control: double solvers contain the exact values", "[solvers]") {
  const auto exact = illusion_model();
  const auto mdp = exact.convert<double>();
  {
    const OptimalMethod method =
        GENERATE(OptimalMethod::policy_iteration, OptimalMethod::value_iteration);
    INFO("method: " << to_string(method));
    OptimalOptions o;
    o.method = method;
    const auto opt = optimal_components(mdp, o);
    REQUIRE(opt.certificate.accuracy == Accuracy::certified_bound);
    CHECK(within(opt.total.v[0], Rational(3), opt.total.certificate.bound));
    CHECK(within(opt.total.Q(0, 0), Rational(5, 2), opt.total.certificate.bound));
    CHECK(within(opt.components.Q(1, 0, 0), Rational(3, 2), opt.components.certificate.bound));
    CHECK(opt.total.policy[0] == 1);
    const auto self = selfish_components(mdp, o);
    CHECK(within(self.selfish[0].Q(0, 0), Rational(2), self.selfish[0].certificate.bound));
    CHECK(self.policy[0] == 0);
    CHECK(within(self.loss[0], Rational(1), 4 * self.certificate.bound));
  }
}

TEST_CASE("stochastic chain evaluation by hand", "[solvers][exact]") {
  const auto mdp = chain_model();
  const auto pol = Policy<Rational>::deterministic(mdp, {0, 0, -1});
  const auto ev = evaluate_policy(mdp, pol);
  REQUIRE(ev.certificate.accuracy == Accuracy::exact);
  CHECK(ev.V(0, 0) == Rational(118, 21));
  CHECK(ev.V(0, 1) == Rational(6));
  CHECK(ev.V(0, 2) == Rational(0));
  const auto md = mdp.convert<double>();
  CHECK(md.representation_error() > 0);  // 1/3, 2/3 and 9/10 are not doubles
  {
    const LinearMethod method = GENERATE(LinearMethod::sparse_lu, LinearMethod::iterative);
    INFO("linear method: " << (method == LinearMethod::sparse_lu ? "sparse LU" : "iterative"));
    EvaluationOptions eo;
    eo.method = method;
    const auto evd = evaluate_policy(md, Policy<double>::deterministic(md, {0, 0, -1}), eo);
    REQUIRE(evd.certificate.accuracy == Accuracy::certified_bound);
    CHECK(evd.certificate.bound < 1e-9);
    CHECK(within(evd.V(0, 0), Rational(118, 21), evd.certificate.bound));
  }
}

TEST_CASE("gamma = 1: improper policies are reported - never valued", "[solvers]") {
  const auto mdp = loop_model();
  const auto loop = Policy<Rational>::deterministic(mdp, {0, -1});
  const auto ev = evaluate_policy(mdp, loop);
  CHECK(ev.certificate.status == SolveStatus::improper_policy);
  CHECK(ev.certificate.improper_states == std::vector<int>{0});
  CHECK(ev.v.empty());
  const auto evd =
      evaluate_policy(mdp.convert<double>(), Policy<double>::deterministic(mdp, {0, -1}));
  CHECK(evd.certificate.status == SolveStatus::improper_policy);
  CHECK(evd.v.empty());
  // All rewards are <= 0 and looping earns 0 forever: a "negative" model. V*(s0) = 0 exactly,
  // attained only by the improper policy (loop); Q*(s0, exit) = -1. The solver must find this
  // optimum over all policies, not the best proper one (-1).
  const auto opt = solve_optimal_total(mdp);
  REQUIRE(opt.certificate.accuracy == Accuracy::exact);
  CHECK(opt.v[0] == Rational(0));
  CHECK(opt.Q(0, 0) == Rational(0));
  CHECK(opt.Q(0, 1) == Rational(-1));
  CHECK(opt.policy[0] == 0);
  CHECK(opt.ssp_certified);
  const auto optd = solve_optimal_total(mdp.convert<double>());
  REQUIRE(optd.certificate.accuracy == Accuracy::certified_bound);
  CHECK(within(optd.Q(0, 1), Rational(-1), optd.certificate.bound));
  CHECK(optd.policy[0] == 0);
  // pi* is improper, so Q*_j cannot be evaluated: reported, never a number.
  const auto comps = optimal_components(mdp);
  CHECK(comps.components.certificate.status == SolveStatus::improper_policy);
}

// Unit tests of src/learn: simulator known answers, hand-computed updates of the four
// learners (exact rationals), truncation, schedules, bad options, reproducibility.
#include <catch2/catch.hpp>

#include <array>
#include <vector>

#include "qdecomp/learn/runner.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"
#include "qdecomp/worlds/random_mdp.hpp"

using namespace qdecomp;
using learn::Exploration;
using learn::hash_result;
using learn::Learner;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::method_name;
using learn::parse_method;
using learn::run_seeds;
using learn::RunSeedsOptions;
using learn::ScheduleUnit;
using learn::Simulator;
using learn::StepRecord;
using learn::StepSize;
using Q = Rational;

namespace {

/// A generator that returns given words (to pin the simulator's comparison).
struct Words {
  std::vector<std::uint64_t> w;
  std::size_t i = 0;
  std::uint64_t operator()() { return w.at(i++); }
};

/// The hand model. States 0, 1 non-terminal, 2 terminal; actions a0, a1; K = 2; gamma = 1/2;
/// deterministic transitions (so only the arbitrator decides the path):
///   (0,a0) -> 1, r = (1, 0)     (0,a1) -> 2, r = (0, 0)
///   (1,a0) -> 0, r = (2, -3)    (1,a1) -> 0, r = (-1, 2)
DecomposedMdp<Q> hand_model() {
  DecomposedMdpBuilder<Q> b(3, 2, {"d", "e"});
  b.set_gamma(Q(1, 2)).set_terminal(2);
  b.add_transition(0, 0, 1, Q(1), {Q(1), Q(0)});
  b.add_transition(0, 1, 2, Q(1), {Q(0), Q(0)});
  b.add_transition(1, 0, 0, Q(1), {Q(2), Q(-3)});
  b.add_transition(1, 1, 0, Q(1), {Q(-1), Q(2)});
  return b.build();
}

struct Step {
  int s, a, s2, a2;
  std::vector<Q> after;  // Q_t(s, a) after the update, t = 0..T-1
};

std::vector<Step> record(const DecomposedMdp<Q>& m, LearnMethod method, int steps) {
  Simulator<Q> sim(m);
  LearnerOptions<Q> o;
  o.method = method;
  o.exploration = Exploration<Q>::constant(Q(0));     // greedy: the path is the arbitrator's
  o.step_size = StepSize<Q>::visit_count(Q(1), 1.0);  // alpha = 1/n(s,a)
  o.start_states = {0};
  Learner<Q> L(sim, o, 1);
  std::vector<Step> out;
  L.run(steps, [&](const StepRecord<Q>& r) {
    out.push_back({r.state, r.action, r.next_state, r.next_action,
                   std::vector<Q>(r.q_after.begin(), r.q_after.end())});
  });
  return out;
}

}  // namespace

TEST_CASE("simulator: thresholds ceil(C 2^53) and the exact comparison", "[learn]") {
  DecomposedMdpBuilder<Q> b(3, 1, {"r"});
  b.set_gamma(Q(1, 2)).set_terminal(1).set_terminal(2);
  b.add_transition(0, 0, 1, Q(1, 3), {Q(0)});
  b.add_transition(0, 0, 2, Q(2, 3), {Q(1)});
  const auto m = b.build();
  // 2^53 / 3 = 3002399751580330.67, so T_0 = 3002399751580331; the last entry gets 2^53.
  const std::uint64_t t0 = 3002399751580331ULL;
  Simulator<Q> exact(m);
  Simulator<double> dbl(m.convert<double>());
  CHECK(exact.threshold(0) == t0);
  CHECK(exact.threshold(1) == (std::uint64_t{1} << 53));
  // double(1/3) * 2^53 = 3002399751580330.5: the same ceiling.
  CHECK(dbl.threshold(0) == t0);
  // k = word >> 11: k = T_0 - 1 is below 1/3 (entry 0), k = T_0 is not (entry 1).
  Words g{{(t0 - 1) << 11, t0 << 11, ~std::uint64_t{0}, 0}};
  CHECK(exact.sample(0, g) == 0);
  CHECK(exact.sample(0, g) == 1);
  CHECK(exact.sample(0, g) == 1);  // the largest draw
  CHECK(exact.sample(0, g) == 0);  // the smallest
  CHECK(exact.total_reward(1) == 1);
}

TEST_CASE("simulator: rational and double models take the same path", "[learn]") {
  // Exploration rate 1 (every action uniform from the exploration stream), so the path
  // depends on the simulator only; the double model is the rounded rational one.
  RandomMdpOptions ro;
  ro.states = 6;
  ro.actions = 3;
  ro.successors = 3;
  ro.components = 2;
  ro.seed = 5;
  ro.terminal_states = 1;
  const auto exact = random_mdp(ro);
  Simulator<Q> se(exact);
  Simulator<double> sd(exact.convert<double>());
  LearnerOptions<Q> oq;
  oq.exploration = Exploration<Q>::constant(Q(1));
  oq.step_size = StepSize<Q>::constant(Q(1, 2));
  oq.max_episode_steps = 7;
  LearnerOptions<double> od;
  od.exploration = Exploration<double>::constant(1.0);
  od.step_size = StepSize<double>::constant(0.5);
  od.max_episode_steps = 7;
  Learner<Q> lq(se, oq, 99);
  Learner<double> ld(sd, od, 99);
  std::vector<std::array<int, 3>> pq, pd;
  lq.run(3000, [&](const StepRecord<Q>& r) { pq.push_back({r.state, r.action, r.next_state}); });
  ld.run(3000, [&](const StepRecord<double>& r) {
    pd.push_back({r.state, r.action, r.next_state});
  });
  CHECK(pq == pd);
  CHECK(lq.episodes() == ld.episodes());
}

TEST_CASE("learners: hand-computed updates in exact rationals", "[learn]") {
  // Model: hand_model(); greedy arbitration (epsilon = 0), alpha = 1/n(s,a), Q = 0 initially,
  // start state 0. Ties go to the lowest index. Derivations (sums are over j for the local
  // learners' arbitrator):
  const auto m = hand_model();
  SECTION("local Q (eq. 2)") {
    // 0: s0 all 0 -> a0; -> s1, r = (1,0); alpha 1; boot max_a Q_j(1,.) = (0,0): Q(0,a0) = (1,0).
    //    Then a' at s1 (all 0) -> a0.
    // 1: s1,a0 -> s0, r = (2,-3); boot max_a Q_j(0,.) = (max(1,0), max(0,0)) = (1,0);
    //    Q(1,a0) = (2 + 1/2, -3) = (5/2, -3). a' at s0: sums (1, 0) -> a0.
    // 2: s0,a0 -> s1, r = (1,0), alpha 1/2. boot: Q_0 max(5/2, 0) = 5/2 (a0), Q_1 max(-3, 0) = 0
    //    (a1: each subagent its own max). targets (1 + 5/4, 0) = (9/4, 0);
    //    Q_0 = 1 + (9/4 - 1)/2 = 13/8, Q_1 = 0. a' at s1: sums (-1/2, 0) -> a1.
    // 3: s1,a1 -> s0, r = (-1,2), alpha 1; boot (max(13/8,0), max(0,0)) = (13/8, 0);
    //    Q(1,a1) = (-1 + 13/16, 2) = (-3/16, 2). a' at s0: sums (13/8, 0) -> a0.
    const auto st = record(m, LearnMethod::local_q, 4);
    REQUIRE(st.size() == 4);
    CHECK((st[0].s == 0 && st[0].a == 0 && st[0].s2 == 1 && st[0].a2 == 0));
    CHECK(st[0].after == std::vector<Q>{1, 0});
    CHECK(st[1].after == std::vector<Q>{Q(5, 2), -3});
    CHECK((st[2].s == 0 && st[2].a == 0 && st[2].a2 == 1));
    CHECK(st[2].after == std::vector<Q>{Q(13, 8), 0});
    CHECK((st[3].s == 1 && st[3].a == 1 && st[3].s2 == 0 && st[3].a2 == 0));
    CHECK(st[3].after == std::vector<Q>{Q(-3, 16), 2});
  }
  SECTION("local Sarsa (eq. 5)") {
    // a' is chosen before the update, with the old values, and every subagent bootstraps on it.
    // 0: s0 -> a0; s1, r = (1,0); a' at s1 (all 0) -> a0; Q(0,a0) = (1 + 0, 0) = (1, 0).
    // 1: s1,a0 -> s0, r = (2,-3); a' at s0: sums (1, 0) -> a0; Q(1,a0) = (2 + 1/2, -3 + 0).
    // 2: s0,a0 -> s1, r = (1,0); a' at s1: sums (5/2 - 3, 0) = (-1/2, 0) -> a1; alpha 1/2;
    //    boot Q_j(1,a1) = (0,0); targets (1, 0); Q(0,a0) = (1 + 0, 0) = (1, 0).
    // 3: s1,a1 -> s0, r = (-1,2); a' at s0: sums (1, 0) -> a0; alpha 1;
    //    Q(1,a1) = (-1 + 1/2, 2 + 0) = (-1/2, 2).
    const auto st = record(m, LearnMethod::local_sarsa, 4);
    REQUIRE(st.size() == 4);
    CHECK(st[0].after == std::vector<Q>{1, 0});
    CHECK(st[1].after == std::vector<Q>{Q(5, 2), -3});
    CHECK(st[2].a2 == 1);
    CHECK(st[2].after == std::vector<Q>{1, 0});
    CHECK((st[3].s == 1 && st[3].a == 1 && st[3].a2 == 0));
    CHECK(st[3].after == std::vector<Q>{Q(-1, 2), 2});
  }
  SECTION("global Q") {
    // One table on r = r_0 + r_1: (0,a0) 1, (1,a0) -1, (1,a1) 1.
    // 0: a0; -> s1, r 1; boot max(0,0) = 0; Q(0,a0) = 1. a' at s1 -> a0 (tie).
    // 1: s1,a0 -> s0, r -1; boot max(1, 0) = 1; Q(1,a0) = -1 + 1/2 = -1/2. a' -> a0.
    // 2: s0,a0 -> s1, r 1, alpha 1/2; boot max(-1/2, 0) = 0; target 1; Q(0,a0) = 1. a' -> a1.
    // 3: s1,a1 -> s0, r 1, alpha 1; boot max(1, 0) = 1; Q(1,a1) = 1 + 1/2 = 3/2.
    const auto st = record(m, LearnMethod::global_q, 4);
    REQUIRE(st.size() == 4);
    CHECK(st[0].after == std::vector<Q>{1});
    CHECK(st[1].after == std::vector<Q>{Q(-1, 2)});
    CHECK(st[2].after == std::vector<Q>{1});
    CHECK(st[2].a2 == 1);
    CHECK(st[3].after == std::vector<Q>{Q(3, 2)});
  }
  SECTION("global Sarsa (eq. 6): equals the sum of local Sarsa here, not of local Q") {
    // 0: Q(0,a0) = 1; 1: a' at s0 -> a0, Q(1,a0) = -1 + 1/2 = -1/2;
    // 2: a' at s1 -> a1 (0 > -1/2), boot Q(1,a1) = 0, target 1, Q(0,a0) = 1;
    // 3: a' -> a0, Q(1,a1) = 1 + 1/2 * 1 = 3/2 (= -1/2 + 2 from local Sarsa; local Q has
    //    13/8 + 0 at (0,a0) instead of 1: the illusion of control).
    const auto st = record(m, LearnMethod::global_sarsa, 4);
    REQUIRE(st.size() == 4);
    CHECK(st[0].after == std::vector<Q>{1});
    CHECK(st[1].after == std::vector<Q>{Q(-1, 2)});
    CHECK(st[2].after == std::vector<Q>{1});
    CHECK(st[3].after == std::vector<Q>{Q(3, 2)});
  }
}

TEST_CASE("learners: terminal bootstrap 0 - truncation bootstraps through unless asked",
          "[learn]") {
  // One state s0 with a self loop, r = (1, 2), gamma = 1/2, initial Q = 1, alpha = 1/2,
  // max_episode_steps = 1 (every step is a truncation).
  DecomposedMdpBuilder<Q> b(1, 1, {"d", "e"});
  b.set_gamma(Q(1, 2));
  b.add_transition(0, 0, 0, Q(1), {Q(1), Q(2)});
  const auto m = b.build();
  Simulator<Q> sim(m);
  LearnerOptions<Q> o;
  o.step_size = StepSize<Q>::constant(Q(1, 2));
  o.exploration = Exploration<Q>::constant(Q(0));
  o.initial_q = 1;
  o.max_episode_steps = 1;
  for (LearnMethod method : {LearnMethod::local_q, LearnMethod::local_sarsa}) {
    o.method = method;
    o.truncation_bootstraps = true;
    // target_j = r_j + 1/2 * 1: Q_0 = 1 + (3/2 - 1)/2 = 5/4, Q_1 = 1 + (5/2 - 1)/2 = 7/4.
    Learner<Q> a(sim, o, 3);
    a.run(1);
    CHECK(a.Q(0, 0, 0) == Q(5, 4));
    CHECK(a.Q(1, 0, 0) == Q(7, 4));
    CHECK(a.episodes() == 1);
    // As terminal: target_j = r_j: Q_0 = 1 + 0 = 1, Q_1 = 1 + (2 - 1)/2 = 3/2.
    o.truncation_bootstraps = false;
    Learner<Q> c(sim, o, 3);
    c.run(1);
    CHECK(c.Q(0, 0, 0) == 1);
    CHECK(c.Q(1, 0, 0) == Q(3, 2));
  }
  // Global: table starts at K * 1 = 2; target 3 + 2/2 = 4; Q = 2 + (4 - 2)/2 = 3 = 5/4 + 7/4.
  o.method = LearnMethod::global_sarsa;
  o.truncation_bootstraps = true;
  Learner<Q> g(sim, o, 3);
  g.run(1);
  CHECK(g.Q(0, 0, 0) == 3);
  // Terminal: dollars-euros Left from s0 at epsilon = 0 reaches S_L: target r = (1, 0) with no
  // bootstrap; alpha = 1, so Q(s0, Left) = (1, 0) exactly, and the episode ends.
  DollarsEurosOptions dopt;
  dopt.epsilon = 0;
  Simulator<Q> de(dollars_euros_mdp(dopt));
  LearnerOptions<Q> od;
  od.method = LearnMethod::local_q;
  od.exploration = Exploration<Q>::constant(Q(0));
  od.initial_q = 5;  // Left is the lowest index among equal sums
  Learner<Q> l(de, od, 4);
  l.run(1, [](const StepRecord<Q>& r) {
    CHECK(r.terminal);
    CHECK(r.next_action == -1);
  });
  CHECK(l.Q(0, kDollarsEurosS0, kDollarsEurosLeft) == 1);
  CHECK(l.Q(1, kDollarsEurosS0, kDollarsEurosLeft) == 0);
  CHECK(l.episodes() == 1);
}

TEST_CASE("schedules: values", "[learn]") {
  const auto lin = StepSize<Q>::linear(Q(1, 2), Q(1, 10), 4, ScheduleUnit::steps);
  CHECK(lin.at(1, 0, 0) == Q(1, 2));
  CHECK(lin.at(1, 0, 2) == Q(3, 10));  // 1/2 + (1/10 - 1/2) * 2/4
  CHECK(lin.at(1, 0, 4) == Q(1, 10));
  CHECK(lin.at(1, 0, 99) == Q(1, 10));
  CHECK(StepSize<Q>::visit_count(Q(1, 2)).at(5, 0, 0) == Q(1, 10));
  CHECK(StepSize<double>::visit_count(1.0, 0.5 + 0.25).at(16, 0, 0) == 0.125);
  CHECK(Exploration<Q>::glie(Q(2)).at(0, 0, 0) == 1);
  CHECK(Exploration<Q>::glie(Q(2)).at(6, 0, 0) == Q(1, 4));
  CHECK(Exploration<double>::linear(1.0, 0.0, 10).at(0, 5, 0) == 0.5);
}

TEST_CASE("bad options are refused with the field named", "[learn]") {
  auto msg = [](auto&& f) {
    try {
      f();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  using Catch::Matchers::Contains;
  LearnerOptions<double> o;
  o.step_size = StepSize<double>::constant(0.0);
  CHECK_THAT(msg([&] { o.validate(); }), Contains("LearnerOptions.step_size.value"));
  o.step_size = StepSize<double>::constant(1.5);
  CHECK_THAT(msg([&] { o.validate(); }), Contains("not in (0, 1]"));
  o.step_size = StepSize<double>::constant(std::nan(""));
  CHECK_THAT(msg([&] { o.validate(); }), Contains("LearnerOptions.step_size.value"));
  o.step_size = StepSize<double>::visit_count(1.0, 0.5);
  CHECK_THAT(msg([&] { o.validate(); }), Contains("LearnerOptions.step_size.omega"));
  o.step_size = StepSize<double>::visit_count(1.0, std::nan(""));
  CHECK_THAT(msg([&] { o.validate(); }), Contains("omega"));
  o.step_size = StepSize<double>::visit_count(2.0, 1.0);
  CHECK_THAT(msg([&] { o.validate(); }), Contains("LearnerOptions.step_size.c"));
  o.step_size = StepSize<double>::linear(0.5, 0.1, 0);
  CHECK_THAT(msg([&] { o.validate(); }), Contains("LearnerOptions.step_size.over"));
  o.step_size = StepSize<double>::visit_count();
  o.exploration = Exploration<double>::constant(-0.1);
  CHECK_THAT(msg([&] { o.validate(); }), Contains("LearnerOptions.exploration.value"));
  o.exploration = Exploration<double>::linear(1.0, std::nan(""), 10);
  CHECK_THAT(msg([&] { o.validate(); }), Contains("LearnerOptions.exploration.to"));
  o.exploration = Exploration<double>::glie(0.0);
  CHECK_THAT(msg([&] { o.validate(); }), Contains("LearnerOptions.exploration.c"));
  o.exploration = Exploration<double>::glie();
  o.initial_q = std::numeric_limits<double>::infinity();
  CHECK_THAT(msg([&] { o.validate(); }), Contains("LearnerOptions.initial_q"));
  o.initial_q = 0;
  o.max_episode_steps = -1;
  CHECK_THAT(msg([&] { o.validate(); }), Contains("LearnerOptions.max_episode_steps"));
  o.max_episode_steps = 0;
  CHECK(msg([&] { o.validate(); }) == "no error");
  // Against a model: start states.
  Simulator<double> de(dollars_euros_mdp().convert<double>());
  o.start_states = {kDollarsEurosSU};
  CHECK_THAT(msg([&] { Learner<double>(de, o, 1); }), Contains("LearnerOptions.start_states[0]"));
  o.start_states = {0, 7};
  CHECK_THAT(msg([&] { Learner<double>(de, o, 1); }),
             Contains("start_states[1]: state 7 out of range"));
  // Exact mode refuses irrational step sizes.
  LearnerOptions<Q> oq;
  oq.step_size = StepSize<Q>::visit_count(Q(1), 0.8);
  CHECK_THAT(msg([&] { oq.validate(); }), Contains("must be 1 in exact (rational) mode"));
  // Methods by name; runner options.
  CHECK(parse_method("local-sarsa") == LearnMethod::local_sarsa);
  CHECK_THAT(msg([] { parse_method("local-td"); }), Contains("unknown method 'local-td'"));
  RunSeedsOptions r;
  r.steps = 10;
  r.runs = 0;
  CHECK_THAT(msg([&] { r.validate(); }), Contains("RunSeedsOptions.runs"));
  r.runs = 1;
  r.threads = 0;
  CHECK_THAT(msg([&] { r.validate(); }), Contains("RunSeedsOptions.threads"));
  r.threads = 1;
  r.steps = 0;
  CHECK_THAT(msg([&] { r.validate(); }), Contains("RunSeedsOptions.steps"));
}

TEST_CASE("multi-seed runs: bitwise the same on 1 and 2 threads - in run order", "[learn]") {
  RandomMdpOptions ro;
  ro.states = 50;
  ro.actions = 4;
  ro.successors = 3;
  ro.components = 2;
  ro.seed = 11;
  ro.terminal_states = 3;
  const auto mdp = random_mdp_double(ro);
  Simulator<double> sim(mdp);
  for (LearnMethod method : {LearnMethod::local_q, LearnMethod::local_sarsa, LearnMethod::global_q,
                             LearnMethod::global_sarsa}) {
    LearnerOptions<double> o;
    o.method = method;
    o.step_size = StepSize<double>::visit_count(1.0, 0.8);
    o.exploration = Exploration<double>::glie(10.0);
    o.max_episode_steps = 40;
    RunSeedsOptions r;
    r.runs = 7;
    r.steps = 20000;
    r.threads = 1;
    const auto one = run_seeds(sim, o, 2003, r);
    r.threads = 2;
    const auto two = run_seeds(sim, o, 2003, r);
    REQUIRE(one.size() == 7);
    for (int i = 0; i < 7; ++i) {
      INFO(method_name(method) << " run " << i);
      CHECK(one[i].run == static_cast<std::uint64_t>(i));
      CHECK(hash_result(one[i]) == hash_result(two[i]));
      // Run i is the single learner (2003, i).
      Learner<double> single(sim, o, 2003, i);
      single.run(20000);
      CHECK(hash_result(single.result()) == hash_result(one[i]));
    }
    CHECK(hash_result(one[0]) != hash_result(one[1]));
  }
  // Exact mode too.
  Simulator<Q> de(dollars_euros_mdp());
  LearnerOptions<Q> oq;
  RunSeedsOptions r;
  r.runs = 3;
  r.steps = 300;
  const auto a = run_seeds(de, oq, 5, r);
  r.threads = 2;
  const auto b = run_seeds(de, oq, 5, r);
  for (int i = 0; i < 3; ++i) CHECK(hash_result(a[i]) == hash_result(b[i]));
}

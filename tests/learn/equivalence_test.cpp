// "Local Sarsa is global Sarsa in algebraic disguise" (paper Section 3.2.1): with equal step
// sizes and the same random streams, sum_j Q_j of local Sarsa equals the global Sarsa table
// at every step. Exactly in rationals (RapidCheck over random small models); within a derived
// rounding bound in double.
#include <rapidcheck.h>
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "learn/learn_support.hpp"
#include "qdecomp/learn/learner.hpp"
#include "support/random_models.hpp"

using namespace qdecomp;
using learn::Exploration;
using learn::Learner;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::Simulator;
using learn::StepRecord;
using learn::StepSize;
using qdecomp::testing::gen_model;

TEST_CASE("local Sarsa = global Sarsa at every step - exactly", "[learn][property]") {
  rc::prop("rationals", [] {
    const auto mdp = *gen_model(false, 4);
    Simulator<Rational> sim(mdp);
    LearnerOptions<Rational> o;
    if (*rc::gen::arbitrary<bool>()) {
      const int d = *rc::gen::inRange(1, 6);
      o.step_size = StepSize<Rational>::constant(Rational(*rc::gen::inRange(1, d + 1), d));
    } else {
      o.step_size = StepSize<Rational>::visit_count(Rational(*rc::gen::inRange(1, 4), 3), 1.0);
    }
    o.step_size.value.canonicalize();
    o.step_size.c.canonicalize();
    if (*rc::gen::arbitrary<bool>())
      o.exploration = Exploration<Rational>::constant(Rational(*rc::gen::inRange(0, 5), 4));
    else
      o.exploration = Exploration<Rational>::glie(Rational(*rc::gen::inRange(1, 5), 2));
    o.exploration.value.canonicalize();
    o.exploration.c.canonicalize();
    o.initial_q = Rational(*rc::gen::inRange(-3, 4), 2);
    o.initial_q.canonicalize();
    o.max_episode_steps = *rc::gen::inRange(0, 6);
    o.truncation_bootstraps = *rc::gen::arbitrary<bool>();
    const auto seed = *rc::gen::arbitrary<std::uint64_t>();
    o.method = LearnMethod::local_sarsa;
    Learner<Rational> local(sim, o, seed);
    o.method = LearnMethod::global_sarsa;
    Learner<Rational> global(sim, o, seed);
    const int S = mdp.num_states(), A = mdp.num_actions();
    for (int t = 0; t < 60; ++t) {
      int la = -1, ga = -1, ls = -1, gs = -1;
      local.run(1, [&](const StepRecord<Rational>& r) { la = r.action, ls = r.state; });
      global.run(1, [&](const StepRecord<Rational>& r) { ga = r.action, gs = r.state; });
      RC_ASSERT(la == ga);
      RC_ASSERT(ls == gs);
      for (int s = 0; s < S; ++s)
        for (int a = 0; a < A; ++a) RC_ASSERT(local.total_q(s, a) == global.Q(0, s, a));
    }
  });
}

TEST_CASE("local Sarsa = global Sarsa in double - within the rounding bound", "[learn][property]") {
  // The bound and the near-tie rule: testing::sarsa_lockstep (learn/learn_support.hpp).
  rc::prop("doubles", [] {
    const auto exact = *gen_model(false, 4);
    const auto mdp = exact.convert<double>();
    Simulator<double> sim(mdp);
    LearnerOptions<double> o;
    o.step_size = *rc::gen::arbitrary<bool>() ? StepSize<double>::constant(0.3)
                                              : StepSize<double>::visit_count(1.0, 0.75);
    o.exploration = Exploration<double>::glie(2.0);
    o.initial_q = *rc::gen::inRange(-3, 4) * 0.1;
    o.max_episode_steps = *rc::gen::inRange(0, 6);
    const auto seed = *rc::gen::arbitrary<std::uint64_t>();
    const auto r = qdecomp::testing::sarsa_lockstep(mdp, sim, o, seed, 200);
    RC_ASSERT(r.actions_agree);
    RC_ASSERT(r.ok);
    if (r.diverged) RC_TAG("diverged at a near tie");
  });
}

// "Local Sarsa is global Sarsa in algebraic disguise" (paper Section 3.2.1): with equal step
// sizes and the same random streams, sum_j Q_j of local Sarsa equals the global Sarsa table
// at every step. Exactly in rationals (RapidCheck over random small models); within a derived
// rounding bound in double.
#include <rapidcheck.h>
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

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
  // Bound. Let D(s,a) = sum_j Q^L_j(s,a) - Q^G(s,a) with the sum taken exactly, and M the
  // largest magnitude of any table entry or reward seen so far (local or global). In exact
  // arithmetic one update maps D to (1-alpha) D(s,a) + alpha gamma D(s',a') + alpha (sum_j r_j -
  // R), R = fl(sum_j r_j) the simulator's total (error <= (K-1) u K M), so max|D| does not grow
  // (alpha <= 1, gamma <= 1) except by rounding. Each rounded update x + alpha (r + gamma b - x)
  // has five operations whose results are at most M, 2M, 3M, 3M, M in magnitude, so it errs by
  // at most 10 u M (u = 2^-53, first order); K local and one global update per step give
  // max|D_t| <= t (10 K + 10 + K^2) u M. Comparing fl(sum_j Q_j) adds (K-1) u K M. We test
  // twice that (second-order terms). The paths agree as long as the two arbitrators pick the
  // same action; in double their sums may differ by rounding, so the first disagreement must be
  // a near tie (the two actions' local sums within 2 * bound) and ends the comparison.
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
    o.method = LearnMethod::local_sarsa;
    Learner<double> local(sim, o, seed);
    o.method = LearnMethod::global_sarsa;
    Learner<double> global(sim, o, seed);
    const int S = mdp.num_states(), A = mdp.num_actions(), K = mdp.num_components();
    double M = std::abs(o.initial_q) * K;
    for (auto r : mdp.rewards()) M = std::max(M, std::abs(r) * K);  // |R| <= K max|r_j|
    const double u = 0x1p-53;
    double bound = 2 * K * K * u * M;  // before the first step: only the final summation
    std::vector<double> before(static_cast<std::size_t>(S) * A);
    for (int t = 1; t <= 200; ++t) {
      for (int s = 0; s < S; ++s)
        for (int a = 0; a < A; ++a) before[s * A + a] = local.total_q(s, a);
      int la = -1, ga = -1, s2 = -1;
      local.run(1, [&](const StepRecord<double>& r) { la = r.next_action, s2 = r.next_state; });
      global.run(1, [&](const StepRecord<double>& r) { ga = r.next_action; });
      if (la != ga && la >= 0 && ga >= 0) {
        // Both chose a' at s2 with the values before this step's update (Sarsa), where the two
        // tables differed by at most `bound`: a disagreement must be a near tie there.
        const double d = std::abs(before[s2 * A + la] - before[s2 * A + ga]);
        RC_ASSERT(d <= 2 * bound);
        RC_TAG("diverged at a near tie");
        return;
      }
      RC_ASSERT(la == ga);
      for (int s = 0; s < S; ++s)
        for (int a = 0; a < A; ++a) {
          M = std::max(M, std::abs(global.Q(0, s, a)));
          for (int j = 0; j < K; ++j) M = std::max(M, std::abs(local.Q(j, s, a)));
        }
      bound = 2 * (t * (10.0 * K + 10 + K * K) + K * K) * u * M;
      for (int s = 0; s < S; ++s)
        for (int a = 0; a < A; ++a)
          RC_ASSERT(std::abs(local.total_q(s, a) - global.Q(0, s, a)) <= bound);
    }
  });
}

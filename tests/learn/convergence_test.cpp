// Convergence of the learners to the fixed points the theory names, against exact solver
// references (solvers/components.hpp): local Sarsa -> Q*_j (Theorem 2), local Q -> Q~_j
// (Theorem 1), and sum_j Q~_j >= Q* (Section 3.3). GLIE exploration and Robbins-Monro visit-
// count step sizes (the theorems' conditions).
//
// Statistical argument (docs/learners.md, "Bands"). For each checked entry we run R
// independent seeds (runs 0..R-1 of one fixed root seed) and compare the across-seed mean m
// with the reference q:  |m - q| <= b + t * s / sqrt(R), s the sample standard deviation.
//   - t * s / sqrt(R) covers the sampling error of m: for (approximately) normal per-seed
//     estimates, (m - E m) / (s / sqrt(R)) is Student-t with R - 1 degrees of freedom, and
//     P(|T_29| > 10) = 6.6e-11, P(|T_99| > 7) = 3.1e-10 (learn_support.hpp). Normality is the
//     stochastic-approximation CLT for the iterates (each is a weighted average of many
//     bounded targets).
//   - b is the stated accuracy claim for the bias E m - q after N steps (finite-time effect
//     of the initial values, of exploration for Sarsa and of the max for Q-learning). It was
//     calibrated on *other* root seeds (12345 and 777, R = 100..200) as about 3 times the
//     largest |m - q| observed there (which itself includes sampling noise): dollars-euros
//     0.0051 -> b = 0.015; random models 0.026 -> b = 0.075.
// Each test case makes at most a few hundred checks, so by the union bound a correct
// implementation fails one with probability below 500 * 3.1e-10 < 1e-6 (when its bias is
// within b). The greedy action is checked through the per-seed differences of arbitrated sums
// (expected action minus each other action), whose mean must be positive: the reference gap
// minus the bias allowances is required to be at least t standard errors, so the same tail
// bound applies.
#include <catch2/catch.hpp>

#include <algorithm>

#include "learn/learn_support.hpp"
#include "qdecomp/analytic/dollars_euros.hpp"
#include "qdecomp/learn/runner.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"
#include "qdecomp/worlds/random_mdp.hpp"

using namespace qdecomp;
using learn::Exploration;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::LearnResult;
using learn::method_name;
using learn::run_seeds;
using learn::RunSeedsOptions;
using learn::Simulator;
using learn::StepSize;
using qdecomp::testing::band;
using qdecomp::testing::seed_stats;

namespace {

constexpr double kBiasDollarsEuros = 0.015;
constexpr double kBiasRandom = 0.075;
constexpr std::uint64_t kRootSeed = 2003;

LearnerOptions<double> convergence_options(LearnMethod m) {
  LearnerOptions<double> o;
  o.method = m;
  o.step_size = StepSize<double>::visit_count(1.0, 0.7);  // alpha = n(s,a)^-0.7
  o.exploration = Exploration<double>::glie(100.0);       // epsilon = 100 / (100 + n(s))
  return o;
}

/// Greedy action of a table of means (lowest index on ties).
int argmax(const std::vector<double>& v) {
  return static_cast<int>(std::max_element(v.begin(), v.end()) - v.begin());
}

void dollars_euros_case(const Rational& eps, const Rational& gamma, int runs, std::int64_t steps) {
  DollarsEurosOptions dopt;
  dopt.epsilon = eps;
  dopt.gamma = gamma;
  const auto exact = dollars_euros_mdp(dopt);
  const auto star = optimal_components(exact);
  const auto tilde = selfish_components(exact);
  analytic::dollars_euros::DollarsEurosParams<Rational> P{eps, gamma};
  const bool noop_region = analytic::dollars_euros::in_noop_region(P);
  INFO("epsilon " << format_rational(eps) << ", gamma " << format_rational(gamma)
                  << (noop_region ? " (selfish-NoOp region)" : "") << ", root seed " << kRootSeed
                  << ", runs " << runs << ", steps " << steps);
  const int s0 = kDollarsEurosS0;
  REQUIRE(star.total.policy[s0] == kDollarsEurosUp);
  REQUIRE(tilde.policy[s0] == (noop_region ? kDollarsEurosNoOp : kDollarsEurosUp));
  const auto mdp = exact.convert<double>();
  Simulator<double> sim(mdp);
  for (LearnMethod m : {LearnMethod::local_sarsa, LearnMethod::local_q}) {
    RunSeedsOptions ro;
    ro.runs = runs;
    ro.steps = steps;
    ro.threads = 2;
    const auto res = run_seeds(sim, convergence_options(m), kRootSeed, ro);
    std::vector<double> sums(4);
    int seeds_greedy_ok = 0;
    const int expect = m == LearnMethod::local_sarsa ? kDollarsEurosUp : tilde.policy[s0];
    for (const auto& r : res) seeds_greedy_ok += r.greedy[s0] == expect;
    for (int a = 0; a < 4; ++a) {
      for (int j = 0; j < 2; ++j) {
        const double ref =
            to_double_nearest(m == LearnMethod::local_sarsa ? star.components.Q(j, s0, a)
                                                            : tilde.selfish[j].Q(s0, a));
        const auto st =
            seed_stats(res, [&](const LearnResult<double>& r) { return r.Q(j, s0, a); });
        const double w = band(st, kBiasDollarsEuros);
        INFO(method_name(m) << " j=" << j << " a=" << a << ": mean " << st.mean << " ref " << ref
                            << " se " << st.se() << " band " << w);
        CHECK(std::abs(st.mean - ref) <= w);
        sums[a] += st.mean;
      }
    }
    // Greedy action: for each other action a, D_a = sum_j Q_j(s0, expect) - sum_j Q_j(s0, a)
    // per seed. If the value claims hold, E D_a >= gap_a - 2 K b > 0 (gap_a the reference
    // difference), so the mean of D_a is <= 0 only if it deviates from E D_a by at least
    // gap_a - 2 K b; we require that to be at least t standard errors, so this check fails with
    // probability below the same t tail.
    std::vector<double> ref_sum(4);
    for (int a = 0; a < 4; ++a)
      ref_sum[a] = to_double_nearest(m == LearnMethod::local_sarsa ? star.total.Q(s0, a)
                                                                   : tilde.selfish_sum(s0, a));
    for (int a = 0; a < 4; ++a) {
      if (a == expect) continue;
      const auto st = seed_stats(res, [&](const LearnResult<double>& r) {
        return r.total_q(s0, expect) - r.total_q(s0, a);
      });
      const double margin = ref_sum[expect] - ref_sum[a] - 2 * 2 * kBiasDollarsEuros;
      INFO(method_name(m) << " D_a, a=" << a << ": mean " << st.mean << " se " << st.se()
                          << " margin " << margin);
      REQUIRE(margin >= testing::t_quantile(runs) * st.se());
      CHECK(st.mean > 0);
    }
    INFO(method_name(m) << ": " << seeds_greedy_ok << " of " << runs << " seeds greedy-correct");
    CHECK(argmax(sums) == expect);
  }
}

void random_case(std::uint64_t model_seed, int runs, std::int64_t steps) {
  RandomMdpOptions ro;
  ro.states = 4;
  ro.actions = 2;
  ro.successors = 2;
  ro.components = 2;
  ro.seed = model_seed;
  ro.gamma = Rational(1, 2);
  const auto exact = random_mdp(ro);
  const auto star = optimal_components(exact);
  const auto tilde = selfish_components(exact);
  INFO("model seed " << model_seed << ", root seed " << kRootSeed << ", runs " << runs << ", steps "
                     << steps);
  REQUIRE(star.total.policy_certified_optimal);  // pi* unique, so Q*_j is well defined
  const auto mdp = exact.convert<double>();
  Simulator<double> sim(mdp);
  const int S = 4, A = 2, K = 2;
  for (LearnMethod m : {LearnMethod::local_sarsa, LearnMethod::local_q}) {
    auto o = convergence_options(m);
    o.max_episode_steps = 20;  // a continuing task: restarts (bootstrapping through) for coverage
    RunSeedsOptions r;
    r.runs = runs;
    r.steps = steps;
    r.threads = 2;
    const auto res = run_seeds(sim, o, kRootSeed, r);
    for (int s = 0; s < S; ++s)
      for (int a = 0; a < A; ++a) {
        for (int j = 0; j < K; ++j) {
          const double ref =
              to_double_nearest(m == LearnMethod::local_sarsa ? star.components.Q(j, s, a)
                                                              : tilde.selfish[j].Q(s, a));
          const auto st =
              seed_stats(res, [&](const LearnResult<double>& x) { return x.Q(j, s, a); });
          INFO(method_name(m) << " j=" << j << " s=" << s << " a=" << a << ": mean " << st.mean
                              << " ref " << ref << " se " << st.se());
          CHECK(std::abs(st.mean - ref) <= band(st, kBiasRandom));
        }
        if (m == LearnMethod::local_q) {
          // Optimism (Section 3.3): sum_j Q~_j >= Q*; one-sided, K bias allowances.
          const double qstar = to_double_nearest(star.total.Q(s, a));
          const auto st =
              seed_stats(res, [&](const LearnResult<double>& x) { return x.total_q(s, a); });
          INFO("sum_j Q_j(local Q) s=" << s << " a=" << a << ": mean " << st.mean << " Q* "
                                       << qstar);
          CHECK(st.mean >= qstar - band(st, K * kBiasRandom));
        }
      }
  }
}

}  // namespace

TEST_CASE("convergence: dollars-euros at (1/10 9/10) - selfish-NoOp region",
          "[learn][convergence]") {
  dollars_euros_case(Rational(1, 10), Rational(9, 10), 30, 100000);
}

TEST_CASE("convergence: dollars-euros at four (epsilon gamma) points",
          "[learn][convergence][slow]") {
  // Inside the NoOp region gamma > 3/(5 - 2 eps): (1/10, 9/10), (1/2, 9/10); outside: (1/10, 1/2),
  // (3/10, 3/5).
  dollars_euros_case(Rational(1, 10), Rational(9, 10), 100, 100000);
  dollars_euros_case(Rational(1, 2), Rational(9, 10), 100, 100000);
  dollars_euros_case(Rational(1, 10), Rational(1, 2), 100, 100000);
  dollars_euros_case(Rational(3, 10), Rational(3, 5), 100, 100000);
}

// Model seeds: those of 1..10 whose optimal action gap min_s (Q*(s,best) - Q*(s,second)) is at
// least 0.15 (a filter on the exact reference, fixed before any learner ran on them):
// 1, 2, 3, 7, 8, 9. Sarsa's greedy policy settles at a rate governed by that gap.
TEST_CASE("convergence: random small MDP (fast subset)", "[learn][convergence]") {
  random_case(1, 30, 200000);
}

TEST_CASE("convergence: random small MDPs", "[learn][convergence][slow]") {
  for (std::uint64_t seed : {1, 2, 3, 7, 8, 9}) random_case(seed, 100, 200000);
}

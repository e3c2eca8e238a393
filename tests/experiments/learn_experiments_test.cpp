// src/experiments learned columns and convergence data (docs/report.md, docs/learners.md).
// Expected values: statistics recomputed by hand-written formulas with t quantiles from
// printed tables; learner values recomputed with the library runner (run_seeds, tested in
// tests/learn); references from the closed forms of analytic/dollars_euros.hpp (tested
// symbolically in proofs/), not from the solver the code under test calls.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <set>

#include "qdecomp/analytic/dollars_euros.hpp"
#include "qdecomp/experiments/convergence.hpp"
#include "qdecomp/experiments/dollars_euros_table.hpp"
#include "qdecomp/experiments/learned_columns.hpp"
#include "qdecomp/learn/runner.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"
#include "qdecomp/worlds/random_mdp.hpp"
#include "support/policy_enumeration.hpp"

using namespace qdecomp;
using learn::hash_result;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::method_name;
using learn::run_seeds;
using learn::run_seeds_with_progress;
using learn::RunSeedsOptions;
using learn::Simulator;
using namespace qdecomp::experiments;
namespace de = qdecomp::analytic::dollars_euros;

TEST_CASE("learned columns: Student-t summary", "[experiments][learn]") {
  // t_{nu}(0.975) from printed tables (e.g. NIST/SEMATECH e-Handbook 1.3.6.7.2)
  CHECK(t_quantile_95(1) == Approx(12.706).epsilon(1e-4));
  CHECK(t_quantile_95(3) == Approx(3.182).epsilon(1e-3));
  CHECK(t_quantile_95(29) == Approx(2.045).epsilon(1e-3));
  CHECK(t_quantile_95(100000) == Approx(1.95996).epsilon(1e-4));
  CHECK_THROWS_AS(t_quantile_95(0), InputError);
  const std::vector<double> v{1, 2, 3, 4};
  const SeedSummary s = summarize(v);
  CHECK(s.runs == 4);
  CHECK(s.mean == 2.5);
  CHECK(s.sd == Approx(std::sqrt(5.0 / 3.0)).epsilon(1e-15));
  CHECK(s.half_width == Approx(3.182446305284263 * std::sqrt(5.0 / 3.0) / 2).epsilon(1e-12));
  CHECK(s.covers(2.5 + 0.99 * s.half_width));
  CHECK(!s.covers(2.5 + 1.01 * s.half_width));
  const std::vector<double> one{7};
  const SeedSummary o = summarize(one);
  CHECK(o.mean == 7);
  CHECK(std::isinf(o.half_width));
  CHECK(!o.covers(7));  // no interval from one run
}

TEST_CASE("learned columns: chunked runs with progress equal run_seeds bitwise",
          "[experiments][learn]") {
  const auto mdp = dollars_euros_mdp().convert<double>();
  Simulator<double> sim(mdp);
  for (LearnMethod m : {LearnMethod::local_q, LearnMethod::global_sarsa}) {
    LearnerOptions<double> o = de_learn_options(m);
    o.max_episode_steps = 5;
    RunSeedsOptions ro;
    ro.runs = 5;
    ro.steps = 3001;
    const auto ref = run_seeds(sim, o, 77, ro);
    for (int threads : {1, 2})
      for (std::int64_t chunk : {7, 1 << 16}) {
        std::atomic<std::int64_t> progress{0};
        const auto got = run_seeds_with_progress(sim, o, 77, 5, 3001, threads, &progress, chunk);
        INFO(method_name(m) << " threads " << threads << " chunk " << chunk);
        CHECK(progress.load() == 5 * 3001);
        REQUIRE(got.size() == ref.size());
        for (std::size_t i = 0; i < ref.size(); ++i)
          CHECK(hash_result(got[i]) == hash_result(ref[i]));
      }
  }
}

TEST_CASE("learned columns: references per method and the greedy majority",
          "[experiments][learn]") {
  DollarsEurosOptions w;
  const auto exact = dollars_euros_mdp(w);
  de::DollarsEurosParams<Rational> p{w.epsilon, w.gamma};
  const auto mdp = exact.convert<double>();
  Simulator<double> sim(mdp);
  const auto q = learn_reference(exact, LearnMethod::local_q);
  const auto s = learn_reference(exact, LearnMethod::local_sarsa);
  const auto g = learn_reference(mdp, LearnMethod::global_q);
  CHECK(q.target == "Q~_j");
  CHECK(s.target == "Q*_j");
  CHECK(g.target == "Q*");
  CHECK(g.num_tables == 1);
  for (int a = 0; a < 4; ++a) {
    const auto act = static_cast<de::Action>(a);
    for (int j = 0; j < 2; ++j) {
      const auto c = static_cast<de::Component>(j);
      CHECK(q.Q_text(j, 0, a) == format_rational(de::selfish_q(p, c, act)));
      CHECK(s.Q_text(j, 0, a) == format_rational(de::component_optimal_q(p, c, act)));
    }
    CHECK(std::fabs(g.Q(0, 0, a) - to_double_nearest(de::optimal_q(p, act))) <= 1e-9);
  }
  CHECK(q.pi_tilde[0] == static_cast<int>(de::pi_tilde(p)));
  CHECK(q.pi_star[0] == static_cast<int>(de::pi_star(p)));
  RunSeedsOptions ro;
  ro.runs = 6;
  ro.steps = 5000;
  const auto res = run_seeds(sim, de_learn_options(LearnMethod::local_q), 3, ro);
  const auto sum = summarize_learners(res, q, sim, {0, 1, 2, 3});
  REQUIRE(sum.entries.size() == 8);  // terminal states are skipped
  REQUIRE(sum.policy.size() == 1);
  int count[4] = {0, 0, 0, 0};
  for (const auto& r : res) ++count[r.greedy[0]];
  CHECK(sum.policy[0].agreeing == *std::max_element(count, count + 4));
  CHECK(count[sum.policy[0].majority] == sum.policy[0].agreeing);
  for (int a = 0; a < sum.policy[0].majority; ++a) CHECK(count[a] < sum.policy[0].agreeing);
}

TEST_CASE("table dollars-euros: learned columns", "[experiments][learn]") {
  DollarsEurosOptions w;
  DeTable t = dollars_euros_table(w);
  const std::string plain_csv = render_csv(t);
  add_learned_columns(t, DeLearnOptions{});  // off: nothing changes
  CHECK(!t.learn);
  CHECK(render_csv(t) == plain_csv);
  DeLearnOptions lo;
  lo.steps = 4000;
  lo.seeds = 4;
  lo.root_seed = 5;
  lo.threads = 2;
  add_learned_columns(t, lo);
  REQUIRE(t.learn);
  const auto mdp = dollars_euros_mdp(w).convert<double>();
  Simulator<double> sim(mdp);
  RunSeedsOptions ro;
  ro.runs = 4;
  ro.steps = 4000;
  const auto lq = run_seeds(sim, de_learn_options(LearnMethod::local_q), 5, ro);
  const auto ls = run_seeds(sim, de_learn_options(LearnMethod::local_sarsa), 5, ro);
  int checked = 0;
  for (const auto& r : t.rows) {
    INFO(r.quantity << " " << r.action);
    const bool q_row = r.quantity.rfind("Q~", 0) == 0 || r.quantity == "pi~(s0)";
    const bool s_row = r.quantity.rfind("Q*", 0) == 0 || r.quantity == "pi*(s0)";
    CHECK(r.learned.present == (q_row || s_row));
    if (!r.learned.present || r.is_policy) continue;
    const auto& res = q_row ? lq : ls;
    CHECK(r.learned.method == (q_row ? "local-q" : "local-sarsa"));
    int a = 0;
    while (de::action_name(static_cast<de::Action>(a)) != r.action) ++a;
    double mean = 0;
    for (const auto& x : res)
      mean += r.component == "sum" ? x.total_q(0, a) : x.Q(r.component == "dollars" ? 0 : 1, 0, a);
    mean /= 4;
    CHECK(r.learned.mean == Approx(mean).epsilon(1e-14));
    ++checked;
  }
  CHECK(checked == 24);  // (2 components + sum) x 4 actions x 2 learners
  const std::string csv = render_csv(t);
  CHECK(csv.find("learned_mean") != std::string::npos);
  CHECK(render_markdown(t).find("| learned |") != std::string::npos);
  CHECK(dollars_euros_table_command(w, "csv", "", lo)
            .find("--learn-steps 4000 --learn-seeds 4 --learn-seed 5") != std::string::npos);
  DeLearnOptions bad = lo;
  bad.seeds = 1;
  CHECK_THROWS_WITH(add_learned_columns(t, bad), Catch::Contains("--learn-seeds"));
}

TEST_CASE("convergence: errors recomputed from independent runs", "[experiments][learn]") {
  ConvergenceOptions o;
  o.checkpoints = log_checkpoints(2, 3, 2);
  CHECK(o.checkpoints == std::vector<std::int64_t>{100, 316, 1000});
  o.seeds = 3;
  o.root_seed = 8;
  o.threads = 2;
  const ConvergenceData d = dollars_euros_convergence(o);
  REQUIRE(d.series.size() == 4);
  de::DollarsEurosParams<Rational> p{o.world.epsilon, o.world.gamma};
  const auto mdp = dollars_euros_mdp(o.world).convert<double>();
  Simulator<double> sim(mdp);
  for (std::size_t k = 0; k < 4; ++k) {
    const auto& s = d.series[k];
    INFO(method_name(s.method) << " j=" << s.component);
    // the value at checkpoint 1000 is that of a run of 1000 steps
    RunSeedsOptions ro;
    ro.runs = 3;
    ro.steps = 1000;
    const auto res = run_seeds(sim, de_learn_options(s.method), 8, ro);
    const auto c = static_cast<de::Component>(s.component);
    std::vector<double> e;
    int greedy_ok = 0;
    for (const auto& r : res) {
      double m = 0;
      for (int a = 0; a < 4; ++a) {
        const auto act = static_cast<de::Action>(a);
        const double ref = to_double_nearest(s.method == LearnMethod::local_q
                                                 ? de::selfish_q(p, c, act)
                                                 : de::component_optimal_q(p, c, act));
        m = std::max(m, std::fabs(r.Q(s.component, 0, a) - ref));
      }
      e.push_back(m);
      greedy_ok +=
          r.greedy[0] ==
          static_cast<int>(s.method == LearnMethod::local_q ? de::pi_tilde(p) : de::pi_star(p));
    }
    for (int r = 0; r < 3; ++r) CHECK(d.per_run[k][r][2] == e[r]);
    CHECK(s.error[2].mean == Approx((e[0] + e[1] + e[2]) / 3).epsilon(1e-15));
    CHECK(s.greedy_expected == greedy_ok);
  }
  // The exact greedy values: run r's greedy action at s0 after N steps (a run of N steps), valued
  // by hand at (1/10, 9/10), c = 1 - eps gamma = 91/100: Left or Right forever (1 - eps)/c =
  // 90/91, Up forever (1 - eps)(6/5)/c = 108/91 = V*, NoOp forever 0 = V^pi~ (pi~ = NoOp).
  const double by_action[] = {90.0 / 91, 108.0 / 91, 90.0 / 91, 0.0};
  REQUIRE(d.greedy.size() == 2);
  CHECK(d.v_star_text == "108/91");
  CHECK(d.v_pi_tilde_text == "0");
  for (const auto& g : d.greedy) {
    INFO(method_name(g.method));
    CHECK(g.limit == (g.method == LearnMethod::local_q ? "V^pi~" : "V*"));
    for (std::size_t c = 0; c < o.checkpoints.size(); ++c) {
      RunSeedsOptions ro;
      ro.runs = 3;
      ro.steps = o.checkpoints[c];
      const auto res = run_seeds(sim, de_learn_options(g.method), 8, ro);
      int at_limit = 0;
      for (int r = 0; r < 3; ++r) {
        const int a = res[r].greedy[0];
        CHECK(g.per_run[r][c] == Approx(by_action[a]).epsilon(1e-15));
        at_limit += g.method == LearnMethod::local_q ? a == 3 : a == 1;
      }
      CHECK(g.runs_at_limit[c] == at_limit);
    }
  }
  const std::string greedy_csv = convergence_greedy_csv(d);
  CHECK(greedy_csv.rfind("method,steps,runs,mean_greedy_value", 0) == 0);
  CHECK(std::count(greedy_csv.begin(), greedy_csv.end(), '\n') == 1 + 2 * 3);
  const std::string csv = convergence_csv(d);
  CHECK(csv.rfind("method,component,target,steps,runs,mean_error", 0) == 0);
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 1 + 4 * 3);
  o.threads = 1;
  const ConvergenceData d1 = dollars_euros_convergence(o);
  CHECK(convergence_csv(d1) == csv);
  CHECK(convergence_greedy_csv(d1) == greedy_csv);
  o.seeds = 1;
  CHECK_THROWS_AS(dollars_euros_convergence(o), InputError);
}

// The exact value of each run's final greedy policy (learned_columns.hpp,
// greedy_policy_values), checked three ways:
//  - in rationals, against an independent solve of (I - gamma P_pi) V = r_pi by Gauss-Jordan
//    (tests/support/policy_enumeration.hpp), for every run and state, and the counts of runs
//    at V* and at V^pi~ recomputed from those values;
//  - in double, within its certified bound of the exact values;
//  - against a Monte-Carlo estimate: n = 20,000 simulated discounted returns of run 0's greedy
//    policy from each shown state, truncated after H = 80 steps (|truncation| <= gamma^H r_max /
//    (1 - gamma) = 2^-80 * 4, below 1e-23). The returns lie in [-4, 4], so the mean is within
//    z = 6 standard errors of V^pi(s) but with probability about 2e-9 (CLT); four states make
//    the false-failure probability below 1e-8.
TEST_CASE("learned columns: the exact value of each run's final greedy policy",
          "[experiments][learn]") {
  RandomMdpOptions ro;
  ro.states = 7;
  ro.actions = 3;
  ro.successors = 2;
  ro.components = 2;
  ro.seed = 4;
  ro.gamma = Rational(1, 2);
  ro.terminal_states = 1;
  ro.unavailable_every = 3;
  const auto exact = random_mdp(ro);
  const auto mdp = exact.convert<double>();
  Simulator<double> sim(mdp);
  const std::vector<int> states{0, 1, 2, 3, 6};  // 6 is terminal: not reported
  for (LearnMethod m : {LearnMethod::local_q, LearnMethod::local_sarsa}) {
    INFO(method_name(m));
    const auto ref = learn_reference(exact, m);
    RunSeedsOptions runs;
    runs.runs = 8;
    runs.steps = 400;  // short: the runs end with different greedy policies
    auto o = de_learn_options(m);
    o.max_episode_steps = 10;
    const auto res = run_seeds(sim, o, 11, runs);
    const auto g = greedy_policy_values(&exact, mdp, ref, m, res, states);
    CHECK(g.limit == (m == LearnMethod::local_q ? "V^pi~" : "V*"));
    CHECK(g.evaluation == "exact rational evaluation");
    REQUIRE(g.states == std::vector<int>{0, 1, 2, 3});
    REQUIRE(g.per_run.size() == res.size());
    std::set<std::vector<int>> policies;
    std::vector<int> at_star(4, 0), at_tilde(4, 0);
    for (std::size_t r = 0; r < res.size(); ++r) {
      policies.insert(res[r].greedy);
      // independent: (I - gamma P_pi) V = r_pi, one row per state (terminal: V = 0)
      const int S = exact.num_states();
      std::vector<std::vector<Rational>> a(S, std::vector<Rational>(S + 1, Rational(0)));
      for (int s = 0; s < S; ++s) {
        a[s][s] = 1;
        if (exact.is_terminal(s)) continue;
        const auto p = exact.pair(s, res[r].greedy[s]);
        for (auto e = exact.row_begin(p); e < exact.row_end(p); ++e) {
          a[s][exact.next_state(e)] -= exact.gamma() * exact.probability(e);
          for (int j = 0; j < exact.num_components(); ++j)
            a[s][S] += exact.probability(e) * exact.reward(e, j);
        }
      }
      const auto v = qdecomp::testing::detail_enum::solve(a);
      for (int i = 0; i < 4; ++i) {
        CHECK(g.per_run[r][i] == to_double_nearest(v[i]));
        at_star[i] += format_rational(v[i]) == ref.v_star_text[i];
        at_tilde[i] += format_rational(v[i]) == ref.v_pi_tilde_text[i];
      }
    }
    CHECK(g.distinct_policies == static_cast<int>(policies.size()));
    CHECK(policies.size() >= 2);  // the runs' policies differ: not one evaluation reused
    CHECK(g.runs_at_v_star == at_star);
    CHECK(g.runs_at_v_pi_tilde == at_tilde);
    CHECK(g.improper_runs == 0);
    CHECK(g.unchecked_runs == 0);
    for (int i = 0; i < 4; ++i) {
      std::vector<double> col;
      for (const auto& row : g.per_run) col.push_back(row[i]);
      CHECK(g.value[i].mean == summarize(col).mean);
    }
    // double: within the certified bound of the exact values
    const auto gd = greedy_policy_values(nullptr, mdp, learn_reference(mdp, m), m, res, states);
    CHECK(gd.bound > 0);
    CHECK(std::isfinite(gd.bound));
    for (std::size_t r = 0; r < res.size(); ++r)
      for (int i = 0; i < 4; ++i) CHECK(std::fabs(gd.per_run[r][i] - g.per_run[r][i]) <= gd.bound);
    for (int i = 0; i < 4; ++i) CHECK(gd.runs_at_v_star[i] >= g.runs_at_v_star[i]);
    // Monte Carlo of run 0's greedy policy
    auto rng = derive_stream(99, 0, Purpose::kEnvironment);
    for (int i = 0; i < 4; ++i) {
      const int n = 20000;
      double sum = 0, sum2 = 0;
      for (int k = 0; k < n; ++k) {
        int s = g.states[i];
        double ret = 0, disc = 1;
        for (int t = 0; t < 80 && !sim.is_terminal(s); ++t) {
          const auto e = sim.sample(mdp.pair(s, res[0].greedy[s]), rng);
          ret += disc * sim.total_reward(e);
          disc *= 0.5;
          s = sim.next_state(e);
        }
        sum += ret;
        sum2 += ret * ret;
      }
      const double mean = sum / n, sd = std::sqrt((sum2 - n * mean * mean) / (n - 1));
      INFO("state " << g.states[i] << ": Monte Carlo " << mean << " sd " << sd << ", exact "
                    << g.per_run[0][i]);
      CHECK(std::fabs(mean - g.per_run[0][i]) <= 6 * sd / std::sqrt(double(n)) + 1e-23);
    }
  }
}

// The fishery experiments (src/experiments/fishery_experiment.hpp): run files (round trip,
// refusal of other settings, truncation), thread-count independence, interruption and
// resume, the Monte-Carlo check of the references, and the optimism of local Q over local
// Sarsa that distinguishes their targets.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <numeric>

#include "qdecomp/experiments/fishery_experiment.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/random/rng.hpp"
#include "qdecomp/worlds/fishery.hpp"

using namespace qdecomp;
using namespace qdecomp::experiments;
using learn::FisheryRun;
using learn::LearnMethod;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("qdecomp_fishery_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

/// The tiny world of tests/worlds/fishery_test.cpp: f(0) = 400, f_max = 500 (301 states).
FisheryOptions tiny_world() {
  FisheryOptions w = small_fishery_options();
  w.initial_stock = 400;
  w.carrying_capacity = 500;
  return w;
}

FisheryExperimentOptions small_experiment(const std::string& dir) {
  FisheryExperimentOptions o;
  o.world = tiny_world();
  o.protocol.episodes = 30;
  o.protocol.test_every = 10;
  o.protocol.test_episodes = 3;
  o.learner.hidden = 10;
  o.seeds = 2;
  o.threads = 1;
  o.run_dir = temp_dir(dir);
  return o;
}

void require_same(const FisheryRun& a, const FisheryRun& b) {
  REQUIRE(a.method == b.method);
  REQUIRE(a.seed == b.seed);
  CHECK(a.train_seasons == b.train_seasons);
  CHECK(a.test_seasons == b.test_seasons);
  REQUIRE(a.checkpoints.size() == b.checkpoints.size());
  for (std::size_t i = 0; i < a.checkpoints.size(); ++i) {
    CHECK(a.checkpoints[i].episode == b.checkpoints[i].episode);
    CHECK(a.checkpoints[i].value == b.checkpoints[i].value);
    CHECK(a.checkpoints[i].value_sd == b.checkpoints[i].value_sd);
    CHECK(a.checkpoints[i].seasons == b.checkpoints[i].seasons);
    CHECK(a.checkpoints[i].final_stock == b.checkpoints[i].final_stock);
  }
  CHECK(a.trajectory_stock == b.trajectory_stock);
  CHECK(a.trajectory_effort == b.trajectory_effort);
  CHECK(a.probe_values == b.probe_values);
  CHECK(a.checks.decisions == b.checks.decisions);
  CHECK(a.checks.evaluations == b.checks.evaluations);
  CHECK((std::isnan(a.exact_greedy_value) ? std::isnan(b.exact_greedy_value)
                                          : a.exact_greedy_value == b.exact_greedy_value));
  CHECK((std::isnan(a.exact_greedy_bound) ? std::isnan(b.exact_greedy_bound)
                                          : a.exact_greedy_bound == b.exact_greedy_bound));
}

}  // namespace

TEST_CASE("fishery experiment: run files round trip and refuse other settings",
          "[fishery][experiment]") {
  FisheryExperimentOptions o = small_experiment("roundtrip");
  const auto probes = fishery_probes(o.world, nullptr);
  REQUIRE(probes.size() == 5);
  const auto run = learn::run_fishery_learner(o.world, o.learner, o.protocol, LearnMethod::local_q,
                                              1, {}, probes);
  REQUIRE(run);
  REQUIRE(run->checkpoints.size() == 3);
  REQUIRE(run->probe_values.size() == 5);
  const std::string fp = o.fingerprint(LearnMethod::local_q, 1);
  const std::string csv = fishery_run_csv(*run, fp);
  const auto back = parse_fishery_run_csv(csv, fp, LearnMethod::local_q, 1);
  REQUIRE(back);
  require_same(*run, *back);
  FisheryExperimentOptions other = o;
  other.protocol.alpha_after = 0.2;
  CHECK_FALSE(parse_fishery_run_csv(csv, other.fingerprint(LearnMethod::local_q, 1),
                                    LearnMethod::local_q, 1));
  other = o;
  other.world.effort_cost = 11;
  CHECK(check_run_file(csv, other.fingerprint(LearnMethod::local_q, 1)).kind ==
        RunFileCheck::other_settings);
  CHECK_FALSE(parse_fishery_run_csv(csv.substr(0, csv.size() / 2), fp, LearnMethod::local_q, 1));
  std::string edited = csv;
  edited[edited.find("\n1") + 1] = '2';  // a digit of the first checkpoint row
  CHECK(check_run_file(edited, fp).kind == RunFileCheck::altered);
  std::string crlf;  // the same file with CRLF line ends is named as such
  for (char c : csv) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  const RunFileCheck crlf_check = check_run_file(crlf, fp);
  CHECK(crlf_check.kind == RunFileCheck::altered);
  CHECK_THAT(crlf_check.why, Catch::Contains("CRLF"));
  fs::remove_all(o.run_dir);
}

TEST_CASE("fishery experiment: threads - interruption and resume do not change results",
          "[fishery][experiment]") {
  FisheryExperimentOptions o = small_experiment("t1");
  const auto probes = fishery_probes(o.world, nullptr);
  const FisheryRuns one = reproduce_fishery_runs(o, probes);
  REQUIRE(one.runs.size() == 8);
  CHECK(one.computed == 8);

  FisheryExperimentOptions o2 = o;
  o2.threads = 2;
  o2.run_dir = temp_dir("t2");
  const FisheryRuns two = reproduce_fishery_runs(o2, probes);
  REQUIRE(two.runs.size() == 8);
  for (std::size_t i = 0; i < 8; ++i) require_same(one.runs[i], two.runs[i]);

  FisheryExperimentOptions o3 = o;
  o3.run_dir = temp_dir("t3");
  std::atomic<int> polls{0};
  o3.interrupted = [&] { return ++polls > 9; };
  const FisheryRuns cut = reproduce_fishery_runs(o3, probes);
  CHECK(cut.interrupted);
  CHECK(cut.runs.size() < 8);
  o3.interrupted = {};
  const FisheryRuns resumed = reproduce_fishery_runs(o3, probes);
  CHECK(resumed.resumed == static_cast<int>(cut.runs.size()));
  REQUIRE(resumed.runs.size() == 8);
  for (std::size_t i = 0; i < 8; ++i) require_same(one.runs[i], resumed.runs[i]);

  // Other settings in an existing run file: refused before any work unless forced.
  FisheryExperimentOptions o4 = o;
  o4.protocol.test_episodes = 4;
  CHECK_THROWS_AS(reproduce_fishery_runs(o4, probes), InputError);
  o4.force = true;
  CHECK(reproduce_fishery_runs(o4, probes).computed == 8);
  for (const auto& d : {o.run_dir, o2.run_dir, o3.run_dir}) fs::remove_all(d);
}

TEST_CASE("fishery experiment: the references agree with Monte Carlo in the simulator",
          "[fishery][experiment]") {
  // t-intervals at level 1 - 1e-7 per policy, widened by the reference's certified bound
  // (returns are bounded, 2000 episodes: the t-interval's coverage is accurate to well under
  // its nominal miss rate): a correct reference fails one of the three with probability at most
  // 3e-7; the seed is fixed, so the test is deterministic. A reference off by more than the
  // half-width (below 2 here, values ~100-800) fails it.
  FisheryModelOptions m;
  m.effort_levels = 3;
  const FisheryReference ref = fishery_reference(tiny_world(), m);
  const auto mc = fishery_reference_check(ref, 2000, 2003, 1 - 1e-7);
  REQUIRE(mc.size() == 3);
  for (const auto& c : mc) {
    INFO(c.name << ": reference " << c.reference << " simulated " << c.mean << " ± "
                << c.half_width);
    CHECK(c.contains());
    CHECK(c.half_width < 2);
  }
  // probes: every profile at f(0) and at the next 4 distinct grid stocks of pi*'s episode
  const auto probes = fishery_probes(ref.model.world, &ref, 2003);
  REQUIRE(probes.size() == 5 * ref.model.profiles.size());
  CHECK(probes.front().stock == 400);
  for (const auto& p : probes) CHECK(ref.model.state_of(static_cast<std::int64_t>(p.stock)) > 0);
  // the optimism of the selfish fixed point (eq. 7) and the loss of its policy, at f(0)
  const int s0 = ref.initial_state;
  // pi*_sym: the boats' values are equal (the policy is permutation-invariant and the model's
  // rows for permuted profiles are the same law with permuted rewards) and sum to V*, at
  // every stock, within the evaluation's bounds (plus V*'s own, and 1e-9 for rounding sums of
  // values below 1e3)
  const auto& sym = ref.symmetric;
  REQUIRE(sym.component_bound.size() == 2);
  for (int s = 1; s < ref.model.mdp.num_states(); ++s) {
    const double b0 = sym.component_bound[0], b1 = sym.component_bound[1];
    CHECK(std::abs(sym.V(0, s) - sym.V(1, s)) <= b0 + b1 + 1e-9);
    CHECK(std::abs(sym.total_v(s) - ref.optimal.total.v[static_cast<std::size_t>(s)]) <=
          b0 + b1 + ref.optimal.total.certificate.bound + 1e-9);
  }
  CHECK(ref.selfish.selfish_sum(s0, ref.selfish.policy[static_cast<std::size_t>(s0)]) >
        ref.optimal.total.v[static_cast<std::size_t>(s0)]);
  CHECK(mc[1].reference < mc[0].reference);
}

TEST_CASE(
    "fishery learners: local Q's values are optimistic against local Sarsa's - as their "
    "limits are",
    "[fishery][learn][heavy]") {
  // Q~_j >= Q*_j entrywise (eq. 7): a local Q learner bootstraps on its own maximum, a local
  // Sarsa learner on the action taken, so on the same random numbers local Q's fleet total
  // sum_j Q_j is the larger one wherever both have learned. Neither learner is near its limit
  // after 400 episodes (docs/worlds/fishery.md), so the test compares the ordering of the
  // learners with the ordering of their exact limits at the probe, sum_j Q~_j (local Q's) >
  // Q* = sum_j Q*_j (local Sarsa's), from the 3-level reference: it fails if the learners'
  // targets are exchanged and if the two references are (the reference margin is checked
  // beyond the certified bounds). Deterministic: fixed seeds; the learners' margin at these
  // seeds is large (local Q's total exceeds local Sarsa's by 200 to 2400 at the three seeds,
  // values 400-5000), so the threshold 100 is not tuned to pass.
  const FisheryOptions world = small_fishery_options();
  FisheryModelOptions m;
  m.effort_levels = 3;
  const FisheryReference ref = fishery_reference(world, m);
  const int s0 = ref.initial_state;
  const int a_half = ref.model.action_of({0.5, 0.5});
  REQUIRE(a_half >= 0);
  const double limit_q = ref.selfish.selfish_sum(s0, a_half);
  const double limit_sarsa = ref.optimal.total.Q(s0, a_half);
  double bounds = ref.optimal.total.certificate.bound;
  for (const auto& c : ref.selfish.selfish) bounds += c.certificate.bound;
  INFO("limits at (f(0), 0.5/0.5): sum_j Q~_j " << limit_q << ", Q* " << limit_sarsa);
  CHECK(limit_q - limit_sarsa > bounds);
  learn::FisheryProtocol p;
  p.episodes = 400;
  p.test_every = 100;
  p.test_episodes = 2;
  learn::FisheryLearnerOptions o;
  o.effort_levels = 3;
  // (f(0), every boat at 0.5): pi*(f(0)) of the 3-level reference
  const std::vector<learn::FisheryProbe> probes{{1500, {0.5, 0.5}}};
  for (int seed = 0; seed < 3; ++seed) {
    const auto q = learn::run_fishery_learner(world, o, p, LearnMethod::local_q, seed, {}, probes);
    const auto s =
        learn::run_fishery_learner(world, o, p, LearnMethod::local_sarsa, seed, {}, probes);
    const double tq = std::accumulate(q->probe_values[0].begin(), q->probe_values[0].end(), 0.0);
    const double ts = std::accumulate(s->probe_values[0].begin(), s->probe_values[0].end(), 0.0);
    INFO("seed " << seed << ": local Q " << tq << ", local Sarsa " << ts);
    CHECK(tq > ts + 100);
  }
}

TEST_CASE("fishery references: with one boat the selfish fixed point is the optimum",
          "[fishery][experiment]") {
  // n = 1: eq. 3 for the only component is eq. 1, so Q~_1 = Q*, pi~ is optimal and the
  // independent-selfish policy is pi~ (a check that joins the three solves through the model);
  // 1e-9: rounding of values below 1e3
  FisheryOptions w = tiny_world();
  w.boats = 1;
  FisheryModelOptions m;
  m.effort_levels = 5;
  const FisheryReference ref = fishery_reference(w, m);
  const double b = ref.optimal.total.certificate.bound + ref.selfish.selfish[0].certificate.bound;
  for (int s = 1; s < ref.model.mdp.num_states(); ++s) {
    const auto us = static_cast<std::size_t>(s);
    CHECK(std::abs(ref.selfish.selfish[0].v[us] - ref.optimal.total.v[us]) <= b + 1e-9);
    CHECK(std::abs(ref.selfish.policy_values.total_v(s) - ref.optimal.total.v[us]) <=
          b + ref.selfish.evaluation_bound[0] + 1e-9);
    CHECK(ref.independent_policy[us] == ref.selfish.policy[us]);
  }
}

// The exact value of a learner's greedy policy (FisheryAgent::greedy_policy,
// fishery_policy_value): a local Sarsa agent trained for 30 episodes of the tiny world; its
// greedy efforts at every integer stock, evaluated exactly on the policy's chain, against N =
// 3000 simulated returns of that same stationary policy (looked up by stock): within 5.5 s /
// sqrt(N) (two-sided normal tail 4e-8) plus the value's bound and the 100-season horizon term.
// greedy_policy leaves the agent's own warm start alone: a twin agent trained identically makes
// the same next greedy decision.
TEST_CASE("fishery: the exact value of a learner's greedy policy matches its Monte-Carlo returns",
          "[fishery][experiments]") {
  const FisheryOptions w = tiny_world();
  learn::FisheryLearnerOptions lo;
  auto train = [&](learn::FisheryAgent& agent) {
    Rng env = derive_stream(5, 0, Purpose::kEnvironment),
        explore = derive_stream(5, 0, Purpose::kExploration);
    for (int episode = 0; episode < 30; ++episode) {
      std::int64_t f = w.initial_stock;
      std::vector<double> a = agent.decide(static_cast<double>(f), 0.3, explore);
      for (int t = 0; t < w.max_seasons; ++t) {
        const FisherySeason s = sample_fishery_season(w, f, a, env);
        std::vector<double> next;
        if (!s.ends) next = agent.decide(static_cast<double>(s.next_stock), 0.3, explore);
        agent.update(static_cast<double>(f), a, s.rewards, static_cast<double>(s.next_stock),
                     s.ends, next, 0.1);
        if (s.ends) break;
        f = s.next_stock;
        a = std::move(next);
      }
    }
  };
  Rng init1 = derive_stream(5, 0, Purpose::kLearner),
      init2 = derive_stream(5, 0, Purpose::kLearner);
  learn::FisheryAgent agent(w, lo, LearnMethod::local_sarsa, init1);
  learn::FisheryAgent twin(w, lo, LearnMethod::local_sarsa, init2);
  train(agent);
  train(twin);
  std::vector<std::int64_t> stocks;
  for (std::int64_t f = w.end_below; f <= fishery_stock_bound(w); ++f) stocks.push_back(f);
  const auto policy = agent.greedy_policy(stocks);
  CHECK(agent.greedy_policy(stocks) == policy);  // deterministic
  CHECK(agent.greedy(450) == twin.greedy(450));  // the agent's own state untouched
  REQUIRE(policy.size() == stocks.size());
  auto efforts = [&](std::int64_t f) { return policy[static_cast<std::size_t>(f - w.end_below)]; };
  FisheryModelOptions mo;
  const FisheryPolicyValue v = fishery_policy_value(w, mo, efforts);
  CHECK(v.per_boat.size() == 2);
  CHECK(v.value == Approx(v.per_boat[0] + v.per_boat[1]).epsilon(1e-12));
  CHECK(v.bound < 1e-3);
  Rng rng = derive_stream(20030821, 11, Purpose::kEvaluation);
  const int N = 3000;
  double s1 = 0, s2 = 0;
  for (int k = 0; k < N; ++k) {
    const double r = learn::fishery_episode(w, efforts, rng).discounted_return;
    s1 += r;
    s2 += r * r;
  }
  const double mean = s1 / N, sd = std::sqrt(std::max(0.0, s2 / N - mean * mean));
  INFO("exact " << v.value << " +- " << v.bound << ", Monte Carlo " << mean << " sd " << sd);
  CHECK(std::fabs(mean - v.value) <= 5.5 * sd / std::sqrt(double(N)) + v.bound + v.horizon);
}

// exact_greedy: every run carries the exact value of its final greedy policy, the run files
// keep it (a resumed run is the computed one), the fingerprint says so (files written without
// it are not resumed), and the learning itself is unchanged (the same checkpoints as a run
// without it: greedy_policy leaves the agent alone and runs last).
TEST_CASE("fishery experiment: exact greedy values - computed - kept in the run files",
          "[fishery][experiments]") {
  FisheryExperimentOptions o = small_experiment("exact-greedy");
  o.methods = {LearnMethod::local_sarsa, LearnMethod::global_q};
  const auto plain = reproduce_fishery_runs(o, {});
  o.exact_greedy = true;
  CHECK(o.fingerprint(LearnMethod::local_sarsa, 0) !=
        FisheryExperimentOptions(small_experiment("x")).fingerprint(LearnMethod::local_sarsa, 0));
  o.force = true;  // the plain run files have another fingerprint
  const auto first = reproduce_fishery_runs(o, {});
  REQUIRE(first.runs.size() == 4);
  CHECK(first.computed == 4);
  for (std::size_t i = 0; i < first.runs.size(); ++i) {
    const auto& r = first.runs[i];
    CHECK(std::isfinite(r.exact_greedy_value));
    CHECK(r.exact_greedy_bound >= 0);
    CHECK(r.exact_greedy_bound < 1e-3);
    CHECK(std::isnan(plain.runs[i].exact_greedy_value));
    REQUIRE(r.checkpoints.size() == plain.runs[i].checkpoints.size());
    for (std::size_t c = 0; c < r.checkpoints.size(); ++c)
      CHECK(r.checkpoints[c].value == plain.runs[i].checkpoints[c].value);
  }
  o.force = false;
  const auto again = reproduce_fishery_runs(o, {});
  CHECK(again.resumed == 4);
  for (std::size_t i = 0; i < first.runs.size(); ++i) require_same(first.runs[i], again.runs[i]);
  FisheryExperimentOptions bad = o;
  bad.world.boats = 3;
  CHECK_THROWS_WITH(bad.validate(), Catch::Contains("n <= 2"));
}

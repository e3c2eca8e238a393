// The racetrack experiments (src/experiments/racetrack_experiment): exact truncated values
// against sampled test episodes, the local/global Sarsa identity in exact arithmetic, the run
// files (round trip, resume, interruption), thread-count independence, and the CLI's refusal
// of bad options before any work.
#include <catch2/catch.hpp>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "qdecomp/experiments/racetrack_experiment.hpp"
#include "qdecomp/learn/learner.hpp"
#include "qdecomp/learn/racetrack_simulator.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/random/rng.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/worlds/racetrack.hpp"
#include "support/run_cli.hpp"

using namespace qdecomp;
using learn::Exploration;
using learn::Learner;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::racetrack_learning_simulator;
using learn::Simulator;
using learn::StepSize;
using namespace qdecomp::experiments;
namespace fs = std::filesystem;

namespace {

fs::path temp_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("qdecomp_racetrack_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

RacetrackProtocol small_protocol() {
  RacetrackProtocol p;
  p.episodes = 40;
  p.test_every = 10;
  p.test_episodes = 5;
  p.explore_over = 25;
  p.alpha_over = 40;
  p.exact_every = 20;
  p.seeds = 3;
  p.threads = 1;
  return p;
}

bool same(double a, double b) {
  return (std::isnan(a) && std::isnan(b)) || a == b;
}

void require_same_runs(const RacetrackRun& a, const RacetrackRun& b) {
  REQUIRE(a.method == b.method);
  REQUIRE(a.seed == b.seed);
  REQUIRE(a.train_steps == b.train_steps);
  REQUIRE(a.test_steps == b.test_steps);
  REQUIRE(a.checkpoints.size() == b.checkpoints.size());
  for (std::size_t i = 0; i < a.checkpoints.size(); ++i) {
    const auto &x = a.checkpoints[i], &y = b.checkpoints[i];
    CHECK(x.episode == y.episode);
    CHECK(x.train_steps == y.train_steps);
    CHECK(same(x.unshaped, y.unshaped));
    CHECK(same(x.shaped, y.shaped));
    CHECK(same(x.collisions, y.collisions));
    CHECK(same(x.steps, y.steps));
    CHECK(x.laps == y.laps);
    CHECK(same(x.exact_unshaped, y.exact_unshaped));
    CHECK(same(x.exact_bound, y.exact_bound));
  }
}

}  // namespace

TEST_CASE("racetrack experiment: exact truncated values match sampled episodes",
          "[racetrack][experiment]") {
  // pi* and pi~ of the small track: the exact truncated expectations (finite-horizon
  // evaluation) against N = 20000 episodes sampled with RacetrackSimulator (an independent
  // path: raw outcomes, integer collision counts, unshaped return = -0.1 steps + 10 [lap] -
  // collisions). Tolerance 6 s / sqrt(N) + the certified bound, s the sample sd: by the
  // central limit theorem a correct implementation fails one comparison with probability
  // about 2e-9, and the 6 comparisons below with probability < 1.2e-8. Fixed seed.
  const RacetrackWorld world(RacetrackOptions::small());
  const auto model = racetrack_mdp_double(world);
  const RacetrackReferences refs = racetrack_references(world, model);
  REQUIRE(refs.optimal.certificate.has_values());
  // The optimism of Section 3.3, certified.
  CHECK(refs.selfish_sum_start - refs.selfish_sum_start_bound >=
        refs.v_star_start + refs.v_star_start_bound);
  const RacetrackSimulator sim(world);
  Rng g = derive_stream(2003, 0, Purpose::kTest);
  const int H = world.options().max_episode_steps;
  for (const auto* pv : {&refs.optimal_value, &refs.selfish_value}) {
    const std::vector<int>& policy =
        pv == &refs.optimal_value ? refs.optimal.total.policy : refs.selfish.policy;
    const int N = 20000;
    double su = 0, su2 = 0, sc = 0, sc2 = 0, ss = 0, ss2 = 0;
    for (int k = 0; k < N; ++k) {
      RacetrackState s = sim.sample_start(g);
      int steps = 0, coll = 0;
      bool lap = false;
      while (steps < H) {
        const auto x = sim.sample(s, policy[world.encode(s)], g);
        ++steps;
        coll += x.outcome.step.collision ? 1 : 0;
        if (x.outcome.step.lap_completed) {
          lap = true;
          break;
        }
        s = x.outcome.step.next;
      }
      const double u = -0.1 * steps + (lap ? 10.0 : 0.0) - coll;
      su += u;
      su2 += u * u;
      sc += coll;
      sc2 += static_cast<double>(coll) * coll;
      ss += steps;
      ss2 += static_cast<double>(steps) * steps;
    }
    auto check = [&](double sum, double sum2, double exact, double bound, const char* what) {
      const double mean = sum / N, var = std::max(0.0, (sum2 - N * mean * mean) / (N - 1));
      const double tol = 6 * std::sqrt(var / N) + bound + 1e-12;
      INFO(pv->name << " " << what << ": sampled " << mean << " exact " << exact << " tol " << tol);
      CHECK(std::abs(mean - exact) <= tol);
    };
    check(su, su2, pv->unshaped, pv->unshaped_bound, "unshaped return");
    check(sc, sc2, pv->collisions, pv->collisions_bound, "collisions");
    check(ss, ss2, pv->steps, pv->steps_bound, "steps");
  }
  // pi* is proper: per-lap values exist and equal the truncated ones up to the tail mass.
  REQUIRE(refs.optimal_value.has_lap_values);
  CHECK(
      std::abs(refs.optimal_value.lap_steps - refs.optimal_value.steps) <=
      refs.optimal_value.lap_steps_bound + refs.optimal_value.steps_bound +
          H * (1 - refs.optimal_value.lap_probability + refs.optimal_value.lap_probability_bound) *
              1.0 +
          1e-9);
  // The truncated value of pi* equals V*(s0) up to the truncated tail (shaped return: V* is
  // the expected shaped return): V*(s0) - E[shaped, H steps] = E[V*(s_H); T > H] by the Markov
  // property, at most P(T > H) max_s |V*(s)| in magnitude.
  double vmax = 0;
  for (double x : refs.optimal.total.v) vmax = std::max(vmax, std::abs(x));
  const double tail =
      (1 - refs.optimal_value.lap_probability + refs.optimal_value.lap_probability_bound) *
      (vmax + refs.optimal.total.certificate.bound);
  CHECK(std::abs(refs.optimal_value.shaped - refs.v_star_start) <=
        refs.optimal_value.shaped_bound + refs.v_star_start_bound + tail);
}

TEST_CASE("racetrack experiment: local and global Sarsa are identical in exact arithmetic",
          "[racetrack][experiment]") {
  // With the same streams, local Sarsa's update of Q_0 + Q_1 is global Sarsa's update of Q (the
  // update is linear in (r, Q) and both bootstrap on the same executed action), so in rational
  // arithmetic the sum of the local tables equals the global table after every step, the
  // arbitrated decisions coincide, and so do the trajectories (paper Section 4.3: "identical
  // performance under identical representations").
  const RacetrackWorld world(RacetrackOptions::tiny());
  const auto model = racetrack_mdp(world);
  const Simulator<Rational> sim(model);
  auto options = [&](LearnMethod m) {
    LearnerOptions<Rational> o;
    o.method = m;
    o.step_size = StepSize<Rational>::linear(Rational(3, 10), Rational(1, 100), 30);
    o.exploration = Exploration<Rational>::linear(Rational(1, 4), Rational(1, 16), 20);
    o.max_episode_steps = world.options().max_episode_steps;
    for (const auto& s : world.start_states()) o.start_states.push_back(world.encode(s));
    return o;
  };
  Learner<Rational> local(sim, options(LearnMethod::local_sarsa), 5, 1);
  Learner<Rational> global(sim, options(LearnMethod::global_sarsa), 5, 1);
  local.run_episodes(30);
  global.run_episodes(30);
  REQUIRE(local.steps() == global.steps());
  for (int s = 0; s < world.num_nonterminal_states(); ++s)
    for (int a = 0; a < kRacetrackActions; ++a) {
      INFO("s=" << world.state_name(s) << " a=" << a);
      REQUIRE(local.total_q(s, a) == global.Q(0, s, a));
      REQUIRE(local.visits(s, a) == global.visits(s, a));
    }
}

TEST_CASE("racetrack experiment: run files round trip and refuse other settings",
          "[racetrack][experiment]") {
  const RacetrackWorld world(RacetrackOptions::tiny());
  const auto model = racetrack_mdp_double(world);
  const Simulator<double> learning = racetrack_learning_simulator(world);
  const RacetrackProtocol p = small_protocol();
  const auto run = run_racetrack_learner(world, learning, &model, p, LearnMethod::local_q, 1);
  REQUIRE(run);
  REQUIRE(run->checkpoints.size() == 5);                   // episodes 0, 10, 20, 30, 40
  CHECK(!std::isnan(run->checkpoints[0].exact_unshaped));  // exact at 0, 20, 40
  CHECK(std::isnan(run->checkpoints[1].exact_unshaped));
  CHECK(!std::isnan(run->checkpoints[4].exact_unshaped));
  const std::string fp = p.fingerprint(world, LearnMethod::local_q, 1);
  const std::string csv = racetrack_run_csv(*run, fp);
  const auto back = parse_racetrack_run_csv(csv, fp, LearnMethod::local_q, 1);
  REQUIRE(back);
  require_same_runs(*run, *back);
  // Another protocol, another seed or a cut-off file is not resumed.
  RacetrackProtocol other = p;
  other.alpha_from = 0.5;
  CHECK_FALSE(parse_racetrack_run_csv(csv, other.fingerprint(world, LearnMethod::local_q, 1),
                                      LearnMethod::local_q, 1));
  CHECK_FALSE(parse_racetrack_run_csv(csv, p.fingerprint(world, LearnMethod::local_q, 2),
                                      LearnMethod::local_q, 2));
  CHECK_FALSE(parse_racetrack_run_csv(csv.substr(0, csv.size() / 2), fp, LearnMethod::local_q, 1));
  // The same run again: bitwise the same (fixed streams).
  const auto again = run_racetrack_learner(world, learning, &model, p, LearnMethod::local_q, 1);
  REQUIRE(again);
  require_same_runs(*run, *again);
}

TEST_CASE("racetrack experiment: threads - interruption and resume do not change results",
          "[racetrack][experiment]") {
  const RacetrackWorld world(RacetrackOptions::tiny());
  const auto model = racetrack_mdp_double(world);
  const Simulator<double> learning = racetrack_learning_simulator(world);
  Figure2Options o;
  o.protocol = small_protocol();
  o.run_dir = temp_dir("t1");
  const Figure2Result one = reproduce_figure2(world, learning, &model, o);
  REQUIRE(one.runs.size() == 12);
  CHECK(one.computed == 12);
  const std::string curves = figure2_curves_csv(one);

  Figure2Options o2 = o;
  o2.protocol.threads = 2;
  o2.run_dir = temp_dir("t2");
  const Figure2Result two = reproduce_figure2(world, learning, &model, o2);
  CHECK(figure2_curves_csv(two) == curves);

  // Interrupt after a few polls: finished runs are on disk, the rest is not.
  Figure2Options o3 = o;
  o3.run_dir = temp_dir("t3");
  std::atomic<int> polls{0};
  o3.interrupted = [&] { return ++polls > 12; };
  const Figure2Result cut = reproduce_figure2(world, learning, &model, o3);
  CHECK(cut.interrupted);
  CHECK(cut.runs.size() < 12);
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(o3.run_dir)) files += e.is_regular_file() ? 1 : 0;
  CHECK(files == cut.runs.size());
  // Resume: the kept runs are loaded, the others computed; the same curves.
  o3.interrupted = {};
  const Figure2Result resumed = reproduce_figure2(world, learning, &model, o3);
  CHECK(resumed.resumed == static_cast<int>(cut.runs.size()));
  CHECK(resumed.computed == 12 - static_cast<int>(cut.runs.size()));
  CHECK(figure2_curves_csv(resumed) == curves);
  // The summary judges the findings; local and global Sarsa are identical here.
  const Figure2Summary sum = summarize_figure2(resumed, o.protocol, nullptr);
  CHECK_THAT(sum.findings_markdown, Catch::Contains("Local and global Sarsa perform alike"));
  CHECK_THAT(sum.table_markdown, Catch::Contains("local-q"));
  for (const auto& d : {o.run_dir, o2.run_dir, o3.run_dir}) fs::remove_all(d);
}

TEST_CASE("racetrack experiment: bad protocols are refused naming the field",
          "[racetrack][experiment]") {
  auto refused = [](RacetrackProtocol p, const std::string& field) {
    try {
      p.validate();
      FAIL("accepted bad " << field);
    } catch (const InputError& e) {
      CHECK_THAT(e.what(), Catch::Contains(field));
    }
  };
  RacetrackProtocol p;
  CHECK_NOTHROW(p.validate());
  auto with = [&](auto f) {
    RacetrackProtocol q = p;
    f(q);
    return q;
  };
  refused(with([](auto& q) { q.episodes = -4; }), "episodes");
  refused(with([](auto& q) { q.test_every = 0; }), "test_every");
  refused(with([](auto& q) { q.explore_from = 1.5; }), "explore_from");
  refused(with([](auto& q) { q.alpha_to = 0; }), "alpha_to");
  refused(with([](auto& q) { q.exact_every = 15; }), "exact_every");
  refused(with([](auto& q) { q.seeds = 0; }), "seeds");
  refused(with([](auto& q) { q.methods.clear(); }), "method");
  refused(with([](auto& q) { q.initial_q = std::nan(""); }), "initial_q");
}

TEST_CASE("racetrack CLI: bad options exit 2 before any work", "[racetrack][cli]") {
  using qdecomp::testing::run_cli;
  const fs::path out = temp_dir("cli_bad");
  const std::string o = " --output '" + (out / "x").string() + "'";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"--grid-width 2", "RacetrackOptions.grid_width"},
      {"--infield 0,24,10,29", "RacetrackOptions.infield_x_min"},
      {"--infield 1,2,3", "--infield"},
      {"--infield 10,40,10,29", "outside the grid"},
      {"--max-speed 0", "RacetrackOptions.max_speed"},
      {"--episodes -5", "--episodes"},
      {"--seeds 0", "--seeds"},
      {"--exact-every 15", "exact_every"},
      {"--methods local-q,foo", "foo"},
      {"--track huge", "--track"},
      {"--shaping abc", "--shaping"},
      {"--root-seed -1", "--root-seed"},
      {"--max-episode-steps 0", "max_episode_steps"},
      {"--noise 0.9,0.03,0.01,0.03", "RacetrackOptions.p_"},
      {"--noise 0.9,0.03,0.01", "--noise"},
      {"--noise 0.9,0.03,x,0.02", "--noise"},
  };
  for (const auto& [args, message] : cases) {
    INFO("qdecomp reproduce racetrack " << args);
    const auto r = run_cli("reproduce racetrack " + args + o);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Catch::Contains(message));
    CHECK(r.out.empty());
    CHECK_FALSE(fs::exists(out / "x"));  // nothing written
  }
  fs::remove_all(out);
}

TEST_CASE("racetrack CLI: the tiny track end to end - then resumed", "[racetrack][cli]") {
  using qdecomp::testing::run_cli;
  const fs::path out = temp_dir("cli_tiny");
  const std::string args =
      "reproduce racetrack --track tiny --quick --episodes 60 --output '" + out.string() + "'";
  const auto r = run_cli(args);
  INFO(r.err);
  REQUIRE(r.exit_code == 0);
  for (const char* f : {"racetrack.md", "references.csv", "figure2.png", "figure2.svg",
                        "figure2_curves.csv", "figure2_final.csv"})
    CHECK(fs::exists(out / f));
  const std::string curves = qdecomp::testing::slurp(out / "figure2_curves.csv");
  const auto again = run_cli(args);
  REQUIRE(again.exit_code == 0);
  CHECK_THAT(again.err, Catch::Contains("kept from"));
  CHECK(qdecomp::testing::slurp(out / "figure2_curves.csv") == curves);
  fs::remove_all(out);
}

TEST_CASE("racetrack: decomposition identity and optimism on the small track",
          "[racetrack][experiment]") {
  // sum_j Q*_j(s, a) = Q*(s, a) (Q*_j = Q_j^{pi*}, and the values of one policy add up), and
  // sum_j Q~_j(s, a) >= Q*(s, a) (each Q~_j is the best any policy does for component j, so
  // the sum bounds the best any policy does for the sum), at every state-action pair of the
  // small track, within the certified bounds of the solves.
  const auto model = racetrack_mdp_double(RacetrackOptions::small());
  const auto star = optimal_components(model);
  const auto tilde = selfish_components(model, {}, &star.total);
  REQUIRE(star.certificate.accuracy == Accuracy::certified_bound);
  for (const auto& c : tilde.selfish) REQUIRE(c.certificate.accuracy == Accuracy::certified_bound);
  const double eq = star.total.certificate.bound + star.components.component_bound.at(0) +
                    star.components.component_bound.at(1);
  double es = star.total.certificate.bound;
  for (const auto& c : tilde.selfish) es += c.certificate.bound;
  int checked = 0;
  for (int s = 0; s < model.num_states(); ++s) {
    if (model.is_terminal(s)) continue;
    for (int a = 0; a < model.num_actions(); ++a) {
      const double q = star.total.Q(s, a);
      const double sum = star.components.total_q(s, a);
      INFO("s=" << model.state_names()[s] << " a=" << a);
      REQUIRE(std::abs(sum - q) <= eq * (1 + 1e-9) + 1e-13 * std::abs(q));
      REQUIRE(tilde.selfish_sum(s, a) >= q - es * (1 + 1e-9) - 1e-13 * std::abs(q));
      ++checked;
    }
  }
  CHECK(checked == 1200 * 9);
}

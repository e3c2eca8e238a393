// The fishery arbitrators and learners (src/learn/fishery_arbitrator.hpp,
// src/learn/fishery_learner.hpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <numeric>

#include "qdecomp/learn/fishery_arbitrator.hpp"
#include "qdecomp/learn/fishery_learner.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/random/rng.hpp"

using namespace qdecomp;
using namespace qdecomp::learn;
using approx::NormalizedRbf3;
using approx::RbfAxis;

namespace {

std::vector<NormalizedRbf3> random_boats(int n, std::uint64_t seed) {
  std::vector<NormalizedRbf3> out;
  Rng g(seed);
  for (int j = 0; j < n; ++j) {
    out.emplace_back(std::array<RbfAxis, 3>{RbfAxis{0, 1000, 5}, RbfAxis{0, 1, 9},
                                            RbfAxis{0, std::max(1.0, n - 1.0), 13}});
    for (int i = 0; i < out.back().size(); ++i) out.back().weights()[i] = 2 * uniform01(g) - 1;
  }
  return out;
}

std::vector<BoatSlice> slices(const std::vector<NormalizedRbf3>& boats, double f) {
  std::vector<BoatSlice> s;
  for (const auto& b : boats) s.push_back(b.slice(f));
  return s;
}

/// A unimodal objective: each boat's weights are a concave quadratic of its centre.
std::vector<NormalizedRbf3> concave_boats(int n) {
  std::vector<NormalizedRbf3> out;
  for (int j = 0; j < n; ++j) {
    out.emplace_back(std::array<RbfAxis, 3>{RbfAxis{0, 1000, 5}, RbfAxis{0, 1, 9},
                                            RbfAxis{0, std::max(1.0, n - 1.0), 13}});
    auto& b = out.back();
    for (int i = 0; i < 5; ++i)
      for (int k = 0; k < 9; ++k)
        for (int l = 0; l < 13; ++l) {
          const double a = k / 8.0, o = l * b.axes()[2].hi / 12;
          b.weights()[b.index(i, k, l)] = -(a - 0.3 - 0.05 * j) * (a - 0.3 - 0.05 * j) -
                                          0.2 * (o - 0.4 * (n - 1)) * (o - 0.4 * (n - 1));
        }
  }
  return out;
}

}  // namespace

TEST_CASE("Grid arbitration is the exact maximiser over the effort grid", "[fishery][learn]") {
  // brute force over all L^n profiles
  for (std::uint64_t seed : {1, 2, 3}) {
    const int n = 3, L = 4;
    const auto boats = random_boats(n, seed);
    const auto s = slices(boats, 400);
    const Arbitration a = maximise_grid(s, L);
    double best = -1e300;
    std::vector<int> m(n, 0);
    for (int code = 0; code < 64; ++code) {
      double x[3];
      for (int j = 0, c = code; j < n; ++j, c /= L) x[j] = static_cast<double>(c % L) / (L - 1);
      best = std::max(best, decomposed_objective(s, x, nullptr));
    }
    CHECK(a.value == Approx(best).margin(1e-12));
    CHECK(decomposed_objective(s, a.efforts.data(), nullptr) == Approx(a.value).margin(1e-12));
  }
}

TEST_CASE("The decomposed objective's gradient matches central differences", "[fishery][learn]") {
  const auto boats = random_boats(4, 5);
  const auto s = slices(boats, 620);
  Rng g(6);
  for (int t = 0; t < 20; ++t) {
    double a[4], grad[4];
    for (double& x : a) x = 0.05 + 0.9 * uniform01(g);
    decomposed_objective(s, a, grad);
    for (int k = 0; k < 4; ++k) {
      double p[4], q[4];
      std::copy(a, a + 4, p);
      std::copy(a, a + 4, q);
      p[k] += 1e-6;
      q[k] -= 1e-6;
      const double fd =
          (decomposed_objective(s, p, nullptr) - decomposed_objective(s, q, nullptr)) / 2e-6;
      CHECK(grad[k] == Approx(fd).margin(1e-6 * std::max(1.0, std::abs(fd))));  // see approx_test
    }
  }
}

TEST_CASE("NLopt arbitration reaches the grid optimum on a unimodal objective",
          "[fishery][learn]") {
  // The grid optimum is a feasible point: a maximiser that is right on a unimodal objective
  // cannot end below it (beyond its own tolerance, 1e-9 of the value scale here).
  for (int n : {1, 2, 5}) {
    const auto boats = concave_boats(n);
    const auto s = slices(boats, 300);
    const Arbitration c = maximise_nlopt(s, ArbitrationOptions{});
    const Arbitration g = maximise_grid(s, 21);
    CHECK(c.value >= g.value - 1e-9);
    for (double e : c.efforts) {
      CHECK(e >= 0);
      CHECK(e <= 1);
    }
    const Arbitration own = own_max_nlopt(s[0], n - 1, ArbitrationOptions{});
    const Arbitration own_grid = own_max_grid(s[0], n - 1, 21);
    CHECK(own.value >= own_grid.value - 1e-9);
    CHECK(own.efforts[1] <= n - 1 + 1e-12);
  }
}

TEST_CASE("Fishery protocol schedules are the paper's", "[fishery][learn]") {
  const FisheryProtocol p;
  CHECK(p.alpha(0) == 0.1);
  CHECK(p.alpha(99) == 0.1);
  CHECK(p.alpha(100) == 0.05);
  CHECK(p.epsilon(0) == 0.4);
  CHECK(p.epsilon(200) == Approx(0.225).margin(1e-15));
  CHECK(p.epsilon(400) == 0.05);
  CHECK(p.epsilon(999) == 0.05);
  FisheryProtocol bad;
  bad.episodes = 0;
  CHECK_THROWS_AS(bad.validate(), InputError);
  bad = FisheryProtocol{};
  bad.alpha_initial = 0;
  CHECK_THROWS_AS(bad.validate(), InputError);
  FisheryLearnerOptions o;
  o.effort_levels = 1;
  CHECK_THROWS_AS(o.validate(small_fishery_options()), InputError);
}

TEST_CASE("Local Q bootstraps on the boat's own maximum - local Sarsa on the next action",
          "[fishery][learn]") {
  // After some random updates (so that the values are not all equal), one more update at x
  // moves Q_j(x) by alpha delta exactly (the normalised step), which recovers the bootstrap:
  // (delta + Q_j(x) - r_j) / gamma. Local Q's must be >= Q_j(f', .) at every grid profile
  // (the own maximum over a_j and a_-j); local Sarsa's must equal Q_j(f', a').
  const FisheryOptions world = small_fishery_options();
  for (LearnMethod m : {LearnMethod::local_q, LearnMethod::local_sarsa}) {
    Rng init(1), g(2);
    FisheryAgent agent(world, FisheryLearnerOptions{}, m, init);
    auto random_efforts = [&] { return std::vector<double>{uniform01(g), uniform01(g)}; };
    for (int t = 0; t < 300; ++t)
      agent.update(200 + 1700 * uniform01(g), random_efforts(),
                   {500 * uniform01(g), 300 * uniform01(g)}, 200 + 1700 * uniform01(g), false,
                   random_efforts(), 0.5);
    const std::vector<double> a{0.3, 0.6}, next{0.7, 0.2}, r{120, 80};
    const double f = 1100, f1 = 900, alpha = 0.1;
    const double q0 = agent.q_value(0, f, a);
    const double sarsa_bootstrap = agent.q_value(0, f1, next);
    double own_grid_max = -1e300;
    for (int k = 0; k <= 20; ++k)
      for (int b = 0; b <= 20; ++b)
        own_grid_max = std::max(own_grid_max, agent.q_value(0, f1, {k / 20.0, b / 20.0}));
    agent.update(f, a, r, f1, false, next, alpha);
    const double delta = (agent.q_value(0, f, a) - q0) / alpha;
    const double bootstrap = (delta + q0 - r[0]) / world.gamma;
    // the step is exact up to rounding of values of order 1e3: 1e-8 absolute
    if (m == LearnMethod::local_sarsa) {
      CHECK(bootstrap == Approx(sarsa_bootstrap).margin(1e-8));
    } else {
      CHECK(bootstrap >= own_grid_max - 1e-8);
      CHECK(bootstrap > sarsa_bootstrap + 1);  // the tests' values make them differ
    }
  }
}

TEST_CASE("Fishery runs are determined by the seed", "[fishery][learn]") {
  const FisheryOptions world = small_fishery_options();
  FisheryProtocol p;
  p.episodes = 20;
  p.test_every = 10;
  p.test_episodes = 3;
  FisheryLearnerOptions o;
  o.hidden = 10;
  for (LearnMethod m : {LearnMethod::local_q, LearnMethod::local_sarsa, LearnMethod::global_q,
                        LearnMethod::global_sarsa}) {
    const auto a = run_fishery_learner(world, o, p, m, 3);
    const auto b = run_fishery_learner(world, o, p, m, 3);
    const auto c = run_fishery_learner(world, o, p, m, 4);
    REQUIRE(a->checkpoints.size() == 2);
    for (std::size_t i = 0; i < 2; ++i) {
      CHECK(a->checkpoints[i].value == b->checkpoints[i].value);
      CHECK(a->checkpoints[i].train_seasons == b->checkpoints[i].train_seasons);
    }
    CHECK(a->trajectory_stock == b->trajectory_stock);
    CHECK(a->checkpoints.back().value != c->checkpoints.back().value);
  }
  // one RBF for all boats (--shared): also determined by the seed, and a different learner
  FisheryLearnerOptions shared = o;
  shared.shared = true;
  const auto s1 = run_fishery_learner(world, shared, p, LearnMethod::local_sarsa, 3);
  const auto s2 = run_fishery_learner(world, shared, p, LearnMethod::local_sarsa, 3);
  const auto own = run_fishery_learner(world, o, p, LearnMethod::local_sarsa, 3);
  CHECK(s1->checkpoints.back().value == s2->checkpoints.back().value);
  CHECK(s1->train_seasons == s2->train_seasons);
  CHECK((s1->checkpoints.back().value != own->checkpoints.back().value ||
         s1->train_seasons != own->train_seasons));
}

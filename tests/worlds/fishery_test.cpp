// Tests of the fishery world (src/worlds/fishery, fishery_model): the season law's mass
// accounting, its means against the independent expected-catch formula, the simulator against
// the law (chi-square) and against the expected catch (sample means), the reference model's
// invariants, and the reference values against Monte-Carlo returns of the real simulator.
#include <catch2/catch.hpp>

#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>
#include <numeric>
#include <vector>

#include "qdecomp/learn/fishery_learner.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/random/rng.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/policy_evaluation.hpp"
#include "qdecomp/worlds/fishery.hpp"
#include "qdecomp/worlds/fishery_model.hpp"

using namespace qdecomp;

namespace {

/// A world small enough for a model in a fraction of a second: stocks 200..500.
FisheryOptions tiny_world() {
  FisheryOptions o = small_fishery_options();
  o.initial_stock = 400;
  o.carrying_capacity = 500;
  return o;
}

double law_mean(const PmfWindow& w) {
  double m = 0;
  for (std::size_t i = 0; i < w.p.size(); ++i)
    m += static_cast<double>(w.lo + static_cast<std::int64_t>(i)) * w.p[i];
  return m;
}

/// Upper 1e-9 quantile of chi-square with df degrees of freedom.
double chi_square_threshold(int df) {
  boost::math::chi_squared dist(df);
  return boost::math::quantile(boost::math::complement(dist, 1e-9));
}

struct Case {
  FisheryOptions world;
  std::int64_t f;
  std::vector<double> efforts;
};

std::vector<Case> law_cases() {
  FisheryOptions one = small_fishery_options();
  one.boats = 1;
  FisheryOptions three = small_fishery_options();
  three.boats = 3;
  const FisheryOptions two = small_fishery_options();
  return {
      {one, 120, {0.98}},
      {one, 1500, {0.5}},
      {two, 300, {0.9, 0.6}},
      {two, 1999, {1.0, 1.0}},
      {two, 250, {0.0, 1.0}},
      {two, 800, {0.3, 0.0}},
      {three, 600, {0.0, 1.0, 0.0}},
      {three, 900, {0.4, 0.4, 0.4}},
      {two, 500, {0.0, 0.0}},
  };
}

}  // namespace

TEST_CASE("fishery: the escapement law's mass is 1 up to its neglected mass", "[fishery]") {
  for (const Case& c : law_cases()) {
    const EscapementLaw law = escapement_law(c.world, c.f, c.efforts);
    const double sum = std::accumulate(law.law.p.begin(), law.law.p.end(), 0.0);
    INFO("n " << c.world.boats << " f " << c.f << " a0 " << c.efforts[0]);
    CHECK(sum <= 1 + 1e-12);
    CHECK(1 - sum <= law.law.neglected + 1e-12);
    CHECK(law.law.neglected < 1e-10);
    CHECK(law.law.lo >= 0);
    CHECK(law.law.hi() <= c.f);
  }
}

TEST_CASE("fishery: E[e] from the law equals f - sum_j E[c_j] from the catch formula",
          "[fishery]") {
  // Two computations that share only the pmfs: the law convolves capped region escapements;
  // expected_catch uses E[min(P, N)] = lambda E[N] - E[(P - N)^+] with the upper tail alone.
  // They agree within the mass both leave out times f, and (for the n >= 3 symmetric
  // approximation) within its charged total variation times f.
  for (const Case& c : law_cases()) {
    const EscapementLaw law = escapement_law(c.world, c.f, c.efforts);
    double expected = static_cast<double>(c.f), error = 0;
    for (double a : c.efforts) {
      const ExpectedCatch ec = expected_catch(c.world, c.f, a);
      expected -= ec.mean;
      error += ec.error;
    }
    // Rounding of the mean: at most width * u * f over <= f + 1 terms each <= f, width <= 2000
    // here, so 1e-12 f covers it.
    const double allowed =
        error + (law.law.neglected + law.overflow_charge + 1e-12) * static_cast<double>(c.f);
    INFO("n " << c.world.boats << " f " << c.f << " a0 " << c.efforts[0]);
    CHECK(std::fabs(law_mean(law.law) - expected) <= allowed);
  }
}

TEST_CASE("fishery: the simulator draws the escapement law (chi-square)", "[fishery]") {
  // 20000 seasons per case from a fixed stream; cells with expected count >= 5 kept, the rest
  // pooled. A correct simulator exceeds the upper 1e-9 quantile with probability 1e-9 per case.
  const int draws = 20000;
  int index = 0;
  for (const Case& c : law_cases()) {
    if (c.world.boats >= 3 &&
        !(std::count_if(c.efforts.begin(), c.efforts.end(), [](double a) { return a > 0; }) <= 1))
      continue;  // the n >= 3 symmetric law is an approximation, tested below
    Rng rng = derive_stream(20030821, static_cast<std::uint64_t>(index++), Purpose::kTest);
    const EscapementLaw law = escapement_law(c.world, c.f, c.efforts);
    std::vector<double> counts(law.law.p.size(), 0.0);
    for (int i = 0; i < draws; ++i) {
      const FisherySeason s = sample_fishery_season(c.world, c.f, c.efforts, rng);
      REQUIRE(s.escapement >= law.law.lo);
      REQUIRE(s.escapement <= law.law.hi());
      counts[static_cast<std::size_t>(s.escapement - law.law.lo)] += 1;
    }
    double stat = 0, pooled_expected = 0, pooled_observed = 0;
    int cells = 0;
    for (std::size_t i = 0; i < counts.size(); ++i) {
      const double expected = draws * law.law.p[i];
      if (expected >= 5) {
        stat += (counts[i] - expected) * (counts[i] - expected) / expected;
        ++cells;
      } else {
        pooled_expected += expected;
        pooled_observed += counts[i];
      }
    }
    if (pooled_expected > 0) {
      stat += (pooled_observed - pooled_expected) * (pooled_observed - pooled_expected) /
              std::max(pooled_expected, 1e-300);
      ++cells;
    }
    INFO("n " << c.world.boats << " f " << c.f << " a0 " << c.efforts[0] << " cells " << cells);
    if (cells <= 1) {
      CHECK(counts[0] == draws);  // a point mass
      continue;
    }
    CHECK(stat < chi_square_threshold(cells - 1));
  }
}

TEST_CASE("fishery: sampled catches match the expected catch - also for n = 10 at full effort",
          "[fishery]") {
  // |sample mean - E[c]| <= 6 s / sqrt(N): a correct simulator fails with probability about
  // 2e-9 per boat (normal approximation of a mean of 4000 bounded draws).
  FisheryOptions paper;  // n = 10
  const std::vector<double> efforts{1.0, 1.0, 1.0, 1.0, 1.0, 0.5, 0.5, 0.2, 0.0, 1.0};
  Rng rng = derive_stream(20030821, 99, Purpose::kTest);
  const int draws = 4000;
  std::vector<double> sum(10, 0.0), sum2(10, 0.0);
  for (int i = 0; i < draws; ++i) {
    const FisherySeason s = sample_fishery_season(paper, 150000, efforts, rng);
    REQUIRE(std::accumulate(s.region_stock.begin(), s.region_stock.end(), std::int64_t{0}) ==
            150000);
    for (int j = 0; j < 10; ++j) {
      REQUIRE(s.catches[j] <= s.region_stock[j]);
      sum[j] += static_cast<double>(s.catches[j]);
      sum2[j] += static_cast<double>(s.catches[j]) * static_cast<double>(s.catches[j]);
    }
  }
  for (int j = 0; j < 10; ++j) {
    const double mean = sum[j] / draws;
    const double sd = std::sqrt(std::max(0.0, sum2[j] / draws - mean * mean));
    const ExpectedCatch ec = expected_catch(paper, 150000, efforts[j]);
    INFO("boat " << j << " mean " << mean << " expected " << ec.mean);
    CHECK(std::fabs(mean - ec.mean) <= 6 * sd / std::sqrt(double(draws)) + ec.error + 1e-9);
  }
}

TEST_CASE("fishery: the n >= 3 symmetric law's charge covers its distance from the simulator",
          "[fishery]") {
  // The approximation ignores capped regions; its charged total variation must cover the
  // distance between its mean and the sampled mean: |E_law e - mean| <= charge * f + 6 s/sqrt(N).
  FisheryOptions three = small_fishery_options();
  three.boats = 3;
  for (double a : {0.5, 1.0}) {
    const std::vector<double> efforts(3, a);
    const std::int64_t f = 300;
    const EscapementLaw law = escapement_law(three, f, efforts);
    Rng rng = derive_stream(20030821, 100 + static_cast<std::uint64_t>(a * 10), Purpose::kTest);
    double s1 = 0, s2 = 0;
    const int draws = 20000;
    for (int i = 0; i < draws; ++i) {
      const double e =
          static_cast<double>(sample_fishery_season(three, f, efforts, rng).escapement);
      s1 += e;
      s2 += e * e;
    }
    const double mean = s1 / draws, sd = std::sqrt(std::max(0.0, s2 / draws - mean * mean));
    INFO("a " << a << " charge " << law.overflow_charge);
    CHECK(std::fabs(law_mean(law.law) - mean) <=
          (law.overflow_charge + law.law.neglected) * static_cast<double>(f) +
              6 * sd / std::sqrt(double(draws)));
    if (a == 0.5) CHECK(law.overflow_charge < 1e-6);  // lambda = 0.49: caps are negligible
    if (a == 1.0) CHECK(law.overflow_charge > 0.1);   // lambda = 0.98: they are not
  }
}

TEST_CASE("fishery: growth - the stock bound and bad options", "[fishery]") {
  const FisheryOptions o = small_fishery_options();
  // G(e) = round(e exp(R (1 - e / f_max))): G(1000) = round(1000 e^{0.25}) = 1284.
  CHECK(fishery_next_stock(o, 1500, 1000) == 1284);
  CHECK(fishery_next_stock(o, 1500, 0) == 0);
  FisheryOptions pre = o;
  pre.growth = FisheryGrowth::pre_harvest;
  // round(1500 e^{0.125}) - 500 = 1700 - 500.
  CHECK(fishery_next_stock(pre, 1500, 1000) == 1200);
  // Closed: every next stock from a stock <= F is <= F.
  const std::int64_t F = fishery_stock_bound(o);
  for (std::int64_t e = 0; e <= F; ++e) REQUIRE(fishery_next_stock(o, F, e) <= F);
  CHECK(F >= o.initial_stock);

  auto refused = [](auto change) {
    FisheryOptions w = small_fishery_options();
    change(w);
    CHECK_THROWS_AS(w.validate(), InputError);
  };
  refused([](FisheryOptions& w) { w.boats = 0; });
  refused([](FisheryOptions& w) { w.initial_stock = -1; });
  refused([](FisheryOptions& w) { w.initial_stock = 100; });  // below end_below = 200
  refused([](FisheryOptions& w) { w.growth_rate = 0; });
  refused([](FisheryOptions& w) { w.growth_rate = std::nan(""); });
  refused([](FisheryOptions& w) { w.efficiency = 1.5; });
  refused([](FisheryOptions& w) { w.effort_cost = -1; });
  refused([](FisheryOptions& w) { w.gamma = 1; });
  refused([](FisheryOptions& w) { w.carrying_capacity = 0; });
  refused([](FisheryOptions& w) { w.max_seasons = 0; });
  FisheryModelOptions m;
  m.effort_levels = 1;
  CHECK_THROWS_AS(m.validate(o), InputError);
  m.effort_levels = 3;
  m.stock_step = -5;
  CHECK_THROWS_AS(m.validate(o), InputError);
  FisheryOptions ten;  // n = 10: the joint grid is refused (the law is exact only for n <= 2)
  FisheryModelOptions joint;
  joint.actions = FisheryActionSet::joint;
  CHECK_THROWS_AS(joint.validate(ten), InputError);
}

TEST_CASE("fishery: the integer-grid model is a valid MDP with the law's rows", "[fishery]") {
  FisheryModelOptions mo;
  mo.effort_levels = 3;
  const FisheryModel m = fishery_model(tiny_world(), mo);
  CHECK(m.mdp.num_actions() == 9);
  CHECK(m.mdp.is_terminal(0));
  CHECK(m.stocks[1] == 200);
  REQUIRE(m.state_of(400) > 0);
  CHECK(m.law_error < 1e-10);
  // Row of (400, 0.5/1): the probability of ending equals the law's mass of escapements whose
  // next stock is below 200.
  const int s = m.state_of(400);
  const int a = m.action_of({0.5, 1.0});
  REQUIRE(a >= 0);
  const EscapementLaw law = escapement_law(m.world, 400, std::vector<double>{0.5, 1.0});
  double ends = 0;
  for (std::size_t i = 0; i < law.law.p.size(); ++i)
    if (fishery_next_stock(m.world, 400, law.law.lo + static_cast<std::int64_t>(i)) < 200)
      ends += law.law.p[i];
  double model_ends = 0;
  for (auto e = m.mdp.row_begin(m.mdp.pair(s, a)); e < m.mdp.row_end(m.mdp.pair(s, a)); ++e)
    if (m.mdp.next_state(e) == 0) model_ends += m.mdp.probability(e);
  CHECK(std::fabs(ends - model_ends) < 1e-12);
  // Rewards: E[c_1] - zeta a_1^2 for boat 1 on every entry of the row.
  const double r1 = expected_catch(m.world, 400, 0.5).mean - 10 * 0.25;
  CHECK(m.mdp.reward(m.mdp.row_begin(m.mdp.pair(s, a)), 0) == Approx(r1).epsilon(1e-14));
}

TEST_CASE("fishery: the Fourier-domain n = 2 law equals the direct mixture within its bound",
          "[fishery]") {
  // The oracle is the direct mixture of convolutions (a different computation: no transform).
  // Both carry their truncation in `neglected`; the Fourier law's also holds the rounding bound
  // of TwoBoatLawTable (worlds/fishery.hpp), so their L1 distance must be below the two
  // neglected masses together. The bound must also be small enough to matter (< 1e-9).
  TwoBoatLawTable table(1024);
  const std::vector<std::int64_t> stocks{200, 731, 1500, 1999};
  const std::vector<std::pair<double, double>> pairs{
      {0.098, 0.098}, {0.49, 0.784}, {0.98, 0.098}, {0.98, 0.98}, {0.5, 0.5}};
  double worst = 0;
  for (const std::int64_t f : stocks)
    for (const auto& [l1, l2] : pairs) {
      INFO("f " << f << " lambda " << l1 << " " << l2);
      const EscapementLaw fourier = table.law(f, l1, l2);
      const PmfWindow direct = two_boat_law_direct(f, l1, l2, 1e-13);
      REQUIRE(two_boat_law_width(f, l1, l2, 1e-13) <= 1024);
      double l1_distance = 0;
      const std::int64_t lo = std::min(fourier.law.lo, direct.lo);
      const std::int64_t hi = std::max(fourier.law.hi(), direct.hi());
      for (std::int64_t e = lo; e <= hi; ++e)
        l1_distance += std::fabs(fourier.law.at(e) - direct.at(e));
      CHECK(l1_distance <= fourier.law.neglected + direct.neglected);
      CHECK(fourier.law.neglected < 1e-9);
      worst = std::max(worst, l1_distance);
    }
  CHECK(table.direct_fallbacks() == 0);
  // A transform too short for the law falls back to the direct mixture, bitwise.
  TwoBoatLawTable short_table(64);
  const EscapementLaw fallback = short_table.law(1500, 0.5, 0.5);
  CHECK(short_table.direct_fallbacks() == 1);
  CHECK(fallback.law.p == two_boat_law_direct(1500, 0.5, 0.5, 1e-13).p);
  CHECK_THROWS_AS(TwoBoatLawTable(1000), std::invalid_argument);
  WARN("largest L1 distance Fourier vs direct: " << worst);
}

TEST_CASE("fishery: the model's values do not depend on how the n = 2 law is computed",
          "[fishery][heavy]") {
  // Both models are exact up to their law errors; by the simulation lemma of
  // fishery_model.hpp two models whose rows are within delta_1 + delta_2 give V* within
  // gamma (delta_1 + delta_2) span / (1 - gamma), span <= (F + 2 zeta) / (1 - gamma).
  FisheryModelOptions mo;
  mo.effort_levels = 4;
  const FisheryModel fourier = fishery_model(tiny_world(), mo);
  mo.fourier_two_boat = false;
  const FisheryModel direct = fishery_model(tiny_world(), mo);
  const OptimalComponents<double> a = optimal_components(fourier.mdp);
  const OptimalComponents<double> b = optimal_components(direct.mdp);
  const double gamma = tiny_world().gamma;
  const double span = (static_cast<double>(fishery_stock_bound(tiny_world())) + 20) / (1 - gamma);
  const double bound = gamma * (fourier.law_error + direct.law_error) * span / (1 - gamma) +
                       a.total.certificate.bound + b.total.certificate.bound;
  REQUIRE(bound < 1e-4);
  double worst = 0;
  for (int s = 1; s < fourier.mdp.num_states(); ++s)
    worst = std::max(worst, std::fabs(a.total.v[s] - b.total.v[s]));
  CHECK(worst <= bound);
}

TEST_CASE("fishery: reference values match Monte-Carlo returns of the real simulator",
          "[fishery]") {
  // The integer-grid model has no grid error, so V^pi(f0) on the model is the value of pi in
  // the world up to the law's truncation (law_error, ~1e-12) and the horizon: episodes stop
  // after max_seasons = 100, which changes a return by at most gamma^100 * max |r| / (1 -
  // gamma). The sample mean of N = 3000 returns must lie within 5.5 s / sqrt(N) of the value
  // (two-sided normal tail 4e-8 per policy) plus that horizon term.
  FisheryModelOptions mo;
  mo.effort_levels = 3;
  const FisheryModel m = fishery_model(tiny_world(), mo);
  const OptimalComponents<double> opt = optimal_components(m.mdp);
  const SelfishComponents<double> sel = selfish_components(m.mdp, {}, &opt.total);
  const int s0 = m.state_of(m.world.initial_stock);
  const double gamma = m.world.gamma;
  const double max_reward = static_cast<double>(fishery_stock_bound(m.world));
  const double horizon = std::pow(gamma, m.world.max_seasons) * max_reward / (1 - gamma);

  auto simulate = [&](const std::vector<int>& policy, std::uint64_t run) {
    Rng rng = derive_stream(20030821, run, Purpose::kEvaluation);
    const int N = 3000;
    double s1 = 0, s2 = 0;
    for (int episode = 0; episode < N; ++episode) {
      std::int64_t f = m.world.initial_stock;
      double ret = 0, discount = 1;
      for (int t = 0; t < m.world.max_seasons; ++t) {
        const int state = m.state_of(f);
        REQUIRE(state > 0);
        const FisherySeason season =
            sample_fishery_season(m.world, f, m.profiles[policy[state]], rng);
        ret += discount * std::accumulate(season.rewards.begin(), season.rewards.end(), 0.0);
        discount *= gamma;
        if (season.ends) break;
        f = season.next_stock;
      }
      s1 += ret;
      s2 += ret * ret;
    }
    const double mean = s1 / N, sd = std::sqrt(std::max(0.0, s2 / N - mean * mean));
    return std::pair{mean, 5.5 * sd / std::sqrt(double(N)) + horizon};
  };
  {
    const auto [mean, band] = simulate(opt.total.policy, 1);
    INFO("V*(f0) " << opt.total.v[s0] << " MC " << mean << " +- " << band);
    CHECK(std::fabs(mean - opt.total.v[s0]) <= band + opt.total.certificate.bound);
  }
  {
    const auto [mean, band] = simulate(sel.policy, 2);
    const double v = sel.policy_values.total_v(s0);
    INFO("V^pi~(f0) " << v << " MC " << mean << " +- " << band);
    // The simulated policy is the chosen pi~ itself, so its own evaluation bound applies (the
    // tie gap in policy_values' certificate covers the other tie-breaks, not simulated here).
    const double bound =
        std::accumulate(sel.evaluation_bound.begin(), sel.evaluation_bound.end(), 0.0);
    REQUIRE(bound < 1e-6);
    CHECK(std::fabs(mean - v) <= band + bound);
  }
}

TEST_CASE(
    "fishery: the policy model - a grid policy's rows are the full model's - a continuous "
    "policy's value matches Monte Carlo",
    "[fishery]") {
  FisheryModelOptions mo;
  mo.effort_levels = 3;
  const FisheryOptions w = tiny_world();
  const FisheryModel full = fishery_model(w, mo);
  const OptimalComponents<double> opt = optimal_components(full.mdp);
  // pi* as an effort policy: every row bitwise the full model's row of pi*(s) (one source of
  // truth: the same rows builder), and so the same values
  const FisheryModel chain = fishery_policy_model(w, mo, [&](std::int64_t stock) {
    return full.profiles[opt.total.policy[full.state_of(stock)]];
  });
  REQUIRE(chain.mdp.num_states() == full.mdp.num_states());
  REQUIRE(chain.mdp.num_actions() == 1);
  for (int s = 1; s < full.mdp.num_states(); ++s) {
    const auto p = full.mdp.pair(s, opt.total.policy[s]), q = chain.mdp.pair(s, 0);
    REQUIRE(chain.mdp.row_end(q) - chain.mdp.row_begin(q) ==
            full.mdp.row_end(p) - full.mdp.row_begin(p));
    for (auto e = full.mdp.row_begin(p), f = chain.mdp.row_begin(q); e < full.mdp.row_end(p);
         ++e, ++f) {
      CHECK(chain.mdp.next_state(f) == full.mdp.next_state(e));
      CHECK(chain.mdp.probability(f) == full.mdp.probability(e));
      for (int j = 0; j < 2; ++j) CHECK(chain.mdp.reward(f, j) == full.mdp.reward(e, j));
    }
  }
  CHECK(chain.profiles[full.state_of(w.initial_stock)] ==
        full.profiles[opt.total.policy[full.state_of(w.initial_stock)]]);
  // A continuous policy off the effort grid: efforts (0.37, 0.61) below 450 fish, (0.12, 0.9)
  // above. Its exact value at f(0) against N = 3000 simulated returns: within 5.5 s / sqrt(N)
  // (two-sided normal tail 4e-8) plus the horizon term gamma^100 max|r| / (1 - gamma) (episodes
  // stop after 100 seasons, the model does not), the model's error (rho + gamma delta span) /
  // (1 - gamma) (fishery_model.hpp) and the evaluation's certified bound.
  auto efforts = [](std::int64_t stock) {
    return stock < 450 ? std::vector<double>{0.37, 0.61} : std::vector<double>{0.12, 0.9};
  };
  const FisheryModel cont = fishery_policy_model(w, mo, efforts);
  const auto values = evaluate_policy(
      cont.mdp,
      Policy<double>::deterministic(cont.mdp, std::vector<int>(cont.mdp.num_states(), 0)));
  REQUIRE(values.certificate.meets_request());
  const int s0 = cont.state_of(w.initial_stock);
  const double v0 = values.total_v(s0);
  const double gamma = w.gamma;
  const double F = static_cast<double>(fishery_stock_bound(w));
  const double horizon = std::pow(gamma, w.max_seasons) * F / (1 - gamma);
  const double model_error =
      2 * (cont.reward_error + gamma * cont.law_error * (F + w.effort_cost) / (1 - gamma)) /
      (1 - gamma);
  Rng rng = derive_stream(20030821, 9, Purpose::kEvaluation);
  const int N = 3000;
  double s1 = 0, s2 = 0;
  for (int k = 0; k < N; ++k) {
    const double ret = learn::fishery_episode(w, efforts, rng).discounted_return;
    s1 += ret;
    s2 += ret * ret;
  }
  const double mean = s1 / N, sd = std::sqrt(std::max(0.0, s2 / N - mean * mean));
  INFO("exact " << v0 << " MC " << mean << " sd " << sd << " model error " << model_error);
  CHECK(std::fabs(mean - v0) <=
        5.5 * sd / std::sqrt(double(N)) + horizon + model_error + values.certificate.bound);
  CHECK(sd > 0);
  // refusals
  CHECK_THROWS_WITH(
      fishery_policy_model(w, mo, [](std::int64_t) { return std::vector<double>{0.5}; }),
      Catch::Contains("1 efforts for 2 boats"));
  CHECK_THROWS_WITH(fishery_policy_model(w, mo,
                                         [](std::int64_t) {
                                           return std::vector<double>{0.5, 1.5};
                                         }),
                    Catch::Contains("must be in [0, 1]"));
  FisheryOptions three = w;
  three.boats = 3;
  CHECK_THROWS_WITH(fishery_policy_model(three, mo, efforts), Catch::Contains("n <= 2"));
}

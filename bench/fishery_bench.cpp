// Fishery learner and arbitration speed (docs/performance.md, "Fishery").
//
//   fishery_bench [--world small|paper] [--episodes N] [--decisions D] [--grid-start L]
//                 [--starts A,B,..] [--symmetric-with-grid] [--xtol X] [--check-every K] [--seeds
//                 S]
//                 [--methods M,..]
//
// 1. Arbitration per decision: a local-Sarsa agent is trained for N episodes of the paper's
//    protocol (through run_fishery_learner's code path is not reusable here, so the same loop
//    with FisheryAgent: epsilon 0.4, alpha 0.1); then D greedy decisions at stocks uniform on
//    [end_below, f(0)] are timed one by one with the continuous arbitrator (NLopt) and with
//    the exact grid maximiser on 11 levels: median and p99 in microseconds, and how often and
//    by how much NLopt falls below the grid optimum.
//    --decisions 0 skips this part.
// 2. Seasons per second of each learner: run_fishery_learner with N episodes (one core), for
//    seeds 0..S-1, with the arbitrator's symmetric starts (--starts; default 0,0.5,1; the
//    decomposed learners use them only without a grid start or with --symmetric-with-grid) and,
//    with --check-every K, how many checked decisions fell below the 11-level grid optimum.
#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "bench_support.hpp"
#include "qdecomp/learn/fishery_learner.hpp"

int main(int argc, char** argv) {
  using namespace qdecomp;
  FisheryOptions world = small_fishery_options();
  std::int64_t episodes = 100;
  int decisions = 2000;
  int grid_start = -1;
  std::vector<double> starts{0.0, 0.5, 1.0};
  std::int64_t check_every = 0;
  int seeds = 1;
  bool symmetric_with_grid = false;
  double xtol = learn::ArbitrationOptions{}.xtol;
  std::vector<learn::LearnMethod> methods{
      learn::LearnMethod::local_q, learn::LearnMethod::local_sarsa, learn::LearnMethod::global_q,
      learn::LearnMethod::global_sarsa};
  auto split = [](const std::string& list) {
    std::vector<std::string> out;
    std::stringstream in(list);
    for (std::string item; std::getline(in, item, ',');) out.push_back(item);
    return out;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return qdecomp::bench::next_value(argc, argv, i); };
    if (a == "--world") {
      const std::string w = next();
      world = w == "paper" ? FisheryOptions{} : small_fishery_options();
    } else if (a == "--episodes") {
      episodes = std::stoll(next());
    } else if (a == "--grid-start") {
      grid_start = std::stoi(next());
    } else if (a == "--decisions") {
      decisions = std::stoi(next());
    } else if (a == "--starts") {
      starts.clear();
      for (const auto& x : split(next())) starts.push_back(std::stod(x));
    } else if (a == "--xtol") {
      xtol = std::stod(next());
    } else if (a == "--symmetric-with-grid") {
      symmetric_with_grid = true;
    } else if (a == "--check-every") {
      check_every = std::stoll(next());
    } else if (a == "--seeds") {
      seeds = std::stoi(next());
    } else if (a == "--methods") {
      methods.clear();
      for (const auto& m : split(next())) methods.push_back(learn::parse_method(m));
    } else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  learn::FisheryProtocol protocol;
  protocol.episodes = episodes;
  learn::FisheryLearnerOptions options;
  options.arbitration.grid_start_levels = grid_start;
  options.arbitration.symmetric_starts = starts;
  options.arbitration.symmetric_with_grid = symmetric_with_grid;
  options.arbitration.xtol = xtol;
  options.check_every = check_every;
  fmt::print("world.boats: {}\n", world.boats);

  // 1. arbitration
  if (decisions > 0) {
    Rng init = derive_stream(2003, 0, Purpose::kLearner), env(1), explore(2);
    learn::FisheryAgent agent(world, options, learn::LearnMethod::local_sarsa, init);
    for (std::int64_t e = 0; e < episodes; ++e) {
      std::int64_t f = world.initial_stock;
      std::vector<double> a = agent.decide(static_cast<double>(f), 0.4, explore);
      for (int t = 0; t < world.max_seasons; ++t) {
        const FisherySeason s = sample_fishery_season(world, f, a, env);
        std::vector<double> next;
        if (!s.ends) next = agent.decide(static_cast<double>(s.next_stock), 0.4, explore);
        agent.update(static_cast<double>(f), a, s.rewards, static_cast<double>(s.next_stock),
                     s.ends, next, 0.1);
        if (s.ends) break;
        f = s.next_stock;
        a = std::move(next);
      }
    }
    learn::FisheryLearnerOptions grid_options = options;
    grid_options.effort_levels = 11;
    std::vector<double> t_nlopt, t_grid;
    int misses = 0;
    double worst = 0;
    Rng stocks(3);
    for (int d = 0; d < decisions; ++d) {
      const double f =
          static_cast<double>(world.end_below) +
          uniform01(stocks) * static_cast<double>(world.initial_stock - world.end_below);
      auto t0 = std::chrono::steady_clock::now();
      const std::vector<double> a = agent.greedy(f);
      t_nlopt.push_back(qdecomp::bench::seconds_since(t0) * 1e6);
      double continuous = 0, grid = 0;
      for (int j = 0; j < world.boats; ++j) continuous += agent.q_value(j, f, a);
      // the grid maximiser on the same value functions
      std::vector<learn::BoatSlice> slices;
      t0 = std::chrono::steady_clock::now();
      const learn::Arbitration g = agent.grid_arbitration(f, 11);
      t_grid.push_back(qdecomp::bench::seconds_since(t0) * 1e6);
      grid = g.value;
      if (grid - continuous > 1e-9 * std::max(1.0, std::abs(grid))) ++misses;
      worst = std::max(worst, grid - continuous);
    }
    auto quantile = [](std::vector<double> v, double q) {
      std::sort(v.begin(), v.end());
      return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
    };
    fmt::print("arbitration.nlopt_us_median: {:.1f}\narbitration.nlopt_us_p99: {:.1f}\n",
               quantile(t_nlopt, 0.5), quantile(t_nlopt, 0.99));
    fmt::print("arbitration.grid11_us_median: {:.1f}\narbitration.grid11_us_p99: {:.1f}\n",
               quantile(t_grid, 0.5), quantile(t_grid, 0.99));
    fmt::print("arbitration.nlopt_below_grid: {} of {}\narbitration.worst_shortfall: {:.6g}\n",
               misses, decisions, worst);
  }

  // 2. seasons per second (and, with --check-every, the arbitrator against the grid)
  for (learn::LearnMethod m : methods) {
    double s = 0, seasons = 0, decided = 0, evaluations = 0, checks = 0, below = 0, short_by = 0;
    for (int seed = 0; seed < seeds; ++seed) {
      const auto t0 = std::chrono::steady_clock::now();
      const auto run = learn::run_fishery_learner(world, options, protocol, m, seed);
      s += qdecomp::bench::seconds_since(t0);
      seasons += static_cast<double>(run->train_seasons + run->test_seasons);
      decided += static_cast<double>(run->checks.decisions);
      evaluations += static_cast<double>(run->checks.evaluations);
      checks += static_cast<double>(run->checks.checks);
      below += static_cast<double>(run->checks.misses);
      short_by = std::max(short_by, run->checks.max_shortfall);
    }
    const std::string n(learn::method_name(m));
    fmt::print("{}.seconds: {:.2f}\n{}.seasons: {:.0f}\n{}.seasons_per_second: {:.0f}\n", n, s, n,
               seasons, n, seasons / s);
    if (decided > 0) fmt::print("{}.evaluations_per_decision: {:.1f}\n", n, evaluations / decided);
    if (checks > 0)
      fmt::print("{}.below_grid: {:.0f} of {:.0f}\n{}.worst_shortfall: {:.6g}\n", n, below, checks,
                 n, short_by);
  }
  fmt::print("peak_rss_mib: {:.1f}\n", qdecomp::bench::peak_rss_kib() / 1024.0);
  return 0;
}

#include "qdecomp/learn/fishery_learner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

#include "qdecomp/mdp/error.hpp"

namespace qdecomp::learn {
namespace {

void require(bool ok, const std::string& what) {
  if (!ok) throw InputError("fishery learner: " + what);
}

}  // namespace

void FisheryProtocol::validate() const {
  require(episodes >= 1, "episodes = " + std::to_string(episodes) + " (must be >= 1)");
  require(test_every >= 1, "test-every = " + std::to_string(test_every) + " (must be >= 1)");
  require(test_episodes >= 1,
          "test episodes = " + std::to_string(test_episodes) + " (must be >= 1)");
  require(alpha_initial > 0 && alpha_initial <= 1 && alpha_after > 0 && alpha_after <= 1,
          "step sizes must be in (0, 1]");
  require(alpha_switch >= 0, "alpha switch must be >= 0");
  require(explore_from >= 0 && explore_from <= 1 && explore_to >= 0 && explore_to <= 1,
          "exploration rates must be in [0, 1]");
  require(explore_over >= 0, "explore-over must be >= 0");
}

double FisheryProtocol::alpha(std::int64_t episode) const {
  return episode < alpha_switch ? alpha_initial : alpha_after;
}

double FisheryProtocol::epsilon(std::int64_t episode) const {
  if (episode >= explore_over || explore_over == 0) return explore_to;
  const double t = static_cast<double>(episode) / static_cast<double>(explore_over);
  return explore_from + (explore_to - explore_from) * t;
}

void FisheryLearnerOptions::validate(const FisheryOptions& world) const {
  require(stock_centres >= 2 && stock_centres <= 64 && own_centres >= 2 && own_centres <= 64 &&
              others_centres >= 2 && others_centres <= 64,
          "RBF centres per axis must be in [2, 64]");
  require(rbf_width > 0 && std::isfinite(rbf_width), "RBF width must be finite and > 0");
  require(hidden >= 1 && hidden <= 100000, "hidden units must be in [1, 100000]");
  require(effort_levels == 0 || (effort_levels >= 2 && effort_levels <= 1001),
          "effort levels = " + std::to_string(effort_levels) + " (0 = continuous, or 2..1001)");
  require(check_every >= 0, "check-every must be >= 0");
  require(check_levels >= 2 && check_levels <= 101, "check levels must be in [2, 101]");
  require(!arbitration.symmetric_starts.empty(), "the arbitrator needs at least one start");
  for (double s : arbitration.symmetric_starts)
    require(s >= 0 && s <= 1, "arbitration starts must be in [0, 1]");
  require(arbitration.max_evaluations >= 1, "arbitration evaluations must be >= 1");
  require(arbitration.grid_start_levels >= -1 && arbitration.grid_start_levels != 1 &&
              arbitration.grid_start_levels <= 11,
          "grid start levels must be -1 (automatic), 0 or in [2, 11]");
  (void)world;
}

// ---------------------------------------------------------------------------------------

struct FisheryAgent::Impl {
  FisheryOptions world;
  FisheryLearnerOptions options;
  LearnMethod method;
  int n = 0;
  double F = 0, clip = 0;
  std::vector<approx::NormalizedRbf3> rbfs;
  std::optional<approx::SigmoidNetwork> net;
  std::vector<double> warm;
  CheckStats checks;  ///< checks.decisions counts the greedy decisions

  approx::NormalizedRbf3& rbf(int j) { return rbfs[options.shared ? 0 : j]; }
  const approx::NormalizedRbf3& rbf(int j) const { return rbfs[options.shared ? 0 : j]; }

  std::vector<BoatSlice> slices(double stock) const {
    std::vector<BoatSlice> out;
    out.reserve(static_cast<std::size_t>(n));
    for (int j = 0; j < n; ++j) out.push_back(rbf(j).slice(stock));
    return out;
  }

  /// The arbitrated maximiser at `stock`, NLopt warm-started from `from`.
  Arbitration arbitrate_from(double stock, const std::vector<double>& from) const {
    if (is_local(method)) {
      const auto s = slices(stock);
      if (options.effort_levels > 0) return maximise_grid(s, options.effort_levels);
      return maximise_nlopt(s, options.arbitration, from);
    }
    if (options.effort_levels > 0)
      return maximise_network_grid(*net, stock, n, options.effort_levels);
    return maximise_network_nlopt(*net, stock, n, options.arbitration, from);
  }

  Arbitration arbitrate(double stock, bool count) {
    Arbitration a = arbitrate_from(stock, warm);
    if (count && is_local(method) && options.effort_levels == 0 && options.check_every > 0 &&
        checks.decisions % options.check_every == 0) {
      const Arbitration g = maximise_grid(slices(stock), options.check_levels);
      ++checks.checks;
      const double shortfall = g.value - a.value;
      if (shortfall > 1e-9 * std::max(1.0, std::abs(g.value))) ++checks.misses;
      checks.max_shortfall = std::max(checks.max_shortfall, shortfall);
    }
    return a;
  }

  Eigen::VectorXd net_input(double stock, const std::vector<double>& a) const {
    Eigen::VectorXd x(n + 1);
    x[0] = stock;
    for (int j = 0; j < n; ++j) x[j + 1] = a[static_cast<std::size_t>(j)];
    return x;
  }

  static double total(const std::vector<double>& a) {
    return std::accumulate(a.begin(), a.end(), 0.0);
  }
};

FisheryAgent::FisheryAgent(const FisheryOptions& world, const FisheryLearnerOptions& options,
                           LearnMethod method, Rng& init)
    : impl_(std::make_unique<Impl>()) {
  world.validate();
  options.validate(world);
  Impl& m = *impl_;
  m.world = world;
  m.options = options;
  m.method = method;
  m.n = world.boats;
  m.F = static_cast<double>(fishery_stock_bound(world));
  m.clip = (m.F + m.n * world.effort_cost) / (1 - world.gamma);
  if (is_local(method)) {
    const std::array<approx::RbfAxis, 3> axes{
        approx::RbfAxis{0, m.F, options.stock_centres}, approx::RbfAxis{0, 1, options.own_centres},
        approx::RbfAxis{0, std::max(1.0, static_cast<double>(m.n - 1)), options.others_centres}};
    const int count = options.shared ? 1 : m.n;
    for (int j = 0; j < count; ++j) m.rbfs.emplace_back(axes, options.rbf_width);
  } else {
    Eigen::VectorXd lo = Eigen::VectorXd::Zero(m.n + 1), hi = Eigen::VectorXd::Ones(m.n + 1);
    hi[0] = m.F;
    m.net.emplace(lo, hi, options.hidden, m.F, init);
  }
}

FisheryAgent::~FisheryAgent() = default;
FisheryAgent::FisheryAgent(FisheryAgent&&) noexcept = default;

LearnMethod FisheryAgent::method() const {
  return impl_->method;
}
const FisheryAgent::CheckStats& FisheryAgent::check_stats() const {
  return impl_->checks;
}

std::vector<double> FisheryAgent::greedy(double stock) {
  Impl& m = *impl_;
  Arbitration a = m.arbitrate(stock, true);
  ++m.checks.decisions;
  m.checks.evaluations += a.evaluations;
  m.warm = a.efforts;
  return a.efforts;
}

std::vector<std::vector<double>> FisheryAgent::greedy_policy(
    const std::vector<std::int64_t>& stocks) const {
  std::vector<std::vector<double>> out;
  std::vector<double> from;  // the first decision starts cold, as a run's first does
  for (std::int64_t f : stocks) {
    Arbitration a = impl_->arbitrate_from(static_cast<double>(f), from);
    from = a.efforts;
    out.push_back(std::move(a.efforts));
  }
  return out;
}

double FisheryAgent::greedy_value(double stock) {
  return impl_->arbitrate(stock, false).value;
}

Arbitration FisheryAgent::grid_arbitration(double stock, int levels) const {
  if (!is_local(impl_->method))
    throw std::invalid_argument("grid_arbitration: only for the decomposed learners");
  return maximise_grid(impl_->slices(stock), levels);
}

std::vector<double> FisheryAgent::decide(double stock, double epsilon, Rng& explore) {
  const Impl& m = *impl_;
  if (uniform01(explore) < epsilon) {
    std::vector<double> a(static_cast<std::size_t>(m.n));
    const int L = m.options.effort_levels;
    for (double& x : a)
      x = L > 0
              ? static_cast<double>(uniform_below(explore, static_cast<std::uint64_t>(L))) / (L - 1)
              : uniform01(explore);
    return a;
  }
  return greedy(stock);
}

double FisheryAgent::q_value(int boat, double stock, const std::vector<double>& a) const {
  const Impl& m = *impl_;
  if (is_local(m.method)) {
    const double A = Impl::total(a);
    const double aj = a[static_cast<std::size_t>(boat)];
    return m.rbf(boat).value({stock, aj, A - aj});
  }
  return m.net->value(m.net_input(stock, a));
}

void FisheryAgent::update(double stock, const std::vector<double>& a,
                          const std::vector<double>& rewards, double next_stock, bool terminal,
                          const std::vector<double>& next_a, double alpha) {
  Impl& m = *impl_;
  const double gamma = m.world.gamma;
  if (is_local(m.method)) {
    // every target from the values before this transition's updates
    const double A = Impl::total(a);
    const double A1 =
        terminal ? 0 : (m.method == LearnMethod::local_sarsa ? Impl::total(next_a) : 0);
    std::vector<double> delta(static_cast<std::size_t>(m.n));
    for (int j = 0; j < m.n; ++j) {
      const auto uj = static_cast<std::size_t>(j);
      double bootstrap = 0;
      if (!terminal) {
        if (m.method == LearnMethod::local_q) {
          const BoatSlice s = m.rbf(j).slice(next_stock);
          bootstrap = m.options.effort_levels > 0
                          ? own_max_grid(s, m.n - 1, m.options.effort_levels).value
                          : own_max_nlopt(s, m.n - 1, m.options.arbitration).value;
        } else {
          bootstrap = m.rbf(j).value({next_stock, next_a[uj], A1 - next_a[uj]});
        }
      }
      const double q = m.rbf(j).value({stock, a[uj], A - a[uj]});
      delta[uj] = std::clamp(rewards[uj] + gamma * bootstrap - q, -m.clip, m.clip);
    }
    for (int j = 0; j < m.n; ++j) {
      const auto uj = static_cast<std::size_t>(j);
      const std::array<double, 3> x{stock, a[uj], A - a[uj]};
      m.rbf(j).add_to_weights(x, alpha * delta[uj] / m.rbf(j).feature_norm2(x));
    }
    return;
  }
  const double r = std::accumulate(rewards.begin(), rewards.end(), 0.0);
  double bootstrap = 0;
  if (!terminal)
    bootstrap = m.method == LearnMethod::global_q ? m.arbitrate(next_stock, false).value
                                                  : m.net->value(m.net_input(next_stock, next_a));
  const Eigen::VectorXd x = m.net_input(stock, a);
  const double q = m.net->value(x);
  const double delta = std::clamp(r + gamma * bootstrap - q, -m.clip, m.clip);
  const Eigen::VectorXd g = m.net->parameter_gradient(x);
  const double g2 = g.squaredNorm();
  if (g2 > 0) m.net->add_to_parameters((alpha * delta / g2) * g);
}

// ---------------------------------------------------------------------------------------

FisheryEpisode fishery_episode(const FisheryOptions& world,
                               const std::function<std::vector<double>(std::int64_t)>& policy,
                               Rng& env, bool record) {
  FisheryEpisode ep;
  std::int64_t f = world.initial_stock;
  double discount = 1;
  for (int t = 0; t < world.max_seasons; ++t) {
    const std::vector<double> a = policy(f);
    const FisherySeason s = sample_fishery_season(world, f, a, env);
    double r = 0;
    for (double x : s.rewards) r += x;
    ep.discounted_return += discount * r;
    discount *= world.gamma;
    if (record) {
      ep.stock.push_back(static_cast<double>(f));
      ep.effort.push_back(std::accumulate(a.begin(), a.end(), 0.0));
    }
    ep.seasons = t + 1;
    f = s.next_stock;
    if (s.ends) break;
  }
  ep.final_stock = static_cast<double>(f);
  if (record) ep.stock.push_back(ep.final_stock);
  return ep;
}

std::optional<FisheryRun> run_fishery_learner(
    const FisheryOptions& world, const FisheryLearnerOptions& options,
    const FisheryProtocol& protocol, LearnMethod method, int seed,
    const std::function<bool()>& stop, const std::vector<FisheryProbe>& probes,
    const std::function<void(const FisheryAgent&, FisheryRun&)>& at_end) {
  protocol.validate();
  const auto t0 = std::chrono::steady_clock::now();
  const std::uint64_t root = protocol.root_seed, run_id = static_cast<std::uint64_t>(seed);
  Rng init = derive_stream(root, run_id, Purpose::kLearner);
  Rng env = derive_stream(root, run_id, Purpose::kEnvironment);
  Rng explore = derive_stream(root, run_id, Purpose::kExploration);
  Rng test = derive_stream(root, run_id, Purpose::kEvaluation);
  FisheryAgent agent(world, options, method, init);
  FisheryRun run;
  run.method = method;
  run.seed = seed;
  auto greedy = [&](std::int64_t f) { return agent.greedy(static_cast<double>(f)); };
  for (std::int64_t episode = 0; episode < protocol.episodes; ++episode) {
    const double alpha = protocol.alpha(episode), eps = protocol.epsilon(episode);
    std::int64_t f = world.initial_stock;
    std::vector<double> a = agent.decide(static_cast<double>(f), eps, explore);
    for (int t = 0; t < world.max_seasons; ++t) {
      const FisherySeason s = sample_fishery_season(world, f, a, env);
      ++run.train_seasons;
      const bool truncated = !s.ends && t + 1 == world.max_seasons;
      const bool continues = !s.ends && !truncated;
      std::vector<double> next;
      if (is_sarsa(method) && !s.ends)
        next = agent.decide(static_cast<double>(s.next_stock), eps, explore);
      agent.update(static_cast<double>(f), a, s.rewards, static_cast<double>(s.next_stock), s.ends,
                   next, alpha);
      if (!continues) break;
      if (!is_sarsa(method)) next = agent.decide(static_cast<double>(s.next_stock), eps, explore);
      f = s.next_stock;
      a = std::move(next);
    }
    if ((episode + 1) % protocol.test_every == 0 || episode + 1 == protocol.episodes) {
      if (stop && stop()) return std::nullopt;
      FisheryCheckpoint c;
      c.episode = episode + 1;
      c.train_seasons = run.train_seasons;
      std::vector<double> values;
      for (int k = 0; k < protocol.test_episodes; ++k) {
        const FisheryEpisode ep = fishery_episode(world, greedy, test);
        values.push_back(ep.discounted_return);
        c.seasons += ep.seasons;
        c.final_stock += ep.final_stock;
        run.test_seasons += ep.seasons;
      }
      const double K = static_cast<double>(protocol.test_episodes);
      c.value = std::accumulate(values.begin(), values.end(), 0.0) / K;
      double ss = 0;
      for (double v : values) ss += (v - c.value) * (v - c.value);
      c.value_sd = values.size() > 1 ? std::sqrt(ss / (K - 1)) : 0;
      c.seasons /= K;
      c.final_stock /= K;
      run.checkpoints.push_back(c);
    }
  }
  Rng trajectory = derive_stream(root, run_id, "fishery-trajectory");
  const FisheryEpisode ep = fishery_episode(world, greedy, trajectory, true);
  run.trajectory_stock = ep.stock;
  run.trajectory_effort = ep.effort;
  run.checks = agent.check_stats();
  for (const FisheryProbe& p : probes) {
    if (static_cast<int>(p.efforts.size()) != world.boats)
      throw std::invalid_argument("run_fishery_learner: a probe's efforts are not n values");
    std::vector<double> v;
    const int count = is_local(method) ? world.boats : 1;
    for (int j = 0; j < count; ++j) v.push_back(agent.q_value(j, p.stock, p.efforts));
    run.probe_values.push_back(std::move(v));
  }
  if (at_end) at_end(agent, run);
  run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return run;
}

}  // namespace qdecomp::learn

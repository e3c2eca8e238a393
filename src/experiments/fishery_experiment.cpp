#include "qdecomp/experiments/fishery_experiment.hpp"

#include <fmt/format.h>

#include <boost/math/distributions/students_t.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <mutex>
#include <numeric>
#include <set>
#include <sstream>

#include <Eigen/Cholesky>
#include <Eigen/Core>

#include "qdecomp/approx/rbf.hpp"
#include "qdecomp/experiments/learned_columns.hpp"
#include "qdecomp/experiments/resumable_runs.hpp"
#include "qdecomp/learn/runner.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/random/rng.hpp"

namespace qdecomp::experiments {

using learn::FisheryCheckpoint;
using learn::FisheryProbe;
using learn::FisheryRun;
using learn::LearnMethod;
using learn::method_name;
using learn::run_jobs;

// ---------------------------------------------------------------------------------------
// Options and run files
// ---------------------------------------------------------------------------------------

void FisheryExperimentOptions::validate() const {
  world.validate();
  protocol.validate();
  learner.validate(world);
  if (exact_greedy) {
    greedy_model.validate(world);
    if (world.boats >= 3)
      throw InputError(
          "fishery experiment: exact greedy values need n <= 2 boats (the season "
          "law of an arbitrary effort profile is exact only there)");
  }
  auto fail = [](const std::string& m) { throw InputError("fishery experiment: " + m); };
  if (methods.empty()) fail("no methods");
  for (std::size_t i = 0; i < methods.size(); ++i)
    for (std::size_t k = 0; k < i; ++k)
      if (methods[i] == methods[k])
        fail(std::string("method ") + method_name(methods[i]) + " twice");
  if (seeds < 1 || seeds > 100000)
    fail("seeds = " + std::to_string(seeds) + " (must be in [1, 100000])");
  if (threads < 1) fail("threads = " + std::to_string(threads) + " (must be >= 1)");
}

namespace {

std::string describe_world(const FisheryOptions& o) {
  return fmt::format(
      "boats={} f0={} R={:.17g} f_max={:.17g} eta={:.17g} zeta={:.17g} gamma={:.17g} "
      "max_seasons={} end_below={} growth={}",
      o.boats, o.initial_stock, o.growth_rate, o.carrying_capacity, o.efficiency, o.effort_cost,
      o.gamma, o.max_seasons, o.end_below, to_string(o.growth));
}

std::string join(const std::vector<double>& v, const char* sep = " ") {
  std::string out;
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + g17(v[i]);
  return out;
}

bool parse_list(const std::string& text, std::vector<double>& out) {
  out.clear();
  std::istringstream in(text);
  std::string tok;
  while (in >> tok) {
    double x = 0;
    if (!parse_double(tok, x)) return false;
    out.push_back(x);
  }
  return true;
}

const char* kFisheryRunHeader = "episode,train_seasons,value,value_sd,seasons,final_stock";

}  // namespace

std::string FisheryExperimentOptions::fingerprint(LearnMethod method, int seed) const {
  const auto& p = protocol;
  const auto& l = learner;
  std::string starts;
  for (double s : l.arbitration.symmetric_starts) starts += (starts.empty() ? "" : ",") + g17(s);
  return fmt::format(
             "qdecomp fishery run v2; method={} seed={} root_seed={} episodes={} test_every={} "
             "test_episodes={} alpha={}/{}/{} explore={}->{}/{} rbf={}x{}x{}/{} shared={} "
             "hidden={} "
             "effort_levels={} starts={} symmetric_with_grid={} grid_start={} xtol={} "
             "max_evaluations={} "
             "check_every={} "
             "check_levels={}; "
             "world: {}",
             method_name(method), seed, p.root_seed, p.episodes, p.test_every, p.test_episodes,
             g17(p.alpha_initial), p.alpha_switch, g17(p.alpha_after), g17(p.explore_from),
             g17(p.explore_to), p.explore_over, l.stock_centres, l.own_centres, l.others_centres,
             g17(l.rbf_width), l.shared ? 1 : 0, l.hidden, l.effort_levels, starts,
             l.arbitration.symmetric_with_grid ? 1 : 0, l.arbitration.grid_start_for(world.boats),
             g17(l.arbitration.xtol), l.arbitration.max_evaluations, l.check_every, l.check_levels,
             describe_world(world)) +
         (exact_greedy ? fmt::format(" exact_greedy=1 stock_step={} tail={} fourier={}",
                                     greedy_model.stock_step, g17(greedy_model.tail),
                                     greedy_model.fourier_two_boat ? 1 : 0)
                       : std::string());
}

std::string fishery_run_csv(const FisheryRun& run, const std::string& fingerprint) {
  std::string out = "# " + fingerprint + "\n" + kFisheryRunHeader + "\n";
  for (const auto& c : run.checkpoints)
    out += fmt::format("{},{},{},{},{},{}\n", c.episode, c.train_seasons, g17(c.value),
                       g17(c.value_sd), g17(c.seasons), g17(c.final_stock));
  out += "# trajectory_stock " + join(run.trajectory_stock) + "\n";
  out += "# trajectory_effort " + join(run.trajectory_effort) + "\n";
  for (std::size_t p = 0; p < run.probe_values.size(); ++p)
    out += fmt::format("# probe {} {}\n", p, join(run.probe_values[p]));
  if (!std::isnan(run.exact_greedy_value))
    out += fmt::format("# exact_greedy {} {}\n", g17(run.exact_greedy_value),
                       g17(run.exact_greedy_bound));
  out += fmt::format(
      "# end train_seasons={} test_seasons={} checks={} misses={} max_shortfall={} decisions={} "
      "evaluations={}\n",
      run.train_seasons, run.test_seasons, run.checks.checks, run.checks.misses,
      g17(run.checks.max_shortfall), run.checks.decisions, run.checks.evaluations);
  return with_checksum(std::move(out));
}

std::optional<FisheryRun> parse_fishery_run_csv(const std::string& text,
                                                const std::string& fingerprint, LearnMethod method,
                                                int seed) {
  const auto body = checked_body(text);
  if (!body) return std::nullopt;
  std::istringstream in{std::string(*body)};
  std::string line;
  if (!std::getline(in, line) || line != "# " + fingerprint) return std::nullopt;
  if (!std::getline(in, line) || line != kFisheryRunHeader) return std::nullopt;
  FisheryRun run;
  run.method = method;
  run.seed = seed;
  run.resumed = true;
  bool ended = false;
  auto field = [](const std::string& tok, const char* key, auto& x) {
    const std::string k = std::string(key) + "=";
    if (tok.rfind(k, 0) != 0) return false;
    if constexpr (std::is_same_v<std::decay_t<decltype(x)>, double>)
      return parse_double(tok.substr(k.size()), x);
    else
      return parse_int(tok.substr(k.size()), x);
  };
  while (std::getline(in, line)) {
    if (line.rfind("# trajectory_stock", 0) == 0) {
      if (!parse_list(line.substr(18), run.trajectory_stock)) return std::nullopt;
      continue;
    }
    if (line.rfind("# trajectory_effort", 0) == 0) {
      if (!parse_list(line.substr(19), run.trajectory_effort)) return std::nullopt;
      continue;
    }
    if (line.rfind("# probe ", 0) == 0) {
      std::istringstream p(line.substr(8));
      std::size_t index = 0;
      if (!(p >> index) || index != run.probe_values.size()) return std::nullopt;
      std::string rest;
      std::getline(p, rest);
      std::vector<double> v;
      if (!parse_list(rest, v)) return std::nullopt;
      run.probe_values.push_back(std::move(v));
      continue;
    }
    if (line.rfind("# exact_greedy ", 0) == 0) {
      std::istringstream e(line.substr(15));
      std::string v, b, extra;
      if (!(e >> v >> b) || (e >> extra) || !parse_double(v, run.exact_greedy_value) ||
          !parse_double(b, run.exact_greedy_bound))
        return std::nullopt;
      continue;
    }
    if (line.rfind("# end ", 0) == 0) {
      std::istringstream e(line.substr(6));
      std::string t[7];
      for (auto& x : t) e >> x;
      if (!field(t[0], "train_seasons", run.train_seasons) ||
          !field(t[1], "test_seasons", run.test_seasons) ||
          !field(t[2], "checks", run.checks.checks) || !field(t[3], "misses", run.checks.misses) ||
          !field(t[4], "max_shortfall", run.checks.max_shortfall) ||
          !field(t[5], "decisions", run.checks.decisions) ||
          !field(t[6], "evaluations", run.checks.evaluations))
        return std::nullopt;
      ended = true;
      break;
    }
    const std::vector<std::string> f = split_commas(line);
    if (f.size() != 6) return std::nullopt;
    FisheryCheckpoint c;
    if (!parse_int(f[0], c.episode) || !parse_int(f[1], c.train_seasons) ||
        !parse_double(f[2], c.value) || !parse_double(f[3], c.value_sd) ||
        !parse_double(f[4], c.seasons) || !parse_double(f[5], c.final_stock))
      return std::nullopt;
    run.checkpoints.push_back(c);
  }
  if (!ended || run.checkpoints.empty()) return std::nullopt;
  return run;
}

std::vector<FisheryProbe> fishery_probes(const FisheryOptions& world,
                                         const FisheryReference* reference, std::uint64_t root_seed,
                                         int trajectory_stocks) {
  std::vector<FisheryProbe> out;
  const double f0 = static_cast<double>(world.initial_stock);
  if (!reference) {
    for (int k = 0; k <= 4; ++k)
      out.push_back({f0, std::vector<double>(static_cast<std::size_t>(world.boats), k / 4.0)});
    return out;
  }
  const FisheryModel& m = reference->model;
  std::vector<std::int64_t> stocks{world.initial_stock};
  Rng stream = derive_stream(root_seed, 0, "fishery-trajectory");
  const auto ep = learn::fishery_episode(
      world, reference_policy(m, reference->optimal.total.policy), stream, true);
  for (double f : ep.stock) {
    if (static_cast<int>(stocks.size()) > trajectory_stocks) break;
    if (f < static_cast<double>(world.end_below)) break;
    auto it = std::lower_bound(m.stocks.begin() + 1, m.stocks.end(), static_cast<std::int64_t>(f));
    if (it == m.stocks.end()) --it;
    if (it != m.stocks.begin() + 1 &&
        f - static_cast<double>(*(it - 1)) <= static_cast<double>(*it) - f)
      --it;
    if (std::find(stocks.begin(), stocks.end(), *it) == stocks.end()) stocks.push_back(*it);
  }
  for (std::int64_t f : stocks)
    for (const auto& profile : m.profiles) out.push_back({static_cast<double>(f), profile});
  return out;
}

FisheryRuns reproduce_fishery_runs(const FisheryExperimentOptions& o,
                                   const std::vector<FisheryProbe>& probes) {
  o.validate();
  std::filesystem::create_directories(o.run_dir);
  auto say = [&](const std::string& m) {
    if (o.progress) o.progress(m);
  };
  const std::vector<MethodSeed> jobs = shard_jobs(o.methods, o.seeds, o.shard, o.shards);
  auto path_of = [&](const MethodSeed& j) {
    return o.run_dir / fmt::format("{}-seed{:03d}.csv", method_name(j.method), j.seed);
  };
  // the probes are part of what a run file holds: a file written for other probes is rerun
  const std::string probe_tag = fmt::format("{:016x}", [&] {
    std::string all;
    for (const auto& p : probes) all += g17(p.stock) + ":" + join(p.efforts, ",") + ";";
    return fnv1a64(all);
  }());
  auto fp_of = [&](const MethodSeed& j) {
    return o.fingerprint(j.method, j.seed) + " probes=" + probe_tag;
  };
  {
    std::vector<std::pair<std::string, std::string>> planned_files;
    for (const MethodSeed& j : jobs)
      planned_files.emplace_back(path_of(j).filename().string(), fp_of(j));
    prepare_run_files(o.run_dir, planned_files, o.force, say);
  }
  ResumableRunSpec<MethodSeed, FisheryRun> spec;
  spec.path = path_of;
  spec.fingerprint = fp_of;
  spec.parse = [](const std::string& text, const std::string& fp, const MethodSeed& j) {
    return parse_fishery_run_csv(text, fp, j.method, j.seed);
  };
  const std::vector<std::int64_t> greedy_stocks =
      o.exact_greedy ? fishery_stock_grid(o.world, o.greedy_model.stock_step)
                     : std::vector<std::int64_t>{};
  spec.compute = [&](const MethodSeed& j, const std::function<bool()>& should_stop) {
    std::function<void(const learn::FisheryAgent&, FisheryRun&)> at_end;
    if (o.exact_greedy)
      at_end = [&](const learn::FisheryAgent& agent, FisheryRun& run) {
        const auto policy = agent.greedy_policy(greedy_stocks);
        FisheryModelOptions mo = o.greedy_model;
        mo.threads = 1;  // the runs are the parallel jobs
        const FisheryPolicyValue v = fishery_policy_value(o.world, mo, [&](std::int64_t f) {
          const auto it = std::lower_bound(greedy_stocks.begin(), greedy_stocks.end(), f);
          return policy[static_cast<std::size_t>(it - greedy_stocks.begin())];
        });
        run.exact_greedy_value = v.value;
        run.exact_greedy_bound = v.bound;
      };
    return learn::run_fishery_learner(o.world, o.learner, o.protocol, j.method, j.seed, should_stop,
                                      probes, at_end);
  };
  spec.text = [](const FisheryRun& run, const std::string& fp) { return fishery_run_csv(run, fp); };
  spec.name = [](const MethodSeed& j) {
    return fmt::format("{} seed {}", method_name(j.method), j.seed);
  };
  spec.describe = [](const FisheryRun& run) {
    return fmt::format("{:.1f} s, {} training + {} test seasons, final test value {:.6g}",
                       run.seconds, run.train_seasons, run.test_seasons,
                       run.checkpoints.back().value);
  };
  auto done = run_resumable(jobs, o.threads, spec, o.progress, o.interrupted);
  FisheryRuns r;
  r.computed = done.computed;
  r.resumed = done.resumed;
  r.interrupted = done.interrupted;
  for (auto& d : done.runs)
    if (d) r.runs.push_back(std::move(*d));
  return r;
}

// ---------------------------------------------------------------------------------------
// Reference policies in the simulator
// ---------------------------------------------------------------------------------------

std::function<std::vector<double>(std::int64_t)> reference_policy(const FisheryModel& model,
                                                                  const std::vector<int>& policy) {
  // grid stocks (states 1..K, increasing)
  return [&model, &policy](std::int64_t f) {
    const auto& st = model.stocks;
    auto it = std::lower_bound(st.begin() + 1, st.end(), f);
    std::size_t s;
    if (it == st.end())
      s = st.size() - 1;
    else if (it == st.begin() + 1 || *it == f)
      s = static_cast<std::size_t>(it - st.begin());
    else {
      const std::size_t hi = static_cast<std::size_t>(it - st.begin());
      s = (f - st[hi - 1] <= st[hi] - f) ? hi - 1 : hi;
    }
    const int a = policy[s];
    if (a < 0) throw std::logic_error("reference_policy: no action at a live stock");
    return model.profiles[static_cast<std::size_t>(a)];
  };
}

bool FisheryMonteCarlo::contains() const {
  return std::abs(mean - reference) <= half_width + reference_bound;
}

namespace {

/// The model's error on a total value at f(0): n per-component errors plus the horizon.
double total_model_error(const FisheryReference& r) {
  return r.model.world.boats * r.component_model_error() + r.horizon_error();
}

}  // namespace

std::vector<FisheryMonteCarlo> fishery_reference_check(const FisheryReference& r, int episodes,
                                                       std::uint64_t root_seed, double level) {
  if (!(level > 0 && level < 1))
    throw std::invalid_argument("fishery_reference_check: level must be in (0, 1)");
  std::vector<FisheryMonteCarlo> out;
  const int s0 = r.initial_state;
  const double err = total_model_error(r);
  auto check = [&](const std::string& name, const std::vector<int>& policy, double value,
                   double bound, std::uint64_t run) {
    FisheryMonteCarlo mc;
    mc.name = name;
    mc.reference = value;
    mc.reference_bound = bound + err;
    const FisheryOptions& w = r.model.world;
    mc.vacuous = mc.reference_bound >
                 0.1 * (static_cast<double>(fishery_stock_bound(w)) + w.boats * w.effort_cost) /
                     (1 - w.gamma);
    mc.episodes = episodes;
    Rng env = derive_stream(root_seed, run, "fishery-reference-monte-carlo");
    const auto act = reference_policy(r.model, policy);
    std::vector<double> v;
    v.reserve(static_cast<std::size_t>(episodes));
    for (int e = 0; e < episodes; ++e)
      v.push_back(learn::fishery_episode(r.model.world, act, env).discounted_return);
    const SeedSummary s = summarize(v);
    mc.mean = s.mean;
    // two-sided: t_{R-1}(1 - (1 - level) / 2) sd / sqrt(R)
    mc.level = level;
    const double t =
        episodes >= 2
            ? boost::math::quantile(boost::math::complement(
                  boost::math::students_t(static_cast<double>(episodes - 1)), (1 - level) / 2))
            : std::numeric_limits<double>::infinity();
    mc.half_width = t * s.sd / std::sqrt(static_cast<double>(episodes));
    out.push_back(mc);
  };
  double sel_bound = 0;
  for (double b : r.selfish.evaluation_bound) sel_bound += b;
  check("pi* (optimal)", r.optimal.total.policy, r.optimal.total.v[static_cast<std::size_t>(s0)],
        r.optimal.total.certificate.bound, 0);
  check("pi~ (arbitrated selfish)", r.selfish.policy, r.selfish.policy_values.total_v(s0),
        sel_bound, 1);
  if (!r.independent_policy.empty())
    check("independent selfish", r.independent_policy, r.independent.total_v(s0),
          r.independent.certificate.bound, 2);
  return out;
}

FisheryProjection fishery_rbf_floor(const FisheryReference& r,
                                    const learn::FisheryLearnerOptions& learner, int episodes,
                                    std::uint64_t root_seed) {
  const FisheryModel& m = r.model;
  const FisheryOptions& w = m.world;
  // the grid stocks visited by pi* and pi~ (nearest grid stock of every simulated stock)
  std::set<std::int64_t> visited;
  for (const std::vector<int>* policy : {&r.optimal.total.policy, &r.selfish.policy}) {
    const auto act = reference_policy(m, *policy);
    Rng env = derive_stream(root_seed, 0, "fishery-rbf-floor");
    for (int e = 0; e < episodes; ++e) {
      const auto ep = learn::fishery_episode(w, act, env, true);
      for (double f : ep.stock)
        if (f >= static_cast<double>(w.end_below)) {
          const auto it =
              std::lower_bound(m.stocks.begin() + 1, m.stocks.end(), static_cast<std::int64_t>(f));
          visited.insert(it == m.stocks.end() ? m.stocks.back() : *it);
        }
    }
  }
  const double F = static_cast<double>(fishery_stock_bound(w));
  const approx::NormalizedRbf3 basis(
      {approx::RbfAxis{0, F, learner.stock_centres}, approx::RbfAxis{0, 1, learner.own_centres},
       approx::RbfAxis{0, std::max(1.0, static_cast<double>(w.boats - 1)), learner.others_centres}},
      learner.rbf_width);
  const int P = static_cast<int>(m.profiles.size());
  const int rows = static_cast<int>(visited.size()) * P;
  Eigen::MatrixXd phi(rows, basis.size());
  Eigen::VectorXd selfish(rows), optimal(rows);
  int row = 0;
  for (std::int64_t f : visited) {
    const int s = m.state_of(f);
    for (int a = 0; a < P; ++a, ++row) {
      const auto& prof = m.profiles[static_cast<std::size_t>(a)];
      const double A = std::accumulate(prof.begin(), prof.end(), 0.0);
      phi.row(row) = basis.features({static_cast<double>(f), prof[0], A - prof[0]}).transpose();
      selfish[row] = r.selfish.selfish[0].Q(s, a);
      optimal[row] = r.symmetric.Q(0, s, a);
    }
  }
  Eigen::MatrixXd normal = phi.transpose() * phi;
  const double ridge = 1e-12 * normal.trace();
  normal.diagonal().array() += ridge;
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(normal);
  FisheryProjection out;
  out.rows = rows;
  out.stocks = static_cast<int>(visited.size());
  auto fit = [&](const Eigen::VectorXd& y, double& rms, double& mx, double& scale) {
    const Eigen::VectorXd w2 = ldlt.solve(phi.transpose() * y);
    const Eigen::VectorXd res = phi * w2 - y;
    rms = std::sqrt(res.squaredNorm() / static_cast<double>(rows));
    mx = res.cwiseAbs().maxCoeff();
    scale = std::sqrt(y.squaredNorm() / static_cast<double>(rows));
  };
  fit(selfish, out.selfish_rms, out.selfish_max, out.selfish_scale);
  fit(optimal, out.optimal_rms, out.optimal_max, out.optimal_scale);
  return out;
}

}  // namespace qdecomp::experiments

#include "qdecomp/experiments/racetrack_experiment.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <exception>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "qdecomp/experiments/format.hpp"
#include "qdecomp/experiments/gnuplot.hpp"
#include "qdecomp/experiments/learned_columns.hpp"
#include "qdecomp/experiments/resumable_runs.hpp"
#include "qdecomp/experiments/run_file.hpp"
#include "qdecomp/learn/runner.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/graph.hpp"
#include "qdecomp/mdp/policy.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/random/rng.hpp"

namespace qdecomp::experiments {

using learn::Exploration;
using learn::Learner;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::method_name;
using learn::run_jobs;
using learn::ScheduleUnit;
using learn::Simulator;
using learn::StepSize;

namespace {

constexpr double kUnit = 0x1p-53;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Phi(s) as the nearest doubles, and max |Phi|.
std::vector<double> potential_doubles(const RacetrackWorld& world, double* max_abs) {
  std::vector<double> phi(static_cast<std::size_t>(world.num_states()));
  double m = 0;
  for (int s = 0; s < world.num_states(); ++s) {
    phi[s] = to_double_nearest(world.potential(s));
    m = std::max(m, std::abs(phi[s]));
  }
  if (max_abs) *max_abs = m;
  return phi;
}

/// Rounds up a non-negative bound computation a little (the few double operations that
/// combine certified bounds).
double pad(double b) {
  return b * (1 + 1e-12) + std::numeric_limits<double>::denorm_min();
}

struct ValueContext {
  std::vector<int> start;   ///< the start states, uniform (evaluate_horizon's exact uniform law)
  std::vector<double> phi;  ///< Phi(s), nearest doubles (relative error <= 2^-53)
  double phi_max = 0, phi_start = 0;
};

ValueContext value_context(const RacetrackWorld& world) {
  ValueContext c;
  for (const auto& s : world.start_states()) c.start.push_back(world.encode(s));
  c.phi = potential_doubles(world, &c.phi_max);
  for (int s : c.start) c.phi_start += c.phi[s];
  c.phi_start /= static_cast<double>(c.start.size());
  return c;
}

/// Shaped, unshaped return and collisions of one evaluation, with certified bounds.
struct Derived {
  double unshaped, unshaped_bound, shaped, shaped_bound, collisions, collisions_bound;
};

Derived derive(const RacetrackWorld& world, const ValueContext& c, const HorizonValues<double>& h) {
  Derived d;
  d.shaped = h.total_return;
  d.shaped_bound = h.total_bound;
  // unshaped = shaped - E[Phi(s_stop)] + E[Phi(s_0)]. The final bound covers the rounding of
  // Phi to double (final_function_error = 2^-53); E[Phi(s_0)] (0 on the default start line)
  // is a mean of n doubles: within 2^-53 phi_max (n + 2) of the exact mean.
  const double phi_stop = h.final_expectation.at(0);
  d.unshaped = h.total_return - phi_stop + c.phi_start;
  const double start_error = kUnit * c.phi_max * static_cast<double>(c.start.size() + 2);
  d.unshaped_bound = pad(h.total_bound + h.final_bound.at(0) + start_error +
                         4 * kUnit * (std::abs(d.unshaped) + std::abs(phi_stop) + c.phi_max));
  const double cr = to_double_nearest(world.options().collision_reward);
  if (cr != 0) {
    d.collisions = h.component_return.at(1) / cr;
    // cr is exact here (an integer or a dyadic) only if it is a double; its own rounding is
    // relative 2^-53 of the result.
    d.collisions_bound =
        pad(h.component_bound.at(1) / std::abs(cr) + 4 * kUnit * std::abs(d.collisions));
  } else {
    d.collisions = kNaN;
    d.collisions_bound = kNaN;
  }
  return d;
}

RacetrackPolicyValue policy_value(const RacetrackWorld& world, const DecomposedMdp<double>& model,
                                  const ValueContext& c, const std::vector<int>& policy,
                                  std::string name, bool with_lap_values,
                                  double tail_tolerance = 1e-12) {
  RacetrackPolicyValue v;
  v.name = std::move(name);
  HorizonOptions ho;
  ho.horizon = world.options().max_episode_steps;
  ho.tail_tolerance = tail_tolerance;
  ho.final_state_functions = {c.phi};
  ho.final_function_error = kUnit;
  v.truncated = evaluate_horizon(model, policy, c.start, ho);
  const Derived d = derive(world, c, v.truncated);
  v.unshaped = d.unshaped;
  v.unshaped_bound = d.unshaped_bound;
  v.shaped = d.shaped;
  v.shaped_bound = d.shaped_bound;
  v.collisions = d.collisions;
  v.collisions_bound = d.collisions_bound;
  v.steps = v.truncated.expected_steps;
  v.steps_bound = v.truncated.steps_bound;
  v.lap_probability = v.truncated.termination_probability;
  v.lap_probability_bound = v.truncated.probability_bound;
  if (!with_lap_values) return v;
  // Proper from the start states? (graph analysis of the policy; then the long-horizon
  // evaluation below terminates early with a certified tail bound.)
  const std::vector<int> improper =
      improper_states(model, Policy<double>::deterministic(model, policy));
  v.proper_from_start = true;
  for (int s : c.start)
    if (std::binary_search(improper.begin(), improper.end(), s)) v.proper_from_start = false;
  if (!v.proper_from_start) return v;
  HorizonOptions lo;
  lo.horizon = 10'000'000;
  lo.tail_tolerance = 1e-10;
  lo.final_state_functions = {c.phi};
  lo.final_function_error = kUnit;
  const HorizonValues<double> lap = evaluate_horizon(model, policy, c.start, lo);
  if (lap.steps_computed >= lo.horizon) return v;  // no early stop: no per-lap claim
  const Derived ld = derive(world, c, lap);
  v.has_lap_values = true;
  v.lap_unshaped = ld.unshaped;
  v.lap_unshaped_bound = ld.unshaped_bound;
  v.lap_steps = lap.expected_steps;
  v.lap_steps_bound = lap.steps_bound;
  v.lap_collisions = ld.collisions;
  v.lap_collisions_bound = ld.collisions_bound;
  return v;
}

std::string fmt_value(double x, double bound) {
  if (std::isnan(x)) return "n/a";
  // Digits down to the bound (at least 4 significant, at most 10 decimals).
  int decimals = 4;
  if (bound > 0 && std::isfinite(bound))
    decimals = std::clamp(static_cast<int>(std::ceil(-std::log10(bound))) - 1, 2, 10);
  return fmt::format("{:.{}f}", x, decimals);
}

}  // namespace

RacetrackPolicyValue racetrack_policy_value(const RacetrackWorld& world,
                                            const DecomposedMdp<double>& model,
                                            const std::vector<int>& policy, std::string name,
                                            bool with_lap_values) {
  const ValueContext c = value_context(world);
  return policy_value(world, model, c, policy, std::move(name), with_lap_values);
}

RacetrackReferences racetrack_references(const RacetrackWorld& world,
                                         const DecomposedMdp<double>& model,
                                         const ReferenceRequest& request) {
  const auto t0 = std::chrono::steady_clock::now();
  RacetrackReferences r;
  r.stats.states = model.num_states();
  r.stats.nonterminal_states = world.num_nonterminal_states();
  r.stats.pairs = model.num_pairs();
  r.stats.entries = model.num_entries();
  {
    ReferenceRequest every = request;
    every.optimal = every.selfish = every.selfish_policy_values = true;
    References<double> both = solve_references(model, every);  // side by side, threads >= 2
    r.optimal = std::move(*both.optimal);
    r.selfish = std::move(*both.selfish);
  }
  const ValueContext c = value_context(world);
  if (r.optimal.total.certificate.has_values())
    r.optimal_value = policy_value(world, model, c, r.optimal.total.policy, "pi*", true);
  if (!r.selfish.policy.empty())
    r.selfish_value = policy_value(world, model, c, r.selfish.policy, "pi~", true);
  // Means over the start states of V*(s0) and of sum_j Q~_j(s0, pi~(s0)).
  const double n = static_cast<double>(c.start.size());
  double vs = 0, ss = 0, sb = 0;
  for (int s : c.start) {
    if (r.optimal.total.certificate.has_values()) vs += r.optimal.total.v[s];
    if (!r.selfish.policy.empty()) ss += r.selfish.selfish_sum(s, r.selfish.policy[s]);
  }
  vs /= n;
  ss /= n;
  for (const auto& c2 : r.selfish.selfish) sb += c2.certificate.bound;
  r.v_star_start = vs;
  // A mean of n values, each within its certificate's bound: the bound, plus the rounding of
  // the n additions and the division (relative (n + 1) 2^-53 of the largest magnitude).
  r.v_star_start_bound =
      pad(r.optimal.total.certificate.bound + (n + 2) * kUnit * (std::abs(vs) + 1e-300));
  r.selfish_sum_start = ss;
  r.selfish_sum_start_bound = pad(sb + (n + 4) * kUnit * (std::abs(ss) + 1e-300));
  r.seconds = seconds_since(t0);
  return r;
}

std::string references_markdown(const RacetrackReferences& r, const RacetrackWorld& world) {
  std::ostringstream md;
  const int H = world.options().max_episode_steps;
  md << "| quantity (from the start distribution) | pi* (optimal) | pi~ (selfish, local Q's "
        "limit) |\n|---|---|---|\n";
  auto cell = [](double x, double b) {
    return std::isnan(x) ? std::string("n/a") : fmt_value(x, b) + " ± " + format_bound(b);
  };
  auto row = [&](const std::string& what, auto get) {
    md << "| " << what << " | " << get(r.optimal_value) << " | " << get(r.selfish_value) << " |\n";
  };
  row(fmt::format("E[unshaped return], {}-step truncation", H),
      [&](const RacetrackPolicyValue& v) { return cell(v.unshaped, v.unshaped_bound); });
  row(fmt::format("E[shaped return], {}-step truncation", H),
      [&](const RacetrackPolicyValue& v) { return cell(v.shaped, v.shaped_bound); });
  row(fmt::format("E[steps], {}-step truncation", H),
      [&](const RacetrackPolicyValue& v) { return cell(v.steps, v.steps_bound); });
  row(fmt::format("E[collisions], {}-step truncation", H),
      [&](const RacetrackPolicyValue& v) { return cell(v.collisions, v.collisions_bound); });
  row(fmt::format("P(lap within {} steps)", H), [&](const RacetrackPolicyValue& v) {
    return cell(v.lap_probability, v.lap_probability_bound);
  });
  row("proper from every start state", [&](const RacetrackPolicyValue& v) {
    return std::string(v.proper_from_start ? "yes"
                                           : "no (never finishes with positive probability)");
  });
  row("E[steps per lap] (no truncation)", [&](const RacetrackPolicyValue& v) {
    return v.has_lap_values ? cell(v.lap_steps, v.lap_steps_bound) : std::string("n/a");
  });
  row("E[collisions per lap] (no truncation)", [&](const RacetrackPolicyValue& v) {
    return v.has_lap_values ? cell(v.lap_collisions, v.lap_collisions_bound) : std::string("n/a");
  });
  row("E[unshaped return per lap] (no truncation)", [&](const RacetrackPolicyValue& v) {
    return v.has_lap_values ? cell(v.lap_unshaped, v.lap_unshaped_bound) : std::string("n/a");
  });
  row("states reachable from the start",
      [&](const RacetrackPolicyValue& v) { return std::to_string(v.truncated.reachable_states); });
  md << "\nOptimism of the selfish subagents (paper Section 3.3), mean over the start states: "
        "sum_j Q~_j(s0, pi~(s0)) = "
     << cell(r.selfish_sum_start, r.selfish_sum_start_bound)
     << " versus V*(s0) = " << cell(r.v_star_start, r.v_star_start_bound) << " (difference "
     << fmt::format("{:+.4f}", r.selfish_sum_start - r.v_star_start)
     << "): each selfish subagent believes it controls every future action, so the sum of their "
        "beliefs exceeds what any policy can earn.\n";
  return md.str();
}

// ---------------------------------------------------------------------------------------
// Figure 2
// ---------------------------------------------------------------------------------------

void RacetrackProtocol::validate() const {
  auto fail = [](const std::string& m) { throw InputError("racetrack protocol: " + m); };
  if (!(episodes >= 1)) fail("episodes " + std::to_string(episodes) + " must be >= 1");
  if (!(test_every >= 1)) fail("test_every " + std::to_string(test_every) + " must be >= 1");
  if (!(test_episodes >= 0))
    fail("test_episodes " + std::to_string(test_episodes) + " must be >= 0");
  auto rate = [&](double x, const char* f) {
    if (!(x >= 0 && x <= 1)) fail(std::string(f) + " " + fmt::format("{}", x) + " not in [0, 1]");
  };
  auto step = [&](double x, const char* f) {
    if (!(x > 0 && x <= 1)) fail(std::string(f) + " " + fmt::format("{}", x) + " not in (0, 1]");
  };
  rate(explore_from, "explore_from");
  rate(explore_to, "explore_to");
  step(alpha_from, "alpha_from");
  step(alpha_to, "alpha_to");
  if (!(explore_over >= 1)) fail("explore_over " + std::to_string(explore_over) + " must be >= 1");
  if (!(alpha_over >= 1)) fail("alpha_over " + std::to_string(alpha_over) + " must be >= 1");
  if (!std::isfinite(initial_q)) fail("initial_q is not finite");
  if (!(exact_tolerance >= 0 && exact_tolerance <= 1e-3))
    fail("exact_tolerance " + fmt::format("{}", exact_tolerance) + " not in [0, 1e-3]");
  if (!(exact_every >= 0)) fail("exact_every " + std::to_string(exact_every) + " must be >= 0");
  if (exact_every > 0 && exact_every % test_every != 0)
    fail("exact_every " + std::to_string(exact_every) + " must be a multiple of test_every " +
         std::to_string(test_every));
  if (methods.empty()) fail("no learning method");
  for (std::size_t i = 0; i < methods.size(); ++i)
    for (std::size_t k = 0; k < i; ++k)
      if (methods[i] == methods[k])
        fail(std::string("method ") + method_name(methods[i]) + " twice");
  if (!(seeds >= 1)) fail("seeds " + std::to_string(seeds) + " must be >= 1");
  if (!(threads >= 1)) fail("threads " + std::to_string(threads) + " must be >= 1");
}

std::string RacetrackProtocol::fingerprint(const RacetrackWorld& world, LearnMethod method,
                                           int seed) const {
  return fmt::format(
      "qdecomp racetrack run v1; method={} seed={} root_seed={} episodes={} test_every={} "
      "test_episodes={} explore={:.17g}->{:.17g}/{} alpha={:.17g}->{:.17g}/{} initial_q={:.17g} "
      "exact_every={} exact_tolerance={:.17g}; world: {}",
      method_name(method), seed, root_seed, episodes, test_every, test_episodes, explore_from,
      explore_to, explore_over, alpha_from, alpha_to, alpha_over, initial_q, exact_every,
      exact_tolerance, world.options().describe());
}

namespace {

struct TestEpisode {
  double shaped = 0;
  std::int64_t steps = 0, collisions = 0;
  bool lap = false;
};

template <class GreedyAction>
TestEpisode test_episode(const RacetrackSimulator& sim, const GreedyAction& greedy, Rng& g,
                         int horizon) {
  const RacetrackWorld& w = sim.world();
  TestEpisode ep;
  RacetrackState s = sim.sample_start(g);
  int index = w.encode(s);
  while (ep.steps < horizon) {
    const int a = greedy(index);
    const RacetrackSimulator::Sample x = sim.sample(s, a, g);
    ++ep.steps;
    ep.shaped += x.progress + x.collision;
    if (x.outcome.step.collision) ++ep.collisions;
    if (x.outcome.step.lap_completed) {
      ep.lap = true;
      break;
    }
    s = x.outcome.step.next;
    index = x.outcome.next_state;
  }
  return ep;
}

}  // namespace

std::optional<RacetrackRun> run_racetrack_learner(const RacetrackWorld& world,
                                                  const Simulator<double>& learning,
                                                  const DecomposedMdp<double>* model,
                                                  const RacetrackProtocol& protocol,
                                                  LearnMethod method, int seed,
                                                  const std::function<bool()>& stop) {
  protocol.validate();
  const auto t0 = std::chrono::steady_clock::now();
  const RacetrackOptions& o = world.options();
  const int H = o.max_episode_steps;
  LearnerOptions<double> lo;
  lo.method = method;
  lo.step_size = StepSize<double>::linear(protocol.alpha_from, protocol.alpha_to,
                                          protocol.alpha_over, ScheduleUnit::episodes);
  lo.exploration = Exploration<double>::linear(protocol.explore_from, protocol.explore_to,
                                               protocol.explore_over, ScheduleUnit::episodes);
  lo.initial_q = protocol.initial_q;
  lo.max_episode_steps = H;
  lo.truncation_bootstraps = true;
  for (const auto& s : world.start_states()) lo.start_states.push_back(world.encode(s));
  const auto useed = static_cast<std::uint64_t>(seed);
  Learner<double> learner(learning, lo, protocol.root_seed, useed);
  Rng test_rng = derive_stream(protocol.root_seed, useed, Purpose::kEvaluation);
  const RacetrackSimulator sim(world);
  std::optional<ValueContext> ctx;
  if (model) ctx = value_context(world);
  const double step_r = to_double_nearest(o.step_reward), lap_r = to_double_nearest(o.lap_reward),
               coll_r = to_double_nearest(o.collision_reward);

  RacetrackRun run;
  run.method = method;
  run.seed = seed;
  auto greedy = [&](int s) { return learner.greedy_action(s); };
  auto block = [&](std::int64_t episode) {
    RacetrackCheckpoint c;
    c.episode = episode;
    c.train_steps = learner.steps();
    double un = 0, sh = 0, co = 0, st = 0;
    for (int i = 0; i < protocol.test_episodes; ++i) {
      const TestEpisode ep = test_episode(sim, greedy, test_rng, H);
      run.test_steps += ep.steps;
      sh += ep.shaped;
      co += static_cast<double>(ep.collisions);
      st += static_cast<double>(ep.steps);
      un += step_r * static_cast<double>(ep.steps) + (ep.lap ? lap_r : 0.0) +
            coll_r * static_cast<double>(ep.collisions);
      if (ep.lap) ++c.laps;
    }
    const double n = protocol.test_episodes > 0 ? protocol.test_episodes : kNaN;
    c.unshaped = un / n;
    c.shaped = sh / n;
    c.collisions = co / n;
    c.steps = st / n;
    const bool exact_now =
        model && (episode == protocol.episodes ||
                  (protocol.exact_every > 0 && episode % protocol.exact_every == 0));
    if (exact_now) {
      std::vector<int> policy(static_cast<std::size_t>(world.num_states()), -1);
      for (int s = 0; s < world.num_nonterminal_states(); ++s) policy[s] = learner.greedy_action(s);
      const RacetrackPolicyValue v =
          policy_value(world, *model, *ctx, policy, "greedy", false, protocol.exact_tolerance);
      c.exact_unshaped = v.unshaped;
      c.exact_bound = v.unshaped_bound;
      c.exact_lap_probability = v.lap_probability;
      c.exact_collisions = v.collisions;
    }
    run.checkpoints.push_back(c);
  };
  block(0);
  std::int64_t done = 0;
  while (done < protocol.episodes) {
    if (stop && stop()) return std::nullopt;
    const std::int64_t n = std::min(protocol.test_every, protocol.episodes - done);
    learner.run_episodes(n);
    done += n;
    block(done);
  }
  run.train_steps = learner.steps();
  run.seconds = seconds_since(t0);
  return run;
}

namespace {

const char* kRunHeader =
    "episode,train_steps,unshaped,shaped,collisions,steps,laps,exact_unshaped,exact_bound,"
    "exact_lap_probability,exact_collisions";

}  // namespace

std::string racetrack_run_csv(const RacetrackRun& run, const std::string& fingerprint) {
  std::string out = "# " + fingerprint + "\n" + kRunHeader + "\n";
  for (const auto& c : run.checkpoints)
    out +=
        fmt::format("{},{},{},{},{},{},{},{},{},{},{}\n", c.episode, c.train_steps, g17(c.unshaped),
                    g17(c.shaped), g17(c.collisions), g17(c.steps), c.laps, g17(c.exact_unshaped),
                    g17(c.exact_bound), g17(c.exact_lap_probability), g17(c.exact_collisions));
  out += fmt::format("# end train_steps={} test_steps={}\n", run.train_steps, run.test_steps);
  return with_checksum(std::move(out));
}

std::optional<RacetrackRun> parse_racetrack_run_csv(const std::string& text,
                                                    const std::string& fingerprint,
                                                    LearnMethod method, int seed) {
  const auto body = checked_body(text);
  if (!body) return std::nullopt;
  std::istringstream in{std::string(*body)};
  std::string line;
  if (!std::getline(in, line) || line != "# " + fingerprint) return std::nullopt;
  if (!std::getline(in, line) || line != kRunHeader) return std::nullopt;
  RacetrackRun run;
  run.method = method;
  run.seed = seed;
  run.resumed = true;
  bool ended = false;
  while (std::getline(in, line)) {
    if (line.rfind("# end ", 0) == 0) {
      std::istringstream e(line.substr(6));
      std::string a, b;
      e >> a >> b;
      if (a.rfind("train_steps=", 0) != 0 || b.rfind("test_steps=", 0) != 0) return std::nullopt;
      if (!parse_int(a.substr(12), run.train_steps) || !parse_int(b.substr(11), run.test_steps))
        return std::nullopt;
      ended = true;
      break;
    }
    const std::vector<std::string> f = split_commas(line);
    if (f.size() != 11) return std::nullopt;
    RacetrackCheckpoint c;
    if (!parse_int(f[0], c.episode) || !parse_int(f[1], c.train_steps) ||
        !parse_double(f[2], c.unshaped) || !parse_double(f[3], c.shaped) ||
        !parse_double(f[4], c.collisions) || !parse_double(f[5], c.steps) ||
        !parse_int(f[6], c.laps) || !parse_double(f[7], c.exact_unshaped) ||
        !parse_double(f[8], c.exact_bound) || !parse_double(f[9], c.exact_lap_probability) ||
        !parse_double(f[10], c.exact_collisions))
      return std::nullopt;
    run.checkpoints.push_back(c);
  }
  if (!ended || run.checkpoints.empty()) return std::nullopt;
  return run;
}

void prepare_run_files(const RacetrackWorld& world, const Figure2Options& options) {
  const RacetrackProtocol& p = options.protocol;
  std::vector<std::pair<std::string, std::string>> planned;
  for (LearnMethod m : p.methods)
    for (int seed = 0; seed < p.seeds; ++seed)
      planned.emplace_back(run_file_name(m, seed), p.fingerprint(world, m, seed));
  prepare_run_files(options.run_dir, planned, options.force, options.progress);
}

std::string run_file_name(LearnMethod method, int seed) {
  return fmt::format("{}-seed{:03d}.csv", method_name(method), seed);
}

Figure2Result reproduce_figure2(const RacetrackWorld& world, const Simulator<double>& learning,
                                const DecomposedMdp<double>* model, const Figure2Options& options) {
  const RacetrackProtocol& p = options.protocol;
  p.validate();
  std::filesystem::create_directories(options.run_dir);
  const std::vector<MethodSeed> jobs =
      shard_jobs(p.methods, p.seeds, options.shard, options.shards);
  prepare_run_files(world, options);
  ResumableRunSpec<MethodSeed, RacetrackRun> spec;
  spec.path = [&](const MethodSeed& j) {
    return options.run_dir / run_file_name(j.method, j.seed);
  };
  spec.fingerprint = [&](const MethodSeed& j) { return p.fingerprint(world, j.method, j.seed); };
  spec.parse = [](const std::string& text, const std::string& fp, const MethodSeed& j) {
    return parse_racetrack_run_csv(text, fp, j.method, j.seed);
  };
  spec.compute = [&](const MethodSeed& j, const std::function<bool()>& should_stop) {
    return run_racetrack_learner(world, learning, model, p, j.method, j.seed, should_stop);
  };
  spec.text = [](const RacetrackRun& run, const std::string& fp) {
    return racetrack_run_csv(run, fp);
  };
  spec.name = [](const MethodSeed& j) {
    return fmt::format("{} seed {}", method_name(j.method), j.seed);
  };
  spec.describe = [](const RacetrackRun& run) {
    return fmt::format("{:.1f} s, {} training + {} test steps, final test return {:.3f}",
                       run.seconds, run.train_steps, run.test_steps,
                       run.checkpoints.back().unshaped);
  };
  auto done = run_resumable(jobs, p.threads, spec, options.progress, options.interrupted);
  Figure2Result r;
  r.computed = done.computed;
  r.resumed = done.resumed;
  r.interrupted = done.interrupted;
  for (auto& d : done.runs)
    if (d) r.runs.push_back(std::move(*d));
  return r;
}

namespace {

template <class Get>
SeedSummary across(const std::vector<const RacetrackRun*>& runs, std::size_t c, Get get) {
  std::vector<double> v;
  for (const auto* r : runs)
    if (c < r->checkpoints.size()) {
      const double x = get(r->checkpoints[c]);
      if (!std::isnan(x)) v.push_back(x);
    }
  return summarize(v);
}

std::string num(double x) {
  if (std::isnan(x)) return "";
  return fmt::format("{:.6g}", x);
}

}  // namespace

std::string figure2_curves_csv(const Figure2Result& result) {
  std::string out =
      "episode,method,seeds,unshaped_mean,unshaped_sd,shaped_mean,shaped_sd,collisions_mean,"
      "steps_mean,lap_fraction,exact_seeds,exact_unshaped_mean,exact_unshaped_sd,"
      "exact_bound_max\n";
  for (LearnMethod m : methods_in(result.runs)) {
    const auto runs = runs_of(result.runs, m);
    const std::size_t C = runs.front()->checkpoints.size();
    for (std::size_t c = 0; c < C; ++c) {
      const auto un = across(runs, c, [](const auto& k) { return k.unshaped; });
      const auto sh = across(runs, c, [](const auto& k) { return k.shaped; });
      const auto co = across(runs, c, [](const auto& k) { return k.collisions; });
      const auto st = across(runs, c, [](const auto& k) { return k.steps; });
      const auto ex = across(runs, c, [](const auto& k) { return k.exact_unshaped; });
      double laps = 0, bmax = 0;
      for (const auto* r : runs) {
        laps += r->checkpoints[c].laps;
        if (!std::isnan(r->checkpoints[c].exact_bound))
          bmax = std::max(bmax, r->checkpoints[c].exact_bound);
      }
      out += fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
                         runs.front()->checkpoints[c].episode, method_name(m), un.runs,
                         num(un.mean), num(un.sd), num(sh.mean), num(sh.sd), num(co.mean),
                         num(st.mean), num(laps), ex.runs, ex.runs ? num(ex.mean) : "",
                         ex.runs ? num(ex.sd) : "", ex.runs ? num(bmax) : "");
    }
  }
  return out;
}

namespace {

double final_test(const RacetrackRun& r) {
  return r.checkpoints.back().unshaped;
}
/// Mean of the last 10 test blocks (100 test episodes at the paper's protocol).
double late_test(const RacetrackRun& r) {
  const std::size_t n = std::min<std::size_t>(10, r.checkpoints.size());
  double s = 0;
  for (std::size_t i = r.checkpoints.size() - n; i < r.checkpoints.size(); ++i)
    s += r.checkpoints[i].unshaped;
  return s / static_cast<double>(n);
}
double final_exact(const RacetrackRun& r) {
  return r.checkpoints.back().exact_unshaped;
}

std::string ci(const SeedSummary& s) {
  if (s.runs == 0) return "n/a";
  if (s.runs == 1) return fmt::format("{:.3f} (1 seed)", s.mean);
  return fmt::format("{:.3f} ± {:.3f}", s.mean, s.half_width);
}

}  // namespace

Figure2Summary summarize_figure2(const Figure2Result& result, const RacetrackProtocol& protocol,
                                 const RacetrackReferences* references) {
  Figure2Summary out;
  std::ostringstream md, csv;
  csv << "method,seeds,final_test_mean,final_test_sd,final_test_ci95,late_test_mean,late_test_sd,"
         "late_test_ci95,exact_greedy_mean,exact_greedy_sd,exact_greedy_ci95,train_steps_mean\n";
  md << "| learner | seeds | last test block (10 episodes) | last 10 blocks | sd over seeds "
        "(last 10 blocks) | exact value of the final greedy policy | limit (exact) |\n"
        "|---|---|---|---|---|---|---|\n";
  std::map<LearnMethod, std::vector<const RacetrackRun*>> by;
  for (LearnMethod m : methods_in(result.runs)) by[m] = runs_of(result.runs, m);
  for (LearnMethod m : methods_in(result.runs)) {
    const auto& runs = by[m];
    std::vector<double> f, l, e;
    double steps = 0;
    for (const auto* r : runs) {
      f.push_back(final_test(*r));
      l.push_back(late_test(*r));
      if (!std::isnan(final_exact(*r))) e.push_back(final_exact(*r));
      steps += static_cast<double>(r->train_steps);
    }
    const SeedSummary fs = summarize(f), ls = summarize(l), es = summarize(e);
    std::string limit = "n/a";
    if (references) {
      const auto& v =
          m == LearnMethod::local_q ? references->selfish_value : references->optimal_value;
      limit = fmt::format("{:.3f} ({})", v.unshaped, m == LearnMethod::local_q ? "pi~" : "pi*");
    }
    md << "| " << method_name(m) << " | " << runs.size() << " | " << ci(fs) << " | " << ci(ls)
       << " | " << fmt::format("{:.3f}", ls.sd) << " | " << ci(es) << " | " << limit << " |\n";
    csv << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{}\n", method_name(m), runs.size(),
                       num(fs.mean), num(fs.sd), num(fs.half_width), num(ls.mean), num(ls.sd),
                       num(ls.half_width), es.runs ? num(es.mean) : "", es.runs ? num(es.sd) : "",
                       es.runs ? num(es.half_width) : "",
                       num(steps / static_cast<double>(runs.size())));
  }
  md << "\nIntervals: mean ± t_{K-1}(0.975) sd / sqrt(K) over the K seeds (95%). \"Last 10 "
        "blocks\" averages the final "
     << std::min<std::int64_t>(10, protocol.episodes / protocol.test_every + 1) *
            protocol.test_episodes
     << " test episodes of each seed (less noisy than the last block alone).\n";
  out.table_markdown = md.str();
  out.final_csv = csv.str();

  // Findings (paper Section 4.3), on paired per-seed differences (the four learners of a seed
  // share the environment stream).
  std::ostringstream fd;
  auto have = [&](LearnMethod m) { return by.count(m) > 0; };
  auto verdict_line = [&](const std::string& claim, const SeedSummary& d, const std::string& v) {
    fd << "- **" << claim << "**: " << v << " (paired difference over " << d.runs
       << " seeds: " << ci(d) << ").\n";
  };
  if (have(LearnMethod::local_sarsa) && have(LearnMethod::local_q)) {
    const auto& ls = by[LearnMethod::local_sarsa];
    const auto& lq = by[LearnMethod::local_q];
    const SeedSummary d = paired(ls, lq, late_test);
    std::vector<double> lqv;
    for (const auto* r : lq) lqv.push_back(late_test(*r));
    const double sd = summarize(lqv).sd;
    std::string v;
    if (d.runs < 2)
      v = "not judged (needs at least 2 seeds)";
    else if (d.lo() > 0)
      v = fmt::format(
          "holds: local Sarsa is ahead by {:.3f}, {:.2f} standard deviations of local "
          "Q's final values",
          d.mean, sd > 0 ? d.mean / sd : kNaN);
    else if (d.hi() < 0)
      v = fmt::format("does not hold: local Q is ahead by {:.3f}", -d.mean);
    else
      v = fmt::format("not significant at {} seeds: difference {:.3f} ({:.2f} sd of local Q)",
                      d.runs, d.mean, sd > 0 ? d.mean / sd : kNaN);
    verdict_line("Local Sarsa outperforms local Q by about one standard deviation", d, v);
    const SeedSummary de = paired(ls, lq, final_exact);
    if (de.runs >= 1)
      fd << "  Exact values of the final greedy policies (no test-episode noise): local Sarsa "
            "minus local Q = "
         << ci(de) << ".\n";
  }
  if (have(LearnMethod::local_sarsa) && have(LearnMethod::global_sarsa)) {
    const SeedSummary d =
        paired(by[LearnMethod::local_sarsa], by[LearnMethod::global_sarsa], late_test);
    std::string v = d.runs < 2 ? "not judged (needs at least 2 seeds)"
                    : (d.lo() <= 0 && d.hi() >= 0)
                        ? "holds: no significant difference"
                        : fmt::format("does not hold: they differ by {:.3f}", d.mean);
    verdict_line("Local and global Sarsa perform alike", d, v);
  }
  if (have(LearnMethod::global_q) && have(LearnMethod::global_sarsa)) {
    const SeedSummary d =
        paired(by[LearnMethod::global_sarsa], by[LearnMethod::global_q], late_test);
    std::string v = d.runs < 2   ? "not judged (needs at least 2 seeds)"
                    : d.lo() > 0 ? fmt::format("holds: global Sarsa is ahead by {:.3f}", d.mean)
                    : d.hi() < 0
                        ? fmt::format("does not hold: global Q is ahead by {:.3f}", -d.mean)
                        : "not significant: no difference detected";
    verdict_line("Global Q underperforms (global) Sarsa", d, v);
  }
  out.findings_markdown = fd.str();
  return out;
}

Figure2Plot plot_figure2(const Figure2Result& result, const RacetrackProtocol& protocol,
                         const RacetrackReferences* references) {
  std::ostringstream data;
  const auto methods = methods_in(result.runs);
  for (LearnMethod m : methods) {
    const auto runs = runs_of(result.runs, m);
    for (std::size_t c = 0; c < runs.front()->checkpoints.size(); ++c) {
      const auto un = across(runs, c, [](const auto& k) { return k.unshaped; });
      data << runs.front()->checkpoints[c].episode << ' ' << fmt::format("{:.9g}", un.mean) << ' '
           << fmt::format("{:.9g}", un.sd) << '\n';
    }
    data << "\n\n";
  }
  std::ostringstream exact;
  for (LearnMethod m : methods) {
    const auto runs = runs_of(result.runs, m);
    for (std::size_t c = 0; c < runs.front()->checkpoints.size(); ++c) {
      const auto ex = across(runs, c, [](const auto& k) { return k.exact_unshaped; });
      if (ex.runs > 0)
        exact << runs.front()->checkpoints[c].episode << ' ' << fmt::format("{:.9g}", ex.mean)
              << '\n';
    }
    exact << "\n\n";
  }
  auto style = [](LearnMethod m) { return learner_line_style(m); };

  std::string plot = "plot ";
  bool first = true;
  auto add = [&](const std::string& x) {
    plot += (first ? "" : ", \\\n     ") + x;
    first = false;
  };
  for (std::size_t i = 0; i < methods.size(); ++i) {
    const LearnMethod m = methods[i];
    if (m == LearnMethod::local_q || m == LearnMethod::local_sarsa)
      add(
          fmt::format("\"curves.dat\" index {} using 1:($2-$3):($2+$3) with filledcurves fs "
                      "transparent solid 0.15 lc rgb \"{}\" title \"{} ± 1 sd\"",
                      i, style(m).first, method_name(m)));
  }
  for (std::size_t i = 0; i < methods.size(); ++i) {
    const LearnMethod m = methods[i];
    add(
        fmt::format("\"curves.dat\" index {} using 1:2 with lines lw 2 {} lc rgb \"{}\" title "
                    "\"{}: test episodes (mean)\"",
                    i, style(m).second, style(m).first, method_name(m)));
  }
  for (std::size_t i = 0; i < methods.size(); ++i) {
    const LearnMethod m = methods[i];
    add(
        fmt::format("\"exact.dat\" index {} using 1:2 with points pt {} ps 1.6 lc rgb \"{}\" "
                    "title \"{}: exact value of its greedy policy\"",
                    i, 5 + 2 * static_cast<int>(i), style(m).first, method_name(m)));
  }
  if (references) {
    add(
        fmt::format("{:.9g} with lines lw 1.5 lc rgb \"#000000\" title \"limit of the Sarsa "
                    "learners and global Q, pi*: {:.3f}\"",
                    references->optimal_value.unshaped, references->optimal_value.unshaped));
    add(
        fmt::format("{:.9g} with lines lw 1.5 dt 2 lc rgb \"#555555\" title \"limit of local Q, "
                    "pi\\\\~: {:.3f}\"",
                    references->selfish_value.unshaped, references->selfish_value.unshaped));
  }
  // y range: the first tenth of training (greedy policies that get stuck for 1000 steps) is
  // cut off at the bottom so that the converged part is readable.
  double ylo = 1e300, yhi = -1e300;
  for (LearnMethod m : methods) {
    const auto runs = runs_of(result.runs, m);
    for (std::size_t c = 0; c < runs.front()->checkpoints.size(); ++c) {
      if (runs.front()->checkpoints[c].episode * 10 < protocol.episodes) continue;
      const auto un = across(runs, c, [](const auto& k) { return k.unshaped; });
      const double sd = (m == LearnMethod::local_q || m == LearnMethod::local_sarsa) ? un.sd : 0;
      ylo = std::min(ylo, un.mean - sd);
      yhi = std::max(yhi, un.mean + sd);
    }
  }
  if (references) {
    for (double x : {references->optimal_value.unshaped, references->selfish_value.unshaped}) {
      ylo = std::min(ylo, x);
      yhi = std::max(yhi, x);
    }
  }
  if (!(ylo < yhi)) {
    ylo -= 1;
    yhi += 1;
  }
  const double margin = 0.08 * (yhi - ylo);
  plot = fmt::format("set yrange [{:.6g}:{:.6g}]\n", ylo - margin, yhi + margin) + plot;
  plot += "\n";
  const std::string title = fmt::format(
      "Racetrack (paper Figure 2): unshaped return of greedy test episodes, mean over {} seeds",
      protocol.seeds);
  const std::string body = fmt::format(
      R"GP(set xlabel "training episodes"
set ylabel "unshaped return per test episode"
set title "{}"
set key outside right top vertical box opaque font ",10"
set grid lc rgb "#c0c0c0" lw 0.5
set xrange [0:{}]
)GP",
      title, protocol.episodes);
  auto out = plot_png_and_svg("figure2", 1300, 800, body + plot,
                              {{"curves.dat", data.str()}, {"exact.dat", exact.str()}});
  return Figure2Plot{out.png, out.svg};
}

}  // namespace qdecomp::experiments

// Time of the finite-horizon evaluation (solvers/finite_horizon.hpp) on the racetrack, for
// learning curves (docs/finite-horizon.md, "Performance").
//
//   horizon_bench [--track default|small|tiny] [--horizon H] [--repeat R] [--tail TOL]
//                 [--selfish]
//   horizon_bench --accuracy
//
// Builds racetrack_mdp_double of the chosen track, solves pi* once (solve_optimal_total), and
// times evaluate_horizon from the uniform start-line distribution, H steps (default 1000),
// with E[Phi(s_stop)] of the shaping potential (so the unshaped return is also printed), for:
//   pi*          the optimal policy
//   pi*+5%       pi* with the action of 5% of the states replaced by a random one (fixed seed),
//                a stand-in for an imperfect learner's greedy policy
//   no-accel     action (0,0) everywhere: the car never leaves the start line (improper)
//   right        action (1,0) everywhere (improper: pinned against a wall)
//   pi~          (--selfish) the arbitrated selfish policy of selfish_components
// For each: reachable states, steps computed, the values and their certified bounds, the
// certificate message, and the min / median wall-clock milliseconds over R repetitions
// (single thread; wall clock and thread CPU time, which other processes on the machine do not
// inflate). For pi*, V* at the start is printed next to the H-step total return.
//
// --accuracy: the accuracy table of docs/finite-horizon.md. Certified bound versus true error
// (|double - exact|, decided in rationals against the Rational evaluation with all H steps)
// on the tiny racetrack (pi* and the fixed action (1,0), E[Phi(s_stop)] included) and on
// random models (random_mdp: S = 25, A = 3, 3 successors, 2 components, 2 terminal states,
// seeds 1-5, policy a(s) = (7 s + seed) mod 3), default options (tail_tolerance 1e-12).
// Exits 1 if any certified bound were violated.
#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <ctime>

#include "bench_support.hpp"
#include "qdecomp/random/rng.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/finite_horizon.hpp"
#include "qdecomp/solvers/optimal.hpp"
#include "qdecomp/worlds/racetrack.hpp"
#include "qdecomp/worlds/random_mdp.hpp"

namespace {

double thread_cpu_ms() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

// ---- --accuracy ----
struct ErrorPair {
  double bound = 0, error = 0;
  void add(double x, const qdecomp::Rational& exact, double b) {
    const qdecomp::Rational diff = qdecomp::from_double_exact(x) - exact;
    const double e = qdecomp::to_double_nearest(diff < 0 ? qdecomp::Rational(-diff) : diff);
    bound = std::max(bound, b);
    error = std::max(error, e);
    if (!(qdecomp::from_double_exact(b) >= (diff < 0 ? qdecomp::Rational(-diff) : diff)))
      violated = true;
  }
  static inline bool violated = false;
};

void accuracy_row(const std::string& world, const std::string& policy_name,
                  const qdecomp::DecomposedMdp<qdecomp::Rational>& mdp,
                  const qdecomp::DecomposedMdp<double>& mdp_d, const std::vector<int>& policy,
                  const std::vector<int>& starts, int H,
                  const std::vector<qdecomp::Rational>* phi) {
  qdecomp::HorizonOptions o;
  o.horizon = H;
  std::vector<std::vector<qdecomp::Rational>> fx;
  if (phi) {
    fx.push_back(*phi);
    std::vector<double> fd;
    for (const auto& v : *phi) fd.push_back(qdecomp::to_double_nearest(v));
    o.final_state_functions = {fd};
    o.final_function_error = 0x1p-53;
  }
  qdecomp::HorizonOptions ox = o;
  ox.final_state_functions.clear();
  const auto x =
      qdecomp::evaluate_horizon(mdp, policy, qdecomp::uniform_start_rational(starts), ox, fx);
  const auto h = qdecomp::evaluate_horizon(mdp_d, policy, starts, o);
  ErrorPair ret, steps, prob, fin;
  for (std::size_t j = 0; j < h.component_return.size(); ++j)
    ret.add(h.component_return[j], x.component_return[j], h.component_bound[j]);
  ret.add(h.total_return, x.total_return, h.total_bound);
  steps.add(h.expected_steps, x.expected_steps, h.steps_bound);
  prob.add(h.termination_probability, x.termination_probability, h.probability_bound);
  for (std::size_t s = 0; s < h.terminal_probability.size(); ++s)
    prob.add(h.terminal_probability[s], x.terminal_probability[s], h.probability_bound);
  for (std::size_t k = 0; k < h.final_expectation.size(); ++k)
    fin.add(h.final_expectation[k], x.final_expectation[k], h.final_bound[k]);
  fmt::print(
      "| {} | {} | {} | {} | {} | {:.2e} / {:.2e} | {:.2e} / {:.2e} | {:.2e} / {:.2e} | {} |\n",
      world, policy_name, qdecomp::format_rational(mdp.gamma()), H, h.steps_computed, ret.bound,
      ret.error, steps.bound, steps.error, prob.bound, prob.error,
      phi ? fmt::format("{:.2e} / {:.2e}", fin.bound, fin.error) : std::string("-"));
  std::fflush(stdout);
}

int accuracy_table() {
  fmt::print(
      "| world | policy | gamma | H | steps computed | returns: bound / error | steps: bound / "
      "error | probabilities: bound / error | E[Phi(s_stop)]: bound / error |\n");
  fmt::print("|---|---|---|---|---|---|---|---|---|\n");
  const qdecomp::RacetrackWorld world(qdecomp::RacetrackOptions::tiny());
  const auto mdp = qdecomp::racetrack_mdp(world);
  const auto mdp_d = qdecomp::racetrack_mdp_double(world);
  std::vector<int> starts;
  for (const auto& st : world.start_states()) starts.push_back(world.encode(st));
  std::vector<qdecomp::Rational> phi(mdp.num_states());
  for (int s = 0; s < mdp.num_states(); ++s) phi[s] = world.potential(s);
  const auto pi_star = qdecomp::solve_optimal_total(mdp_d).policy;
  const std::vector<int> right(mdp.num_states(), qdecomp::racetrack_action(1, 0));
  for (const int H : {10, 100, 300}) {
    accuracy_row("racetrack tiny", "pi*", mdp, mdp_d, pi_star, starts, H, &phi);
    accuracy_row("racetrack tiny", "(1,0)", mdp, mdp_d, right, starts, H, &phi);
  }
  for (const auto& gamma : {qdecomp::Rational(9, 10), qdecomp::Rational(1)})
    for (const int H : {30, 200})
      for (int seed = 1; seed <= 5; ++seed) {
        qdecomp::RandomMdpOptions ro;
        ro.states = 25;
        ro.actions = 3;
        ro.successors = 3;
        ro.components = 2;
        ro.terminal_states = 2;
        ro.seed = static_cast<std::uint64_t>(seed);
        ro.gamma = gamma;
        const auto m = qdecomp::random_mdp(ro);
        const auto md = qdecomp::random_mdp_double(ro);
        std::vector<int> policy(m.num_states(), -1);
        for (int s = 0; s < m.num_states(); ++s)
          if (!m.is_terminal(s)) policy[s] = (7 * s + seed) % ro.actions;
        accuracy_row(fmt::format("random seed {}", seed), "(7s+seed) mod 3", m, md, policy,
                     {0, 1, 2}, H, nullptr);
      }
  if (ErrorPair::violated) {
    std::fprintf(stderr, "a certified bound was violated\n");
    return 1;
  }
  return 0;
}

void run(const std::string& name, const qdecomp::DecomposedMdp<double>& mdp,
         const std::vector<int>& policy, const std::vector<int>& starts,
         const qdecomp::HorizonOptions& o, int repeat, double phi0) {
  std::vector<double> ms, cpu;
  qdecomp::HorizonValues<double> h;
  for (int r = 0; r < repeat; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = thread_cpu_ms();
    h = qdecomp::evaluate_horizon(mdp, policy, starts, o);
    cpu.push_back(thread_cpu_ms() - c0);
    ms.push_back(1e3 * qdecomp::bench::seconds_since(t0));
  }
  std::sort(ms.begin(), ms.end());
  std::sort(cpu.begin(), cpu.end());
  fmt::print("{}.reachable_states: {}\n", name, h.reachable_states);
  fmt::print("{}.steps_computed: {}\n", name, h.steps_computed);
  fmt::print("{}.ms_min: {:.2f}\n", name, ms.front());
  fmt::print("{}.ms_median: {:.2f}\n", name, ms[ms.size() / 2]);
  fmt::print("{}.cpu_ms_min: {:.2f}\n", name, cpu.front());
  fmt::print("{}.cpu_ms_median: {:.2f}\n", name, cpu[cpu.size() / 2]);
  for (int j = 0; j < mdp.num_components(); ++j)
    fmt::print("{}.return.{}: {:.15g} +- {:.2e}\n", name, mdp.component_names()[j],
               h.component_return[j], h.component_bound[j]);
  fmt::print("{}.total_return: {:.15g} +- {:.2e}\n", name, h.total_return, h.total_bound);
  fmt::print("{}.expected_steps: {:.15g} +- {:.2e}\n", name, h.expected_steps, h.steps_bound);
  fmt::print("{}.termination_probability: {:.15g} +- {:.2e}\n", name, h.termination_probability,
             h.probability_bound);
  if (!h.final_expectation.empty()) {
    fmt::print("{}.E_phi_stop: {:.15g} +- {:.2e}\n", name, h.final_expectation[0],
               h.final_bound[0]);
    fmt::print("{}.unshaped_progress_return: {:.15g} +- {:.2e}\n", name,
               h.component_return[0] - h.final_expectation[0] + phi0,
               h.component_bound[0] + h.final_bound[0]);
  }
  fmt::print("{}.certificate: {} {} bound {:.2e}; {}\n", name,
             qdecomp::to_string(h.certificate.status), qdecomp::to_string(h.certificate.accuracy),
             h.certificate.bound, h.certificate.message);
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  qdecomp::RacetrackOptions ro;
  qdecomp::HorizonOptions o;
  int repeat = 20;
  bool selfish = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return qdecomp::bench::next_value(argc, argv, i); };
    if (a == "--track") {
      ro = qdecomp::bench::track_preset(next());
    } else if (a == "--horizon") {
      o.horizon = std::stoi(next());
    } else if (a == "--repeat") {
      repeat = std::max(1, std::stoi(next()));
    } else if (a == "--tail") {
      o.tail_tolerance = std::stod(next());
    } else if (a == "--selfish") {
      selfish = true;
    } else if (a == "--accuracy") {
      try {
        return accuracy_table();
      } catch (const std::exception& e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        return 1;
      }
    } else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  try {
    auto t0 = std::chrono::steady_clock::now();
    const qdecomp::RacetrackWorld world(ro);
    const auto mdp = qdecomp::racetrack_mdp_double(world);
    std::vector<int> starts;
    for (const auto& st : world.start_states()) starts.push_back(world.encode(st));
    fmt::print("build.seconds: {:.3f}\n", qdecomp::bench::seconds_since(t0));
    fmt::print("build.states: {}\n", mdp.num_states());
    fmt::print("build.entries: {}\n", mdp.num_entries());
    fmt::print("start_states: {}\n", starts.size());
    fmt::print("horizon: {}\n", o.horizon);
    fmt::print("tail_tolerance: {:.1e}\n", o.tail_tolerance);
    std::vector<double> phi(mdp.num_states());
    for (int s = 0; s < mdp.num_states(); ++s)
      phi[s] = qdecomp::to_double_nearest(world.potential(s));
    double phi0 = 0;
    for (const int s : starts) phi0 += phi[s];
    phi0 /= static_cast<double>(starts.size());
    o.final_state_functions = {phi};
    o.final_function_error = 0x1p-53;
    std::fflush(stdout);

    t0 = std::chrono::steady_clock::now();
    const auto opt = qdecomp::solve_optimal_total(mdp);
    fmt::print("pi_star.solve_seconds: {:.3f}\n", qdecomp::bench::seconds_since(t0));
    double v_start = 0;
    for (const int s : starts) v_start += opt.v[s];
    v_start /= static_cast<double>(starts.size());
    fmt::print("pi_star.v_star_start_mean: {:.15g} (certificate bound {:.2e})\n", v_start,
               opt.certificate.bound);
    std::fflush(stdout);
    run("pi_star", mdp, opt.policy, starts, o, repeat, phi0);

    std::vector<int> noisy = opt.policy;
    auto g = qdecomp::derive_stream(1, 0, qdecomp::Purpose::kTest);
    for (int s = 0; s < mdp.num_states(); ++s)
      if (!mdp.is_terminal(s) && qdecomp::uniform_below(g, 20) == 0)
        noisy[s] = static_cast<int>(qdecomp::uniform_below(g, qdecomp::kRacetrackActions));
    run("pi_star_5pct", mdp, noisy, starts, o, repeat, phi0);

    std::vector<int> fixed(mdp.num_states(), qdecomp::kRacetrackNoAcceleration);
    run("no_accel", mdp, fixed, starts, o, repeat, phi0);
    std::fill(fixed.begin(), fixed.end(), qdecomp::racetrack_action(1, 0));
    run("right", mdp, fixed, starts, o, repeat, phi0);

    if (selfish) {
      t0 = std::chrono::steady_clock::now();
      const auto sc = qdecomp::selfish_components(mdp, {}, &opt);
      fmt::print("pi_tilde.solve_seconds: {:.3f}\n", qdecomp::bench::seconds_since(t0));
      fmt::print("pi_tilde.evaluation: {}; {}\n",
                 qdecomp::to_string(sc.policy_values.certificate.status),
                 sc.policy_values.certificate.message);
      run("pi_tilde", mdp, sc.policy, starts, o, repeat, phi0);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}

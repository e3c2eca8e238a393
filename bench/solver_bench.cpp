// Benchmark driver for the solvers' performance workload (docs/performance.md).
//
//   solver_bench --states N [--actions 9] [--successors 6] [--components 2] [--seed 1]
//                [--gamma-num 99 --gamma-den 100] [--sweeps 20] [--stream-mib 768]
//                [--skip PART]... [--rational] [--threads T]
//
// Generates random_mdp_double(N, A, k, K, seed, gamma) in memory and reports, one "key: value"
// line per figure (wall-clock seconds; the solvers' loops on --threads T threads, default 1,
// solvers/parallel.hpp):
//   generate      time of random_mdp_double (and of the rational random_mdp with --rational)
//   sweep         one Bellman optimality sweep (the solvers' own loop, detail::bellman_max_sweep),
//                 min and median over --sweeps sweeps, the bytes it streams and the bandwidth
//   vi            solve_optimal(value_iteration, Jacobi, tolerance 1e-6): time, sweeps, bound
//   evaluation    evaluate_policy(vi's greedy policy, iterative, 1e-6): time, sweeps, and the
//                 cost per sweep and per entry of the policy's chain (certificates included)
//   pi            solve_optimal(policy_iteration, tolerance 1e-6): time, steps, bound, certified
//   baseline      plain Gauss-Seidel value iteration stopped at ||V_k - V_{k-1}|| < 1e-6 (no
//                 certificate), its time, sweeps and max |V_baseline - V_certified|
//   components    optimal_components and selfish_components end to end (policy iteration)
//   memory        VmHWM (peak resident set) before the STREAM arrays are allocated
//   stream        STREAM-like copy and triad over three arrays of --stream-mib MiB each
// Parts can be skipped with --skip sweep|vi|evaluation|pi|baseline|components|stream.
#include <fmt/core.h>

#include "qdecomp/solvers/parallel.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "qdecomp/solvers/bellman.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/optimal.hpp"
#include "qdecomp/worlds/random_mdp.hpp"

namespace {

using Clock = std::chrono::steady_clock;
using qdecomp::DecomposedMdp;

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// CPU time of this process (user + system), seconds: robust to other load on the machine.
double cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

/// Peak resident set size (VmHWM) in MiB, from /proc/self/status.
double peak_rss_mib() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmHWM:", 0) == 0) return std::atof(line.c_str() + 6) / 1024.0;
  return -1;
}

/// STREAM-like copy (c = a, 16 bytes per element) and triad (a = b + q c, 24 bytes per
/// element), best of `reps`, in GB/s (1e9 bytes). Write-allocate traffic is not counted, as in
/// STREAM.
struct Stream {
  double copy_gbs = 0, triad_gbs = 0;
};
Stream measure_stream(std::size_t mib, int reps) {
  const std::size_t n = mib * 1024 * 1024 / sizeof(double);
  std::vector<double> a(n, 1.0), b(n, 2.0), c(n, 0.0);
  Stream out;
  const double q = 3.0;
  for (int r = 0; r < reps; ++r) {
    auto t0 = Clock::now();
    double* __restrict cp = c.data();
    const double* __restrict ap = a.data();
    for (std::size_t i = 0; i < n; ++i) cp[i] = ap[i];
    double t = seconds_since(t0);
    out.copy_gbs = std::max(out.copy_gbs, 16.0 * n / t / 1e9);
    t0 = Clock::now();
    double* __restrict a2 = a.data();
    const double* __restrict bp = b.data();
    const double* __restrict c2 = c.data();
    for (std::size_t i = 0; i < n; ++i) a2[i] = bp[i] + q * c2[i];
    t = seconds_since(t0);
    out.triad_gbs = std::max(out.triad_gbs, 24.0 * n / t / 1e9);
  }
  // keep the loops observable
  volatile double sink = a[n / 2] + c[n / 3];
  (void)sink;
  return out;
}

/// The uncertified baseline: plain in-place Gauss-Seidel value iteration on the total reward,
/// stopped at max_s |V_k(s) - V_{k-1}(s)| < tol (the common practice). Expected rewards are
/// computed here in double (part of its time).
struct Baseline {
  std::vector<double> v;
  long sweeps = 0;
  double seconds = 0, cpu_seconds = 0;
  double last_change = 0;
};
Baseline baseline_gauss_seidel(const DecomposedMdp<double>& mdp, double tol, long max_sweeps) {
  auto t0 = Clock::now();
  const double c0 = cpu_seconds();
  const int S = mdp.num_states(), A = mdp.num_actions(), K = mdp.num_components();
  const std::int64_t* off = mdp.row_offsets().data();
  const int* next = mdp.next_states().data();
  const double* prob = mdp.probabilities().data();
  const double* rew = mdp.rewards().data();
  const double gamma = mdp.gamma();
  std::vector<double> R(mdp.num_pairs(), 0.0);
  for (std::int64_t p = 0; p < mdp.num_pairs(); ++p) {
    double acc = 0;
    for (std::int64_t i = off[p]; i < off[p + 1]; ++i) {
      double r = 0;
      for (int j = 0; j < K; ++j) r += rew[i * K + j];
      acc += prob[i] * r;
    }
    R[p] = acc;
  }
  std::vector<char> term(S);
  for (int s = 0; s < S; ++s) term[s] = mdp.is_terminal(s);
  Baseline out;
  out.v.assign(S, 0.0);
  double* v = out.v.data();
  while (out.sweeps < max_sweeps) {
    double change = 0;
    for (int s = 0; s < S; ++s) {
      if (term[s]) continue;
      const std::int64_t p0 = static_cast<std::int64_t>(s) * A;
      double best = -std::numeric_limits<double>::infinity();
      for (int a = 0; a < A; ++a) {
        const std::int64_t b = off[p0 + a], e = off[p0 + a + 1];
        if (b == e) continue;
        double acc = 0;
        for (std::int64_t i = b; i < e; ++i) acc += prob[i] * v[next[i]];
        const double qv = R[p0 + a] + gamma * acc;
        best = qv > best ? qv : best;
      }
      change = std::max(change, std::abs(best - v[s]));
      v[s] = best;
    }
    ++out.sweeps;
    out.last_change = change;
    if (change < tol) break;
  }
  out.seconds = seconds_since(t0);
  out.cpu_seconds = cpu_seconds() - c0;
  return out;
}

double max_abs_diff(const std::vector<double>& x, const std::vector<double>& y) {
  double m = 0;
  for (std::size_t i = 0; i < x.size(); ++i) m = std::max(m, std::abs(x[i] - y[i]));
  return m;
}

void print_certificate(const char* key, const qdecomp::Certificate& c) {
  fmt::print("{}.status: {}\n{}.accuracy: {}\n{}.bound: {:.3e}\n{}.iterations: {}\n{}.method: {}\n",
             key, qdecomp::to_string(c.status), key, qdecomp::to_string(c.accuracy), key, c.bound,
             key, c.iterations, key, c.method);
}

[[noreturn]] void usage(const char* why) {
  std::fprintf(stderr, "solver_bench: %s\n(see the comment at the top of bench/solver_bench.cpp)\n",
               why);
  std::exit(2);
}

}  // namespace

int main(int argc, char** argv) {
  qdecomp::RandomMdpOptions o;
  o.states = 100000;
  o.actions = 9;
  o.successors = 6;
  o.components = 2;
  o.seed = 1;
  long gnum = 99, gden = 100;
  int sweeps = 20;
  std::size_t stream_mib = 768;
  bool rational = false;
  std::set<std::string> skip;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto val = [&]() -> const char* {
      if (i + 1 >= argc) usage(("missing value after " + a).c_str());
      return argv[++i];
    };
    if (a == "--states")
      o.states = std::atoi(val());
    else if (a == "--actions")
      o.actions = std::atoi(val());
    else if (a == "--successors")
      o.successors = std::atoi(val());
    else if (a == "--components")
      o.components = std::atoi(val());
    else if (a == "--seed")
      o.seed = std::strtoull(val(), nullptr, 10);
    else if (a == "--gamma-num")
      gnum = std::atol(val());
    else if (a == "--gamma-den")
      gden = std::atol(val());
    else if (a == "--sweeps")
      sweeps = std::atoi(val());
    else if (a == "--threads")
      qdecomp::set_solver_threads(std::atoi(val()));
    else if (a == "--stream-mib")
      stream_mib = std::strtoull(val(), nullptr, 10);
    else if (a == "--skip")
      skip.insert(val());
    else if (a == "--rational")
      rational = true;
    else
      usage(("unknown argument " + a).c_str());
  }
  o.gamma = qdecomp::Rational(gnum, gden);
  o.gamma.canonicalize();
  const bool run = true;
  auto want = [&](const char* part) { return run && !skip.count(part); };

  fmt::print("config: states={} actions={} successors={} components={} seed={} gamma={}/{}\n",
             o.states, o.actions, o.successors, o.components, o.seed, gnum, gden);
  if (rational) {
    auto t0 = Clock::now();
    double c0 = cpu_seconds();
    auto exact = qdecomp::random_mdp(o);
    fmt::print("generate.rational_seconds: {:.3f}\ngenerate.rational_cpu_seconds: {:.3f}\n",
               seconds_since(t0), cpu_seconds() - c0);
    fmt::print("memory.peak_after_rational_mib: {:.0f}\n", peak_rss_mib());
  }
  auto t0 = Clock::now();
  double c0 = cpu_seconds();
  const DecomposedMdp<double> mdp = qdecomp::random_mdp_double(o);
  fmt::print("generate.double_seconds: {:.3f}\ngenerate.double_cpu_seconds: {:.3f}\n",
             seconds_since(t0), cpu_seconds() - c0);
  fmt::print("model.entries: {}\nmodel.pairs: {}\nmodel.representation_error: {:.3g}\n",
             mdp.num_entries(), mdp.num_pairs(), mdp.representation_error());
  fmt::print("memory.peak_after_generate_mib: {:.0f}\n", peak_rss_mib());
  const int S = mdp.num_states();
  const int K = mdp.num_components();
  const std::vector<double> ones(K, 1.0);

  double sweep_seconds = 0, sweep_bytes = 0;
  if (want("sweep")) {
    const auto rc = qdecomp::detail::make_reward_columns(mdp, qdecomp::detail::total_weights(K));
    std::vector<double> v(S, 0.0), w(S, 0.0);
    std::vector<double> times;
    double sink = 0;
    for (int r = 0; r < sweeps + 2; ++r) {
      auto t = Clock::now();
      const auto st = qdecomp::detail::bellman_max_sweep(mdp, rc, 0, v.data(), w.data());
      const double dt = seconds_since(t);
      sink += st.dabs;
      v.swap(w);
      if (r >= 2) times.push_back(dt);  // two warm-up sweeps
    }
    std::sort(times.begin(), times.end());
    // Bytes a sweep must move from memory at least once: per entry next state (int) and
    // probability (double); per pair row offset (int64) and expected reward (double); per
    // state V read and written (double) and the terminal flag (char). V is gathered at random,
    // which costs more than this when V does not fit in the caches.
    const double bytes = static_cast<double>(mdp.num_entries()) * (4 + 8) +
                         static_cast<double>(mdp.num_pairs()) * (8 + 8) + 8.0 +
                         static_cast<double>(S) * (8 + 8 + 1);
    fmt::print("sweep.seconds_min: {:.5f}\nsweep.seconds_median: {:.5f}\n", times.front(),
               times[times.size() / 2]);
    fmt::print("sweep.bytes: {:.0f}\nsweep.gbs_at_min: {:.2f}\n", bytes,
               bytes / times.front() / 1e9);
    fmt::print("sweep.checksum: {:.6g}\n", sink);
    sweep_seconds = times.front();
    sweep_bytes = bytes;
  }

  qdecomp::OptimalValues<double> vi;
  if (want("vi") || want("baseline")) {
    qdecomp::OptimalOptions opt;
    opt.method = qdecomp::OptimalMethod::value_iteration;
    opt.tolerance = 1e-6;
    t0 = Clock::now();
    c0 = cpu_seconds();
    vi = qdecomp::solve_optimal(mdp, ones, opt);
    fmt::print("vi.seconds: {:.3f}\nvi.cpu_seconds: {:.3f}\n", seconds_since(t0),
               cpu_seconds() - c0);
    print_certificate("vi", vi.certificate);
    fmt::print("vi.bound_le_1e-6: {}\n", vi.certificate.bound <= 1e-6 ? "yes" : "NO");
    fmt::print("vi.policy_certified_optimal: {}\nvi.tied_states: {}\n",
               vi.policy_certified_optimal ? "yes" : "no", vi.tied_states().size());
  }
  if (want("evaluation") && !vi.policy.empty()) {
    // Policy evaluation of value iteration's greedy policy by the iterative method (Jacobi at
    // gamma < 1, as policy iteration's evaluations of large chains): its cost per sweep and per
    // entry of the policy's chain, against the optimality sweep's per entry of the model.
    qdecomp::EvaluationOptions eo;
    eo.method = qdecomp::LinearMethod::iterative;
    eo.tolerance = 1e-6;
    const auto pol = qdecomp::Policy<double>::deterministic(mdp, vi.policy);
    std::int64_t chain = 0;
    for (int s = 0; s < S; ++s)
      if (!mdp.is_terminal(s))
        chain += mdp.row_end(mdp.pair(s, vi.policy[s])) - mdp.row_begin(mdp.pair(s, vi.policy[s]));
    t0 = Clock::now();
    const auto ev = qdecomp::evaluate_policy(mdp, pol, eo);
    const double secs = seconds_since(t0);
    const long its = std::max<long>(1, ev.certificate.iterations);
    fmt::print("evaluation.seconds: {:.3f}\nevaluation.sweeps: {}\nevaluation.chain_entries: {}\n",
               secs, ev.certificate.iterations, chain);
    fmt::print("evaluation.seconds_per_sweep_with_certificates: {:.5f}\n", secs / its);
    fmt::print("evaluation.ns_per_chain_entry_per_sweep: {:.2f}\n",
               secs / its / static_cast<double>(chain) * 1e9);
    if (sweep_seconds > 0)
      fmt::print("sweep.ns_per_model_entry: {:.2f}\n",
                 sweep_seconds / static_cast<double>(mdp.num_entries()) * 1e9);
    print_certificate("evaluation", ev.certificate);
    // the marginal cost of a sweep: a second evaluation to a much smaller tolerance, the
    // difference in time over the difference in sweeps (the fixed costs, reward columns, chain,
    // final Q from V over every pair, cancel; the certificates checked in between stay)
    eo.tolerance = 1e-11;
    t0 = Clock::now();
    const auto ev2 = qdecomp::evaluate_policy(mdp, pol, eo);
    const double secs2 = seconds_since(t0);
    const long more = ev2.certificate.iterations - ev.certificate.iterations;
    fmt::print("evaluation.tight_seconds: {:.3f}\nevaluation.tight_sweeps: {}\n", secs2,
               ev2.certificate.iterations);
    if (more > 0)
      fmt::print("evaluation.marginal_ns_per_chain_entry_per_sweep: {:.2f}\n",
                 (secs2 - secs) / static_cast<double>(more) / static_cast<double>(chain) * 1e9);
    // The sweep itself: 400 and then 800 sweeps toward an unreachable tolerance; between them
    // the certificates (checked every max(8, k/4) sweeps) come only about 3 times, so the
    // difference over 400 sweeps is the sweep's cost, about 4% of certificates included.
    auto timed = [&](long sweeps_limit) {
      qdecomp::EvaluationOptions lo = eo;
      lo.tolerance = 1e-300;
      lo.max_iterations = sweeps_limit;
      const auto t = Clock::now();
      const auto e = qdecomp::evaluate_policy(mdp, pol, lo);
      return std::pair<double, long>(seconds_since(t), e.certificate.iterations);
    };
    const auto [t400, n400] = timed(400);
    const auto [t800, n800] = timed(800);
    if (n800 > n400)
      fmt::print(
          "evaluation.sweep_ns_per_chain_entry: {:.2f} ({} -> {} sweeps)\n",
          (t800 - t400) / static_cast<double>(n800 - n400) / static_cast<double>(chain) * 1e9, n400,
          n800);
  }
  if (want("pi")) {
    qdecomp::OptimalOptions opt;
    opt.method = qdecomp::OptimalMethod::policy_iteration;
    opt.tolerance = 1e-6;
    t0 = Clock::now();
    c0 = cpu_seconds();
    const auto pi = qdecomp::solve_optimal(mdp, ones, opt);
    fmt::print("pi.seconds: {:.3f}\npi.cpu_seconds: {:.3f}\n", seconds_since(t0),
               cpu_seconds() - c0);
    print_certificate("pi", pi.certificate);
    fmt::print("pi.improvement_steps: {}\n", pi.improvement_steps);
    fmt::print("pi.policy_certified_optimal: {}\npi.tied_states: {}\n",
               pi.policy_certified_optimal ? "yes" : "no", pi.tied_states().size());
    if (!vi.v.empty()) {
      fmt::print("pi.max_abs_v_minus_vi: {:.3e}\n", max_abs_diff(pi.v, vi.v));
      long differ = 0;
      for (int s = 0; s < S; ++s) differ += pi.policy[s] != vi.policy[s];
      fmt::print("pi.policy_states_differing_from_vi: {}\n", differ);
    }
  }
  if (want("baseline")) {
    const Baseline bl = baseline_gauss_seidel(mdp, 1e-6, 1000000);
    fmt::print(
        "baseline.seconds: {:.3f}\nbaseline.cpu_seconds: {:.3f}\nbaseline.sweeps: {}\n"
        "baseline.last_change: {:.3e}\n",
        bl.seconds, bl.cpu_seconds, bl.sweeps, bl.last_change);
    const double diff = max_abs_diff(bl.v, vi.v);
    fmt::print("baseline.max_abs_v_minus_certified: {:.3e}\n", diff);
    // |V_b - V*| >= |V_b - V_c| - |V_c - V*| >= diff - bound, at the worst state
    fmt::print("baseline.proven_error_at_least: {:.3e}\n",
               std::max(0.0, diff - vi.certificate.bound));
    const double g = mdp.gamma();
    fmt::print("baseline.sound_bound_gamma_over_1_minus_gamma: {:.3e}\n",
               g / (1 - g) * bl.last_change);
  }
  if (want("components")) {
    qdecomp::OptimalOptions opt;
    opt.tolerance = 1e-6;
    t0 = Clock::now();
    c0 = cpu_seconds();
    const auto oc = qdecomp::optimal_components(mdp, opt);
    fmt::print("optimal_components.seconds: {:.3f}\noptimal_components.cpu_seconds: {:.3f}\n",
               seconds_since(t0), cpu_seconds() - c0);
    print_certificate("optimal_components", oc.certificate);
    t0 = Clock::now();
    c0 = cpu_seconds();
    const auto sc = qdecomp::selfish_components(mdp, opt);
    fmt::print("selfish_components.seconds: {:.3f}\nselfish_components.cpu_seconds: {:.3f}\n",
               seconds_since(t0), cpu_seconds() - c0);
    print_certificate("selfish_components", sc.certificate);
  }
  fmt::print("memory.peak_mib: {:.0f}\n", peak_rss_mib());
  if (want("stream")) {
    const Stream st = measure_stream(stream_mib, 5);
    fmt::print("stream.array_mib: {}\nstream.copy_gbs: {:.2f}\nstream.triad_gbs: {:.2f}\n",
               stream_mib, st.copy_gbs, st.triad_gbs);
    if (sweep_seconds > 0) {
      const double bound = sweep_bytes / (std::max(st.copy_gbs, st.triad_gbs) * 1e9);
      fmt::print("sweep.bandwidth_bound_seconds: {:.5f}\nsweep.ratio_to_bound: {:.2f}\n", bound,
                 sweep_seconds / bound);
    }
  }
  std::fflush(stdout);
  return 0;
}

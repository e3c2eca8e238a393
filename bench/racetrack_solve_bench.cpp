// Time and memory of the exact references of the racetrack world (docs/worlds/racetrack.md, "Exact
// references"; docs/performance.md, "Racetrack references").
//
//   racetrack_solve_bench [--track default|small|tiny] [--skip total|components|selfish]...
//                         [--method policy|value] [--evaluation automatic|lu|iterative]
//                         [--max-speed V] [--no-reuse]
//
// Builds racetrack_mdp_double of the chosen track (gamma = 1, components progress and
// collision) and times, single thread, wall clock:
//   total       solve_optimal_total (V*, Q*, pi*)
//   components  optimal_components (pi* and Q*_j = Q_j^{pi*})
//   selfish     selfish_components (Q~_j per component, pi~, V_j^{pi~}, and V* for the loss;
//               V* is reused from optimal_components, as `qdecomp solve --what all` does,
//               unless --no-reuse or --skip components)
// For every solve it prints one "key: value" line per figure: seconds, the certificate (status,
// accuracy, bound, residual, iterations, method, message), policy_certified_optimal,
// ssp_certified, the tie certificate (identical / distinct tied rows, value gap V* - V^pi,
// expected-visits bound; per-component bounds with their tie gaps), policy-iteration steps, the
// solver's phases (OptimalValues::phase_seconds)
// and the mean value over the start states (V*, V~_j, V*_j, V_j^{pi~}); then VmHWM (peak
// resident set, /proc/self/status).
#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <set>
#include <string>

#include "bench_support.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/optimal.hpp"
#include "qdecomp/worlds/racetrack.hpp"

namespace {

void report_certificate(const std::string& key, const qdecomp::Certificate& c) {
  fmt::print("{}.status: {}\n", key, qdecomp::to_string(c.status));
  fmt::print("{}.accuracy: {}\n", key, qdecomp::to_string(c.accuracy));
  fmt::print("{}.bound: {:.3e}\n", key, c.bound);
  fmt::print("{}.residual: {:.3e}\n", key, c.residual);
  fmt::print("{}.iterations: {}\n", key, c.iterations);
  fmt::print("{}.method: {}\n", key, c.method);
  fmt::print("{}.message: {}\n", key, c.message);
}

std::vector<int> g_starts;  // start states of the track

double start_mean(const std::vector<double>& v, std::size_t offset = 0) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  double sum = 0;
  for (const int s : g_starts) sum += v[offset + static_cast<std::size_t>(s)];
  return sum / static_cast<double>(g_starts.size());
}

void report_optimal(const std::string& key, const qdecomp::OptimalValues<double>& r) {
  fmt::print("{}.v_start_mean: {:.15g}\n", key, start_mean(r.v));
  report_certificate(key, r.certificate);
  fmt::print("{}.policy_certified_optimal: {}\n", key, r.policy_certified_optimal);
  fmt::print("{}.ssp_certified: {}\n", key, r.ssp_certified);
  fmt::print("{}.tied_states: {}\n", key, r.tied_states().size());
  const auto& tc = r.tie_certificate;
  fmt::print("{}.ties.identical_row_states: {}\n", key, tc.identical_row_states);
  fmt::print("{}.ties.distinct_row_states: {}\n", key, tc.distinct_row_states);
  fmt::print("{}.ties.candidates_proven: {}\n", key, !tc.candidates.empty());
  fmt::print("{}.ties.max_gain: {:.3e}\n", key, tc.max_gain);
  fmt::print("{}.ties.value_gap: {:.3e}\n", key, tc.value_gap);
  fmt::print("{}.ties.tie_states: {}\n", key, tc.tie_states);
  fmt::print("{}.ties.visits_bound: {:.6g}\n", key, tc.visits_bound);
  fmt::print("{}.improvement_steps: {}\n", key, r.improvement_steps);
  for (const auto& [name, sec] : r.phase_seconds)
    fmt::print("{}.phase: {:8.3f} s  {}\n", key, sec, name);
}

}  // namespace

int main(int argc, char** argv) {
  qdecomp::RacetrackOptions o;
  std::set<std::string> skip;
  qdecomp::OptimalOptions opt;
  bool reuse = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return qdecomp::bench::next_value(argc, argv, i); };
    if (a == "--track") {
      o = qdecomp::bench::track_preset(next());
    } else if (a == "--max-speed") {
      o.max_speed = std::stoi(next());
    } else if (a == "--evaluation") {
      const std::string m = next();
      if (m == "automatic")
        opt.evaluation.method = qdecomp::LinearMethod::automatic;
      else if (m == "lu")
        opt.evaluation.method = qdecomp::LinearMethod::sparse_lu;
      else if (m == "iterative")
        opt.evaluation.method = qdecomp::LinearMethod::iterative;
      else {
        std::fprintf(stderr, "--evaluation: automatic, lu or iterative\n");
        return 2;
      }
    } else if (a == "--no-reuse") {
      reuse = false;
    } else if (a == "--skip") {
      skip.insert(next());
    } else if (a == "--method") {
      const std::string m = next();
      if (m == "policy")
        opt.method = qdecomp::OptimalMethod::policy_iteration;
      else if (m == "value")
        opt.method = qdecomp::OptimalMethod::value_iteration;
      else {
        std::fprintf(stderr, "--method: policy or value\n");
        return 2;
      }
    } else {
      std::fprintf(stderr, "unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  try {
    auto t0 = std::chrono::steady_clock::now();
    const qdecomp::RacetrackWorld world(o);
    const auto mdp = qdecomp::racetrack_mdp_double(world);
    for (const auto& st : world.start_states()) g_starts.push_back(world.encode(st));
    fmt::print("build.seconds: {:.3f}\n", qdecomp::bench::seconds_since(t0));
    fmt::print("build.states: {}\n", mdp.num_states());
    fmt::print("build.entries: {}\n", mdp.num_entries());
    fmt::print("build.peak_rss_mib: {:.1f}\n", qdecomp::bench::peak_rss_kib() / 1024.0);
    std::fflush(stdout);
    double all = 0;
    if (!skip.count("total")) {
      t0 = std::chrono::steady_clock::now();
      const auto r = qdecomp::solve_optimal_total(mdp, opt);
      const double sec = qdecomp::bench::seconds_since(t0);
      fmt::print("total.seconds: {:.3f}\n", sec);
      report_optimal("total", r);
      fmt::print("total.peak_rss_mib: {:.1f}\n", qdecomp::bench::peak_rss_kib() / 1024.0);
      std::fflush(stdout);
    }
    qdecomp::OptimalComponents<double> oc;
    if (!skip.count("components")) {
      t0 = std::chrono::steady_clock::now();
      oc = qdecomp::optimal_components(mdp, opt);
      const auto& r = oc;
      const double sec = qdecomp::bench::seconds_since(t0);
      all += sec;
      fmt::print("components.seconds: {:.3f}\n", sec);
      report_certificate("components", r.certificate);
      report_optimal("components.total", r.total);
      report_certificate("components.evaluation", r.components.certificate);
      fmt::print("components.distinct_candidate_states: {}\n", r.distinct_candidate_states);
      for (int j = 0; j < mdp.num_components(); ++j) {
        const std::string name = mdp.component_names()[j];
        fmt::print("components.{}.v_start_mean: {:.15g}\n", name,
                   start_mean(r.components.v, static_cast<std::size_t>(j) * mdp.num_states()));
        if (!r.tie_gap.empty())
          fmt::print("components.{}.bound: {:.3e} (tie gap {:.3e})\n", name,
                     r.components.component_bound[j], r.tie_gap[j]);
      }
      fmt::print("components.peak_rss_mib: {:.1f}\n", qdecomp::bench::peak_rss_kib() / 1024.0);
      std::fflush(stdout);
    }
    if (!skip.count("selfish")) {
      t0 = std::chrono::steady_clock::now();
      const bool reused = reuse && !skip.count("components") && oc.total.certificate.has_values();
      const auto r = qdecomp::selfish_components(mdp, opt, reused ? &oc.total : nullptr);
      const double sec = qdecomp::bench::seconds_since(t0);
      all += sec;
      fmt::print("selfish.seconds: {:.3f}\n", sec);
      fmt::print("selfish.reused_optimal_total: {}\n", reused);
      report_certificate("selfish", r.certificate);
      for (std::size_t j = 0; j < r.selfish.size(); ++j)
        report_optimal("selfish." + mdp.component_names()[j], r.selfish[j]);
      report_certificate("selfish.policy_values", r.policy_values.certificate);
      fmt::print(
          "selfish.policy_tied_states: {}\n",
          std::count_if(r.tied.begin(), r.tied.end(), [](const auto& t) { return t.size() > 1; }));
      fmt::print("selfish.distinct_tied_states: {}\n", r.distinct_tied_states);
      fmt::print("selfish.visits_bound: {:.6g}\n", r.visits_bound);
      for (int j = 0; j < mdp.num_components(); ++j) {
        const std::string name = mdp.component_names()[j];
        fmt::print("selfish.policy_values.{}.v_start_mean: {:.15g}\n", name,
                   start_mean(r.policy_values.v, static_cast<std::size_t>(j) * mdp.num_states()));
        if (!r.tie_gap.empty())
          fmt::print("selfish.policy_values.{}.bound: {:.3e} (tie gap {:.3e})\n", name,
                     r.policy_values.component_bound[j], r.tie_gap[j]);
      }
      report_optimal("selfish.optimal_total", r.optimal_total);
      fmt::print("selfish.peak_rss_mib: {:.1f}\n", qdecomp::bench::peak_rss_kib() / 1024.0);
    }
    fmt::print("references.seconds (components + selfish): {:.3f}\n", all);
    fmt::print("peak_rss_mib: {:.1f}\n", qdecomp::bench::peak_rss_kib() / 1024.0);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  return 0;
}

#include "qdecomp/experiments/convergence.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <map>
#include <mutex>
#include <sstream>
#include <stdexcept>
#include <thread>

#include "qdecomp/analytic/dollars_euros.hpp"
#include "qdecomp/experiments/dollars_euros_table.hpp"
#include "qdecomp/experiments/format.hpp"
#include "qdecomp/experiments/gnuplot.hpp"
#include "qdecomp/experiments/report.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/scalar.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/policy_evaluation.hpp"

namespace qdecomp::experiments {

using learn::Learner;
using learn::LearnMethod;
using learn::method_name;
using learn::Simulator;

void ConvergenceOptions::validate() const {
  world.validate();
  if (checkpoints.empty()) throw InputError("ConvergenceOptions.checkpoints: empty");
  for (std::size_t i = 0; i < checkpoints.size(); ++i)
    if (!(checkpoints[i] >= 1) || (i > 0 && !(checkpoints[i] > checkpoints[i - 1])))
      throw InputError("ConvergenceOptions.checkpoints[" + std::to_string(i) +
                       "]: must be >= 1 and increasing");
  if (!(seeds >= 2)) throw InputError("ConvergenceOptions.seeds: must be >= 2");
  if (!(threads >= 1)) throw InputError("ConvergenceOptions.threads: must be >= 1");
}

std::vector<std::int64_t> log_checkpoints(int lo, int hi, int per_decade) {
  std::vector<std::int64_t> out;
  for (int i = 0;; ++i) {
    const double e = lo + static_cast<double>(i) / per_decade;
    if (e > hi + 1e-12) break;
    const auto n = static_cast<std::int64_t>(std::llround(std::pow(10.0, e)));
    if (out.empty() || n > out.back()) out.push_back(n);
  }
  return out;
}

ConvergenceData dollars_euros_convergence(const ConvergenceOptions& o) {
  o.validate();
  ConvergenceData d;
  d.options = o;
  const auto exact = dollars_euros_mdp(o.world);
  const auto star = optimal_components(exact);
  const auto tilde = selfish_components(exact);
  const auto mdp = exact.convert<double>();
  Simulator<double> sim(mdp);
  const int s0 = kDollarsEurosS0, A = 4;
  const LearnMethod methods[2] = {LearnMethod::local_q, LearnMethod::local_sarsa};
  for (LearnMethod m : methods)
    for (int j = 0; j < 2; ++j) {
      ConvergenceSeries s;
      s.method = m;
      s.component = j;
      s.target = m == LearnMethod::local_q ? "Q~_j" : "Q*_j";
      s.expected_action = m == LearnMethod::local_q ? tilde.policy[s0] : star.total.policy[s0];
      d.series.push_back(s);
    }
  auto ref = [&](LearnMethod m, int j, int a) {
    return to_double_nearest(m == LearnMethod::local_q ? tilde.selfish[j].Q(s0, a)
                                                       : star.components.Q(j, s0, a));
  };
  const std::size_t C = o.checkpoints.size();
  const int R = o.seeds;
  // jobs: (method index, run); results [series][run][checkpoint], greedy per (method, run)
  d.per_run.assign(4, std::vector<std::vector<double>>(R, std::vector<double>(C, 0.0)));
  std::vector<int> greedy(static_cast<std::size_t>(2 * R), -1);
  // greedy policies [method][run][checkpoint], evaluated exactly after the runs
  std::vector<std::vector<std::vector<std::vector<int>>>> policies(
      2, std::vector<std::vector<std::vector<int>>>(R, std::vector<std::vector<int>>(C)));
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::mutex mutex;
  auto worker = [&] {
    for (;;) {
      const int job = next.fetch_add(1);
      if (job >= 2 * R) return;
      const int mi = job / R, run = job % R;
      try {
        Learner<double> L(sim, de_learn_options(methods[mi]), o.root_seed,
                          static_cast<std::uint64_t>(run));
        std::int64_t done = 0;
        for (std::size_t c = 0; c < C; ++c) {
          L.run(o.checkpoints[c] - done);
          done = o.checkpoints[c];
          for (int j = 0; j < 2; ++j) {
            double e = 0;
            for (int a = 0; a < A; ++a)
              e = std::max(e, std::fabs(L.Q(j, s0, a) - ref(methods[mi], j, a)));
            d.per_run[static_cast<std::size_t>(mi * 2 + j)][run][c] = e;
          }
          auto& pol = policies[mi][run][c];
          for (int st = 0; st < sim.num_states(); ++st) pol.push_back(L.greedy_action(st));
        }
        greedy[static_cast<std::size_t>(job)] = L.greedy_action(s0);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!error) error = std::current_exception();
      }
    }
  };
  if (o.threads == 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < o.threads; ++t) pool.emplace_back(worker);
    for (auto& t : pool) t.join();
  }
  if (error) std::rethrow_exception(error);
  for (std::size_t k = 0; k < 4; ++k) {
    auto& s = d.series[k];
    std::vector<double> v(static_cast<std::size_t>(R));
    for (std::size_t c = 0; c < C; ++c) {
      for (int r = 0; r < R; ++r) v[r] = d.per_run[k][r][c];
      s.error.push_back(summarize(v));
    }
    const int mi = static_cast<int>(k / 2);
    for (int r = 0; r < R; ++r) s.greedy_expected += greedy[mi * R + r] == s.expected_action;
  }
  // exact values of the greedy policies (one evaluation per distinct policy)
  const Rational v_star = star.total.v[s0], v_tilde = tilde.policy_values.total_v(s0);
  d.v_star = to_double_nearest(v_star);
  d.v_pi_tilde = to_double_nearest(v_tilde);
  d.v_star_text = format_rational(v_star);
  d.v_pi_tilde_text = format_rational(v_tilde);
  std::map<std::vector<int>, Rational> value_of;
  for (int mi = 0; mi < 2; ++mi) {
    GreedyValueSeries g;
    g.method = methods[mi];
    const bool local_q = methods[mi] == LearnMethod::local_q;
    g.limit = local_q ? "V^pi~" : "V*";
    const Rational limit = local_q ? v_tilde : v_star;
    g.limit_value = to_double_nearest(limit);
    g.limit_text = format_rational(limit);
    g.per_run.assign(R, std::vector<double>(C, 0.0));
    g.runs_at_limit.assign(C, 0);
    for (int r = 0; r < R; ++r)
      for (std::size_t c = 0; c < C; ++c) {
        const auto& pol = policies[mi][r][c];
        auto it = value_of.find(pol);
        if (it == value_of.end()) {
          const auto v = evaluate_policy(exact, Policy<Rational>::deterministic(exact, pol));
          if (!v.certificate.meets_request())
            throw std::logic_error("convergence: the exact evaluation of a greedy policy failed: " +
                                   v.certificate.message);
          it = value_of.emplace(pol, v.total_v(s0)).first;
        }
        g.per_run[r][c] = to_double_nearest(it->second);
        g.runs_at_limit[c] += it->second == limit;
      }
    std::vector<double> v(static_cast<std::size_t>(R));
    for (std::size_t c = 0; c < C; ++c) {
      for (int r = 0; r < R; ++r) v[r] = g.per_run[r][c];
      g.value.push_back(summarize(v));
    }
    d.greedy.push_back(std::move(g));
  }
  return d;
}

namespace {
const char* component_name(int j) {
  return j == 0 ? "dollars" : "euros";
}
}  // namespace

std::string convergence_csv(const ConvergenceData& d) {
  std::ostringstream os;
  os << csv_row({"method", "component", "target", "steps", "runs", "mean_error", "ci_half_width",
                 "ci_lo", "ci_hi"});
  for (const auto& s : d.series)
    for (std::size_t c = 0; c < d.options.checkpoints.size(); ++c) {
      const auto& e = s.error[c];
      auto f = [](double x) { return ScalarTraits<double>::format(x); };
      os << csv_row({method_name(s.method), component_name(s.component), s.target,
                     std::to_string(d.options.checkpoints[c]), std::to_string(e.runs), f(e.mean),
                     f(e.half_width), f(e.lo()), f(e.hi())});
    }
  return os.str();
}

std::string convergence_greedy_csv(const ConvergenceData& d) {
  std::ostringstream os;
  os << csv_row({"method", "steps", "runs", "mean_greedy_value", "ci_half_width", "ci_lo", "ci_hi",
                 "limit", "limit_value", "runs_at_limit", "v_star", "v_pi_tilde"});
  auto f = [](double x) { return ScalarTraits<double>::format(x); };
  for (const auto& g : d.greedy)
    for (std::size_t c = 0; c < d.options.checkpoints.size(); ++c) {
      const auto& e = g.value[c];
      os << csv_row({method_name(g.method), std::to_string(d.options.checkpoints[c]),
                     std::to_string(e.runs), f(e.mean), f(e.half_width), f(e.lo()), f(e.hi()),
                     g.limit, g.limit_text, std::to_string(g.runs_at_limit[c]), d.v_star_text,
                     d.v_pi_tilde_text});
    }
  return os.str();
}

ConvergenceFigure plot_convergence_greedy(const ConvergenceData& d) {
  std::ostringstream data;
  double ymin = std::min(d.v_star, d.v_pi_tilde), ymax = std::max(d.v_star, d.v_pi_tilde);
  for (const auto& g : d.greedy) {
    for (std::size_t c = 0; c < d.options.checkpoints.size(); ++c) {
      const auto& e = g.value[c];
      ymin = std::min(ymin, e.lo());
      ymax = std::max(ymax, e.hi());
      data << d.options.checkpoints[c] << ' ' << ScalarTraits<double>::format(e.mean) << ' '
           << ScalarTraits<double>::format(e.lo()) << ' ' << ScalarTraits<double>::format(e.hi())
           << '\n';
    }
    data << "\n\n";
  }
  const auto& w = d.options.world;
  const std::string title = fmt::format(
      "Dollars and euros ({{/Symbol e}} = {}, {{/Symbol g}} = {}): exact value V^{{/Symbol "
      "p}}(s_0) "
      "of the learners' greedy policies against steps\\nmean over runs 0..{} of root seed {} with "
      "95% confidence band; the limits V* (local Sarsa) and V^{{/Symbol p}}\\\\~ (local Q)",
      exact_text(w.epsilon), exact_text(w.gamma), d.options.seeds - 1, d.options.root_seed);
  const double pad = 0.05 * (ymax - ymin) + 1e-3;
  const char* colours[2] = {"#d95f02", "#1b9e77"};
  std::string plot = fmt::format(
      "plot {} with lines dt 2 lw 2 lc rgb \"#555555\" title \"V* = {}\", \\\n     {} with lines "
      "dt 3 lw 2 lc rgb \"#999999\" title \"V^{{/Symbol p}}\\\\~ = {}\"",
      ScalarTraits<double>::format(d.v_star), d.v_star_text,
      ScalarTraits<double>::format(d.v_pi_tilde), d.v_pi_tilde_text);
  for (std::size_t i = 0; i < d.greedy.size(); ++i)
    plot += fmt::format(
        ", \\\n     \"greedy.dat\" index {} using 1:3:4 with filledcurves fs transparent solid 0.2 "
        "lc rgb \"{}\" notitle, \\\n     \"greedy.dat\" index {} using 1:2 with linespoints lw 2 "
        "pt 7 ps 0.6 lc rgb \"{}\" title \"{}: exact V of its greedy policy\"",
        i, colours[i], i, colours[i], method_name(d.greedy[i].method));
  plot += "\n";
  const std::string body = fmt::format(
      R"GP(set logscale x
set format x "10^{{%L}}"
set xlabel "steps N"
set ylabel "V^{{/Symbol p}}(s_0), exact"
set title "{title}"
set key center right box opaque
set grid lc rgb "#c0c0c0" lw 0.5
set yrange [{ylo}:{yhi}]
)GP",
      fmt::arg("title", title), fmt::arg("ylo", ymin - pad), fmt::arg("yhi", ymax + pad));
  auto out =
      plot_png_and_svg("convergence_greedy", 1000, 700, body + plot, {{"greedy.dat", data.str()}});
  return ConvergenceFigure{out.png, out.svg};
}

ConvergenceFigure plot_convergence(const ConvergenceData& d) {
  // data: one block per series (index i in gnuplot): steps mean lo hi; lo clamped to mean/100
  // so the band can be drawn on a log axis (noted in the figure's key).
  std::ostringstream data;
  double ymin = 1e300, ymax = 0;
  for (const auto& s : d.series) {
    for (std::size_t c = 0; c < d.options.checkpoints.size(); ++c) {
      const auto& e = s.error[c];
      const double lo = std::max(e.lo(), e.mean / 100);
      ymin = std::min(ymin, lo);
      ymax = std::max(ymax, e.hi());
      data << d.options.checkpoints[c] << ' ' << ScalarTraits<double>::format(e.mean) << ' '
           << ScalarTraits<double>::format(lo) << ' ' << ScalarTraits<double>::format(e.hi())
           << '\n';
    }
    data << "\n\n";
  }
  const auto& w = d.options.world;
  const std::string title = fmt::format(
      "Dollars and euros ({{/Symbol e}} = {}, {{/Symbol g}} = {}): max_a |Q_j(s_0,a) - target| "
      "against steps\\nmean over runs 0..{} of root seed {} with 95% confidence band; "
      "{{/Symbol a}} = n^{{-0.7}}, {{/Symbol e}}_t = 100/(100 + n(s))",
      exact_text(w.epsilon), exact_text(w.gamma), d.options.seeds - 1, d.options.root_seed);
  std::string plot = "plot ";
  const char* colours[4] = {"#d95f02", "#e6ab02", "#1b9e77", "#7570b3"};
  for (std::size_t i = 0; i < d.series.size(); ++i) {
    const auto& s = d.series[i];
    const std::string name =
        fmt::format("{} {}: target {}", method_name(s.method), component_name(s.component),
                    s.method == LearnMethod::local_q ? "Q\\\\~_j" : "Q*_j");
    plot += fmt::format(
        "{}\"conv.dat\" index {} using 1:3:4 with filledcurves fs transparent solid 0.2 "
        "lc rgb \"{}\" notitle, \\\n     \"conv.dat\" index {} using 1:2 with linespoints lw 2 "
        "pt 7 ps 0.6 lc rgb \"{}\" title \"{}\"",
        i ? ", \\\n     " : "", i, colours[i], i, colours[i], name);
  }
  plot += "\n";
  const std::string body = fmt::format(
      R"GP(set logscale xy
set format x "10^{{%L}}"
set format y "10^{{%L}}"
set xlabel "steps N"
set ylabel "max_a |Q_j(s_0, a) - target_j(s_0, a)|"
set title "{title}"
set key top right box opaque
set grid lc rgb "#c0c0c0" lw 0.5
set yrange [{ylo}:{yhi}]
)GP",
      fmt::arg("title", title), fmt::arg("ylo", ymin / 2), fmt::arg("yhi", ymax * 2));
  auto out = plot_png_and_svg("convergence", 1000, 700, body + plot, {{"conv.dat", data.str()}});
  return ConvergenceFigure{out.png, out.svg};
}

ReportSection convergence_report_part(ReportContext& ctx) {
  ReportSection s;
  s.title = "Convergence of the learners (paper Section 3, Theorems 1 and 2)";
  ConvergenceOptions o;
  o.checkpoints = ctx.quick() ? log_checkpoints(2, 4, 4) : log_checkpoints(2, 6, 4);
  o.seeds = ctx.quick() ? 10 : 30;
  o.root_seed = 1;
  o.threads = 2;
  const ConvergenceData d = dollars_euros_convergence(o);
  ctx.write("convergence.csv", convergence_csv(d));
  const ConvergenceFigure fig = plot_convergence(d);
  ctx.write("convergence.png", fig.png);
  ctx.write("convergence.svg", fig.svg);
  ctx.write("convergence_greedy.csv", convergence_greedy_csv(d));
  const ConvergenceFigure gfig = plot_convergence_greedy(d);
  ctx.write("convergence_greedy.png", gfig.png);
  ctx.write("convergence_greedy.svg", gfig.svg);
  const std::int64_t N = o.checkpoints.back();
  std::ostringstream md;
  md << "Local Q-learning (eq. 2) should converge to the selfish Q~_j (eq. 3, Theorem 1) and "
        "local Sarsa (eq. 5) to Q*_j = Q_j^{pi*} (eq. 4, Theorem 2). Dollars and euros at "
        "(epsilon, gamma) = (1/10, 9/10), inside the selfish-NoOp region; targets from the exact "
        "rational solver (equal to the closed forms, see the table above). Schedules: alpha = "
        "n(s,a)^-0.7 (Robbins-Monro), epsilon = 100/(100 + n(s)) (GLIE); runs 0.."
     << o.seeds - 1 << " of root seed " << o.root_seed << ", checkpoints 10^2 .. "
     << fmt::format("{}", N)
     << " steps (4 per decade). Code: `src/experiments/convergence.cpp`.\n\n"
     << "![max_a |Q_j - target| against steps](convergence.png)\n\n"
     << "Figure: `convergence.png` (also `convergence.svg`), data `convergence.csv`; regenerate "
        "with `build/qdecomp reproduce --output "
     << ctx.output_arg << (ctx.quick() ? " --quick" : "")
     << "`. The band is the 95% confidence interval of the mean error over runs (its lower "
        "edge clipped at mean/100 on the log axis). The last checkpoint of a learner equals a "
        "single run of that length: `build/qdecomp learn dollars-euros --method local-q --steps "
     << N << " --seeds " << o.seeds << " --seed " << o.root_seed
     << "` shows the learned values themselves.\n\n"
     << "| learner | component | target | error at " << o.checkpoints.front()
     << " steps | error at " << N << " steps | greedy action at s0 after " << N
     << " steps |\n|---|---|---|---|---|---|\n";
  const char* actions[] = {"Left", "Up", "Right", "NoOp"};
  for (const auto& x : d.series) {
    const auto& a = x.error.front();
    const auto& b = x.error.back();
    // half-widths rounded up (format_bound), like every printed bound
    md << fmt::format("| {} | {} | {} | {:.3g} ± {} | {:.3g} ± {} | {} in {}/{} runs |\n",
                      method_name(x.method), x.component == 0 ? "dollars" : "euros", x.target,
                      a.mean, format_bound(a.half_width), b.mean, format_bound(b.half_width),
                      x.expected_action >= 0 ? actions[x.expected_action] : "-", x.greedy_expected,
                      o.seeds);
  }
  md << "\nThe theory's greedy actions: pi~(s0) = NoOp for local Q, pi*(s0) = Up for local "
        "Sarsa. The error is the largest over the four actions, so it is set by the actions the "
        "greedy policy rarely takes: under GLIE exploration they are tried only O(log N) times, "
        "and their estimates improve slowly; the greedy action's own values converge much "
        "faster (see the learned columns of the tables above).\n";
  md << "\nThe learners' *policies*, measured exactly: at each checkpoint every run's greedy "
        "policy is evaluated in exact rationals (`convergence_greedy.csv`, figure "
        "`convergence_greedy.png`), beside the limits the theory names, V^{pi~}(s0) = "
     << d.v_pi_tilde_text
     << " for local Q (Theorem 1: its greedy policy tends to pi~) and V*(s0) = " << d.v_star_text
     << " for local Sarsa.\n\n"
     << "![exact value of the greedy policies against steps](convergence_greedy.png)\n\n"
     << "| learner | limit | exact greedy value at " << o.checkpoints.front() << " steps | at " << N
     << " steps | runs at the limit at " << N << " steps |\n|---|---|---|---|---|\n";
  for (const auto& g : d.greedy) {
    const auto& a = g.value.front();
    const auto& b = g.value.back();
    md << fmt::format("| {} | {} = {} | {:.4g} ± {} | {:.4g} ± {} | {}/{} |\n",
                      method_name(g.method), g.limit, g.limit_text, a.mean,
                      format_bound(a.half_width), b.mean, format_bound(b.half_width),
                      g.runs_at_limit.back(), o.seeds);
  }
  s.markdown = md.str();
  return s;
}

}  // namespace qdecomp::experiments

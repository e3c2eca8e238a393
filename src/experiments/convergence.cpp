#include "qdecomp/experiments/convergence.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <sstream>
#include <thread>

#include "qdecomp/analytic/dollars_euros.hpp"
#include "qdecomp/experiments/dollars_euros_table.hpp"
#include "qdecomp/experiments/format.hpp"
#include "qdecomp/experiments/gnuplot.hpp"
#include "qdecomp/experiments/report.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/scalar.hpp"
#include "qdecomp/solvers/components.hpp"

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
  s.markdown = md.str();
  return s;
}

}  // namespace qdecomp::experiments

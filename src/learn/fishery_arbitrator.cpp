#include "qdecomp/learn/fishery_arbitrator.hpp"

#include <nlopt.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace qdecomp::learn {
namespace {

constexpr double kMinusInf = -std::numeric_limits<double>::infinity();

/// Runs LD_LBFGS on [0,1]^d (or the given box) from x (maximising f), keeping the best point
/// any evaluation saw.
struct Search {
  std::function<double(const double*, double*)> objective;  // value, gradient (may be null)
  std::vector<double> best_x;
  double best = kMinusInf;
  int evaluations = 0;
};

double trampoline(unsigned n, const double* x, double* grad, void* data) {
  auto* s = static_cast<Search*>(data);
  const double v = s->objective(x, grad);
  ++s->evaluations;
  if (v > s->best) {
    s->best = v;
    s->best_x.assign(x, x + n);
  }
  return v;
}

void run_lbfgs(Search& s, std::vector<double> x, const std::vector<double>& lo,
               const std::vector<double>& hi, const ArbitrationOptions& o) {
  const auto n = static_cast<unsigned>(x.size());
  nlopt_opt opt = nlopt_create(NLOPT_LD_LBFGS, n);
  if (!opt) throw std::runtime_error("NLopt: nlopt_create failed");
  nlopt_set_lower_bounds(opt, lo.data());
  nlopt_set_upper_bounds(opt, hi.data());
  nlopt_set_max_objective(opt, trampoline, &s);
  nlopt_set_xtol_rel(opt, o.xtol);
  nlopt_set_maxeval(opt, o.max_evaluations);
  for (unsigned i = 0; i < n; ++i) x[i] = std::clamp(x[i], lo[i], hi[i]);
  double f = 0;
  // Any result code is acceptable: failures (e.g. NLOPT_ROUNDOFF_LIMITED) leave the best point
  // seen, which trampoline kept.
  (void)nlopt_optimize(opt, x.data(), &f);
  nlopt_destroy(opt);
}

}  // namespace

int ArbitrationOptions::grid_start_for(int boats) const {
  if (grid_start_levels >= 0) return grid_start_levels;
  int best = 0;
  for (int L = 3; L <= 11; ++L)
    if (static_cast<long>(boats) * L * ((boats - 1L) * (L - 1) + 1) <= 2000) best = L;
  return best;
}

double decomposed_objective(const std::vector<BoatSlice>& boats, const double* a, double* grad) {
  const std::size_t n = boats.size();
  double total = 0;
  for (std::size_t j = 0; j < n; ++j) total += a[j];
  double sum = 0, others_sum = 0;
  // d2 terms: dS/da_k gets sum_{j != k} d2_j = (sum_j d2_j) - d2_k
  std::vector<double> d1(n), d2(n);
  for (std::size_t j = 0; j < n; ++j) {
    sum += boats[j].value_and_gradient(a[j], total - a[j], d1[j], d2[j]);
    others_sum += d2[j];
  }
  if (grad)
    for (std::size_t k = 0; k < n; ++k) grad[k] = d1[k] + others_sum - d2[k];
  return sum;
}

Arbitration maximise_nlopt(const std::vector<BoatSlice>& boats, const ArbitrationOptions& options,
                           const std::vector<double>& warm_start) {
  const std::size_t n = boats.size();
  if (n == 0) throw std::invalid_argument("maximise_nlopt: no boats");
  Search s;
  s.objective = [&](const double* a, double* g) { return decomposed_objective(boats, a, g); };
  const std::vector<double> lo(n, 0.0), hi(n, 1.0);
  const int L = options.grid_start_for(static_cast<int>(n));
  if (L < 2 || options.symmetric_with_grid)
    for (double c : options.symmetric_starts)
      run_lbfgs(s, std::vector<double>(n, c), lo, hi, options);
  if (L >= 2) {
    const Arbitration g = maximise_grid(boats, L);
    s.evaluations += g.evaluations;
    run_lbfgs(s, g.efforts, lo, hi, options);
  }
  if (warm_start.size() == n) run_lbfgs(s, warm_start, lo, hi, options);
  return {s.best_x, s.best, s.evaluations};
}

Arbitration maximise_grid(const std::vector<BoatSlice>& boats, int levels) {
  const int n = static_cast<int>(boats.size());
  if (n == 0 || levels < 2) throw std::invalid_argument("maximise_grid: no boats or levels < 2");
  const int M = levels - 1;            // units per unit effort
  const int others_max = (n - 1) * M;  // largest a_-j in units
  const double unit = 1.0 / M;
  // q[j](m, b) = Q_j(m unit, b unit)
  std::vector<Eigen::MatrixXd> q(static_cast<std::size_t>(n));
  int evaluations = 0;
  // When the boats share the axes, the axis features at the grid points are computed once and
  // each boat's table is two matrix products (Slice::grid_values).
  const auto& net0 = boats[0].network();
  bool same_axes = true;
  for (const auto& b : boats) {
    const auto& ax = b.network().axes();
    for (int k = 1; k < 3; ++k)
      same_axes = same_axes && ax[k].lo == net0.axes()[k].lo && ax[k].hi == net0.axes()[k].hi &&
                  ax[k].centres == net0.axes()[k].centres;
    same_axes = same_axes && b.network().width() == net0.width();
  }
  if (same_axes) {
    const int G1 = net0.axes()[1].centres, G2 = net0.axes()[2].centres;
    Eigen::MatrixXd u1(G1, levels), u2(G2, others_max + 1);
    for (int m = 0; m <= M; ++m) net0.axis_features(1, m * unit, u1.col(m).data());
    for (int b = 0; b <= others_max; ++b) net0.axis_features(2, b * unit, u2.col(b).data());
    for (int j = 0; j < n; ++j) q[j] = boats[j].grid_values(u1, u2);
  } else {
    for (int j = 0; j < n; ++j) {
      q[j].resize(levels, others_max + 1);
      for (int m = 0; m <= M; ++m)
        for (int b = 0; b <= others_max; ++b) q[j](m, b) = boats[j].value(m * unit, b * unit);
    }
  }
  evaluations = n * levels * (others_max + 1);
  Arbitration best{std::vector<double>(n, 0.0), kMinusInf, evaluations};
  const int T_max = n * M;
  std::vector<double> dp(T_max + 1), next(T_max + 1);
  std::vector<std::vector<int>> choice(n, std::vector<int>(T_max + 1));
  for (int T = 0; T <= T_max; ++T) {
    // dp[s] = best sum of boats 0..j with partial total s (s <= T)
    std::fill(dp.begin(), dp.end(), kMinusInf);
    dp[0] = 0;
    for (int j = 0; j < n; ++j) {
      std::fill(next.begin(), next.end(), kMinusInf);
      // partial totals from which the remaining n - 1 - j boats cannot reach T are skipped
      const int s_min = std::max(0, T - (n - j) * M);
      for (int s = s_min; s <= T; ++s) {
        if (dp[s] == kMinusInf) continue;
        for (int m = 0; m <= M && s + m <= T; ++m) {
          const int b = T - m;
          if (b > others_max) continue;
          const double v = dp[s] + q[j](m, b);
          if (v > next[s + m]) {
            next[s + m] = v;
            choice[j][s + m] = m;
          }
        }
      }
      std::swap(dp, next);
    }
    if (dp[T] > best.value) {
      best.value = dp[T];
      int s = T;
      for (int j = n - 1; j >= 0; --j) {
        const int m = choice[j][s];
        best.efforts[j] = m * unit;
        s -= m;
      }
    }
  }
  return best;
}

Arbitration own_max_nlopt(const BoatSlice& boat, double others, const ArbitrationOptions& options) {
  const auto& axes = boat.network().axes();
  Search s;
  s.objective = [&](const double* x, double* g) {
    double d1 = 0, d2 = 0;
    const double v = boat.value_and_gradient(x[0], x[1], d1, d2);
    if (g) {
      g[0] = d1;
      g[1] = d2;
    }
    return v;
  };
  // start: the best centre of the (a_j, a_-j) grid inside the box, and the box's corners
  std::vector<double> start{0, 0};
  double best = kMinusInf;
  auto consider = [&](double x, double y) {
    const double v = boat.value(x, y);
    ++s.evaluations;
    if (v > best) {
      best = v;
      start = {x, y};
    }
  };
  const Eigen::MatrixXd at_centres = boat.centre_values();
  for (int i = 0; i < axes[1].centres; ++i) {
    const double x = axes[1].lo + i * (axes[1].hi - axes[1].lo) / (axes[1].centres - 1);
    if (x < 0 || x > 1) continue;
    for (int l = 0; l < axes[2].centres; ++l) {
      const double y = axes[2].lo + l * (axes[2].hi - axes[2].lo) / (axes[2].centres - 1);
      if (y >= 0 && y <= others && at_centres(i, l) > best) {
        best = at_centres(i, l);
        start = {x, y};
      }
    }
  }
  for (double x : {0.0, 1.0})
    for (double y : {0.0, others}) consider(x, y);
  s.best = best;
  s.best_x = start;
  run_lbfgs(s, start, {0.0, 0.0}, {1.0, std::max(others, 0.0)}, options);
  return {s.best_x, s.best, s.evaluations};
}

Arbitration own_max_grid(const BoatSlice& boat, int others, int levels) {
  const int M = levels - 1;
  Arbitration best{{0, 0}, kMinusInf, 0};
  for (int m = 0; m <= M; ++m)
    for (int b = 0; b <= others * M; ++b, ++best.evaluations) {
      const double v = boat.value(static_cast<double>(m) / M, static_cast<double>(b) / M);
      if (v > best.value) {
        best.value = v;
        best.efforts = {static_cast<double>(m) / M, static_cast<double>(b) / M};
      }
    }
  return best;
}

Arbitration maximise_network_nlopt(const approx::SigmoidNetwork& net, double stock, int boats,
                                   const ArbitrationOptions& options,
                                   const std::vector<double>& warm_start) {
  Eigen::VectorXd x(boats + 1), g;
  x[0] = stock;
  Search s;
  s.objective = [&](const double* a, double* grad) {
    for (int j = 0; j < boats; ++j) x[j + 1] = a[j];
    const double v = net.value_and_input_gradient(x, g);
    if (grad)
      for (int j = 0; j < boats; ++j) grad[j] = g[j + 1];
    return v;
  };
  const auto n = static_cast<std::size_t>(boats);
  const std::vector<double> lo(n, 0.0), hi(n, 1.0);
  for (double c : options.symmetric_starts)
    run_lbfgs(s, std::vector<double>(n, c), lo, hi, options);
  if (warm_start.size() == n) run_lbfgs(s, warm_start, lo, hi, options);
  return {s.best_x, s.best, s.evaluations};
}

Arbitration maximise_network_grid(const approx::SigmoidNetwork& net, double stock, int boats,
                                  int levels) {
  double count = std::pow(static_cast<double>(levels), boats);
  if (levels < 2 || count > 1e6)
    throw std::invalid_argument("maximise_network_grid: needs 2 <= levels and levels^n <= 1e6");
  Eigen::VectorXd x(boats + 1);
  x[0] = stock;
  std::vector<int> m(static_cast<std::size_t>(boats), 0);
  Arbitration best{std::vector<double>(static_cast<std::size_t>(boats), 0.0), kMinusInf, 0};
  for (;;) {
    for (int j = 0; j < boats; ++j) x[j + 1] = static_cast<double>(m[j]) / (levels - 1);
    const double v = net.value(x);
    ++best.evaluations;
    if (v > best.value) {
      best.value = v;
      for (int j = 0; j < boats; ++j) best.efforts[j] = x[j + 1];
    }
    int j = 0;
    while (j < boats && ++m[j] == levels) m[j++] = 0;
    if (j == boats) break;
  }
  return best;
}

}  // namespace qdecomp::learn

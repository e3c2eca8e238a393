#include "qdecomp/solvers/optimal.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <optional>

#include "qdecomp/mdp/graph.hpp"
#include "qdecomp/mdp/option_names.hpp"
#include "qdecomp/mdp/transform.hpp"
#include "qdecomp/solvers/bellman.hpp"

namespace qdecomp {

void OptimalOptions::validate() const {
  if (!(tolerance > 0))
    throw InputError("OptimalOptions.tolerance: must be > 0, got " + std::to_string(tolerance));
  if (max_iterations < 1) throw InputError("OptimalOptions.max_iterations: must be >= 1");
  evaluation.validate();
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Records the wall-clock time since the previous mark under a phase name.
class PhaseClock {
 public:
  explicit PhaseClock(std::vector<std::pair<std::string, double>>& out)
      : out_(out), last_(std::chrono::steady_clock::now()) {}
  void mark(std::string name) {
    const auto now = std::chrono::steady_clock::now();
    out_.emplace_back(std::move(name), std::chrono::duration<double>(now - last_).count());
    last_ = now;
  }

 private:
  std::vector<std::pair<std::string, double>>& out_;
  std::chrono::steady_clock::time_point last_;
};

template <class Scalar>
void check_weights(const DecomposedMdp<Scalar>& mdp, const std::vector<Scalar>& w) {
  if (static_cast<int>(w.size()) != mdp.num_components())
    throw InputError("solve_optimal: " + std::to_string(w.size()) + " weights for " +
                     std::to_string(mdp.num_components()) + " components");
  for (const auto& x : w)
    if (!ScalarTraits<Scalar>::is_finite(x)) throw InputError("solve_optimal: weight not finite");
}

/// gamma = 1, double: a potential y (y = 0 on terminal states) with
///   r_w(s, a, s') + y(s') - y(s) < 0
/// for every transition between non-terminal states, proven with the rounding and
/// representation error of r_w. Then every improper stationary policy earns -infinity from
/// some state: it has a closed class C of non-terminal states, reached with positive
/// probability; the N-step reward differs from that of the shaped reward r_w + y(s') - y(s)
/// by at most 2 max|y|, and the shaped reward is <= -eps on each step inside C (and bounded on
/// the one step into a terminal state). So the stochastic-shortest-path assumption holds. (A
/// potential-based shaping, e.g. the racetrack's, fails the plain "every reward negative"
/// test but has such a y.) y is the longest-path potential y(s) = max(0, max over
/// non-terminal successors (r_w + eps + y(s'))) with eps = 1e-3 max |r_w|, found by at most
/// kPotentialSweeps Gauss-Seidel sweeps in order of distance to termination; false if they
/// do not reach a fixed point (a cycle with mean reward >= -eps) or the check fails.
constexpr int kPotentialSweeps = 20;

/// The candidate potential (empty if the sweeps do not reach a fixed point).
std::vector<double> longest_path_potential(const DecomposedMdp<double>& mdp,
                                           const std::vector<double>& w) {
  const int S = mdp.num_states(), A = mdp.num_actions(), K = mdp.num_components();
  auto reward = [&](std::int64_t e, long double& abs_sum) {
    long double r = 0;
    abs_sum = 0;
    for (int j = 0; j < K; ++j) {
      const long double x = static_cast<long double>(w[j]) * mdp.reward(e, j);
      r += x;
      abs_sum += std::abs(x);
    }
    return r;
  };
  long double rmax = 0;
  for (std::int64_t e = 0; e < mdp.num_entries(); ++e) {
    long double a;
    rmax = std::max(rmax, std::abs(reward(e, a)));
  }
  if (!(rmax > 0) || !std::isfinite(static_cast<double>(rmax))) return {};
  const long double eps = 1e-3L * rmax;
  const std::vector<int> order = detail::termination_order(mdp, nullptr);
  std::vector<double> y(S, 0.0);
  bool fixed = false;
  for (int sweep = 0; sweep < kPotentialSweeps && !fixed; ++sweep) {
    fixed = true;
    for (const int s : order) {
      long double best = 0;
      for (int a = 0; a < A; ++a) {
        const auto p = mdp.pair(s, a);
        for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
          const int t = mdp.next_state(e);
          if (mdp.is_terminal(t)) continue;
          long double abs_sum;
          best = std::max(best, reward(e, abs_sum) + eps + y[t]);
        }
      }
      const double nb = static_cast<double>(best);
      if (nb > y[s]) {  // y only increases (monotone from 0)
        y[s] = nb;
        fixed = false;
      }
    }
    for (double x : y)
      if (!std::isfinite(x)) return {};
  }
  if (!fixed) return {};
  return y;
}

bool ssp_potential_exists(const DecomposedMdp<double>& mdp, const std::vector<double>& w) {
  const int S = mdp.num_states(), A = mdp.num_actions(), K = mdp.num_components();
  const double rep = mdp.representation_error();
  const std::vector<double> y = longest_path_potential(mdp, w);
  if (y.empty()) return false;
  auto reward = [&](std::int64_t e, long double& abs_sum) {
    long double r = 0;
    abs_sum = 0;
    for (int j = 0; j < K; ++j) {
      const long double x = static_cast<long double>(w[j]) * mdp.reward(e, j);
      r += x;
      abs_sum += std::abs(x);
    }
    return r;
  };
  // Rigorous check: r + y(s') - y(s) + err < 0, err covering the long-double sum of the
  // weighted rewards and the model's representation error (reward and weight rounded: < 3 rep).
  for (int s = 0; s < S; ++s) {
    if (mdp.is_terminal(s)) continue;
    for (int a = 0; a < A; ++a) {
      const auto p = mdp.pair(s, a);
      for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
        const int t = mdp.next_state(e);
        if (mdp.is_terminal(t)) continue;
        long double abs_sum;
        const long double r = reward(e, abs_sum);
        const long double d = r + y[t] - y[s];
        const long double err = (K + 4) * detail::kUnitLongDouble *
                                    (abs_sum + std::abs(static_cast<long double>(y[t])) +
                                     std::abs(static_cast<long double>(y[s]))) +
                                3.0L * rep * abs_sum;
        if (!(d + err < 0)) return false;
      }
    }
  }
  return true;
}

/// Rational: the potential is found on the double model, and the inequalities are checked
/// exactly.
bool ssp_potential_exists(const DecomposedMdp<Rational>& mdp, const std::vector<Rational>& w) {
  std::vector<double> wd;
  for (const auto& x : w) wd.push_back(x.get_d());
  const std::vector<double> y = longest_path_potential(mdp.convert<double>(), wd);
  if (y.empty()) return false;
  const int S = mdp.num_states(), A = mdp.num_actions(), K = mdp.num_components();
  for (int s = 0; s < S; ++s) {
    if (mdp.is_terminal(s)) continue;
    const Rational ys(y[s]);
    for (int a = 0; a < A; ++a) {
      const auto p = mdp.pair(s, a);
      for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
        const int t = mdp.next_state(e);
        if (mdp.is_terminal(t)) continue;
        Rational d = Rational(y[t]) - ys;
        for (int j = 0; j < K; ++j) d += w[j] * mdp.reward(e, j);
        if (!(d < 0)) return false;
      }
    }
  }
  return true;
}

/// gamma = 1: a potential on the maximal end components, in expectation. If y (0 off the end
/// components) satisfies, for every internal pair (s, a) of every maximal end component,
///   R_w(s, a) + sum_{s'} P(s'|s,a) y(s') - y(s) < 0     (expected immediate reward R_w),
/// then every improper stationary policy earns -infinity: each of its recurrent classes lies in
/// one maximal end component and uses internal pairs only, and its average reward there,
/// sum_s mu(s) [R_w(s, pi(s)) + P y - y](s) with mu the stationary distribution (the y terms
/// telescope), is negative. This is weaker than the per-transition test above (a cycle may
/// contain positive rewards if it is left or compensated in expectation, e.g. the random walk
/// of tests/data/models/chain_terminal.qdm). y is found by Gauss-Seidel sweeps of
///   y(s) = max(0, max_{a internal} R_w(s,a) + eps + P_a y),  eps = 1e-3 max |R_w| (internal),
/// which stay bounded iff every policy inside has average reward < -eps; at most
/// kMecPotentialSweeps sweeps, until the largest change is below eps/1000; then the
/// inequality is checked rigorously (double: with the error bounds of R_w, of the sum and of
/// the model's representation; rationals: exactly).
constexpr int kMecPotentialSweeps = 10000;

template <class Scalar>
bool mec_potential_exists(const DecomposedMdp<Scalar>& mdp, const std::vector<Scalar>& w) {
  const std::vector<EndComponent> ecs = maximal_end_components(mdp);
  if (ecs.empty()) return true;  // every policy proper
  const DecomposedMdp<double>* dm = nullptr;
  DecomposedMdp<double> converted;
  std::vector<double> wd;
  if constexpr (ScalarTraits<Scalar>::is_exact) {
    converted = mdp.template convert<double>();
    dm = &converted;
    for (const auto& x : w) wd.push_back(to_double_nearest(x));
  } else {
    dm = &mdp;
    wd = w;
  }
  const detail::RewardColumns rc = detail::make_reward_columns(*dm, {wd});
  long double rmax = 0;
  for (const auto& ec : ecs)
    for (std::size_t i = 0; i < ec.states.size(); ++i)
      for (int a : ec.actions[i])
        rmax = std::max(rmax,
                        std::abs(static_cast<long double>(rc.expected[dm->pair(ec.states[i], a)])));
  if (!(rmax > 0) || !std::isfinite(static_cast<double>(rmax))) return false;
  const long double eps = 1e-3L * rmax;
  std::vector<double> y(mdp.num_states(), 0.0);
  bool settled = false;
  for (int sweep = 0; sweep < kMecPotentialSweeps && !settled; ++sweep) {
    long double change = 0;
    for (const auto& ec : ecs)
      for (std::size_t i = 0; i < ec.states.size(); ++i) {
        long double best = 0;
        for (int a : ec.actions[i]) {
          const auto p = dm->pair(ec.states[i], a);
          long double acc = rc.expected[p] + eps;
          for (auto e = dm->row_begin(p); e < dm->row_end(p); ++e)
            acc += dm->probability(e) * static_cast<long double>(y[dm->next_state(e)]);
          best = std::max(best, acc);
        }
        double& ys = y[ec.states[i]];
        change = std::max(change, std::abs(best - ys));
        ys = static_cast<double>(best);
      }
    for (double x : y)
      if (!std::isfinite(x)) return false;
    settled = change <= eps * 1e-3L;
  }
  if (!settled) return false;
  for (const auto& ec : ecs)
    for (std::size_t i = 0; i < ec.states.size(); ++i) {
      const int s = ec.states[i];
      for (int a : ec.actions[i]) {
        const auto p = mdp.pair(s, a);
        if constexpr (ScalarTraits<Scalar>::is_exact) {
          Rational d = -Rational(y[s]);
          for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
            Rational r(0);
            for (int j = 0; j < mdp.num_components(); ++j) r += w[j] * mdp.reward(e, j);
            d += mdp.probability(e) * (r + Rational(y[mdp.next_state(e)]));
          }
          if (!(d < 0)) return false;
        } else {
          long double sum = 0, abs_sum = 0;
          for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
            const long double t =
                mdp.probability(e) * static_cast<long double>(y[mdp.next_state(e)]);
            sum += t;
            abs_sum += std::abs(t);
          }
          const long double n = static_cast<long double>(mdp.row_end(p) - mdp.row_begin(p));
          const long double d = rc.expected[p] + sum - y[s];
          const long double err =
              rc.error[p] +
              (n + 4) * detail::kUnitLongDouble *
                  (abs_sum + std::abs(rc.expected[p]) + std::abs(static_cast<long double>(y[s]))) +
              3.0L * mdp.representation_error() * abs_sum;
          if (!(d + err < 0)) return false;
        }
      }
    }
  return true;
}

/// gamma = 1: is "best proper policy" provably the optimum over all policies?
template <class Scalar>
bool ssp_assumption_holds(const DecomposedMdp<Scalar>& mdp, const std::vector<Scalar>& w) {
  if (states_with_improper_policy(mdp).empty()) return true;
  const int K = mdp.num_components();
  bool negative = true;
  for (std::int64_t p = 0; p < mdp.num_pairs() && negative; ++p)
    for (auto e = mdp.row_begin(p); e < mdp.row_end(p) && negative; ++e) {
      Scalar r(0);
      for (int j = 0; j < K; ++j) r += w[j] * mdp.reward(e, j);
      if (!(r < 0)) negative = false;
    }
  if (negative) return true;
  return ssp_potential_exists(mdp, w) || mec_potential_exists(mdp, w);
}

std::string tolerance_advice() {
  const OptionNames& o = option_names();
  return o.exact + " (exact rational arithmetic, small models), a larger " + o.tolerance +
         ", or more iterations; double rounding and the representation error of the model's "
         "numbers set a floor that no iteration count removes";
}

const char* kSspNote =
    "gamma = 1: values are those of the best proper policy; improper policies exist and not every "
    "transition "
    "reward is negative, so optimality over improper policies is not proven";

/// Greedy initial policy on the immediate expected reward (lowest index on ties).
std::vector<int> greedy_immediate(const DecomposedMdp<double>& mdp,
                                  const detail::RewardColumns& rc) {
  std::vector<int> pol(mdp.num_states(), -1);
  for (int s = 0; s < mdp.num_states(); ++s) {
    if (mdp.is_terminal(s)) continue;
    double best = -kInf;
    for (int a = 0; a < mdp.num_actions(); ++a) {
      const auto p = mdp.pair(s, a);
      if (mdp.row_begin(p) == mdp.row_end(p)) continue;
      if (rc.expected[p] > best) {
        best = rc.expected[p];
        pol[s] = a;
      }
    }
  }
  return pol;
}

/// gamma = 1 policy iteration on models with at least this many entries: warm start from the
/// greedy policy of at most kWarmStartSweeps Gauss-Seidel sweeps (stopping when max |dV| <=
/// kWarmStartTarget), and evaluations to kLooseTolerance until no improvement is certified.
constexpr std::int64_t kWarmStartEntries = std::int64_t{1} << 17;
constexpr long kWarmStartSweeps = 500;
constexpr double kWarmStartTarget = 1e-10;
constexpr double kLooseTolerance = 1e-6;

/// Greedy policy of V in double (lowest index on ties); no error bounds (a starting point).
std::vector<int> greedy_policy(const DecomposedMdp<double>& mdp, const detail::RewardColumns& rc,
                               const std::vector<double>& v) {
  const int S = mdp.num_states(), A = mdp.num_actions();
  const double gamma = mdp.gamma();
  std::vector<int> pol(S, -1);
  for (int s = 0; s < S; ++s) {
    if (mdp.is_terminal(s)) continue;
    double best = -kInf;
    for (int a = 0; a < A; ++a) {
      const auto p = mdp.pair(s, a);
      if (mdp.row_begin(p) == mdp.row_end(p)) continue;
      double acc = 0;
      for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e)
        acc += mdp.probability(e) * v[mdp.next_state(e)];
      const double q = rc.expected[p * rc.columns] + gamma * acc;
      if (pol[s] < 0 || q > best) {
        best = q;
        pol[s] = a;
      }
    }
  }
  return pol;
}

/// Topological value iteration (optimal.hpp, ValueIterationScheme::topological), one pass in
/// place on v: each strongly connected component in reverse topological order
/// (topological_components), swept in Gauss-Seidel order until its own estimate
/// g/(1-g) max|dV| over its states is at most `target` (a singleton without a self-loop: one
/// sweep, which is exact given its successors: once[i]). Returns the state updates done, at
/// most max_updates (then the pass stops where it is). Like every scheme, only the iterate: the
/// certificate is computed a posteriori from v.
long topological_pass(const DecomposedMdp<double>& mdp, const detail::RewardColumns& rc,
                      std::vector<double>& v, const std::vector<std::vector<int>>& components,
                      const std::vector<char>& once, double target, long max_updates) {
  const double g = detail::gamma_upper(mdp.gamma(), mdp.representation_error());
  long updates = 0;
  for (std::size_t i = 0; i < components.size(); ++i) {
    const std::vector<int>& c = components[i];
    while (updates < max_updates) {
      const double dabs = detail::gauss_seidel_sweep(mdp, rc, 0, v.data(), &c).dabs;
      updates += static_cast<long>(c.size());
      if (once[i] || dabs == 0 || (mdp.gamma() < 1 ? g / (1 - g) * dabs : dabs) <= target) break;
    }
  }
  return updates;
}

/// The automatic scheme's probe (optimal.hpp, ValueIterationScheme::automatic): Jacobi sweeps,
/// whose estimate e_k (below) is recorded at sweeps kProbeFirst and kProbeLast; if not done
/// by then, the per-sweep rate rho = (e_last / e_first)^(1 / (last - first)) is measured, and
/// when rho >= 1 - 2 (1 - gamma) (the extrapolated Jacobi iteration converges no faster than
/// gamma^2 per sweep: a slowly mixing model, e.g. a grid with states that mostly stay put) and
/// at least kProbeLast more sweeps are predicted, value iteration switches to Gauss-Seidel
/// with the self-loops solved. Only the iteration changes; the certificate is the same.
struct SchemeProbe {
  static constexpr long kProbeFirst = 16, kProbeLast = 32;
  double first = 0;           ///< e at sweep kProbeFirst
  double rate = 0;            ///< measured rho (0 if not measured)
  double predicted = 0;       ///< Jacobi sweeps still predicted at kProbeLast
  bool switch_to_gs = false;  ///< the decision
};

/// Value-iteration sweeps in place on v. Returns sweeps done; stops when the estimated bound
/// is below `target`, or after max_sweeps. The estimate is the width of the Porteus interval
/// that the certificate will compute (bellman.hpp), from the sweep's d = TV - V: with stochastic
/// rows (no mass to terminal states) half of gamma/(1-gamma) span(d); otherwise the
/// substochastic bounds, which keep a factor 1/(1-gamma) on the largest |d| of each sign (a
/// span estimate would be 0 on a single state and stop every round after one sweep).
/// Gauss-Seidel: gamma/(1-gamma) max|dV|; gamma = 1: max|dV| (only a warm start).
long value_iteration_sweeps(const DecomposedMdp<double>& mdp, const detail::RewardColumns& rc,
                            std::vector<double>& v, ValueIterationScheme scheme, double target,
                            long max_sweeps, bool stochastic, SchemeProbe* probe = nullptr) {
  const int S = mdp.num_states();
  const double gamma = mdp.gamma();
  const double g = detail::gamma_upper(gamma, mdp.representation_error());
  std::vector<double> next(S, 0.0);
  const bool gs = scheme == ValueIterationScheme::gauss_seidel;
  // With stochastic rows MacQueen's extrapolation applies: V* lies in [TV + gamma/(1-gamma)
  // min(TV - V), TV + gamma/(1-gamma) max(TV - V)], so the iteration continues from the
  // midpoint. This only moves the iterate (by a constant): the certificate is computed a
  // posteriori from the final V, whatever the iteration did. Without it the certified interval
  // of a residual of one sign shrinks only like gamma^k.
  const bool extrapolate = stochastic && gamma < 1 && !gs;
  long sweeps = 0;
  double dmin = 0, dmax = 0;
  while (sweeps < max_sweeps) {
    const detail::SweepStats st = gs ? detail::gauss_seidel_sweep(mdp, rc, 0, v.data())
                                     : detail::bellman_max_sweep(mdp, rc, 0, v.data(), next.data());
    dmin = st.dmin;
    dmax = st.dmax;
    const double dabs = st.dabs;
    if (!gs) v.swap(next);
    ++sweeps;
    double estimate;
    if (gamma >= 1) {
      estimate = dabs;
    } else if (gs && stochastic) {
      // the certificate recentres v in its Porteus interval, so a change common to every
      // state (the slow mode of a slowly mixing chain) costs nothing: estimate the span
      estimate = g / (1 - g) * (dmax - dmin) / 2;
    } else if (gs) {
      estimate = g / (1 - g) * dabs;
    } else if (extrapolate) {
      estimate = g / (1 - g) * (dmax - dmin) / 2;
    } else {
      // the interval of V* around the new iterate TV: [TV + lo, TV + hi]
      const double hi = dmax >= 0 ? g / (1 - g) * dmax : 0.0;
      const double lo = dmin <= 0 ? g / (1 - g) * dmin : 0.0;
      estimate = (hi - lo) / 2;
    }
    if (estimate <= target || dabs == 0) break;
    if (probe && !gs && gamma < 1) {
      if (sweeps == SchemeProbe::kProbeFirst) probe->first = estimate;
      if (sweeps == SchemeProbe::kProbeLast && probe->first > 0 && estimate > 0) {
        probe->rate = std::pow(estimate / probe->first,
                               1.0 / (SchemeProbe::kProbeLast - SchemeProbe::kProbeFirst));
        probe->predicted =
            probe->rate < 1 ? std::log(target / estimate) / std::log(probe->rate) : kInf;
        if (probe->rate >= 1 - 2 * (1 - gamma) && probe->predicted >= SchemeProbe::kProbeLast) {
          probe->switch_to_gs = true;
          break;
        }
      }
    }
  }
  if (extrapolate && sweeps > 0 && std::isfinite(dmin) && std::isfinite(dmax)) {
    const double shift = gamma / (1 - gamma) * (dmin + dmax) / 2;
    for (int s = 0; s < S; ++s)
      if (!mdp.is_terminal(s)) v[s] += shift;
  }
  return sweeps;
}

/// The bound of a reported Q = R + gamma P V (stored as the double qv) from the error eq of its
/// evaluation for the given V and a bound bound_v on |V - V_exact|.
double q_bound(double eq, double gamma, double bound_v, double qv) {
  return detail::round_up(eq + static_cast<long double>(gamma) * (1 + 1e-11L) * bound_v +
                          detail::kUnitDouble * std::abs(qv));
}

/// The reported Q (rounded to double) and the bound of each (q_bound) at every available pair
/// of a non-terminal state, from the long-double Q and its evaluation error eq for a V with
/// |V - V_exact| <= bound_v; returns max(bound_v, every Q bound). The outputs are sized S * A
/// (0 elsewhere); either may be null when only the bound is wanted.
double store_q(const DecomposedMdp<double>& mdp, const std::vector<long double>& q,
               const std::vector<double>& eq, double bound_v, std::vector<double>* q_out,
               std::vector<double>* eq_out) {
  const int S = mdp.num_states(), A = mdp.num_actions();
  const double gamma = mdp.gamma();
  if (q_out) q_out->assign(static_cast<std::size_t>(S) * A, 0.0);
  if (eq_out) eq_out->assign(static_cast<std::size_t>(S) * A, 0.0);
  double bound = bound_v;
  for (int s = 0; s < S; ++s) {
    if (mdp.is_terminal(s)) continue;
    for (int a = 0; a < A; ++a) {
      const auto p = mdp.pair(s, a);
      if (mdp.row_begin(p) == mdp.row_end(p)) continue;
      const double qv = static_cast<double>(q[p]);
      const double e = q_bound(eq[p], gamma, bound_v, qv);
      if (q_out) (*q_out)[p] = qv;
      if (eq_out) (*eq_out)[p] = e;
      bound = std::max(bound, e);
    }
  }
  return bound;
}

/// gamma < 1: the a-posteriori certificate of V* from an iterate v (bellman.hpp): v is moved to
/// the middle of its Porteus interval, and the bounds of V and of every Q = R + gamma P V
/// follow. Used both to decide when value iteration may stop and for the final result, so that
/// the stopping test is the reported bound itself.
struct OptimalVCertificate {
  std::vector<double> v;       ///< the iterate, shifted to the middle of its interval
  std::vector<long double> q;  ///< Q from the shifted v
  std::vector<double> eq;      ///< their evaluation error (for this v)
  double bound_v = kInf;       ///< |v - V*| <= bound_v
  double bound = kInf;         ///< max(bound_v, every Q bound)
  double residual = 0;
  int worst_state = -1;
};

OptimalVCertificate certify_optimal_v(const DecomposedMdp<double>& mdp,
                                      const detail::RewardColumns& rc, std::vector<double> v,
                                      bool stochastic) {
  const int S = mdp.num_states();
  const double gamma = mdp.gamma();
  OptimalVCertificate c;
  detail::q_from_v(mdp, rc, 0, v, c.q, c.eq);
  const detail::ResidualInterval d = detail::optimal_residual(mdp, c.q, c.eq, v);
  const detail::Shift sh = detail::porteus_shift(d, gamma, mdp.representation_error(), stochastic);
  const long double center = (sh.hi + sh.lo) / 2;
  double vmax = 0;
  for (int s = 0; s < S; ++s) {
    if (!mdp.is_terminal(s)) v[s] = static_cast<double>(v[s] + center);
    vmax = std::max(vmax, std::abs(v[s]));
  }
  c.bound_v = detail::round_up((sh.hi - sh.lo) / 2 + 2 * detail::kUnitDouble * vmax);
  c.residual = d.max_abs;
  c.worst_state = d.worst_state;
  detail::q_from_v(mdp, rc, 0, v, c.q, c.eq);
  c.bound = store_q(mdp, c.q, c.eq, c.bound_v, nullptr, nullptr);
  c.v = std::move(v);
  return c;
}

/// Per-pair Q intervals -> ties and chosen policy (lowest index).
template <class Scalar, class Within>
void choose_with_ties(const DecomposedMdp<Scalar>& mdp, OptimalValues<Scalar>& out, Within within) {
  const int S = mdp.num_states(), A = mdp.num_actions();
  out.policy.assign(S, -1);
  out.tied.assign(S, {});
  out.policy_certified_optimal = true;
  for (int s = 0; s < S; ++s) {
    if (mdp.is_terminal(s)) continue;
    int best = -1;
    for (int a = 0; a < A; ++a) {
      if (!mdp.is_available(s, a)) continue;
      if (best < 0 || out.Q(s, a) > out.Q(s, best)) best = a;
    }
    for (int a = 0; a < A; ++a)
      if (mdp.is_available(s, a) && within(s, a, best)) out.tied[s].push_back(a);
    out.policy[s] = out.tied[s].front();
    if (out.tied[s].size() > 1) out.policy_certified_optimal = false;
  }
}

/// Counts the tied states whose tied actions all have rows identical to policy[s]'s, and the
/// others (TieCertificate).
template <class Scalar>
void count_tie_rows(const DecomposedMdp<Scalar>& mdp, OptimalValues<Scalar>& out) {
  TieCertificate& tc = out.tie_certificate;
  tc.identical_row_states = tc.distinct_row_states = 0;
  for (int s = 0; s < mdp.num_states(); ++s) {
    if (mdp.is_terminal(s) || out.tied[s].size() < 2) continue;
    const auto p0 = mdp.pair(s, out.policy[s]);
    bool identical = true;
    for (const int a : out.tied[s])
      if (a != out.policy[s] && !detail::identical_rows(mdp, mdp.pair(s, a), p0)) identical = false;
    ++(identical ? tc.identical_row_states : tc.distinct_row_states);
  }
}

/// Whether some candidate set holds an action whose exact Q_j^mu may differ from that of
/// ref[s] (its row is not identical, or identical only up to the representation error): only
/// then does Q*_j need the visits bound.
bool candidates_may_differ(const DecomposedMdp<double>& mdp,
                           const std::vector<std::vector<int>>& candidates,
                           const std::vector<int>& ref) {
  const bool exact_rows = mdp.representation_error() == 0;
  for (int s = 0; s < mdp.num_states(); ++s)
    for (const int a : candidates[s])
      if (a != ref[s] &&
          (!exact_rows || !detail::identical_rows(mdp, mdp.pair(s, a), mdp.pair(s, ref[s]))))
        return true;
  return false;
}

/// The tie states of a candidate set: candidates[s] != {policy[s]}.
std::vector<char> tie_states(const DecomposedMdp<double>& mdp,
                             const std::vector<std::vector<int>>& candidates,
                             const std::vector<int>& policy) {
  std::vector<char> marked(mdp.num_states(), 0);
  for (int s = 0; s < mdp.num_states(); ++s)
    marked[s] =
        !mdp.is_terminal(s) && !(candidates[s].size() == 1 && candidates[s].front() == policy[s]);
  return marked;
}

/// Rounds of the guess Delta_0, and its first value / max(h) (optimal.hpp, "V* despite ties").
constexpr int kTieRounds = 6;
constexpr double kTieFirstVisits = 16;

/// gamma = 1, double, SSP assumption proven: the tie rule of optimal.hpp ("V* despite ties").
/// pi = `pol` is the policy evaluated last, v its value with |v - V^pi| <= bound_v, out.q and
/// eqs the Q values from v with |out.q - Q^pi| <= eqs; out.policy is chosen. Fills
/// out.tie_certificate; returns whether 0 <= V* - V^pi <= value_gap was proven (else `why`
/// says why not).
bool certify_ssp_ties(const DecomposedMdp<double>& mdp, const std::vector<double>& w,
                      const std::vector<int>& pol, const std::vector<double>& v, double bound_v,
                      const std::vector<double>& eqs, OptimalValues<double>& out, std::string& why,
                      PhaseClock& clock) {
  const int S = mdp.num_states(), A = mdp.num_actions();
  TieCertificate& tc = out.tie_certificate;
  const auto hi = [&](std::int64_t p) { return static_cast<long double>(out.q[p]) + eqs[p]; };
  const auto lo = [&](std::int64_t p) { return static_cast<long double>(out.q[p]) - eqs[p]; };
  // Covers the rounding of the long-double sums below; errs towards larger gains and larger
  // candidate sets, which is always safe.
  const auto slack = [&](std::int64_t p, std::int64_t p0, long double delta) {
    return 4 * detail::kUnitLongDouble *
           (std::abs(static_cast<long double>(out.q[p])) + eqs[p] +
            std::abs(static_cast<long double>(out.q[p0])) + eqs[p0] + delta);
  };
  // h(s) >= max_a Q^pi(s,a) - Q^pi(s,pi(s)); 0 where pi(s) is certified strictly best.
  long double hmax = 0;
  for (int s = 0; s < S; ++s) {
    if (mdp.is_terminal(s)) continue;
    const auto p0 = mdp.pair(s, pol[s]);
    for (int a = 0; a < A; ++a) {
      const auto p = mdp.pair(s, a);
      if (a == pol[s] || mdp.row_begin(p) == mdp.row_end(p)) continue;
      long double g = hi(p) - lo(p0) + slack(p, p0, 0);
      if (!(g > 0)) continue;
      if (detail::identical_rows(mdp, p, p0))
        g = std::min<long double>(g, detail::identical_row_gap(mdp, p, w, v.data(), bound_v));
      hmax = std::max(hmax, g);
    }
  }
  tc.max_gain = hmax > 0 ? detail::round_up(hmax) : 0.0;
  clock.mark("tie certificate: gains");
  const auto candidates_for = [&](double delta) {
    std::vector<std::vector<int>> c(S);
    for (int s = 0; s < S; ++s) {
      if (mdp.is_terminal(s)) continue;
      const auto p0 = mdp.pair(s, pol[s]);
      for (int a = 0; a < A; ++a) {
        const auto p = mdp.pair(s, a);
        if (mdp.row_begin(p) == mdp.row_end(p)) continue;
        if (a == pol[s] || hi(p) + delta + slack(p, p0, delta) >= lo(p0)) c[s].push_back(a);
      }
    }
    return c;
  };
  const auto visits = [&](const std::vector<std::vector<int>>& c) {
    const std::vector<char> marked = tie_states(mdp, c, out.policy);
    tc.tie_states = static_cast<int>(std::count(marked.begin(), marked.end(), 1));
    const detail::VisitsBound z = detail::expected_visits_bound(mdp, c, marked);
    clock.mark("tie certificate: visits bound (" + std::to_string(z.sweeps) + " sweeps)");
    return z;
  };
  if (tc.max_gain == 0) {
    // T* V^pi = V^pi: V^pi is the unique fixed point V*; the visits bound only serves Q*_j.
    tc.value_gap = 0;
    tc.candidates = candidates_for(0);
    if (candidates_may_differ(mdp, tc.candidates, out.policy)) {
      const detail::VisitsBound z = visits(tc.candidates);
      if (z.proven) tc.visits_bound = z.max;
    }
    return true;
  }
  double cap = kTieFirstVisits;
  for (int round = 0; round < kTieRounds; ++round) {
    const double delta0 = detail::round_up(static_cast<long double>(tc.max_gain) * cap);
    const std::vector<std::vector<int>> c0 = candidates_for(delta0);
    clock.mark("tie certificate: candidates");
    const detail::VisitsBound z = visits(c0);
    if (!z.proven) {
      why =
          "no bound on the expected visits to the tie states of the policies choosing among "
          "the actions within " +
          format_bound(delta0) + " of the best (" + std::to_string(z.sweeps) +
          " sweeps; some such policy may be improper)";
      return false;
    }
    const double gap = detail::round_up(static_cast<long double>(tc.max_gain) * z.max);
    if (gap <= delta0) {
      tc.value_gap = gap;
      tc.visits_bound = z.max;
      tc.candidates = candidates_for(gap);  // a subset of c0: z bounds its visits too
      clock.mark("tie certificate: candidates");
      return true;
    }
    cap = 4 * z.max;
  }
  why = "the bound on V* - V^pi kept exceeding its guess after " + std::to_string(kTieRounds) +
        " rounds";
  return false;
}

}  // namespace

namespace {
OptimalValues<double> solve_optimal_impl(const DecomposedMdp<double>& mdp,
                                         const std::vector<double>& w, const OptimalOptions& opt,
                                         bool ssp_known) {
  opt.validate();
  check_weights(mdp, w);
  const int S = mdp.num_states(), A = mdp.num_actions();
  const double gamma = mdp.gamma(), rep = mdp.representation_error();
  OptimalValues<double> out;
  out.num_states = S;
  out.num_actions = A;
  PhaseClock clock(out.phase_seconds);
  Certificate& cert = out.certificate;
  const std::vector<std::vector<double>> weights{w};
  const detail::RewardColumns rc = detail::make_reward_columns(mdp, weights);
  clock.mark("reward columns");
  EvaluationOptions eval = opt.evaluation;
  eval.tolerance = opt.tolerance;  // the request for every value (optimal.hpp)
  {
    // a priori range check: |V| <= max |R| / (1 - gamma) for gamma < 1 (and every expected
    // reward must be finite); gamma = 1 is checked after the solve
    long double rmax = 0;
    for (std::size_t i = 0; i < rc.expected.size(); ++i)
      rmax = std::max(rmax, std::abs(static_cast<long double>(rc.expected[i])) + rc.error[i]);
    const long double vmax = gamma < 1 ? rmax / (1.0L - detail::gamma_upper(gamma, rep)) : rmax;
    if (!(vmax <= kMaxDoubleMagnitude)) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.3Lg", vmax);
      cert = overflow_certificate(
          (gamma < 1 ? "|V| may reach max |R| / (1 - gamma) = " : "an expected reward reaches ") +
          std::string(buf));
      return out;
    }
  }

  std::vector<int> pol;
  std::vector<double> v(S, 0.0);
  std::string method, warm_note;
  // a given initial policy (OptimalOptions::initial_policy), if it is one for this model
  if (opt.method == OptimalMethod::policy_iteration &&
      opt.initial_policy.size() == static_cast<std::size_t>(S)) {
    bool valid = true;
    for (int s = 0; s < S && valid; ++s)
      valid = mdp.is_terminal(s) || (opt.initial_policy[s] >= 0 && opt.initial_policy[s] < A &&
                                     mdp.is_available(s, opt.initial_policy[s]));
    if (valid && gamma >= 1)
      valid = improper_states(mdp, Policy<double>::deterministic(mdp, opt.initial_policy)).empty();
    if (valid) {
      pol = opt.initial_policy;
      warm_note = " (started from the given policy)";
    }
  }
  if (!pol.empty()) {
    if (gamma >= 1) out.ssp_certified = ssp_known || ssp_assumption_holds(mdp, w);
  } else if (gamma >= 1) {
    out.ssp_certified = ssp_known || ssp_assumption_holds(mdp, w);
    clock.mark("ssp assumption check");
    if (opt.method == OptimalMethod::policy_iteration && mdp.num_entries() >= kWarmStartEntries) {
      // Large gamma = 1 model: start from the greedy policy of a Gauss-Seidel value iteration
      // (states in order of distance to termination), if that policy is proper (then every
      // state has a proper policy, and the graph search below is not needed). Only the
      // initial policy changes; the result is certified by the evaluations as always.
      const std::vector<int> order = detail::termination_order(mdp, nullptr);
      long done = 0;
      double dabs = kInf;
      while (done < kWarmStartSweeps && dabs > kWarmStartTarget) {
        dabs = detail::gauss_seidel_sweep(mdp, rc, 0, v.data(), &order).dabs;
        ++done;
      }
      std::vector<int> greedy = greedy_policy(mdp, rc, v);
      if (improper_states(mdp, Policy<double>::deterministic(mdp, greedy)).empty()) {
        pol = std::move(greedy);
        warm_note = " (warm start: greedy policy of " + std::to_string(done) +
                    " Gauss-Seidel value-iteration sweeps)";
      } else {
        std::fill(v.begin(), v.end(), 0.0);
      }
      clock.mark("value-iteration warm start (" + std::to_string(done) + " sweeps)");
    }
    if (pol.empty()) {
      std::vector<int> none;
      pol = proper_policy(mdp, &none);
      clock.mark("proper policy");
      if (!none.empty()) {
        cert = improper_certificate(std::move(none), "no policy terminates with probability 1");
        return out;
      }
    }
  } else {
    pol = greedy_immediate(mdp, rc);
  }

  long sweeps = 0;
  bool run_pi = true, vi_stalled = false;
  // the last certificate value iteration computed, reused as the final one if no sweep followed
  std::optional<OptimalVCertificate> vi_certificate;
  long vi_certificate_sweeps = -1;
  const bool stochastic = gamma < 1 && detail::stochastic_rows(mdp, nullptr);
  if (opt.method == OptimalMethod::value_iteration) {
    method =
        opt.scheme == ValueIterationScheme::jacobi || opt.scheme == ValueIterationScheme::automatic
            ? "value iteration (Jacobi"
        : opt.scheme == ValueIterationScheme::gauss_seidel ? "value iteration (Gauss-Seidel"
                                                           : "value iteration (topological";
    // Sweep, then certify; repeat with a tighter target while the certificate (the reported
    // bound itself) is not good enough. The target follows the ratio of certified bound to
    // estimate; the loop ends when the bound stops improving (it has reached the floor set by
    // double rounding and the model's representation error) or at max_iterations.
    double target = opt.tolerance / 4, best = kInf;
    int stalls = 0;
    std::vector<long double> q;
    std::vector<double> eq;
    // topological: the components once; sweeps counted as state updates / non-terminal states
    std::vector<std::vector<int>> components;
    std::vector<char> once;  // a singleton without a self-loop: one update is exact
    long active = 0, updates = 0;
    if (opt.scheme == ValueIterationScheme::topological) {
      components = topological_components(mdp);
      for (const auto& c : components) {
        active += static_cast<long>(c.size());
        bool self_loop = false;
        if (c.size() == 1)
          for (int a = 0; a < A && !self_loop; ++a) {
            if (!mdp.is_available(c[0], a)) continue;
            const auto p = mdp.pair(c[0], a);
            for (auto e = mdp.row_begin(p); e < mdp.row_end(p) && !self_loop; ++e)
              self_loop = mdp.next_state(e) == c[0];
          }
        once.push_back(c.size() == 1 && !self_loop);
      }
      method += ", " + std::to_string(components.size()) + " strongly connected component(s)";
      clock.mark("strongly connected components");
    }
    method += ")";
    // automatic: Jacobi, probed in its first round (SchemeProbe); the method names the scheme
    // whose sweeps produced the iterate, and says when it switched
    ValueIterationScheme scheme = opt.scheme;
    SchemeProbe probe;
    SchemeProbe* probing = nullptr;
    if (scheme == ValueIterationScheme::automatic) {
      scheme = ValueIterationScheme::jacobi;
      probing = &probe;
    }
    std::string switched;
    while (sweeps < opt.max_iterations) {
      if (probing && sweeps > 0) probing = nullptr;  // the first round only
      if (scheme == ValueIterationScheme::topological) {
        if (active == 0) break;
        const long budget = (opt.max_iterations - sweeps) * active;
        updates += topological_pass(mdp, rc, v, components, once, target, budget);
        sweeps = (updates + active - 1) / active;
      } else {
        sweeps += value_iteration_sweeps(mdp, rc, v, scheme, target, opt.max_iterations - sweeps,
                                         stochastic, probing);
        if (probing && probe.switch_to_gs) {
          scheme = ValueIterationScheme::gauss_seidel;
          char buf[160];
          std::snprintf(buf, sizeof buf,
                        " for %ld sweeps (rate %.4f per sweep, %.3g more predicted), then "
                        "Gauss-Seidel",
                        sweeps, probe.rate, probe.predicted);
          switched = buf;
          probing = nullptr;
          continue;  // certify what Gauss-Seidel reaches
        }
      }
      if (gamma >= 1) break;
      vi_certificate = certify_optimal_v(mdp, rc, v, stochastic);
      vi_certificate_sweeps = sweeps;
      const double b = vi_certificate->bound;
      if (b <= opt.tolerance) break;
      stalls = b < best / 2 ? 0 : stalls + 1;
      best = std::min(best, b);
      if (stalls >= 4) {
        vi_stalled = true;
        break;
      }
      target *= std::clamp(opt.tolerance / b / 2, 1.0 / 64, 0.5);
      if (target < 1e-300) {
        vi_stalled = true;
        break;
      }
    }
    if (gamma < 1) {
      run_pi = false;
    } else {
      // gamma = 1: value iteration only warm-starts policy iteration from its greedy policy,
      // if that policy is proper (otherwise from the proper policy found above).
      method += " + policy iteration";
      detail::q_from_v(mdp, rc, 0, v, q, eq);
      std::vector<int> greedy(S, -1);
      for (int s = 0; s < S; ++s) {
        if (mdp.is_terminal(s)) continue;
        for (int a = 0; a < A; ++a)
          if (mdp.is_available(s, a) &&
              (greedy[s] < 0 || q[mdp.pair(s, a)] > q[mdp.pair(s, greedy[s])]))
            greedy[s] = a;
      }
      if (improper_states(mdp, Policy<double>::deterministic(mdp, greedy)).empty()) pol = greedy;
    }
    if (!switched.empty()) {
      // "value iteration (Jacobi" + the switch + ")" + what followed
      const std::size_t close = method.find(')');
      method.insert(close, switched);
    }
    clock.mark("value iteration (" + std::to_string(sweeps) + " sweeps)");
  } else {
    method = "policy iteration" + warm_note;
  }

  double bound_v = kInf;
  ComponentValues<double> ev;
  if (run_pi) {
    std::vector<long double> q;
    std::vector<double> eq;
    long step = 0;
    // Large gamma = 1 models: intermediate evaluations to a looser target. A switch still needs
    // a certified strict improvement (the margin uses the looser bound, so fewer switches are
    // certified); when none is, the policy is evaluated again to the full target, and policy
    // iteration stops only when no improvement is certified at the full target.
    EvaluationOptions step_eval = eval;
    if (gamma >= 1 && mdp.num_entries() >= kWarmStartEntries)
      step_eval.tolerance = std::max(eval.tolerance, kLooseTolerance);
    // gamma < 1: V* is certified afterwards by the Porteus bounds on T* V - V, which are up to
    // (1 + gamma) / (1 - gamma) times ||V - V^pi||; so the last evaluation must be that much
    // tighter for the certificate to meet the request (an evaluation by LU is far tighter
    // anyway; an iterative one started close, e.g. from value iteration's greedy policy, would
    // stop at the request and leave V*'s bound 200 times above it at gamma = 0.99).
    // The intermediate evaluations stay at the request; once no improvement is certified, the
    // policy is evaluated again to this final tolerance (below).
    const double final_tolerance =
        gamma < 1 ? eval.tolerance * (1 - gamma) / (2 * (1 + gamma)) : eval.tolerance;
    for (;;) {
      ev = detail::evaluate_columns(mdp, Policy<double>::deterministic(mdp, pol), weights,
                                    step_eval, &v);
      if (!ev.certificate.has_values()) {
        cert = ev.certificate;
        cert.method = method + " / " + ev.certificate.method;
        if (ev.certificate.status == SolveStatus::improper_policy)
          cert.message = "policy iteration step " + std::to_string(step) +
                         " reached an improper policy: the model violates the "
                         "stochastic-shortest-path assumption "
                         "(some improper policy is not worse than every proper one). " +
                         ev.certificate.message;
        out.improvement_steps = step;
        return out;
      }
      clock.mark("PI step " + std::to_string(step) + " evaluation: " + ev.certificate.method +
                 (ev.certificate.iterations
                      ? " (" + std::to_string(ev.certificate.iterations) + " sweeps)"
                      : std::string()));
      v.assign(ev.v.begin(), ev.v.begin() + S);
      if (opt.record_steps) out.step_values.push_back(v);
      const double delta = ev.component_bound[0];
      detail::q_from_v(mdp, rc, 0, v, q, eq);
      bool changed = false;
      long switched = 0;
      for (int s = 0; s < S; ++s) {
        if (mdp.is_terminal(s)) continue;
        const auto p0 = mdp.pair(s, pol[s]);
        int best = pol[s];
        for (int a = 0; a < A; ++a) {
          const auto p = mdp.pair(s, a);
          if (mdp.row_begin(p) == mdp.row_end(p)) continue;
          // switch only on a certified strict improvement (guarantees termination)
          const long double margin = eq[p] + eq[p0] + 2.0L * gamma * delta;
          if (q[p] - q[p0] > margin && q[p] > q[mdp.pair(s, best)]) best = a;
        }
        if (best != pol[s]) {
          pol[s] = best;
          changed = true;
          ++switched;
        }
      }
      clock.mark("PI step " + std::to_string(step) + " improvement (" + std::to_string(switched) +
                 " switched)");
      ++step;
      if (!changed && step_eval.tolerance > final_tolerance && delta > final_tolerance &&
          step < opt.max_iterations) {
        step_eval.tolerance = final_tolerance;
        continue;
      }
      if (!changed || step >= opt.max_iterations) {
        if (changed) {
          cert.status = SolveStatus::max_iterations;
          cert.message = "policy iteration step limit reached";
        }
        break;
      }
    }
    out.improvement_steps = step;
    bound_v = ev.component_bound[0];
    cert.iterations = step;
  }

  // Certify V* (gamma < 1: Porteus bounds on T* V - V), then Q* = R + gamma P V*.
  std::vector<long double> q;
  std::vector<double> eq;
  if (gamma < 1) {
    OptimalVCertificate c = !run_pi && vi_certificate && vi_certificate_sweeps == sweeps
                                ? std::move(*vi_certificate)
                                : certify_optimal_v(mdp, rc, std::move(v), stochastic);
    v = std::move(c.v);
    q = std::move(c.q);
    eq = std::move(c.eq);
    bound_v = c.bound_v;
    cert.residual = c.residual;
    cert.worst_state = c.worst_state;
  } else {
    detail::q_from_v(mdp, rc, 0, v, q, eq);
    cert.residual = ev.certificate.residual;
    cert.worst_state = ev.certificate.worst_state;
  }
  if (!run_pi) cert.iterations = sweeps;
  out.v = v;
  std::vector<double> eqs;
  double bound = store_q(mdp, q, eq, bound_v, &out.q, &eqs);
  // a posteriori range check (gamma = 1 has no a priori bound): values in range, or no values
  // (an infinite *bound* is "not certified", not this)
  if (auto over = overflow_check(out.v, out.q, method)) {
    cert = *over;
    out.v.clear();
    out.q.clear();
    return out;
  }
  if (!run_pi && bound > opt.tolerance) {
    if (vi_stalled) {
      cert.message = "value iteration: the certified bound stopped improving at " +
                     format_bound(bound) + " after " + std::to_string(sweeps) +
                     " sweeps (the floor set by double rounding and the representation error of "
                     "the model's numbers)";
    } else if (sweeps >= opt.max_iterations) {
      cert.status = SolveStatus::max_iterations;
      cert.message = "value iteration: sweep limit " + std::to_string(opt.max_iterations) +
                     " reached at certified bound " + format_bound(bound);
    }
  }
  choose_with_ties(mdp, out, [&](int s, int a, int best) {
    const auto p = mdp.pair(s, a), pb = mdp.pair(s, best);
    return static_cast<long double>(out.q[p]) + eqs[p] >=
           static_cast<long double>(out.q[pb]) - eqs[pb];
  });
  count_tie_rows(mdp, out);
  clock.mark("ties");
  cert.bound = bound;
  cert.method = method;
  const auto note = [&](const std::string& text) {
    cert.message += (cert.message.empty() ? "" : "; ") + text;
  };
  const std::string tie_counts =
      std::to_string(out.tied_states().size()) +
      " tied state(s): " + std::to_string(out.tie_certificate.identical_row_states) +
      " with identical rows, " + std::to_string(out.tie_certificate.distinct_row_states) +
      " with distinct rows";
  if (gamma >= 1) {
    // V = V^pi is certified; V* is certified from it by the tie rule (optimal.hpp), which needs
    // the SSP assumption and policy iteration to have converged (pi is then the policy of v).
    std::string why;
    bool optimal = false;
    if (!out.ssp_certified) {
      note(kSspNote);
    } else if (cert.status != SolveStatus::converged) {
      why = "policy iteration did not converge";
    } else {
      optimal = certify_ssp_ties(mdp, w, pol, v, bound_v, eqs, out, why, clock);
    }
    const TieCertificate& tc = out.tie_certificate;
    if (optimal) {
      cert.bound = detail::round_up(static_cast<long double>(bound) + tc.value_gap);
      cert.accuracy = std::isfinite(cert.bound) ? Accuracy::certified_bound : Accuracy::estimated;
      if (!out.policy_certified_optimal)
        note("gamma = 1, " + tie_counts +
             "; V* certified by the tie rule: 0 <= V* - V^pi <= " + format_bound(tc.value_gap) +
             " (gain <= " + format_bound(tc.max_gain) + " at " + std::to_string(tc.tie_states) +
             " tie state(s), expected visits to them <= " + format_bound(tc.visits_bound) + ")");
    } else {
      cert.accuracy = Accuracy::estimated;
      out.tie_certificate.candidates.clear();
      if (!why.empty())
        note("gamma = 1: V^pi is certified, V* is not: " + why +
             (out.policy_certified_optimal ? std::string() : " (" + tie_counts + ")"));
    }
  } else {
    cert.accuracy = std::isfinite(bound) ? Accuracy::certified_bound : Accuracy::estimated;
    // Q* is certified directly: tied[s] holds every optimal action. The visits bound (only
    // needed where candidates differ) counts the discounted visits to the tie states.
    out.tie_certificate.candidates = out.tied;
    out.tie_certificate.visits_bound =
        detail::round_up(1.0L / (1.0L - static_cast<long double>(detail::gamma_upper(gamma, rep))));
    if (candidates_may_differ(mdp, out.tied, out.policy))
      out.tie_certificate.visits_bound =
          detail::discounted_visits_bound(mdp, out.tied, tie_states(mdp, out.tied, out.policy));
  }
  if (!ev.certificate.message.empty() && run_pi)
    cert.message += (cert.message.empty() ? "" : "; ") +
                    ("evaluation: " + ev.certificate.method + "; " + ev.certificate.message);
  if (gamma >= 1 && !out.ssp_certified && cert.status == SolveStatus::converged)
    cert.status = SolveStatus::not_proven;
  require_tolerance(
      cert, opt.tolerance,
      run_pi ? detail::evaluation_advice(ev) + "; or more iterations" : tolerance_advice());
  clock.mark("final certificate");
  return out;
}

OptimalValues<Rational> solve_optimal_impl(const DecomposedMdp<Rational>& mdp,
                                           const std::vector<Rational>& w,
                                           const OptimalOptions& opt, bool ssp_known) {
  opt.validate();
  check_weights(mdp, w);
  const int S = mdp.num_states(), A = mdp.num_actions();
  OptimalValues<Rational> out;
  out.num_states = S;
  out.num_actions = A;
  Certificate& cert = out.certificate;
  const std::vector<std::vector<Rational>> weights{w};
  std::vector<int> pol;
  if (mdp.gamma() == 1) {
    out.ssp_certified = ssp_known || ssp_assumption_holds(mdp, w);
    std::vector<int> none;
    pol = proper_policy(mdp, &none);
    if (!none.empty()) {
      cert = improper_certificate(std::move(none), "no policy terminates with probability 1");
      return out;
    }
  } else {
    pol.assign(S, -1);
    for (int s = 0; s < S; ++s)
      if (!mdp.is_terminal(s)) pol[s] = mdp.available_actions(s).front();
  }
  ComponentValues<Rational> ev;
  long step = 0;
  for (;;) {
    ev = detail::evaluate_columns(mdp, Policy<Rational>::deterministic(mdp, pol), weights,
                                  opt.evaluation);
    if (!ev.certificate.has_values()) {
      cert = ev.certificate;
      cert.method = "exact policy iteration / " + ev.certificate.method;
      if (ev.certificate.status == SolveStatus::improper_policy)
        cert.message = "policy iteration step " + std::to_string(step) +
                       " reached an improper policy: the model violates the "
                       "stochastic-shortest-path assumption. " +
                       ev.certificate.message;
      out.improvement_steps = step;
      return out;
    }
    if (opt.record_steps) out.step_values.emplace_back(ev.v.begin(), ev.v.begin() + S);
    bool changed = false;
    for (int s = 0; s < S; ++s) {
      if (mdp.is_terminal(s)) continue;
      int best = pol[s];
      for (int a = 0; a < A; ++a)
        if (mdp.is_available(s, a) && ev.Q(0, s, a) > ev.Q(0, s, best)) best = a;
      if (best != pol[s]) {
        pol[s] = best;
        changed = true;
      }
    }
    ++step;
    if (!changed) break;
    if (step >= opt.max_iterations) {
      cert.status = SolveStatus::max_iterations;
      break;
    }
  }
  out.improvement_steps = step;
  out.v.assign(ev.v.begin(), ev.v.begin() + S);
  out.q.assign(ev.q.begin(), ev.q.begin() + static_cast<std::ptrdiff_t>(S) * A);
  choose_with_ties(mdp, out, [&](int s, int a, int best) { return out.Q(s, a) == out.Q(s, best); });
  count_tie_rows(mdp, out);
  out.tie_certificate.candidates = out.tied;
  cert.method = "exact policy iteration (" + ev.certificate.method + ")";
  cert.iterations = step;
  cert.bound = 0;
  cert.residual = 0;
  cert.accuracy = cert.status == SolveStatus::converged ? Accuracy::exact : Accuracy::none;
  if (mdp.gamma() == 1 && !out.ssp_certified) {
    // exact, but only for "the best proper policy": not the answer to "the optimum"
    cert.message = kSspNote;
    if (cert.status == SolveStatus::converged) {
      cert.status = SolveStatus::not_proven;
      cert.accuracy = Accuracy::estimated;
    }
  }
  return out;
}

/// Q(p) = sum_{s'} P(s'|p) (r_w(p, s') + V(s')) exactly (gamma = 1; rationals).
template <class Scalar>
Scalar exact_q(const DecomposedMdp<Scalar>& mdp, const std::vector<Scalar>& w,
               const std::vector<Scalar>& v, std::int64_t p) {
  Scalar q(0);
  for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
    Scalar r(0);
    for (int j = 0; j < mdp.num_components(); ++j) r += w[j] * mdp.reward(e, j);
    q += mdp.probability(e) * (r + v[mdp.next_state(e)]);
  }
  return q;
}

template <class Scalar>
bool all_rewards_nonpositive(const DecomposedMdp<Scalar>& mdp, const std::vector<Scalar>& w) {
  const int K = mdp.num_components();
  for (std::int64_t e = 0; e < mdp.num_entries(); ++e) {
    Scalar r(0);
    for (int j = 0; j < K; ++j) r += w[j] * mdp.reward(e, j);
    if (r > 0) return false;
  }
  return true;
}

const char* kNegativeNote =
    "gamma = 1 with rewards <= 0: V* = 0 exactly on the states that can earn 0 forever (a "
    "zero-reward "
    "closed set, possibly by an improper policy); the rest solved as a stochastic shortest path";

/// gamma = 1 and r_w <= 0 everywhere, with improper policies (a "negative" model, e.g. a cost
/// component that can be avoided by standing still). V* is the optimum over *all* policies:
/// 0 on the greatest zero-reward closed set Z (src/mdp/graph.hpp), and on the rest the value
/// of the stochastic-shortest-path problem with Z made terminal. There every improper policy
/// earns -infinity: a closed class of it outside Z must contain a negative-reward transition,
/// or it would belong to Z by maximality. So the SSP assumption holds on the reduced model and
/// policy iteration there is optimal over all policies. Returns false if not applicable.
template <class Scalar>
bool solve_negative_model(const DecomposedMdp<Scalar>& mdp, const std::vector<Scalar>& w,
                          const OptimalOptions& opt, OptimalValues<Scalar>& out) {
  std::vector<std::pair<std::string, double>> phases;
  PhaseClock clock(phases);
  if (!(mdp.gamma() == 1) || !all_rewards_nonpositive(mdp, w)) return false;
  const bool any_improper = !states_with_improper_policy(mdp).empty();
  clock.mark("negative model: improper-policy states");
  if (!any_improper) return false;  // plain SSP: nothing to fix
  const std::vector<int> zero_set = zero_reward_closed_states(mdp, w);
  clock.mark("negative model: zero-reward closed set (" + std::to_string(zero_set.size()) +
             " states)");
  if (zero_set.empty()) {
    // No zero-reward closed set: every closed class of an improper policy contains a negative
    // reward (or it would be one), so every improper policy earns -infinity: the SSP
    // assumption holds on the model itself.
    out = solve_optimal_impl(mdp, w, opt, true);
    return true;
  }
  const DecomposedMdp<Scalar> reduced = with_terminal_states(mdp, zero_set);
  clock.mark("negative model: reduced model");
  OptimalValues<Scalar> r = solve_optimal_impl(reduced, w, opt, true);
  const int S = mdp.num_states(), A = mdp.num_actions();
  out = std::move(r);
  out.phase_seconds.insert(out.phase_seconds.begin(), phases.begin(), phases.end());
  PhaseClock lift(out.phase_seconds);
  out.certificate.method += " on the model with V* = 0 fixed on " +
                            std::to_string(zero_set.size()) + " zero-reward closed state(s)";
  out.certificate.message = std::string(kNegativeNote) +
                            (out.certificate.message.empty() ? "" : "; " + out.certificate.message);
  if (!out.certificate.has_values()) return true;
  // Lift: V is already 0 on Z (terminal in the reduced model); recompute Q at Z's pairs.
  std::vector<char> in_zero(S, 0);
  for (int s : zero_set) in_zero[s] = 1;
  double bound = out.certificate.bound;
  if constexpr (ScalarTraits<Scalar>::is_exact) {
    for (int s : zero_set)
      for (int a = 0; a < A; ++a) out.q[mdp.pair(s, a)] = exact_q(mdp, w, out.v, mdp.pair(s, a));
  } else {
    const detail::RewardColumns rc = detail::make_reward_columns(mdp, {w});
    std::vector<long double> q;
    std::vector<double> eq;
    detail::q_from_v(mdp, rc, 0, out.v, q, eq);
    for (int s : zero_set)
      for (int a = 0; a < A; ++a) {
        const auto p = mdp.pair(s, a);
        if (mdp.row_begin(p) == mdp.row_end(p)) continue;
        out.q[p] = static_cast<double>(q[p]);
        bound = std::max(bound, detail::round_up(eq[p] + (1 + 1e-11L) * out.certificate.bound +
                                                 detail::kUnitDouble * std::abs(out.q[p])));
      }
  }
  out.certificate.bound = bound;
  // Ties at Z's states: the actions whose Q reaches V* = 0 (within the bound in double).
  for (int s : zero_set) {
    out.tied[s].clear();
    for (int a = 0; a < A; ++a) {
      if (!mdp.is_available(s, a)) continue;
      bool tie;
      if constexpr (ScalarTraits<Scalar>::is_exact)
        tie = out.q[mdp.pair(s, a)] == 0;
      else
        tie = out.q[mdp.pair(s, a)] + 2 * bound >= 0;
      if (tie) out.tied[s].push_back(a);
    }
    out.policy[s] = out.tied[s].front();
  }
  out.policy_certified_optimal = true;
  for (int s = 0; s < S; ++s)
    if (!mdp.is_terminal(s) && out.tied[s].size() > 1) out.policy_certified_optimal = false;
  out.ssp_certified = true;
  count_tie_rows(mdp, out);
  // Candidates at Z's states: the actions reaching 0. An optimal policy stays in Z once there
  // (Q*(s, a) = 0 needs reward 0 and V* = 0 on every outcome), so the reduced model's visits
  // bound counts its visits outside Z. If Z has ties, optimal policies may differ inside Z
  // (even be improper): the candidates are then not used for Q*_j (left unproven).
  auto& cand = out.tie_certificate.candidates;
  if (!cand.empty()) {
    bool z_ties = false;
    for (int s : zero_set) {
      cand[s] = out.tied[s];
      if (cand[s].size() > 1) z_ties = true;
    }
    if (z_ties && !ScalarTraits<Scalar>::is_exact) {
      cand.clear();
      out.tie_certificate.visits_bound = std::numeric_limits<double>::infinity();
    }
  }
  lift.mark("negative model: lift");
  return true;
}

const char* kEndComponentTieRule =
    "lowest-index on the model with its zero-reward end components collapsed (exits before "
    "stopping); inside a component, walk to the chosen exit's state by the lowest-index action "
    "that gets closer (docs/solvers.md)";

/// gamma = 1: the solution of the quotient by the zero-reward end components, lifted to the
/// model (transform.hpp, collapse_end_components): V is constant on each component, Q is
/// recomputed on the model from V (its bound: the quotient's bound on V plus the evaluation
/// error), the policy walks inside each component to the chosen exit, ties are recomputed on
/// the model. The tie certificate's candidates are left empty: Q*_j is certified on the
/// quotient by optimal_components itself.
template <class Scalar>
OptimalValues<Scalar> lift_from_quotient(const DecomposedMdp<Scalar>& mdp,
                                         const std::vector<Scalar>& w,
                                         const EndComponentQuotient<Scalar>& q,
                                         OptimalValues<Scalar>&& rq) {
  const int S = mdp.num_states(), A = mdp.num_actions();
  OptimalValues<Scalar> out;
  out.num_states = S;
  out.num_actions = A;
  out.certificate = std::move(rq.certificate);
  out.phase_seconds = std::move(rq.phase_seconds);
  out.improvement_steps = rq.improvement_steps;
  out.ssp_certified = rq.ssp_certified;
  out.tie_rule = kEndComponentTieRule;
  out.collapsed_end_components = static_cast<int>(q.components.size());
  Certificate& cert = out.certificate;
  cert.method += " on the model with " + std::to_string(q.components.size()) +
                 " zero-reward end component(s) collapsed";
  const std::string note =
      "gamma = 1: " + std::to_string(q.components.size()) +
      " zero-reward end component(s) (an improper policy can earn 0 forever there) collapsed "
      "into single states with a 'stop' action, so that the optimum over all policies is "
      "solved as a stochastic shortest path";
  cert.message = note + (cert.message.empty() ? "" : "; " + cert.message);
  if (!cert.has_values()) {
    std::vector<int> bad;
    for (int s : cert.improper_states)
      if (s < S) bad.push_back(s);
    cert.improper_states = std::move(bad);
    return out;
  }
  out.v.assign(S, Scalar(0));
  for (int s = 0; s < S; ++s) {
    const int c = q.component_of[s];
    out.v[s] = c < 0 ? rq.v[s] : rq.v[q.representative(c)];
  }
  out.q.assign(static_cast<std::size_t>(S) * A, Scalar(0));
  std::vector<double> eqs(static_cast<std::size_t>(S) * A, 0.0);
  if constexpr (ScalarTraits<Scalar>::is_exact) {
    for (int s = 0; s < S; ++s) {
      if (mdp.is_terminal(s)) continue;
      for (int a = 0; a < A; ++a) out.q[mdp.pair(s, a)] = exact_q(mdp, w, out.v, mdp.pair(s, a));
    }
    choose_with_ties(mdp, out,
                     [&](int s, int a, int best) { return out.Q(s, a) == out.Q(s, best); });
  } else {
    const detail::RewardColumns rc = detail::make_reward_columns(mdp, {w});
    std::vector<long double> qq;
    std::vector<double> eq;
    detail::q_from_v(mdp, rc, 0, out.v, qq, eq);
    const double bound = store_q(mdp, qq, eq, cert.bound, &out.q, &eqs);
    cert.bound = bound;
    choose_with_ties(mdp, out, [&](int s, int a, int best) {
      const auto p = mdp.pair(s, a), pb = mdp.pair(s, best);
      return static_cast<long double>(out.q[p]) + eqs[p] >=
             static_cast<long double>(out.q[pb]) - eqs[pb];
    });
    if (cert.accuracy == Accuracy::certified_bound && !std::isfinite(bound))
      cert.accuracy = Accuracy::estimated;
  }
  // the lifted policy: the quotient's outside the components, the walk to the exit inside
  for (int s = 0; s < S; ++s)
    if (!mdp.is_terminal(s) && q.component_of[s] < 0) out.policy[s] = rq.policy[s];
  for (std::size_t c = 0; c < q.components.size(); ++c) {
    const EndComponent& ec = q.components[c];
    const int rep = q.representative(static_cast<int>(c));
    const int k = rq.policy[rep];
    const bool exits = k >= 0 && k < static_cast<int>(q.exits[c].size());
    const int target = exits ? q.exits[c][k].first : rep;
    const std::vector<int> walk = lift_walk(mdp, ec, target);
    for (std::size_t i = 0; i < ec.states.size(); ++i) out.policy[ec.states[i]] = walk[i];
    out.policy[target] = exits ? q.exits[c][k].second : ec.actions[0].front();
  }
  out.policy_certified_optimal = true;
  for (int s = 0; s < S; ++s)
    if (!mdp.is_terminal(s) && out.tied[s].size() > 1) out.policy_certified_optimal = false;
  count_tie_rows(mdp, out);
  out.tie_certificate = TieCertificate{};
  out.tie_certificate.value_gap = rq.tie_certificate.value_gap;
  out.tie_certificate.max_gain = rq.tie_certificate.max_gain;
  return out;
}

/// gamma = 1 with zero-reward end components: solve the quotient, lift (see above). Returns
/// false if there is none.
template <class Scalar>
bool solve_with_end_components(const DecomposedMdp<Scalar>& mdp, const std::vector<Scalar>& w,
                               const OptimalOptions& opt, OptimalValues<Scalar>& out) {
  if (!(mdp.gamma() == 1)) return false;
  std::vector<EndComponent> ecs = zero_reward_end_components(mdp, w);
  if (ecs.empty()) return false;
  const EndComponentQuotient<Scalar> q = collapse_end_components(mdp, std::move(ecs));
  out = lift_from_quotient(mdp, w, q, solve_optimal(q.model, w, opt));
  return true;
}

/// gamma = 1: +infinity at the states that reach a non-negative cycle with a positive reward
/// (graph.hpp, positive_cycle_states). Returns false if there is none.
template <class Scalar>
bool unbounded_states(const DecomposedMdp<Scalar>& mdp, const std::vector<Scalar>& w,
                      OptimalValues<Scalar>& out) {
  if (!(mdp.gamma() == 1)) return false;
  std::vector<int> up = positive_cycle_states(mdp, w);
  if (up.empty()) return false;
  out = OptimalValues<Scalar>{};
  out.num_states = mdp.num_states();
  out.num_actions = mdp.num_actions();
  Certificate& c = out.certificate;
  c.status = SolveStatus::unbounded;
  c.accuracy = Accuracy::none;
  c.method = "graph analysis (end components of non-negative rewards)";
  c.message = "gamma = 1: the optimal value is +infinity at " + std::to_string(up.size()) +
              " state(s), e.g. s=" + std::to_string(up.front()) +
              ": from there a policy reaches a cycle of non-negative rewards with a positive one "
              "and repeats it forever";
  c.improper_states = std::move(up);
  return true;
}

}  // namespace

OptimalValues<double> solve_optimal(const DecomposedMdp<double>& mdp, const std::vector<double>& w,
                                    const OptimalOptions& opt) {
  opt.validate();
  check_weights(mdp, w);
  OptimalValues<double> out;
  if (unbounded_states(mdp, w, out)) return out;
  if (solve_negative_model(mdp, w, opt, out)) return out;
  if (solve_with_end_components(mdp, w, opt, out)) return out;
  return solve_optimal_impl(mdp, w, opt, false);
}

OptimalValues<Rational> solve_optimal(const DecomposedMdp<Rational>& mdp,
                                      const std::vector<Rational>& w, const OptimalOptions& opt) {
  opt.validate();
  check_weights(mdp, w);
  OptimalValues<Rational> out;
  if (unbounded_states(mdp, w, out)) return out;
  if (solve_negative_model(mdp, w, opt, out)) return out;
  if (solve_with_end_components(mdp, w, opt, out)) return out;
  return solve_optimal_impl(mdp, w, opt, false);
}

}  // namespace qdecomp

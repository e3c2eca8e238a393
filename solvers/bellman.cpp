#include "qdecomp/solvers/bellman.hpp"

#include "qdecomp/solvers/parallel.hpp"

#include <algorithm>
#include <cmath>

namespace qdecomp::detail {

/// Pairs below which a loop stays on one thread (starting threads costs tens of microseconds).
constexpr std::int64_t kMinParallelBlock = 1 << 14;

std::vector<std::vector<double>> total_weights(int components) {
  return {std::vector<double>(components, 1.0)};
}

std::vector<std::vector<double>> component_weights(int components) {
  std::vector<std::vector<double>> w(components, std::vector<double>(components, 0.0));
  for (int j = 0; j < components; ++j) w[j][j] = 1.0;
  return w;
}

std::vector<double> single_component_weights(int components, int j) {
  std::vector<double> w(components, 0.0);
  w[j] = 1.0;
  return w;
}

RewardColumns make_reward_columns(const DecomposedMdp<double>& mdp,
                                  const std::vector<std::vector<double>>& weights) {
  RewardColumns rc;
  rc.columns = static_cast<int>(weights.size());
  const int K = mdp.num_components(), C = rc.columns;
  const double rep = mdp.representation_error();
  rc.expected.assign(mdp.num_pairs() * C, 0.0);
  rc.error.assign(mdp.num_pairs() * C, 0.0);
  for (std::int64_t p = 0; p < mdp.num_pairs(); ++p) {
    const auto b = mdp.row_begin(p), e = mdp.row_end(p);
    if (b == e) continue;
    const long double n = static_cast<long double>(e - b);
    for (int c = 0; c < C; ++c) {
      long double sum = 0, abs_sum = 0;
      for (auto i = b; i < e; ++i) {
        long double r = 0, r_abs = 0;
        for (int j = 0; j < K; ++j) {
          if (weights[c][j] == 0) continue;
          r += static_cast<long double>(weights[c][j]) * mdp.reward(i, j);
          r_abs += std::abs(static_cast<long double>(weights[c][j]) * mdp.reward(i, j));
        }
        sum += mdp.probability(i) * r;
        abs_sum += mdp.probability(i) * r_abs;
      }
      const double stored = static_cast<double>(sum);
      // rounding of the long-double sums, of the final conversion, and of the model's numbers
      // (probability and reward each rounded by rep: product error < 3 rep).
      const long double err = kUnitDouble * std::abs(static_cast<long double>(stored)) +
                              (n + K + 3) * kUnitLongDouble * abs_sum + 3.0L * rep * abs_sum;
      rc.expected[p * C + c] = stored;
      rc.error[p * C + c] = round_up(err);
    }
  }
  return rc;
}

namespace {
/// Q of one pair and its error bound (see q_from_v); the row must be non-empty.
inline void q_of_pair(const DecomposedMdp<double>& mdp, const RewardColumns& rc, int column,
                      const double* v, std::int64_t p, long double& q, double& eq) {
  const double gamma = mdp.gamma(), rep = mdp.representation_error();
  const std::int64_t b = mdp.row_begin(p), e = mdp.row_end(p);
  const int* next = mdp.next_states().data();
  const double* prob = mdp.probabilities().data();
  long double acc = 0, acc_abs = 0;
  for (auto i = b; i < e; ++i) {
    const long double pv = static_cast<long double>(prob[i]) * v[next[i]];
    acc += pv;
    acc_abs += std::abs(pv);
  }
  const long double R = rc.expected[p * rc.columns + column];
  q = R + gamma * acc;
  const long double n = static_cast<long double>(e - b);
  const long double err = rc.error[p * rc.columns + column] +
                          (n + 3) * kUnitLongDouble * (std::abs(R) + gamma * acc_abs) +
                          3.0L * rep * gamma * acc_abs;
  eq = round_up(err);
}
}  // namespace

void q_from_v(const DecomposedMdp<double>& mdp, const RewardColumns& rc, int column,
              const std::vector<double>& v, std::vector<long double>& q, std::vector<double>& eq) {
  q.assign(mdp.num_pairs(), -std::numeric_limits<long double>::infinity());
  eq.assign(mdp.num_pairs(), 0.0);
  // each pair on its own: any split into blocks gives the same entries (parallel.hpp)
  parallel_blocks(mdp.num_pairs(), kMinParallelBlock, [&](std::int64_t b, std::int64_t e, int) {
    for (std::int64_t p = b; p < e; ++p) {
      if (mdp.row_begin(p) == mdp.row_end(p)) continue;
      q_of_pair(mdp, rc, column, v.data(), p, q[p], eq[p]);
    }
  });
}

void q_from_v_policy(const DecomposedMdp<double>& mdp, const RewardColumns& rc, int column,
                     const std::vector<double>& v, const Policy<double>& policy,
                     std::vector<long double>& q, std::vector<double>& eq) {
  q.resize(mdp.num_pairs());
  eq.resize(mdp.num_pairs());
  // each state's pairs on their own: any split into blocks gives the same entries
  parallel_blocks(mdp.num_states(), kMinParallelBlock, [&](std::int64_t b, std::int64_t e, int) {
    for (int s = static_cast<int>(b); s < e; ++s)
      for (auto k = policy.offset[s]; k < policy.offset[s + 1]; ++k) {
        const auto p = mdp.pair(s, policy.action[k]);
        if (mdp.row_begin(p) == mdp.row_end(p)) {
          q[p] = -std::numeric_limits<long double>::infinity();
          eq[p] = 0;
        } else {
          q_of_pair(mdp, rc, column, v.data(), p, q[p], eq[p]);
        }
      }
  });
}

namespace {
constexpr std::int64_t kPrefetchAhead = 256;  // entries (1 KiB of next states, 2 KiB of P)

/// The raw CSR arrays one sweep reads.
struct SweepArrays {
  int A, C;
  double gamma;
  const std::int64_t* off;
  const int* next;
  const double* prob;
  const double* R;
  SweepArrays(const DecomposedMdp<double>& mdp, const RewardColumns& rc, int column)
      : A(mdp.num_actions()),
        C(rc.columns),
        gamma(mdp.gamma()),
        off(mdp.row_offsets().data()),
        next(mdp.next_states().data()),
        prob(mdp.probabilities().data()),
        R(rc.expected.data() + column) {}

  /// max_a R(s,a) + gamma sum P(s'|s,a) v(s') for a non-terminal s.
  double best(int s, const double* v) const {
    const std::int64_t p0 = static_cast<std::int64_t>(s) * A;
    std::int64_t b = off[p0];
    // The entry arrays are streamed once per sweep; asking for them a few states ahead keeps
    // more memory requests in flight than the hardware prefetcher alone (about 8% faster).
    __builtin_prefetch(next + b + kPrefetchAhead);
    __builtin_prefetch(prob + b + kPrefetchAhead);
    __builtin_prefetch(prob + b + kPrefetchAhead + 8);
    double best = -std::numeric_limits<double>::infinity();
    for (int a = 0; a < A; ++a) {
      const std::int64_t e = off[p0 + a + 1];
      if (b == e) continue;
      double acc = 0;
      if (e - b == 6) {
        // the common row length, unrolled; the same additions in the same order
        const int* nx = next + b;
        const double* pr = prob + b;
        acc += pr[0] * v[nx[0]];
        acc += pr[1] * v[nx[1]];
        acc += pr[2] * v[nx[2]];
        acc += pr[3] * v[nx[3]];
        acc += pr[4] * v[nx[4]];
        acc += pr[5] * v[nx[5]];
      } else {
        for (std::int64_t i = b; i < e; ++i) acc += prob[i] * v[next[i]];
      }
      best = std::max(best, R[(p0 + a) * C] + gamma * acc);
      b = e;
    }
    return best;
  }
};

/// Gauss-Seidel with the self-loop solved (gamma < 1): for a fixed v off s, the state's
/// equation x = max_a (c_a + gamma p_a x), c_a = R(s,a) + gamma sum_{s' != s} P(s'|s,a) v(s'),
/// p_a = P(s|s,a), has the unique solution x = max_a c_a / (1 - gamma p_a) (the right side
/// is a contraction in x; at its fixed point the maximising a gives equality, every other b
/// c_b + gamma p_b x <= x). So the update is exact in s given the rest, and the fixed point
/// of the sweep is V* as for the plain update.
double best_self_loop_solved(const SweepArrays& arr, int s, const double* v) {
  const std::int64_t p0 = static_cast<std::int64_t>(s) * arr.A;
  std::int64_t b = arr.off[p0];
  double best = -std::numeric_limits<double>::infinity();
  for (int a = 0; a < arr.A; ++a) {
    const std::int64_t e = arr.off[p0 + a + 1];
    if (b == e) continue;
    double acc = 0, self = 0;
    for (std::int64_t i = b; i < e; ++i) {
      if (arr.next[i] == s)
        self += arr.prob[i];
      else
        acc += arr.prob[i] * v[arr.next[i]];
    }
    best = std::max(best, (arr.R[(p0 + a) * arr.C] + arr.gamma * acc) / (1 - arr.gamma * self));
    b = e;
  }
  return best;
}

struct SweepAccumulator {
  double dmin = std::numeric_limits<double>::infinity(), dmax = -dmin, dabs = 0;
  void add(double d) {
    dmin = std::min(dmin, d);
    dmax = std::max(dmax, d);
    dabs = std::max(dabs, std::abs(d));
  }
  SweepStats stats() const { return {dmin, dmax, dabs}; }
};
}  // namespace

SweepStats bellman_max_sweep(const DecomposedMdp<double>& mdp, const RewardColumns& rc, int column,
                             const double* in, double* out) {
  const SweepArrays arrays(mdp, rc, column);
  auto block = [&](int from, int to, SweepAccumulator& acc) {
    for (int s = from; s < to; ++s) {
      if (mdp.is_terminal(s)) {
        out[s] = 0;
        continue;
      }
      const double best = arrays.best(s, in);
      acc.add(best - in[s]);
      out[s] = best;
    }
  };
  // Jacobi: each state from `in` alone, so blocks of states on threads give the same values;
  // the statistics are min and max, exact in any order (parallel.hpp)
  // (each block accumulates in a local and stores it once: accumulators side by side in one
  // cache line, written per state, cost a third of the two-thread speed-up)
  std::vector<SweepAccumulator> accs(static_cast<std::size_t>(solver_threads()));
  const int used =
      parallel_blocks(mdp.num_states(), kMinParallelBlock / std::max(1, mdp.num_actions()),
                      [&](std::int64_t b, std::int64_t e, int k) {
                        SweepAccumulator local;
                        block(static_cast<int>(b), static_cast<int>(e), local);
                        accs[static_cast<std::size_t>(k)] = local;
                      });
  SweepAccumulator acc;
  for (int k = 0; k < used; ++k) {
    acc.dmin = std::min(acc.dmin, accs[k].dmin);
    acc.dmax = std::max(acc.dmax, accs[k].dmax);
    acc.dabs = std::max(acc.dabs, accs[k].dabs);
  }
  return acc.stats();
}

SweepStats gauss_seidel_sweep(const DecomposedMdp<double>& mdp, const RewardColumns& rc, int column,
                              double* v, const std::vector<int>* order) {
  const SweepArrays arrays(mdp, rc, column);
  const bool solve_self = mdp.gamma() < 1;
  SweepAccumulator acc;
  const auto update = [&](int s) {
    const double best = solve_self ? best_self_loop_solved(arrays, s, v) : arrays.best(s, v);
    acc.add(best - v[s]);
    v[s] = best;
  };
  if (order) {
    for (const int s : *order) update(s);
  } else {
    for (int s = 0; s < mdp.num_states(); ++s)
      if (mdp.is_terminal(s))
        v[s] = 0;
      else
        update(s);
  }
  return acc.stats();
}

std::vector<int> termination_order(const DecomposedMdp<double>& mdp, const Policy<double>* policy) {
  const int S = mdp.num_states(), A = mdp.num_actions();
  // Reverse graph (predecessors) of the chosen pairs, as CSR.
  std::vector<std::int64_t> start(static_cast<std::size_t>(S) + 1, 0);
  auto for_each_pair = [&](auto&& f) {
    for (int s = 0; s < S; ++s) {
      if (mdp.is_terminal(s)) continue;
      if (policy) {
        for (auto k = policy->offset[s]; k < policy->offset[s + 1]; ++k)
          f(s, mdp.pair(s, policy->action[k]));
      } else {
        for (int a = 0; a < A; ++a) f(s, mdp.pair(s, a));
      }
    }
  };
  for_each_pair([&](int, std::int64_t p) {
    for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) ++start[mdp.next_state(e) + 1];
  });
  for (int s = 0; s < S; ++s) start[s + 1] += start[s];
  std::vector<int> pred(static_cast<std::size_t>(start[S]));
  {
    std::vector<std::int64_t> fill(start.begin(), start.end() - 1);
    for_each_pair([&](int s, std::int64_t p) {
      for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e)
        pred[static_cast<std::size_t>(fill[mdp.next_state(e)]++)] = s;
    });
  }
  // Breadth-first search from the terminal states along predecessor edges.
  std::vector<char> seen(S, 0);
  std::vector<int> queue;
  queue.reserve(S);
  for (int s = 0; s < S; ++s)
    if (mdp.is_terminal(s)) {
      seen[s] = 1;
      queue.push_back(s);
    }
  const std::size_t terminals = queue.size();
  for (std::size_t h = 0; h < queue.size(); ++h) {
    const int t = queue[h];
    for (auto k = start[t]; k < start[t + 1]; ++k) {
      const int s = pred[static_cast<std::size_t>(k)];
      if (!seen[s]) {
        seen[s] = 1;
        queue.push_back(s);
      }
    }
  }
  std::vector<int> order(queue.begin() + static_cast<std::ptrdiff_t>(terminals), queue.end());
  for (int s = 0; s < S; ++s)
    if (!seen[s]) order.push_back(s);
  return order;
}

namespace {
void finish(ResidualInterval& d, int S) {
  d.max_abs = 0;
  d.worst_state = -1;
  for (int s = 0; s < S; ++s) {
    if (!d.active[s]) continue;
    const long double m = std::max(std::abs(d.lo[s]), std::abs(d.hi[s]));
    if (m > d.max_abs || d.worst_state < 0) {
      d.max_abs = round_up(m);
      d.worst_state = s;
    }
  }
}
}  // namespace

ResidualInterval policy_residual(const DecomposedMdp<double>& mdp, const Policy<double>& policy,
                                 const std::vector<long double>& q, const std::vector<double>& eq,
                                 const std::vector<double>& v) {
  const int S = mdp.num_states();
  ResidualInterval d;
  d.lo.assign(S, 0);
  d.hi.assign(S, 0);
  d.active.assign(S, 0);
  // each state on its own (blocks on threads give the same intervals); finish reduces
  parallel_blocks(S, kMinParallelBlock, [&](std::int64_t b, std::int64_t e, int) {
    for (int s = static_cast<int>(b); s < e; ++s) {
      if (mdp.is_terminal(s)) continue;
      d.active[s] = 1;
      long double t = 0, et = 0, w = 0;
      for (auto k = policy.offset[s]; k < policy.offset[s + 1]; ++k) {
        const auto p = mdp.pair(s, policy.action[k]);
        t += policy.probability[k] * q[p];
        et += policy.probability[k] * eq[p];
        w += policy.probability[k] * std::abs(q[p]);
      }
      const long double diff = t - v[s];
      // rounding of the weighted sum and of the subtraction, and of the policy's probabilities
      const long double r = 4 * kUnitLongDouble * (w + std::abs(static_cast<long double>(v[s]))) +
                            2.0L * policy.representation_error * w;
      d.lo[s] = diff - et - r;
      d.hi[s] = diff + et + r;
    }
  });
  finish(d, S);
  return d;
}

ResidualInterval optimal_residual(const DecomposedMdp<double>& mdp,
                                  const std::vector<long double>& q, const std::vector<double>& eq,
                                  const std::vector<double>& v) {
  const int S = mdp.num_states(), A = mdp.num_actions();
  ResidualInterval d;
  d.lo.assign(S, 0);
  d.hi.assign(S, 0);
  d.active.assign(S, 0);
  // each state on its own (blocks on threads give the same intervals); finish reduces
  parallel_blocks(S, kMinParallelBlock / std::max(1, A), [&](std::int64_t b, std::int64_t e, int) {
    for (int s = static_cast<int>(b); s < e; ++s) {
      if (mdp.is_terminal(s)) continue;
      d.active[s] = 1;
      long double lo = -std::numeric_limits<long double>::infinity(), hi = lo;
      for (int a = 0; a < A; ++a) {
        const auto p = mdp.pair(s, a);
        if (mdp.row_begin(p) == mdp.row_end(p)) continue;
        lo = std::max(lo, q[p] - eq[p]);
        hi = std::max(hi, q[p] + eq[p]);
      }
      const long double r =
          2 * kUnitLongDouble * (std::abs(hi) + std::abs(static_cast<long double>(v[s])));
      d.lo[s] = lo - v[s] - r;
      d.hi[s] = hi - v[s] + r;
    }
  });
  finish(d, S);
  return d;
}

double identical_row_gap(const DecomposedMdp<double>& mdp, std::int64_t p,
                         const std::vector<double>& w, const double* v, double v_err) {
  const long double rep = mdp.representation_error();
  if (rep == 0) return 0;
  const int K = mdp.num_components();
  const long double g = static_cast<long double>(mdp.gamma()) * (1 + rep);
  long double sum = 0;
  for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
    long double r_abs = 0;
    for (int j = 0; j < K; ++j)
      r_abs += std::abs(static_cast<long double>(w[j]) * mdp.reward(e, j));
    const int t = mdp.next_state(e);
    const long double u =
        mdp.is_terminal(t) ? 0.0L : std::abs(static_cast<long double>(v[t])) + v_err;
    sum += mdp.probability(e) * (4 * rep * r_abs + 2 * rep * g * u);
  }
  // every term is non-negative: the long-double rounding is far below the 2^-40 of round_up
  return round_up(sum);
}

VisitsBound expected_visits_bound(const DecomposedMdp<double>& mdp,
                                  const std::vector<std::vector<int>>& allowed,
                                  const std::vector<char>& marked, long max_sweeps) {
  const int S = mdp.num_states();
  VisitsBound out;
  // Sweep order: distance to termination under the allowed actions (an iteration order only).
  Policy<double> choice;
  choice.offset.assign(static_cast<std::size_t>(S) + 1, 0);
  for (int s = 0; s < S; ++s) {
    if (!mdp.is_terminal(s)) {
      if (allowed[s].empty()) return out;
      for (const int a : allowed[s]) {
        choice.action.push_back(a);
        choice.probability.push_back(1.0 / static_cast<double>(allowed[s].size()));
      }
    }
    choice.offset[s + 1] = static_cast<std::int64_t>(choice.action.size());
  }
  const std::vector<int> order = termination_order(mdp, &choice);
  // The allowed rows and costs, copied once in sweep order (the sweeps then stream through
  // memory; on a large model with one allowed row of nine per state, reading the rows in place
  // is latency bound).
  std::vector<std::int64_t> row_start{0}, state_start{0};
  std::vector<int> next;
  std::vector<double> prob, cost;
  for (const int s : order) {
    for (const int a : allowed[s]) {
      const auto p = mdp.pair(s, a);
      for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
        next.push_back(mdp.next_state(e));
        prob.push_back(mdp.probability(e));
      }
      row_start.push_back(static_cast<std::int64_t>(next.size()));
    }
    state_start.push_back(static_cast<std::int64_t>(row_start.size()) - 1);
    cost.push_back(marked.empty() || marked[s] ? 1.0 : kVisitsFloor);
  }
  std::vector<double> z(S, 0.0);  // 0 at terminal states throughout
  for (long sweep = 0; sweep < max_sweeps; ++sweep) {
    double dmax = 0, zmax = 0;
    for (std::size_t i = 0; i < order.size(); ++i) {
      double best = 0;
      for (auto r = state_start[i]; r < state_start[i + 1]; ++r) {
        double acc = 0;
        for (auto e = row_start[r]; e < row_start[r + 1]; ++e) acc += prob[e] * z[next[e]];
        best = std::max(best, acc);
      }
      const int s = order[i];
      const double nz = cost[i] + best;
      dmax = std::max(dmax, std::abs(nz - z[s]));
      z[s] = nz;
      zmax = std::max(zmax, nz);
    }
    ++out.sweeps;
    if (!(zmax < 1e300)) return out;
    if (dmax <= std::max(1e-4 * kVisitsFloor, 1e-15 * zmax)) break;
  }
  // Certified lower bound on m = min_s (Z(s) - max_a P_a Z(s)) / c(s) for the exact model: the
  // terms are non-negative, so the long-double sum of n products is within (n + 1) u_L of the
  // exact sum of the double products, and the exact probabilities are within rep of the
  // doubles; c(s) is a power of 2.
  const long double rep = mdp.representation_error();
  long double m = std::numeric_limits<long double>::infinity();
  for (std::size_t i = 0; i < order.size(); ++i) {
    long double umax = 0;
    for (auto r = state_start[i]; r < state_start[i + 1]; ++r) {
      long double acc = 0;
      for (auto e = row_start[r]; e < row_start[r + 1]; ++e)
        acc += static_cast<long double>(prob[e]) * z[next[e]];
      const long double n = static_cast<long double>(row_start[r + 1] - row_start[r]);
      umax = std::max(umax, acc * (1 + rep + (n + 3) * kUnitLongDouble));
    }
    const long double zs = z[order[i]];
    m = std::min(m, (zs - umax - 2 * kUnitLongDouble * (zs + umax)) / cost[i]);
  }
  if (!(m > 0)) return out;
  out.visits.assign(S, 0.0);
  out.max = 0;
  for (const int s : order) {
    out.visits[s] = round_up(static_cast<long double>(z[s]) / m);
    out.max = std::max(out.max, out.visits[s]);
  }
  out.proven = std::isfinite(out.max);
  return out;
}

double discounted_visits_bound(const DecomposedMdp<double>& mdp,
                               const std::vector<std::vector<int>>& allowed,
                               const std::vector<char>& marked, long max_sweeps) {
  const int S = mdp.num_states();
  const long double g = gamma_upper(mdp.gamma(), mdp.representation_error());
  const double trivial = round_up(1.0L / (1.0L - g));
  if (!(g < 1)) return std::numeric_limits<double>::infinity();
  std::vector<double> z(S, 0.0), cost(S, 0.0);
  for (int s = 0; s < S; ++s)
    if (!mdp.is_terminal(s)) {
      if (allowed[s].empty()) return trivial;
      cost[s] = marked[s] ? 1.0 : kVisitsFloor;
    }
  // max_a P_a z in long double; with `upper`, each sum is enlarged to an upper bound of the
  // exact model's (the rounding of the n non-negative products and the representation error
  // of the probabilities)
  const long double rep = mdp.representation_error();
  const auto backup = [&](int s, bool upper) {
    long double best = 0;
    for (const int a : allowed[s]) {
      const auto p = mdp.pair(s, a);
      long double acc = 0;
      for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e)
        acc += static_cast<long double>(mdp.probability(e)) * z[mdp.next_state(e)];
      if (upper)
        acc *= 1 + rep +
               (static_cast<long double>(mdp.row_end(p) - mdp.row_begin(p)) + 3) * kUnitLongDouble;
      best = std::max(best, acc);
    }
    return best;
  };
  double d = 0, zmax = 0;
  for (long sweep = 0; sweep < max_sweeps; ++sweep) {
    d = 0;
    zmax = 0;
    for (int s = 0; s < S; ++s) {
      if (mdp.is_terminal(s)) continue;
      const double nz = static_cast<double>(cost[s] + g * backup(s, false));
      d = std::max(d, std::abs(nz - z[s]));
      z[s] = nz;
      zmax = std::max(zmax, nz);
    }
    if (d / (1 - static_cast<double>(g)) <= 1e-3 * zmax) break;
  }
  const double shift = static_cast<double>(2.0L * d / (1.0L - g));
  for (int s = 0; s < S; ++s)
    if (!mdp.is_terminal(s)) z[s] += shift;
  // certified m = min (Z - gamma' max P Z) / c for the exact model (all terms non-negative)
  long double m = std::numeric_limits<long double>::infinity();
  zmax = 0;
  for (int s = 0; s < S; ++s) {
    if (mdp.is_terminal(s)) continue;
    const long double umax = backup(s, true);
    const long double zs = z[s];
    m = std::min(m,
                 (zs - g * umax * (1 + 2 * kUnitLongDouble) - 2 * kUnitLongDouble * zs) / cost[s]);
    zmax = std::max(zmax, z[s]);
  }
  if (!(m > 0)) return trivial;
  return std::min(trivial, round_up(static_cast<long double>(zmax) / m));
}

double gamma_upper(double gamma, double representation_error) {
  if (gamma >= 1) return 1.0;
  return std::nextafter(gamma * (1.0 + 2.0 * representation_error), 2.0);
}

double gamma_lower(double gamma, double representation_error) {
  if (!(gamma > 0)) return 0.0;
  return std::max(0.0, std::nextafter(gamma * (1.0 - 2.0 * representation_error), 0.0));
}

bool stochastic_rows(const DecomposedMdp<double>& mdp, const Policy<double>* policy) {
  for (int s = 0; s < mdp.num_states(); ++s) {
    if (mdp.is_terminal(s)) continue;
    const auto avoids = [&](int a) {
      const auto p = mdp.pair(s, a);
      for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e)
        if (mdp.is_terminal(mdp.next_state(e))) return false;
      return true;
    };
    if (policy) {
      for (auto k = policy->offset[s]; k < policy->offset[s + 1]; ++k)
        if (policy->probability[k] > 0 && !avoids(policy->action[k])) return false;
    } else {
      for (int a = 0; a < mdp.num_actions(); ++a)
        if (mdp.is_available(s, a) && !avoids(a)) return false;
    }
  }
  return true;
}

Shift porteus_shift(const ResidualInterval& d, double gamma, double representation_error,
                    bool stochastic_rows) {
  const long double g_hi = gamma_upper(gamma, representation_error);
  long double max_hi = 0, min_lo = 0;
  bool any = false;
  for (std::size_t s = 0; s < d.lo.size(); ++s) {
    if (!d.active[s]) continue;
    if (!any) {
      max_hi = d.hi[s];
      min_lo = d.lo[s];
      any = true;
    }
    max_hi = std::max(max_hi, d.hi[s]);
    min_lo = std::min(min_lo, d.lo[s]);
  }
  Shift sh;
  const long double inv_hi = 1.0L / (1.0L - g_hi);  // the larger factor
  constexpr long double up = 1 + 0x1p-50L, down = 1 - 0x1p-50L;
  if (stochastic_rows) {
    const long double inv_lo = 1.0L / (1.0L - gamma_lower(gamma, representation_error));
    sh.hi = max_hi >= 0 ? max_hi * inv_hi * up : max_hi * inv_lo * down;
    sh.lo = min_lo <= 0 ? min_lo * inv_hi * up : min_lo * inv_lo * down;
  } else {
    sh.hi = max_hi >= 0 ? max_hi * inv_hi * up : max_hi;
    sh.lo = min_lo <= 0 ? min_lo * inv_hi * up : min_lo;
  }
  return sh;
}

}  // namespace qdecomp::detail

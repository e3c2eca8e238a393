#include "qdecomp/solvers/finite_horizon.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

#include "qdecomp/mdp/scalar.hpp"
#include "qdecomp/solvers/bellman.hpp"

namespace qdecomp {

// The error analysis takes u = 2^-63 (kUnitLongDouble) as the unit roundoff of long double:
// the x87 extended format (64-bit significand, 2^-64) doubled, or anything more precise.
static_assert(std::numeric_limits<long double>::digits >= 64,
              "finite_horizon.cpp assumes a long double with at least 64 significand bits");

void HorizonOptions::validate() const {
  if (horizon < 1)
    throw InputError("HorizonOptions.horizon: must be >= 1, got " + std::to_string(horizon));
  if (!(tail_tolerance >= 0) || !std::isfinite(tail_tolerance))
    throw InputError("HorizonOptions.tail_tolerance: must be finite and >= 0, got " +
                     ScalarTraits<double>::format(tail_tolerance));
  if (!(final_function_error >= 0) || !(final_function_error <= 0x1p-20))
    throw InputError("HorizonOptions.final_function_error: must be in [0, 2^-20], got " +
                     ScalarTraits<double>::format(final_function_error));
  if (exact_max_states < 1)
    throw InputError("HorizonOptions.exact_max_states: must be >= 1, got " +
                     std::to_string(exact_max_states));
  for (std::size_t k = 0; k < final_state_functions.size(); ++k)
    for (std::size_t s = 0; s < final_state_functions[k].size(); ++s)
      if (!std::isfinite(final_state_functions[k][s]))
        throw InputError("HorizonOptions.final_state_functions[" + std::to_string(k) + "][" +
                         std::to_string(s) + "]: not finite (" +
                         ScalarTraits<double>::format(final_state_functions[k][s]) + ")");
}

namespace {

using detail::kUnitDouble;
using detail::kUnitLongDouble;
using detail::round_up;

/// (1 + x)^k - 1 for x >= 0, k >= 0 (long double; its own rounding is far inside round_up's
/// 2^-40 relative margin).
long double grow(long double x, long double k) {
  if (k <= 0 || x <= 0) return 0;
  return std::expm1(k * std::log1p(x));
}
/// E / (1 - E): converts an envelope relative to the exact value into one relative to the
/// computed value (|x~ - x| <= E x <= E/(1-E) x~); infinite when E >= 1.
long double against_computed(long double e) {
  return e < 1 ? e / (1 - e) : std::numeric_limits<long double>::infinity();
}

std::string where_state(const auto& mdp, int s) {
  std::string out = "s=" + std::to_string(s);
  const std::string label = mdp.state_label(s);
  if (label != std::to_string(s)) out += " " + label;
  return out;
}

/// Boundary checks shared by both scalars. `functions` = number of final state functions and
/// their sizes are checked by the caller.
template <class Scalar>
void check_inputs(const DecomposedMdp<Scalar>& mdp, const std::vector<int>& policy,
                  const std::vector<std::pair<int, Scalar>>& start) {
  const int S = mdp.num_states(), A = mdp.num_actions();
  if (static_cast<long long>(policy.size()) != S)
    throw InputError("evaluate_horizon: policy has " + std::to_string(policy.size()) +
                     " entries, model has " + std::to_string(S) + " states");
  for (int s = 0; s < S; ++s) {
    if (mdp.is_terminal(s)) continue;
    const int a = policy[s];
    if (a < 0 || a >= A)
      throw InputError("evaluate_horizon: policy (" + where_state(mdp, s) + "): action " +
                       std::to_string(a) + " out of range [0, " + std::to_string(A) + ")");
    if (!mdp.is_available(s, a))
      throw InputError("evaluate_horizon: policy (" + where_state(mdp, s) + "): action " +
                       std::to_string(a) + " (" + mdp.action_label(a) +
                       ") is not available at this state");
  }
  if (start.empty()) throw InputError("evaluate_horizon: start: empty distribution");
  std::vector<std::pair<int, std::size_t>> seen;
  seen.reserve(start.size());
  for (std::size_t i = 0; i < start.size(); ++i) {
    const int s = start[i].first;
    if (s < 0 || s >= S)
      throw InputError("evaluate_horizon: start[" + std::to_string(i) + "]: state " +
                       std::to_string(s) + " out of range [0, " + std::to_string(S) + ")");
    Scalar p = start[i].second;
    if constexpr (ScalarTraits<Scalar>::is_exact) p.canonicalize();
    if (!(p > 0) || !(p <= 1))
      throw InputError("evaluate_horizon: start[" + std::to_string(i) + "] (" +
                       where_state(mdp, s) + "): probability " + ScalarTraits<Scalar>::format(p) +
                       " not in (0, 1]");
    seen.emplace_back(s, i);
  }
  std::sort(seen.begin(), seen.end());
  for (std::size_t i = 1; i < seen.size(); ++i)
    if (seen[i].first == seen[i - 1].first)
      throw InputError("evaluate_horizon: start[" + std::to_string(seen[i - 1].second) +
                       "] and start[" + std::to_string(seen[i].second) + "]: state " +
                       std::to_string(seen[i].first) + " listed twice");
  if constexpr (ScalarTraits<Scalar>::is_exact) {
    Scalar sum(0);
    for (const auto& [s, p] : start) {
      Scalar x = p;
      x.canonicalize();
      sum += x;
    }
    if (sum != 1)
      throw InputError("evaluate_horizon: start: probabilities sum to " +
                       ScalarTraits<Scalar>::format(sum) + " (must be exactly 1)");
  } else {
    long double sum = 0;
    for (const auto& [s, p] : start) sum += p;
    if (!(std::abs(sum - 1.0L) <= kProbabilitySumTolerance))
      throw InputError("evaluate_horizon: start: probabilities sum to " +
                       ScalarTraits<double>::format(static_cast<double>(sum)) +
                       " (must be 1 within 1e-12)");
  }
}

template <class F>
void check_function_sizes(const std::vector<F>& functions, int S, const char* what) {
  for (std::size_t k = 0; k < functions.size(); ++k)
    if (static_cast<long long>(functions[k].size()) != S)
      throw InputError(std::string(what) + "[" + std::to_string(k) + "]: has " +
                       std::to_string(functions[k].size()) + " entries, model has " +
                       std::to_string(S) + " states");
}

/// The chain of the policy restricted to the states reachable from the start support,
/// numbered in order of discovery by breadth-first search (so by BFS distance).
struct LocalChain {
  std::vector<int> global;     ///< local -> model state
  std::vector<int> offset;     ///< local CSR rows, size N+1; terminal states have empty rows
  std::vector<int> next;       ///< local index of each entry's next state
  std::vector<int> terminals;  ///< local indices of the terminal states
  int max_row = 0;             ///< n: longest row
  int max_in = 0;              ///< D: largest in-degree (entries into one state)
  bool too_large = false;      ///< stopped: more than `limit` states

  int size() const { return static_cast<int>(global.size()); }
};

inline void prefetch(const void* p) {
#if defined(__GNUC__)
  __builtin_prefetch(p);
#else
  (void)p;
#endif
}

/// on_row(b, e) is called for every local state in local order, with the model entries
/// [b, e) of its row (b = e = -1 for a terminal state), while the row is in cache.
template <class Scalar, class OnRow>
LocalChain reachable_chain(const DecomposedMdp<Scalar>& mdp, const std::vector<int>& policy,
                           const std::vector<std::pair<int, Scalar>>& start, int limit,
                           OnRow&& on_row) {
  LocalChain c;
  std::vector<int> local_of(mdp.num_states(), -1);
  for (const auto& [s, p] : start) {
    local_of[s] = c.size();
    c.global.push_back(s);
  }
  c.offset.push_back(0);
  const auto offsets = mdp.row_offsets();
  const auto next_states = mdp.next_states();
  const auto probabilities = mdp.probabilities();
  const auto rewards = mdp.rewards();
  const int A = mdp.num_actions(), K = mdp.num_components();
  // The rows are scattered over a large model (the racetrack: 22M entries): the search is
  // bound by memory latency, so the rows of the states a few places ahead in the queue are
  // prefetched in stages (policy and row offsets, then the row, then the local indices of its
  // next states). Only a speed-up: nothing depends on it.
  auto row_of = [&](int s) { return offsets[mdp.pair(s, policy[s])]; };
  for (std::size_t head = 0; head < c.global.size(); ++head) {
    const std::size_t queued = c.global.size();
    if (head + 48 < queued) {
      const int s = c.global[head + 48];
      prefetch(&policy[s]);
      prefetch(&offsets[static_cast<std::size_t>(s) * A]);
      prefetch(&offsets[static_cast<std::size_t>(s) * A + A]);
    }
    if (head + 24 < queued) {
      const int s = c.global[head + 24];
      if (!mdp.is_terminal(s)) {
        const auto b = row_of(s);
        // a row of the racetrack (<= 6 entries) spans up to two cache lines of each array
        const auto last = static_cast<std::int64_t>(next_states.size()) - 1;
        prefetch(&next_states[b]);
        prefetch(&probabilities[b]);
        prefetch(&probabilities[std::min(b + 7, last)]);
        prefetch(&rewards[b * K]);
        prefetch(&rewards[std::min(b * K + 8, (last + 1) * K - 1)]);
      }
    }
    if (head + 8 < queued) {
      const int s = c.global[head + 8];
      if (!mdp.is_terminal(s)) {
        const auto p = mdp.pair(s, policy[s]);
        for (auto i = offsets[p]; i < offsets[p + 1]; ++i) prefetch(&local_of[next_states[i]]);
      }
    }
    const int s = c.global[head];
    if (mdp.is_terminal(s)) {
      c.terminals.push_back(static_cast<int>(head));
      c.offset.push_back(static_cast<int>(c.next.size()));
      on_row(std::int64_t{-1}, std::int64_t{-1});
      continue;
    }
    const auto p = mdp.pair(s, policy[s]);
    const auto b = offsets[p], e = offsets[p + 1];
    for (auto i = b; i < e; ++i) {
      const int t = next_states[i];
      if (local_of[t] < 0) {
        local_of[t] = c.size();
        c.global.push_back(t);
        if (c.size() > limit) {
          c.too_large = true;
          return c;
        }
      }
      c.next.push_back(local_of[t]);
    }
    c.offset.push_back(static_cast<int>(c.next.size()));
    c.max_row = std::max(c.max_row, static_cast<int>(e - b));
    on_row(b, e);
  }
  std::vector<int> in(c.global.size(), 0);
  for (const int t : c.next) c.max_in = std::max(c.max_in, ++in[t]);
  return c;
}

/// One step of the double propagation over the active states, a bitmap (bit s of word s/64:
/// d[s] may be non-zero), visited in increasing local index (BFS order, for locality). For an
/// active s with x = d[s] > 0: sets d[s] = 0; if x < drop, parks x (parked[s] += x,
/// dropped += x: see "Pruning" in the header); otherwise accumulates m += x,
/// ret[j] += x R~_j(s), abs[j] += x A~_j(s) and scatters x P~(.|s) into dn, marking the next
/// states in `active_next`. Clears `active`.
template <int KC>
void step_double(const LocalChain& c, int K_dynamic, const double* prob, const double* RA,
                 long double* d, long double* dn, long double* parked,
                 std::vector<std::uint64_t>& active, std::vector<std::uint64_t>& active_next,
                 long double drop, long double& m, long double* ret, long double* abs,
                 long double& dropped) {
  // local accumulators (the output pointers may alias d and dn for the compiler)
  constexpr int KL = KC > 0 ? KC : 1;
  const int K = KC > 0 ? KC : K_dynamic;
  long double mass = 0, drop_sum = 0, r[KL] = {}, a[KL] = {};
  const int* off = c.offset.data();
  const int* nx = c.next.data();
  std::uint64_t* an = active_next.data();
  for (std::size_t wi = 0; wi < active.size(); ++wi) {
    std::uint64_t bits = active[wi];
    if (bits == 0) continue;
    active[wi] = 0;
    for (; bits != 0; bits &= bits - 1) {
      const int s = static_cast<int>(wi * 64 + static_cast<unsigned>(std::countr_zero(bits)));
      const long double x = d[s];
      if (x == 0) continue;
      d[s] = 0;
      if (x < drop) {
        parked[s] += x;
        drop_sum += x;
        continue;
      }
      mass += x;
      const double* ra = RA + static_cast<std::size_t>(s) * 2 * K;
      if constexpr (KC > 0) {
        for (int j = 0; j < KC; ++j) {
          r[j] += x * ra[j];
          a[j] += x * ra[KC + j];
        }
      } else {
        for (int j = 0; j < K; ++j) {
          ret[j] += x * ra[j];
          abs[j] += x * ra[K + j];
        }
      }
      for (int e = off[s]; e < off[s + 1]; ++e) {
        const int t = nx[e];
        an[t >> 6] |= std::uint64_t{1} << (t & 63);
        dn[t] += x * static_cast<long double>(prob[e]);
      }
    }
  }
  m += mass;
  dropped += drop_sum;
  if constexpr (KC > 0)
    for (int j = 0; j < KC; ++j) {
      ret[j] += r[j];
      abs[j] += a[j];
    }
}

using StepFn = void (*)(const LocalChain&, int, const double*, const double*, long double*,
                        long double*, long double*, std::vector<std::uint64_t>&,
                        std::vector<std::uint64_t>&, long double, long double&, long double*,
                        long double*, long double&);

StepFn step_function(int K) {
  switch (K) {
    case 1:
      return &step_double<1>;
    case 2:
      return &step_double<2>;
    case 3:
      return &step_double<3>;
    default:
      return &step_double<0>;
  }
}

template <class Scalar>
HorizonValues<Scalar> too_large_result(const LocalChain& c, const HorizonOptions& o) {
  HorizonValues<Scalar> out;
  out.horizon = o.horizon;
  out.reachable_states = c.size();
  out.certificate.status = SolveStatus::too_large;
  out.certificate.accuracy = Accuracy::none;
  out.certificate.method = "forward propagation (exact)";
  out.certificate.message = "more than exact_max_states = " + std::to_string(o.exact_max_states) +
                            " states reachable from the start under the policy; the exact "
                            "evaluation is for small models (use the double model)";
  return out;
}

HorizonValues<Rational> evaluate_rational(const DecomposedMdp<Rational>& mdp,
                                          const std::vector<int>& policy,
                                          const std::vector<std::pair<int, Rational>>& start_in,
                                          const HorizonOptions& o,
                                          const std::vector<std::vector<Rational>>& functions) {
  const int S = mdp.num_states(), K = mdp.num_components(), H = o.horizon;
  std::vector<std::pair<int, Rational>> start = start_in;
  for (auto& sp : start) sp.second.canonicalize();
  // R_j(s) = sum_{s'} P r_j, and each local entry's probability
  std::vector<Rational> R, prob;
  const LocalChain c =
      reachable_chain(mdp, policy, start, o.exact_max_states, [&](std::int64_t b, std::int64_t e) {
        const std::size_t r0 = R.size();
        R.resize(r0 + K);
        for (auto me = b; me < e; ++me) {
          prob.push_back(mdp.probability(me));
          for (int j = 0; j < K; ++j) R[r0 + j] += mdp.probability(me) * mdp.reward(me, j);
        }
      });
  if (c.too_large) return too_large_result<Rational>(c, o);
  const int N = c.size();

  std::vector<Rational> d(N), dn(N), q_term(c.terminals.size());
  std::vector<int> term_slot(N, -1);
  for (std::size_t i = 0; i < c.terminals.size(); ++i)
    term_slot[c.terminals[i]] = static_cast<int>(i);
  for (int s = 0; s < static_cast<int>(start.size()); ++s) {  // start states are locals 0..
    if (term_slot[s] >= 0)
      q_term[term_slot[s]] = start[s].second;
    else
      d[s] = start[s].second;
  }

  std::vector<Rational> ret(K), step_ret(K);
  Rational steps_sum(0), w(1), m;
  int steps = 0;
  for (int t = 0; t < H; ++t) {
    m = 0;
    for (auto& x : step_ret) x = 0;
    for (int s = 0; s < N; ++s) {
      if (sgn(d[s]) == 0) continue;
      m += d[s];
      for (int j = 0; j < K; ++j) step_ret[j] += d[s] * R[static_cast<std::size_t>(s) * K + j];
      for (int e = c.offset[s]; e < c.offset[s + 1]; ++e) dn[c.next[e]] += d[s] * prob[e];
      d[s] = 0;
    }
    if (sgn(m) == 0) break;  // every later term is exactly 0
    for (std::size_t i = 0; i < c.terminals.size(); ++i) {
      q_term[i] += dn[c.terminals[i]];
      dn[c.terminals[i]] = 0;
    }
    d.swap(dn);
    steps_sum += m;
    for (int j = 0; j < K; ++j) ret[j] += w * step_ret[j];
    w *= mdp.gamma();
    steps = t + 1;
  }

  HorizonValues<Rational> out;
  out.horizon = H;
  out.steps_computed = steps;
  out.reachable_states = N;
  out.component_return = ret;
  out.total_return = 0;
  for (const auto& x : ret) out.total_return += x;
  out.expected_steps = steps_sum;
  out.terminal_probability.assign(S, Rational(0));
  out.termination_probability = 0;
  for (std::size_t i = 0; i < c.terminals.size(); ++i) {
    out.terminal_probability[c.global[c.terminals[i]]] = q_term[i];
    out.termination_probability += q_term[i];
  }
  for (const auto& f : functions) {
    Rational e(0);
    for (int s = 0; s < N; ++s) {
      const Rational& q = term_slot[s] >= 0 ? q_term[term_slot[s]] : d[s];
      if (sgn(q) != 0) e += q * f[c.global[s]];
    }
    out.final_expectation.push_back(e);
  }
  out.component_bound.assign(K, 0.0);
  out.final_bound.assign(functions.size(), 0.0);
  out.certificate.status = SolveStatus::converged;
  out.certificate.accuracy = Accuracy::exact;
  out.certificate.bound = 0;
  out.certificate.residual = 0;
  out.certificate.iterations = steps;
  out.certificate.method = "forward propagation (exact)";
  out.certificate.message = std::to_string(N) + " reachable states, " + std::to_string(steps) +
                            " of " + std::to_string(H) + " steps" +
                            (steps < H ? " (then no mass left)" : "");
  return out;
}

}  // namespace

HorizonValues<double> evaluate_horizon(const DecomposedMdp<double>& mdp,
                                       const std::vector<int>& policy,
                                       const std::vector<std::pair<int, double>>& start,
                                       const HorizonOptions& o) {
  o.validate();
  check_inputs(mdp, policy, start);
  check_function_sizes(o.final_state_functions, mdp.num_states(),
                       "HorizonOptions.final_state_functions");
  const int S = mdp.num_states(), K = mdp.num_components(), H = o.horizon;
  const int F = static_cast<int>(o.final_state_functions.size());
  const long double u = kUnitLongDouble, rho = mdp.representation_error();
  const long double gamma = mdp.gamma();

  // ---- reachable chain and its rows: probabilities, RA = (R~_j, A~_j) per state, row sums ----
  std::vector<double> prob;
  std::vector<double> RA;  // [s * 2K + j] = R~_j(s), [s * 2K + K + j] = A~_j(s), rounded
  std::vector<long double> max_abs(K, 0);  // max_s A~_j(s)
  std::vector<long double> r_acc(K), a_acc(K);
  long double max_row_sum = 0, min_row_sum = std::numeric_limits<long double>::infinity();
  const double* probs = mdp.probabilities().data();
  const double* rewards = mdp.rewards().data();
  const LocalChain c = reachable_chain(
      mdp, policy, start, std::numeric_limits<int>::max(), [&](std::int64_t b, std::int64_t e) {
        const std::size_t r0 = RA.size();
        RA.resize(r0 + 2 * K, 0.0);
        if (b < 0) return;
        long double row_sum = 0;
        std::fill(r_acc.begin(), r_acc.end(), 0.0L);
        std::fill(a_acc.begin(), a_acc.end(), 0.0L);
        for (auto me = b; me < e; ++me) {
          prob.push_back(probs[me]);
          row_sum += probs[me];
          for (int j = 0; j < K; ++j) {
            const long double pr = static_cast<long double>(probs[me]) * rewards[me * K + j];
            r_acc[j] += pr;
            a_acc[j] += std::abs(pr);
          }
        }
        max_row_sum = std::max(max_row_sum, row_sum);
        min_row_sum = std::min(min_row_sum, row_sum);
        for (int j = 0; j < K; ++j) {
          RA[r0 + j] = static_cast<double>(r_acc[j]);
          RA[r0 + K + j] = static_cast<double>(a_acc[j]);
          max_abs[j] = std::max(max_abs[j], static_cast<long double>(RA[r0 + K + j]));
        }
      });
  const int N = c.size();
  const auto T = c.terminals.size();

  const long double n = c.max_row, D = c.max_in;
  // 1 + c_R = (1 + rho)^2 (1 + u)^n (1 + 2^-53): R~ and A~ (long-double sums of n rounded
  // products of rounded numbers, then stored as doubles) against the exact R, A.
  const long double cR = (1 + rho) * (1 + rho) * (1 + grow(u, n)) * (1 + kUnitDouble) - 1;
  // Exact row sums in [sigma_lo, sigma] with sigma_lo <= 1 <= sigma: the computed sum is
  // ~_{phi_n} the sum of the P~, and each P~ ~_rho P. (1 exactly for a stochastic exact model,
  // up to these roundings; a double model built directly may sum to 1 +- 1e-12.)
  const long double sigma = std::max(1.0L, max_row_sum / ((1 - rho) * (1 - grow(u, n))));
  const long double sigma_lo = min_row_sum > max_row_sum
                                   ? 1.0L
                                   : std::min(1.0L, min_row_sum / ((1 + rho) * (1 + grow(u, n))));
  // Upper bound on the exact A_j(s) over the reachable states, and on the exact gamma.
  std::vector<long double> A_bar(K);
  for (int j = 0; j < K; ++j) A_bar[j] = max_abs[j] / (1 - cR);
  const long double gamma_bar = std::min(1.0L, gamma / (1 - rho));

  // ---- start: e0 = |sum - 1| + phi_{#start} sum (covers the rounding of the sum) ----
  long double wsum = 0;
  for (const auto& [s, p] : start) wsum += p;
  const long double e0 =
      std::abs(wsum - 1) + grow(u, static_cast<long double>(start.size())) * wsum;

  std::vector<long double> d(N, 0), dn(N, 0), parked(N, 0), q_term(T, 0);
  std::vector<int> term_slot(N, -1);
  std::vector<std::uint64_t> active((N + 63) / 64, 0), active_next(active.size(), 0);
  for (std::size_t i = 0; i < T; ++i) term_slot[c.terminals[i]] = static_cast<int>(i);
  for (int s = 0; s < static_cast<int>(start.size()); ++s) {  // start states are locals 0..
    if (term_slot[s] >= 0) {
      q_term[term_slot[s]] = start[s].second;
    } else {
      d[s] = start[s].second;
      active[s >> 6] |= std::uint64_t{1} << (s & 63);
    }
  }

  // final functions: range and max |f| over the reachable states (for the truncation terms)
  const long double ef = o.final_function_error;
  std::vector<long double> f_range(F, 0), f_maxabs(F, 0);
  for (int k = 0; k < F; ++k) {
    const auto& f = o.final_state_functions[k];
    long double lo = f[c.global[0]], hi = lo, ma = 0;
    for (int s = 0; s < N; ++s) {
      const long double v = f[c.global[s]];
      lo = std::min(lo, v);
      hi = std::max(hi, v);
      ma = std::max(ma, std::abs(v));
    }
    f_range[k] = (hi - lo) + ef * (std::abs(hi) + std::abs(lo));
    f_maxabs[k] = ma * (1 + ef);
  }
  const long double kInfL = std::numeric_limits<long double>::infinity();
  // A unit of exact mass at a non-terminal state at the start of step t (rem = H - t steps
  // left, each later mass <= sigma^rem times it) changes, if it is dropped there (and kept at
  // that state for E[f_k]): G_j by <= A-bar_j gamma^t min(rem, 1/(1 - gamma-bar)) sigma^rem,
  // the steps by <= rem sigma^rem, every probability by <= sigma^rem, E[f_k] by
  // <= sigma^rem range f_k + dev max|f_k|, dev = max(sigma^rem - 1, 1 - sigma_lo^rem).
  struct UnitCost {
    long double rem, srem, g, dev;
  };
  auto unit_cost = [&](long double rem, long double w_t, long double omega_t) {
    UnitCost uc;
    uc.rem = rem;
    uc.srem = std::pow(sigma, rem);
    const long double w_bar = omega_t < 1 ? w_t / (1 - omega_t) : kInfL;  // >= gamma^t
    uc.g = w_bar * (gamma_bar < 1 ? std::min(rem, 1 / (1 - gamma_bar)) : rem) * uc.srem;
    uc.dev = std::max(uc.srem - 1, 1 - std::pow(sigma_lo, rem));
    return uc;
  };
  // Truncation terms (pruning and the early stop), per unit of the quantity's scale:
  // trunc_ret * A-bar_j, trunc_steps, trunc_prob, trunc_f_range * range f_k + trunc_f_dev *
  // max|f_k|.
  long double trunc_ret = 0, trunc_steps = 0, trunc_prob = 0, trunc_f_range = 0, trunc_f_dev = 0;
  auto trunc_add = [&](long double mass, const UnitCost& uc) {
    trunc_ret += mass * uc.g;
    trunc_steps += mass * uc.rem * uc.srem;
    trunc_prob += mass * uc.srem;
    trunc_f_range += mass * uc.srem;
    trunc_f_dev += mass * uc.dev;
  };
  auto within_tolerance = [&](long double r, long double st, long double fr, long double fd) {
    if (!(st <= o.tail_tolerance)) return false;  // steps (>= every probability term)
    for (int j = 0; j < K; ++j)
      if (!(r * A_bar[j] <= o.tail_tolerance)) return false;
    for (int k = 0; k < F; ++k)
      if (!(fr * f_range[k] + fd * f_maxabs[k] <= o.tail_tolerance)) return false;
    return true;
  };

  // ---- propagation ----
  const StepFn step = step_function(K);
  const long double step_growth = (1 + rho) * (1 + grow(u, D));  // 1 + Theta_{t+1} / 1 + Theta_t
  const long double gamma_growth = (1 + rho) * (1 + u);          // 1 + Omega_{t+1} / 1 + Omega_t
  const long double sum_growth = 1 + grow(u, static_cast<long double>(N) + 1);  // (1+u)^{N+1}
  const long double phiN = grow(u, static_cast<long double>(N));
  long double theta = e0, omega = 0, w = 1;
  long double theta_last = e0;  // Theta of the last step propagated
  std::vector<long double> ret(K, 0), err(K, 0), abs_terms(K, 0), step_ret(K), step_abs(K);
  long double steps_sum = 0, pruned_mass = 0;
  int steps = 0;
  bool early = false;
  long double stop_mass = 0;                                      // m-bar at the early stop
  const long double prune_share = o.tail_tolerance / (2.0L * H);  // per step, see below

  for (int t = 0; t < H; ++t) {
    // Pruning: mass x < drop at a state is dropped (parked at that state for E[f_k]). The
    // drops of step t cost at most |F| drop * cost <= tail_tolerance / (2 H) for every
    // quantity, so all drops together at most tail_tolerance / 2; their actual cost is
    // accumulated (trunc_*) and added to the bounds.
    const UnitCost uc = unit_cost(H - t, w, omega);
    long double drop = 0;
    long double n_active = 0;  // states visited by this step
    if (o.tail_tolerance > 0)
      for (const auto word : active) n_active += std::popcount(word);
    if (n_active > 0) {
      long double cost = uc.rem * uc.srem;
      for (int j = 0; j < K; ++j) cost = std::max(cost, A_bar[j] * uc.g);
      for (int k = 0; k < F; ++k)
        cost = std::max(cost, uc.srem * f_range[k] + uc.dev * f_maxabs[k]);
      drop = prune_share / (n_active * cost);
      if (!(drop >= 0)) drop = 0;  // (inf * 0 and the like: never drop)
    }
    long double m = 0, dropped = 0;
    std::fill(step_ret.begin(), step_ret.end(), 0.0L);
    std::fill(step_abs.begin(), step_abs.end(), 0.0L);
    step(c, K, prob.data(), RA.data(), d.data(), dn.data(), parked.data(), active, active_next,
         drop, m, step_ret.data(), step_abs.data(), dropped);
    if (dropped > 0) {
      // exact dropped mass <= computed / (1 - Theta_t), its sum rounded by at most phi_N
      const long double exact_dropped = dropped * (1 + phiN) / (1 - theta);
      pruned_mass += exact_dropped;
      trunc_add(exact_dropped, uc);
    }
    if (m == 0) break;  // nothing propagated: every later term is exactly 0
    for (std::size_t i = 0; i < T; ++i) {
      q_term[i] += dn[c.terminals[i]];
      dn[c.terminals[i]] = 0;
    }
    d.swap(dn);
    active.swap(active_next);
    steps_sum += m;
    // 1 + E_t = (1 + Omega_t)(1 + Theta_t)(1 + c_R)(1 + u)^{N+1}
    const long double E = (1 + omega) * (1 + theta) * (1 + cR) * sum_growth - 1;
    const long double G = against_computed(E);
    for (int j = 0; j < K; ++j) {
      const long double X = w * step_ret[j], Z = w * step_abs[j];
      ret[j] += X;
      err[j] += G * Z;
      abs_terms[j] += (1 + 2 * G) * Z;  // >= |X~_t|
    }
    const long double em = (1 + theta) * (1 + phiN) - 1;  // m~_t ~_{em} m_t
    theta_last = theta;
    theta = (1 + theta) * step_growth - 1;
    omega = (1 + omega) * gamma_growth - 1;
    w *= gamma;
    steps = t + 1;

    // Early stop after step t: the exact mass left, m_{t+1} <= sigma m-bar_t, and every later
    // m_u <= M = m-bar_t sigma^{rem + 1} (rem = H - t - 1 steps left).
    if (o.tail_tolerance > 0 && steps < H) {
      const long double m_bar = em < 1 ? m / (1 - em) : kInfL;
      const UnitCost next = unit_cost(H - steps, w, omega);
      // a unit of mass at step t+1 costs next.*: scale by sigma m-bar (>= m_{t+1})
      const long double mass = sigma * m_bar;
      if (within_tolerance(trunc_ret + mass * next.g, trunc_steps + mass * next.rem * next.srem,
                           trunc_f_range + mass * next.srem, trunc_f_dev + mass * next.dev)) {
        trunc_add(mass, next);
        early = true;
        stop_mass = mass;
        break;
      }
    }
  }

  // ---- results and bounds ----
  HorizonValues<double> out;
  out.horizon = H;
  out.steps_computed = steps;
  out.reachable_states = N;
  const long double phi_steps = grow(u, steps);
  long double total = 0, total_err = 0, total_abs = 0;
  double max_bound = 0;
  out.component_return.resize(K);
  out.component_bound.resize(K);
  for (int j = 0; j < K; ++j) {
    const long double e = err[j] + phi_steps * abs_terms[j] + trunc_ret * A_bar[j];
    out.component_return[j] = static_cast<double>(ret[j]);
    out.component_bound[j] = round_up(e + kUnitDouble * std::abs(ret[j]));
    total += ret[j];
    total_err += e;
    total_abs += std::abs(ret[j]);
    max_bound = std::max(max_bound, out.component_bound[j]);
  }
  out.total_return = static_cast<double>(total);
  out.total_bound = round_up(total_err + grow(u, K) * total_abs + kUnitDouble * std::abs(total));
  max_bound = std::max(max_bound, out.total_bound);

  // steps: m~_t ~ (1+Theta_t)(1+u)^N, then `steps` additions
  const long double es = (1 + theta_last) * (1 + grow(u, static_cast<long double>(N) + steps)) - 1;
  out.expected_steps = static_cast<double>(steps_sum);
  out.steps_bound =
      round_up(against_computed(es) * steps_sum + trunc_steps + kUnitDouble * steps_sum);
  max_bound = std::max(max_bound, out.steps_bound);

  // probabilities: the inflow at step t+1 ~_{Theta_{t+1}}, accumulated over steps + 1
  // additions (parked mass likewise, one more addition when added to d at the end)
  const long double eT = (1 + theta) * (1 + grow(u, steps + 2.0L)) - 1;
  out.terminal_probability.assign(S, 0.0);
  long double term_total = 0, prob_bound = 0;
  for (std::size_t i = 0; i < T; ++i) {
    out.terminal_probability[c.global[c.terminals[i]]] = static_cast<double>(q_term[i]);
    prob_bound = std::max(prob_bound,
                          against_computed(eT) * q_term[i] + trunc_prob + kUnitDouble * q_term[i]);
    term_total += q_term[i];
  }
  out.termination_probability = static_cast<double>(term_total);
  const long double eTT = (1 + eT) * (1 + grow(u, static_cast<long double>(T))) - 1;
  prob_bound = std::max(prob_bound,
                        against_computed(eTT) * term_total + trunc_prob + kUnitDouble * term_total);
  out.probability_bound = round_up(prob_bound);
  max_bound = std::max(max_bound, out.probability_bound);

  // final expectations over q~ (terminal: q_term; non-terminal: d~ + parked; all ~_{eT})
  for (int k = 0; k < F; ++k) {
    const auto& f = o.final_state_functions[k];
    long double e = 0, a = 0;
    for (int s = 0; s < N; ++s) {
      const long double q = term_slot[s] >= 0 ? q_term[term_slot[s]] : d[s] + parked[s];
      if (q == 0) continue;
      const long double x = q * f[c.global[s]];
      e += x;
      a += std::abs(x);
    }
    const long double tail = trunc_f_range * f_range[k] + trunc_f_dev * f_maxabs[k];
    const long double rel = phiN + (eT + ef) / (1 - eT);
    const long double b = eT < 1 && phiN < 1 ? rel * a / (1 - phiN) : kInfL;
    out.final_expectation.push_back(static_cast<double>(e));
    out.final_bound.push_back(round_up(b + tail + kUnitDouble * std::abs(e)));
    max_bound = std::max(max_bound, out.final_bound.back());
  }

  Certificate& cert = out.certificate;
  cert.status = SolveStatus::converged;
  cert.accuracy = std::isfinite(max_bound) ? Accuracy::certified_bound : Accuracy::estimated;
  cert.bound = max_bound;
  cert.iterations = steps;
  cert.residual = 0;
  cert.method = "forward propagation (long double)";
  cert.message = std::to_string(N) + " of " + std::to_string(S) + " states reachable, " +
                 std::to_string(steps) + " of " + std::to_string(H) + " steps";
  if (early)
    cert.message += "; early stop: truncation bound <= tail_tolerance " +
                    ScalarTraits<double>::format(o.tail_tolerance) +
                    " (mass left <= " + ScalarTraits<double>::format(round_up(stop_mass)) + ")";
  else if (steps < H)
    cert.message += " (then no mass left)";
  if (pruned_mass > 0)
    cert.message += "; pruned mass <= " + ScalarTraits<double>::format(round_up(pruned_mass));
  if (!std::isfinite(max_bound)) cert.message += "; error envelope >= 1: no certified bound";
  return out;
}

HorizonValues<Rational> evaluate_horizon(const DecomposedMdp<Rational>& mdp,
                                         const std::vector<int>& policy,
                                         const std::vector<std::pair<int, Rational>>& start,
                                         const HorizonOptions& o) {
  o.validate();
  check_inputs(mdp, policy, start);
  check_function_sizes(o.final_state_functions, mdp.num_states(),
                       "HorizonOptions.final_state_functions");
  std::vector<std::vector<Rational>> functions;
  for (const auto& f : o.final_state_functions) {
    functions.emplace_back();
    functions.back().reserve(f.size());
    for (const double x : f) functions.back().push_back(from_double_exact(x));
  }
  return evaluate_rational(mdp, policy, start, o, functions);
}

HorizonValues<Rational> evaluate_horizon(
    const DecomposedMdp<Rational>& mdp, const std::vector<int>& policy,
    const std::vector<std::pair<int, Rational>>& start, const HorizonOptions& o,
    const std::vector<std::vector<Rational>>& final_state_functions) {
  o.validate();
  if (!o.final_state_functions.empty() && !final_state_functions.empty())
    throw InputError(
        "evaluate_horizon: final state functions given twice (HorizonOptions."
        "final_state_functions and the exact argument); give one");
  check_inputs(mdp, policy, start);
  check_function_sizes(final_state_functions, mdp.num_states(),
                       "evaluate_horizon: final_state_functions");
  if (final_state_functions.empty()) return evaluate_horizon(mdp, policy, start, o);
  return evaluate_rational(mdp, policy, start, o, final_state_functions);
}

std::vector<std::pair<int, double>> uniform_start_double(const std::vector<int>& states) {
  if (states.empty()) throw InputError("uniform_start: empty list of states");
  const double p = 1.0 / static_cast<double>(states.size());
  std::vector<std::pair<int, double>> out;
  out.reserve(states.size());
  for (const int s : states) out.emplace_back(s, p);
  return out;
}

std::vector<std::pair<int, Rational>> uniform_start_rational(const std::vector<int>& states) {
  if (states.empty()) throw InputError("uniform_start: empty list of states");
  const Rational p(1, static_cast<unsigned long>(states.size()));
  std::vector<std::pair<int, Rational>> out;
  out.reserve(states.size());
  for (const int s : states) out.emplace_back(s, p);
  return out;
}

}  // namespace qdecomp

#include "qdecomp/solvers/policy_evaluation.hpp"

#include "qdecomp/solvers/parallel.hpp"

#include <flint/fmpq.h>
#include <flint/fmpq_mat.h>
#include <umfpack.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "qdecomp/mdp/graph.hpp"
#include "qdecomp/mdp/option_names.hpp"
#include "qdecomp/solvers/bellman.hpp"

namespace qdecomp {

void EvaluationOptions::validate() const {
  if (!(max_fill_ratio > 0)) throw InputError("EvaluationOptions.max_fill_ratio: must be > 0");
  if (!(max_lu_bytes > 0)) throw InputError("EvaluationOptions.max_lu_bytes: must be > 0");
  if (!(tolerance > 0))
    throw InputError("EvaluationOptions.tolerance: must be > 0, got " + std::to_string(tolerance));
  if (max_iterations < 1) throw InputError("EvaluationOptions.max_iterations: must be >= 1");
  if (exact_max_states < 1) throw InputError("EvaluationOptions.exact_max_states: must be >= 1");
}

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// automatic method (any gamma): chains with at least this many entries are first iterated for
/// at most kIterateFirstSweeps sweeps, and analysed for LU only if that does not certify.
constexpr std::int64_t kIterateFirstEntries = std::int64_t{1} << 17;
constexpr long kIterateFirstSweeps = 64;
/// Jacobi evaluation sweeps are split into blocks of at least this many rows per thread.
constexpr std::int64_t kMinParallelRows = 1 << 13;

/// The non-terminal states, numbered 0..n-1.
struct StateIndex {
  std::vector<int> of_state;  // -1 for terminal
  std::vector<int> state;     // inverse
};

StateIndex index_states(const auto& mdp) {
  StateIndex ix;
  ix.of_state.assign(mdp.num_states(), -1);
  for (int s = 0; s < mdp.num_states(); ++s)
    if (!mdp.is_terminal(s)) {
      ix.of_state[s] = static_cast<int>(ix.state.size());
      ix.state.push_back(s);
    }
  return ix;
}

/// The policy's chain on non-terminal states as CSR rows: P_pi(i, k) (duplicates merged).
struct ChainRows {
  std::vector<std::int64_t> offset;
  std::vector<int> col;
  std::vector<double> prob;
};

ChainRows policy_chain(const DecomposedMdp<double>& mdp, const Policy<double>& policy,
                       const StateIndex& ix) {
  ChainRows c;
  const int n = static_cast<int>(ix.state.size());
  c.offset.assign(n + 1, 0);
  std::vector<std::pair<int, double>> row;
  for (int i = 0; i < n; ++i) {
    const int s = ix.state[i];
    row.clear();
    for (auto k = policy.offset[s]; k < policy.offset[s + 1]; ++k) {
      const auto p = mdp.pair(s, policy.action[k]);
      for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
        const int t = ix.of_state[mdp.next_state(e)];
        if (t >= 0) row.emplace_back(t, policy.probability[k] * mdp.probability(e));
      }
    }
    std::sort(row.begin(), row.end());
    for (std::size_t r = 0; r < row.size(); ++r) {
      if (r > 0 && row[r].first == row[r - 1].first) {
        c.prob.back() += row[r].second;
      } else {
        c.col.push_back(row[r].first);
        c.prob.push_back(row[r].second);
      }
    }
    c.offset[i + 1] = static_cast<std::int64_t>(c.col.size());
  }
  return c;
}

/// b[i * C + c] = sum_a pi(a|s) R_c(s,a).
std::vector<double> policy_rewards(const DecomposedMdp<double>& mdp, const Policy<double>& policy,
                                   const StateIndex& ix, const detail::RewardColumns& rc) {
  const int n = static_cast<int>(ix.state.size()), C = rc.columns;
  std::vector<double> b(static_cast<std::size_t>(n) * C, 0.0);
  for (int i = 0; i < n; ++i) {
    const int s = ix.state[i];
    for (int c = 0; c < C; ++c) {
      long double acc = 0;
      for (auto k = policy.offset[s]; k < policy.offset[s + 1]; ++k)
        acc += policy.probability[k] *
               static_cast<long double>(rc.expected[mdp.pair(s, policy.action[k]) * C + c]);
      b[static_cast<std::size_t>(i) * C + c] = static_cast<double>(acc);
    }
  }
  return b;
}

struct LuOutcome {
  bool used = false;
  bool singular = false;
  std::string note;
};

/// Solves (I - gamma P) X = B column by column with UMFPACK, if the fill-in is acceptable
/// (or forced). X, B row-major n x C.
LuOutcome try_sparse_lu(const ChainRows& chain, double gamma, const std::vector<double>& B, int C,
                        std::vector<double>& X, const EvaluationOptions& opt, bool forced) {
  LuOutcome out;
  const int n = static_cast<int>(chain.offset.size()) - 1;
  // CSC of A = I - gamma P: build the transpose pattern of the CSR rows.
  std::vector<int> Ap(n + 1, 0);
  for (int i = 0; i < n; ++i) {
    bool diag = false;
    for (auto e = chain.offset[i]; e < chain.offset[i + 1]; ++e) {
      Ap[chain.col[e] + 1]++;
      diag = diag || chain.col[e] == i;
    }
    if (!diag) Ap[i + 1]++;
  }
  for (int k = 0; k < n; ++k) Ap[k + 1] += Ap[k];
  std::vector<int> Ai(Ap[n]);
  std::vector<double> Ax(Ap[n]);
  std::vector<int> fill(Ap.begin(), Ap.end() - 1);
  for (int i = 0; i < n; ++i) {  // rows in increasing order => sorted row indices per column
    bool diag = false;
    for (auto e = chain.offset[i]; e < chain.offset[i + 1]; ++e) {
      const int k = chain.col[e];
      double v = -gamma * chain.prob[e];
      if (k == i) {
        v += 1.0;
        diag = true;
      }
      Ai[fill[k]] = i;
      Ax[fill[k]++] = v;
    }
    if (!diag) {
      Ai[fill[i]] = i;
      Ax[fill[i]++] = 1.0;
    }
  }
  // Rows are visited in increasing order, so the row indices within each column are sorted.
  double control[UMFPACK_CONTROL], info[UMFPACK_INFO];
  umfpack_di_defaults(control);
  void* symbolic = nullptr;
  int status = umfpack_di_symbolic(n, n, Ap.data(), Ai.data(), Ax.data(), &symbolic, control, info);
  if (status != UMFPACK_OK) {
    out.note = "UMFPACK symbolic analysis failed (status " + std::to_string(status) + ")";
    if (symbolic) umfpack_di_free_symbolic(&symbolic);
    return out;
  }
  const double lu_nnz = info[UMFPACK_LNZ_ESTIMATE] + info[UMFPACK_UNZ_ESTIMATE];
  const double bytes = info[UMFPACK_NUMERIC_SIZE_ESTIMATE] * info[UMFPACK_SIZE_OF_UNIT];
  const double ratio = lu_nnz / std::max<double>(1.0, Ap[n]);
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "UMFPACK estimate: nnz(L+U) = %.3g, %.2f x nnz(A) = %d, %.3g bytes", lu_nnz, ratio,
                Ap[n], bytes);
  out.note = buf;
  if (!forced && (ratio > opt.max_fill_ratio || bytes > opt.max_lu_bytes)) {
    umfpack_di_free_symbolic(&symbolic);
    out.note += " -> too much fill-in, iterating instead";
    return out;
  }
  void* numeric = nullptr;
  status = umfpack_di_numeric(Ap.data(), Ai.data(), Ax.data(), symbolic, &numeric, control, info);
  umfpack_di_free_symbolic(&symbolic);
  out.used = true;
  if (status == UMFPACK_WARNING_singular_matrix || status != UMFPACK_OK) {
    out.singular = true;
    out.note += "; UMFPACK numeric factorisation status " + std::to_string(status);
    if (numeric) umfpack_di_free_numeric(&numeric);
    return out;
  }
  std::vector<double> bcol(n), xcol(n);
  X.assign(static_cast<std::size_t>(n) * C, 0.0);
  for (int c = 0; c < C; ++c) {
    for (int i = 0; i < n; ++i) bcol[i] = B[static_cast<std::size_t>(i) * C + c];
    status = umfpack_di_solve(UMFPACK_A, Ap.data(), Ai.data(), Ax.data(), xcol.data(), bcol.data(),
                              numeric, control, info);
    if (status != UMFPACK_OK) {
      out.singular = true;
      out.note += "; UMFPACK solve status " + std::to_string(status);
      break;
    }
    for (int i = 0; i < n; ++i) X[static_cast<std::size_t>(i) * C + c] = xcol[i];
  }
  umfpack_di_free_numeric(&numeric);
  return out;
}

/// One Jacobi (gauss_seidel = false) or Gauss-Seidel sweep of X <- B + gamma P X, all columns.
/// Returns max |change| over entries; dmin[c], dmax[c] receive the extremes of the signed
/// change of column c. Gauss-Seidel visits the rows in `order` if it is non-empty (every row
/// once), on one thread (each row reads the rows updated before it); Jacobi rows are computed
/// in blocks on the solver threads (each row from the previous iterate alone, so the blocks give
/// the same values; the statistics are max and min, exact in any order: parallel.hpp).
/// FixedC > 0 is the number of columns known at compile time (1-3: one or two reward columns
/// and the all-ones column), so that the accumulators stay in registers; FixedC = 0 takes it
/// from `columns`. Every variant does the same operations in the same order.
template <int FixedC>
double sweep_columns(const ChainRows& chain, double gamma, const std::vector<double>& B,
                     int columns, std::vector<double>& X, std::vector<double>& scratch,
                     bool gauss_seidel, double* dmin, double* dmax, const std::vector<int>& order) {
  const int C = FixedC > 0 ? FixedC : columns;
  const int n = static_cast<int>(chain.offset.size()) - 1;
  if (!gauss_seidel) scratch.resize(X.size());
  std::vector<double>& target = gauss_seidel ? X : scratch;
  const bool ordered = gauss_seidel && !order.empty();
  struct Stats {
    double change = 0;
    std::vector<double> lo, hi;
    explicit Stats(int columns)
        : lo(static_cast<std::size_t>(columns), kInf),
          hi(static_cast<std::size_t>(columns), -kInf) {}
  };
  // rows [b, e) of the sweep (positions in `order` for an ordered Gauss-Seidel sweep)
  auto rows = [&](std::int64_t b, std::int64_t e, Stats& st) {
    long double fixed[FixedC > 0 ? FixedC : 1];
    std::vector<long double> dynamic(FixedC > 0 ? 0 : static_cast<std::size_t>(C));
    long double* acc = FixedC > 0 ? fixed : dynamic.data();
    for (std::int64_t r = b; r < e; ++r) {
      const int i = ordered ? order[static_cast<std::size_t>(r)] : static_cast<int>(r);
      for (int c = 0; c < C; ++c) acc[c] = 0;
      for (auto k = chain.offset[i]; k < chain.offset[i + 1]; ++k) {
        const double p = chain.prob[k];
        const double* xk = &X[static_cast<std::size_t>(chain.col[k]) * C];
        for (int c = 0; c < C; ++c) acc[c] += p * xk[c];
      }
      for (int c = 0; c < C; ++c) {
        const std::size_t at = static_cast<std::size_t>(i) * C + c;
        const double nv = static_cast<double>(B[at] + gamma * acc[c]);
        const double d = nv - X[at];
        st.change = std::max(st.change, std::abs(d));
        st.lo[c] = std::min(st.lo[c], d);
        st.hi[c] = std::max(st.hi[c], d);
        target[at] = nv;
      }
    }
  };
  Stats all(C);
  if (gauss_seidel) {
    rows(0, n, all);
  } else {
    std::vector<Stats> block(static_cast<std::size_t>(solver_threads()), Stats(C));
    const int used =
        detail::parallel_blocks(n, kMinParallelRows, [&](std::int64_t b, std::int64_t e, int k) {
          rows(b, e, block[static_cast<std::size_t>(k)]);
        });
    for (int k = 0; k < used; ++k) {
      const Stats& st = block[static_cast<std::size_t>(k)];
      all.change = std::max(all.change, st.change);
      for (int c = 0; c < C; ++c) {
        all.lo[c] = std::min(all.lo[c], st.lo[c]);
        all.hi[c] = std::max(all.hi[c], st.hi[c]);
      }
    }
  }
  for (int c = 0; c < C; ++c) {
    dmin[c] = all.lo[c];
    dmax[c] = all.hi[c];
  }
  if (!gauss_seidel) X.swap(scratch);
  return all.change;
}

double sweep(const ChainRows& chain, double gamma, const std::vector<double>& B, int C,
             std::vector<double>& X, std::vector<double>& scratch, bool gauss_seidel, double* dmin,
             double* dmax, const std::vector<int>& order) {
  switch (C) {
    case 1:
      return sweep_columns<1>(chain, gamma, B, C, X, scratch, gauss_seidel, dmin, dmax, order);
    case 2:
      return sweep_columns<2>(chain, gamma, B, C, X, scratch, gauss_seidel, dmin, dmax, order);
    case 3:
      return sweep_columns<3>(chain, gamma, B, C, X, scratch, gauss_seidel, dmin, dmax, order);
    default:
      return sweep_columns<0>(chain, gamma, B, C, X, scratch, gauss_seidel, dmin, dmax, order);
  }
}

struct ColumnCertificate {
  double bound_v = kInf, bound_q = kInf, residual = kInf;
  int worst_state = -1;
};

}  // namespace

namespace detail {

ComponentValues<double> evaluate_columns(const DecomposedMdp<double>& mdp,
                                         const Policy<double>& policy,
                                         const std::vector<std::vector<double>>& weights,
                                         const EvaluationOptions& opt,
                                         const std::vector<double>* warm_start) {
  opt.validate();
  validate_policy(mdp, policy);
  const int S = mdp.num_states(), A = mdp.num_actions(), C = static_cast<int>(weights.size());
  ComponentValues<double> out;
  out.num_states = S;
  out.num_actions = A;
  out.num_components = C;
  Certificate& cert = out.certificate;
  const double gamma = mdp.gamma(), rep = mdp.representation_error();
  if (gamma >= 1.0) {
    std::vector<int> bad = improper_states(mdp, policy);
    if (!bad.empty()) {
      cert =
          improper_certificate(std::move(bad), "the policy does not terminate with probability 1");
      return out;
    }
  }
  const StateIndex ix = index_states(mdp);
  const int n = static_cast<int>(ix.state.size());
  RewardColumns rc = make_reward_columns(mdp, weights);
  // Extra column: the all-ones reward, whose value t = A^{-1} 1 bounds ||A^{-1}||. Not when no
  // row of the policy reaches a terminal state (gamma < 1): then the tighter MacQueen bounds
  // apply and ||A^{-1}||_inf = 1/(1 - gamma) exactly, so the column would add nothing to the
  // certificate (up to rounding, the Porteus bound used is never above tau times the
  // residual); it is not iterated (half the work of a one-component sweep), and tau is
  // 1/(1 - gamma).
  const bool stochastic_chain = gamma < 1 && stochastic_rows(mdp, &policy);
  const bool with_ones = !stochastic_chain;
  RewardColumns ones;
  if (with_ones) {
    ones.columns = 1;
    ones.expected.assign(mdp.num_pairs(), 0.0);
    ones.error.assign(mdp.num_pairs(), 0.0);
    for (std::int64_t p = 0; p < mdp.num_pairs(); ++p)
      if (mdp.row_begin(p) < mdp.row_end(p)) ones.expected[p] = 1.0;
  }
  const int CT = C + (with_ones ? 1 : 0);
  std::vector<double> B(static_cast<std::size_t>(n) * CT, 0.0);
  {
    std::vector<double> b = policy_rewards(mdp, policy, ix, rc);
    for (int i = 0; i < n; ++i) {
      for (int c = 0; c < C; ++c)
        B[static_cast<std::size_t>(i) * CT + c] = b[static_cast<std::size_t>(i) * C + c];
      if (with_ones) B[static_cast<std::size_t>(i) * CT + C] = 1.0;
    }
  }
  const ChainRows chain = policy_chain(mdp, policy, ix);
  std::vector<double> X;
  std::string method_note;
  bool solved = false;

  auto full_vector = [&](int c) {
    std::vector<double> v(S, 0.0);
    for (int i = 0; i < n; ++i) v[ix.state[i]] = X[static_cast<std::size_t>(i) * CT + c];
    return v;
  };
  std::vector<long double> q;
  std::vector<double> eq;
  // Certifies the current X; fills per-column certificates and possibly shifts X (Porteus).
  std::vector<ColumnCertificate> cc(C);
  double tau_seen = kInf;  // the last bound on ||A^{-1}|| (for the message)
  auto certify = [&](bool apply_shift) -> double {
    // tau: bound on ||A^{-1}||_inf from the all-ones column (and 1/(1 - gamma) for gamma < 1).
    double tau = kInf;
    if (with_ones) {
      std::vector<double> t = full_vector(C);
      q_from_v_policy(mdp, ones, 0, t, policy, q, eq);
      ResidualInterval dt = policy_residual(mdp, policy, q, eq, t);
      double tmax = 0;
      for (double x : t) tmax = std::max(tmax, std::abs(x));
      tau = dt.max_abs < 1 ? round_up(tmax / (1.0L - dt.max_abs)) : kInf;
    }
    if (gamma < 1) tau = std::min(tau, round_up(1.0L / (1.0L - gamma_upper(gamma, rep))));
    tau_seen = tau;
    double worst = 0;
    for (int c = 0; c < C; ++c) {
      std::vector<double> v = full_vector(c);
      q_from_v_policy(mdp, rc, c, v, policy, q, eq);
      ResidualInterval d = policy_residual(mdp, policy, q, eq, v);
      double bound_tau = round_up(static_cast<long double>(tau) * d.max_abs);
      double bound = bound_tau;
      long double center = 0;
      if (gamma < 1) {
        Shift sh = porteus_shift(d, gamma, rep, stochastic_chain);
        const double half = round_up((sh.hi - sh.lo) / 2);
        if (half < bound) {
          bound = half;
          center = (sh.hi + sh.lo) / 2;
        }
      }
      if (apply_shift && center != 0) {
        for (int i = 0; i < n; ++i) {
          double& x = X[static_cast<std::size_t>(i) * CT + c];
          x = static_cast<double>(x + center);
        }
      }
      // rounding of the stored V (after the shift)
      double vmax = 0;
      for (int i = 0; i < n; ++i)
        vmax = std::max(vmax, std::abs(X[static_cast<std::size_t>(i) * CT + c]));
      cc[c].bound_v = round_up(bound + (center != 0 ? 2 * kUnitDouble * vmax : 0.0) +
                               static_cast<long double>(std::abs(center)) * 0x1p-60L);
      cc[c].residual = d.max_abs;
      cc[c].worst_state = d.worst_state;
      worst = std::max(worst, cc[c].bound_v);
    }
    return worst;
  };

  long iterations = 0;
  const bool gs = gamma >= 1.0;
  // Every row of the chain stochastic (no mass to terminal states, stochastic_chain):
  // MacQueen's extrapolation V^pi in [TV + gamma/(1-gamma) min(TV - V), TV + gamma/(1-gamma)
  // max(TV - V)] applies, and the iterate is moved to the midpoint before each certification.
  // It only moves the iterate; the certificate is computed a posteriori from the result.
  const bool stochastic = !gs && stochastic_chain;
  std::vector<double> scratch;
  // Gauss-Seidel (gamma = 1) on a large chain: rows in order of distance to termination, so
  // that a row is mostly updated after its successors (only the iteration order changes).
  std::vector<int> order;
  if (gs && static_cast<std::int64_t>(chain.col.size()) >= kIterateFirstEntries &&
      opt.method != LinearMethod::sparse_lu) {
    for (const int s : termination_order(mdp, &policy)) order.push_back(ix.of_state[s]);
  }
  long next_check = 8;
  double certified = kInf;
  bool started = false;
  // Iterates until the certified bound is <= tolerance or `limit` sweeps in total; returns
  // whether the tolerance was certified. Continues from the current X on a second call.
  auto iterate = [&](long limit) -> bool {
    if (!started) {
      started = true;
      if (warm_start && static_cast<int>(warm_start->size()) == S && C == 1) {
        X.assign(static_cast<std::size_t>(n) * CT, 0.0);
        for (int i = 0; i < n; ++i)
          X[static_cast<std::size_t>(i) * CT] = (*warm_start)[ix.state[i]];
      } else {
        X = B;
      }
    }
    std::vector<double> dmin_v(static_cast<std::size_t>(CT)), dmax_v(dmin_v.size());
    double* dmin = dmin_v.data();
    double* dmax = dmax_v.data();
    while (iterations < limit) {
      const double change = sweep(chain, gamma, B, CT, X, scratch, gs, dmin, dmax, order);
      ++iterations;
      if (iterations >= next_check || change == 0) {
        if (stochastic && change != 0) {
          for (int c = 0; c < CT; ++c) {
            if (!std::isfinite(dmin[c]) || !std::isfinite(dmax[c])) continue;
            const double shift = gamma / (1 - gamma) * (dmin[c] + dmax[c]) / 2;
            for (int i = 0; i < n; ++i) X[static_cast<std::size_t>(i) * CT + c] += shift;
          }
        }
        certified = certify(false);
        if (certified <= opt.tolerance) return true;
        if (change == 0) return false;
        next_check = iterations + std::max<long>(8, iterations / 4);
      }
    }
    return false;
  };
  const char* iterative_name = gs ? "Gauss-Seidel iteration" : "Jacobi iteration (Porteus bounds)";

  // automatic, large chain (Jacobi for gamma < 1, ordered Gauss-Seidel for gamma = 1): a short
  // iterative run first. UMFPACK's symbolic analysis
  // alone costs as much as hundreds of sweeps on a chain that fills in badly (random graphs),
  // while a well-mixing chain is certified in a few dozen sweeps.
  if (opt.method == LinearMethod::automatic && n > 0 &&
      static_cast<std::int64_t>(chain.col.size()) >= kIterateFirstEntries) {
    if (iterate(std::min<long>(kIterateFirstSweeps, opt.max_iterations))) {
      solved = true;
      cert.method = iterative_name;
      method_note = "automatic: certified by " + std::to_string(iterations) +
                    " sweeps before any LU analysis";
    }
  }
  if (!solved && opt.method != LinearMethod::iterative && n > 0) {
    LuOutcome lu =
        try_sparse_lu(chain, gamma, B, CT, X, opt, opt.method == LinearMethod::sparse_lu);
    method_note = lu.note;
    if (lu.used && lu.singular) {
      cert.status = SolveStatus::singular;
      cert.accuracy = Accuracy::none;
      cert.method = "sparse LU (UMFPACK)";
      cert.message = lu.note;
      return out;
    }
    if (lu.used) {
      solved = true;
      iterations = 0;
      cert.method = "sparse LU (UMFPACK)";
    }
  }
  if (!solved) {
    cert.method = iterative_name;
    const bool ok = iterate(opt.max_iterations);
    cert.iterations = iterations;
    if (!ok) {
      cert.status = SolveStatus::max_iterations;
      cert.message = "iteration limit " + std::to_string(opt.max_iterations) + " reached";
    }
  } else if (cert.method == iterative_name) {
    cert.iterations = iterations;
  }
  certify(true);
  if (!method_note.empty())
    cert.message = cert.message.empty() ? method_note : cert.message + "; " + method_note;

  // Final values, Q from V, and their bounds.
  out.q.assign(static_cast<std::size_t>(C) * S * A, 0.0);
  out.v.assign(static_cast<std::size_t>(C) * S, 0.0);
  out.component_bound.assign(C, 0.0);
  double bound = 0, residual = 0;
  for (int c = 0; c < C; ++c) {
    std::vector<double> v = full_vector(c);
    q_from_v(mdp, rc, c, v, q, eq);
    double bq = 0;
    for (int s = 0; s < S; ++s) {
      out.v[static_cast<std::size_t>(c) * S + s] = v[s];
      if (mdp.is_terminal(s)) continue;
      for (int a = 0; a < A; ++a) {
        const auto p = mdp.pair(s, a);
        if (mdp.row_begin(p) == mdp.row_end(p)) continue;
        const double qv = static_cast<double>(q[p]);
        out.q[(static_cast<std::size_t>(c) * S + s) * A + a] = qv;
        // Q error: eq (rounding/representation for this V) + gamma * sum P * bound_v + storage
        // rounding
        const long double e = eq[p] +
                              static_cast<long double>(gamma) * (1 + 1e-11L) * cc[c].bound_v +
                              kUnitDouble * std::abs(qv);
        bq = std::max(bq, round_up(e));
      }
    }
    out.component_bound[c] = std::max(cc[c].bound_v, bq);
    bound = std::max(bound, out.component_bound[c]);
    if (cc[c].residual > residual) {
      residual = cc[c].residual;
      cert.worst_state = cc[c].worst_state;
    }
  }
  cert.bound = bound;
  cert.residual = residual;
  cert.accuracy = std::isfinite(bound) ? Accuracy::certified_bound : Accuracy::estimated;
  out.termination_time_bound = tau_seen;
  if (auto over = overflow_check(out.v, out.q, cert.method)) {
    cert = *over;
    out.v.clear();
    out.q.clear();
    out.component_bound.assign(C, kInf);
  }
  return out;
}

std::string evaluation_advice(const ComponentValues<double>& values) {
  const double tau = values.termination_time_bound;
  const OptionNames& o = option_names();
  return o.exact + " (exact rational arithmetic, small models) or a larger " + o.tolerance +
         ": the bound is the residual's rounding and representation error amplified by the "
         "expected "
         "(discounted) time to termination, here " +
         (std::isfinite(tau) ? "at most " + format_bound(tau) + " steps"
                             : std::string("not bounded in double"));
}

ComponentValues<Rational> evaluate_columns(const DecomposedMdp<Rational>& mdp,
                                           const Policy<Rational>& policy,
                                           const std::vector<std::vector<Rational>>& weights,
                                           const EvaluationOptions& opt) {
  opt.validate();
  validate_policy(mdp, policy);
  const int S = mdp.num_states(), A = mdp.num_actions(), K = mdp.num_components();
  const int C = static_cast<int>(weights.size());
  ComponentValues<Rational> out;
  out.num_states = S;
  out.num_actions = A;
  out.num_components = C;
  Certificate& cert = out.certificate;
  cert.method = "exact dense solve (FLINT fmpq_mat_solve)";
  if (mdp.gamma() == 1) {
    std::vector<int> bad = improper_states(mdp, policy);
    if (!bad.empty()) {
      cert =
          improper_certificate(std::move(bad), "the policy does not terminate with probability 1");
      return out;
    }
  }
  const StateIndex ix = index_states(mdp);
  const int n = static_cast<int>(ix.state.size());
  if (n > opt.exact_max_states) {
    cert.status = SolveStatus::too_large;
    cert.accuracy = Accuracy::none;
    cert.message = std::to_string(n) +
                   " non-terminal states exceed EvaluationOptions.exact_max_states = " +
                   std::to_string(opt.exact_max_states);
    return out;
  }
  // Expected reward per pair and column, exactly.
  std::vector<Rational> R(static_cast<std::size_t>(mdp.num_pairs()) * C);
  for (std::int64_t p = 0; p < mdp.num_pairs(); ++p)
    for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e)
      for (int c = 0; c < C; ++c) {
        Rational r = 0;
        for (int j = 0; j < K; ++j)
          if (weights[c][j] != 0) r += weights[c][j] * mdp.reward(e, j);
        R[p * C + c] += mdp.probability(e) * r;
      }
  std::vector<Rational> Vx(static_cast<std::size_t>(n) * C);
  if (n > 0) {
    fmpq_mat_t Am, Bm, Xm;
    fmpq_mat_init(Am, n, n);
    fmpq_mat_init(Bm, n, C);
    fmpq_mat_init(Xm, n, C);
    fmpq_t tmp;
    fmpq_init(tmp);
    std::vector<Rational> row(n);
    for (int i = 0; i < n; ++i) {
      const int s = ix.state[i];
      std::fill(row.begin(), row.end(), Rational(0));
      row[i] = 1;
      for (auto k = policy.offset[s]; k < policy.offset[s + 1]; ++k) {
        const auto p = mdp.pair(s, policy.action[k]);
        for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
          const int t = ix.of_state[mdp.next_state(e)];
          if (t >= 0) row[t] -= mdp.gamma() * policy.probability[k] * mdp.probability(e);
        }
        for (int c = 0; c < C; ++c) {
          Rational bc = policy.probability[k] * R[p * C + c];
          fmpq_set_mpq(tmp, bc.get_mpq_t());
          fmpq_add(fmpq_mat_entry(Bm, i, c), fmpq_mat_entry(Bm, i, c), tmp);
        }
      }
      for (int k = 0; k < n; ++k)
        if (row[k] != 0) fmpq_set_mpq(fmpq_mat_entry(Am, i, k), row[k].get_mpq_t());
    }
    const int ok = fmpq_mat_solve(Xm, Am, Bm);
    if (ok) {
      mpq_t m;
      mpq_init(m);
      for (int i = 0; i < n; ++i)
        for (int c = 0; c < C; ++c) {
          fmpq_get_mpq(m, fmpq_mat_entry(Xm, i, c));
          Vx[static_cast<std::size_t>(i) * C + c] = Rational(m);
        }
      mpq_clear(m);
    }
    fmpq_clear(tmp);
    fmpq_mat_clear(Am);
    fmpq_mat_clear(Bm);
    fmpq_mat_clear(Xm);
    if (!ok) {
      cert.status = SolveStatus::singular;
      cert.accuracy = Accuracy::none;
      cert.message = "I - gamma P_pi is singular";
      return out;
    }
  }
  out.q.assign(static_cast<std::size_t>(C) * S * A, Rational(0));
  out.v.assign(static_cast<std::size_t>(C) * S, Rational(0));
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < C; ++c)
      out.v[static_cast<std::size_t>(c) * S + ix.state[i]] =
          Vx[static_cast<std::size_t>(i) * C + c];
  for (int c = 0; c < C; ++c)
    for (int s = 0; s < S; ++s) {
      if (mdp.is_terminal(s)) continue;
      for (int a = 0; a < A; ++a) {
        const auto p = mdp.pair(s, a);
        if (mdp.row_begin(p) == mdp.row_end(p)) continue;
        Rational acc = R[p * C + c];
        for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e)
          acc += mdp.gamma() * mdp.probability(e) *
                 out.v[static_cast<std::size_t>(c) * S + mdp.next_state(e)];
        out.q[(static_cast<std::size_t>(c) * S + s) * A + a] = acc;
      }
    }
  out.component_bound.assign(C, 0.0);
  cert.status = SolveStatus::converged;
  cert.accuracy = Accuracy::exact;
  cert.bound = 0;
  cert.residual = 0;
  return out;
}

}  // namespace detail

ComponentValues<double> evaluate_policy(const DecomposedMdp<double>& mdp,
                                        const Policy<double>& policy,
                                        const EvaluationOptions& options) {
  ComponentValues<double> out = detail::evaluate_columns(
      mdp, policy, detail::component_weights(mdp.num_components()), options, nullptr);
  // the requested accuracy (policy iteration's own evaluations are judged by solve_optimal)
  require_tolerance(out.certificate, options.tolerance, detail::evaluation_advice(out));
  return out;
}

ComponentValues<Rational> evaluate_policy(const DecomposedMdp<Rational>& mdp,
                                          const Policy<Rational>& policy,
                                          const EvaluationOptions& options) {
  std::vector<std::vector<Rational>> w(mdp.num_components(),
                                       std::vector<Rational>(mdp.num_components(), Rational(0)));
  for (int j = 0; j < mdp.num_components(); ++j) w[j][j] = 1;
  return detail::evaluate_columns(mdp, policy, w, options);
}

}  // namespace qdecomp

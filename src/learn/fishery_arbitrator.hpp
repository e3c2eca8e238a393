#pragma once
/// \file
/// Arbitration over continuous efforts for the fishery learners (paper Section 5.2).
///
/// Decomposed. Boat j reports Q_j(f, a_j, a_-j) (a_-j = sum of the others' efforts); at stock
/// f the arbitrator maximises
///   S(a) = sum_j Q_j(f, a_j, A - a_j),   A = sum_i a_i,   over a in [0,1]^n,
/// whose gradient is dS/da_k = d1 Q_k(f, a_k, A - a_k) + sum_{j != k} d2 Q_j(f, a_j, A - a_j)
/// (d1, d2: derivatives in the second and third argument).
///   maximise_nlopt  NLopt's LD_LBFGS (bound-constrained low-storage BFGS) from every start
///                   of ArbitrationOptions (the grid optimum on grid_start_levels levels, the
///                   warm start, and the symmetric starts when asked or when there is no
///                   grid start); the best point seen by any
///                   evaluation is kept (so a start that NLopt abandons on roundoff still
///                   counts, and the result is never below any start).
///   maximise_grid   the exact maximiser on the effort grid {0, 1/(L-1), ..., 1}^n: for a
///                   fixed grid total T (in units of 1/(L-1)) S is separable,
///                   S = sum_j q_j(m_j, T - m_j) with sum_j m_j = T, so a dynamic programme
///                   over the boats (best partial sums) is exact; every T = 0..n(L-1) is tried.
///                   Cost O(n^3 L^3) additions (partial totals that cannot reach T are
///                   skipped) plus the n tables of L ((n-1)(L-1)+1) values of Q_j, each two
///                   matrix products (Slice::grid_values).
/// Ties are broken towards the first found (NLopt: the earlier start; grid: lower T, then lower
/// m_j for the first boats), so results are deterministic.
///
/// Boat j's own maximum (local Q's target, eq. 2: max over the joint action of Q_j):
///   max over a_j in [0,1], b in [0, n-1] of Q_j(f, a_j, b) (every b is some profile of the
///   others' efforts). own_max_grid: over the grid (b in units of 1/(L-1)); own_max_nlopt: the
///   best of the RBF's centre grid (plus the box corners), polished by LD_LBFGS.
///
/// Monolithic. Q(f, a) of one network: maximise over a in [0,1]^n with LD_LBFGS from the
/// starts (maximise_network_nlopt) or over the grid by enumeration when L^n <= 10^6
/// (maximise_network_grid; a check only).
#include <functional>
#include <vector>

#include "qdecomp/approx/mlp.hpp"
#include "qdecomp/approx/rbf.hpp"

namespace qdecomp::learn {

struct ArbitrationOptions {
  /// Start points of the continuous search: every boat at each of these efforts. The
  /// monolithic search always uses them (plus the warm start); the decomposed one only when it
  /// has no grid start, or when symmetric_with_grid is set.
  std::vector<double> symmetric_starts{0.0, 0.5, 1.0};
  /// Decomposed only: start from the exact optimum on this many effort levels
  /// (maximise_grid), so that the result is never below that grid's optimum. -1 (default) =
  /// automatic: the largest L in [3, 11] whose grid table has at most 2000 entries,
  /// n L ((n - 1)(L - 1) + 1) <= 2000 (L = 11 for n = 2, 5 for n = 10); 0 = no grid start.
  int grid_start_levels = -1;
  /// Decomposed only: run the symmetric starts as well as the grid start (off: measured on the
  /// paper world, the polished 5-level grid optimum alone ends below the 11-level grid less
  /// often than the symmetric starts plus the 3-level grid did; docs/worlds/fishery.md).
  bool symmetric_with_grid = false;
  /// grid_start_levels resolved for n boats.
  int grid_start_for(int boats) const;
  double xtol = 1e-5;         ///< NLopt's relative x tolerance
  int max_evaluations = 200;  ///< per start
};

struct Arbitration {
  std::vector<double> efforts;
  double value = 0;
  int evaluations = 0;
};

/// One boat's Q_j at the decision's stock, as a function of (a_j, a_-j).
using BoatSlice = approx::NormalizedRbf3::Slice;

/// S(a) and its gradient (size n) for the slices of the n boats.
double decomposed_objective(const std::vector<BoatSlice>& boats, const double* a, double* grad);

Arbitration maximise_nlopt(const std::vector<BoatSlice>& boats, const ArbitrationOptions& options,
                           const std::vector<double>& warm_start = {});
Arbitration maximise_grid(const std::vector<BoatSlice>& boats, int levels);

/// max over a_j in [0,1], b in [0, others] of Q_j(a_j, b); efforts = {a_j, b}.
Arbitration own_max_nlopt(const BoatSlice& boat, double others, const ArbitrationOptions& options);
Arbitration own_max_grid(const BoatSlice& boat, int others, int levels);

/// Q(f, a) over a in [0,1]^n for the network with inputs (f, a_1..a_n).
Arbitration maximise_network_nlopt(const approx::SigmoidNetwork& net, double stock, int boats,
                                   const ArbitrationOptions& options,
                                   const std::vector<double>& warm_start = {});
Arbitration maximise_network_grid(const approx::SigmoidNetwork& net, double stock, int boats,
                                  int levels);

}  // namespace qdecomp::learn

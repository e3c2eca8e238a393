#pragma once
/// \file
/// Bellman operators in double with rigorous error intervals, shared by every double solver.
///
/// Reward columns. A solver works on one or more reward columns c, each a weighted sum of the
/// model's components, r_c = sum_j w_cj r_j (the total reward: all w = 1; component j: e_j).
/// For every pair p = (s,a) we precompute the expected immediate reward
///     R_c(p) = sum_{s'} P(s'|p) r_c(p, s')
/// in long double, store it rounded to double, and keep an upper bound err_R(p) on
/// |stored R_c(p) - exact R_c(p)|, where *exact* refers to the exact model the double model was
/// converted from (its representation_error() is the relative rounding of each number).
///
/// Q from V. Q_c(p) = R_c(p) + gamma sum_{s'} P(s'|p) V(s'), evaluated in long double. The
/// interval [Q - eQ, Q + eQ] contains the exact model's Q for the *given* V, with
///     eQ(p) = err_R(p) + (n_p + 3) u_L (|R| + gamma sum P |V|) + 3 rep gamma sum P |V|,
/// u_L = 2^-63 (x87 long double unit roundoff, doubled for safety), rep = representation error
/// (the product gamma*P of two rounded numbers has relative error <= 2 rep + rep^2 < 3 rep).
///
/// Residual intervals. For an operator T (a fixed policy, or the max over actions) the
/// interval d(s) = [lo, hi] contains (T_exact V - V)(s). From it:
///  - gamma < 1 (Porteus / MacQueen bounds, valid for substochastic rows): with
///        c_hi = max(d_hi)/(1-gamma') if max(d_hi) >= 0 else max(d_hi),
///        c_lo = min(d_lo)/(1-gamma') if min(d_lo) <= 0 else min(d_lo),
///    the fixed point lies in [V + c_lo, V + c_hi] (gamma' = gamma (1 + 2 rep), rounded up).
///    Proof: U = V + c_hi 1 satisfies T U <= V + d_hi + gamma c_hi P1 <= U, and T is monotone
///    and a contraction, so its fixed point is <= U; symmetrically for the lower bound.
///  - any gamma, fixed proper policy: V - V^pi = -A^{-1} d with A = I - gamma P_pi an
///    M-matrix, so ||V - V^pi|| <= tau max|d|, tau = ||A^{-1} 1||_inf the largest expected
///    (discounted) time to termination, bounded a posteriori from an approximate t ~ A^{-1} 1:
///    tau <= ||t|| / (1 - ||1 - A t||) when ||1 - A t|| < 1 (since A^{-1} >= 0).
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/policy.hpp"

namespace qdecomp::detail {

inline constexpr long double kUnitLongDouble = 0x1p-63L;
inline constexpr double kUnitDouble = 0x1p-53;

/// Rounds a non-negative bound up by a relative margin covering the rounding of bound arithmetic.
inline double round_up(long double x) {
  if (!(x >= 0)) return std::numeric_limits<double>::infinity();
  double d = static_cast<double>(x * (1.0L + 0x1p-40L));
  // std::nextafter(d, +inf) for d in [0, inf), inline: the next bit pattern.
  if (d < std::numeric_limits<double>::infinity())
    d = std::bit_cast<double>(std::bit_cast<std::uint64_t>(d) + 1);
  return d;
}

/// Per-pair expected rewards for a set of reward columns, with error bounds.
struct RewardColumns {
  int columns = 0;
  std::vector<double> expected;  ///< [pair * columns + c]
  std::vector<double> error;     ///< [pair * columns + c] bound on |expected - exact|
};

/// weights[c][j]: column c = sum_j weights[c][j] r_j.
RewardColumns make_reward_columns(const DecomposedMdp<double>& mdp,
                                  const std::vector<std::vector<double>>& weights);

/// Columns for "the total reward" and "each component".
std::vector<std::vector<double>> total_weights(int components);
std::vector<std::vector<double>> component_weights(int components);
std::vector<double> single_component_weights(int components, int j);

/// Q-values of one column for a value vector V (size S, terminal entries 0): q[pair], eq[pair]
/// (error bound, see file comment). Unavailable pairs get q = -inf, eq = 0.
void q_from_v(const DecomposedMdp<double>& mdp, const RewardColumns& rc, int column,
              const std::vector<double>& v, std::vector<long double>& q, std::vector<double>& eq);

/// The same for the pairs (s, a) of `policy` only (all that policy_residual reads); the other
/// entries of q and eq are left unspecified. Same values as q_from_v at those pairs.
void q_from_v_policy(const DecomposedMdp<double>& mdp, const RewardColumns& rc, int column,
                     const std::vector<double>& v, const Policy<double>& policy,
                     std::vector<long double>& q, std::vector<double>& eq);

/// A residual interval per state.
struct ResidualInterval {
  std::vector<long double> lo, hi;  ///< size S; 0 at terminal states
  std::vector<char> active;         ///< 1 at non-terminal states (terminal ones are exactly 0)
  double max_abs = 0;               ///< max |d| over states (upper bound)
  int worst_state = -1;
};

/// d = T_pi V - V for a (stochastic) policy.
ResidualInterval policy_residual(const DecomposedMdp<double>& mdp, const Policy<double>& policy,
                                 const std::vector<long double>& q, const std::vector<double>& eq,
                                 const std::vector<double>& v);
/// d = T* V - V (max over available actions).
ResidualInterval optimal_residual(const DecomposedMdp<double>& mdp,
                                  const std::vector<long double>& q, const std::vector<double>& eq,
                                  const std::vector<double>& v);

/// One value-iteration sweep of the optimality operator in double, the solvers' hot loop:
///   out[s] = max_{a available} ( R(s,a) + gamma sum_{s'} P(s'|s,a) in[s'] ),  out = 0 at
/// terminal states, with R = rc.expected[p * rc.columns + column]; `in` and `out` are distinct
/// arrays (Jacobi; the in-place sweep is gauss_seidel_sweep below). Returns min, max and max
/// |.| of out[s] - in[s] over non-terminal states. No error bounds: this only drives the
/// iteration; certification recomputes the residual with q_from_v / optimal_residual.
struct SweepStats {
  double dmin, dmax, dabs;
};
SweepStats bellman_max_sweep(const DecomposedMdp<double>& mdp, const RewardColumns& rc, int column,
                             const double* in, double* out);

/// Value iteration's in-place sweep (the Gauss-Seidel and topological schemes, optimal.hpp):
/// every non-terminal state in index order, or those listed in `order` (non-terminal states,
/// each once; then terminal entries of v must be 0), each updated from the current v. With gamma <
/// 1 the update solves the state's self-loop exactly, v(s) = max_a (R(s,a) + gamma sum_{s' != s}
/// P(s'|s,a) v(s')) / (1 - gamma P(s|s,a)) (the solution of the state's own equation given the
/// others, so the fixed point is V*; a state that mostly stays put converges in one update instead
/// of at rate gamma P(s|s,a)); with gamma = 1 the plain update. Statistics of v_new - v_old.
SweepStats gauss_seidel_sweep(const DecomposedMdp<double>& mdp, const RewardColumns& rc, int column,
                              double* v, const std::vector<int>* order = nullptr);

/// The non-terminal states ordered by their distance to the terminal set: the least number of
/// steps after which a terminal state has positive probability, under `policy` (or under some
/// action at every step if policy is null); states that cannot reach a terminal state come
/// last. Within a distance, in order of discovery. A Gauss-Seidel sweep in this order updates a
/// state after (most of) its successors, close to back substitution on a chain that mostly moves
/// toward termination. Only an iteration order: no result depends on it beyond rounding.
std::vector<int> termination_order(const DecomposedMdp<double>& mdp, const Policy<double>* policy);

/// Whether pairs p and q have identical rows: the same next states, probabilities and rewards
/// of every component, entry by entry (rows are sorted by next state without duplicates, so
/// this is equality of the transition-and-reward distributions of the model). Then
/// Q_j^mu(p) = Q_j^mu(q) for every policy mu and component j of this model; for a double model
/// converted from an exact one, of the exact model up to identical_row_gap.
template <class Scalar>
bool identical_rows(const DecomposedMdp<Scalar>& mdp, std::int64_t p, std::int64_t q) {
  const std::int64_t bp = mdp.row_begin(p), ep = mdp.row_end(p), bq = mdp.row_begin(q);
  if (ep - bp != mdp.row_end(q) - bq) return false;
  const int K = mdp.num_components();
  for (std::int64_t i = 0; i < ep - bp; ++i) {
    if (mdp.next_state(bp + i) != mdp.next_state(bq + i) ||
        mdp.probability(bp + i) != mdp.probability(bq + i))
      return false;
    for (int j = 0; j < K; ++j)
      if (mdp.reward(bp + i, j) != mdp.reward(bq + i, j)) return false;
  }
  return true;
}

/// For a pair p whose row is identical (identical_rows) to that of another pair q: an upper
/// bound on |Q_exact(p) - Q_exact(q)| in the *exact* model, for the reward column
/// sum_j w[j] r_j and any value vector U with |U - v| <= v_err at non-terminal states (U = 0 at
/// terminal ones). The exact rows may differ because each of their numbers was rounded
/// separately: with exact p = p^(1 + d), r_j = r^_j(1 + e_j), |d|, |e_j| <= rep,
///   |Q(p) - Q(q)| <= sum_i p^_i [ 4 rep sum_j |w_j r^_ij| + 2 rep gamma (1 + rep)(|v_i| + v_err)
///   ].
/// Exactly 0 when representation_error() == 0 (the rows are then identical in the model).
double identical_row_gap(const DecomposedMdp<double>& mdp, std::int64_t p,
                         const std::vector<double>& w, const double* v, double v_err);

/// A certified upper bound on the expected number of visits to the `marked` states (every
/// non-terminal state if `marked` is empty: the expected number of steps to termination),
/// simultaneously for every stationary policy that chooses its action at s from allowed[s]
/// (non-empty at every non-terminal state). With the per-state cost c = 1 on marked states and
/// c = kVisitsFloor (2^-20) on the others, `visits` satisfies (exact model)
///   visits(s) >= c(s) + max_{a in allowed[s]} sum_{s' non-terminal} P(s'|s,a) visits(s'),
/// a supersolution of the maximal expected-cost problem; then for each such policy mu,
/// visits >= N_mu c >= N_mu 1_marked (iterate visits >= c + P_mu visits; P_mu^n visits >= 0),
/// and, as c > 0, every such policy is proper (N_mu 1 <= visits / kVisitsFloor).
/// Found by Gauss-Seidel sweeps Z <- c + max_a P_a Z from Z = 0 (in order of distance to
/// termination, on a copy of the allowed rows), at most max_sweeps, until the largest change
/// is <= 1e-4 kVisitsFloor (or 1e-15 max Z); then m = min_s (Z(s) - max_a P_a Z(s)) / c(s) is
/// bounded from below with rounding and representation error, and if m > 0, visits = Z / m
/// (rounded up) is the supersolution ((Z - P_a Z) / m >= c). `proven` is false if m <= 0 (not
/// converged, or some allowed policy is improper).
inline constexpr double kVisitsFloor = 0x1p-20;
struct VisitsBound {
  bool proven = false;
  std::vector<double> visits;  ///< per state (0 at terminal states); empty unless proven
  double max = std::numeric_limits<double>::infinity();
  long sweeps = 0;
};
VisitsBound expected_visits_bound(const DecomposedMdp<double>& mdp,
                                  const std::vector<std::vector<int>>& allowed,
                                  const std::vector<char>& marked, long max_sweeps = 2000);

/// gamma < 1: a certified upper bound on the expected *discounted* visits to the `marked`
/// states, sum_k gamma^k P(s_k marked), of every policy choosing from allowed[s]: the smaller of
/// 1/(1 - gamma') and max Z for a certified supersolution Z >= c + gamma' max_{a in allowed}
/// P_a Z (c = 1 on marked states, kVisitsFloor elsewhere; gamma' = gamma rounded up by the
/// representation error). Then N c <= Z for N = (I - gamma P_mu)^{-1} of each such mu (iterate
/// Z >= c + gamma P_mu Z). Z comes from Gauss-Seidel sweeps from 0 until the largest change d
/// satisfies d/(1 - gamma) <= 1e-3 max(Z), shifted up by 2 d/(1 - gamma) (then Z - gamma P Z >=
/// c - d + 2d, a supersolution up to rounding, which the check m = min (Z - gamma' P Z)/c > 0
/// decides: the bound is max Z / m). When few states are marked and rarely revisited this is
/// far below 1/(1 - gamma): the tie gap of Q*_j shrinks by that factor.
double discounted_visits_bound(const DecomposedMdp<double>& mdp,
                               const std::vector<std::vector<int>>& allowed,
                               const std::vector<char>& marked, long max_sweeps = 5000);

/// Porteus shift interval [c_lo, c_hi] (gamma < 1), see file comment.
///
/// With `stochastic_rows` (every row of the operator puts all its mass on non-terminal states,
/// a structural fact of the exact model: stochastic_rows()), the tighter MacQueen bounds hold
/// whatever the signs: T(V + c1) = TV + gamma c1 exactly, so U = V + c_hi 1 with
/// c_hi = max(d_hi)/(1 - gamma) satisfies T U <= U, and V + c_lo 1 with c_lo = min(d_lo)/(1 -
/// gamma) satisfies T L >= L; gamma is replaced by its upper or lower bound, whichever makes the
/// shift safe (for c >= 0 a larger gamma enlarges c, for c < 0 a smaller one). The width is then
/// span(d)/(1 - gamma) instead of (max d_hi / (1 - gamma) - min(0, ...)), which matters when
/// every d has the same sign (a self-loop: the substochastic bound keeps a factor 1/(1 - gamma)).
struct Shift {
  long double lo, hi;
};
Shift porteus_shift(const ResidualInterval& d, double gamma, double representation_error,
                    bool stochastic_rows = false);

/// Whether every row used by the operator avoids terminal states (all successors
/// non-terminal): of the policy's pairs if `policy` is given, else of every available pair.
bool stochastic_rows(const DecomposedMdp<double>& mdp, const Policy<double>* policy);

/// Gamma rounded up (gamma_upper) or down (gamma_lower) to cover the representation error.
double gamma_upper(double gamma, double representation_error);
double gamma_lower(double gamma, double representation_error);

}  // namespace qdecomp::detail

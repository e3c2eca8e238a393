#pragma once
/// \file
/// Exact policy evaluation per reward component (paper Section 2):
///
///   Q_j^pi(s,a) = sum_{s'} P(s'|s,a) [ r_j(s,a,s') + gamma V_j^pi(s') ],
///   V_j^pi(s)   = sum_a pi(a|s) Q_j^pi(s,a),      V_j^pi(terminal) = 0,
///
/// i.e. (I - gamma P_pi) V_j = r_{pi,j} over the non-terminal states, one linear system with K
/// right-hand sides (one factorisation serves all components). sum_j Q_j^pi = Q^pi.
///
/// Methods (double): sparse LU (UMFPACK) or an iterative method (Jacobi for gamma < 1,
/// Gauss-Seidel for gamma = 1); `automatic` asks UMFPACK's symbolic analysis for the size of
/// the LU factors and iterates when the fill-in is too large (random sparse graphs fill in
/// badly). Whatever the method, the result is certified a posteriori from the Bellman residual
/// (see solvers/bellman.hpp): the bound covers the solve, the rounding of every operation, and
/// the rounding of the model itself when it was converted from an exact model.
/// Rational: a dense exact solve with FLINT (fmpq_mat_solve); values exact.
///
/// gamma = 1: the policy must be proper (termination with probability 1 from every state);
/// this is checked on the graph first, and an improper policy yields status improper_policy,
/// the offending states, and no values.
#include <limits>
#include <string>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/policy.hpp"
#include "qdecomp/solvers/certificate.hpp"

namespace qdecomp {

enum class LinearMethod { automatic, sparse_lu, iterative };

struct EvaluationOptions {
  /// Double only; rational models are always solved exactly.
  LinearMethod method = LinearMethod::automatic;
  /// automatic: sparse LU only if UMFPACK's estimate of nnz(L+U) is at most this many times
  /// nnz(I - gamma P_pi) ...
  double max_fill_ratio = 30.0;
  /// ... and the estimated numeric factorisation fits in this many bytes.
  double max_lu_bytes = 4e9;
  /// iterative: target certified bound (absolute). The iteration stops at the first check
  /// whose certified bound is <= tolerance.
  double tolerance = 1e-9;
  long max_iterations = 200000;
  /// Rational: refuse (status too_large) above this many non-terminal states (dense solve).
  int exact_max_states = 400;

  /// Throws InputError naming the bad field.
  void validate() const;
};

/// Per-component values of one policy. Layout: q[(j*S + s)*A + a], v[j*S + s]; terminal
/// states and unavailable actions hold 0 (check mdp.is_available).
template <class Scalar>
struct ComponentValues {
  int num_states = 0, num_actions = 0, num_components = 0;
  std::vector<Scalar> q, v;
  /// Certified bound per component (double; 0 for exact), each <= certificate.bound.
  std::vector<double> component_bound;
  /// Double: the certified bound tau >= ||(I - gamma P_pi)^{-1}||_inf (the largest expected,
  /// discounted, time to termination) used by the certificate; infinity if none was proven.
  double termination_time_bound = std::numeric_limits<double>::infinity();
  Certificate certificate;

  const Scalar& Q(int j, int s, int a) const {
    return q[(static_cast<std::size_t>(j) * num_states + s) * num_actions + a];
  }
  const Scalar& V(int j, int s) const { return v[static_cast<std::size_t>(j) * num_states + s]; }
  Scalar total_q(int s, int a) const {
    Scalar t(0);
    for (int j = 0; j < num_components; ++j) t += Q(j, s, a);
    return t;
  }
  Scalar total_v(int s) const {
    Scalar t(0);
    for (int j = 0; j < num_components; ++j) t += V(j, s);
    return t;
  }
};

/// Q_j^pi and V_j^pi for every component.
ComponentValues<double> evaluate_policy(const DecomposedMdp<double>& mdp,
                                        const Policy<double>& policy,
                                        const EvaluationOptions& options = {});
ComponentValues<Rational> evaluate_policy(const DecomposedMdp<Rational>& mdp,
                                          const Policy<Rational>& policy,
                                          const EvaluationOptions& options = {});

namespace detail {
/// Evaluation of arbitrary reward columns (weights[c][j], see bellman.hpp); the result's
/// "components" are the columns. Used by the optimisers with a single column.
ComponentValues<double> evaluate_columns(const DecomposedMdp<double>& mdp,
                                         const Policy<double>& policy,
                                         const std::vector<std::vector<double>>& weights,
                                         const EvaluationOptions& options,
                                         const std::vector<double>* warm_start);
ComponentValues<Rational> evaluate_columns(const DecomposedMdp<Rational>& mdp,
                                           const Policy<Rational>& policy,
                                           const std::vector<std::vector<Rational>>& weights,
                                           const EvaluationOptions& options);
/// What to do when an evaluation misses its tolerance (the message of require_tolerance).
std::string evaluation_advice(const ComponentValues<double>& values);
}  // namespace detail

}  // namespace qdecomp

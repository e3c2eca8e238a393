#pragma once
/// \file
/// The exact limit of linear TD / Sarsa(0) evaluation (issue 27, section 3): with features
/// phi(s, a) in R^F and a fixed policy pi, linear Sarsa(0) with decreasing step sizes,
///   theta_j += alpha (r_j + gamma phi(s', a')^T theta_j - phi(s, a)^T theta_j) phi(s, a),
/// a' ~ pi(.|s') (0 at terminal s'), samples the pairs (s, a) from a distribution D and
/// converges to the projected fixed point (Tsitsiklis & Van Roy 1997)
///   Phi theta_j = Pi_D T^pi_j (Phi theta_j),  i.e.  A theta_j = b_j,
///   A   = Phi^T D (Phi - gamma P_pi Phi),     b_j = Phi^T D r_j,
/// where Phi is the (pairs x F) feature matrix, D = diag(d) the pair weights, (P_pi Phi)(s,a) =
/// sum_{s'} P(s'|s,a) sum_{a'} pi(a'|s') phi(s', a') and r_j(s,a) the expected reward. The
/// fixed point is unique when A is nonsingular; for D the on-policy distribution A is positive
/// definite on the span of the visited pairs' features (the projected Bellman operator is then
/// a gamma-contraction in the D-norm), so a singular A means features that the visited pairs
/// do not determine (e.g. features of actions a deterministic pi never takes: evaluate an
/// exploring policy instead, `epsilon_soft`).
///
/// D (TdWeighting): d(s, a) = rho(s) pi(a|s), rho from the start distribution mu_0 (uniform on
/// the start states) and the policy's chain P_pi over the non-terminal states reachable from
/// them:
///   visits      rho = mu_0^T (I - P_pi)^{-1}: the expected number of visits per episode, the
///               sampling distribution of episodic TD with restarts from mu_0 (requires pi to
///               terminate with probability 1 from the start states);
///   discounted  rho = mu_0^T (I - gamma P_pi)^{-1}: the discounted occupancy (gamma < 1, or
///               a proper pi).
///
/// Reported beside theta: Q_j^pi (exact evaluation of pi), the TD estimate Phi theta_j, the
/// best D-norm approximation Pi_D Q_j^pi = Phi w_j, w_j = (Phi^T D Phi)^{-1} Phi^T D Q_j^pi,
/// and per component the distances in the normalised D-norm ||x||_D = sqrt(sum_p d_p x_p^2 /
/// sum_p d_p) and as a max over the pairs with d_p / sum d >= 1e-3: the TD bias ||Phi theta_j -
/// Q_j^pi|| and the projection floor ||Pi_D Q_j^pi - Q_j^pi|| (TD's fixed point is within
/// 1/sqrt(1 - gamma^2) of the floor in the D-norm when D is on-policy, Tsitsiklis & Van Roy
/// Thm. 1; for other tables, e.g. Q*_j and Q~_j, see projection_distance).
///
/// Arithmetic: rationals are exact (FLINT dense solves); double solves with Eigen's full-pivot
/// LU and reports the residual max_j ||A theta_j - b_j||_inf with accuracy `estimated` (no
/// bound on theta's error is proven yet).
#include <string>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/policy.hpp"
#include "qdecomp/solvers/certificate.hpp"
#include "qdecomp/solvers/policy_evaluation.hpp"

namespace qdecomp {

/// phi(s, a) for the available pairs of the non-terminal states: values[p * F + f] for pair p
/// = mdp.pair(s, a) (rows of other pairs unused, 0).
template <class Scalar>
struct FeatureMatrix {
  int num_features = 0;
  std::vector<std::string> names;  ///< F names (or empty)
  std::vector<Scalar> values;
  const Scalar& at(std::int64_t pair, int f) const { return values[pair * num_features + f]; }
};

enum class TdWeighting { visits, discounted };
/// "visits" or "discounted".
const char* td_weighting_name(TdWeighting w);

struct TdFixedPointOptions {
  TdWeighting weighting = TdWeighting::visits;
  std::vector<int> start_states;  ///< mu_0 uniform on them; empty = every non-terminal state
  EvaluationOptions evaluation;   ///< for Q_j^pi
};

/// Distances of Phi x from a table Q in the normalised D-norm and as a max over the pairs
/// with d_p / sum d >= 1e-3 (double even in rationals: square roots).
struct WeightedDistance {
  double rms = 0, max = 0;
};

template <class Scalar>
struct TdFixedPoint {
  int num_features = 0, num_components = 0;
  std::string weighting;
  std::vector<Scalar> state_weight;        ///< rho(s), 0 off the reachable non-terminal states
  std::vector<Scalar> pair_weight;         ///< d(p) = rho(s) pi(a|s), [pair]
  std::vector<Scalar> theta;               ///< theta_j, [j * F + f]
  std::vector<Scalar> q_td;                ///< Phi theta_j, [j * pairs + p]
  std::vector<Scalar> q_projection;        ///< Pi_D Q_j^pi, [j * pairs + p]
  std::vector<Scalar> projection_weights;  ///< w_j with Phi w_j = Pi_D Q_j^pi, [j * F + f]
  ComponentValues<Scalar> policy_values;   ///< Q_j^pi, V_j^pi
  std::vector<WeightedDistance> td_bias;   ///< ||Phi theta_j - Q_j^pi||, per j
  std::vector<WeightedDistance> floor;     ///< ||Pi_D Q_j^pi - Q_j^pi||, per j
  double residual = 0;  ///< double: max_j ||A theta_j - b_j||_inf (0 in rationals)
  /// converged (values; exact in rationals, estimated in double), improper_policy (visits
  /// weighting and pi does not terminate), singular (A or Phi^T D Phi), or that of the
  /// evaluation of pi; message says which.
  Certificate certificate;
};

TdFixedPoint<Rational> td_fixed_point(const DecomposedMdp<Rational>& mdp,
                                      const Policy<Rational>& policy,
                                      const FeatureMatrix<Rational>& features,
                                      const TdFixedPointOptions& options = {});
TdFixedPoint<double> td_fixed_point(const DecomposedMdp<double>& mdp, const Policy<double>& policy,
                                    const FeatureMatrix<double>& features,
                                    const TdFixedPointOptions& options = {});

/// ||Pi_D Q - Q|| for a table Q (q[j * pairs + p] per component, e.g. Q*_j or Q~_j read from
/// OptimalValues / ComponentValues), with the pair weights of a TdFixedPoint: the best any
/// weight vector can do in the D-norm. One distance per component.
template <class Scalar>
std::vector<WeightedDistance> projection_distance(const DecomposedMdp<Scalar>& mdp,
                                                  const FeatureMatrix<Scalar>& features,
                                                  const std::vector<Scalar>& pair_weight,
                                                  const std::vector<Scalar>& q, int components);

/// The projection floors ||Pi_D Q - Q|| of the references, per component, with the pair weights
/// of a TdFixedPoint: `optimal` for Q*_j (local Sarsa's limit), `selfish` for Q~_j (local Q's);
/// each empty when its solver has no values (e.g. gamma = 1 without a proper optimum).
struct ReferenceFloors {
  std::vector<WeightedDistance> optimal, selfish;
};
ReferenceFloors reference_floors(const DecomposedMdp<Rational>& mdp,
                                 const FeatureMatrix<Rational>& features,
                                 const std::vector<Rational>& pair_weight);

/// pi* (`optimal`, the lowest-index tie rule) or pi~ = argmax_a sum_j Q~_j of the model as a
/// deterministic policy, and its description in *description; InputError when the solver
/// gives no such policy (its certificate's message).
Policy<Rational> reference_policy(const DecomposedMdp<Rational>& mdp, bool optimal,
                                  std::string* description = nullptr);

/// pi_eps(a|s) = (1 - epsilon) pi(a|s) + epsilon / |A(s)| (the exploring policy a learner
/// with epsilon-greedy behaviour around pi evaluates); epsilon in [0, 1].
template <class Scalar>
Policy<Scalar> epsilon_soft(const DecomposedMdp<Scalar>& mdp, const Policy<Scalar>& policy,
                            const Scalar& epsilon);

}  // namespace qdecomp

#include "qdecomp/solvers/td_fixed_point.hpp"

#include <flint/fmpq_mat.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/scalar.hpp"
#include "qdecomp/solvers/components.hpp"

namespace qdecomp {

const char* td_weighting_name(TdWeighting w) {
  return w == TdWeighting::visits ? "visits" : "discounted";
}

namespace {

/// X = A^{-1} B for a dense n x n A and n x m B (row-major); false if A is singular.
bool dense_solve(int n, int m, const std::vector<Rational>& A, const std::vector<Rational>& B,
                 std::vector<Rational>& X) {
  fmpq_mat_t Am, Bm, Xm;
  fmpq_mat_init(Am, n, n);
  fmpq_mat_init(Bm, n, m);
  fmpq_mat_init(Xm, n, m);
  for (int i = 0; i < n; ++i) {
    for (int k = 0; k < n; ++k)
      if (A[static_cast<std::size_t>(i) * n + k] != 0)
        fmpq_set_mpq(fmpq_mat_entry(Am, i, k), A[static_cast<std::size_t>(i) * n + k].get_mpq_t());
    for (int c = 0; c < m; ++c)
      if (B[static_cast<std::size_t>(i) * m + c] != 0)
        fmpq_set_mpq(fmpq_mat_entry(Bm, i, c), B[static_cast<std::size_t>(i) * m + c].get_mpq_t());
  }
  const int ok = n == 0 ? 1 : fmpq_mat_solve(Xm, Am, Bm);
  if (ok) {
    X.assign(static_cast<std::size_t>(n) * m, Rational(0));
    mpq_t q;
    mpq_init(q);
    for (int i = 0; i < n; ++i)
      for (int c = 0; c < m; ++c) {
        fmpq_get_mpq(q, fmpq_mat_entry(Xm, i, c));
        X[static_cast<std::size_t>(i) * m + c] = Rational(q);
      }
    mpq_clear(q);
  }
  fmpq_mat_clear(Am);
  fmpq_mat_clear(Bm);
  fmpq_mat_clear(Xm);
  return ok != 0;
}

bool dense_solve(int n, int m, const std::vector<double>& A, const std::vector<double>& B,
                 std::vector<double>& X) {
  using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  const Mat a = Eigen::Map<const Mat>(A.data(), n, n);
  const Mat b = Eigen::Map<const Mat>(B.data(), n, m);
  Eigen::FullPivLU<Mat> lu(a);
  if (n > 0 && lu.rank() < n) return false;
  const Mat x = n == 0 ? Mat(0, m) : Mat(lu.solve(b));
  X.assign(x.data(), x.data() + static_cast<std::size_t>(n) * m);
  for (double v : X)
    if (!std::isfinite(v)) return false;
  return true;
}

double to_d(double x) {
  return x;
}
double to_d(const Rational& x) {
  return to_double_nearest(x);
}

template <class Scalar>
WeightedDistance weighted_distance(const std::vector<std::int64_t>& pairs,
                                   const std::vector<Scalar>& d, const Scalar* x, const Scalar* y) {
  // sum d (x - y)^2 / sum d, exactly in rationals; the square root in double
  Scalar total(0), acc(0);
  for (auto p : pairs) total += d[p];
  WeightedDistance out;
  if (total == Scalar(0)) return out;
  for (auto p : pairs) {
    const Scalar diff = x[p] - y[p];
    acc += d[p] * diff * diff;
    if (to_d(d[p]) >= 1e-3 * to_d(total)) out.max = std::max(out.max, std::fabs(to_d(diff)));
  }
  out.rms = std::sqrt(to_d(acc / total));
  return out;
}

template <class Scalar>
std::vector<std::int64_t> feature_pairs(const DecomposedMdp<Scalar>& mdp) {
  std::vector<std::int64_t> pairs;
  for (int s = 0; s < mdp.num_states(); ++s) {
    if (mdp.is_terminal(s)) continue;
    for (int a = 0; a < mdp.num_actions(); ++a)
      if (mdp.is_available(s, a)) pairs.push_back(mdp.pair(s, a));
  }
  return pairs;
}

template <class Scalar>
void check_features(const DecomposedMdp<Scalar>& mdp, const FeatureMatrix<Scalar>& phi) {
  if (phi.num_features < 1)
    throw InputError("features: " + std::to_string(phi.num_features) + " features (need >= 1)");
  if (static_cast<std::int64_t>(phi.values.size()) != mdp.num_pairs() * phi.num_features)
    throw InputError("features: " + std::to_string(phi.values.size()) + " values for " +
                     std::to_string(mdp.num_pairs()) + " pairs x " +
                     std::to_string(phi.num_features) + " features");
  if constexpr (!ScalarTraits<Scalar>::is_exact)
    for (double v : phi.values)
      if (!std::isfinite(v)) throw InputError("features: a value is not finite");
}

/// G^{-1} sum_p d_p phi_p y_j(p) for each column j of y (y[j * pairs + p]): the weights of the
/// D-norm projection of y; false if G = Phi^T D Phi is singular.
template <class Scalar>
bool project(const DecomposedMdp<Scalar>& mdp, const FeatureMatrix<Scalar>& phi,
             const std::vector<std::int64_t>& pairs, const std::vector<Scalar>& d,
             const std::vector<Scalar>& y, int columns, std::vector<Scalar>& projected,
             std::vector<Scalar>* weights = nullptr) {
  const int F = phi.num_features;
  const auto P = mdp.num_pairs();
  std::vector<Scalar> G(static_cast<std::size_t>(F) * F, Scalar(0)),
      B(static_cast<std::size_t>(F) * columns, Scalar(0));
  for (auto p : pairs) {
    if (d[p] == Scalar(0)) continue;
    for (int f = 0; f < F; ++f) {
      const Scalar w = d[p] * phi.at(p, f);
      if (w == Scalar(0)) continue;
      for (int g = 0; g < F; ++g) G[static_cast<std::size_t>(f) * F + g] += w * phi.at(p, g);
      for (int c = 0; c < columns; ++c)
        B[static_cast<std::size_t>(f) * columns + c] += w * y[c * P + p];
    }
  }
  std::vector<Scalar> W;
  if (!dense_solve(F, columns, G, B, W)) return false;
  if (weights) {
    weights->assign(static_cast<std::size_t>(columns) * F, Scalar(0));
    for (int c = 0; c < columns; ++c)
      for (int f = 0; f < F; ++f)
        (*weights)[static_cast<std::size_t>(c) * F + f] =
            W[static_cast<std::size_t>(f) * columns + c];
  }
  projected.assign(static_cast<std::size_t>(columns) * P, Scalar(0));
  for (int c = 0; c < columns; ++c)
    for (auto p : pairs) {
      Scalar v(0);
      for (int f = 0; f < F; ++f) v += phi.at(p, f) * W[static_cast<std::size_t>(f) * columns + c];
      projected[c * P + p] = v;
    }
  return true;
}

template <class Scalar>
TdFixedPoint<Scalar> td_impl(const DecomposedMdp<Scalar>& mdp, const Policy<Scalar>& policy,
                             const FeatureMatrix<Scalar>& phi, const TdFixedPointOptions& opt) {
  constexpr bool exact = ScalarTraits<Scalar>::is_exact;
  check_features(mdp, phi);
  const int S = mdp.num_states(), K = mdp.num_components(), F = phi.num_features;
  const auto P = mdp.num_pairs();
  if (policy.num_states() != S)
    throw InputError("policy: " + std::to_string(policy.num_states()) + " states, the model has " +
                     std::to_string(S));
  TdFixedPoint<Scalar> out;
  out.num_features = F;
  out.num_components = K;
  out.weighting = td_weighting_name(opt.weighting);
  Certificate& cert = out.certificate;
  cert.method = std::string("projected TD fixed point, D = ") + out.weighting + " (" +
                (exact ? "exact rational solves" : "double, full-pivot LU") + ")";
  cert.accuracy = exact ? Accuracy::exact : Accuracy::estimated;
  if constexpr (exact) cert.bound = 0;
  const auto pairs = feature_pairs(mdp);

  // mu_0 and the reachable non-terminal states under pi
  std::vector<int> starts = opt.start_states;
  if (starts.empty())
    for (int s = 0; s < S; ++s)
      if (!mdp.is_terminal(s)) starts.push_back(s);
  for (int s : starts)
    if (s < 0 || s >= S || mdp.is_terminal(s))
      throw InputError("start states: state " + std::to_string(s) +
                       (s < 0 || s >= S ? " out of range" : " is terminal"));
  if (starts.empty()) throw InputError("start states: the model has no non-terminal state");
  std::vector<int> index(S, -1), order;
  for (int s : starts)
    if (index[s] < 0) index[s] = static_cast<int>(order.size()), order.push_back(s);
  for (std::size_t i = 0; i < order.size(); ++i) {
    const int s = order[i];
    for (auto k = policy.offset[s]; k < policy.offset[s + 1]; ++k) {
      if (policy.probability[k] == Scalar(0)) continue;
      const auto p = mdp.pair(s, policy.action[k]);
      for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
        const int t = mdp.next_state(e);
        if (!mdp.is_terminal(t) && index[t] < 0 && mdp.probability(e) != Scalar(0))
          index[t] = static_cast<int>(order.size()), order.push_back(t);
      }
    }
  }
  const int n = static_cast<int>(order.size());
  // (I - c P_pi)^T rho = mu_0 over the reachable states, c = 1 (visits) or gamma
  const Scalar c = opt.weighting == TdWeighting::visits ? Scalar(1) : mdp.gamma();
  std::vector<Scalar> M(static_cast<std::size_t>(n) * n, Scalar(0)), mu(n, Scalar(0));
  for (int i = 0; i < n; ++i) M[static_cast<std::size_t>(i) * n + i] = Scalar(1);
  for (int i = 0; i < n; ++i) {
    const int s = order[i];
    for (auto k = policy.offset[s]; k < policy.offset[s + 1]; ++k) {
      const auto p = mdp.pair(s, policy.action[k]);
      for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
        const int t = index[mdp.next_state(e)];
        if (t >= 0)
          M[static_cast<std::size_t>(t) * n + i] -= c * policy.probability[k] * mdp.probability(e);
      }
    }
  }
  const Scalar start_mass = Scalar(1) / Scalar(static_cast<int>(starts.size()));
  for (int s : starts) mu[index[s]] += start_mass;
  std::vector<Scalar> rho;
  if (!dense_solve(n, 1, M, mu, rho)) {
    cert.status = opt.weighting == TdWeighting::visits || mdp.gamma() == Scalar(1)
                      ? SolveStatus::improper_policy
                      : SolveStatus::singular;
    cert.accuracy = Accuracy::none;
    cert.message = cert.status == SolveStatus::improper_policy
                       ? "the policy does not terminate with probability 1 from the start "
                         "states: the expected visits are infinite (use the discounted "
                         "weighting, gamma < 1)"
                       : "I - gamma P_pi is singular";
    return out;
  }
  out.state_weight.assign(S, Scalar(0));
  for (int i = 0; i < n; ++i) out.state_weight[order[i]] = rho[i];
  out.pair_weight.assign(P, Scalar(0));
  for (int s : order)
    for (auto k = policy.offset[s]; k < policy.offset[s + 1]; ++k)
      out.pair_weight[mdp.pair(s, policy.action[k])] += out.state_weight[s] * policy.probability[k];
  const auto& d = out.pair_weight;

  // A = sum_p d_p phi_p (phi_p - gamma m_p)^T, b_j = sum_p d_p phi_p r_j(p)
  std::vector<Scalar> A(static_cast<std::size_t>(F) * F, Scalar(0)),
      b(static_cast<std::size_t>(F) * K, Scalar(0)), m(F), r(K);
  for (auto p : pairs) {
    if (d[p] == Scalar(0)) continue;
    std::fill(m.begin(), m.end(), Scalar(0));
    std::fill(r.begin(), r.end(), Scalar(0));
    for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e) {
      for (int j = 0; j < K; ++j) r[j] += mdp.probability(e) * mdp.reward(e, j);
      const int t = mdp.next_state(e);
      if (mdp.is_terminal(t)) continue;
      for (auto k = policy.offset[t]; k < policy.offset[t + 1]; ++k) {
        const Scalar w = mdp.probability(e) * policy.probability[k];
        if (w == Scalar(0)) continue;
        const auto q = mdp.pair(t, policy.action[k]);
        for (int f = 0; f < F; ++f) m[f] += w * phi.at(q, f);
      }
    }
    for (int f = 0; f < F; ++f) {
      const Scalar w = d[p] * phi.at(p, f);
      if (w == Scalar(0)) continue;
      for (int g = 0; g < F; ++g)
        A[static_cast<std::size_t>(f) * F + g] += w * (phi.at(p, g) - mdp.gamma() * m[g]);
      for (int j = 0; j < K; ++j) b[static_cast<std::size_t>(f) * K + j] += w * r[j];
    }
  }
  std::vector<Scalar> X;
  if (!dense_solve(F, K, A, b, X)) {
    cert.status = SolveStatus::singular;
    cert.accuracy = Accuracy::none;
    cert.message =
        "A = Phi^T D (Phi - gamma P_pi Phi) is singular: the pairs the policy visits do not "
        "determine the " +
        std::to_string(F) +
        " weights (features of pairs it never takes, or linearly dependent features); evaluate "
        "an exploring policy (epsilon > 0) or drop features";
    return out;
  }
  out.theta.assign(static_cast<std::size_t>(K) * F, Scalar(0));
  for (int j = 0; j < K; ++j)
    for (int f = 0; f < F; ++f)
      out.theta[static_cast<std::size_t>(j) * F + f] = X[static_cast<std::size_t>(f) * K + j];
  if constexpr (!exact) {
    for (int j = 0; j < K; ++j)
      for (int f = 0; f < F; ++f) {
        double acc = -b[static_cast<std::size_t>(f) * K + j];
        for (int g = 0; g < F; ++g)
          acc += A[static_cast<std::size_t>(f) * F + g] *
                 out.theta[static_cast<std::size_t>(j) * F + g];
        out.residual = std::max(out.residual, std::fabs(acc));
      }
    cert.residual = out.residual;
  } else {
    cert.residual = 0;
  }
  out.q_td.assign(static_cast<std::size_t>(K) * P, Scalar(0));
  for (int j = 0; j < K; ++j)
    for (auto p : pairs) {
      Scalar v(0);
      for (int f = 0; f < F; ++f)
        v += phi.at(p, f) * out.theta[static_cast<std::size_t>(j) * F + f];
      out.q_td[j * P + p] = v;
    }

  // Q_j^pi, its projection, and the distances
  out.policy_values = evaluate_policy(mdp, policy, opt.evaluation);
  if (!out.policy_values.certificate.has_values()) {
    cert.status = out.policy_values.certificate.status;
    cert.accuracy = Accuracy::none;
    cert.message = "the evaluation of pi: " + out.policy_values.certificate.message;
    return out;
  }
  std::vector<Scalar> q(static_cast<std::size_t>(K) * P, Scalar(0));
  for (int j = 0; j < K; ++j)
    for (auto p : pairs) {
      const int s = static_cast<int>(p / mdp.num_actions()),
                a = static_cast<int>(p % mdp.num_actions());
      q[j * P + p] = out.policy_values.Q(j, s, a);
    }
  if (!project(mdp, phi, pairs, d, q, K, out.q_projection, &out.projection_weights)) {
    cert.status = SolveStatus::singular;
    cert.accuracy = Accuracy::none;
    cert.message = "Phi^T D Phi is singular: no unique D-norm projection";
    return out;
  }
  for (int j = 0; j < K; ++j) {
    out.td_bias.push_back(weighted_distance(pairs, d, out.q_td.data() + j * P, q.data() + j * P));
    out.floor.push_back(
        weighted_distance(pairs, d, out.q_projection.data() + j * P, q.data() + j * P));
  }
  cert.status = SolveStatus::converged;
  cert.message = std::to_string(pairs.size()) + " pairs, " + std::to_string(F) + " features, " +
                 std::to_string(n) + " reachable states";
  return out;
}

}  // namespace

TdFixedPoint<Rational> td_fixed_point(const DecomposedMdp<Rational>& mdp,
                                      const Policy<Rational>& policy,
                                      const FeatureMatrix<Rational>& features,
                                      const TdFixedPointOptions& options) {
  return td_impl(mdp, policy, features, options);
}
TdFixedPoint<double> td_fixed_point(const DecomposedMdp<double>& mdp, const Policy<double>& policy,
                                    const FeatureMatrix<double>& features,
                                    const TdFixedPointOptions& options) {
  return td_impl(mdp, policy, features, options);
}

template <class Scalar>
std::vector<WeightedDistance> projection_distance(const DecomposedMdp<Scalar>& mdp,
                                                  const FeatureMatrix<Scalar>& features,
                                                  const std::vector<Scalar>& pair_weight,
                                                  const std::vector<Scalar>& q, int components) {
  check_features(mdp, features);
  const auto pairs = feature_pairs(mdp);
  const auto P = mdp.num_pairs();
  std::vector<Scalar> projected;
  if (!project(mdp, features, pairs, pair_weight, q, components, projected))
    throw InputError("projection_distance: Phi^T D Phi is singular");
  std::vector<WeightedDistance> out;
  for (int j = 0; j < components; ++j)
    out.push_back(
        weighted_distance(pairs, pair_weight, projected.data() + j * P, q.data() + j * P));
  return out;
}
template std::vector<WeightedDistance> projection_distance(const DecomposedMdp<Rational>&,
                                                           const FeatureMatrix<Rational>&,
                                                           const std::vector<Rational>&,
                                                           const std::vector<Rational>&, int);
template std::vector<WeightedDistance> projection_distance(const DecomposedMdp<double>&,
                                                           const FeatureMatrix<double>&,
                                                           const std::vector<double>&,
                                                           const std::vector<double>&, int);

namespace {

/// Q*_j or Q~_j as a table [j * pairs + p] (empty when the solver has no values).
std::vector<Rational> reference_table(const DecomposedMdp<Rational>& mdp, bool selfish) {
  const int K = mdp.num_components();
  const auto P = mdp.num_pairs();
  std::vector<Rational> q(static_cast<std::size_t>(K) * P, Rational(0));
  if (selfish) {
    const auto t = selfish_components(mdp);
    for (const auto& c : t.selfish)
      if (!c.certificate.has_values() || c.q.empty()) return {};
    for (int j = 0; j < K; ++j)
      for (std::int64_t p = 0; p < P; ++p) q[j * P + p] = t.selfish[j].q[p];
  } else {
    const auto o = optimal_components(mdp);
    if (!o.components.certificate.has_values() || o.components.q.empty()) return {};
    for (int j = 0; j < K; ++j)
      for (std::int64_t p = 0; p < P; ++p)
        q[j * P + p] = o.components.Q(j, static_cast<int>(p / mdp.num_actions()),
                                      static_cast<int>(p % mdp.num_actions()));
  }
  return q;
}

}  // namespace

ReferenceFloors reference_floors(const DecomposedMdp<Rational>& mdp,
                                 const FeatureMatrix<Rational>& features,
                                 const std::vector<Rational>& pair_weight) {
  ReferenceFloors out;
  const int K = mdp.num_components();
  if (const auto q = reference_table(mdp, false); !q.empty())
    out.optimal = projection_distance(mdp, features, pair_weight, q, K);
  if (const auto q = reference_table(mdp, true); !q.empty())
    out.selfish = projection_distance(mdp, features, pair_weight, q, K);
  return out;
}

Policy<Rational> reference_policy(const DecomposedMdp<Rational>& mdp, bool optimal,
                                  std::string* description) {
  const auto o = optimal ? optimal_components(mdp).total : OptimalValues<Rational>{};
  const auto t = optimal ? SelfishComponents<Rational>{} : selfish_components(mdp);
  const auto& actions = optimal ? o.policy : t.policy;
  if (actions.empty())
    throw InputError(std::string("policy ") + (optimal ? "pi*" : "pi~") +
                     ": the model's solver gives no such policy (" +
                     (optimal ? o.certificate.message : t.certificate.message) + ")");
  if (description)
    *description = optimal ? "pi* (optimal, lowest-index ties)" : "pi~ (argmax_a sum_j Q~_j)";
  return Policy<Rational>::deterministic(mdp, actions);
}

template <class Scalar>
Policy<Scalar> epsilon_soft(const DecomposedMdp<Scalar>& mdp, const Policy<Scalar>& policy,
                            const Scalar& epsilon) {
  if (!(epsilon >= Scalar(0) && epsilon <= Scalar(1)))
    throw InputError("epsilon: " + ScalarTraits<Scalar>::format(epsilon) + " not in [0, 1]");
  Policy<Scalar> out;
  out.representation_error = policy.representation_error;
  out.offset.assign(mdp.num_states() + 1, 0);
  std::vector<Scalar> prob(mdp.num_actions());
  for (int s = 0; s < mdp.num_states(); ++s) {
    if (!mdp.is_terminal(s)) {
      const auto acts = mdp.available_actions(s);
      std::fill(prob.begin(), prob.end(), Scalar(0));
      for (auto k = policy.offset[s]; k < policy.offset[s + 1]; ++k)
        prob[policy.action[k]] += (Scalar(1) - epsilon) * policy.probability[k];
      const Scalar share = epsilon / Scalar(static_cast<int>(acts.size()));
      for (int a : acts) prob[a] += share;
      for (int a : acts)
        if (prob[a] != Scalar(0)) {
          out.action.push_back(a);
          out.probability.push_back(prob[a]);
        }
    }
    out.offset[s + 1] = static_cast<std::int64_t>(out.action.size());
  }
  return out;
}
template Policy<Rational> epsilon_soft(const DecomposedMdp<Rational>&, const Policy<Rational>&,
                                       const Rational&);
template Policy<double> epsilon_soft(const DecomposedMdp<double>&, const Policy<double>&,
                                     const double&);

}  // namespace qdecomp

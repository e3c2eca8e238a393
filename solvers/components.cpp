#include "solvers/components.hpp"

#include "mdp/arbitrator.hpp"

#include <algorithm>
#include <cmath>

namespace qdecomp {

Certificate combine(const Certificate& a, const Certificate& b) {
  Certificate c = a;
  if (a.status == SolveStatus::converged) c.status = b.status;
  c.accuracy = weakest(a.accuracy, b.accuracy);
  c.bound = std::max(a.bound, b.bound);
  if (std::isnan(c.bound)) c.bound = std::numeric_limits<double>::infinity();
  c.iterations = a.iterations + b.iterations;
  if (!(a.residual >= b.residual)) {
    c.residual = b.residual;
    c.worst_state = b.worst_state;
  }
  if (c.method.empty()) {
    c.method = b.method;
  } else if (!b.method.empty() && b.method != a.method) {
    c.method += "; " + b.method;
  }
  if (!b.message.empty() && c.message.find(b.message) == std::string::npos)
    c.message += (c.message.empty() ? "" : "; ") + b.message;
  if (c.improper_states.empty()) c.improper_states = b.improper_states;
  return c;
}

namespace {

template <class Scalar>
std::vector<Scalar> ones(int K) {
  return std::vector<Scalar>(K, Scalar(1));
}

template <class Scalar>
std::vector<Scalar> unit(int K, int j) {
  std::vector<Scalar> w(K, Scalar(0));
  w[j] = Scalar(1);
  return w;
}

template <class Scalar>
OptimalComponents<Scalar> optimal_components_impl(const DecomposedMdp<Scalar>& mdp,
                                                  const OptimalOptions& opt) {
  OptimalComponents<Scalar> out;
  out.total = solve_optimal(mdp, ones<Scalar>(mdp.num_components()), opt);
  out.certificate = out.total.certificate;
  if (!out.total.certificate.has_values()) return out;
  out.components =
      evaluate_policy(mdp, Policy<Scalar>::deterministic(mdp, out.total.policy), opt.evaluation);
  out.certificate = combine(out.certificate, out.components.certificate);
  if (!out.components.certificate.has_values()) return out;
  const int S = mdp.num_states(), K = mdp.num_components();
  out.range_lo.assign(static_cast<std::size_t>(K) * S, Scalar(0));
  out.range_hi.assign(static_cast<std::size_t>(K) * S, Scalar(0));
  for (int j = 0; j < K; ++j)
    for (int s = 0; s < S; ++s) {
      if (mdp.is_terminal(s)) continue;
      bool first = true;
      for (int a : out.total.tied[s]) {
        const Scalar& x = out.components.Q(j, s, a);
        Scalar& lo = out.range_lo[static_cast<std::size_t>(j) * S + s];
        Scalar& hi = out.range_hi[static_cast<std::size_t>(j) * S + s];
        if (first || x < lo) lo = x;
        if (first || x > hi) hi = x;
        first = false;
      }
    }
  return out;
}

template <class Scalar>
SelfishComponents<Scalar> selfish_components_impl(const DecomposedMdp<Scalar>& mdp,
                                                  const OptimalOptions& opt,
                                                  const OptimalValues<Scalar>* optimal_total) {
  SelfishComponents<Scalar> out;
  const int S = mdp.num_states(), A = mdp.num_actions(), K = mdp.num_components();
  bool ok = true;
  for (int j = 0; j < K; ++j) {
    out.selfish.push_back(solve_optimal(mdp, unit<Scalar>(K, j), opt));
    Certificate c = out.selfish.back().certificate;
    c.message = c.message.empty() ? "" : "component " + mdp.component_names()[j] + ": " + c.message;
    out.certificate = j == 0 ? c : combine(out.certificate, c);
    ok = ok && c.has_values();
  }
  if (!ok) return out;
  // Arbitrated policy: argmax of the sum, ties within the summed bounds (exact: equality).
  out.policy.assign(S, -1);
  out.tied.assign(S, {});
  double err = 0;
  for (const auto& c : out.selfish) err += c.certificate.bound;
  for (int s = 0; s < S; ++s) {
    if (mdp.is_terminal(s)) continue;
    std::vector<const Scalar*> rows;
    for (const auto& c : out.selfish) rows.push_back(&c.q[static_cast<std::size_t>(s) * A]);
    const int best = arbitrate<Scalar>(rows, mdp.available_actions(s));
    const Scalar top = out.selfish_sum(s, best);
    for (int a = 0; a < A; ++a) {
      if (!mdp.is_available(s, a)) continue;
      bool tie;
      if constexpr (ScalarTraits<Scalar>::is_exact)
        tie = out.selfish_sum(s, a) == top;
      else
        tie = out.selfish_sum(s, a) + 2 * err * (1 + 1e-12) >= top;
      if (tie) out.tied[s].push_back(a);
    }
    out.policy[s] = out.tied[s].front();
  }
  out.policy_values =
      evaluate_policy(mdp, Policy<Scalar>::deterministic(mdp, out.policy), opt.evaluation);
  out.certificate = combine(out.certificate, out.policy_values.certificate);
  out.optimal_total = optimal_total ? *optimal_total : solve_optimal(mdp, ones<Scalar>(K), opt);
  if (out.policy_values.certificate.has_values() && out.optimal_total.certificate.has_values()) {
    out.loss.assign(S, Scalar(0));
    for (int s = 0; s < S; ++s) out.loss[s] = out.optimal_total.v[s] - out.policy_values.total_v(s);
  }
  return out;
}

}  // namespace

OptimalComponents<double> optimal_components(const DecomposedMdp<double>& mdp,
                                             const OptimalOptions& options) {
  return optimal_components_impl(mdp, options);
}
OptimalComponents<Rational> optimal_components(const DecomposedMdp<Rational>& mdp,
                                               const OptimalOptions& options) {
  return optimal_components_impl(mdp, options);
}
SelfishComponents<double> selfish_components(const DecomposedMdp<double>& mdp,
                                             const OptimalOptions& options,
                                             const OptimalValues<double>* optimal_total) {
  return selfish_components_impl(mdp, options, optimal_total);
}
SelfishComponents<Rational> selfish_components(const DecomposedMdp<Rational>& mdp,
                                               const OptimalOptions& options,
                                               const OptimalValues<Rational>* optimal_total) {
  return selfish_components_impl(mdp, options, optimal_total);
}

}  // namespace qdecomp

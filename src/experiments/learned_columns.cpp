#include "qdecomp/experiments/learned_columns.hpp"

#include <fmt/format.h>
#include <boost/math/distributions/students_t.hpp>

#include <limits>

#include "qdecomp/experiments/format.hpp"
#include "qdecomp/mdp/scalar.hpp"
#include "qdecomp/solvers/components.hpp"

namespace qdecomp::experiments {

using learn::is_local;
using learn::LearnMethod;
using learn::LearnResult;
using learn::Simulator;

double t_quantile_95(int dof) {
  if (!(dof >= 1)) throw InputError("t_quantile_95: dof " + std::to_string(dof) + " < 1");
  boost::math::students_t dist(static_cast<double>(dof));
  return boost::math::quantile(boost::math::complement(dist, 0.025));
}

SeedSummary summarize(std::span<const double> values) {
  SeedSummary st;
  st.runs = static_cast<int>(values.size());
  if (st.runs == 0) return st;
  double sum = 0;
  for (double x : values) sum += x;
  st.mean = sum / st.runs;
  if (st.runs == 1) {
    st.half_width = std::numeric_limits<double>::infinity();
    return st;
  }
  double ss = 0;
  for (double x : values) ss += (x - st.mean) * (x - st.mean);
  st.sd = std::sqrt(ss / (st.runs - 1));
  st.half_width = t_quantile_95(st.runs - 1) * st.sd / std::sqrt(static_cast<double>(st.runs));
  return st;
}

namespace {

template <class Scalar>
LearnReference reference_impl(const DecomposedMdp<Scalar>& mdp, LearnMethod method) {
  constexpr bool exact = ScalarTraits<Scalar>::is_exact;
  LearnReference r;
  const int S = mdp.num_states(), A = mdp.num_actions(), K = mdp.num_components();
  const int T = is_local(method) ? K : 1;
  r.num_states = S;
  r.num_actions = A;
  r.num_tables = T;
  r.target = method == LearnMethod::local_sarsa ? "Q*_j"
             : method == LearnMethod::local_q   ? "Q~_j"
                                                : "Q*";
  const auto opt = optimal_components(mdp);
  const auto sel = selfish_components(mdp);
  r.certificates = {opt.total.certificate, opt.components.certificate, sel.certificate};
  for (const auto& c : r.certificates)
    r.converged = r.converged && c.status == SolveStatus::converged && c.has_values();
  // A solver without values (improper, unbounded, overflow) leaves its policy empty: keep the
  // reference well-formed (-1: no reference policy at that state, no tied actions).
  r.pi_star = opt.total.policy.empty() ? std::vector<int>(S, -1) : opt.total.policy;
  r.pi_star_tied = opt.total.tied.empty() ? std::vector<std::vector<int>>(S) : opt.total.tied;
  r.pi_tilde = sel.policy.empty() ? std::vector<int>(S, -1) : sel.policy;
  r.pi_tilde_tied = sel.tied.empty() ? std::vector<std::vector<int>>(S) : sel.tied;
  r.q.assign(static_cast<std::size_t>(S) * T * A, 0.0);
  r.q_text.assign(r.q.size(), "");
  r.bound.assign(T, 0.0);
  if (!r.converged) {
    r.solver =
        exact ? "exact rational solver (did not converge)" : "double solver (did not converge)";
    return r;
  }
  for (int t = 0; t < T; ++t) {
    if constexpr (!exact) {
      r.bound[t] = method == LearnMethod::local_sarsa ? opt.components.component_bound[t]
                   : method == LearnMethod::local_q   ? sel.selfish[t].certificate.bound
                                                      : opt.total.certificate.bound;
    }
    for (int s = 0; s < S; ++s)
      for (int a = 0; a < A; ++a) {
        const Scalar& v = method == LearnMethod::local_sarsa ? opt.components.Q(t, s, a)
                          : method == LearnMethod::local_q   ? sel.selfish[t].Q(s, a)
                                                             : opt.total.Q(s, a);
        const std::size_t i = (static_cast<std::size_t>(s) * T + t) * A + a;
        r.q[i] = ScalarTraits<Scalar>::to_double(v);
        r.q_text[i] = ScalarTraits<Scalar>::format(v);
      }
  }
  if constexpr (exact) {
    r.solver = "exact rational solver";
  } else {
    double b = 0;
    for (double x : r.bound) b = std::max(b, x);
    r.solver = "double solver (certified bound " + format_bound(b) + ")";
  }
  return r;
}

}  // namespace

LearnReference learn_reference(const DecomposedMdp<Rational>& mdp, LearnMethod method) {
  return reference_impl(mdp, method);
}
LearnReference learn_reference(const DecomposedMdp<double>& mdp, LearnMethod method) {
  return reference_impl(mdp, method);
}

LearnSummary summarize_learners(const std::vector<LearnResult<double>>& results,
                                const LearnReference& ref, const Simulator<double>& sim,
                                const std::vector<int>& states) {
  LearnSummary out;
  const int R = static_cast<int>(results.size());
  std::vector<double> v(static_cast<std::size_t>(R));
  for (int s : states) {
    if (sim.is_terminal(s)) continue;
    for (int a : sim.actions(s))
      for (int t = 0; t < ref.num_tables; ++t) {
        for (int i = 0; i < R; ++i) v[i] = results[i].Q(t, s, a);
        LearnedEntry e;
        e.state = s;
        e.table = t;
        e.action = a;
        e.stats = summarize(v);
        e.reference = ref.Q(t, s, a);
        e.reference_text = ref.Q_text(t, s, a);
        e.inside = ref.converged && e.stats.covers(e.reference);  // no reference, no verdict
        out.inside += e.inside;
        out.entries.push_back(std::move(e));
      }
    LearnedPolicy p;
    p.state = s;
    p.runs = R;
    std::vector<int> count(static_cast<std::size_t>(sim.num_actions()), 0);
    for (const auto& r : results)
      if (r.greedy[s] >= 0) ++count[r.greedy[s]];
    for (int a = 0; a < sim.num_actions(); ++a)
      if (p.majority < 0 || count[a] > count[p.majority]) p.majority = a;
    p.agreeing = count[p.majority];
    p.pi_star = ref.pi_star[s];
    p.pi_tilde = ref.pi_tilde[s];
    out.policy.push_back(p);
  }
  return out;
}

}  // namespace qdecomp::experiments

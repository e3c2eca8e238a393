#include "qdecomp/experiments/learned_columns.hpp"

#include <fmt/format.h>
#include <boost/math/distributions/students_t.hpp>

#include <limits>
#include <map>

#include "qdecomp/experiments/format.hpp"
#include "qdecomp/mdp/scalar.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/policy_evaluation.hpp"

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
  const double nan = std::numeric_limits<double>::quiet_NaN();
  r.v_star.assign(S, nan);
  r.v_pi_tilde.assign(S, nan);
  r.v_star_text.assign(S, "");
  r.v_pi_tilde_text.assign(S, "");
  if (opt.total.certificate.has_values() && !opt.total.v.empty()) {
    for (int s = 0; s < S; ++s) {
      r.v_star[s] = ScalarTraits<Scalar>::to_double(opt.total.v[s]);
      r.v_star_text[s] = ScalarTraits<Scalar>::format(opt.total.v[s]);
    }
    if constexpr (!exact) r.v_star_bound = opt.total.certificate.bound;
  }
  if (sel.policy_values.certificate.has_values() && !sel.policy_values.v.empty()) {
    for (int s = 0; s < S; ++s) {
      const Scalar v = sel.policy_values.total_v(s);
      r.v_pi_tilde[s] = ScalarTraits<Scalar>::to_double(v);
      r.v_pi_tilde_text[s] = ScalarTraits<Scalar>::format(v);
    }
    if constexpr (!exact) {
      for (double b : sel.policy_values.component_bound) r.v_pi_tilde_bound += b;
    }
  }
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

namespace {

/// V^pi(s) = sum_j V_j^pi(s) of one deterministic policy, nearest double and exact text; NaN
/// and an empty text when it has no value (improper at gamma = 1); `bound` the certified
/// |double - exact| of the total (0 in rationals).
struct PolicyTotal {
  std::vector<double> v;
  std::vector<std::string> text;
  double bound = 0;
  bool has_value = false;
  bool improper = false;  ///< no value because the policy is improper (gamma = 1)
};
template <class Scalar>
PolicyTotal policy_total(const DecomposedMdp<Scalar>& mdp, const std::vector<int>& actions) {
  constexpr bool exact = ScalarTraits<Scalar>::is_exact;
  PolicyTotal out;
  const int S = mdp.num_states();
  out.v.assign(S, std::numeric_limits<double>::quiet_NaN());
  out.text.assign(S, "");
  const auto values = evaluate_policy(mdp, Policy<Scalar>::deterministic(mdp, actions));
  out.improper = values.certificate.status == SolveStatus::improper_policy;
  // no certified bound, no value: it would be a number without a check
  if (!values.certificate.meets_request() || values.v.empty()) return out;
  if constexpr (!exact) {
    for (double b : values.component_bound) out.bound += b;
  }
  out.has_value = true;
  for (int s = 0; s < S; ++s) {
    const Scalar v = values.total_v(s);
    out.v[s] = ScalarTraits<Scalar>::to_double(v);
    out.text[s] = ScalarTraits<Scalar>::format(v);
  }
  return out;
}

}  // namespace

GreedyPolicyValues greedy_policy_values(const DecomposedMdp<Rational>* exact_model,
                                        const DecomposedMdp<double>& model,
                                        const LearnReference& ref, LearnMethod method,
                                        const std::vector<LearnResult<double>>& results,
                                        const std::vector<int>& states) {
  GreedyPolicyValues out;
  const bool local_q = method == LearnMethod::local_q;
  out.limit = local_q ? "V^pi~" : "V*";
  for (int s : states)
    if (!model.is_terminal(s)) out.states.push_back(s);
  std::map<std::vector<int>, PolicyTotal> cache;
  const std::size_t P = out.states.size();
  out.runs_at_v_star.assign(P, 0);
  out.runs_at_v_pi_tilde.assign(P, 0);
  for (const auto& r : results) {
    auto it = cache.find(r.greedy);
    if (it == cache.end())
      it = cache
               .emplace(r.greedy, exact_model ? policy_total(*exact_model, r.greedy)
                                              : policy_total(model, r.greedy))
               .first;
    const PolicyTotal& t = it->second;
    std::vector<double> row(P, std::numeric_limits<double>::quiet_NaN());
    if (!t.has_value) {
      ++(t.improper ? out.improper_runs : out.unchecked_runs);
    } else {
      out.bound = std::max(out.bound, t.bound);
      for (std::size_t i = 0; i < P; ++i) {
        const int s = out.states[i];
        row[i] = t.v[s];
        // exact: canonical texts are equal iff the rationals are; double: not shown to differ
        auto same = [&](double v, const std::string& text, double b) {
          if (text.empty()) return false;
          return exact_model ? t.text[s] == text : std::fabs(t.v[s] - v) <= t.bound + b;
        };
        out.runs_at_v_star[i] += same(ref.v_star[s], ref.v_star_text[s], ref.v_star_bound);
        out.runs_at_v_pi_tilde[i] +=
            same(ref.v_pi_tilde[s], ref.v_pi_tilde_text[s], ref.v_pi_tilde_bound);
      }
    }
    out.per_run.push_back(std::move(row));
  }
  out.distinct_policies = static_cast<int>(cache.size());
  for (std::size_t i = 0; i < P; ++i) {
    std::vector<double> v;
    for (const auto& row : out.per_run)
      if (!std::isnan(row[i])) v.push_back(row[i]);
    out.value.push_back(summarize(v));
  }
  out.evaluation = exact_model
                       ? "exact rational evaluation"
                       : "double evaluation (certified bound " + format_bound(out.bound) + ")";
  return out;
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

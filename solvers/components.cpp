#include "qdecomp/solvers/components.hpp"

#include "qdecomp/mdp/arbitrator.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "qdecomp/mdp/graph.hpp"
#include "qdecomp/mdp/option_names.hpp"
#include "qdecomp/mdp/transform.hpp"
#include "qdecomp/solvers/bellman.hpp"
#include "qdecomp/solvers/parallel.hpp"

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

/// D_j of components.hpp: the largest bound on |Q_j^ref(s, a) - Q_j^ref(s, ref(s))| over
/// states s and candidates a != ref(s) (exact model), for the evaluated reference policy `ref`
/// with values `values`. `distinct` counts the states with a candidate whose row differs.
std::vector<double> candidate_component_gains(const DecomposedMdp<double>& mdp,
                                              const ComponentValues<double>& values,
                                              const std::vector<int>& ref,
                                              const std::vector<std::vector<int>>& candidates,
                                              int& distinct) {
  const int S = mdp.num_states(), K = mdp.num_components();
  std::vector<long double> gain(K, 0);
  distinct = 0;
  for (int s = 0; s < S; ++s) {
    if (mdp.is_terminal(s)) continue;
    const auto p0 = mdp.pair(s, ref[s]);
    bool differs = false;
    for (const int a : candidates[s]) {
      if (a == ref[s]) continue;
      const auto p = mdp.pair(s, a);
      const bool same = detail::identical_rows(mdp, p, p0);
      differs = differs || !same;
      for (int j = 0; j < K; ++j) {
        const double e = values.component_bound[j];
        long double g;
        if (same) {
          g = detail::identical_row_gap(mdp, p, detail::single_component_weights(K, j),
                                        values.v.data() + static_cast<std::size_t>(j) * S, e);
        } else {
          const long double dq =
              std::abs(static_cast<long double>(values.Q(j, s, a)) - values.Q(j, s, ref[s]));
          g = dq + 2.0L * e + 2 * detail::kUnitLongDouble * dq;
        }
        gain[j] = std::max(gain[j], g);
      }
    }
    if (differs) ++distinct;
  }
  std::vector<double> out(K);
  for (int j = 0; j < K; ++j) out[j] = gain[j] > 0 ? detail::round_up(gain[j]) : 0.0;
  return out;
}

/// tie_gap[j] = visits * gains[j] (0 where gains[j] = 0); false if a gain is positive and the
/// visits bound is not finite.
bool tie_gaps(const std::vector<double>& gains, double visits, std::vector<double>& gap) {
  gap.assign(gains.size(), 0.0);
  for (std::size_t j = 0; j < gains.size(); ++j) {
    if (gains[j] == 0) continue;
    if (!std::isfinite(visits)) return false;
    gap[j] = detail::round_up(static_cast<long double>(gains[j]) * visits);
  }
  return true;
}

/// The evaluations of optimal_components and selfish_components aim at the requested
/// tolerance, OptimalOptions::tolerance.
EvaluationOptions evaluation_options(const OptimalOptions& opt) {
  EvaluationOptions e = opt.evaluation;
  e.tolerance = opt.tolerance;
  return e;
}

std::string tie_advice() {
  const OptionNames& o = option_names();
  return "where the message reports a tie gap, the values depend on the choice among actions "
         "tied within the certified error: " +
         o.exact + " decides the ties exactly, and a smaller " + o.tolerance +
         " separates near ties; otherwise " + o.exact + " or a larger " + o.tolerance;
}

void add_message(Certificate& c, const std::string& text) {
  c.message += (c.message.empty() ? "" : "; ") + text;
}

/// Marks per-component values whose reference policy is not pinned down: every per-entry
/// bound becomes infinite and the accuracy `estimated` (so that no printed bound claims what
/// was not proven), with the reason.
void mark_unproven(ComponentValues<double>& values, Certificate& combined, const std::string& why) {
  std::fill(values.component_bound.begin(), values.component_bound.end(),
            std::numeric_limits<double>::infinity());
  for (Certificate* c : {&values.certificate, &combined}) {
    c->accuracy = weakest(c->accuracy, Accuracy::estimated);
    c->bound = std::numeric_limits<double>::infinity();
    add_message(*c, why);
  }
}

/// Adds the tie gaps to the per-component bounds (values.component_bound[j] += tie_gap[j]) and
/// to both certificates, keeping the evaluation's own bounds in `evaluation_bound`; if some gap
/// is positive, both messages get `what` + "; tie gap up to <largest gap>" + `detail`.
void add_tie_gaps(ComponentValues<double>& values, Certificate& combined,
                  const std::vector<double>& tie_gap, std::vector<double>& evaluation_bound,
                  const std::string& what, const std::string& detail = "") {
  evaluation_bound = values.component_bound;
  double top = 0;
  for (std::size_t j = 0; j < tie_gap.size(); ++j) {
    values.component_bound[j] =
        detail::round_up(static_cast<long double>(evaluation_bound[j]) + tie_gap[j]);
    top = std::max(top, tie_gap[j]);
    values.certificate.bound = std::max(values.certificate.bound, values.component_bound[j]);
    combined.bound = std::max(combined.bound, values.component_bound[j]);
  }
  if (top > 0) {
    const std::string note = what + "; tie gap up to " + format_bound(top) + detail;
    add_message(values.certificate, note);
    add_message(combined, note);
  }
}

/// Q*_j for every optimal policy (components.hpp, "Certificate with ties").
void certify_optimal_components(const DecomposedMdp<double>& mdp, OptimalComponents<double>& out) {
  const TieCertificate& tc = out.total.tie_certificate;
  out.evaluation_bound = out.components.component_bound;
  if (out.total.certificate.accuracy != Accuracy::certified_bound || tc.candidates.empty()) {
    mark_unproven(out.components, out.certificate,
                  "Q*_j: the optimal actions are not certified, so Q*_j is that of the chosen "
                  "policy, which may not be the lowest-index optimal one");
    return;
  }
  const std::vector<double> gains = candidate_component_gains(
      mdp, out.components, out.total.policy, tc.candidates, out.distinct_candidate_states);
  if (!tie_gaps(gains, tc.visits_bound, out.tie_gap)) {
    out.tie_gap.clear();
    mark_unproven(out.components, out.certificate,
                  "Q*_j: candidate optimal actions differ at " +
                      std::to_string(out.distinct_candidate_states) +
                      " state(s) and no bound on the expected visits to them is proven");
    return;
  }
  add_tie_gaps(out.components, out.certificate, out.tie_gap, out.evaluation_bound,
               "Q*_j certified for every optimal policy: candidate optimal actions at " +
                   std::to_string(out.distinct_candidate_states) + " state(s) have distinct rows",
               " (expected visits to the tie states <= " + format_bound(tc.visits_bound) + ")");
}

/// Whether every internal action of every end component earns exactly 0 in every component
/// (not only in their sum): then how a policy walks inside a component changes no Q_j.
template <class Scalar>
bool walks_are_free(const DecomposedMdp<Scalar>& mdp, const std::vector<EndComponent>& ecs) {
  const std::vector<Scalar> all(mdp.num_components(), Scalar(1));
  for (const auto& ec : ecs)
    for (std::size_t i = 0; i < ec.states.size(); ++i)
      for (int a : ec.actions[i])
        if (!zero_reward_pair(mdp, mdp.pair(ec.states[i], a), all)) return false;
  return true;
}

/// gamma = 1 with zero-reward end components collapsed by solve_optimal (components.hpp): the
/// lifted pi* is evaluated on the model; its tie gap comes from optimal_components on the
/// quotient, where the SSP argument of the tie rule applies. It transfers to the model when
/// the walks inside the components earn 0 in every component (walks_are_free): then Q_j of a
/// lifted policy on the model equals Q_j of the quotient policy, for the chosen pi_c and for
/// the exact convention alike. Otherwise Q*_j depends on the walk, which the convention fixes
/// but a double computation of near ties cannot: estimated (exact in rationals).
void certify_on_quotient(const DecomposedMdp<double>& mdp, const OptimalOptions& opt,
                         OptimalComponents<double>& out) {
  out.evaluation_bound = out.components.component_bound;
  const std::vector<double> ones_w(mdp.num_components(), 1.0);
  std::vector<EndComponent> ecs = zero_reward_end_components(mdp, ones_w);
  if (!walks_are_free(mdp, ecs)) {
    mark_unproven(out.components, out.certificate,
                  "Q*_j depends on how an optimal policy moves inside the zero-reward end "
                  "components, whose internal transitions earn non-zero component rewards "
                  "(summing to 0): the convention (docs/solvers.md) is decided exactly by " +
                      option_names().exact);
    return;
  }
  const EndComponentQuotient<double> q = collapse_end_components(mdp, std::move(ecs));
  const OptimalComponents<double> oq = optimal_components(q.model, opt);
  if (oq.components.certificate.accuracy != Accuracy::certified_bound ||
      oq.tie_gap.size() != static_cast<std::size_t>(mdp.num_components())) {
    mark_unproven(out.components, out.certificate,
                  "Q*_j on the model with its zero-reward end components collapsed is not "
                  "certified: " +
                      oq.components.certificate.message);
    return;
  }
  out.tie_gap = oq.tie_gap;
  out.distinct_candidate_states = oq.distinct_candidate_states;
  add_tie_gaps(out.components, out.certificate, out.tie_gap, out.evaluation_bound,
               "Q*_j certified for every optimal policy on the model with its zero-reward end "
               "components collapsed");
}

/// One component with Q* certified (components.hpp, "One component"): Q*_1 = Q* for every
/// optimal policy, so Q*'s values and certificate are Q*_1's, with no evaluation of pi* (on a
/// large chain a sparse LU, and a tie gap that cannot matter). The certificate is Q*'s, its
/// method and iteration count left to the total's (combine adds them).
ComponentValues<double> components_from_total(const OptimalValues<double>& total) {
  ComponentValues<double> c;
  c.num_states = total.num_states;
  c.num_actions = total.num_actions;
  c.num_components = 1;
  c.q = total.q;
  c.v = total.v;
  c.component_bound.assign(1, total.certificate.bound);
  c.certificate = total.certificate;
  c.certificate.method.clear();
  c.certificate.iterations = 0;
  c.certificate.message =
      "K = 1: Q*_1 = Q* for every optimal policy: Q*'s values and certificate (bound " +
      format_bound(total.certificate.bound) + "), no separate evaluation of pi*";
  return c;
}

/// optimal_components' second part: Q*_j from the solved total problem.
template <class Scalar>
OptimalComponents<Scalar> finish_optimal_components(const DecomposedMdp<Scalar>& mdp,
                                                    const OptimalOptions& opt,
                                                    OptimalValues<Scalar> total) {
  OptimalComponents<Scalar> out;
  out.total = std::move(total);
  out.certificate = out.total.certificate;
  if (!out.total.certificate.has_values()) return out;
  const int S = mdp.num_states(), K = mdp.num_components();
  bool from_total = false;
  if constexpr (!ScalarTraits<Scalar>::is_exact) {
    // (gamma = 1: only for a proper pi*; Q_j of an improper one is not defined, as in rationals)
    from_total =
        K == 1 && out.total.certificate.accuracy == Accuracy::certified_bound &&
        (mdp.gamma() < 1 ||
         (out.total.collapsed_end_components == 0 &&
          improper_states(mdp, Policy<Scalar>::deterministic(mdp, out.total.policy)).empty()));
    if (from_total) out.components = components_from_total(out.total);
  }
  if (!from_total)
    out.components = evaluate_policy(mdp, Policy<Scalar>::deterministic(mdp, out.total.policy),
                                     evaluation_options(opt));
  out.certificate = combine(out.certificate, out.components.certificate);
  if (!out.components.certificate.has_values()) return out;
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
  if constexpr (!ScalarTraits<Scalar>::is_exact) {
    if (from_total) {
      out.evaluation_bound = out.components.component_bound;
      out.tie_gap.assign(1, 0.0);
    } else if (out.total.collapsed_end_components > 0) {
      certify_on_quotient(mdp, opt, out);
    } else {
      certify_optimal_components(mdp, out);
    }
    for (Certificate* c : {&out.components.certificate, &out.certificate})
      require_tolerance(*c, opt.tolerance, tie_advice());
  }
  return out;
}

template <class Scalar>
OptimalComponents<Scalar> optimal_components_impl(const DecomposedMdp<Scalar>& mdp,
                                                  const OptimalOptions& opt) {
  return finish_optimal_components(mdp, opt,
                                   solve_optimal(mdp, ones<Scalar>(mdp.num_components()), opt));
}

/// V_j of the exact pi~ (components.hpp, "Ties of pi~"); every Q~_j is certified.
void certify_selfish_ties(const DecomposedMdp<double>& mdp, SelfishComponents<double>& out) {
  out.evaluation_bound = out.policy_values.component_bound;
  const std::vector<double> gains = candidate_component_gains(mdp, out.policy_values, out.policy,
                                                              out.tied, out.distinct_tied_states);
  bool any = false;
  for (double g : gains) any = any || g > 0;
  if (any) {
    if (mdp.gamma() < 1) {
      std::vector<char> marked(mdp.num_states(), 0);
      for (int s = 0; s < mdp.num_states(); ++s) marked[s] = out.tied[s].size() > 1;
      out.visits_bound = detail::discounted_visits_bound(mdp, out.tied, marked);
    } else {
      std::vector<char> marked(mdp.num_states(), 0);
      for (int s = 0; s < mdp.num_states(); ++s) marked[s] = out.tied[s].size() > 1;
      const detail::VisitsBound z = detail::expected_visits_bound(mdp, out.tied, marked);
      if (z.proven) out.visits_bound = z.max;
    }
  }
  if (!tie_gaps(gains, out.visits_bound, out.tie_gap)) {
    out.tie_gap.clear();
    mark_unproven(out.policy_values, out.certificate,
                  "V_j^{pi~}: pi~ has tied actions with distinct rows at " +
                      std::to_string(out.distinct_tied_states) +
                      " state(s), and the policies choosing among them are not proven proper");
    return;
  }
  add_tie_gaps(out.policy_values, out.certificate, out.tie_gap, out.evaluation_bound,
               "V_j^{pi~} certified for the exact pi~: tied actions of pi~ at " +
                   std::to_string(out.distinct_tied_states) + " state(s) have distinct rows",
               " (expected visits to them <= " + format_bound(out.visits_bound) + ")");
}

/// Q~_j: component j's own optimality equation.
template <class Scalar>
OptimalValues<Scalar> selfish_component(const DecomposedMdp<Scalar>& mdp, const OptimalOptions& opt,
                                        int j) {
  OptimalOptions opt_j = opt;
  if (static_cast<std::size_t>(j) < opt.initial_component_policies.size())
    opt_j.initial_policy = opt.initial_component_policies[j];
  return solve_optimal(mdp, unit<Scalar>(mdp.num_components(), j), opt_j);
}

/// The arbitrated policy pi~ with its ties from the solved Q~_j (selfish_values' second part).
template <class Scalar>
SelfishComponents<Scalar> arbitrate_selfish(const DecomposedMdp<Scalar>& mdp,
                                            std::vector<OptimalValues<Scalar>> selfish) {
  SelfishComponents<Scalar> out;
  out.selfish = std::move(selfish);
  const int S = mdp.num_states(), A = mdp.num_actions(), K = mdp.num_components();
  bool ok = true;
  for (int j = 0; j < K; ++j) {
    Certificate c = out.selfish[j].certificate;
    c.message = c.message.empty() ? "" : "component " + mdp.component_names()[j] + ": " + c.message;
    out.certificate = j == 0 ? c : combine(out.certificate, c);
    ok = ok && c.has_values();
  }
  if (!ok) return out;
  // Arbitrated policy: argmax of the sum, ties within the summed bounds (exact: equality).
  // In double, the interval [sum - e, sum + e] of an action's sum, computed in long double,
  // contains the exact sum_j Q~_j (e = summed bounds + rounding of the sum), so `tied` holds
  // every exact argmax when every Q~_j is certified.
  out.policy.assign(S, -1);
  out.tied.assign(S, {});
  long double err = 0;
  for (const auto& c : out.selfish) err += c.certificate.bound;
  err *= 1 + 1e-15L;
  for (int s = 0; s < S; ++s) {
    if (mdp.is_terminal(s)) continue;
    std::vector<const Scalar*> rows;
    for (const auto& c : out.selfish) rows.push_back(&c.q[static_cast<std::size_t>(s) * A]);
    const int best = arbitrate<Scalar>(rows, mdp.available_actions(s));
    for (int a = 0; a < A; ++a) {
      if (!mdp.is_available(s, a)) continue;
      bool tie;
      if constexpr (ScalarTraits<Scalar>::is_exact) {
        tie = out.selfish_sum(s, a) == out.selfish_sum(s, best);
      } else {
        const auto sum = [&](int b, long double& e) {
          long double t = 0, t_abs = 0;
          for (const auto& c : out.selfish) {
            t += c.Q(s, b);
            t_abs += std::abs(static_cast<long double>(c.Q(s, b)));
          }
          e = err + (K + 2) * detail::kUnitLongDouble * t_abs;
          return t;
        };
        long double ea, eb;
        const long double sa = sum(a, ea), sb = sum(best, eb);
        tie = sa + ea >= sb - eb;
      }
      if (tie) out.tied[s].push_back(a);
    }
    out.policy[s] = out.tied[s].front();
  }
  // gamma = 1, refined tie rule: if the lowest-index arbitrated policy is improper, choose
  // among the tied actions a policy that is proper wherever some choice among them is
  // (proper_policy over `tied`: lowest-index action that moves closer to termination).
  if (mdp.gamma() == 1 &&
      !improper_states(mdp, Policy<Scalar>::deterministic(mdp, out.policy)).empty()) {
    std::vector<int> none;
    out.policy = proper_policy(mdp, &none, &out.tied);
    out.tie_rule = "lowest-index, made proper among the tied actions (docs/solvers.md)";
  }
  return out;
}

/// Q~_j and the arbitrated policy pi~ with its ties (selfish_components' first part).
template <class Scalar>
SelfishComponents<Scalar> selfish_values_impl(const DecomposedMdp<Scalar>& mdp,
                                              const OptimalOptions& opt) {
  std::vector<OptimalValues<Scalar>> selfish;
  for (int j = 0; j < mdp.num_components(); ++j) selfish.push_back(selfish_component(mdp, opt, j));
  return arbitrate_selfish(mdp, std::move(selfish));
}

template <class Scalar>
void evaluate_selfish_policy(const DecomposedMdp<Scalar>& mdp, const OptimalOptions& opt,
                             SelfishComponents<Scalar>& out);
template <class Scalar>
void selfish_loss(const DecomposedMdp<Scalar>& mdp, const OptimalOptions& opt,
                  SelfishComponents<Scalar>& out, const OptimalValues<Scalar>* optimal_total);

template <class Scalar>
SelfishComponents<Scalar> selfish_components_impl(const DecomposedMdp<Scalar>& mdp,
                                                  const OptimalOptions& opt,
                                                  const OptimalValues<Scalar>* optimal_total) {
  SelfishComponents<Scalar> out = selfish_values_impl(mdp, opt);
  if (out.policy.empty()) return out;  // some Q~_j has no values
  evaluate_selfish_policy(mdp, opt, out);
  selfish_loss(mdp, opt, out, optimal_total);
  return out;
}

/// selfish_components' third part: V_j^{pi~} and its tie certificate.
template <class Scalar>
void evaluate_selfish_policy(const DecomposedMdp<Scalar>& mdp, const OptimalOptions& opt,
                             SelfishComponents<Scalar>& out) {
  out.policy_values =
      evaluate_policy(mdp, Policy<Scalar>::deterministic(mdp, out.policy), evaluation_options(opt));
  out.certificate = combine(out.certificate, out.policy_values.certificate);
  if constexpr (!ScalarTraits<Scalar>::is_exact) {
    if (out.policy_values.certificate.has_values()) {
      if (out.certificate.accuracy == Accuracy::certified_bound)
        certify_selfish_ties(mdp, out);
      else
        mark_unproven(out.policy_values, out.certificate,
                      "V_j^{pi~}: some Q~_j is not certified, so the evaluated pi~ may not be the "
                      "exact arbitrated policy");
      for (Certificate* c : {&out.policy_values.certificate, &out.certificate})
        require_tolerance(*c, opt.tolerance, tie_advice());
    }
  }
}

/// selfish_components' last part: V* (given, or solved) and the loss V* - V^{pi~}.
template <class Scalar>
void selfish_loss(const DecomposedMdp<Scalar>& mdp, const OptimalOptions& opt,
                  SelfishComponents<Scalar>& out, const OptimalValues<Scalar>* optimal_total) {
  const int S = mdp.num_states(), K = mdp.num_components();
  out.optimal_total = optimal_total ? *optimal_total : solve_optimal(mdp, ones<Scalar>(K), opt);
  if (out.policy_values.certificate.has_values() && out.optimal_total.certificate.has_values()) {
    out.loss.assign(S, Scalar(0));
    for (int s = 0; s < S; ++s) out.loss[s] = out.optimal_total.v[s] - out.policy_values.total_v(s);
  }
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
SelfishComponents<double> selfish_values(const DecomposedMdp<double>& mdp,
                                         const OptimalOptions& options) {
  return selfish_values_impl(mdp, options);
}
SelfishComponents<double> selfish_components(const DecomposedMdp<double>& mdp,
                                             const OptimalOptions& options,
                                             const OptimalValues<double>* optimal_total) {
  return selfish_components_impl(mdp, options, optimal_total);
}
AllReferences all_references(const DecomposedMdp<double>& mdp, const OptimalOptions& options) {
  AllReferences r;
  const int K = mdp.num_components();
  const int threads = std::min(solver_threads(), K + 1);
  if (threads <= 1) {
    r.optimal = optimal_components(mdp, options);
    r.selfish = selfish_components(mdp, options, &r.optimal.total);
    return r;
  }
  // A queue of tasks; a task may queue the tasks its result makes ready (under the lock, so
  // that `outstanding` counts them before its own completion is counted).
  std::mutex m;
  std::condition_variable changed;
  std::deque<std::function<void()>> queue;
  int outstanding = 0;  // queued or running
  std::exception_ptr failed;
  auto push = [&](std::function<void()> f) {  // with m held
    queue.push_back(std::move(f));
    ++outstanding;
    changed.notify_one();
  };
  std::vector<OptimalValues<double>> selfish(static_cast<std::size_t>(K));
  int selfish_left = K;
  OptimalValues<double> total;
  {
    std::lock_guard<std::mutex> lock(m);
    for (int j = 0; j < K; ++j)
      push([&, j] {
        OptimalValues<double> v = selfish_component(mdp, options, j);
        std::lock_guard<std::mutex> done(m);
        selfish[static_cast<std::size_t>(j)] = std::move(v);
        if (--selfish_left == 0)
          push([&] {
            r.selfish = arbitrate_selfish(mdp, std::move(selfish));
            if (!r.selfish.policy.empty()) evaluate_selfish_policy(mdp, options, r.selfish);
          });
      });
    push([&] {
      total = solve_optimal(mdp, ones<double>(K), options);
      std::lock_guard<std::mutex> done(m);
      push([&] { r.optimal = finish_optimal_components(mdp, options, std::move(total)); });
    });
  }
  auto work = [&] {
    detail::SerialLoopsHere serial;
    std::unique_lock<std::mutex> lock(m);
    for (;;) {
      changed.wait(lock, [&] { return !queue.empty() || outstanding == 0; });
      if (queue.empty()) return;
      std::function<void()> task = std::move(queue.front());
      queue.pop_front();
      lock.unlock();
      try {
        task();
      } catch (...) {
        std::lock_guard<std::mutex> l(m);
        if (!failed) failed = std::current_exception();
      }
      lock.lock();
      if (--outstanding == 0) changed.notify_all();
    }
  };
  std::vector<std::thread> helpers;
  for (int t = 1; t < threads; ++t) helpers.emplace_back(work);
  work();
  for (auto& t : helpers) t.join();
  if (failed) std::rethrow_exception(failed);
  if (!r.selfish.policy.empty()) selfish_loss(mdp, options, r.selfish, &r.optimal.total);
  return r;
}

SelfishComponents<Rational> selfish_components(const DecomposedMdp<Rational>& mdp,
                                               const OptimalOptions& options,
                                               const OptimalValues<Rational>* optimal_total) {
  return selfish_components_impl(mdp, options, optimal_total);
}

}  // namespace qdecomp

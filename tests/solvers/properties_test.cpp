// RapidCheck properties over random well-formed rational models (tests/support/random_models.hpp).
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <string>

#include "qdecomp/solvers/components.hpp"
#include "support/random_models.hpp"

using namespace qdecomp;
using namespace qdecomp::testing;

TEST_CASE("decomposition identity: sum_j Q_j^pi = Q^pi", "[solvers][property]") {
  rc::prop("exact in rationals", [] {
    const auto mdp = *gen_model();
    const auto pol = *gen_policy(mdp);
    const auto per = evaluate_policy(mdp, pol);
    RC_ASSERT(per.certificate.accuracy == Accuracy::exact);
    const auto total =
        detail::evaluate_columns(mdp, pol, {std::vector<Rational>(mdp.num_components(), 1)}, {});
    for (int s = 0; s < mdp.num_states(); ++s) {
      RC_ASSERT(per.total_v(s) == total.V(0, s));
      for (int a = 0; a < mdp.num_actions(); ++a) RC_ASSERT(per.total_q(s, a) == total.Q(0, s, a));
    }
  });
}

TEST_CASE(
    "decomposition identity: every double evaluation's certificate contains the exact "
    "value",
    "[solvers][property]") {
  // one property per linear method (a generated parameter: a failure names it)
  const LinearMethod method = GENERATE(LinearMethod::sparse_lu, LinearMethod::iterative);
  const std::string name =
      method == LinearMethod::sparse_lu ? "sparse LU" : "iterative (Gauss-Seidel)";
  rc::prop("evaluation by " + name + ": every certificate contains the exact value", [method] {
    const auto mdp = *gen_model();
    const auto pol = *gen_policy(mdp);
    const auto exact = evaluate_policy(mdp, pol);
    const auto md = mdp.convert<double>();
    const auto pd = to_double(pol);
    EvaluationOptions eo;
    eo.method = method;
    const auto ev = evaluate_policy(md, pd, eo);
    RC_ASSERT(ev.certificate.accuracy == Accuracy::certified_bound);
    for (int j = 0; j < mdp.num_components(); ++j)
      for (int s = 0; s < mdp.num_states(); ++s) {
        RC_ASSERT(within(ev.V(j, s), exact.V(j, s), ev.component_bound[j]));
        for (int a = 0; a < mdp.num_actions(); ++a)
          if (mdp.is_available(s, a))
            RC_ASSERT(within(ev.Q(j, s, a), exact.Q(j, s, a), ev.component_bound[j]));
      }
  });
}

TEST_CASE("optimal and selfish references: identities and bounds", "[solvers][property]") {
  rc::prop("sum_j Q*_j = Q*, Q~_j >= Q*_j, sum_j Q~_j >= Q* (exact)", [] {
    const auto mdp = *gen_model();
    const auto opt = optimal_components(mdp);
    RC_ASSERT(opt.certificate.accuracy == Accuracy::exact);
    const auto self = selfish_components(mdp);
    RC_ASSERT(self.certificate.accuracy == Accuracy::exact);
    for (int s = 0; s < mdp.num_states(); ++s) {
      if (mdp.is_terminal(s)) continue;
      RC_ASSERT(self.loss[s] >= 0);
      for (int a = 0; a < mdp.num_actions(); ++a) {
        if (!mdp.is_available(s, a)) continue;
        RC_ASSERT(opt.components.total_q(s, a) == opt.total.Q(s, a));
        for (int j = 0; j < mdp.num_components(); ++j)
          RC_ASSERT(self.selfish[j].Q(s, a) >= opt.components.Q(j, s, a));
        RC_ASSERT(self.selfish_sum(s, a) >= opt.total.Q(s, a));
      }
    }
  });
}

TEST_CASE("solvers agree: PI - VI and exact - within their certificates", "[solvers][property]") {
  // one property per solver configuration (generated parameters: a failure names it); the
  // scheme is value iteration's (policy iteration does not read it)
  const auto [method, scheme, name] =
      GENERATE(table<OptimalMethod, ValueIterationScheme, const char*>(
          {{OptimalMethod::policy_iteration, ValueIterationScheme::jacobi, "policy iteration"},
           {OptimalMethod::value_iteration, ValueIterationScheme::jacobi,
            "value iteration, Jacobi"},
           {OptimalMethod::value_iteration, ValueIterationScheme::gauss_seidel,
            "value iteration, Gauss-Seidel"},
           {OptimalMethod::value_iteration, ValueIterationScheme::topological,
            "value iteration, topological"}}));
  rc::prop(std::string(name) + ": every double certificate contains the exact rational value",
           [method = method, scheme = scheme] {
             const auto mdp = *gen_model();
             const auto exact = solve_optimal_total(mdp);
             RC_ASSERT(exact.certificate.accuracy == Accuracy::exact);
             const auto md = mdp.convert<double>();
             OptimalOptions o;
             o.method = method;
             o.scheme = scheme;
             const auto r = solve_optimal_total(md, o);
             RC_ASSERT(r.certificate.accuracy == Accuracy::certified_bound);
             RC_ASSERT(r.certificate.bound <= 1e-8);
             for (int s = 0; s < mdp.num_states(); ++s) {
               RC_ASSERT(within(r.v[s], exact.v[s], r.certificate.bound));
               for (int a = 0; a < mdp.num_actions(); ++a)
                 if (mdp.is_available(s, a))
                   RC_ASSERT(within(r.Q(s, a), exact.Q(s, a), r.certificate.bound));
               if (mdp.is_terminal(s)) continue;
               // the exact optimal actions are all among the double solver's tied actions
               for (int a : exact.tied[s])
                 RC_ASSERT(std::find(r.tied[s].begin(), r.tied[s].end(), a) != r.tied[s].end());
               if (exact.tied[s].size() == 1 && r.tied[s].size() == 1)
                 RC_ASSERT(r.policy[s] == exact.policy[s]);
             }
           });
}

TEST_CASE("policy iteration: monotone improvement", "[solvers][property]") {
  rc::prop("policy iteration improves monotonically", [] {
    const auto mdp = *gen_model();
    OptimalOptions o;
    o.record_steps = true;
    const auto r = solve_optimal_total(mdp, o);
    for (std::size_t k = 1; k < r.step_values.size(); ++k)
      for (int s = 0; s < mdp.num_states(); ++s)
        RC_ASSERT(r.step_values[k][s] >= r.step_values[k - 1][s]);
  });
}

TEST_CASE("gamma = 1 models with a proper policy", "[solvers][property]") {
  rc::prop("exact and double agree within the certificate", [] {
    const auto mdp = *gen_model(true);
    const auto exact = solve_optimal_total(mdp);
    if (!exact.certificate.has_values()) {
      // only allowed for gamma = 1: the optimum is +infinity (a non-negative cycle with a
      // positive reward), or PI meets an improper policy (SSP assumption violated)
      RC_ASSERT(mdp.gamma() == 1);
      RC_ASSERT((exact.certificate.status == SolveStatus::improper_policy ||
                 exact.certificate.status == SolveStatus::unbounded));
      return;
    }
    const auto r = solve_optimal_total(mdp.convert<double>());
    RC_ASSERT(r.certificate.has_values());
    if (r.certificate.accuracy == Accuracy::certified_bound)
      for (int s = 0; s < mdp.num_states(); ++s)
        RC_ASSERT(within(r.v[s], exact.v[s], r.certificate.bound));
  });
}

TEST_CASE("policy iteration from a given initial policy: the same certified values",
          "[solvers][property]") {
  rc::prop("any valid start, and an invalid one ignored", [] {
    const auto mdp = *gen_model(true);
    const auto exact = solve_optimal_total(mdp);
    const auto md = mdp.convert<double>();
    // a random valid start (gamma = 1: used only if proper; either way the result must hold)
    std::vector<int> start(mdp.num_states(), -1);
    for (int s = 0; s < mdp.num_states(); ++s) {
      if (mdp.is_terminal(s)) continue;
      const auto avail = mdp.available_actions(s);
      start[s] = avail[*rc::gen::inRange<std::size_t>(0, avail.size())];
    }
    OptimalOptions o;
    o.initial_policy = start;
    const auto r = solve_optimal_total(md, o);
    const auto from_default = solve_optimal_total(md, OptimalOptions{});
    // whatever it proves holds; and it proves what the default start proves
    if (r.certificate.accuracy == Accuracy::certified_bound && exact.certificate.has_values())
      for (int s = 0; s < mdp.num_states(); ++s)
        RC_ASSERT(within(r.v[s], exact.v[s], r.certificate.bound));
    if (from_default.certificate.accuracy == Accuracy::certified_bound)
      RC_ASSERT(r.certificate.accuracy == Accuracy::certified_bound);
    // an action out of range: ignored (the default start), the same result as without it
    std::vector<int> bad = start;
    for (int s = 0; s < mdp.num_states(); ++s)
      if (!mdp.is_terminal(s)) bad[s] = mdp.num_actions();
    OptimalOptions ob;
    ob.initial_policy = bad;
    const auto rb = solve_optimal_total(md, ob);
    RC_ASSERT(rb.v == from_default.v);
    RC_ASSERT(rb.policy == from_default.policy);
  });
}

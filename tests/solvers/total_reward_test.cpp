// gamma = 1 with rewards of both signs and zero-reward loops (docs/solvers.md, "gamma = 1"):
// whatever the solver reports as converged must be the optimum over ALL deterministic stationary
// policies, improper ones included (tests/support/policy_enumeration.hpp values each from its
// chain), and "exact" must never label a value that is not that optimum. Where the optimum is
// +infinity or undefined, the solver must not report converged values. Completeness is measured
// too: on most generated models with a finite optimum the solver must prove it (zero-reward end
// components collapsed, or the SSP assumption proven), not merely decline.
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/optimal.hpp"
#include "support/policy_enumeration.hpp"
#include "support/random_models.hpp"

using namespace qdecomp;
using qdecomp::testing::TotalValue;

namespace {

/// Rewards in {0 (half the time), +-1/2, +-1, 2}: zero loops, positive cycles and mixed cycles
/// all occur; K = 2 components whose sum is the reward, split as (r + x, -x) in half the models
/// (so Q*_j walks are free of component rewards in the other half).
rc::Gen<DecomposedMdp<Rational>> gen_mixed_model() {
  const std::vector<Rational> nonzero{Rational(1, 2), Rational(-1, 2), 1, -1, 2};
  std::vector<Rational> values{0, 0, 0, 0};
  values.insert(values.end(), nonzero.begin(), nonzero.end());
  return qdecomp::testing::gen_total_reward_model(values, 2, nonzero);
}

}  // namespace

TEST_CASE("gamma = 1 with mixed signs: V* is the optimum over all policies or is not claimed",
          "[solvers][property]") {
  int finite_models = 0, proven = 0;
  rc::prop("exact and double solvers against policy enumeration", [&] {
    const auto m = *gen_mixed_model();
    const int n = m.num_states();
    const std::vector<Rational> ones{Rational(1), Rational(1)};
    const auto best = qdecomp::testing::optimum_over_policies(m, ones);
    bool finite = true, open = false;
    for (int s = 0; s < n; ++s) {
      if (m.is_terminal(s)) continue;
      finite = finite && best[s].kind == TotalValue::finite;
      open = open || best[s].kind == TotalValue::plus_inf || best[s].kind == TotalValue::undefined;
    }
    const auto r = solve_optimal_total(m);
    const auto d = solve_optimal_total(m.convert<double>());
    if (!finite) {
      // +infinity, undefined or -infinity somewhere: never a converged answer
      RC_ASSERT(r.certificate.status != SolveStatus::converged);
      RC_ASSERT(!d.certificate.meets_request());
      if (open) RC_ASSERT(r.certificate.accuracy != Accuracy::exact);
      return;
    }
    ++finite_models;
    if (r.certificate.accuracy == Accuracy::exact) {
      RC_ASSERT(r.certificate.status == SolveStatus::converged);
      ++proven;
      for (int s = 0; s < n; ++s)
        if (!m.is_terminal(s)) RC_ASSERT(r.v[s] == best[s].value);
      // the returned policy attains the optimum (proper unless only staying forever does)
      const auto pv = qdecomp::testing::total_reward_value(m, r.policy, ones);
      for (int s = 0; s < n; ++s)
        if (!m.is_terminal(s)) {
          RC_ASSERT(pv[s].kind == TotalValue::finite);
          RC_ASSERT(pv[s].value == best[s].value);
        }
    }
    if (d.certificate.accuracy == Accuracy::certified_bound) {
      RC_ASSERT(r.certificate.accuracy == Accuracy::exact);  // double proves no more than exact
      for (int s = 0; s < n; ++s)
        if (!m.is_terminal(s))
          RC_ASSERT(qdecomp::testing::within(d.v[s], best[s].value, d.certificate.bound));
    }
    // Q*_j of the exact convention: equal in double within the per-component bounds
    const auto xc = optimal_components(m);
    const auto dc = optimal_components(m.convert<double>());
    if (xc.components.certificate.accuracy == Accuracy::exact &&
        dc.components.certificate.accuracy == Accuracy::certified_bound)
      for (int j = 0; j < 2; ++j)
        for (int s = 0; s < n; ++s)
          RC_ASSERT(qdecomp::testing::within(dc.components.V(j, s), xc.components.V(j, s),
                                             dc.components.component_bound[j]));
  });
  // Completeness, a regression guard rather than a tolerance (the seed is fixed, so the count
  // is deterministic): the optimum is proven exactly on 71 of the 72 models where it is finite
  // with the ctest seed, and on 197 of 205 with RC_PARAMS="seed=20030821 max_success=300". It
  // guards the SSP proofs as a whole; the collapse of zero-reward end components matters on
  // few of these models (70 of 72 without it), and is tested on the hand models instead
  // (tests/cli/certificate_invariant_test.cpp: end_component_trap, zero_loop_positive).
  WARN("finite optimum on " << finite_models << " models, proven exactly on " << proven);
  CHECK(finite_models >= 30);
  CHECK(proven >= finite_models * 9 / 10);
}

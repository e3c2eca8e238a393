// gamma = 1 with rewards <= 0 (a "negative" model, e.g. a cost component that standing still
// avoids): the solvers' V* must be the optimum over ALL deterministic policies, improper ones
// included. The independent reference (tests/support/policy_enumeration.hpp) enumerates every
// deterministic policy of a small model and values it directly from its chain.
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <optional>

#include "qdecomp/solvers/optimal.hpp"
#include "support/policy_enumeration.hpp"
#include "support/random_models.hpp"

using namespace qdecomp;

namespace {

/// Rewards in {0, -1/2, -1, -2}: zeros are frequent, so zero-reward loops occur.
rc::Gen<DecomposedMdp<Rational>> gen_negative_model() {
  return qdecomp::testing::gen_total_reward_model({0, Rational(-1, 2), -1, -2}, 1, {});
}

}  // namespace

TEST_CASE("negative models: V* is the best over all deterministic policies",
          "[solvers][property]") {
  rc::prop("exact solver equals policy enumeration", [] {
    const auto m = *gen_negative_model();
    const int n = m.num_states();
    const auto best = qdecomp::testing::optimum_over_policies(m, {Rational(1)});
    bool finite = true;
    for (int s = 0; s < n; ++s) {
      RC_ASSERT(best[s].kind != qdecomp::testing::TotalValue::plus_inf);
      RC_ASSERT(best[s].kind != qdecomp::testing::TotalValue::undefined);
      finite = finite && best[s].kind == qdecomp::testing::TotalValue::finite;
    }
    const auto r = solve_optimal_total(m);
    if (!finite) {
      // some state has V* = -infinity: the solver must not report numbers for it
      RC_ASSERT(!r.certificate.has_values());
      return;
    }
    RC_ASSERT(r.certificate.accuracy == Accuracy::exact);
    for (int s = 0; s < n; ++s) RC_ASSERT(r.v[s] == best[s].value);
    const auto d = solve_optimal_total(m.convert<double>());
    RC_ASSERT(d.certificate.has_values());
    for (int s = 0; s < n; ++s)
      RC_ASSERT(qdecomp::testing::within(d.v[s], best[s].value, d.certificate.bound));
  });
}

// The paths the solvers take only on large models (more than 2^17 transitions: ordered
// Gauss-Seidel, value-iteration warm start of gamma = 1 policy iteration, iterate-first
// evaluation, looser intermediate evaluations) against the small-model path on the same
// model: forcing sparse LU for every evaluation. Both answers are certified, so they must
// agree within the sum of their bounds, and choose the same action wherever neither reports
// a tie. The model: a random 3,000-state, 8-action, 6-successor model (144,000 transitions,
// above the 2^17 threshold) with 30 terminal states and gamma = 1, every reward shifted by
// -101/100 so that all are negative (the SSP assumption holds: improper policies cost
// infinity).
#include <catch2/catch.hpp>

#include "qdecomp/solvers/optimal.hpp"
#include "qdecomp/worlds/random_mdp.hpp"
#include "support/random_models.hpp"

using namespace qdecomp;

TEST_CASE("large-model solver paths agree with forced sparse LU", "[solvers]") {
  RandomMdpOptions o;
  o.states = 3000;
  o.actions = 8;
  o.successors = 6;
  o.components = 1;
  o.terminal_states = 30;
  o.gamma = Rational(1);
  o.seed = 5;
  const auto base = random_mdp_double(o);
  REQUIRE(base.num_entries() > (std::int64_t{1} << 17));
  DecomposedMdpBuilder<double> b(base.num_states(), base.num_actions(), base.component_names());
  // The shifted double model is taken as exact (both solves see the same numbers).
  b.set_gamma(1.0);
  for (int s = 0; s < base.num_states(); ++s) {
    if (base.is_terminal(s)) {
      b.set_terminal(s);
      continue;
    }
    for (int a = 0; a < base.num_actions(); ++a) {
      const auto p = base.pair(s, a);
      for (auto e = base.row_begin(p); e < base.row_end(p); ++e)
        b.add_transition(s, a, base.next_state(e), base.probability(e), {base.reward(e, 0) - 1.01});
    }
  }
  const auto mdp = b.build();

  const auto fast = solve_optimal_total(mdp);
  OptimalOptions lu;
  lu.evaluation.method = LinearMethod::sparse_lu;
  const auto reference = solve_optimal_total(mdp, lu);
  REQUIRE(fast.certificate.has_values());
  REQUIRE(reference.certificate.has_values());
  CHECK(fast.ssp_certified);
  CHECK(fast.certificate.bound < 1e-8);
  const double both = fast.certificate.bound + reference.certificate.bound;
  int compared = 0;
  for (int s = 0; s < mdp.num_states(); ++s) {
    CHECK(std::abs(fast.v[s] - reference.v[s]) <= both);
    if (mdp.is_terminal(s)) continue;
    if (fast.tied[s].size() == 1 && reference.tied[s].size() == 1) {
      CHECK(fast.policy[s] == reference.policy[s]);
      ++compared;
    }
  }
  CHECK(compared > mdp.num_states() / 2);
}

#include <catch2/catch.hpp>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/graph.hpp"

using namespace qdecomp;

TEST_CASE("builder rejects probabilities that do not sum to one", "[mdp]") {
  DecomposedMdpBuilder<Rational> b(2, 1, {"r"});
  b.set_gamma(Rational(1, 2)).set_terminal(1);
  b.add_transition(0, 0, 1, Rational(1, 3), {Rational(1)});
  b.add_transition(0, 0, 0, Rational(1, 3), {Rational(0)});
  REQUIRE_THROWS_WITH(b.build(),
                      Catch::Contains("transition (s=0, a=0): probabilities sum to 2/3"));
}

namespace {

/// A 3-state model (state 2 terminal, (1, a1) declared unavailable) built with add_transition.
DecomposedMdpBuilder<double> rows_example() {
  DecomposedMdpBuilder<double> b(3, 2, {"x", "y"});
  b.set_gamma(0.9).set_terminal(2).set_unavailable(1, 1);
  return b;
}

}  // namespace

TEST_CASE("builder: set_rows gives the model add_transition gives - and checks the same rules",
          "[mdp]") {
  // rows of pairs (0,a0) (0,a1) (1,a0) (1,a1) (2,a0) (2,a1)
  const std::vector<std::int64_t> offsets = {0, 2, 3, 4, 4, 4, 4};
  const std::vector<int> next = {0, 2, 1, 2};
  const std::vector<double> probability = {0.25, 0.75, 1, 1};
  const std::vector<double> reward = {1, 2, 3, 4, 5, 6, 7, 8};
  auto by_transitions = rows_example();
  for (std::size_t e = 0; e < next.size(); ++e) {
    const std::int64_t p =
        std::upper_bound(offsets.begin(), offsets.end(), static_cast<std::int64_t>(e)) -
        offsets.begin() - 1;
    by_transitions.add_transition(static_cast<int>(p / 2), static_cast<int>(p % 2), next[e],
                                  probability[e], {reward[2 * e], reward[2 * e + 1]});
  }
  const auto want = by_transitions.build();
  auto by_rows = rows_example();
  by_rows.set_rows(offsets, next, probability, reward);
  const auto got = by_rows.build();
  REQUIRE(std::vector(got.row_offsets().begin(), got.row_offsets().end()) == offsets);
  REQUIRE(std::vector(want.row_offsets().begin(), want.row_offsets().end()) == offsets);
  REQUIRE(std::vector(got.next_states().begin(), got.next_states().end()) == next);
  REQUIRE(std::vector(want.next_states().begin(), want.next_states().end()) == next);
  REQUIRE(std::vector(got.probabilities().begin(), got.probabilities().end()) ==
          std::vector(want.probabilities().begin(), want.probabilities().end()));
  REQUIRE(std::vector(got.rewards().begin(), got.rewards().end()) == reward);
  REQUIRE(got.declared_unavailable(1, 1));
  REQUIRE(got.is_terminal(2));

  // each broken rule, with the message add_transition/build gives (no source line)
  struct Case {
    std::vector<std::int64_t> offsets;
    std::vector<int> next;
    std::vector<double> probability;
    const char* message;
  };
  const Case cases[] = {
      {{0, 2, 3, 4, 4, 4, 4}, {2, 2, 1, 2}, {0.25, 0.75, 1, 1}, "duplicate entry for next state 2"},
      {{0, 2, 3, 4, 4, 4, 4}, {2, 0, 1, 2}, {0.25, 0.75, 1, 1}, "not sorted by next state"},
      {{0, 2, 3, 4, 4, 4, 4}, {0, 2, 1, 2}, {0.25, 0.5, 1, 1}, "probabilities sum to"},
      {{0, 2, 3, 4, 4, 4, 4}, {0, 3, 1, 2}, {0.25, 0.75, 1, 1}, "next state 3 out of range"},
      {{0, 2, 3, 4, 4, 4, 4}, {0, 2, 1, 2}, {0.25, 0.75, 1, -1}, "must be positive"},
      {{0, 2, 3, 3, 4, 4, 4}, {0, 2, 1, 2}, {0.25, 0.75, 1, 1}, "declared unavailable"},
      {{0, 2, 3, 3, 3, 4, 4}, {0, 2, 1, 2}, {0.25, 0.75, 1, 1}, "is terminal"},
      {{0, 2, 2, 4, 4, 4, 4}, {0, 2, 1, 2}, {0.25, 0.75, 1, 1}, "(s=0, a=1): no transitions"},
      {{0, 2, 3, 4, 4, 4}, {0, 2, 1, 2}, {0.25, 0.75, 1, 1}, "array sizes do not match"},
      {{0, 3, 2, 4, 4, 4, 4}, {0, 2, 1, 2}, {0.25, 0.75, 1, 1}, "row offsets decrease"},
  };
  for (const auto& c : cases) {
    INFO(c.message);
    auto b = rows_example();
    b.set_rows(c.offsets, c.next, c.probability, reward);
    REQUIRE_THROWS_WITH(b.build(), Catch::Contains(c.message));
  }
  auto twice = rows_example();
  twice.set_rows(offsets, next, probability, reward);
  REQUIRE_THROWS_WITH(twice.add_transition(0, 0, 0, 1.0, {0.0, 0.0}),
                      Catch::Contains("add_transition after set_rows"));
}

#include <catch2/catch.hpp>

#include "mdp/decomposed_mdp.hpp"
#include "mdp/graph.hpp"

using namespace qdecomp;

TEST_CASE("builder rejects probabilities that do not sum to one", "[mdp]") {
  DecomposedMdpBuilder<Rational> b(2, 1, {"r"});
  b.set_gamma(Rational(1, 2)).set_terminal(1);
  b.add_transition(0, 0, 1, Rational(1, 3), {Rational(1)});
  b.add_transition(0, 0, 0, Rational(1, 3), {Rational(0)});
  REQUIRE_THROWS_WITH(b.build(),
                      Catch::Contains("transition (s=0, a=0): probabilities sum to 2/3"));
}

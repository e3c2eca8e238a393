#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include "qdecomp/mdp/arbitrator.hpp"
#include "qdecomp/mdp/rational.hpp"

using namespace qdecomp;

TEST_CASE("arbitrator: argmax of the sum - lowest index on ties", "[mdp]") {
  // Section 1's example in one state: dollars prefer Left, euros Right, the sum prefers Up.
  const std::vector<std::vector<Rational>> q = {{1, Rational(3, 5), 0, 0},
                                                {0, Rational(3, 5), 1, 0}};
  CHECK(arbitrate<Rational>(q, {0, 1, 2, 3}) == 1);
  CHECK(arbitrate<Rational>(q, {0, 2, 3}) == 0);  // Left and Right tie at 1: lowest index
  CHECK(arbitrate<Rational>(q, {3}) == 3);
  CHECK(arbitrate<Rational>(q, {}) == -1);
}

TEST_CASE("arbitrator: adding a state-only function to one Q_j never changes the choice",
          "[mdp][property]") {
  rc::prop("exact rationals", [] {
    const int K = *rc::gen::inRange(1, 4), A = *rc::gen::inRange(1, 6);
    std::vector<std::vector<Rational>> q(K, std::vector<Rational>(A));
    for (auto& row : q)
      for (auto& x : row) {
        x = Rational(*rc::gen::inRange(-5, 6), *rc::gen::inRange(1, 4));
        x.canonicalize();
      }
    std::vector<int> actions;
    for (int a = 0; a < A; ++a)
      if (*rc::gen::arbitrary<bool>() || a == 0) actions.push_back(a);
    const int before = arbitrate<Rational>(q, actions);
    const int j = *rc::gen::inRange(0, K);
    Rational f(*rc::gen::inRange(-100, 101), *rc::gen::inRange(1, 10));
    f.canonicalize();
    for (auto& x : q[j]) x += f;
    RC_ASSERT(arbitrate<Rational>(q, actions) == before);
  });
}

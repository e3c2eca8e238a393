// Models from arrays (src/mdp/array_model.hpp): the exactness rules of the model file applied
// to doubles, merging, snapping and the refusals. Expected values are exact rationals worked
// out by hand in the comments.
#include <catch2/catch.hpp>

#include <sstream>

#include "mdp/array_model.hpp"
#include "mdp/model_io.hpp"

using namespace qdecomp;

namespace {

/// Two states, one action, one component; state 1 terminal.
ArrayTransitions two_state(std::vector<double> probabilities, std::vector<double> rewards,
                           std::vector<int> next) {
  ArrayTransitions t;
  t.num_states = 2;
  t.num_actions = 1;
  t.components = {"c"};
  t.gamma = Rational(9, 10);
  t.terminal = {0, 1};
  for (std::size_t i = 0; i < probabilities.size(); ++i) {
    t.s.push_back(0);
    t.a.push_back(0);
    t.next.push_back(next[i]);
    t.probability.push_back(shortest_decimal(probabilities[i]));
    t.reward.push_back(shortest_decimal(rewards[i]));
  }
  return t;
}

}  // namespace

TEST_CASE("array model: a double is its shortest decimal", "[mdp][array]") {
  CHECK(shortest_decimal(0.1) == Rational(1, 10));
  CHECK(shortest_decimal(0.7) == Rational(7, 10));
  CHECK(shortest_decimal(-2.5e-3) == Rational(-1, 400));
  CHECK(shortest_decimal(3.0) == Rational(3));
  CHECK_THROWS_WITH(shortest_decimal(std::nan(""), "P[0]"), Catch::Contains("P[0]: NaN"));
  CHECK_THROWS_WITH(shortest_decimal(HUGE_VAL, "R"), Catch::Contains("infinite"));
}

TEST_CASE("array model: rows of decimals summing to 1 are accepted exactly", "[mdp][array]") {
  // the binary values of 0.1, 0.2 and 0.7 do not sum to 1, but 1/10 + 2/10 + 7/10 = 1
  REQUIRE(from_double_exact(0.1) + from_double_exact(0.2) + from_double_exact(0.7) != 1);
  ArrayTransitions t = two_state({0.1, 0.2, 0.7}, {1, 2, 3}, {0, 1, 1});
  ArrayModelReport rep;
  const auto m = build_array_model(t, {}, &rep);
  // (0,0)->1 merged: p = 0.9, r = (0.2 * 2 + 0.7 * 3) / 0.9 = 2.5 / 0.9 = 25/9
  REQUIRE(m.row_end(0) - m.row_begin(0) == 2);
  CHECK(m.probability(m.row_begin(0)) == Rational(1, 10));
  CHECK(m.probability(m.row_begin(0) + 1) == Rational(9, 10));
  CHECK(m.reward(m.row_begin(0) + 1, 0) == Rational(25, 9));
  CHECK(rep.merged == 1);
  CHECK(rep.snapped_rows == 0);
  // the same model the file would give: write it and read it back
  std::stringstream f;
  write_model(f, m);
  CHECK(read_model(f, "round trip").num_entries() == 2);
}

TEST_CASE("array model: refusals name the row, snapping is explicit", "[mdp][array]") {
  // 1/3 as a double is 0.3333333333333333 (16 digits): three of them sum to 1 - 10^-16
  const double third = 1.0 / 3;
  ArrayTransitions t = two_state({third, third, third}, {0, 0, 0}, {0, 1, 1});
  CHECK_THROWS_WITH(build_array_model(t), Catch::Contains("row (s=0, a=0)") &&
                                              Catch::Contains("not exactly 1") &&
                                              Catch::Contains("ask to snap"));
  ArrayModelOptions snap;
  snap.snap = true;
  ArrayModelReport rep;
  const auto m = build_array_model(t, snap, &rep);
  CHECK(rep.snapped_rows == 1);
  CHECK(rep.max_snap == Approx(1e-16).epsilon(1e-6));
  // after merging, the row is {0 -> 1/3-ish, 1 -> 2/3-ish}; the largest (next = 1) takes the
  // difference: 1 - 0.3333333333333333 exactly
  CHECK(m.probability(m.row_begin(0) + 1) == 1 - shortest_decimal(third));
  // beyond the tolerance snapping refuses too
  ArrayTransitions far = two_state({0.5, 0.4}, {0, 0}, {0, 1});
  CHECK_THROWS_WITH(build_array_model(far, snap), Catch::Contains("snap tolerance"));
  // out of range, negative probability, mismatched lengths
  ArrayTransitions bad = two_state({0.5, 0.5}, {0, 0}, {0, 2});
  CHECK_THROWS_WITH(build_array_model(bad), Catch::Contains("out of range"));
  ArrayTransitions neg = two_state({1.5, -0.5}, {0, 0}, {0, 1});
  CHECK_THROWS_WITH(build_array_model(neg), Catch::Contains("outside [0, 1]"));
  ArrayTransitions len = two_state({1.0}, {0}, {1});
  len.reward.push_back(Rational(1));
  CHECK_THROWS_WITH(build_array_model(len), Catch::Contains("entries x components"));
}

TEST_CASE("array model: zero entries and terminal rows are dropped and counted", "[mdp][array]") {
  ArrayTransitions t = two_state({1.0, 0.0}, {5, 7}, {1, 0});
  // state 1 is terminal; an absorbing self-loop there is dropped
  t.s.push_back(1);
  t.a.push_back(0);
  t.next.push_back(1);
  t.probability.push_back(Rational(1));
  t.reward.push_back(Rational(0));
  ArrayModelReport rep;
  const auto m = build_array_model(t, {}, &rep);
  CHECK(rep.zero_dropped == 1);
  CHECK(rep.terminal_dropped == 1);
  CHECK(m.is_terminal(1));
  CHECK(m.num_entries() == 1);
  CHECK(m.reward(0, 0) == 5);
  CHECK(rep.text().find("1 with probability 0 dropped") != std::string::npos);
}

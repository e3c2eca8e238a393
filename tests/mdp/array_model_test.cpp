// Models from arrays (src/mdp/array_model.hpp): the exactness rules of the model file applied
// to doubles, merging, snapping and the refusals. Expected values are exact rationals worked
// out by hand in the comments.
#include <catch2/catch.hpp>

#include <sstream>

#include "qdecomp/mdp/array_model.hpp"
#include "qdecomp/mdp/model_io.hpp"

#include <rapidcheck.h>
#include <rapidcheck/catch.h>
#include <bit>
#include <cmath>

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

TEST_CASE("array model: refusals name the row - snapping is explicit", "[mdp][array]") {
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

namespace {

/// The rational path of the same doubles (what build_array_model_fast must equal).
ArrayTransitions as_rationals(const DoubleTransitions& d) {
  ArrayTransitions t;
  t.num_states = d.num_states;
  t.num_actions = d.num_actions;
  t.components = d.components;
  t.gamma = d.gamma;
  t.s = d.s;
  t.a = d.a;
  t.next = d.next;
  for (double p : d.probability) t.probability.push_back(shortest_decimal(p));
  for (double r : d.reward) t.reward.push_back(shortest_decimal(r));
  t.terminal = d.terminal;
  return t;
}

bool bitwise_equal(const DecomposedMdp<double>& x, const DecomposedMdp<double>& y) {
  auto bits = [](double v) { return std::bit_cast<std::uint64_t>(v); };
  if (x.num_entries() != y.num_entries() || bits(x.gamma()) != bits(y.gamma()) ||
      x.representation_error() != y.representation_error())
    return false;
  for (std::int64_t p = 0; p <= x.num_pairs(); ++p)
    if (x.row_offsets()[p] != y.row_offsets()[p]) return false;
  for (std::int64_t e = 0; e < x.num_entries(); ++e) {
    if (x.next_state(e) != y.next_state(e) || bits(x.probability(e)) != bits(y.probability(e)))
      return false;
    for (int j = 0; j < x.num_components(); ++j)
      if (bits(x.reward(e, j)) != bits(y.reward(e, j))) return false;
  }
  for (int s = 0; s < x.num_states(); ++s)
    if (x.is_terminal(s) != y.is_terminal(s)) return false;
  return true;
}

}  // namespace

TEST_CASE("array model: the double path equals the exact path converted - bitwise",
          "[mdp][array]") {
  rc::prop("fast == exact path", [] {
    DoubleTransitions d;
    d.num_states = *rc::gen::inRange(2, 6);
    d.num_actions = *rc::gen::inRange(1, 3);
    d.components = {"x", "y"};
    d.gamma = Rational(*rc::gen::inRange(1, 1000), 1000);
    d.terminal.assign(static_cast<std::size_t>(d.num_states), 0);
    d.terminal.back() = 1;
    for (int s = 0; s < d.num_states - 1; ++s)
      for (int a = 0; a < d.num_actions; ++a) {
        // two decimals k/10^p and 1 - k/10^p, given as their nearest doubles
        const int p = *rc::gen::inRange(1, 8);
        const int scale = static_cast<int>(std::pow(10, p));
        const int k = *rc::gen::inRange(1, scale);
        const double p1 = std::stod(
            "0." + std::string(static_cast<std::size_t>(p) - std::to_string(k).size(), '0') +
            std::to_string(k));
        const double p2 = to_double_nearest(Rational(scale - k, scale));
        for (const auto& [next, prob] : {std::pair{s, p1}, std::pair{d.num_states - 1, p2}}) {
          d.s.push_back(s);
          d.a.push_back(a);
          d.next.push_back(next);
          d.probability.push_back(prob);
          d.reward.push_back(*rc::gen::inRange(-1000, 1000) / 7.0);
          d.reward.push_back(*rc::gen::element(0.0, -0.0, 0.5, 1e-300, 3.0));
        }
      }
    ArrayModelReport fast_rep, exact_rep;
    const auto fast = build_array_model_fast(d, &fast_rep);
    RC_ASSERT(fast.has_value());
    const auto exact = build_array_model(as_rationals(d), {}, &exact_rep).convert<double>();
    RC_ASSERT(bitwise_equal(*fast, exact));
    RC_ASSERT(fast_rep.text() == exact_rep.text());
  });
}

TEST_CASE("array model: the double path declines what needs rationals", "[mdp][array]") {
  DoubleTransitions d;
  d.num_states = 2;
  d.num_actions = 1;
  d.components = {"c"};
  d.gamma = Rational(9, 10);
  d.terminal = {0, 1};
  auto with = [&](std::vector<double> p, std::vector<int> next) {
    DoubleTransitions x = d;
    for (std::size_t i = 0; i < p.size(); ++i) {
      x.s.push_back(0);
      x.a.push_back(0);
      x.next.push_back(next[i]);
      x.probability.push_back(p[i]);
      x.reward.push_back(1.0);
    }
    return x;
  };
  CHECK(build_array_model_fast(with({0.5, 0.5}, {0, 1})).has_value());
  CHECK_FALSE(build_array_model_fast(with({0.25, 0.25, 0.5}, {0, 0, 1})).has_value());  // merge
  CHECK_FALSE(build_array_model_fast(with({1.0 / 3, 2.0 / 3}, {0, 1})).has_value());    // sum
  CHECK_FALSE(build_array_model_fast(with({std::nan(""), 1.0}, {0, 1})).has_value());
  CHECK_FALSE(build_array_model_fast(with({1.0}, {2})).has_value());  // index
}

TEST_CASE("array model: an action without entries at a state is unavailable there",
          "[mdp][array]") {
  // array_model.hpp: "A non-terminal state with no entries for an action has that action
  // unavailable; one with none at all is refused". Two actions; state 0 gives entries for
  // action 0 only (found refused by the builder: convert of a DRN file whose states list
  // different choices)
  ArrayTransitions t = two_state({1.0}, {5}, {1});
  t.num_actions = 2;
  const auto m = build_array_model(t);
  CHECK(m.is_available(0, 0));
  CHECK_FALSE(m.is_available(0, 1));
  DoubleTransitions d;
  d.num_states = 2;
  d.num_actions = 2;
  d.components = {"c"};
  d.gamma = Rational(9, 10);
  d.terminal = {0, 1};
  d.s = {0};
  d.a = {0};
  d.next = {1};
  d.probability = {1.0};
  d.reward = {5};
  const auto fast = build_array_model_fast(d);
  REQUIRE(fast);
  CHECK_FALSE(fast->is_available(0, 1));
  // no entries at all at a non-terminal state: refused, naming it
  ArrayTransitions none = t;
  none.num_states = 3;
  none.terminal = {0, 1, 0};
  CHECK_THROWS_WITH(build_array_model(none), Catch::Contains("s=2"));
}

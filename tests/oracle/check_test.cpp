// Verdicts on learned tables (src/oracle/check.hpp) on examples/illusion.qdm, whose references
// are known by hand (the file's comment; tests/solvers/hand_models_test.cpp): gamma = 1/2,
// s0: stay (reward (1, 0), back to s0) or leave (reward (0, 3), to the terminal T).
//   Q~_first(s0) = (2, 0), Q~_second(s0) = (3/2, 3)   (each component's own optimum)
//   Q*_first(s0) = (1, 0), Q*_second(s0) = (3/2, 3)   (values under pi* = leave)
// The tables below are deterministic (no random draws): each entry's runs are the reference
// plus the offsets {+0.1, -0.1, +0.05, -0.05, 0}, mean exactly the reference up to rounding,
// sample sd sqrt(0.025 / 4) = 0.079.
#include <catch2/catch.hpp>

#include <cmath>
#include <sstream>
#include <string>

#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/oracle/check.hpp"

using namespace qdecomp;
using namespace qdecomp::oracle;

namespace {

DecomposedMdp<double> illusion() {
  return read_model_file(std::string(QDECOMP_TEST_DATA_DIR) + "/../../examples/illusion.qdm")
      .convert<double>();
}

/// reference[j][a] at s0 for the 5 runs, plus the offsets.
LearnedTables tables_around(const double (&q)[2][2], int runs = 5) {
  const double offsets[5] = {0.1, -0.1, 0.05, -0.05, 0};
  LearnedTables t;
  t.runs = runs;
  t.components = 2;
  t.states = 2;
  t.actions = 2;
  t.value.assign(static_cast<std::size_t>(runs) * 8, std::nan(""));
  for (int r = 0; r < runs; ++r)
    for (int j = 0; j < 2; ++j)
      for (int a = 0; a < 2; ++a) t.at(r, j, 0, a) = q[j][a] + (runs > 1 ? offsets[r % 5] : 0.0);
  return t;
}

constexpr double kTilde[2][2] = {{2, 0}, {1.5, 3}};
constexpr double kStar[2][2] = {{1, 0}, {1.5, 3}};

}  // namespace

TEST_CASE("check: tables around Q~_j pass against selfish and are closer to Q~_j", "[oracle]") {
  const auto m = illusion();
  CheckOptions o;
  const CheckResult r = check_tables(m, tables_around(kTilde), o);
  CHECK(r.entries.size() == 4);  // s0 x 2 actions x 2 components; T is terminal
  CHECK(r.passed == 4);
  CHECK(r.failed == 0);
  CHECK(r.pass());
  CHECK(r.closer_to == "Q~_j");
  CHECK(r.pi_tilde[0] == 0);  // stay
  CHECK(r.pi_star[0] == 1);   // leave
  // T is terminal: an initial value above every reference (max 3) exposes terminal bugs
  CHECK(r.suggested_initial_q == 4);
  CHECK(r.greedy[0] == 0);  // sums (3.5, 3): stay in every run
  CHECK(r.greedy_agreeing[0] == 5);
  // against optimal the first component's "stay" entry (2 vs 1) fails: the half-width is
  // t_4(1 - 1e-3/8) * 0.079 / sqrt(5), about 0.4 < 1
  o.against = CheckTarget::optimal;
  const CheckResult s = check_tables(m, tables_around(kTilde), o);
  CHECK(s.failed == 1);
  CHECK_FALSE(s.pass());
  CHECK(s.closer_to == "Q~_j");
  CHECK(s.inside_other == 4);
}

TEST_CASE("check: a local Q that learned Q*_j is caught and named", "[oracle]") {
  const auto m = illusion();
  const CheckResult r = check_tables(m, tables_around(kStar), {});
  CHECK(r.failed == 1);
  CHECK(r.closer_to == "Q*_j");
  CHECK(r.greedy[0] == 1);  // sums (2.5, 3): leave
  // with an allowance of 1.0 (a learner accepted to be within 1 of its limit) it passes
  CheckOptions o;
  o.allowance = 1.0;
  CHECK(check_tables(m, tables_around(kStar), o).pass());
}

TEST_CASE("check: the interval is the Bonferroni t-interval", "[oracle]") {
  const auto m = illusion();
  CheckOptions o;
  o.alpha = 0.01;
  const CheckResult r = check_tables(m, tables_around(kTilde), o);
  // M = 4 entries: t_4 quantile at 1 - 0.01 / (2 * 4) = 0.99875, 6.758253 (Simpson's rule on
  // the t_4 density and bisection, computed apart from Boost), times sd sqrt(0.00625)/sqrt(5)
  const double hw = 6.758253 * std::sqrt(0.00625) / std::sqrt(5.0);
  for (const auto& e : r.entries) CHECK(e.half_width == Approx(hw).epsilon(1e-5));
  CHECK(r.level == Approx(1 - 0.01 / 4));
  CHECK(r.statement.find("Bonferroni") != std::string::npos);
}

TEST_CASE("check: missing entries are unvisited - not failed - visits thresholds", "[oracle]") {
  const auto m = illusion();
  LearnedTables t = tables_around(kTilde);
  for (int r = 0; r < 5; ++r) t.at(r, 1, 0, 1) = std::nan("");  // never learned
  t.at(0, 0, 0, 1) = 100;  // one wild run: with visits 0 it is not used
  t.visits.assign(t.value.size(), 10);
  t.visits[((0 * 2 + 0) * 2 + 0) * 2 + 1] = 0;
  const CheckResult r = check_tables(m, t, {});
  CHECK(r.unvisited == 1);
  CHECK(r.failed == 0);
  for (const auto& e : r.entries)
    if (e.component == 0 && e.action == 1) CHECK(e.runs == 4);
  // the wild run counts when the threshold admits it: 5 runs, mean (100 - 0.1 + 0.05 - 0.05 +
  // 0) / 5 = 19.98 (its spread widens the interval, so the entry still passes: one wild run
  // out of five is what a t-interval cannot reject)
  CheckOptions o;
  o.min_visits = 0;
  for (const auto& e : check_tables(m, t, o).entries)
    if (e.component == 0 && e.action == 1) {
      CHECK(e.runs == 5);
      CHECK(e.mean == Approx(19.98));
    }
}

TEST_CASE("check: one run uses the stated tolerance", "[oracle]") {
  const auto m = illusion();
  LearnedTables t = tables_around(kTilde, 1);
  const CheckResult r = check_tables(m, t, {});
  CHECK(r.pass());
  CHECK(r.tolerance == Approx(0.03));  // 1e-2 * max(1, max |Q~| = 3)
  t.at(0, 0, 0, 0) += 0.05;
  CHECK_FALSE(check_tables(m, t, {}).pass());
  CheckOptions o;
  o.tolerance = 0.1;
  CHECK(check_tables(m, t, o).pass());
}

TEST_CASE("check: the CSV reader names the line and the field", "[oracle]") {
  const auto m = illusion();
  const std::string head = "# learned by my code\nrun,component,state,action,value\n";
  const LearnedTables t = read_tables_csv(
      head + "7,first,s0,stay,2.0\n7,first,s0,leave,0\n7,1,0,0,1.5\n3,second,s0,1,3\n", "t.csv", m);
  CHECK(t.runs == 2);  // runs 3 and 7, numbered in increasing order
  CHECK(t.get(1, 0, 0, 0) == 2.0);
  CHECK(t.get(1, 1, 0, 0) == 1.5);
  CHECK(t.get(0, 1, 0, 1) == 3.0);
  CHECK(std::isnan(t.get(0, 0, 0, 0)));
  CHECK_THROWS_WITH(read_tables_csv("run,component,state,value\n", "t.csv", m),
                    Catch::Contains("t.csv:1") && Catch::Contains("no column 'action'"));
  CHECK_THROWS_WITH(read_tables_csv(head + "1,first,s9,stay,1\n", "t.csv", m),
                    Catch::Contains("t.csv:3") && Catch::Contains("state 's9'"));
  CHECK_THROWS_WITH(read_tables_csv(head + "1,first,s0,stay,x\n", "t.csv", m),
                    Catch::Contains("t.csv:3") && Catch::Contains("value 'x'"));
  CHECK_THROWS_WITH(read_tables_csv(head + "1,first,s0,stay,nan\n", "t.csv", m),
                    Catch::Contains("not finite"));
  CHECK_THROWS_WITH(read_tables_csv(head + "1,first,s0,stay,1\n1,0,0,0,2\n", "t.csv", m),
                    Catch::Contains("t.csv:4") && Catch::Contains("repeats line 3"));
  CHECK_THROWS_WITH(read_tables_csv(head + "1,first,s0\n", "t.csv", m),
                    Catch::Contains("3 fields"));
  CHECK_THROWS_WITH(read_tables_csv(head, "t.csv", m), Catch::Contains("no entries"));
  CheckOptions bad;
  bad.alpha = 0;
  CHECK_THROWS_WITH(check_tables(m, tables_around(kTilde), bad), Catch::Contains("alpha"));
}

TEST_CASE("check: with one component the two limits agree and neither is named", "[oracle]") {
  // one component: Q~_1 solves the same equation as Q* (eq. 3 = eq. 1), so no entry tells the
  // limits apart; s0 --a--> T with reward 1 (Q = 1), or --b--> s0 with reward 0 (Q = 1/2)
  std::istringstream in(
      "qdecomp-model 1\ngamma 1/2\nstates 2\nactions 2 a b\ncomponents 1 r\nterminal 1\n"
      "t 0 0 1 1 1\nt 0 1 0 1 0\n");
  const auto m = read_model(in, "one").convert<double>();
  LearnedTables t;
  t.runs = 5;
  t.components = 1;
  t.states = 2;
  t.actions = 2;
  t.value.assign(20, std::nan(""));
  const double off[5] = {0.1, -0.1, 0.05, -0.05, 0};
  for (int r = 0; r < 5; ++r) {
    t.at(r, 0, 0, 0) = 1 + off[r];
    t.at(r, 0, 0, 1) = 0.5 + off[r];
  }
  const CheckResult res = check_tables(m, t, {});
  CHECK(res.pass());
  CHECK(res.distinguishing == 0);
  CHECK(res.closer_to == "either (the two limits agree here)");
}

TEST_CASE("check: a global learner's one table against Q* = sum_j Q*_j", "[oracle]") {
  // illusion: Q*(s0) = (1 + 3/2, 0 + 3) = (5/2, 3); sum_j Q~_j(s0) = (2 + 3/2, 0 + 3) = (7/2, 3)
  const auto m = illusion();
  auto one_table = [](double stay, double leave) {
    const double offsets[5] = {0.1, -0.1, 0.05, -0.05, 0};
    LearnedTables t;
    t.runs = 5;
    t.components = 1;
    t.states = 2;
    t.actions = 2;
    t.value.assign(5 * 4, std::nan(""));
    for (int r = 0; r < 5; ++r) {
      t.at(r, 0, 0, 0) = stay + offsets[r];
      t.at(r, 0, 0, 1) = leave + offsets[r];
    }
    return t;
  };
  CheckOptions o;
  o.against = CheckTarget::optimal;
  const CheckResult r = check_tables(m, one_table(2.5, 3), o);
  CHECK(r.global);
  CHECK(r.entries.size() == 2);
  CHECK(r.pass());
  CHECK(r.reference_name == "Q*");
  CHECK(r.other_name == "sum_j Q~_j");
  CHECK(r.entries[0].reference == 2.5);
  CHECK(r.greedy[0] == 1);  // leave = pi*
  // summed selfish components (a local Q-learner's tables added up) fail, and are named
  const CheckResult s = check_tables(m, one_table(3.5, 3), o);
  CHECK_FALSE(s.pass());
  CHECK(s.closer_to == "sum_j Q~_j");
  // the selfish target has no global counterpart
  o.against = CheckTarget::selfish;
  CHECK_THROWS_WITH(check_tables(m, one_table(2.5, 3), o), Catch::Contains("against optimal"));
  // the array and CSV readers take one table
  const auto arrays =
      tables_from_arrays({5, 1, 2, 2}, one_table(2.5, 3).value, nullptr, nullptr, m, "t.npy");
  CHECK(arrays.components == 1);
  const auto csv = read_tables_csv(
      "run,component,state,action,value\n0,total,s0,stay,2.5\n"
      "0,total,s0,leave,3\n",
      "t.csv", m);
  CHECK(csv.components == 1);
  CHECK_THROWS_WITH(read_tables_csv("run,component,state,action,value\n0,total,s0,stay,2.5\n"
                                    "0,first,s0,leave,3\n",
                                    "t.csv", m),
                    Catch::Contains("mixes 'total'"));
}

TEST_CASE("check: swapped components are named", "[oracle]") {
  // table 0 fed the second reward and table 1 the first: the tables hold Q~_second, Q~_first
  const auto m = illusion();
  const double swapped[2][2] = {{1.5, 3}, {2, 0}};
  const CheckResult r = check_tables(m, tables_around(swapped), {});
  CHECK_FALSE(r.pass());
  REQUIRE(r.permutation.size() == 2);
  CHECK(r.permutation[0] == 1);
  CHECK(r.permutation[1] == 0);
  CHECK(r.rms_permuted < 1e-12);
  // a correct learner's tables give no such note
  CHECK(check_tables(m, tables_around(kTilde), {}).permutation.empty());
}

TEST_CASE("check: verdicts over unjudged entries", "[oracle]") {
  CHECK(verdict_of(4, 0, 0, false) == Verdict::pass);
  CHECK(verdict_of(3, 1, 0, false) == Verdict::fail);
  CHECK(verdict_of(3, 0, 1, false) == Verdict::incomplete);
  CHECK(verdict_of(3, 0, 1, true) == Verdict::pass);
  CHECK(verdict_of(0, 0, 4, true) == Verdict::nothing_judged);
  CHECK(verdict_of(0, 0, 0, false) == Verdict::nothing_judged);
  CHECK(to_string(Verdict::pass, 1, true) == "PASS (partial)");
  CHECK(unjudged_line(3, 0, 1, false, "why").find("not judged: 1 of 4 entries (why)") == 0);
  CHECK(unjudged_line(4, 0, 0, false, "why").empty());
}

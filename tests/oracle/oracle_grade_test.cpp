// `generate random --oracle-grade` (src/oracle/oracle_grade.hpp): the model it returns meets
// its criteria when checked again in exact rational arithmetic, independently of the double
// solvers that chose it; and impossible criteria are refused with what was reached.
#include <catch2/catch.hpp>

#include <algorithm>

#include "qdecomp/oracle/oracle_grade.hpp"
#include "qdecomp/solvers/components.hpp"

using namespace qdecomp;
using namespace qdecomp::oracle;

TEST_CASE("oracle grade: the model meets the criteria in exact arithmetic", "[oracle]") {
  RandomMdpOptions m;
  m.states = 12;
  m.actions = 3;
  m.successors = 3;
  m.components = 2;
  m.seed = 7;
  OracleGradeOptions o;
  o.min_differing_states = 2;
  o.min_gap_fraction = 0.1;
  OracleGrade g;
  const auto model = oracle_grade_random_mdp(m, o, &g);
  CHECK(g.seed >= 7);
  CHECK(g.attempts == static_cast<int>(g.seed - 7) + 1);
  RandomMdpOptions same = m;
  same.seed = g.seed;
  CHECK(random_mdp(same).num_entries() == model.num_entries());
  // exact references: pi~ != pi* at >= 2 states, and the largest gap >= 0.1 * 1 / (1 - 9/10)
  const auto star = optimal_components(model);
  const auto selfish = selfish_components(model, {}, &star.total);
  int differing = 0;
  for (int s = 0; s < model.num_states(); ++s)
    differing += star.total.policy[static_cast<std::size_t>(s)] !=
                 selfish.policy[static_cast<std::size_t>(s)];
  CHECK(differing >= 2);
  Rational gap(0);
  for (int j = 0; j < 2; ++j)
    for (int s = 0; s < model.num_states(); ++s)
      for (int a = 0; a < 3; ++a) {
        Rational d =
            selfish.selfish[static_cast<std::size_t>(j)].Q(s, a) - star.components.Q(j, s, a);
        if (d < 0) d = -d;
        gap = std::max(gap, d);
      }
  CHECK(gap >= Rational(1));
  CHECK(to_double_nearest(gap) >= g.gap);  // the certified lower bound is below the exact gap
  // the seeds before the one returned do not meet the criteria (the search is in order)
  for (std::uint64_t s = 7; s < g.seed; ++s) {
    RandomMdpOptions earlier = m;
    earlier.seed = s;
    OracleGradeOptions one = o;
    one.max_attempts = 1;
    CHECK_THROWS_AS(oracle_grade_random_mdp(earlier, one), InputError);
  }
}

TEST_CASE("oracle grade: impossible criteria and gamma = 1 are refused", "[oracle]") {
  RandomMdpOptions m;
  m.states = 5;
  m.actions = 2;
  m.components = 2;
  OracleGradeOptions o;
  o.min_differing_states = 6;  // more than the states
  o.max_attempts = 5;
  CHECK_THROWS_WITH(oracle_grade_random_mdp(m, o),
                    Catch::Contains("none of the 5 seeds from 1") && Catch::Contains("best: seed"));
  m.gamma = Rational(1);
  CHECK_THROWS_WITH(oracle_grade_random_mdp(m, {}), Catch::Contains("gamma < 1"));
  OracleGradeOptions bad;
  bad.max_attempts = 0;
  m.gamma = Rational(9, 10);
  CHECK_THROWS_WITH(oracle_grade_random_mdp(m, bad), Catch::Contains("--attempts"));
}

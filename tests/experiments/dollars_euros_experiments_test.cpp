// src/experiments for the dollars-and-euros world: the table (closed form == exact solver,
// double within its certificate, the paper's wrong lines flagged exactly where docs/errata.md
// says), the map (classes against the boundary characterisation and the region's area) and the
// report parts.
#include <catch2/catch.hpp>

#include <unistd.h>
#include <cmath>
#include <filesystem>
#include <set>

#include "qdecomp/experiments/dollars_euros_map.hpp"
#include "qdecomp/experiments/dollars_euros_table.hpp"
#include "qdecomp/experiments/report.hpp"
#include "qdecomp/mdp/error.hpp"

using namespace qdecomp;
using namespace qdecomp::experiments;
namespace fs = std::filesystem;

namespace {

DollarsEurosOptions at(Rational eps, Rational gamma) {
  DollarsEurosOptions o;
  o.epsilon = eps;
  o.gamma = gamma;
  return o;
}

std::set<std::string> differing(const DeTable& t) {
  std::set<std::string> s;
  for (const auto& r : t.rows)
    if (r.paper_differs) s.insert(r.quantity + "/" + r.action);
  return s;
}

}  // namespace

TEST_CASE("table: no internal inconsistency on a rational grid", "[experiments]") {
  // closed form == exact solver (==), double within its certified bound, exact argmax in the
  // double tie set, at every (i/6, k/7), including eps = 0 and eps = 1
  for (int i = 0; i <= 6; ++i)
    for (int k = 1; k <= 6; ++k) {
      const DeTable t = dollars_euros_table(at(Rational(i, 6), Rational(k, 7)));
      INFO("eps = " << i << "/6, gamma = " << k << "/7");
      CHECK(t.all_converged);
      CHECK(t.internal_errors.empty());
      CHECK(t.rows.size() == 8 + 4 + 1 + 2 + 1 + 1 + 8 + 4 + 1 + 2 + 1);
    }
}

TEST_CASE("table: the paper's printed lines differ exactly where docs/errata.md says",
          "[experiments]") {
  // E1 (Q~_j Up), E2 (Q~ Left, Right), E4 (Q*_j Up), E5 (Q*_j NoOp); gamma = 1/2 is not > 0.5,
  // so the NoOp-region statement (E3) makes no claim here, and pi* = Up holds.
  const std::set<std::string> errata = {"Q~_d/Up", "Q~_e/Up", "Q~/Left",   "Q~/Right",
                                        "Q*_d/Up", "Q*_e/Up", "Q*_d/NoOp", "Q*_e/NoOp"};
  CHECK(differing(dollars_euros_table(at(Rational(1, 3), Rational(1, 2)))) == errata);
  // E4's difference is 0.6 (1 - 2 eps)/(1 - gamma eps): it vanishes at eps = 1/2
  auto half = errata;
  half.erase("Q*_d/Up");
  half.erase("Q*_e/Up");
  CHECK(differing(dollars_euros_table(at(Rational(1, 2), Rational(1, 3)))) == half);
  // E3: 1/2 < gamma = 3/5 < 3/(5 - 2/5) = 15/23: the paper says NoOp, the arbitrator picks Up
  auto e3 = errata;
  e3.insert("pi~(s0)/");
  CHECK(differing(dollars_euros_table(at(Rational(1, 5), Rational(3, 5)))) == e3);
  // inside the region (gamma = 9/10 > 15/23) the statement holds
  CHECK(differing(dollars_euros_table(at(Rational(1, 5), Rational(9, 10)))) == errata);
  // eps = 0: E1's difference gamma eps^2 (1-eps)/(1-eps gamma), E2's eps(...), E5's
  // 0.6 gamma (1-eps)^2/(1-gamma eps) -> only E4 (0.6/(1-0) vs 0) and E5 remain
  CHECK(differing(dollars_euros_table(at(Rational(0), Rational(2, 5)))) ==
        std::set<std::string>{"Q*_d/Up", "Q*_e/Up", "Q*_d/NoOp", "Q*_e/NoOp"});
}

TEST_CASE("table: other rewards blank the paper column", "[experiments]") {
  DollarsEurosOptions o = at(Rational(1, 4), Rational(4, 5));
  o.up_euros = Rational(1, 5);
  const DeTable t = dollars_euros_table(o);
  CHECK_FALSE(t.paper_rewards);
  CHECK(t.internal_errors.empty());
  for (const auto& r : t.rows) {
    CHECK_FALSE(r.paper.has_value());
    CHECK(r.paper_text.empty());
    CHECK_FALSE(r.paper_differs);
  }
  CHECK_THROWS_AS(dollars_euros_table(at(Rational(3, 2), Rational(1, 2))), InputError);
}

TEST_CASE("map: classes follow the exact boundary - NoOp area matches the integral",
          "[experiments]") {
  DeMapOptions o;
  o.resolution = 201;
  const DeMap m = dollars_euros_map(o);
  CHECK(m.internal_errors.empty());
  CHECK(m.points.size() == 201u * 201u);
  CHECK(m.counts[0] + m.counts[1] + m.counts[2] + m.counts[3] == 201 * 201);
  CHECK(m.counts[static_cast<int>(SelfishClass::left_right_tie)] == 0);  // Up always beats them
  CHECK(m.solver_checked >= 400);
  int ties_on_curve = 0;
  for (const auto& p : m.points) {
    // independent characterisation (docs/worlds/dollars-euros.md): NoOp iff eps < 1 and
    // gamma (5 - 2 eps) > 3; tie iff eps = 1 or gamma (5 - 2 eps) = 3; Up otherwise
    const Rational lhs = p.gamma * (5 - 2 * p.epsilon);
    SelfishClass want = SelfishClass::up;
    if (p.epsilon == 1 || lhs == 3)
      want = SelfishClass::other;
    else if (lhs > 3)
      want = SelfishClass::noop;
    if (p.epsilon < 1 && lhs == 3) ++ties_on_curve;
    CHECK(p.cls == want);
  }
  CHECK(ties_on_curve > 0);
  // area of {gamma > 3/(5-2eps)} in the unit square: 1 - (3/2) ln(5/3); a grid of spacing h
  // misclassifies at most the cells the curve crosses (|slope| <= 2 here): O(3h) of the area
  const double frac = static_cast<double>(m.counts[0]) / (201.0 * 201.0);
  CHECK(std::abs(frac - (1 - 1.5 * std::log(5.0 / 3.0))) < 3.0 / 200);
  // the paper's gamma > 0.5 is wrong at every grid point between 0.5 and the curve (and at
  // eps = 1)
  int wrong = 0;
  for (const auto& p : m.points)
    if (p.gamma > Rational(1, 2) && p.cls != SelfishClass::noop) ++wrong;
  CHECK(m.paper_wrong == wrong);
  CHECK(wrong > 0);

  DeMapOptions bad;
  bad.resolution = 1;
  CHECK_THROWS_AS(dollars_euros_map(bad), InputError);
  bad.resolution = 11;
  bad.world.left_dollars = -1;
  CHECK_THROWS_AS(dollars_euros_map(bad), InputError);
}

TEST_CASE("map: csv columns", "[experiments]") {
  DeMapOptions o;
  o.resolution = 3;  // eps in {0, 1/2, 1}, gamma in {1/4, 1/2, 3/4}
  const std::string csv = map_csv(dollars_euros_map(o));
  CHECK(csv.rfind("epsilon,gamma,epsilon_decimal,gamma_decimal,class,", 0) == 0);
  // (1/2, 3/4): on the curve 3/(5 - 1) = 3/4 -> the {Up, NoOp} tie
  CHECK(csv.find("1/2,3/4,0.5,0.75,other,3,\"{Up,NoOp}\",Up,1,3/4,1\n") != std::string::npos);
  // (0, 3/4): 3/4 > 3/5 -> NoOp
  CHECK(csv.find("0,3/4,0,0.75,NoOp,0,{NoOp},NoOp,1,3/5,") != std::string::npos);
}

TEST_CASE("report: parts and the errata fallback without the source tree", "[experiments]") {
  std::vector<std::string> ids;
  for (const auto& p : report_parts()) ids.push_back(p.id);
  CHECK(ids == std::vector<std::string>{"dollars-euros", "convergence", "racetrack", "fishery",
                                        "errata", "claims"});

  const fs::path dir =
      fs::temp_directory_path() / ("qdecomp_report_part_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  ReportContext ctx(dir, true, std::nullopt);
  const ReportSection e = errata_report_part(ctx);
  CHECK(e.markdown.find("not available") != std::string::npos);
  // generated from the code: the wrong printed Q*_d(Up) line is listed with its values at the
  // default point (printed 0.6 eps/(1-gamma eps) = 6/91, exact 0.6 (1-eps)/(1-gamma eps) = 54/91)
  CHECK(e.markdown.find("(1/10, 9/10): 6/91 vs 54/91") != std::string::npos);
  const ReportSection c = claims_report_part(ctx);
  CHECK(c.markdown.find("not available") != std::string::npos);
  fs::remove_all(dir);

  ReproduceOptions bad;
  bad.output = dir.string();
  bad.source_dir = "/nonexistent/source/tree";
  CHECK_THROWS_AS(write_report(bad), InputError);
  fs::remove_all(dir);
}

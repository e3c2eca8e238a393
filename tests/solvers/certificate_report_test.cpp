// A certificate renders itself (solvers/certificate.hpp): one schema (visit_fields) behind the
// JSON and the Python dict, and two texts (brief_report for reports, full_report for tables).
// The expected texts are written out here by hand from the documented formats.
#include <catch2/catch.hpp>

#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "qdecomp/solvers/certificate.hpp"

using namespace qdecomp;

namespace {

Certificate certified() {
  Certificate c;
  c.status = SolveStatus::converged;
  c.accuracy = Accuracy::certified_bound;
  c.bound = 9.6907732e-07;  // printed rounded up: 9.7e-07
  c.iterations = 12;
  c.residual = 0x1p-32;  // 2.3283e-10: printed rounded up, 2.33e-10
  c.method = "policy iteration";
  c.worst_state = 3;
  c.message = "a note";
  return c;
}

}  // namespace

TEST_CASE("certificate: the schema's fields in order - JSON holds exactly them",
          "[solvers][certificate]") {
  Certificate c = certified();
  std::vector<std::string> names;
  visit_fields(c, [&](const char* name, const auto&) { names.push_back(name); });
  const std::vector<std::string> expected = {"status",      "accuracy", "bound",
                                             "iterations",  "residual", "method",
                                             "worst_state", "message",  "meets_request"};
  CHECK(names == expected);
  const nlohmann::json j = to_json(c);
  CHECK(j.size() == expected.size());
  for (const auto& n : expected) CHECK(j.contains(n));
  CHECK(j["status"] == "converged");
  CHECK(j["accuracy"] == "certified-bound");
  CHECK(j["bound"] == 9.6907732e-07);  // the double itself, not its rounded text
  CHECK(j["iterations"] == 12);
  CHECK(j["residual"] == 0x1p-32);
  CHECK(j["method"] == "policy iteration");
  CHECK(j["worst_state"] == 3);
  CHECK(j["message"] == "a note");
  CHECK(j["meets_request"] == true);

  // no bound proven and no residual: "inf" and null (JSON has neither infinity nor NaN);
  // improper states listed only when there are some
  c = improper_certificate({4, 7}, "pi~ does not terminate");
  const nlohmann::json k = to_json(c);
  CHECK(k["bound"] == "inf");
  CHECK(k["residual"].is_null());
  CHECK(k["meets_request"] == false);
  CHECK(k["improper_states"] == std::vector<int>{4, 7});
  names.clear();
  visit_fields(c, [&](const char* name, const auto&) { names.push_back(name); });
  CHECK(names.back() == "improper_states");
}

TEST_CASE("certificate: brief and full reports", "[solvers][certificate]") {
  Certificate c = certified();
  CHECK(brief_report(c) ==
        "converged, certified-bound, bound 9.7e-07, residual 2.33e-10, 12 iterations, method "
        "policy iteration");
  CHECK(full_report(c) ==
        "converged, certified-bound, bound 9.7e-07, residual 2.33e-10, 12 iterations, policy "
        "iteration, worst state 3\n    note: a note");
  // exact: no bound, residual or worst state
  c.accuracy = Accuracy::exact;
  c.bound = 0;
  c.message.clear();
  CHECK(brief_report(c) == "converged, exact, 12 iterations, method policy iteration");
  CHECK(full_report(c) == "converged, exact, 12 iterations, policy iteration");
  // estimated: the estimate is not called a bound in the table's text
  c.accuracy = Accuracy::estimated;
  c.status = SolveStatus::not_converged;
  c.bound = 0.375;  // exact in binary: printed as is
  c.residual = std::numeric_limits<double>::quiet_NaN();
  c.worst_state = -1;
  CHECK(full_report(c) ==
        "not-converged, estimated, no proven bound (estimate 0.375), 12 iterations, policy "
        "iteration");
  c.bound = std::numeric_limits<double>::infinity();
  CHECK(full_report(c) ==
        "not-converged, estimated, no proven bound, 12 iterations, policy "
        "iteration");
  CHECK(brief_report(c) ==
        "not-converged, estimated, bound inf, 12 iterations, method policy "
        "iteration");
  // improper states: the first ten, then "..."
  std::vector<int> many;
  for (int s = 0; s < 12; ++s) many.push_back(s);
  c = improper_certificate(many, "pi does not terminate");
  CHECK(full_report(c) ==
        "improper-policy, none, 0 iterations, graph analysis, improper at states 0 1 2 3 4 5 6 "
        "7 8 9 ...\n    note: gamma = 1 and pi does not terminate from 12 state(s), e.g. s=0");
}

// Issue 9, "certificates that never lie": the hand-made hard models of tests/data/models, each
// run through check_certificate_invariant (every certified double value within its printed bound
// of the --exact value, in CSV, JSON and table), plus the specific expectation of each case.
#include <rapidcheck.h>
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include <cstdlib>
#include <string>

#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/solvers/certificate.hpp"
#include "support/certificate_invariant.hpp"
#include "support/csv.hpp"
#include "support/run_cli.hpp"

using qdecomp::testing::check_certificate_invariant;
using qdecomp::testing::data_path;
using qdecomp::testing::parse_csv;
using qdecomp::testing::run_cli;

namespace {

/// The CSV row (section, quantity, component, state, action) of a solve, or an empty row.
std::vector<std::string> csv_row(const std::string& csv, const std::string& key) {
  for (const auto& r : parse_csv(csv))
    if (r.size() >= 5 && r[0] + "|" + r[1] + "|" + r[2] + "|" + r[3] + "|" + r[4] == key) return r;
  return {};
}

}  // namespace

TEST_CASE("format_bound rounds up to three significant digits", "[certificate]") {
  using qdecomp::format_bound;
  CHECK(format_bound(9.6907732e-07) == "9.7e-07");  // %.3g would print 9.69e-07 < the bound
  CHECK(format_bound(0) == "0");
  CHECK(format_bound(1) == "1");
  CHECK(format_bound(0.999999) == "1");
  CHECK(format_bound(9.999e-5) == "0.0001");
  CHECK(format_bound(10.000000000036415) == "10.1");
  CHECK(format_bound(std::numeric_limits<double>::infinity()) == "inf");
  // the printed decimal, read exactly, is never below the bound
  rc::prop("format_bound(x) >= x", [] {
    const int e = *rc::gen::inRange(-300, 300);
    const double m = *rc::gen::inRange(1000000, 9999999) / 1e6;
    const double x = m * std::pow(10.0, e);
    const auto printed = qdecomp::parse_rational(format_bound(x));
    RC_ASSERT(printed.has_value());
    RC_ASSERT(*printed >= qdecomp::from_double_exact(x));
    RC_ASSERT(format_bound(x).size() <= 9);  // three significant digits
  });
}

TEST_CASE("tie below double resolution: Q*_j and V^pi~_j bounds cover every tied policy",
          "[certificate][cli]") {
  for (const char* m : {"models/tie_below_double.qdm", "models/tie_below_double_g1.qdm"}) {
    INFO(m);
    const auto st = check_certificate_invariant(data_path(m));
    for (const auto& v : st.violations) FAIL_CHECK(v);
    CHECK(st.checked > 10);
    // exactly Q*_j(p, a0) = (0, gamma); double picks a0 at s0 (tied) and prints (5 gamma, -4
    // gamma): the bound must be the tie gap, at least |5 gamma - 0|
    const auto r = run_cli("solve " + data_path(m) + " --format csv --exact-max-states 0");
    const auto row = csv_row(r.out, "optimal|Q*_j|c0|p|a0");
    REQUIRE(row.size() == 10);
    CHECK(std::stod(row[7]) >= std::abs(std::stod(row[5])));
    CHECK(row[9].find("pi*") != std::string::npos);
    CHECK(csv_row(r.out, "optimal|Q*|total|s0|a1")[9] == "tie");
    // the tie gap exceeds the default tolerance: exit 1, and the message says what to do
    CHECK(r.exit_code == 1);
    const auto t = run_cli("solve " + data_path(m) + " --exact-max-states 0");
    CHECK(t.out.find("tie gap") != std::string::npos);
    CHECK(t.out.find("--exact") != std::string::npos);
    // the default answers it: the model is small, so auto solves it in exact arithmetic
    const auto a = run_cli("solve " + data_path(m) + " --format csv");
    CHECK(a.exit_code == 0);
    CHECK(csv_row(a.out, "optimal|pi*||s0|a1").size() == 10);
    // --exact decides the tie: pi*(s0) = a1, exit 0
    const auto x = run_cli("solve " + data_path(m) + " --exact --format csv");
    CHECK(x.exit_code == 0);
    CHECK(csv_row(x.out, "optimal|pi*||s0|a1").size() == 10);
    CHECK(csv_row(x.out, "optimal|Q*_j|c0|p|a0")[5] == "0");
  }
}

TEST_CASE("requested tolerances are met or the exit code says not", "[certificate][cli]") {
  struct Case {
    const char* model;
    const char* args;
    int exit_code;
  };
  // exit 0 only if the reported bound meets the tolerance (checked by the invariant against the
  // JSON certificates); these are the cases of docs/solvers.md ("Cases and their outcome") with the
  // outcome each must have.
  const Case cases[] = {
      {"models/policy_flip.qdm", "--what optimal --method vi", 0},
      {"models/policy_flip.qdm", "--what optimal --method pi", 0},
      // 4.5e-12 is the floor set by gamma = 99/100's representation error
      {"models/policy_flip.qdm", "--what optimal --method vi --tolerance 1e-12", 1},
      // VI used to stop after one sweep per round (a span estimate of 0 on one state)
      {"models/selfloop999.qdm", "--what optimal --method vi", 0},
      {"models/selfloop999.qdm", "--what optimal --method vi --tolerance 1e-12", 1},
      // Gauss-Seidel solves a self-loop in one update: the floor is then rounding (~3e-10 at
      // V = 1000), but 999/1000's representation error alone moves V by about 1e6 * 5.6e-17
      {"models/selfloop999.qdm", "--what optimal --method gs", 0},
      {"models/selfloop999.qdm", "--what optimal --method gs --tolerance 1e-12", 1},
      {"models/policy_flip.qdm", "--what optimal --method tvi", 0},
      {"models/selfloop_close.qdm", "--what optimal --method pi", 1},
      {"models/huge_tiny.qdm", "--what all", 1},
      {"models/huge_tiny.qdm", "--what all --tolerance 100", 0},
      {"models/haddad_monmege_30.qdm", "--what optimal", 1},
      {"models/haddad_monmege_30.qdm", "--what optimal --tolerance 1e-6", 0},
      {"models/haddad_monmege_100.qdm", "--what optimal", 1},
  };
  for (const auto& c : cases) {
    INFO(c.model << " " << c.args);
    const auto st = check_certificate_invariant(data_path(c.model), c.args);
    for (const auto& v : st.violations) FAIL_CHECK(v);
    CHECK(st.double_exit == c.exit_code);
    if (c.exit_code == 1) {
      const auto r = run_cli("solve " + data_path(c.model) + " " + c.args +
                             (std::string(c.args).find("--method") == std::string::npos
                                  ? " --exact-max-states 0"
                                  : ""));
      const bool says = r.out.find("does not reach the requested tolerance") != std::string::npos ||
                        r.out.find("no bound proven") != std::string::npos;
      CHECK(says);
      CHECK(r.out.find("--exact") != std::string::npos);
    }
  }
  // value iteration reaches a reachable tolerance in few sweeps (not one per round)
  const auto r = run_cli("solve " + data_path("models/selfloop999.qdm") +
                         " --what optimal --method vi --format json");
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["optimal"]["certificate_total"]["status"] == "converged");
  CHECK(j["optimal"]["certificate_total"]["iterations"].get<long>() < 50);
  // the Haddad-Monmege chain: exactly 7/10 at N, for any N
  for (const char* m : {"models/haddad_monmege_30.qdm", "models/haddad_monmege_100.qdm"}) {
    const auto x = run_cli("solve " + data_path(m) + " --what optimal --exact --format csv");
    CHECK(x.exit_code == 0);
    const std::string n = std::string(m).find("30") != std::string::npos ? "30" : "100";
    CHECK(csv_row(x.out, "optimal|Q*|total|" + n + "|go")[5] == "7/10");
  }
  // N = 100 in double: no bound, never "certified-bound, bound inf"
  const auto d = run_cli("solve " + data_path("models/haddad_monmege_100.qdm") +
                         " --what optimal --exact-max-states 0");
  CHECK(d.out.find("certified-bound, bound inf") == std::string::npos);
}

TEST_CASE("gamma = 1: the optimum over all policies - or +infinity - never the best proper policy",
          "[certificate][cli]") {
  // the end-component trap: pi*(s1) = go (proper), certified in double, exact with --exact
  {
    const std::string m = data_path("models/end_component_trap.qdm");
    const auto st = check_certificate_invariant(m);
    for (const auto& v : st.violations) FAIL_CHECK(v);
    // pi~ ties cycle and go at s1 exactly: the refined rule makes it proper (go); --exact
    // decides it, double cannot prove that every policy among the tied actions is proper
    CHECK(st.double_exit == 1);
    CHECK(st.exact_exit == 0);
    const auto opt = check_certificate_invariant(m, "--what optimal");
    for (const auto& v : opt.violations) FAIL_CHECK(v);
    CHECK(opt.double_exit == 0);
    const auto sx = run_cli("solve " + m + " --exact --what selfish --format csv");
    CHECK(csv_row(sx.out, "selfish|pi~||s1|go").size() == 10);
    // double; exact; and the default, which answers in exact arithmetic because the double
    // selfish part misses the request on this small model (issue 26: an answer, not exit 1)
    for (const char* mode : {" --exact-max-states 0", " --exact", ""}) {
      INFO(mode);
      const bool exact = std::string(mode) != " --exact-max-states 0";
      const auto r = run_cli("solve " + m + mode + " --format csv");
      CHECK(r.exit_code == (exact ? 0 : 1));
      CHECK(csv_row(r.out, "optimal|pi*||s1|go").size() == 10);
      CHECK(csv_row(r.out, "optimal|Q*|total|s0|go")[5] == (exact ? "1/2" : "0.5"));
      CHECK(csv_row(r.out, "optimal|Q*_j|r|s0|go")[8] == (exact ? "exact" : "certified-bound"));
      CHECK(csv_row(r.out, "selfish|pi~||s1|go").size() == 10);
    }
    const auto said = run_cli("solve " + m);
    CHECK(said.out.find("--method auto: in double arithmetic a certificate missed the request") !=
          std::string::npos);
  }
  // a zero-reward loop: V*(s0) = 0 (loop forever), V*(s1) = 5; the best proper policy's -1 and
  // 9/2 must not be printed as the answer
  {
    const std::string m = data_path("models/zero_loop_positive.qdm");
    const auto st = check_certificate_invariant(m);
    for (const auto& v : st.violations) FAIL_CHECK(v);
    const auto x = run_cli("solve " + m + " --exact --what optimal --format csv");
    CHECK(csv_row(x.out, "optimal|Q*|total|s0|loopgo")[5] == "0");
    CHECK(csv_row(x.out, "optimal|Q*|total|s1|loopgo")[5] == "5");
    CHECK(csv_row(x.out, "optimal|Q*|total|s0|loopgo")[8] == "exact");
    // pi* loops forever (improper): Q*_j of an improper policy is reported as such, exit 1
    CHECK(x.exit_code == 1);
    CHECK(x.out.find("improper") == std::string::npos);  // CSV: no Q*_j rows, no claim
    const auto t = run_cli("solve " + m + " --exact --what optimal");
    CHECK(t.out.find("certificate (Q*): converged, exact") != std::string::npos);
    CHECK(t.out.find("certificate (Q*_j): improper-policy") != std::string::npos);
  }
  // every policy improper with a positive reward: +infinity, said so, no numbers
  for (const char* mode : {" --exact-max-states 0", " --exact", ""}) {
    const auto r = run_cli("solve " + data_path("models/positive_loop.qdm") + mode);
    CHECK(r.exit_code == 1);
    CHECK(r.out.find("the optimal value is +infinity at 2 state(s)") != std::string::npos);
    CHECK(r.out.find("unbounded") != std::string::npos);
  }
  // chain_terminal: V* proven optimal over all policies (the end-component potential), Q*_j
  // tied exactly between actions with distinct components: exit 1 in double, exact with --exact
  {
    const std::string m = data_path("models/chain_terminal.qdm");
    const auto st = check_certificate_invariant(m, "--what optimal");
    for (const auto& v : st.violations) FAIL_CHECK(v);
    const auto x = run_cli("solve " + m + " --exact --what optimal");
    CHECK(x.exit_code == 0);
    CHECK(x.out.find("certificate (Q*): converged, exact") != std::string::npos);
  }
}

// The one entry point for reference values (solvers/references.hpp): what is solved, by which
// method, the automatic fallback, the one tolerance and the thread setting. Expected values come
// from the exact solver, never from the function under test.
#include <catch2/catch.hpp>

#include <cmath>
#include <string>

#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/mdp/option_names.hpp"
#include "qdecomp/solvers/parallel.hpp"
#include "qdecomp/solvers/references.hpp"
#include "support/run_cli.hpp"

using namespace qdecomp;
using qdecomp::testing::data_path;

namespace {

/// Every value of `got` within its certified bound of the exact one.
void check_within(const std::vector<double>& got, const std::vector<Rational>& exact,
                  double bound) {
  REQUIRE(got.size() == exact.size());
  for (std::size_t i = 0; i < got.size(); ++i) {
    INFO("entry " << i);
    if (!std::isfinite(got[i])) continue;  // unavailable pairs hold -inf in both
    CHECK(std::abs(got[i] - to_double_nearest(exact[i])) <= bound + 1e-15 * std::abs(got[i]));
  }
}

}  // namespace

TEST_CASE("references: method names round trip - unknown names refused", "[solvers][references]") {
  for (const auto m : {ReferenceMethod::automatic, ReferenceMethod::policy_iteration,
                       ReferenceMethod::value_iteration, ReferenceMethod::gauss_seidel,
                       ReferenceMethod::topological})
    CHECK(parse_reference_method(to_string(m), "method") == m);
  CHECK_THROWS_WITH(parse_reference_method("lp", "method"),
                    "method: unknown method 'lp' (auto, pi, vi, gs or tvi)");
  ReferenceRequest r;
  r.tolerance = 0;
  CHECK_THROWS_AS(r.validate(), InputError);
  r.tolerance = std::nan("");
  CHECK_THROWS_AS(r.validate(), InputError);
}

TEST_CASE("references: automatic falls back to policy iteration where value iteration misses",
          "[solvers][references]") {
  // chain_terminal: gamma = 1, where value iteration's certificate cannot reach 1e-9 (the CLI's
  // `solve --method vi` on it exits 1); policy iteration certifies it
  const auto exact = read_model_file(data_path("models/chain_terminal.qdm"));
  const auto mdp = exact.convert<double>();
  ReferenceRequest request;
  request.selfish = true;
  const auto refs = solve_references(mdp, request);
  REQUIRE(refs.optimal);
  REQUIRE(refs.selfish);
  CHECK_FALSE(refs.evaluated);
  CHECK(refs.method_requested == ReferenceMethod::automatic);
  REQUIRE(refs.optimal_fallback_from);
  CHECK_FALSE(refs.optimal_fallback_from->meets_request());
  CHECK(refs.optimal_method_used == OptimalMethod::policy_iteration);
  // policy iteration certifies the total (Q*_j keeps a tie gap there: docs/solvers.md)
  CHECK(refs.optimal->total.certificate.meets_request());
  CHECK(refs.meets_request() ==
        (refs.optimal->certificate.meets_request() && refs.selfish->certificate.meets_request()));
  // the values against the exact solve, within their bounds
  const auto star = optimal_components(exact);
  check_within(refs.optimal->total.q, star.total.q, refs.optimal->total.certificate.bound);
  check_within(refs.optimal->components.q, star.components.q, refs.optimal->certificate.bound);
  // value iteration alone: no fallback, and the part reports what it reached
  request.method = ReferenceMethod::value_iteration;
  const auto vi = solve_references(mdp, request);
  CHECK_FALSE(vi.optimal_fallback_from);
  CHECK(vi.optimal_method_used == OptimalMethod::value_iteration);
  CHECK_FALSE(vi.optimal->certificate.meets_request());
  // the fallback kept exactly value iteration's certificate
  CHECK(refs.optimal_fallback_from->status == vi.optimal->certificate.status);
  CHECK(refs.optimal_fallback_from->bound == vi.optimal->certificate.bound);
  // policy iteration: used as asked
  request.method = ReferenceMethod::policy_iteration;
  const auto pi = solve_references(mdp, request);
  CHECK_FALSE(pi.optimal_fallback_from);
  CHECK(pi.optimal_method_used == OptimalMethod::policy_iteration);
  CHECK(pi.selfish_method_used == OptimalMethod::policy_iteration);
}

TEST_CASE("references: only the parts asked for - one tolerance for all of them",
          "[solvers][references]") {
  const auto exact = read_model_file(data_path("models/three_components.qdm"));
  const auto mdp = exact.convert<double>();
  ReferenceRequest request;
  request.optimal = false;
  request.selfish = true;
  request.tolerance = 1e-6;
  const std::vector<int> actions = optimal_components(exact).total.policy;  // pi*, exactly
  const auto policy = Policy<double>::deterministic(mdp, actions);
  const auto refs = solve_references(mdp, request, &policy);
  CHECK_FALSE(refs.optimal);
  REQUIRE(refs.selfish);
  REQUIRE(refs.evaluated);
  for (const Certificate* c : {&refs.selfish->certificate, &refs.evaluated->certificate})
    if (c->meets_request()) CHECK(c->bound <= 1e-6);
  // the evaluation against the exact one
  const auto exact_policy = Policy<Rational>::deterministic(exact, actions);
  const auto exact_eval = evaluate_policy(exact, exact_policy);
  check_within(refs.evaluated->q, exact_eval.q, refs.evaluated->certificate.bound);
}

TEST_CASE("references: the thread count is set for the call and restored",
          "[solvers][references]") {
  const auto mdp = read_model_file(data_path("models/three_components.qdm")).convert<double>();
  set_solver_threads(1);
  ReferenceRequest request;
  request.threads = 2;
  const auto two = solve_references(mdp, request);
  CHECK(solver_threads() == 1);
  request.threads = 1;
  const auto one = solve_references(mdp, request);
  CHECK(one.optimal->total.q == two.optimal->total.q);  // bitwise, whatever the threads
  request.threads = 2000;
  CHECK_THROWS_AS(solve_references(mdp, request), InputError);
}

TEST_CASE("references: side by side gives the sequential values bitwise - Q~_j alone",
          "[solvers][references]") {
  const auto mdp = read_model_file(data_path("models/three_components.qdm")).convert<double>();
  ReferenceRequest request;
  request.selfish = true;
  const auto sequential = solve_references(mdp, request);
  request.side_by_side = true;
  const auto both = solve_references(mdp, request);
  CHECK(both.optimal->components.q == sequential.optimal->components.q);
  CHECK(both.optimal->total.q == sequential.optimal->total.q);
  REQUIRE(both.selfish->selfish.size() == sequential.selfish->selfish.size());
  for (std::size_t j = 0; j < both.selfish->selfish.size(); ++j)
    CHECK(both.selfish->selfish[j].q == sequential.selfish->selfish[j].q);
  CHECK(both.selfish->policy == sequential.selfish->policy);
  CHECK(both.selfish->loss == sequential.selfish->loss);
  // Q~_j and pi~ only: the same fixed points, no values of pi~
  request.selfish_policy_values = false;
  const auto values = solve_references(mdp, request);
  for (std::size_t j = 0; j < values.selfish->selfish.size(); ++j)
    CHECK(values.selfish->selfish[j].q == sequential.selfish->selfish[j].q);
  CHECK(values.selfish->policy == sequential.selfish->policy);
  CHECK(values.selfish->loss.empty());
}

TEST_CASE(
    "references: every reference side by side - a fixed method gives the serial values "
    "bitwise on 1 and 3 threads",
    "[solvers][references]") {
  // the worlds' request (every_reference_request): policy iteration, every part, side by side
  // through all_references' tasks; the same numbers and certificates as one part after the
  // other (optimal_components, then selfish_components with its V*), whatever the threads
  for (const char* model : {"three_components", "chain_terminal", "tie_below_double"}) {
    for (const ReferenceMethod method :
         {ReferenceMethod::policy_iteration, ReferenceMethod::value_iteration}) {
      INFO(model << ", method " << to_string(method));
      const auto mdp =
          read_model_file(data_path(std::string("models/") + model + ".qdm")).convert<double>();
      OptimalOptions serial;
      serial.method = method == ReferenceMethod::policy_iteration ? OptimalMethod::policy_iteration
                                                                  : OptimalMethod::value_iteration;
      const auto star = optimal_components(mdp, serial);
      const auto selfish = selfish_components(mdp, serial, &star.total);
      for (const int threads : {1, 3}) {
        INFO("threads " << threads);
        ReferenceRequest request = every_reference_request(serial.tolerance, threads);
        request.method = method;
        const auto refs = solve_references(mdp, request);
        REQUIRE(refs.optimal);
        REQUIRE(refs.selfish);
        CHECK(refs.optimal_method_used == serial.method);
        CHECK(refs.selfish_method_used == serial.method);
        CHECK(refs.optimal->total.q == star.total.q);
        CHECK(refs.optimal->components.q == star.components.q);
        CHECK(full_report(refs.optimal->certificate) == full_report(star.certificate));
        REQUIRE(refs.selfish->selfish.size() == selfish.selfish.size());
        for (std::size_t j = 0; j < selfish.selfish.size(); ++j)
          CHECK(refs.selfish->selfish[j].q == selfish.selfish[j].q);
        CHECK(refs.selfish->policy == selfish.policy);
        CHECK(refs.selfish->policy_values.q == selfish.policy_values.q);
        CHECK(refs.selfish->loss == selfish.loss);
        CHECK(full_report(refs.selfish->certificate) == full_report(selfish.certificate));
      }
    }
  }
}

TEST_CASE(
    "references: library messages name options in library terms - a front end's own "
    "spellings when it installs them",
    "[solvers][references]") {
  // chain_terminal: value iteration misses 1e-9 (see above); its certificate advises
  const auto mdp = read_model_file(data_path("models/chain_terminal.qdm")).convert<double>();
  ReferenceRequest request;
  request.method = ReferenceMethod::value_iteration;
  const std::string library = solve_references(mdp, request).optimal->certificate.message;
  CHECK_THAT(library, Catch::Contains("exact arithmetic decides the ties exactly, and a smaller "
                                      "tolerance separates near ties"));
  CHECK(library.find("--") == std::string::npos);
  const OptionNames saved = option_names();
  OptionNames cli;
  cli.exact = "--exact";
  cli.tolerance = "--tolerance";
  set_option_names(cli);
  const std::string flags = solve_references(mdp, request).optimal->certificate.message;
  set_option_names(saved);
  CHECK_THAT(flags, Catch::Contains("--exact decides the ties exactly, and a smaller --tolerance "
                                    "separates near ties"));
}

// `qdecomp solve --format json|csv` through the built CLI: the versioned JSON schema (docs/cli.md,
// "JSON schema") on examples/illusion.qdm, whose values are derived by hand below, and the
// streamed writer (the same bytes to a file as to stdout).
//
// illusion: from s0, stay earns r = (1, 0) and returns to s0; leave earns (0, 3) and ends;
// gamma = 1/2. pi* = leave: Q*(leave) = 3, Q*(stay) = 1 + 3/2 = 5/2; Q*_j(stay) = (1, 3/2),
// Q*_j(leave) = (0, 3). Q~_first: staying forever is worth 1/(1 - 1/2) = 2, so Q~_first = (2, 0);
// Q~_second = (3/2, 3). The sums are 7/2 (stay) > 3 (leave): pi~ = stay, V^pi~ = (2, 0), V* = 3,
// loss 1. The policy stay/leave with probability 1/2 each: V_first = 1/2 (1 + V_first / 2), so
// V_first = 2/3; V_second = 1/2 (V_second / 2) + 3/2, so V_second = 2; Q_first = (4/3, 0),
// Q_second = (1, 3).
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "qdecomp/mdp/rational.hpp"
#include "support/run_cli.hpp"

using qdecomp::testing::run_cli;
namespace fs = std::filesystem;

namespace {

using qdecomp::testing::slurp;

std::string illusion() {
  return std::string(QDECOMP_TEST_DATA_DIR) + "/../../examples/illusion.qdm";
}

/// |decimal - expected| <= bound, the bound a number (certified) or 0 (exact).
void check_value(const nlohmann::json& v, double expected) {
  INFO(v.dump());
  REQUIRE(v.at("bound").is_number());
  CHECK(std::abs(v.at("decimal").get<double>() - expected) <= v["bound"].get<double>());
}

}  // namespace

TEST_CASE("solve --format json: schema 1 with exact values - indices and names", "[cli]") {
  const auto r = run_cli("solve '" + illusion() + "' --exact --format json");
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["schema"] == "qdecomp-solve");
  CHECK(j["version"] == 1);
  const auto& m = j["model"];
  CHECK(m["arithmetic"] == "exact");
  CHECK(m["gamma"]["exact"] == "1/2");
  CHECK(m["gamma"]["bound"] == 0);
  CHECK(m["state_names"] == nlohmann::json::array({"s0", "T"}));
  CHECK(m["action_names"] == nlohmann::json::array({"stay", "leave"}));
  CHECK(m["component_names"] == nlohmann::json::array({"first", "second"}));
  CHECK(m["terminal_states"] == nlohmann::json::array({1}));

  const auto& q = j["optimal"]["q"];
  REQUIRE(q.size() == 2);  // the terminal state has no rows
  CHECK(q[0]["state"] == 0);
  CHECK(q[0]["state_name"] == "s0");
  CHECK(q[0]["action"] == 0);
  CHECK(q[0]["action_name"] == "stay");
  CHECK(q[0]["Q"]["exact"] == "5/2");
  CHECK(q[0]["Q"]["decimal"] == 2.5);
  CHECK(q[0]["Q"]["bound"] == 0);
  CHECK(q[0]["Q_j"][0]["exact"] == "1");
  CHECK(q[0]["Q_j"][1]["exact"] == "3/2");
  CHECK(q[1]["Q"]["exact"] == "3");
  CHECK(q[1]["Q_j"][0]["exact"] == "0");
  CHECK(q[1]["Q_j"][1]["exact"] == "3");
  CHECK(q[0]["pi_star"] == false);
  CHECK(q[1]["pi_star"] == true);
  CHECK(j["optimal"]["policy"][0]["action"] == 1);
  CHECK(j["optimal"]["policy"][0]["action_name"] == "leave");

  const auto& s = j["selfish"];
  CHECK(s["q"][0]["Q_j"][0]["exact"] == "2");
  CHECK(s["q"][0]["Q_j"][1]["exact"] == "3/2");
  CHECK(s["q"][0]["sum"]["exact"] == "7/2");
  CHECK(s["q"][0]["pi_tilde"] == true);
  CHECK(s["q"][0]["best_for"] == nlohmann::json::array({0}));
  CHECK(s["q"][1]["best_for"] == nlohmann::json::array({1}));
  CHECK(s["policy"][0]["action_name"] == "stay");
  const auto& pv = s["policy_values"][0];
  CHECK(pv["V_j"][0]["exact"] == "2");
  CHECK(pv["V_j"][1]["exact"] == "0");
  CHECK(pv["V_star"]["exact"] == "3");
  CHECK(pv["loss"]["exact"] == "1");
}

TEST_CASE("solve --format json: double values lie within their own bounds", "[cli]") {
  const auto r = run_cli("solve '" + illusion() + "' --format json");
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["model"]["arithmetic"] == "double");
  CHECK_FALSE(j["model"]["gamma"].contains("exact"));
  const auto& q = j["optimal"]["q"];
  check_value(q[0]["Q"], 2.5);
  check_value(q[0]["Q_j"][0], 1);
  check_value(q[0]["Q_j"][1], 1.5);
  check_value(q[1]["Q"], 3);
  const auto& s = j["selfish"]["q"];
  check_value(s[0]["Q_j"][0], 2);
  check_value(s[0]["sum"], 3.5);
  check_value(j["selfish"]["policy_values"][0]["loss"], 1);
}

TEST_CASE("solve --what evaluate --format json: Q_j^pi and V_j^pi rows", "[cli]") {
  const fs::path policy =
      fs::temp_directory_path() / ("qdecomp_solve_output_" + std::to_string(::getpid()) + ".qdp");
  {
    std::ofstream p(policy);
    p << "qdecomp-policy 1\nstates 2\nactions 2\np s0 stay 1/2\np s0 leave 1/2\n";
  }
  const auto r = run_cli("solve '" + illusion() + "' --exact --what evaluate --policy '" +
                         policy.string() + "' --format json");
  fs::remove(policy);
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  const auto& e = j["evaluate"];
  CHECK(e["q"][0]["Q_j"][0]["exact"] == "4/3");
  CHECK(e["q"][0]["Q_j"][1]["exact"] == "1");
  CHECK(e["q"][1]["Q_j"][1]["exact"] == "3");
  CHECK(e["v"][0]["V_j"][0]["exact"] == "2/3");
  CHECK(e["v"][0]["V_j"][1]["exact"] == "2");
  CHECK(e["v"][0]["V"]["exact"] == "8/3");
  CHECK(e["v"][1]["V"]["exact"] == "0");  // the terminal state
}

TEST_CASE("solve: the streamed file holds the same bytes as stdout - --states restricts rows",
          "[cli]") {
  for (const char* format : {"csv", "json"}) {
    const fs::path out = fs::temp_directory_path() /
                         ("qdecomp_solve_output_" + std::to_string(::getpid()) + "." + format);
    const auto to_file =
        run_cli("solve '" + illusion() + "' --format " + format + " -o '" + out.string() + "'");
    const auto to_stdout = run_cli("solve '" + illusion() + "' --format " + format);
    REQUIRE(to_file.exit_code == 0);
    CHECK(to_file.out.empty());
    CHECK(slurp(out) == to_stdout.out);
    fs::remove(out);
  }
  const auto r = run_cli("solve '" + illusion() + "' --format json --states T");
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["states_shown"] == nlohmann::json::array({1}));
  CHECK(j["optimal"]["q"].empty());  // T is terminal
}

TEST_CASE("solve --threads: the same bytes for 1 and 2 threads", "[cli][heavy]") {
  // 20,000 states x 4 actions: the solvers' loops are split between the threads
  const fs::path model =
      fs::temp_directory_path() / ("qdecomp_threads_" + std::to_string(::getpid()) + ".qdm");
  REQUIRE(run_cli("generate random --states 20000 --actions 4 --successors 3 --components 2 "
                  "--seed 3 -o '" +
                  model.string() + "'")
              .exit_code == 0);
  for (const char* method : {"vi", "pi"}) {
    INFO(method);
    const std::string base = "solve '" + model.string() +
                             "' --what all --format csv --tolerance 1e-8 --method " + method;
    const auto one = run_cli(base + " --threads 1");
    const auto two = run_cli(base + " --threads 2");
    REQUIRE(one.exit_code == 0);
    CHECK(two.exit_code == 0);
    CHECK(one.out == two.out);
  }
  fs::remove(model);
  CHECK(run_cli("solve '" + illusion() + "' --threads 0").exit_code == 2);
}

// `qdecomp check` through the built CLI (docs/cli.md, docs/oracle.md) on examples/illusion.qdm,
// whose references are known by hand: Q~_first(s0) = (2, 0), Q~_second(s0) = (3/2, 3),
// Q*_first(s0) = (1, 0), Q*_second(s0) = (3/2, 3) (the file's comment).
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "support/run_cli.hpp"

using qdecomp::testing::run_cli;
namespace fs = std::filesystem;

namespace {

const std::string kModel = std::string(QDECOMP_TEST_DATA_DIR) + "/../../examples/illusion.qdm";

/// Five runs around (first stay, first leave, second stay, second leave), offsets +-0.1,
/// +-0.05, 0 (mean exactly the given values up to rounding).
std::string write_tables(const std::string& name, double fs, double fl, double ss, double sl) {
  const fs::path p = fs::temp_directory_path() /
                     ("qdecomp_check_" + std::to_string(::getpid()) + "_" + name + ".csv");
  std::ofstream o(p);
  o << "# five runs\nrun,component,state,action,value,visits\n";
  const double off[5] = {0.1, -0.1, 0.05, -0.05, 0};
  for (int r = 0; r < 5; ++r) {
    o << r << ",first,s0,stay," << fs + off[r] << ",100\n";
    o << r << ",first,s0,leave," << fl + off[r] << ",100\n";
    o << r << ",second,s0,stay," << ss + off[r] << ",100\n";
    o << r << ",second,s0,leave," << sl + off[r] << ",100\n";
  }
  return p.string();
}

}  // namespace

TEST_CASE("CLI: check passes Q~_j tables against selfish - exit 0 - and fails them against optimal",
          "[cli][oracle]") {
  const std::string t = write_tables("tilde", 2, 0, 1.5, 3);
  const auto pass = run_cli("check '" + kModel + "' --tables '" + t + "'");
  CHECK(pass.exit_code == 0);
  CHECK(pass.out.find("verdict: PASS") != std::string::npos);
  CHECK(pass.out.find("4 pass, 0 fail, 0 unvisited") != std::string::npos);
  CHECK(pass.out.find("closer to: Q~_j") != std::string::npos);
  const auto fail = run_cli("check '" + kModel + "' --tables '" + t + "' --against optimal");
  CHECK(fail.exit_code == 1);
  CHECK(fail.out.find("verdict: FAIL") != std::string::npos);
  CHECK(fail.out.find("these tables look like Q~_j") != std::string::npos);
  const auto j = run_cli("check '" + kModel + "' --tables '" + t + "' --format json");
  REQUIRE(j.exit_code == 0);
  const auto doc = nlohmann::json::parse(j.out);
  CHECK(doc["schema"] == "qdecomp-check 1");
  CHECK(doc["counts"]["pass"] == 4);
  CHECK(doc["entries"].size() == 4);
  CHECK(doc["policy"][0]["pi_tilde"] == "stay");
  CHECK(doc["policy"][0]["pi_star"] == "leave");
  fs::remove(t);
}

TEST_CASE("CLI: check names a local Q that learned Q*_j", "[cli][oracle]") {
  const std::string t = write_tables("star", 1, 0, 1.5, 3);
  const auto r = run_cli("check '" + kModel + "' --tables '" + t + "'");
  CHECK(r.exit_code == 1);
  CHECK(r.out.find("closer to: Q*_j") != std::string::npos);
  CHECK(r.out.find("Sarsa's") != std::string::npos);
  CHECK(run_cli("check '" + kModel + "' --tables '" + t + "' --against optimal").exit_code == 0);
  fs::remove(t);
}

TEST_CASE("CLI: check refuses bad input with exit 2", "[cli][oracle]") {
  const std::string t = write_tables("bad", 2, 0, 1.5, 3);
  const auto a = run_cli("check '" + kModel + "' --tables '" + t + "' --against best");
  CHECK(a.exit_code == 2);
  CHECK(a.err.find("--against: 'best'") != std::string::npos);
  const auto b = run_cli("check '" + kModel + "' --tables '" + t + "' --alpha 1.5");
  CHECK(b.exit_code == 2);
  CHECK(b.err.find("alpha") != std::string::npos);
  const auto c = run_cli("check '" + kModel + "' --tables /nonexistent.csv");
  CHECK(c.exit_code == 2);
  CHECK(c.err.find("/nonexistent.csv") != std::string::npos);
  {
    std::ofstream o(t);
    o << "run,component,state,action,value\n0,first,s0,stay,2\n0,third,s0,stay,2\n";
  }
  const auto d = run_cli("check '" + kModel + "' --tables '" + t + "'");
  CHECK(d.exit_code == 2);
  CHECK(d.err.find(":3: component 'third'") != std::string::npos);
  fs::remove(t);
}

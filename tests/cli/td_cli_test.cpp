// qdecomp td-fixed-point (src/cli/td_command.cpp): the hand-derived case of
// tests/solvers/td_fixed_point_test.cpp through the CLI in every format, a singular system
// (exit 1, named), and bad input (exit 2, one line naming the file, line and field).
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

#include "support/run_cli.hpp"

namespace fs = std::filesystem;
using qdecomp::testing::run_cli;

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("qdecomp_td_cli_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string write(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p.string();
}

// State 0: a0 pays 1 and ends with probability 1/2 (else back to 0), a1 pays 0 and ends.
const char* kModel =
    "qdecomp-model 1\ngamma 1\nstates 2\nactions 2 a0 a1\ncomponents 1 r\nterminal 1\n"
    "t 0 0 0 1/2 1\nt 0 0 1 1/2 1\nt 0 1 1 1 0\n";
const char* kBias = "qdecomp-features 1\nfeatures 1 bias\nphi 0 a0 1\nphi 0 a1 1\n";

}  // namespace

TEST_CASE("td-fixed-point: the hand-derived case in every format", "[cli][td]") {
  const auto dir = fresh_dir("hand");
  const auto model = write(dir, "two.qdm", kModel);
  const auto feats = write(dir, "bias.qdf", kBias);
  // pi uniform (epsilon = 1 around pi*): theta = 2/3 = the projection's weight (the test of
  // the library derives it), Q^pi = (4/3, 0): every distance 2/3
  const auto j =
      run_cli("td-fixed-point " + model + " --features " + feats + " --epsilon 1 --format json");
  REQUIRE(j.exit_code == 0);
  const auto doc = nlohmann::json::parse(j.out);
  CHECK(doc["certificate"]["status"] == "converged");
  CHECK(doc["certificate"]["accuracy"] == "exact");
  CHECK(doc["weighting"] == "visits");
  CHECK(doc["components"][0]["theta"][0]["text"] == "2/3");
  CHECK(doc["components"][0]["projection_weights"][0]["text"] == "2/3");
  CHECK(doc["components"][0]["td_bias"]["rms"].get<double>() == Approx(2.0 / 3).epsilon(1e-15));
  CHECK(doc["pairs"][0]["weight"] == "2/3");
  CHECK(doc["pairs"][0]["q_pi"][0].get<double>() == Approx(4.0 / 3).epsilon(1e-15));
  // pi* (a0 forever): Q^pi(a0) = 2, a1 never taken; theta = 2 fits a0 exactly
  const auto t = run_cli("td-fixed-point " + model + " --features " + feats);
  REQUIRE(t.exit_code == 0);
  CHECK_THAT(t.out, Catch::Contains("bias     2       2"));
  const auto c = run_cli("td-fixed-point " + model + " --features " + feats +
                         " --epsilon 1 --weighting visits --format csv");
  REQUIRE(c.exit_code == 0);
  CHECK_THAT(c.out, Catch::Contains("theta,r,bias,,,0.6666666666666666,2/3,,"));
  CHECK_THAT(c.out, Catch::Contains("pair_weight,,,0,a1,0.6666666666666666,2/3,,"));
}

TEST_CASE("td-fixed-point: a system the policy leaves undetermined exits 1 and says why",
          "[cli][td]") {
  const auto dir = fresh_dir("singular");
  const auto model = write(dir, "two.qdm", kModel);
  // one feature per action: pi* never takes a1, so its weight is not determined
  const auto feats =
      write(dir, "onehot.qdf", "qdecomp-features 1\nfeatures 2\nphi 0 a0 1 0\nphi 0 a1 0 1\n");
  const auto r = run_cli("td-fixed-point " + model + " --features " + feats);
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.out, Catch::Contains("status: singular"));
  CHECK_THAT(r.err, Catch::Contains("exploring policy"));
  CHECK(run_cli("td-fixed-point " + model + " --features " + feats + " --epsilon 1/10").exit_code ==
        0);
}

TEST_CASE("td-fixed-point: bad input exits 2 naming the file, line and field", "[cli][td]") {
  const auto dir = fresh_dir("bad");
  const auto model = write(dir, "two.qdm", kModel);
  struct Case {
    std::string features, args, message;
  };
  const std::vector<Case> cases = {
      {"features 1\nphi 0 a0 1\n", "", "expected the header 'qdecomp-features 1'"},
      {"qdecomp-features 1\nfeatures 1\nphi 0 a0 1\n", "", "no 'phi' line for the pair (0, a1)"},
      {"qdecomp-features 1\nfeatures 1\nphi 0 a0 1\nphi 0 a0 2\nphi 0 a1 1\n", "",
       ":4: the pair (0, a0) was given on line 3"},
      {"qdecomp-features 1\nfeatures 1\nphi 1 a0 1\n", "", ":3: state '1' is terminal"},
      {"qdecomp-features 1\nfeatures 1\nphi 0 a0 x\nphi 0 a1 1\n", "",
       ":3: feature 1: 'x' is not an exact number"},
      {"qdecomp-features 1\nfeatures 2\nphi 0 a0 1\n", "", ":3: 'phi STATE ACTION' needs 2 values"},
      {"qdecomp-features 1\nfeatures 1\nphi 0 a7 1\n", "", ":3: no action 'a7' in the model"},
      {"qdecomp-features 1\nphi 0 a0 1\n", "", ":2: 'phi' before the 'features' line"},
      {"qdecomp-features 1\nfeatures 0\n", "", ":2: features"},
      {kBias, "--epsilon 2", "--epsilon: '2' is not an exact number in [0, 1]"},
      {kBias, "--weighting stationary", "--weighting: unknown weighting 'stationary'"},
      {kBias, "--start-states 1", "--start-states: state '1' is terminal"},
      {kBias, "--format xml", "--format: unknown format 'xml'"},
  };
  int i = 0;
  for (const auto& c : cases) {
    const auto feats = write(dir, "f" + std::to_string(i++) + ".qdf", c.features);
    const auto r = run_cli("td-fixed-point " + model + " --features " + feats + " " + c.args);
    INFO(c.features << " | " << c.args << "\n" << r.err);
    CHECK(r.exit_code == 2);
    CHECK_THAT(r.err, Catch::Contains(c.message));
    CHECK(r.out.empty());
  }
  // the output may not replace an input
  const auto feats = write(dir, "ok.qdf", kBias);
  CHECK(run_cli("td-fixed-point " + model + " --features " + feats + " -o " + feats).exit_code ==
        2);
}

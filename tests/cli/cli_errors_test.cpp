// The catalogue of bad inputs through the CLI: every malformed model and policy file of
// tests/data/malformed (EXPECTED.tsv gives the line and message the reader must report) and a
// list of bad invocations. Each must exit with status 2 and print exactly one line on stderr
// naming what is wrong; none may crash (a signal gives exit code -1 here) or print values.
#include <catch2/catch.hpp>

#include <fstream>
#include <vector>

#include "support/run_cli.hpp"
#include "support/tsv.hpp"

using qdecomp::testing::data_path;
using qdecomp::testing::run_cli;

namespace {

struct Expected {
  std::string file, line, message, model;
};

std::vector<Expected> read_manifest() {
  std::vector<Expected> out;
  for (const auto& f : qdecomp::testing::read_tsv(data_path("malformed/EXPECTED.tsv"))) {
    REQUIRE(f.size() >= 3);
    out.push_back({f[0], f[1], f[2], f.size() > 3 ? f[3] : ""});
  }
  return out;
}

std::size_t count_lines(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

}  // namespace

TEST_CASE("CLI: every malformed file of the catalogue exits 2 with its message", "[cli]") {
  const auto manifest = read_manifest();
  REQUIRE(manifest.size() >= 40);
  for (const auto& e : manifest) {
    const std::string file = data_path("malformed/" + e.file);
    std::string args;
    if (e.model.empty())
      args = "validate '" + file + "'";
    else
      args =
          "solve '" + data_path("models/" + e.model) + "' --what evaluate --policy '" + file + "'";
    INFO("qdecomp " << args);
    const auto r = run_cli(args);
    CHECK(r.exit_code == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK_THAT(r.err, Catch::StartsWith("qdecomp: error: " + file + ":" + e.line + ": "));
    CHECK_THAT(r.err, Catch::Contains(e.message));
    CHECK(r.out.empty());
  }
}

TEST_CASE("CLI: bad invocations exit 2 with a message naming the problem", "[cli]") {
  const std::string model = "'" + data_path("models/chain_terminal.qdm") + "'";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"", "qdecomp: a subcommand is required (validate, solve"},
      {"frobnicate", "frobnicate"},
      {"validate", "MODEL is required"},
      {"validate /nonexistent/model.qdm", "/nonexistent/model.qdm: cannot open"},
      {"solve", "MODEL is required"},
      {"solve " + model + " --what everything", "--what"},
      {"solve " + model + " --format xml", "--format"},
      {"solve " + model + " --method newton", "--method"},
      {"solve " + model + " --what evaluate", "--what evaluate needs --policy FILE"},
      {"solve " + model + " --policy x.qdp", "--policy is only used with --what evaluate"},
      {"solve " + model + " --tolerance 0", "--tolerance: must be a finite number > 0"},
      {"solve " + model + " --tolerance -1", "--tolerance"},
      {"solve " + model + " --tolerance abc", "--tolerance"},
      {"solve " + model + " --states nowhere", "--states: no state 'nowhere'"},
      {"solve " + model + " --states 99", "--states: no state '99'"},
      {"solve " + model + " --what evaluate --policy /nonexistent.qdp",
       "/nonexistent.qdp: cannot open"},
      {"solve " + model + " -o /nonexistent-dir/out.txt", "/nonexistent-dir/out.txt"},
      {"generate", "qdecomp generate: a subcommand is required (random)"},
      {"generate random", "--states is required"},
      {"generate random --states 0 --actions 2 --successors 1 --components 1 --seed 1", "states"},
      {"generate random --states 5 --actions 0 --successors 1 --components 1 --seed 1", "actions"},
      {"generate random --states 5 --actions 2 --successors 9 --components 1 --seed 1",
       "successors"},
      {"generate random --states 5 --actions 2 --successors 1 --components 0 --seed 1",
       "components"},
      {"generate random --states 5 --actions 2 --successors 1 --components 1 --seed -3", "--seed"},
      {"generate random --states 5 --actions 2 --successors 1 --components 1 --seed 1 --gamma 1.5",
       "gamma"},
      {"generate random --states 5 --actions 2 --successors 1 --components 1 --seed 1 --gamma 0",
       "gamma"},
      {"generate random --states 5 --actions 2 --successors 1 --components 1 --seed 1 --gamma nan",
       "--gamma"},
      {"generate random --states 5 --actions 2 --successors 1 --components 1 --seed 1 --terminals "
       "5",
       "terminal"},
      {"generate random --states x --actions 2 --successors 1 --components 1 --seed 1", "--states"},
  };
  for (const auto& [args, message] : cases) {
    INFO("qdecomp " << args);
    const auto r = run_cli(args);
    CHECK(r.exit_code == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK_THAT(r.err, Catch::Contains(message));
    CHECK(r.out.empty());
  }
}

TEST_CASE("CLI: solve exit codes follow the certificates", "[cli]") {
  // chain_terminal has gamma = 1 and a component (progress) whose own optimum is unbounded
  // (a cycle of non-negative rewards with a positive one): `solve` says +infinity and exits 1.
  const auto r = run_cli("solve '" + data_path("models/chain_terminal.qdm") + "' --what selfish");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.out, Catch::Contains("unbounded"));
  CHECK_THAT(r.out, Catch::Contains("the optimal value is +infinity at 2 state(s)"));
  const auto ok = run_cli("solve '" + data_path("models/three_components.qdm") + "' --exact");
  CHECK(ok.exit_code == 0);
  CHECK(ok.err.empty());
}

TEST_CASE("CLI: solve --timings names every phase on stderr and changes no output byte", "[cli]") {
  // Each format is built on its own now (only the requested one); the output with and without
  // --timings must be the same bytes, and stderr must name the phases of the solve.
  const std::string model = "'" + data_path("models/three_components.qdm") + "'";
  for (const char* format : {"table", "csv", "json"}) {
    INFO(format);
    const auto plain = run_cli("solve " + model + " --what all --format " + format);
    const auto timed = run_cli("solve " + model + " --what all --format " + format + " --timings");
    // (exit 1 here: a double certificate of this model misses the default 1e-9; same for both)
    CHECK((plain.exit_code == 0 || plain.exit_code == 1));
    CHECK(timed.exit_code == plain.exit_code);
    CHECK(plain.out == timed.out);
    CHECK(plain.err.empty());
    // (no "convert": without --exact or --what evaluate the double reader reads the model
    // straight into double)
    for (const char* phase : {"read ", "solve optimal ", "solve selfish ", "write ", "total "})
      CHECK_THAT(timed.err, Catch::Contains(phase));
    CHECK(count_lines(timed.err) == 1);
  }
  // --exact: read, then the exact solve, no conversion
  const auto ex = run_cli("solve " + model + " --exact --timings");
  CHECK_THAT(ex.err, Catch::Contains("read ") && !Catch::Contains("convert "));
  // the formats do not leak into each other: CSV has no JSON brace, JSON no CSV header
  const auto csv = run_cli("solve " + model + " --what all --format csv");
  const auto json = run_cli("solve " + model + " --what all --format json");
  CHECK(csv.out.rfind("section,quantity", 0) == 0);
  CHECK(json.out.rfind("{", 0) == 0);
}

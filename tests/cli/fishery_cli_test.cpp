// `qdecomp fishery reference` through the built CLI: its Markdown is the same text on every run
// (wall-clock times go to stderr), as every output of qdecomp; so is `fishery learn`'s run text.
#include <catch2/catch.hpp>
#include <string>

#include "support/run_cli.hpp"

using qdecomp::testing::CliResult;
using qdecomp::testing::run_cli;

namespace {

/// Runs `args` twice: both must succeed with the same stdout; returns the first run.
CliResult run_twice_same_output(const std::string& args) {
  const auto first = run_cli(args), second = run_cli(args);
  REQUIRE(first.exit_code == 0);
  REQUIRE(second.exit_code == 0);
  CHECK(first.out == second.out);
  return first;
}

}  // namespace

TEST_CASE("CLI: fishery reference writes the same Markdown on every run - its times on stderr",
          "[cli][fishery]") {
  // 12 stocks x 4 effort profiles: a tenth of a second
  const auto first =
      run_twice_same_output("fishery reference --effort-levels 2 --stock-step 200 -o -");
  CHECK_THAT(first.out, Catch::Contains("| V* |"));
  CHECK_THAT(first.out, !Catch::Contains("built in") && !Catch::Contains("solved in"));
  CHECK_THAT(first.err, Catch::Contains("qdecomp fishery reference: model built in") &&
                            Catch::Contains(" s, solved in "));
}

TEST_CASE("CLI: fishery learn writes the same run text on every run - its time on stderr",
          "[cli][fishery]") {
  const auto first =
      run_twice_same_output("fishery learn --episodes 20 --test-every 10 --test-episodes 2 -o -");
  CHECK_THAT(first.out, Catch::StartsWith("# local-sarsa seed 0: ") &&
                            Catch::Contains("episode,train_seasons,value"));
  CHECK_THAT(first.out, !Catch::Contains(" s, "));  // the seconds were in the first line
  CHECK_THAT(first.err, Catch::StartsWith("qdecomp fishery learn: local-sarsa seed 0 in "));
}

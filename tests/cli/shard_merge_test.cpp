// `--shard I/N` (reproduce racetrack|fishery, learn, table dollars-euros, map dollars-euros) and
// `qdecomp merge` (docs/scaling.md, "Shards"): shards run in parallel by GNU parallel (Debian
// package `parallel`, installed by scripts/install-deps.sh) and merged give the same files as the
// command on one machine, byte for byte, timings.txt (wall-clock times and resume counts) apart;
// the merge resumes every run (it computes none); merge refuses incomplete or mixed shard sets.
#include <catch2/catch.hpp>

#include <filesystem>
#include <string>
#include <utility>

#include "support/run_cli.hpp"

using qdecomp::testing::run_cli;
using qdecomp::testing::run_shell;
namespace fs = std::filesystem;

namespace {

const std::string kArgs =
    "reproduce racetrack --track tiny --seeds 3 --episodes 40 --methods "
    "local-q,local-sarsa,global-q";

const std::string kCli = std::string("'") + QDECOMP_CLI_PATH + "'";

/// In a fresh folder `dir`: the command run on one machine (in single/), its `shards` shards run
/// by GNU parallel (shard1 ...), merged (in merged/); the two folders must hold the same files,
/// timings.txt and the `runs` folders apart. `folder` is the option that names a shard's folder:
/// reproduce's --output (then both runs write out/), or --runs-dir (learn, table, map: the
/// command's own outputs are named in `args`, and the merge keeps the runs in merged/runs).
/// Returns the shell-quoted folder and the merge's stderr.
std::pair<std::string, std::string> single_and_merged(const fs::path& dir, const std::string& args,
                                                      int shards,
                                                      const std::string& folder = "--output") {
  fs::remove_all(dir);
  fs::create_directories(dir / "single");
  fs::create_directories(dir / "merged");
  const std::string d = "'" + dir.string() + "'";
  std::string list, folders;
  for (int i = 1; i <= shards; ++i) {
    list += " " + std::to_string(i);
    folders += " ../shard" + std::to_string(i);
  }
  const bool reproduce = folder == "--output";
  REQUIRE(
      run_shell("cd " + d + "/single && " + kCli + " " + args + (reproduce ? " --output out" : ""))
          .exit_code == 0);
  const auto par =
      run_shell("cd " + d + " && parallel --will-cite --halt now,fail=1 " + kCli + " " + args +
                " " + folder + " shard{} --shard {}/" + std::to_string(shards) + " :::" + list);
  INFO(par.err);
  REQUIRE(par.exit_code == 0);
  const auto merge = run_shell("cd " + d + "/merged && " + kCli + " merge " +
                               (reproduce ? "out" : "runs") + folders);
  INFO(merge.err);
  REQUIRE(merge.exit_code == 0);
  const auto diff = run_shell("diff -r -x timings.txt " + std::string(reproduce ? "" : "-x runs ") +
                              d + "/single " + d + "/merged");
  INFO(diff.out);
  CHECK(diff.exit_code == 0);
  return {d, merge.err};
}

}  // namespace

TEST_CASE("CLI: racetrack shards run by GNU parallel and merged equal the one-machine run",
          "[cli]") {
  const fs::path dir = fs::temp_directory_path() / ("qdecomp_shards_" + std::to_string(::getpid()));
  const std::string d = single_and_merged(dir, kArgs, 3).first;
  const std::string q = kCli;
  CHECK(fs::exists(dir / "merged" / "out" / "figure2.png"));
  CHECK(fs::exists(dir / "merged" / "out" / "runs" / "global-q-seed002.csv"));

  // merge refuses: a missing shard, a shard twice, another command, a folder without shard.txt
  CHECK_THAT(run_shell("cd " + d + " && " + q + " merge x shard1 shard2").err,
             Catch::Contains("shard 3/3 is missing"));
  CHECK_THAT(run_shell("cd " + d + " && " + q + " merge x shard1 shard1 shard2 shard3").err,
             Catch::Contains("given twice"));
  REQUIRE(
      run_shell("cd " + d + " && " + q + " " + kArgs + " --root-seed 5 --output other --shard 1/3")
          .exit_code == 0);
  CHECK_THAT(run_shell("cd " + d + " && " + q + " merge x other shard2 shard3").err,
             Catch::Contains("another command or shard count"));
  CHECK_THAT(run_shell("cd " + d + " && " + q + " merge x single shard2").err,
             Catch::Contains("no shard.txt"));
  CHECK(run_cli(kArgs + " --shard 4/3 --output '" + (dir / "bad").string() + "'").exit_code == 2);
  fs::remove_all(dir);
}

TEST_CASE("CLI: fishery shards merged equal the one-machine run", "[cli][heavy]") {
  const fs::path dir =
      fs::temp_directory_path() / ("qdecomp_fishery_shards_" + std::to_string(::getpid()));
  single_and_merged(dir,
                    "reproduce fishery --initial-stock 400 --carrying-capacity 500 --seeds 2 "
                    "--episodes 30",
                    2);
  fs::remove_all(dir);
}

TEST_CASE("CLI: learn - table and map shards merged equal the one-machine run", "[cli]") {
  const fs::path dir =
      fs::temp_directory_path() / ("qdecomp_learn_shards_" + std::to_string(::getpid()));
  {
    const auto [d, err] = single_and_merged(
        dir,
        "learn dollars-euros --method local-sarsa --seeds 5 --steps 3000 --format csv -o "
        "learn.csv",
        3, "--runs-dir");
    CHECK_THAT(err, Catch::Contains("5 runs: 0 computed, 5 kept"));
    CHECK(fs::file_size(dir / "merged" / "learn.csv") > 0);
    // a run file edited by hand is refused, naming it; another --steps too
    const fs::path run = dir / "merged" / "runs" / "runs" / "local-sarsa-seed001.csv";
    REQUIRE(run_shell("sed -i 's/^0,/0,1/' '" + run.string() + "'").exit_code == 0);
    const auto altered = run_shell("cd " + d + "/merged && " + kCli +
                                   " learn dollars-euros --method local-sarsa --seeds 5 --steps "
                                   "3000 --runs-dir runs");
    CHECK(altered.exit_code == 2);
    CHECK_THAT(altered.err, Catch::Contains("local-sarsa-seed001.csv: cannot be resumed: altered"));
    const auto other = run_shell("cd " + d + "/merged && " + kCli +
                                 " learn dollars-euros --method local-sarsa --seeds 5 --steps "
                                 "4000 --runs-dir runs");
    CHECK(other.exit_code == 2);
    CHECK_THAT(other.err, Catch::Contains("steps=3000 (now 4000)"));
    // --shard without --runs-dir
    CHECK_THAT(run_cli("learn dollars-euros --method local-q --shard 1/2").err,
               Catch::Contains("--shard: needs --runs-dir"));
  }
  {
    const auto [d, err] = single_and_merged(
        dir, "table dollars-euros --learn-steps 3000 --learn-seeds 3 --format csv -o table.csv", 2,
        "--runs-dir");
    CHECK_THAT(err, Catch::Contains("6 runs: 0 computed, 6 kept"));
  }
  {
    const auto [d, err] = single_and_merged(
        dir, "map dollars-euros --resolution 21 --no-figure --output-dir mapout", 3, "--runs-dir");
    CHECK_THAT(err, Catch::Contains("21 rows: 0 computed, 21 kept"));
    CHECK(fs::exists(dir / "merged" / "mapout" / "map.csv"));
  }
  fs::remove_all(dir);
}

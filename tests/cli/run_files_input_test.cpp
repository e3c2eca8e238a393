// Run files, shard manifests and shard options go through the one input check (docs/cli.md; items
// 7, 13 and 14): a FIFO or a link to a device in place of a run file is refused (exit 2, named)
// instead of blocking or reading for ever; a file of the user's that is named like a run file
// is left alone, not deleted; merge refuses a shard whose runs/ is gone, a manifest whose shard
// line has trailing text or CRLF line ends; --shard is I/N in digits only. Every command runs
// under `timeout 60`, so that a blocking read fails the test (exit 124) instead of hanging it.
#include <sys/stat.h>

#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>

#include "support/run_cli.hpp"

using qdecomp::testing::run_shell;
namespace fs = std::filesystem;

namespace {

const std::string kCli = std::string("timeout 60 '") + QDECOMP_CLI_PATH + "'";
const std::string kModel = std::string(QDECOMP_TEST_DATA_DIR) + "/../../examples/illusion.qdm";

fs::path fresh(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("qdecomp_runfiles_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string learn(const fs::path& dir, const std::string& extra = "") {
  return kCli + " learn '" + kModel + "' --method local-q --steps 100 --seeds 2 --runs-dir '" +
         dir.string() + "'" + extra;
}

}  // namespace

TEST_CASE("CLI: a run file that is a FIFO or a link to a device is refused", "[cli]") {
  for (const char* kind : {"fifo", "zero"}) {
    INFO(kind);
    const fs::path d = fresh(kind);
    fs::create_directories(d / "runs");
    const fs::path f = d / "runs" / "local-q-seed000.csv";
    if (std::string(kind) == "fifo")
      REQUIRE(::mkfifo(f.c_str(), 0600) == 0);
    else
      fs::create_symlink("/dev/zero", f);
    for (const char* force : {"", " --force"}) {
      const auto r = run_shell(learn(d, force));
      CHECK(r.exit_code == 2);
      CHECK(r.err.find("local-q-seed000.csv") != std::string::npos);
      CHECK(r.err.find("not a regular file") != std::string::npos);
    }
    fs::remove_all(d);
  }
}

TEST_CASE("CLI: a user's file named like a run file is never deleted", "[cli]") {
  const fs::path d = fresh("user");
  fs::create_directories(d / "runs");
  std::ofstream(d / "runs" / "my-seedlings.csv") << "my own data\n";
  const auto r = run_shell(learn(d));
  CHECK(r.exit_code == 0);
  CHECK(fs::exists(d / "runs" / "my-seedlings.csv"));
  CHECK(r.err.find("left") != std::string::npos);
  // a stale run file qdecomp wrote (other seeds) is still removed
  REQUIRE(run_shell(learn(d, "")).exit_code == 0);
  const auto three =
      run_shell(kCli + " learn '" + kModel +
                "' --method local-q --steps 100 --seeds 1 --runs-dir '" + d.string() + "'");
  CHECK(three.exit_code == 0);
  CHECK_FALSE(fs::exists(d / "runs" / "local-q-seed001.csv"));
  CHECK(fs::exists(d / "runs" / "my-seedlings.csv"));
  fs::remove_all(d);
}

TEST_CASE("CLI: shards and manifests are read strictly", "[cli]") {
  const fs::path d = fresh("shards");
  for (const char* bad : {"''", "'+1/2'", "' 1/2'", "'1/+2'", "'1/2x'", "'0/2'", "'3/2'"}) {
    INFO(bad);
    const auto r = run_shell(learn(d / "s", std::string(" --shard ") + bad));
    CHECK(r.exit_code == 2);
    CHECK(r.err.find("I/N") != std::string::npos);
  }
  // two good shards, then spoil them one way at a time
  for (int i = 1; i <= 2; ++i)
    REQUIRE(run_shell(learn(d / ("s" + std::to_string(i)), " --shard " + std::to_string(i) + "/2"))
                .exit_code == 0);
  const std::string merge = kCli + " merge '" + (d / "out").string() + "' '" + (d / "s1").string() +
                            "' '" + (d / "s2").string() + "'";
  const std::string manifest = qdecomp::testing::slurp(d / "s2" / "shard.txt");
  {
    std::string t = manifest;
    t.replace(t.find("shard 2/2"), 9, "shard 2/2garbage");
    std::ofstream(d / "s2" / "shard.txt") << t;
    const auto r = run_shell(merge);
    CHECK(r.exit_code == 2);
    CHECK(r.err.find("is not 'shard I/N'") != std::string::npos);
  }
  {
    std::string crlf;
    for (char c : manifest) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
    std::ofstream(d / "s2" / "shard.txt") << crlf;
    const auto r = run_shell(merge);
    CHECK(r.exit_code == 2);
    CHECK(r.err.find("CRLF") != std::string::npos);
  }
  std::ofstream(d / "s2" / "shard.txt") << manifest;
  fs::remove_all(d / "s2" / "runs");
  const auto gone = run_shell(merge);
  CHECK(gone.exit_code == 2);
  CHECK(gone.err.find("s2/runs: missing") != std::string::npos);
  fs::remove_all(d);
}

TEST_CASE("CLI: an interrupted reproduce leaves a folder marked incomplete - no stale report.md",
          "[cli][heavy]") {
  // a full run interrupted over a --quick report once left the quick report.md
  // beside the full run's map.csv and figures
  const fs::path d = fresh("reproduce");
  const std::string out = "'" + (d / "report").string() + "'";
  // a hang guard only: the sanitized build's reproduce --quick takes about a minute beside
  // other tests
  const std::string slow_cli = std::string("timeout 900 '") + QDECOMP_CLI_PATH + "'";
  REQUIRE(run_shell(slow_cli + " reproduce --quick --output " + out).exit_code == 0);
  CHECK(fs::exists(d / "report" / "report.md"));
  CHECK_FALSE(fs::exists(d / "report" / "INCOMPLETE"));
  // the full run is interrupted after 3 seconds (it takes minutes)
  const auto cut = run_shell("timeout -s INT 3 '" + std::string(QDECOMP_CLI_PATH) +
                             "' reproduce --output " + out);
  CHECK(cut.exit_code != 0);
  CHECK(fs::exists(d / "report" / "INCOMPLETE"));
  CHECK_FALSE(fs::exists(d / "report" / "report.md"));
  // finishing (here: the quick report again) removes the mark
  REQUIRE(run_shell(slow_cli + " reproduce --quick --output " + out).exit_code == 0);
  CHECK(fs::exists(d / "report" / "report.md"));
  CHECK_FALSE(fs::exists(d / "report" / "INCOMPLETE"));
  fs::remove_all(d);
}

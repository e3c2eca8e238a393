// The hostile-input catalogue of the CLI (docs/testing.md): tests/data/hostile/CASES.tsv lists, per
// case, the arguments, the exit code and a substring of the message. Every case must end with
// its exit code (never a signal: run_cli reports a crash as -1), contain its message, and, for
// bad input (exit 2), print exactly one line on stderr and nothing on stdout.
#include <catch2/catch.hpp>

#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

#include "support/run_cli.hpp"
#include "support/tsv.hpp"

using qdecomp::testing::data_path;
using qdecomp::testing::run_cli;
namespace fs = std::filesystem;

namespace {

struct HostileCase {
  std::string name;
  int exit_code = 0;
  std::string stream, substring, args;
};

std::vector<HostileCase> read_cases() {
  std::vector<HostileCase> out;
  for (const auto& f : qdecomp::testing::read_tsv(data_path("hostile/CASES.tsv"))) {
    INFO(f[0]);
    REQUIRE(f.size() == 5);
    out.push_back({f[0], std::stoi(f[1]), f[2], f[3], f[4]});
  }
  REQUIRE(!out.empty());
  return out;
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (std::size_t i = s.find(from); i != std::string::npos; i = s.find(from, i + to.size()))
    s.replace(i, from.size(), to);
  return s;
}

struct RemoveAtExit {
  fs::path path;
  ~RemoveAtExit() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

}  // namespace

// Each case is a section named as the case, so that ctest runs it alone by name ("hostile:
// NAME", tests/CMakeLists.txt); without a filter Catch2 runs the sections one after another.
TEST_CASE("CLI: the hostile-input catalogue", "[cli][hostile]") {
  const auto cases = read_cases();
  CHECK(cases.size() >= 230);
  std::set<std::string> names;
  for (const auto& c : cases) {
    INFO("case " << c.name);
    CHECK(names.insert(c.name).second);  // unique names
  }
  const fs::path root =
      fs::temp_directory_path() / ("qdecomp_hostile_" + std::to_string(::getpid()));
  const fs::path shared = root / "shared";
  // Catch2 runs the test case once per section: the shared files are written once and the
  // folder is removed when the process ends
  static const RemoveAtExit remove_root{root};
  int n = 0;
  bool entered = false;  // one section per pass; none when `-c NAME` names no case
  for (const auto& c : cases) {
    const fs::path tmp = root / std::to_string(n++);
    DYNAMIC_SECTION(c.name) {
      entered = true;
      INFO("case " << c.name);
      fs::create_directories(tmp);
      REQUIRE(::mkfifo((tmp / "fifo").c_str(), 0600) == 0);
      fs::create_symlink("real", tmp / "link");
      if (c.args.find("{shared}") != std::string::npos && !fs::exists(shared / "long.tra")) {
        // a 17 MiB line in a .qdm, a DRN and a PRISM .tra (written only for the cases using them)
        fs::create_directories(shared);
        std::ofstream(shared / "long.qdm", std::ios::binary)
            << "qdecomp-model 1\n#" << std::string(std::size_t{17} << 20, 'x') << "\n";
        std::ofstream(shared / "long.drn", std::ios::binary)
            << "// qdecomp-gamma 1/2\n//" << std::string(std::size_t{17} << 20, 'x') << "\n";
        std::ofstream(shared / "long.tra", std::ios::binary)
            << "#" << std::string(std::size_t{17} << 20, 'x') << "\n";
      }
      std::string args = replace_all(c.args, "{data}", std::string(QDECOMP_TEST_DATA_DIR));
      args = replace_all(args, "{tmp}", tmp.string());
      args = replace_all(args, "{shared}", shared.string());
      const bool shell = args.find("{qdecomp}") != std::string::npos;
      args = replace_all(args, "{qdecomp}", std::string("'") + QDECOMP_CLI_PATH + "'");
      INFO((shell ? "" : "qdecomp ") << args);
      const auto r = shell ? qdecomp::testing::run_shell(args) : run_cli(args);
      INFO("stdout: " << r.out.substr(0, 2000) << "\nstderr: " << r.err.substr(0, 2000));
      CHECK(r.exit_code == c.exit_code);
      const std::string& text = c.stream == "err" ? r.err : r.out;
      CHECK(text.find(c.substring) != std::string::npos);
      if (c.exit_code == 2) {
        CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
        CHECK(r.err.rfind("qdecomp: error: ", 0) == 0);
        CHECK(r.out.empty());
      }
      fs::remove_all(tmp);
    }
  }
  CHECK(entered);
}

TEST_CASE("CLI: a killed writer leaves no temporary file behind", "[cli][hostile]") {
  const fs::path dir = fs::temp_directory_path() / ("qdecomp_kill_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string cli = std::string("'") + QDECOMP_CLI_PATH + "'";
  const std::string model = "'" + data_path("models/three_components.qdm") + "'";
  const std::string out = (dir / "trace.txt").string();
  const auto temporaries = [&] {
    int n = 0;
    for (const auto& e : fs::directory_iterator(dir))
      n += e.path().filename().string().rfind(".trace.txt.tmp.", 0) == 0;
    return n;
  };
  // a long trace written to -o, stopped by SIGTERM (then SIGINT) while it writes: the handler
  // removes the temporary file, and the target never appears
  for (const char* sig : {"TERM", "INT"}) {
    INFO("SIG" << sig);
    const auto r = qdecomp::testing::run_shell(
        cli + " trace " + model + " --method local-q --steps 100000000 --seed 1 --force -o '" +
        out + "' & pid=$!; sleep 1; kill -" + sig + " $pid; wait $pid; echo exit=$?");
    CHECK(r.out.find("exit=0") == std::string::npos);
    CHECK(temporaries() == 0);
    CHECK(!fs::exists(out));
  }
  // SIGKILL cannot be handled: the temporary file stays, and the next write to the same target
  // removes it (its process is gone)
  qdecomp::testing::run_shell(cli + " trace " + model +
                              " --method local-q --steps 100000000 --seed 1 --force -o '" + out +
                              "' & pid=$!; sleep 1; kill -KILL $pid; wait $pid");
  CHECK(temporaries() == 1);
  const auto r =
      run_cli("trace " + model + " --method local-q --steps 10 --seed 1 -o '" + out + "'");
  CHECK(r.exit_code == 0);
  CHECK(temporaries() == 0);
  CHECK(fs::exists(out));
  fs::remove_all(dir);
}

TEST_CASE("CLI: a 10-million-digit number is abbreviated in messages", "[cli][hostile]") {
  const fs::path dir = fs::temp_directory_path() / ("qdecomp_digits_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path model = dir / "digits.qdm";
  {
    std::ofstream f(model, std::ios::binary);
    f << "qdecomp-model 1\ngamma 1/2\nstates 2 s0 T\nactions 1 go\ncomponents 1 r\nterminal 1\n"
      << "t 0 0 1 1 1/1" << std::string(10'000'000, '0') << "\n";
  }
  const auto r = run_cli("solve '" + model.string() + "'");
  CHECK(r.exit_code == 2);
  CHECK(r.err.size() < 1000);
  CHECK(r.err.find(":7: transition (s=0, a=0) -> 1: reward of component 'r'") != std::string::npos);
  CHECK(r.err.find("underflows double") != std::string::npos);
  CHECK(r.err.find("characters)") != std::string::npos);
  // the same in a DRN probability and a PRISM reward, and in the number reader's own reason
  // (a million-digit DRN probability once gave a 2 MB line)
  {
    std::ofstream f(dir / "digits.drn", std::ios::binary);
    f << "// qdecomp-gamma 1/2\n@type: MDP\n@parameters\n\n@reward_models\nr\n@nr_states\n1\n"
      << "@nr_choices\n1\n@model\nstate 0\n\taction go [1]\n\t\t0 : 0."
      << std::string(1'000'000, '3') << "x\n";
  }
  {
    std::ofstream(dir / "digits.tra", std::ios::binary) << "# qdecomp-gamma 1/2\n1 1 1\n0 0 0 1\n";
    std::ofstream(dir / "digits.trew", std::ios::binary)
        << "1 1 1\n0 0 0 " << std::string(1'000'000, '7') << "e\n";
  }
  for (const char* f : {"digits.drn", "digits.tra"}) {
    INFO(f);
    const auto c =
        run_cli("convert '" + (dir / f).string() + "' '" + (dir / "x.qdm").string() + "'");
    CHECK(c.exit_code == 2);
    CHECK(c.err.size() < 1000);
    CHECK(c.err.find("characters)") != std::string::npos);
  }
  fs::remove_all(dir);
}

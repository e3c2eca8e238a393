#pragma once
// Runs the built qdecomp CLI (QDECOMP_CLI_PATH) in a shell and captures exit code, stdout, stderr.
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace qdecomp::testing {

struct CliResult {
  int exit_code = -1;
  std::string out, err;
};

inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

/// Runs a whole shell command (in a subshell, so that its own redirections apply), stdin
/// /dev/null, capturing its stdout and stderr.
inline CliResult run_shell(const std::string& command) {
  namespace fs = std::filesystem;
  static int counter = 0;
  const fs::path dir =
      fs::temp_directory_path() / ("qdecomp_cli_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path out = dir / ("out" + std::to_string(counter) + ".txt");
  const fs::path err = dir / ("err" + std::to_string(counter++) + ".txt");
  const std::string cmd =
      "( " + command + " ) </dev/null >'" + out.string() + "' 2>'" + err.string() + "'";
  const int status = std::system(cmd.c_str());
  CliResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  fs::remove(out);
  fs::remove(err);
  return r;
}

/// `args` is appended to the CLI path verbatim (shell syntax); stdin is /dev/null.
inline CliResult run_cli(const std::string& args) {
  return run_shell(std::string("'") + QDECOMP_CLI_PATH + "' " + args);
}

inline std::string data_path(const std::string& rel) {
  return std::string(QDECOMP_TEST_DATA_DIR) + "/" + rel;
}

}  // namespace qdecomp::testing

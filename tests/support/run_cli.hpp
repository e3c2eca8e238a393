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

/// Seconds after which run_shell stops a command (SIGTERM, then SIGKILL 10 s later) and
/// reports exit code 124 (coreutils timeout): a case that should fail fast but runs on (e.g. a
/// refused model that is accepted and built) fails its test instead of hanging the suite. Far
/// above any case's run time: the whole of CI, sanitized build included, took 17 minutes.
inline constexpr int kCliTimeoutSeconds = 900;

/// Runs a whole shell command (in `sh -c`, so that its own redirections apply) under
/// kCliTimeoutSeconds, stdin /dev/null, capturing its stdout and stderr.
inline CliResult run_shell(const std::string& command) {
  namespace fs = std::filesystem;
  static int counter = 0;
  const fs::path dir =
      fs::temp_directory_path() / ("qdecomp_cli_test_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path out = dir / ("out" + std::to_string(counter) + ".txt");
  const fs::path err = dir / ("err" + std::to_string(counter++) + ".txt");
  std::string quoted;  // command as one single-quoted shell word
  for (char c : command) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  const std::string cmd = "timeout -k 10 " + std::to_string(kCliTimeoutSeconds) + " sh -c '" +
                          quoted + "' </dev/null >'" + out.string() + "' 2>'" + err.string() + "'";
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

// libFuzzer target for the command-line parser (docs/testing.md, "Fuzzing"; see README.md). The
// bytes are split at newlines into argv (at most 12 arguments) and parsed by the same CLI11
// application as `qdecomp` (every subcommand, option, validator and transform), without running the
// command. The only accepted failures are CLI11's parse errors and InputError; any other exception,
// crash or sanitizer report is a bug.
// (The decimal rule of integer options has its own catalogue cases: tests/data/hostile.)
#include <CLI/CLI.hpp>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/mdp/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 2048) return 0;
  std::vector<std::string> args{"qdecomp"};
  std::string cur;
  for (std::size_t i = 0; i < size; ++i) {
    const char c = static_cast<char>(data[i]);
    if (c == '\n') {
      args.push_back(cur);
      cur.clear();
      if (args.size() > 13) return 0;
    } else {
      cur += c;
    }
  }
  args.push_back(cur);
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  CLI::App app{"qdecomp (fuzz)"};
  app.require_subcommand(1);
  qdecomp::cli::Runner run;
  qdecomp::cli::install_option_names();
  qdecomp::cli::add_all_commands(app, run);
  try {
    app.parse(static_cast<int>(argv.size()), argv.data());
  } catch (const CLI::Error&) {
  } catch (const qdecomp::InputError&) {
  }
  return 0;
}

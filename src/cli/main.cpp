// qdecomp: exact references and learners for Q-decomposition (Russell & Zimdars 2003).
#include <CLI/CLI.hpp>

#include <filesystem>
#include <iostream>
#include <new>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/error.hpp"

int main(int argc, char** argv) {
  CLI::App app{
      "qdecomp: certified reference values for Q-decomposed MDPs (Russell & Zimdars, ICML 2003)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "qdecomp 0.1.0");
  qdecomp::cli::Runner run;
  qdecomp::cli::install_option_names();  // library messages name the CLI's flags
  qdecomp::cli::set_command_line(std::vector<std::string>(argv + 1, argv + argc));
  qdecomp::cli::add_all_commands(app, run);
  if (argc > 1 && argv[1][0] != '-') {
    bool known = false;
    std::string names;
    for (const auto* sub : app.get_subcommands([](const CLI::App*) { return true; })) {
      known = known || sub->get_name() == argv[1];
      names += (names.empty() ? "" : ", ") + sub->get_name();
    }
    if (!known) {
      std::cerr << "qdecomp: error: unknown command '" << argv[1] << "' (commands: " << names
                << ")\n";
      return 2;
    }
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    // the command that was being parsed, for a message that names what it takes
    const CLI::App* deepest = &app;
    std::string path = "qdecomp";
    for (;;) {
      const auto parsed = deepest->get_subcommands();
      if (parsed.empty()) break;
      deepest = parsed.front();
      path += " " + deepest->get_name();
    }
    const std::string what = e.what();
    if (what.find("A subcommand is required") != std::string::npos) {
      std::string names;
      for (const auto* sub : deepest->get_subcommands([](const CLI::App*) { return true; }))
        names += (names.empty() ? "" : ", ") + sub->get_name();
      std::cerr << "qdecomp: error: " << path << ": a subcommand is required (" << names
                << ") (run '" << path << " --help')\n";
      return 2;
    }
    std::cerr << "qdecomp: error: " << what << " (run '" << path << " --help')\n";
    return 2;
  }
  qdecomp::install_temporary_cleanup();
  try {
    const int code = run ? run() : 2;
    qdecomp::flush_stdout();  // a full or closed stdout is an error, never exit 0
    return code;
  } catch (const qdecomp::InputError& e) {
    std::cerr << "qdecomp: error: " << e.what() << "\n";
    return 2;
  } catch (const std::filesystem::filesystem_error& e) {
    // a path given by the user that the file system refuses: bad input, with the reason
    std::cerr << "qdecomp: error: " << e.what() << "\n";
    return 2;
  } catch (const qdecomp::OutputError& e) {
    std::cerr << "qdecomp: error: " << e.what() << "\n";
    return 3;
  } catch (const std::bad_alloc&) {
    std::cerr << "qdecomp: error: out of memory\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "qdecomp: internal error: " << e.what() << "\n";
    return 3;
  }
}

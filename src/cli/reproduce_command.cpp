// qdecomp reproduce: the README's main job (docs/report.md).
#include <chrono>
#include <iostream>
#include <memory>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/experiments/gnuplot.hpp"
#include "qdecomp/experiments/report.hpp"

namespace qdecomp::cli {

void add_reproduce_command(CLI::App& app, Runner& run) {
  auto o = std::make_shared<experiments::ReproduceOptions>();
  auto* cmd = app.add_subcommand(
      "reproduce",
      "Recompute the paper's results and write a report folder: report.md with the tables, "
      "figures, errata and claims, plus the CSV tables and figures (docs/report.md)");
  cmd->add_option("--output", o->output, "report directory (created; files replaced atomically)")
      ->capture_default_str();
  cmd->add_flag("--quick", o->quick, "smaller grids (finishes in about a second)");
  cmd->add_flag("--force", o->force,
                "recompute racetrack runs whose files were written with other settings or "
                "altered (otherwise refused)");
  cmd->add_option("--source-dir", o->source_dir,
                  "source tree with docs/errata.md and docs/claims.md (default: the tree this "
                  "binary was built from, if present)");
  add_reproduce_racetrack_command(cmd, run);
  add_reproduce_fishery_command(cmd, run);
  cmd->callback([&run, o, cmd] {
    // `reproduce racetrack` and `reproduce fishery` set run themselves
    if (cmd->got_subcommand("racetrack") || cmd->got_subcommand("fishery")) return;
    run = [o] {
      try {
        experiments::find_gnuplot();  // fail before writing anything if it is missing
        const auto start = std::chrono::steady_clock::now();
        const auto r = experiments::write_report(*o);
        const double secs =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        std::cout << "qdecomp reproduce: wrote " << r.files.size() << " files to " << o->output
                  << "/ in " << static_cast<int>(secs * 1000) << " ms; see " << o->output
                  << "/report.md\n";
        if (!r.internal_errors.empty()) {
          std::cerr << "qdecomp: internal error: the closed forms and the solvers disagree:\n";
          for (const auto& e : r.internal_errors) std::cerr << "  " << e << "\n";
          return 3;
        }
        return r.converged ? 0 : 1;
      } catch (const experiments::ToolError& e) {
        std::cerr << "qdecomp: error: " << e.what() << "\n";
        return 3;
      }
    };
  });
}

}  // namespace qdecomp::cli

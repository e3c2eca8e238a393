#include "qdecomp/experiments/report.hpp"

#include "qdecomp/experiments/fishery_experiment.hpp"
#include "qdecomp/experiments/racetrack_experiment.hpp"

#include <filesystem>
#include <fstream>
#include <sstream>

#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/error.hpp"

namespace qdecomp::experiments {

namespace fs = std::filesystem;

void ReportContext::write(const std::string& relative, const std::string& content) {
  const fs::path target = dir_ / relative;
  std::error_code ec;
  fs::create_directories(target.parent_path(), ec);
  if (ec)
    throw InputError(target.parent_path().string() + ": cannot create directory: " + ec.message());
  write_file_atomically(target.string(), content);
  files_.push_back(relative);
}

const std::vector<ReportPart>& report_parts() {
  static const std::vector<ReportPart> parts = {
      {"dollars-euros", dollars_euros_report_part},
      {"convergence", convergence_report_part},
      {"racetrack", racetrack_report_part},
      {"fishery", fishery_report_part},
      // later issues: fishery goes here, before the errata and claims
      {"errata", errata_report_part},
      {"claims", claims_report_part},
  };
  return parts;
}

std::optional<fs::path> default_source_dir() {
  // this file is <root>/src/experiments/report.cpp
  std::error_code ec;
  const fs::path root = fs::path(__FILE__).parent_path().parent_path().parent_path();
  if (root.is_absolute() && fs::exists(root / "docs" / "errata.md", ec)) return root;
  return std::nullopt;
}

ReportResult write_report(const ReproduceOptions& options) {
  if (options.output.empty()) throw InputError("--output: must not be empty");
  const fs::path dir(options.output);
  std::error_code ec;
  create_output_directory("--output", options.output);
  std::optional<fs::path> src;
  if (!options.source_dir.empty()) {
    src = fs::path(options.source_dir);
    if (!fs::exists(*src / "docs" / "errata.md", ec))
      throw InputError("--source-dir: " + options.source_dir + " has no docs/errata.md");
  } else {
    src = default_source_dir();
  }
  // While the report is written the folder is marked incomplete, and an earlier report.md is
  // removed first: an interrupted run leaves the marker and no report.md describing files of
  // another run beside this one's (a --quick report.md beside a full run's map.csv)
  const fs::path marker = dir / "INCOMPLETE";
  write_file_atomically(marker.string(),
                        "qdecomp reproduce is writing this folder (or was interrupted): its files "
                        "may mix this run's with an earlier one's until this file is gone; run "
                        "the command again to finish it\n");
  {
    const fs::path old = dir / "report.md";
    std::ifstream in(old, std::ios::binary);
    std::string first;
    if (in && std::getline(in, first) && first == "# qdecomp reproduction report") {
      in.close();
      fs::remove(old, ec);
    }
  }
  ReportContext ctx(dir, options.quick, src);
  ctx.force = options.force;
  ctx.output_arg = options.output;

  ReportResult result;
  std::vector<std::pair<std::string, ReportSection>> sections;
  for (const auto& part : report_parts()) {
    ReportSection s = part.run(ctx);
    result.converged = result.converged && s.converged;
    for (const auto& e : s.internal_errors) result.internal_errors.push_back(part.id + ": " + e);
    sections.emplace_back(part.id, std::move(s));
  }

  std::ostringstream md;
  md << "# qdecomp reproduction report\n\n"
     << "Russell & Zimdars (2003), *Q-Decomposition for Reinforcement Learning Agents*: the "
        "numbers of the paper recomputed exactly (rational arithmetic) and with certified "
        "double solvers, checked against closed forms, with the paper's printed formulas "
        "beside them.\n\n"
     << "## What was run\n\n"
     << "    build/qdecomp reproduce --output " << options.output
     << (options.quick ? " --quick" : "") << "\n\n"
     << "(`bash scripts/reproduce.sh` runs `build/qdecomp reproduce --output report`.) Mode: "
     << (options.quick ? "quick (small grids)" : "full") << ". Parts:";
  for (const auto& [id, s] : sections) md << " " << id;
  md << ". Every number below names the command that regenerates it. No timestamps are "
        "written, and wall-clock times go to `timings.txt` only: the same command writes the "
        "same files, that one excepted.\n\n"
     << "Source documents (docs/errata.md, docs/claims.md): "
     << (src ? "read from the source tree at run time"
             : "not available; summaries generated "
               "by the code are embedded instead")
     << ".\n\n"
     << "Overall: "
     << (result.internal_errors.empty() ? "no internal inconsistency" : "INTERNAL ERRORS") << "; "
     << (result.converged ? "every solver converged" : "SOME SOLVER DID NOT CONVERGE") << ".\n\n";
  md << "## Contents\n\n";
  for (const auto& [id, s] : sections) md << "- " << s.title << "\n";
  md << "\n";
  for (const auto& [id, s] : sections) {
    md << "## " << s.title << "\n\n" << s.markdown;
    if (!s.internal_errors.empty()) {
      md << "\n**INTERNAL ERRORS**\n\n";
      for (const auto& e : s.internal_errors) md << "- " << e << "\n";
    }
    md << "\n";
  }
  // wall-clock times apart (they vary from run to run; every other file is the same for the
  // same command)
  std::string timings;
  for (const auto& [id, s] : sections)
    for (const auto& t : s.timings) timings += id + ": " + t + "\n";
  ctx.write("timings.txt", timings);
  md << "## Files written\n\n";
  for (const auto& f : ctx.files()) md << "- `" << f << "`\n";
  md << "- `report.md` (this file, written last)\n";
  ctx.write("report.md", md.str());
  result.files = ctx.files();
  fs::remove(marker, ec);  // complete: every file is this run's
  return result;
}

}  // namespace qdecomp::experiments

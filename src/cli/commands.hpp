#pragma once
/// \file
/// The CLI's subcommands. Each `add_*` registers a subcommand on the app and sets `run` to the
/// function that executes it once parsing has succeeded. Exit codes (docs/cli.md):
///   0  every requested value was computed with its stated accuracy
///   1  computed, but some result is not converged / improper / too large (see its certificate)
///   2  bad input: arguments, model or policy file (one line on stderr naming file, line, field)
///   3  internal error (a bug: e.g. closed form != exact solver), or a missing tool (gnuplot)
#include <CLI/CLI.hpp>
#include "qdecomp/cli/options.hpp"

#include <filesystem>
#include <functional>
#include <string>
#include <utility>
#include <vector>

namespace qdecomp::experiments {
class ReportContext;
struct ReportSection;
}  // namespace qdecomp::experiments

namespace qdecomp::cli {

using Runner = std::function<int()>;

void add_validate_command(CLI::App& app, Runner& run);
void add_solve_command(CLI::App& app, Runner& run);
void add_generate_command(CLI::App& app, Runner& run);
void add_table_command(CLI::App& app, Runner& run);      // dollars_euros_command.cpp
void add_map_command(CLI::App& app, Runner& run);        // dollars_euros_command.cpp
void add_reproduce_command(CLI::App& app, Runner& run);  // reproduce_command.cpp
/// `reproduce racetrack` (racetrack_command.cpp), added by add_reproduce_command.
void add_reproduce_racetrack_command(CLI::App* reproduce, Runner& run);
void add_reproduce_fishery_command(CLI::App* reproduce, Runner& run);
void add_learn_command(CLI::App& app, Runner& run);         // learn_command.cpp
void add_trace_command(CLI::App& app, Runner& run);         // trace_command.cpp
void add_fishery_command(CLI::App& app, Runner& run);       // fishery_command.cpp
void add_check_command(CLI::App& app, Runner& run);         // check_command.cpp
void add_export_command(CLI::App& app, Runner& run);        // export_command.cpp
void add_check_finite_command(CLI::App& app, Runner& run);  // check_finite_command.cpp
void add_check_trace_command(CLI::App& app, Runner& run);   // check_trace_command.cpp
void add_diff_trace_command(CLI::App& app, Runner& run);    // check_trace_command.cpp
void add_convert_command(CLI::App& app, Runner& run);       // convert_command.cpp
void add_merge_command(CLI::App& app, Runner& run);         // merge_command.cpp
void add_td_command(CLI::App& app, Runner& run);            // td_command.cpp
/// The process's arguments after the program name (main sets them), for --shard manifests.
void set_command_line(std::vector<std::string> args);
/// "I/N" with 1 <= I <= N <= 10000, as (I - 1, N); InputError naming --shard otherwise.
std::pair<int, int> parse_shard(const std::string& text);
/// A CLI11 check of --shard's text by parse_shard (so that '--shard ""' is refused, not taken
/// as no shard).
CLI::Validator shard_spec();
/// `--runs-dir DIR`, `--shard I/N` and `--force` of learn, table dollars-euros and map
/// dollars-euros (docs/scaling.md, "Shards"): keep the finished runs in DIR/runs/, compute only
/// one shard of them, recompute files that cannot be resumed.
struct RunsDirArgs {
  std::string dir, shard;
  bool force = false;
  bool sharded() const { return !shard.empty(); }
  /// --shard as (I - 1, N), (0, 1) when not given; InputError if it is malformed or given
  /// without --runs-dir.
  std::pair<int, int> shard_of() const;
  /// DIR/runs after creating DIR (InputError naming --runs-dir if it cannot be); empty
  /// without --runs-dir.
  std::filesystem::path runs_folder() const;
};
/// Adds the three options. `prefix` starts each help text ("learned columns: " or ""), `unit`
/// names what is kept ("run", "grid row"), `files` its files, `rule` which shard a unit
/// belongs to, `finish` what the merge then makes.
void add_runs_dir_options(CLI::App* cmd, RunsDirArgs& a, const std::string& prefix,
                          const std::string& unit, const std::string& files,
                          const std::string& rule, const std::string& finish);
/// The end of a shard run (0-based `shard` of `shards`) that wrote `runs` runs to
/// output/runs/: exit 130 if interrupted, else the manifest and one line on stdout, exit 0.
int finish_shard(const std::string& command, const std::string& output, int shard, int shards,
                 std::size_t runs, int computed, int resumed, bool interrupted);
/// The end of `reproduce racetrack|fishery` (command "reproduce racetrack", page
/// "racetrack.md"): exit 130 if interrupted (the runs kept say how to resume); else
/// timings.txt and the section's page into the output folder, one line on stdout, and exit 3 if
/// the section found internal errors, 1 if a solve did not converge, 0 otherwise.
int finish_section(const std::string& command, const std::string& page,
                   experiments::ReportContext& ctx, const experiments::ReportSection& section,
                   bool interrupted);

/// The CLI's spellings of the options library messages advise (mdp/option_names.hpp):
/// "--exact", "--tolerance", "--threads", ... Called once by main before any command.
void install_option_names();

/// Every command above, in the order of `qdecomp --help` (main.cpp, tests/fuzz/fuzz_options.cpp).
inline void add_all_commands(CLI::App& app, Runner& run) {
  add_validate_command(app, run);
  add_solve_command(app, run);
  add_generate_command(app, run);
  add_table_command(app, run);
  add_map_command(app, run);
  add_reproduce_command(app, run);
  add_learn_command(app, run);
  add_trace_command(app, run);
  add_fishery_command(app, run);
  add_check_command(app, run);
  add_export_command(app, run);
  add_check_finite_command(app, run);
  add_check_trace_command(app, run);
  add_diff_trace_command(app, run);
  add_convert_command(app, run);
  add_merge_command(app, run);
  add_td_command(app, run);
  harden_real_options(app);
}

}  // namespace qdecomp::cli

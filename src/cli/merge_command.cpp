// qdecomp merge OUT DIR... (docs/cli.md, docs/scaling.md "Shards"): the shards of a
// `--shard I/N` run (reproduce racetrack|fishery, learn, table dollars-euros, map dollars-euros),
// gathered into OUT and finished by the same command, which resumes every run and writes the
// results: the same output as the command run on one machine (timings.txt apart).
#include <fmt/format.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <sstream>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/experiments/report.hpp"
#include "qdecomp/experiments/run_file.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/integer_text.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/mdp/rational.hpp"

namespace qdecomp::cli {
namespace {

std::vector<std::string> g_command_line;

/// The one input check (a FIFO, a device or a link to one is refused; run files and manifests
/// are at most kMaxRunFileBytes).
std::string slurp(const std::filesystem::path& p) {
  return read_regular_file(p.string(), experiments::kMaxRunFileBytes);
}

struct Manifest {
  int shard = 0, shards = 0;
  std::vector<std::string> args;
};

Manifest read_manifest(const std::filesystem::path& dir) {
  const auto path = dir / "shard.txt";
  if (!std::filesystem::exists(path))
    throw InputError(dir.string() + ": no shard.txt (not the output of a --shard run)");
  std::istringstream in(slurp(path));
  std::string line;
  int no = 0;
  Manifest m;
  auto fail = [&](const std::string& what) {
    throw InputError(path.string() + ":" + std::to_string(no) + ": " + what);
  };
  while (std::getline(in, line)) {
    ++no;
    if (!line.empty() && line.back() == '\r')
      fail("the line ends in a carriage return (CRLF line ends): shard.txt lines end in LF only");
    if (no == 1) {
      if (line != "qdecomp-shard 1") fail("first line must be 'qdecomp-shard 1'");
    } else if (line.rfind("shard ", 0) == 0) {
      try {
        const auto [i, n] = parse_shard(line.substr(6));  // the whole rest: '2/2garbage' fails
        m.shard = i + 1;
        m.shards = n;
      } catch (const InputError&) {
        fail("'" + abbreviated(line) + "' is not 'shard I/N'");
      }
    } else if (line.rfind("arg ", 0) == 0) {
      m.args.push_back(line.substr(4));
    } else {
      fail("unexpected line '" + line + "'");
    }
  }
  if (m.shards == 0) fail("no 'shard I/N' line");
  if (m.args.size() < 2) fail("no command");
  return m;
}

/// Copies every file of from/ into to/ (same names); a file already in to/ must be identical.
void copy_runs(const std::filesystem::path& from, const std::filesystem::path& to) {
  if (!std::filesystem::is_directory(from))
    throw InputError(from.string() +
                     ": missing (a shard keeps its runs there; was the folder moved or cleaned?)");
  std::filesystem::create_directories(to);
  for (const auto& f : std::filesystem::directory_iterator(from)) {
    if (f.is_directory()) continue;
    // every other entry is read through the one input check: a FIFO or a link to a device is
    // refused, not copied or read for ever
    const auto target = to / f.path().filename();
    const std::string content = slurp(f.path());
    if (std::filesystem::exists(target)) {
      if (slurp(target) != content)
        throw InputError(f.path().string() + ": differs from " + target.string() +
                         " (two shards wrote the same run differently)");
      continue;
    }
    write_file_atomically(target.string(), content);
  }
}

}  // namespace

void set_command_line(std::vector<std::string> args) {
  g_command_line = std::move(args);
}

/// "I/N" with 1 <= I <= N <= 10000, as (I - 1, N); I and N in the one decimal-integer grammar
/// (digits only: '+1/3', ' 1/3', '1/+3' and '' are refused).
std::pair<int, int> parse_shard(const std::string& text) {
  const auto slash = text.find('/');
  long long i = 0, n = 0;
  const auto digits = [](const std::string& t) {
    return !t.empty() &&
           std::all_of(t.begin(), t.end(), [](char c) { return c >= '0' && c <= '9'; });
  };
  if (slash != std::string::npos && digits(text.substr(0, slash)) &&
      digits(text.substr(slash + 1))) {
    try {
      i = static_cast<long long>(parse_decimal_integer("--shard", text.substr(0, slash), 0, 10000));
      n = static_cast<long long>(
          parse_decimal_integer("--shard", text.substr(slash + 1), 0, 10000));
    } catch (const InputError&) {
      n = 0;
    }
  }
  if (n < 1 || n > 10000 || i < 1 || i > n)
    throw InputError("--shard: '" + abbreviated(text) + "' is not I/N with 1 <= I <= N <= 10000");
  return {static_cast<int>(i - 1), static_cast<int>(n)};
}

CLI::Validator shard_spec() {
  return CLI::Validator(
      [](std::string& text) {
        try {
          (void)parse_shard(text);
          return std::string();
        } catch (const InputError& e) {
          return std::string(e.what()).substr(std::string("--shard: ").size());
        }
      },
      "I/N", "shard");
}

std::pair<int, int> RunsDirArgs::shard_of() const {
  if (shard.empty()) return {0, 1};
  const auto parsed = parse_shard(shard);
  if (dir.empty())
    throw InputError("--shard: needs --runs-dir DIR (the shard's runs are kept there)");
  return parsed;
}

std::filesystem::path RunsDirArgs::runs_folder() const {
  if (dir.empty()) return {};
  create_output_directory("--runs-dir", dir);
  return std::filesystem::path(dir) / "runs";
}

void add_runs_dir_options(CLI::App* cmd, RunsDirArgs& a, const std::string& prefix,
                          const std::string& unit, const std::string& files,
                          const std::string& rule, const std::string& finish) {
  cmd->add_option("--runs-dir", a.dir,
                  prefix + "keep every finished " + unit + " in DIR/runs/ (" + files +
                      " with a fingerprint and a checksum); a rerun resumes them");
  cmd->add_option("--shard", a.shard,
                  prefix + "I/N: compute only shard I of N of the " + unit + "s (" + rule +
                      ") into --runs-dir, with a shard.txt; then 'qdecomp merge OUT DIR...' " +
                      finish)
      ->check(shard_spec());
  cmd->add_flag("--force", a.force,
                prefix + "recompute " + files + " written with other settings or altered");
}

namespace {

/// The option that names a sharded command's folder of runs: `reproduce`'s --output, and
/// --runs-dir for `learn`, `table dollars-euros` and `map dollars-euros` (whose --output and
/// --output-dir name their results, kept as given).
std::string folder_option(const std::vector<std::string>& args) {
  return !args.empty() && args[0] == "reproduce" ? "--output" : "--runs-dir";
}
/// Whether the command has --threads (the merge's finishing command is given the merge's).
bool has_threads(const std::vector<std::string>& args) {
  return args.empty() || args[0] != "map";
}

std::vector<std::string> command_line_for_merge() {
  // the arguments without those that may differ between the shards and the merge
  std::vector<std::string> out;
  const auto& a = g_command_line;
  const std::string folder = folder_option(a);
  for (std::size_t i = 0; i < a.size(); ++i) {
    bool dropped = false;
    for (const std::string& opt : {std::string("--shard"), folder, std::string("--threads")}) {
      const std::string o = opt;
      if (a[i] == o) {
        ++i;  // and its value
        dropped = true;
        break;
      }
      if (a[i].rfind(o + "=", 0) == 0) {
        dropped = true;
        break;
      }
    }
    if (!dropped) out.push_back(a[i]);
  }
  return out;
}

/// A shard's manifest (DIR/shard.txt): its index, the count, and the command's arguments
/// without --shard, its folder option and --threads.
void write_shard_manifest(const std::string& dir, int shard, int shards) {
  std::string text =
      "qdecomp-shard 1\nshard " + std::to_string(shard) + "/" + std::to_string(shards) + "\n";
  for (const auto& a : command_line_for_merge()) {
    if (a.find('\n') != std::string::npos)
      throw InputError("--shard: an argument holds a line break");
    text += "arg " + a + "\n";
  }
  write_file_atomically(dir + "/shard.txt", text);
}

}  // namespace

int finish_shard(const std::string& command, const std::string& output, int shard, int shards,
                 std::size_t runs, int computed, int resumed, bool interrupted) {
  if (interrupted) {
    std::cerr << "qdecomp: interrupted; finished runs are kept in " << output
              << "/runs/: rerun the same command to resume\n";
    return 130;
  }
  write_shard_manifest(output, shard + 1, shards);
  std::cout << "qdecomp " << command << ": shard " << shard + 1 << "/" << shards << ": " << runs
            << " runs (" << computed << " computed, " << resumed << " kept) in " << output
            << "/runs/; finish with 'qdecomp merge OUT DIR...' over every shard's folder\n";
  return 0;
}

int finish_section(const std::string& command, const std::string& page,
                   experiments::ReportContext& ctx, const experiments::ReportSection& section,
                   bool interrupted) {
  const std::string& output = ctx.output_arg;
  if (interrupted) {
    std::cerr << "qdecomp: interrupted; finished runs are kept in " << output
              << "/runs/: rerun the same command to resume\n";
    return 130;
  }
  std::string timings;
  for (const auto& t : section.timings) timings += t + "\n";
  ctx.write("timings.txt", timings);
  ctx.write(page, "# " + section.title + "\n\n" + section.markdown);
  std::cout << "qdecomp " << command << ": wrote " << ctx.files().size() << " files to " << output
            << "/; see " << output << "/" << page << "\n";
  if (!section.internal_errors.empty()) {
    for (const auto& e : section.internal_errors)
      std::cerr << "qdecomp: internal error: " << e << "\n";
    return 3;
  }
  return section.converged ? 0 : 1;
}

void add_merge_command(CLI::App& app, Runner& run) {
  struct Args {
    std::string output;
    std::vector<std::string> dirs;
    int threads = 2;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "merge",
      "Gather the shards of a '--shard I/N' run of reproduce racetrack|fishery, learn, table "
      "dollars-euros or map dollars-euros (each shard's folder) into OUT and finish it: the same "
      "output as the command run on one machine");
  cmd->add_option("OUT", a->output, "output folder of the merged run")->required();
  cmd->add_option("DIRS", a->dirs, "the shards' output folders, every shard once")->required();
  cmd->add_option("--threads", a->threads, "threads of the finishing command")
      ->capture_default_str();
  cmd->callback([&run, a] {
    run = [a] {
      std::vector<Manifest> ms;
      for (const auto& d : a->dirs) ms.push_back(read_manifest(d));
      std::set<int> seen;
      for (std::size_t k = 0; k < ms.size(); ++k) {
        if (ms[k].shards != ms[0].shards || ms[k].args != ms[0].args)
          throw InputError(a->dirs[k] + "/shard.txt: another command or shard count than " +
                           a->dirs[0] + "/shard.txt");
        if (!seen.insert(ms[k].shard).second)
          throw InputError(a->dirs[k] + ": shard " + std::to_string(ms[k].shard) + " given twice");
      }
      for (int i = 1; i <= ms[0].shards; ++i)
        if (!seen.count(i))
          throw InputError("shard " + std::to_string(i) + "/" + std::to_string(ms[0].shards) +
                           " is missing");
      const std::vector<std::string>& args = ms[0].args;
      const bool known = (args.size() >= 2 && args[0] == "reproduce" &&
                          (args[1] == "racetrack" || args[1] == "fishery")) ||
                         (!args.empty() && args[0] == "learn") ||
                         (args.size() >= 2 && (args[0] == "table" || args[0] == "map") &&
                          args[1] == "dollars-euros");
      if (!known)
        throw InputError(a->dirs[0] +
                         "/shard.txt: merge finishes 'reproduce racetrack', 'reproduce fishery', "
                         "'learn', 'table dollars-euros' and 'map dollars-euros'");
      create_output_directory("OUT", a->output);
      for (const auto& d : a->dirs)
        copy_runs(std::filesystem::path(d) / "runs", std::filesystem::path(a->output) / "runs");
      // the same command, on OUT: it resumes every run and writes the rest
      std::vector<std::string> argv = args;
      argv.insert(argv.end(), {folder_option(args), a->output});
      if (has_threads(args)) argv.insert(argv.end(), {"--threads", std::to_string(a->threads)});
      std::cerr << "qdecomp merge: " << ms.size() << " shards into " << a->output
                << "; finishing with: qdecomp";
      for (const auto& x : argv) std::cerr << " " << x;
      std::cerr << "\n";
      CLI::App inner{"qdecomp"};
      inner.require_subcommand(1);
      Runner finish;
      add_all_commands(inner, finish);
      std::vector<std::string> reversed(argv.rbegin(), argv.rend());
      try {
        inner.parse(reversed);
      } catch (const CLI::ParseError& e) {
        throw InputError(std::string("the shards' command does not parse: ") + e.what());
      }
      return finish ? finish() : 2;
    };
  });
}

}  // namespace qdecomp::cli

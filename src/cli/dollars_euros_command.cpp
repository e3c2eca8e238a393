// qdecomp table dollars-euros / qdecomp map dollars-euros (docs/cli.md).
#include <fmt/format.h>
#include <chrono>

#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <tuple>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/cli/options.hpp"
#include "qdecomp/cli/output.hpp"
#include "qdecomp/experiments/dollars_euros_map.hpp"
#include "qdecomp/experiments/dollars_euros_table.hpp"
#include "qdecomp/experiments/gnuplot.hpp"
#include "qdecomp/learn/learner_spec.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"

namespace qdecomp::cli {

using learn::kMaxSeeds;
using learn::kMaxSteps;
using learn::kMaxThreads;
using learn::parse_exact_number;

namespace {

namespace ex = qdecomp::experiments;

/// The world's parameters as typed on the command line (parsed exactly later).
struct WorldArgs {
  std::string epsilon = format_rational(DollarsEurosOptions{}.epsilon);
  std::string gamma = format_rational(DollarsEurosOptions{}.gamma);
  std::string left_dollars = format_rational(DollarsEurosOptions{}.left_dollars);
  std::string up_dollars = format_rational(DollarsEurosOptions{}.up_dollars);
  std::string up_euros = format_rational(DollarsEurosOptions{}.up_euros);
  std::string right_euros = format_rational(DollarsEurosOptions{}.right_euros);
};

std::string shown(const std::string& text, const Rational& q) {
  const std::string f = format_rational(q);
  return f == text ? f : "'" + text + "' = " + f;
}

void add_reward_options(CLI::App* cmd, WorldArgs& w) {
  cmd->add_option("--left-dollars", w.left_dollars, "dollars paid by Left (paper: 1), >= 0")
      ->capture_default_str();
  cmd->add_option("--up-dollars", w.up_dollars, "dollars paid by Up (paper: 0.6 = 3/5), >= 0")
      ->capture_default_str();
  cmd->add_option("--up-euros", w.up_euros, "euros paid by Up (paper: 0.6 = 3/5), >= 0")
      ->capture_default_str();
  cmd->add_option("--right-euros", w.right_euros, "euros paid by Right (paper: 1), >= 0")
      ->capture_default_str();
}

/// Parses and validates, naming the option: epsilon in [0, 1], gamma in (0, 1), rewards >= 0.
DollarsEurosOptions world_options(const WorldArgs& w, bool with_point) {
  DollarsEurosOptions o;
  if (with_point) {
    o.epsilon = parse_exact_number("--epsilon", w.epsilon);
    if (!(o.epsilon >= 0 && o.epsilon <= 1))
      throw InputError("--epsilon: must be in [0, 1], got " + shown(w.epsilon, o.epsilon));
    o.gamma = parse_exact_number("--gamma", w.gamma);
    if (!(o.gamma > 0 && o.gamma < 1))
      throw InputError("--gamma: must be in (0, 1) (0 and 1 excluded), got " +
                       shown(w.gamma, o.gamma));
  }
  const std::pair<const char*, std::pair<const std::string*, Rational*>> rewards[] = {
      {"--left-dollars", {&w.left_dollars, &o.left_dollars}},
      {"--up-dollars", {&w.up_dollars, &o.up_dollars}},
      {"--up-euros", {&w.up_euros, &o.up_euros}},
      {"--right-euros", {&w.right_euros, &o.right_euros}}};
  for (const auto& [name, ref] : rewards) {
    *ref.second = parse_exact_number(name, *ref.first);
    if (!(*ref.second >= 0))
      throw InputError(std::string(name) + ": must be >= 0, got " + shown(*ref.first, *ref.second));
  }
  o.validate();
  return o;
}

/// A missing or failing external tool (gnuplot) is reported as such, exit code 3.
int run_guarded_tool(const std::function<int()>& f) {
  try {
    return f();
  } catch (const experiments::ToolError& e) {
    std::cerr << "qdecomp: error: " << e.what() << "\n";
    return 3;
  }
}

int report_internal(const std::vector<std::string>& errors) {
  std::cerr << "qdecomp: internal error: the closed forms and the solvers disagree ("
            << errors.size() << " problems); this is a bug, please report it:\n";
  for (const auto& e : errors) std::cerr << "  " << e << "\n";
  return 3;
}

}  // namespace

void add_table_command(CLI::App& app, Runner& run) {
  auto* table = app.add_subcommand("table", "Tables of the paper's worlds: printed vs exact");
  table->require_subcommand(1);
  auto w = std::make_shared<WorldArgs>();
  auto format = std::make_shared<std::string>("md");
  auto output = std::make_shared<std::string>();
  auto* cmd = table->add_subcommand(
      "dollars-euros",
      "Q~_j, Q~, Q*_j, Q*, V*, pi*, pi~, V^pi~ and the loss at one (epsilon, gamma): the paper's "
      "printed formula, the closed form, the exact rational solver and the certified double "
      "solver, with a discrepancy flag");
  cmd->add_option("--epsilon", w->epsilon, "failure probability in [0, 1], exact (1/10 or 0.1)")
      ->capture_default_str();
  cmd->add_option("--gamma", w->gamma, "discount in (0, 1), exact (9/10 or 0.9)")
      ->capture_default_str();
  add_reward_options(cmd, *w);
  cmd->add_option("--format", *format, "md (Markdown) | csv | json")
      ->check(CLI::IsMember({"md", "csv", "json"}))
      ->capture_default_str();
  cmd->add_option("-o,--output", *output, "write to this file (atomically) instead of stdout");
  auto learn = std::make_shared<ex::DeLearnOptions>();
  cmd->add_option("--learn-steps", learn->steps,
                  "learned columns: steps per run of local Q and local Sarsa (0 = off)")
      ->transform(decimal_integer(0, kMaxSteps))
      ->capture_default_str();
  cmd->add_option("--learn-seeds", learn->seeds, "learned columns: runs per learner (>= 2)")
      ->transform(decimal_integer(1, kMaxSeeds))
      ->capture_default_str();
  cmd->add_option("--learn-seed", learn->root_seed, "learned columns: root seed")
      ->transform(decimal_integer_of<std::uint64_t>())
      ->capture_default_str();
  cmd->add_option("--threads", learn->threads, "learned columns: threads (output independent)")
      ->transform(decimal_integer(1, kMaxThreads))
      ->capture_default_str();
  auto runs = std::make_shared<RunsDirArgs>();
  add_runs_dir_options(cmd, *runs, "learned columns: ", "run", "run files of both learners",
                       "run k of each learner belongs to shard k mod N + 1", "makes the table");
  cmd->callback([&run, w, format, output, learn, runs] {
    run = [w, format, output, learn, runs] {
      const DollarsEurosOptions o = world_options(*w, true);
      std::tie(learn->shard, learn->shards) = runs->shard_of();
      learn->runs_dir = runs->dir;
      learn->force = runs->force;
      if (runs->sharded()) {
        if (!learn->enabled()) throw InputError("--shard: needs --learn-steps (the runs to split)");
        learn->validate();
        const ex::DeLearnRuns done = ex::de_learned_runs(o, *learn);
        return finish_shard("table dollars-euros", learn->runs_dir, learn->shard, learn->shards,
                            static_cast<std::size_t>(done.computed + done.resumed), done.computed,
                            done.resumed, false);
      }
      learn->validate();
      ex::DeTable t = ex::dollars_euros_table(o);
      ex::add_learned_columns(t, *learn);
      if (learn->enabled() && !learn->runs_dir.empty())
        std::cerr << "qdecomp table dollars-euros: " << 2 * learn->seeds
                  << " runs: " << t.learn_computed << " computed, " << t.learn_resumed
                  << " kept in " << learn->runs_dir << "/runs/\n";
      std::string text;
      if (*format == "csv")
        text = ex::render_csv(t);
      else if (*format == "json")
        text = ex::render_json(t);
      else
        text = ex::render_markdown(t);
      emit(*output, text);
      if (!t.internal_errors.empty()) return report_internal(t.internal_errors);
      return t.all_converged ? 0 : 1;
    };
  });
}

void add_map_command(CLI::App& app, Runner& run) {
  auto* map = app.add_subcommand("map", "Maps over a parameter plane");
  map->require_subcommand(1);
  auto w = std::make_shared<WorldArgs>();
  auto mo = std::make_shared<ex::DeMapOptions>();
  auto dir = std::make_shared<std::string>(".");
  auto no_figure = std::make_shared<bool>(false);
  auto* cmd = map->add_subcommand(
      "dollars-euros",
      "pi~(s0) (NoOp / Up / Left-Right tie / other) on an N x N exact grid of (epsilon, gamma), "
      "with the paper's boundary gamma = 0.5 and the exact one; writes map.csv, map.png, "
      "map.svg");
  cmd->add_option("--resolution", mo->resolution,
                  "N: grid epsilon = i/(N-1), i = 0..N-1, gamma = k/(N+1), k = 1..N")
      ->transform(decimal_integer_of<int>())
      ->capture_default_str();
  cmd->add_option("--output-dir", *dir, "directory for map.csv, map.png, map.svg (created)")
      ->capture_default_str();
  cmd->add_flag("--no-figure", *no_figure, "write map.csv only (no gnuplot needed)");
  auto runs = std::make_shared<RunsDirArgs>();
  add_runs_dir_options(cmd, *runs, "", "grid row", "row files",
                       "row k, gamma = k/(N+1), belongs to shard (k-1) mod N + 1", "makes the map");
  add_reward_options(cmd, *w);
  cmd->callback([&run, w, mo, dir, no_figure, runs] {
    run = [w, mo, dir, no_figure, runs] {
      return run_guarded_tool([&] {
        mo->world = world_options(*w, false);
        mo->validate();
        if (mo->resolution > 101) {
          // a large map is announced: its time from one timed row (of N), before the work
          const auto start = std::chrono::steady_clock::now();
          (void)ex::dollars_euros_map_row(*mo, 1);
          const double row =
              std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
          const double total = row * mo->resolution;
          if (total > 600)
            std::cerr << fmt::format(
                "note: map dollars-euros: about {:.3g} hours ({} rows of {} cells, one row "
                "measured: {:.3g} s); --runs-dir keeps finished rows, --shard splits them\n",
                total / 3600, mo->resolution, mo->resolution, row);
        }
        ex::MapRunFiles files;
        std::tie(files.shard, files.shards) = runs->shard_of();
        files.force = runs->force;
        if (!runs->sharded() && !*no_figure)
          ex::find_gnuplot();  // fail before computing if gnuplot is missing
        files.dir = runs->runs_folder();
        int computed = 0, resumed = 0;
        std::optional<ex::DeMap> kept;
        if (runs->sharded()) {
          ex::dollars_euros_map_kept(*mo, files, &computed, &resumed);
          return finish_shard("map dollars-euros", runs->dir, files.shard, files.shards,
                              static_cast<std::size_t>(computed + resumed), computed, resumed,
                              false);
        }
        if (!files.dir.empty()) {
          kept = ex::dollars_euros_map_kept(*mo, files, &computed, &resumed);
          std::cerr << "qdecomp map dollars-euros: " << mo->resolution << " rows: " << computed
                    << " computed, " << resumed << " kept in " << files.dir.string() << "/\n";
        }
        const ex::DeMap m = kept ? std::move(*kept) : ex::dollars_euros_map(*mo);
        namespace fs = std::filesystem;
        std::error_code ec;
        fs::create_directories(*dir, ec);
        if (ec) throw InputError("--output-dir: cannot create " + *dir + ": " + ec.message());
        const fs::path d(*dir);
        write_file_atomically((d / "map.csv").string(), ex::map_csv(m));
        std::cout << fmt::format(
            "map {}x{}: NoOp {}, Up {}, Left-Right tie {}, other {}; {} points re-solved with "
            "the exact solver; paper's gamma > 0.5 wrong at {} points\n",
            mo->resolution, mo->resolution, m.counts[0], m.counts[1], m.counts[2], m.counts[3],
            m.solver_checked, m.paper_wrong);
        std::cout << "wrote " << (d / "map.csv").string() << "\n";
        if (!m.internal_errors.empty()) return report_internal(m.internal_errors);
        if (!*no_figure) {
          const ex::MapFigure fig = ex::plot_map(m);
          write_file_atomically((d / "map.png").string(), fig.png);
          write_file_atomically((d / "map.svg").string(), fig.svg);
          std::cout << "wrote " << (d / "map.png").string() << ", " << (d / "map.svg").string()
                    << "\n";
        }
        return 0;
      });
    };
  });
}

}  // namespace qdecomp::cli

// qdecomp check-finite (docs/cli.md, docs/oracle.md): a decomposed learner judged after N
// steps, before its limit, by comparing the user's runs' tables with qdecomp's own learner
// under the same settings (src/oracle/compare.hpp). Exit 0 every tested entry passes, 1 some
// entry fails, 2 bad input.
#include <fmt/format.h>

#include <atomic>

#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/cli/learn_common.hpp"
#include "qdecomp/cli/options.hpp"
#include "qdecomp/cli/output.hpp"
#include "qdecomp/experiments/learned_columns.hpp"
#include "qdecomp/oracle/check.hpp"
#include "qdecomp/oracle/compare.hpp"

namespace qdecomp::cli {

using learn::describe_options;
using learn::is_local;
using learn::kMaxSeeds;
using learn::kMaxSteps;
using learn::kMaxThreads;
using learn::learner_options;
using learn::LearnerOptions;
using learn::method_name;
using learn::parse_seed;
using learn::set_start_states;
using learn::Simulator;

namespace {

struct CheckFiniteArgs {
  LearnArgs common;
  std::string tables, visits, format = "table", output, seed = "1";
  std::int64_t seeds = 30;
  int threads = 1, show = 10;
  double alpha = 1e-3, min_visits = 1;
  bool partial = false;
};

int run_check_finite(const CheckFiniteArgs& args) {
  refuse_overlapping_files(
      {{"MODEL", args.common.model}, {"--tables", args.tables}, {"--visits", args.visits}},
      {{"-o", args.output}});
  if (args.format != "table" && args.format != "json")
    throw InputError("--format: unknown format '" + args.format + "' (table or json)");
  if (!(args.common.steps >= 1))
    throw InputError("--steps: the steps of your runs must be given (>= 1)");
  LearnerOptions<double> lo = learner_options<double>(args.common);
  oracle::CompareOptions co;
  co.alpha = args.alpha;
  co.min_visits = args.min_visits;
  co.partial = args.partial;
  co.validate();
  const std::uint64_t root = parse_seed(args.seed);
  std::string label;
  const auto exact = load_learn_model(args.common, &label);
  const auto mdp = exact.convert<double>();
  set_start_states(lo, args.common, mdp);
  Simulator<double> sim(mdp);
  lo.validate(sim);
  check_memory("check-finite",
               estimate_learn(exact, is_local(lo.method) ? mdp.num_components() : 1, args.seeds),
               args.common.memory_limit_gib);
  note_learning_time("check-finite", sim, lo, args.common.steps, args.seeds, args.threads);
  oracle::LearnedTables theirs = oracle::read_tables_file(args.tables, args.visits, mdp);
  // qdecomp's runs with the same settings
  const oracle::LearnedTables ours = oracle::own_runs(sim, lo, root, static_cast<int>(args.seeds),
                                                      args.common.steps, args.threads);
  const auto res = oracle::compare_tables(mdp, theirs, ours, co);
  const bool global = !is_local(lo.method);
  const auto component = [&](int j) {
    return global ? std::string("total") : mdp.component_names()[j];
  };
  auto name = [&](const oracle::CompareEntry& e) {
    return fmt::format("({}, {}, {})", component(e.component), mdp.state_label(e.state),
                       mdp.action_label(e.action));
  };
  std::vector<const oracle::CompareEntry*> worst;
  for (const auto& e : res.entries)
    if (e.tested) worst.push_back(&e);
  std::stable_sort(worst.begin(), worst.end(),
                   [](const auto* x, const auto* y) { return x->p_value < y->p_value; });
  if (worst.size() > static_cast<std::size_t>(args.show)) worst.resize(args.show);
  const std::string verdict = oracle::to_string(res.verdict(), res.untested, res.partial);
  const std::string unjudged =
      oracle::unjudged_line(res.passed, res.failed, res.untested, res.partial,
                            "untested: fewer than 2 usable values on a side");
  std::string text;
  if (args.format == "table") {
    std::ostringstream os;
    if (!unjudged.empty()) os << unjudged << "\n";
    os << fmt::format(
        "check-finite {} on {}: {} of your runs against {} runs of qdecomp's {} (root seed {}), "
        "{} steps each; schedules: {}\n",
        args.tables, label, theirs.runs, ours.runs, method_name(lo.method), root, args.common.steps,
        describe_options(lo));
    os << res.statement << "\n";
    os << fmt::format(
        "entries: {} pass, {} fail, {} untested (fewer than 2 usable values on a side)\n",
        res.passed, res.failed, res.untested);
    if (!worst.empty()) {
      Table t;
      t.header = {"entry (j, s, a)", "yours: n", "mean", "sd", "qdecomp: n", "mean", "sd", "p"};
      for (const auto* e : worst)
        t.rows.push_back({name(*e), std::to_string(e->n_theirs), show(e->mean_theirs),
                          show(e->sd_theirs), std::to_string(e->n_ours), show(e->mean_ours),
                          show(e->sd_ours), fmt::format("{:.3g}", e->p_value)});
      os << "\nsmallest p-values:\n" << t.render();
    }
    os << "\nverdict: " << verdict << "\n";
    text = os.str();
  } else {
    using nlohmann::json;
    json j;
    j["schema"] = "qdecomp-check-finite 1";
    j["not_judged"] = unjudged.empty() ? json(nullptr) : json(unjudged);
    j["partial"] = res.partial;
    j["tables"] = args.tables;
    j["method"] = method_name(lo.method);
    j["steps"] = args.common.steps;
    j["your_runs"] = theirs.runs;
    j["qdecomp_runs"] = ours.runs;
    j["root_seed"] = std::to_string(root);
    j["statement"] = res.statement;
    j["threshold"] = res.threshold;
    j["counts"] = {{"pass", res.passed}, {"fail", res.failed}, {"untested", res.untested}};
    json entries = json::array();
    for (const auto& e : res.entries)
      entries.push_back({{"component", component(e.component)},
                         {"state", mdp.state_label(e.state)},
                         {"action", mdp.action_label(e.action)},
                         {"n_yours", e.n_theirs},
                         {"n_qdecomp", e.n_ours},
                         {"mean_yours", e.mean_theirs},
                         {"mean_qdecomp", e.mean_ours},
                         {"p", e.tested ? json(e.p_value) : json(nullptr)},
                         {"status", !e.tested ? "untested"
                                    : e.pass  ? "pass"
                                              : "fail"}});
    j["entries"] = entries;
    j["verdict"] = verdict;
    text = j.dump(2) + "\n";
  }
  emit(args.output, text);
  return res.pass() ? 0 : 1;
}

}  // namespace

void add_check_finite_command(CLI::App& app, Runner& run) {
  auto a = std::make_shared<CheckFiniteArgs>();
  auto* cmd = app.add_subcommand(
      "check-finite",
      "Judge a decomposed learner after N steps: your runs' tables against qdecomp's own runs of "
      "the same learner and settings, entry by entry (Welch, Bonferroni; docs/oracle.md)");
  add_learn_args(cmd, a->common, "visit-count:1:0.7", "glie:100");
  cmd->add_option("--steps", a->common.steps, "the steps of each of your runs (>= 1)")
      ->transform(decimal_integer(1, kMaxSteps))
      ->required();
  cmd->add_option("--tables", a->tables,
                  "your runs' tables: CSV (run,component,state,action,value[,visits]) or .npy")
      ->required();
  cmd->add_option("--visits", a->visits, "with --tables FILE.npy: visit counts of the same shape");
  cmd->add_option("--seeds", a->seeds, "qdecomp's runs (>= 2): runs 0..R-1 of the root seed")
      ->transform(decimal_integer(2, kMaxSeeds))
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "root seed of qdecomp's runs, 0 .. 2^64-1")
      ->capture_default_str();
  cmd->add_option("--threads", a->threads, "worker threads; the output does not depend on it")
      ->transform(decimal_integer(1, kMaxThreads))
      ->capture_default_str();
  cmd->add_option("--alpha", a->alpha, "family-wise false-failure probability, in (0, 1)")
      ->capture_default_str();
  cmd->add_option("--min-visits", a->min_visits,
                  "values of (s, a) visited fewer times are not used (where visits are known)")
      ->capture_default_str();
  cmd->add_flag("--partial", a->partial,
                "a partial check: untested entries do not stop a pass (the verdict says so; zero "
                "tested entries are never a pass)");
  cmd->add_option("--show", a->show, "table: how many of the smallest p-values to list")
      ->transform(decimal_integer(0, 1000000))
      ->capture_default_str();
  cmd->add_option("--format", a->format, "table | json")->capture_default_str();
  cmd->add_option("-o,--output", a->output, "write to FILE (atomically) instead of stdout");
  cmd->callback([&run, a] { run = [a] { return run_check_finite(*a); }; });
}

}  // namespace qdecomp::cli

// qdecomp check (docs/cli.md, docs/oracle.md): verdicts on someone else's learned Q-tables
// against the exact references of a model (src/oracle/check.hpp). Exit 0 every entry judged and
// passing (with --partial: every judged entry, at least one), 1 some entry fails or was not
// judged, 2 bad input.
#include <fmt/format.h>

#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/cli/output.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/oracle/check.hpp"

namespace qdecomp::cli {
namespace {

struct CheckArgs {
  std::string model, tables, visits, against = "selfish", format = "table", output, method = "pi";
  double solver_tolerance = 1e-9;
  double alpha = 1e-3, allowance = 0, tolerance = -1, min_visits = 1;
  int min_runs = 2;
  int show = 10;
  bool partial = false;
};

/// `check`'s report as aligned text (format table).
std::string check_table_text(const CheckArgs& args, const DecomposedMdp<double>& mdp,
                             const oracle::CheckOptions&, const oracle::CheckResult& r) {
  const auto component = [&](int j) {
    return r.global ? std::string("total") : mdp.component_names()[j];
  };
  auto name = [&](const oracle::CheckEntry& e) {
    return fmt::format("({}, {}, {})", component(e.component), mdp.state_label(e.state),
                       mdp.action_label(e.action));
  };
  // the worst entries: failures first, by deviation beyond the allowed width
  std::vector<const oracle::CheckEntry*> worst;
  for (const auto& e : r.entries)
    if (e.status != oracle::EntryStatus::unvisited) worst.push_back(&e);
  std::stable_sort(worst.begin(), worst.end(), [](const auto* x, const auto* y) {
    return std::abs(x->mean - x->reference) - x->half_width >
           std::abs(y->mean - y->reference) - y->half_width;
  });
  if (worst.size() > static_cast<std::size_t>(args.show)) worst.resize(args.show);
  const std::string verdict = oracle::to_string(r.verdict(), r.unvisited, r.partial);
  const std::string unjudged = oracle::unjudged_line(r.passed, r.failed, r.unvisited, r.partial,
                                                     "unvisited: too few usable runs or visits");
  std::ostringstream os;
  if (!unjudged.empty()) os << unjudged << "\n";
  os << fmt::format("check {} against {} ({}): {} run{}, {} entries\n", args.tables,
                    r.reference_name, oracle::to_string(r.against), r.runs, r.runs == 1 ? "" : "s",
                    r.entries.size());
  os << r.statement << "\n";
  os << fmt::format("entries: {} pass, {} fail, {} unvisited (too few usable runs: not judged)\n",
                    r.passed, r.failed, r.unvisited);
  os << fmt::format(
      "closer to: {} (root-mean-square distance of the means over the {} entries where the "
      "limits differ: {} to {}, {} to {}); the same test against {} passes at {} of {} "
      "judged entries\n",
      r.closer_to, r.distinguishing, show(r.rms_reference), r.reference_name, show(r.rms_other),
      r.other_name, r.other_name, r.inside_other, r.passed + r.failed);
  if (r.against == oracle::CheckTarget::selfish && r.closer_to == r.other_name)
    os << "note: these tables look like Q*_j, not Q~_j: a local Q-learner whose target is the "
          "next action's value (Sarsa's) instead of max_a' Q_j(s', a') learns Q*_j\n";
  if (r.against == oracle::CheckTarget::optimal && !r.global && r.closer_to == r.other_name)
    os << "note: these tables look like Q~_j, not Q*_j: a local Sarsa learner whose target is "
          "max_a' Q_j(s', a') (Q-learning's) learns the selfish Q~_j\n";
  if (r.global && r.closer_to == r.other_name)
    os << "note: this one table looks like sum_j Q~_j, not Q*: the sum of local Q-learners' "
          "tables, not a global learner's\n";
  if (!r.permutation.empty()) {
    std::string map;
    for (std::size_t j = 0; j < r.permutation.size(); ++j)
      if (r.permutation[j] != static_cast<int>(j))
        map += (map.empty() ? "" : ", ") + mdp.component_names()[j] + " holds " +
               mdp.component_names()[r.permutation[j]];
    os << fmt::format(
        "note: the components look permuted ({}): root-mean-square distance {} to {} with "
        "the components so permuted; check which reward each table is fed\n",
        map, show(r.rms_permuted), r.reference_name);
  }
  os << fmt::format(
      "greedy policy (argmax_a sum_j Q_j, majority over runs): = pi* at {} of {} "
      "states, = pi~ at {} of {}\n",
      r.greedy_equals_pi_star, r.policy_states, r.greedy_equals_pi_tilde, r.policy_states);
  if (r.suggested_initial_q > 0)
    os << fmt::format(
        "note: learn from initial Q = {} (above every reference here; a global table from K "
        "times it) when you test: from 0, a learner that forgets to zero terminal values or "
        "maximises over unavailable actions can pass\n",
        show(r.suggested_initial_q));
  if (!worst.empty()) {
    Table t;
    t.header = {"entry (j, s, a)", "runs",       "mean",       "+- interval",
                r.reference_name,  "mean - ref", r.other_name, "status"};
    for (const auto* e : worst)
      t.rows.push_back({name(*e), std::to_string(e->runs), show(e->mean), show(e->half_width),
                        show(e->reference), fmt::format("{:+.6g}", e->mean - e->reference),
                        show(e->other), oracle::to_string(e->status)});
    os << (r.failed > 0 ? "\nlargest deviations beyond the allowed width:\n"
                        : "\nlargest deviations (each within its allowed width):\n")
       << t.render();
  }
  os << "\nverdict: " << verdict << "\n";
  return os.str();
}

/// `check`'s report as JSON, schema "qdecomp-check 1" (docs/cli.md).
std::string check_json_text(const CheckArgs& args, const DecomposedMdp<double>& mdp,
                            const oracle::CheckOptions& o, const oracle::CheckResult& r) {
  const auto component = [&](int j) {
    return r.global ? std::string("total") : mdp.component_names()[j];
  };
  auto act = [&](int a) { return a >= 0 ? mdp.action_label(a) : std::string("-"); };
  const std::string verdict = oracle::to_string(r.verdict(), r.unvisited, r.partial);
  const std::string unjudged = oracle::unjudged_line(r.passed, r.failed, r.unvisited, r.partial,
                                                     "unvisited: too few usable runs or visits");
  using nlohmann::json;
  json j;
  j["schema"] = "qdecomp-check 1";
  j["global"] = r.global;
  j["suggested_initial_q"] = r.suggested_initial_q;
  j["permutation"] = r.permutation;
  j["not_judged"] = unjudged.empty() ? json(nullptr) : json(unjudged);
  j["partial"] = r.partial;
  j["tables"] = args.tables;
  j["against"] = oracle::to_string(r.against);
  j["reference"] = r.reference_name;
  j["other"] = r.other_name;
  j["runs"] = r.runs;
  j["statement"] = r.statement;
  j["alpha"] = o.alpha;
  j["allowance"] = o.allowance;
  j["tolerance"] = r.many_runs ? json(nullptr) : json(r.tolerance);
  j["reference_bound"] = r.reference_bound;
  j["counts"] = {{"pass", r.passed}, {"fail", r.failed}, {"unvisited", r.unvisited}};
  j["closer_to"] = r.closer_to;
  j["rms_to_reference"] = r.rms_reference;
  j["rms_to_other"] = r.rms_other;
  j["distinguishing_entries"] = r.distinguishing;
  j["inside_other"] = r.inside_other;
  json entries = json::array();
  for (const auto& e : r.entries)
    entries.push_back({{"component", component(e.component)},
                       {"state", mdp.state_label(e.state)},
                       {"action", mdp.action_label(e.action)},
                       {"state_index", e.state},
                       {"action_index", e.action},
                       {"runs", e.runs},
                       {"mean", e.runs > 0 ? json(e.mean) : json(nullptr)},
                       {"sd", e.runs >= 2 ? json(e.sd) : json(nullptr)},
                       {"allowed", json(e.half_width)},
                       {"reference", e.reference},
                       {"other", e.other},
                       {"status", oracle::to_string(e.status)}});
  j["entries"] = entries;
  json pol = json::array();
  for (int s = 0; s < mdp.num_states(); ++s)
    if (!mdp.is_terminal(s))
      pol.push_back({{"state", mdp.state_label(s)},
                     {"greedy", act(r.greedy[s])},
                     {"agreeing", r.greedy_agreeing[s]},
                     {"pi_star", act(r.pi_star[s])},
                     {"pi_tilde", act(r.pi_tilde[s])}});
  j["policy"] = pol;
  j["verdict"] = verdict;
  return j.dump(2) + "\n";
}

int run_check(const CheckArgs& args) {
  refuse_overlapping_files(
      {{"MODEL", args.model},
       {"--tables", args.tables},
       {"--visits", args.visits},
       {"--against",
        args.against.rfind("policy:", 0) == 0 ? args.against.substr(7) : std::string()}},
      {{"-o", args.output}});
  if (args.format != "table" && args.format != "json")
    throw InputError("--format: unknown format '" + args.format + "' (table or json)");
  if (args.show < 0) throw InputError("--show: must be >= 0");
  oracle::CheckOptions o;
  std::string policy_path;
  if (args.against == "selfish") {
    o.against = oracle::CheckTarget::selfish;
  } else if (args.against == "optimal") {
    o.against = oracle::CheckTarget::optimal;
  } else if (args.against.rfind("policy:", 0) == 0 && args.against.size() > 7) {
    o.against = oracle::CheckTarget::policy;
    policy_path = args.against.substr(7);
  } else {
    throw InputError("--against: '" + args.against +
                     "' (must be selfish, optimal or policy:FILE.qdp)");
  }
  o.alpha = args.alpha;
  o.allowance = args.allowance;
  o.tolerance = args.tolerance;
  o.min_visits = args.min_visits;
  o.min_runs = args.min_runs;
  o.partial = args.partial;
  if (args.method != "pi" && args.method != "vi")
    throw InputError("--method: '" + args.method + "' (must be pi or vi)");
  o.value_iteration = args.method == "vi";
  o.solver_tolerance = args.solver_tolerance;
  o.validate();
  std::optional<Policy<double>> policy;
  std::optional<DecomposedMdp<Rational>> exact;  // only to read a policy against
  if (!policy_path.empty()) exact = read_model_file(args.model);
  const auto mdp = exact ? exact->convert<double>() : read_model_file_double(args.model);
  if (!policy_path.empty()) {
    policy = policy_to_double(read_policy_file(policy_path, *exact));
  }
  const auto tables = oracle::read_tables_file(args.tables, args.visits, mdp);
  const auto r = oracle::check_tables(mdp, tables, o, policy ? &*policy : nullptr);

  emit(args.output, args.format == "table" ? check_table_text(args, mdp, o, r)
                                           : check_json_text(args, mdp, o, r));
  return r.pass() ? 0 : 1;
}

}  // namespace

void add_check_command(CLI::App& app, Runner& run) {
  auto a = std::make_shared<CheckArgs>();
  auto* cmd = app.add_subcommand(
      "check",
      "Judge learned Q-tables (one or many runs, CSV: run,component,state,action,value[,visits]) "
      "against the exact Q~_j (selfish), Q*_j (optimal) or Q_j^pi of a policy; exit 0 pass, 1 "
      "fail, 2 bad input (docs/oracle.md)");
  cmd->add_option("MODEL", a->model, "model file (.qdm)")->required();
  cmd->add_option(
         "--tables", a->tables,
         "learned tables: CSV, or .npy of shape (runs, K, S, A) or (K, S, A), NaN = no value")
      ->required();
  cmd->add_option("--visits", a->visits, "with --tables FILE.npy: visit counts of the same shape");
  cmd->add_option("--against", a->against, "selfish | optimal | policy:FILE.qdp")
      ->capture_default_str();
  cmd->add_option("--alpha", a->alpha,
                  "many runs: family-wise false-failure probability (Bonferroni), in (0, 1)")
      ->capture_default_str();
  cmd->add_option("--allowance", a->allowance,
                  "many runs: accepted distance to the limit (absolute, >= 0)")
      ->capture_default_str();
  cmd->add_option("--tolerance", a->tolerance,
                  "one run: absolute tolerance (-1: 1e-2 max(1, max |reference|))")
      ->capture_default_str();
  cmd->add_option("--min-visits", a->min_visits,
                  "with a visits column: a run's value is used only with at least this many")
      ->capture_default_str();
  cmd->add_option("--min-runs", a->min_runs,
                  "many runs: entries with fewer usable runs are reported unvisited (>= 2)")
      ->capture_default_str();
  cmd->add_flag("--partial", a->partial,
                "a partial check: unvisited entries do not stop a pass (the verdict says so; "
                "zero judged entries are never a pass)");
  cmd->add_option("--method", a->method,
                  "the references' solver: pi (policy iteration) or vi (value iteration)")
      ->capture_default_str();
  cmd->add_option("--solver-tolerance", a->solver_tolerance,
                  "certified bound asked of the references (absolute, > 0)")
      ->capture_default_str();
  cmd->add_option("--show", a->show, "table: how many of the largest deviations to list")
      ->capture_default_str();
  cmd->add_option("--format", a->format, "table | json")->capture_default_str();
  cmd->add_option("-o,--output", a->output, "write to FILE (atomically) instead of stdout");
  cmd->callback([&run, a] { run = [a] { return run_check(*a); }; });
}

}  // namespace qdecomp::cli

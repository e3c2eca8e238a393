// qdecomp learn (docs/cli.md, docs/learners.md): K seeds of one tabular learner, the across-seed
// means with 95% confidence intervals beside the exact references, and the learned greedy policy
// beside pi* and pi~.
#include <fmt/format.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <thread>
#include <tuple>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/cli/learn_common.hpp"
#include "qdecomp/cli/options.hpp"
#include "qdecomp/cli/output.hpp"
#include "qdecomp/experiments/format.hpp"
#include "qdecomp/experiments/learn_runs.hpp"
#include "qdecomp/experiments/learned_columns.hpp"
#include "qdecomp/learn/runner.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/solvers/parallel.hpp"

namespace qdecomp::cli {

using learn::describe_options;
using learn::is_local;
using learn::kMaxSeeds;
using learn::kMaxSteps;
using learn::kMaxThreads;
using learn::learner_options;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::LearnResult;
using learn::method_name;
using learn::parse_seed;
using learn::set_start_states;
using learn::Simulator;

namespace {

namespace ex = qdecomp::experiments;

struct LearnCommandArgs {
  LearnArgs common;
  std::int64_t seeds = 30;
  int threads = 1;
  std::string seed = "1";
  std::vector<std::string> states;
  std::string format = "table";
  std::string output;
  RunsDirArgs runs;  ///< --runs-dir, --shard, --force
};

/// Everything besides the run index that determines a run of `learn`: the model (by the hash
/// of its canonical text), the method, the schedules as given (their exact texts), the episode
/// limit, the start states, the steps and the root seed. No value holds a space, so that a
/// refusal names the differing fields (fingerprint_fields).
std::string learn_settings(const LearnCommandArgs& a, const DecomposedMdp<Rational>& exact,
                           const LearnerOptions<double>& lo, std::uint64_t root) {
  std::ostringstream model;
  write_model(model, exact);
  std::string starts;
  for (int s : lo.start_states) starts += (starts.empty() ? "" : ",") + std::to_string(s);
  return fmt::format(
      "model_fnv1a64={:016x} states={} actions={} components={}; method={} steps={} "
      "root_seed={}; step_size={} exploration={} initial_q={} max_episode_steps={} "
      "truncation_bootstraps={} start_states={}",
      ex::fnv1a64(model.str()), exact.num_states(), exact.num_actions(), exact.num_components(),
      method_name(lo.method), a.common.steps, root, a.common.step_size, a.common.exploration,
      a.common.initial_q, lo.max_episode_steps, lo.truncation_bootstraps ? 1 : 0,
      starts.empty() ? "all" : starts);
}

/// Prints "\rqdecomp learn: 42% (...)" to stderr every 200 ms once a run has taken a second,
/// only when stderr is a terminal; clears the line when done. Never writes to stdout.
class Progress {
 public:
  Progress(std::int64_t total, std::atomic<std::int64_t>& done) : total_(total), done_(done) {
    if (!::isatty(STDERR_FILENO)) return;
    thread_ = std::thread([this] {
      const auto start = std::chrono::steady_clock::now();
      std::unique_lock<std::mutex> lock(mutex_);
      bool shown = false;
      while (!stop_) {
        cv_.wait_for(lock, std::chrono::milliseconds(200));
        if (stop_) break;
        const double secs =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        if (secs < 1.0) continue;
        const std::int64_t d = done_.load();
        std::fprintf(stderr, "\rqdecomp learn: %3d%% (%lld of %lld steps, %.0f s)",
                     static_cast<int>(100.0 * static_cast<double>(d) / static_cast<double>(total_)),
                     static_cast<long long>(d), static_cast<long long>(total_), secs);
        std::fflush(stderr);
        shown = true;
      }
      if (shown) std::fprintf(stderr, "\r%70s\r", "");
    });
  }
  ~Progress() {
    if (!thread_.joinable()) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }

 private:
  std::int64_t total_;
  std::atomic<std::int64_t>& done_;
  std::thread thread_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
};

Format parse_format(const std::string& f) {
  if (f == "table") return Format::table;
  if (f == "csv") return Format::csv;
  if (f == "json") return Format::json;
  throw InputError("--format: unknown format '" + f + "' (table, csv or json)");
}

std::string action_or_dash(const DecomposedMdp<double>& mdp, int a) {
  return a >= 0 ? mdp.action_label(a) : "-";
}

/// What the three formats of `learn`'s output are written from: the model, the learner, the
/// reference and the summary of the runs.
struct LearnOutput {
  const DecomposedMdp<Rational>& exact;
  const DecomposedMdp<double>& mdp;
  const std::string& label;
  const LearnerOptions<double>& lo;
  const ex::LearnReference& ref;
  const ex::LearnSummary& sum;
  const ex::GreedyPolicyValues& greedy;
  int runs;
  std::int64_t steps;
  std::uint64_t root;
  const std::string& note;
};

/// The numbers every format prints beside the table of entries.
struct LearnTotals {
  int K, T;
  double tq;
  std::string comps;
  std::int64_t episodes = 0;
  int agree_star = 0, agree_tilde = 0;
  std::string expected_policy;
};

LearnTotals learn_totals(const LearnOutput& in, const std::vector<LearnResult<double>>& results) {
  LearnTotals t;
  t.K = in.mdp.num_components();
  t.T = in.ref.num_tables;
  t.tq = in.runs >= 2 ? ex::t_quantile_95(in.runs - 1) : 0.0;
  for (int j = 0; j < t.K; ++j) t.comps += (j ? ", " : "") + in.mdp.component_names()[j];
  for (const auto& r : results) t.episodes += r.episodes;
  for (const auto& p : in.sum.policy) {
    t.agree_star += p.majority == p.pi_star;
    t.agree_tilde += p.majority == p.pi_tilde;
  }
  t.expected_policy = in.lo.method == LearnMethod::local_q ? "pi~" : "pi*";
  return t;
}

std::string learn_table_text(const LearnOutput& in, const LearnTotals& totals) {
  const DecomposedMdp<Rational>& exact = in.exact;
  const DecomposedMdp<double>& mdp = in.mdp;
  const std::string& label = in.label;
  const LearnerOptions<double>& lo = in.lo;
  const ex::LearnReference& ref = in.ref;
  const ex::LearnSummary& sum = in.sum;
  const int runs = in.runs;
  const std::int64_t steps = in.steps;
  const std::uint64_t root = in.root;
  const std::string& note = in.note;
  const int K = totals.K;
  const int T = totals.T;
  const double tq = totals.tq;
  const std::string& comps = totals.comps;
  const std::int64_t episodes = totals.episodes;
  const int agree_star = totals.agree_star;
  const int agree_tilde = totals.agree_tilde;
  const std::string& expected_policy = totals.expected_policy;
  auto table_name = [&](int t) { return is_local(lo.method) ? mdp.component_names()[t] : "total"; };
  std::ostringstream os;
  os << fmt::format("model {}: {} states, {} actions, {} components ({}), gamma = {}\n", label,
                    mdp.num_states(), mdp.num_actions(), K, comps,
                    show_with_decimal(exact.gamma()));
  os << fmt::format("method {}: {} table{}; reference {} from the {}\n", method_name(lo.method), T,
                    T == 1 ? " (total reward)" : "s (one per component)", ref.target, ref.solver);
  os << fmt::format(
      "runs 0..{} of root seed {} ({} steps each, {} episodes in all); reproduce with --seed {} "
      "(any --threads gives the same output)\n",
      runs - 1, root, steps, episodes, root);
  os << "schedules: " << describe_options(lo) << "\n";
  if (runs >= 2)
    os << fmt::format(
        "95% confidence interval of the mean: mean +- t s/sqrt({}), t = t_{}(0.975) = {:.4f}\n",
        runs, runs - 1, tq);
  else
    os << "one run: no confidence interval\n";
  if (!note.empty()) os << note << "\n";
  Table t;
  t.header = {"state",      "action", "table", "mean", "+-95%", "reference " + ref.target,
              "mean - ref", "inside"};
  for (const auto& e : sum.entries)
    t.rows.push_back({mdp.state_label(e.state), mdp.action_label(e.action), table_name(e.table),
                      fmt::format("{:.6f}", e.stats.mean),
                      runs >= 2 ? fmt::format("{:.6f}", e.stats.half_width) : "-",
                      !ref.converged ? "-"
                      : e.reference_text == show(e.reference)
                          ? e.reference_text
                          : fmt::format("{:.6f} ({})", e.reference, e.reference_text),
                      ref.converged ? fmt::format("{:+.6f}", e.stats.mean - e.reference) : "-",
                      runs >= 2 && ref.converged ? (e.inside ? "yes" : "NO") : "-"});
  os << "\n" << t.render();
  Table p;
  p.header = {"state", "learned greedy", "seeds agreeing", "pi*", "pi~"};
  for (const auto& x : sum.policy)
    p.rows.push_back({mdp.state_label(x.state), action_or_dash(mdp, x.majority),
                      fmt::format("{}/{}", x.agreeing, x.runs), action_or_dash(mdp, x.pi_star),
                      action_or_dash(mdp, x.pi_tilde)});
  os << "\ngreedy policy (majority over seeds, lowest-index ties):\n" << p.render();
  const ex::GreedyPolicyValues& g = in.greedy;
  os << fmt::format(
      "\nexact value of each run's final greedy policy, sum_j V_j^pi(s) ({}; {} distinct "
      "polic{} over {} runs; the theory's limit is {}):\n",
      g.evaluation, g.distinct_policies, g.distinct_policies == 1 ? "y" : "ies", runs, g.limit);
  Table v;
  v.header = {"state", "mean V^pi", "+-95%", "V*", "V^pi~", "runs = V*", "runs = V^pi~"};
  auto value_text = [](double x, const std::string& text) {
    if (text.empty()) return std::string("-");
    return text == show(x) ? text : fmt::format("{:.6f} ({})", x, text);
  };
  for (std::size_t i = 0; i < g.states.size(); ++i) {
    const int s = g.states[i];
    const auto& st = g.value[i];
    v.rows.push_back({mdp.state_label(s), st.runs ? fmt::format("{:.6f}", st.mean) : "-",
                      st.runs >= 2 ? fmt::format("{:.6f}", st.half_width) : "-",
                      value_text(ref.v_star[s], ref.v_star_text[s]),
                      value_text(ref.v_pi_tilde[s], ref.v_pi_tilde_text[s]),
                      fmt::format("{}/{}", g.runs_at_v_star[i], runs),
                      fmt::format("{}/{}", g.runs_at_v_pi_tilde[i], runs)});
  }
  os << v.render();
  if (g.improper_runs)
    os << fmt::format("{} run(s) ended with an improper greedy policy (gamma = 1): no value\n",
                      g.improper_runs);
  if (g.unchecked_runs)
    os << fmt::format(
        "{} run(s): the evaluation of the greedy policy was not certified: no value\n",
        g.unchecked_runs);
  os << fmt::format(
      "\nsummary: reference inside the 95% interval at {} of {} entries; learned greedy = pi* "
      "at {} of {} states, = pi~ at {} of {} (the theory expects {})\n",
      sum.inside, sum.entries.size(), agree_star, sum.policy.size(), agree_tilde, sum.policy.size(),
      expected_policy);
  return os.str();
}

std::string learn_csv_text(const LearnOutput& in, const LearnTotals&) {
  const DecomposedMdp<double>& mdp = in.mdp;
  const LearnerOptions<double>& lo = in.lo;
  const ex::LearnSummary& sum = in.sum;
  const int runs = in.runs;
  auto table_name = [&](int t) { return is_local(lo.method) ? mdp.component_names()[t] : "total"; };
  std::ostringstream os;
  os << csv_line({"kind",
                  "state",
                  "action",
                  "table",
                  "runs",
                  "mean",
                  "sd",
                  "ci_half_width",
                  "ci_lo",
                  "ci_hi",
                  "reference",
                  "reference_decimal",
                  "inside",
                  "agreeing",
                  "pi_star",
                  "pi_tilde",
                  "v_star",
                  "v_pi_tilde",
                  "runs_at_v_star",
                  "runs_at_v_pi_tilde"});
  auto d = [](double x) { return std::isfinite(x) ? show(x) : std::string(""); };
  for (const auto& e : sum.entries)
    os << csv_line({"q",
                    mdp.state_label(e.state),
                    mdp.action_label(e.action),
                    table_name(e.table),
                    std::to_string(runs),
                    show(e.stats.mean),
                    d(e.stats.sd),
                    d(e.stats.half_width),
                    d(e.stats.lo()),
                    d(e.stats.hi()),
                    e.reference_text,
                    show(e.reference),
                    runs >= 2 ? (e.inside ? "1" : "0") : "",
                    "",
                    "",
                    "",
                    "",
                    "",
                    "",
                    ""});
  for (const auto& x : sum.policy)
    os << csv_line({"greedy",
                    mdp.state_label(x.state),
                    action_or_dash(mdp, x.majority),
                    "",
                    std::to_string(runs),
                    "",
                    "",
                    "",
                    "",
                    "",
                    "",
                    "",
                    "",
                    std::to_string(x.agreeing),
                    action_or_dash(mdp, x.pi_star),
                    action_or_dash(mdp, x.pi_tilde),
                    "",
                    "",
                    "",
                    ""});
  // kind greedy_value: the exact value of the runs' final greedy policies (table "total"),
  // "reference" the theory's limit (V^pi~ for local-q, V* otherwise)
  const ex::GreedyPolicyValues& g = in.greedy;
  const ex::LearnReference& ref = in.ref;
  const bool local_q = g.limit == "V^pi~";
  for (std::size_t i = 0; i < g.states.size(); ++i) {
    const int s = g.states[i];
    const auto& st = g.value[i];
    const double limit = local_q ? ref.v_pi_tilde[s] : ref.v_star[s];
    const std::string& limit_text = local_q ? ref.v_pi_tilde_text[s] : ref.v_star_text[s];
    os << csv_line({"greedy_value",
                    mdp.state_label(s),
                    "",
                    "total",
                    std::to_string(st.runs),
                    st.runs ? show(st.mean) : "",
                    st.runs >= 2 ? d(st.sd) : "",
                    st.runs >= 2 ? d(st.half_width) : "",
                    st.runs >= 2 ? d(st.lo()) : "",
                    st.runs >= 2 ? d(st.hi()) : "",
                    limit_text,
                    limit_text.empty() ? "" : show(limit),
                    st.runs >= 2 && !limit_text.empty() ? (st.covers(limit) ? "1" : "0") : "",
                    "",
                    "",
                    "",
                    ref.v_star_text[s],
                    ref.v_pi_tilde_text[s],
                    std::to_string(g.runs_at_v_star[i]),
                    std::to_string(g.runs_at_v_pi_tilde[i])});
  }
  return os.str();
}

std::string learn_json_text(const LearnOutput& in, const LearnTotals& totals) {
  const DecomposedMdp<Rational>& exact = in.exact;
  const DecomposedMdp<double>& mdp = in.mdp;
  const std::string& label = in.label;
  const LearnerOptions<double>& lo = in.lo;
  const ex::LearnReference& ref = in.ref;
  const ex::LearnSummary& sum = in.sum;
  const int runs = in.runs;
  const std::int64_t steps = in.steps;
  const std::uint64_t root = in.root;
  const double tq = totals.tq;
  const std::int64_t episodes = totals.episodes;
  const int agree_star = totals.agree_star;
  const int agree_tilde = totals.agree_tilde;
  auto table_name = [&](int t) { return is_local(lo.method) ? mdp.component_names()[t] : "total"; };
  using nlohmann::json;
  json j;
  j["model"] = {{"label", label},
                {"name", mdp.name()},
                {"states", mdp.num_states()},
                {"actions", mdp.action_names()},
                {"components", mdp.component_names()},
                {"gamma", format_rational(exact.gamma())}};
  j["method"] = method_name(lo.method);
  j["root_seed"] = std::to_string(root);
  j["runs"] = runs;
  j["run_indices"] = fmt::format("0..{}", runs - 1);
  j["steps"] = steps;
  j["episodes"] = episodes;
  j["schedules"] = {{"step_size", lo.step_size.describe()},
                    {"exploration", lo.exploration.describe()},
                    {"initial_q", lo.initial_q},
                    {"max_episode_steps", lo.max_episode_steps},
                    {"truncation_bootstraps", lo.truncation_bootstraps}};
  json certs = json::array();
  for (const auto& c : ref.certificates) certs.push_back(to_json(c));
  j["reference"] = {{"target", ref.target}, {"solver", ref.solver}, {"certificates", certs}};
  j["t_quantile"] = runs >= 2 ? json(tq) : json(nullptr);
  json entries = json::array();
  for (const auto& e : sum.entries) {
    auto fin = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
    entries.push_back({{"state", mdp.state_label(e.state)},
                       {"action", mdp.action_label(e.action)},
                       {"table", table_name(e.table)},
                       {"mean", e.stats.mean},
                       {"sd", runs >= 2 ? json(e.stats.sd) : json(nullptr)},
                       {"ci_half_width", fin(e.stats.half_width)},
                       {"ci_lo", fin(e.stats.lo())},
                       {"ci_hi", fin(e.stats.hi())},
                       {"reference", e.reference},
                       {"reference_text", e.reference_text},
                       {"inside", runs >= 2 ? json(e.inside) : json(nullptr)}});
  }
  j["entries"] = entries;
  json pol = json::array();
  for (const auto& x : sum.policy)
    pol.push_back({{"state", mdp.state_label(x.state)},
                   {"learned", action_or_dash(mdp, x.majority)},
                   {"agreeing", x.agreeing},
                   {"runs", x.runs},
                   {"pi_star", action_or_dash(mdp, x.pi_star)},
                   {"pi_tilde", action_or_dash(mdp, x.pi_tilde)}});
  j["policy"] = pol;
  const ex::GreedyPolicyValues& g = in.greedy;
  json gv = json::array();
  for (std::size_t i = 0; i < g.states.size(); ++i) {
    const int s = g.states[i];
    const auto& st = g.value[i];
    auto fin = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
    auto text = [](const std::string& t) { return t.empty() ? json(nullptr) : json(t); };
    gv.push_back({{"state", mdp.state_label(s)},
                  {"runs", st.runs},
                  {"mean", st.runs ? json(st.mean) : json(nullptr)},
                  {"sd", st.runs >= 2 ? json(st.sd) : json(nullptr)},
                  {"ci_half_width", st.runs >= 2 ? fin(st.half_width) : json(nullptr)},
                  {"ci_lo", st.runs >= 2 ? fin(st.lo()) : json(nullptr)},
                  {"ci_hi", st.runs >= 2 ? fin(st.hi()) : json(nullptr)},
                  {"v_star", fin(ref.v_star[s])},
                  {"v_star_text", text(ref.v_star_text[s])},
                  {"v_pi_tilde", fin(ref.v_pi_tilde[s])},
                  {"v_pi_tilde_text", text(ref.v_pi_tilde_text[s])},
                  {"runs_at_v_star", g.runs_at_v_star[i]},
                  {"runs_at_v_pi_tilde", g.runs_at_v_pi_tilde[i]}});
  }
  json per_run = json::array();
  for (const auto& row : g.per_run) {
    json r = json::array();
    for (double x : row) r.push_back(std::isnan(x) ? json(nullptr) : json(x));
    per_run.push_back(r);
  }
  j["greedy_values"] = {{"limit", g.limit},
                        {"evaluation", g.evaluation},
                        {"bound", g.bound},
                        {"distinct_policies", g.distinct_policies},
                        {"improper_runs", g.improper_runs},
                        {"unchecked_runs", g.unchecked_runs},
                        {"states", gv},
                        {"per_run", per_run}};
  j["summary"] = {{"inside", sum.inside},
                  {"entries", sum.entries.size()},
                  {"greedy_equals_pi_star", agree_star},
                  {"greedy_equals_pi_tilde", agree_tilde},
                  {"states", sum.policy.size()}};
  return j.dump(2) + "\n";
}

int run_learn(const LearnCommandArgs& args) {
  // Everything is checked before any learning starts.
  const Format format = parse_format(args.format);
  if (!(args.common.steps >= 1))
    throw InputError("--steps: " + std::to_string(args.common.steps) + " must be >= 1");
  if (!(args.seeds >= 1))
    throw InputError("--seeds: " + std::to_string(args.seeds) + " must be >= 1");
  if (args.seeds > 1000000)
    throw InputError("--seeds: " + std::to_string(args.seeds) + " must be <= 1000000");
  if (!(args.threads >= 1))
    throw InputError("--threads: " + std::to_string(args.threads) + " must be >= 1");
  const auto [shard, shards] = args.runs.shard_of();
  const std::uint64_t root = parse_seed(args.seed);
  LearnerOptions<double> lo = learner_options<double>(args.common);
  std::string label;
  const auto exact = load_learn_model(args.common, &label);
  check_memory("learn",
               estimate_learn(exact, is_local(lo.method) ? exact.num_components() : 1, args.seeds),
               args.common.memory_limit_gib);
  const auto mdp = exact.convert<double>();
  set_start_states(lo, args.common, mdp);
  Simulator<double> sim(mdp);
  lo.validate(sim);
  note_learning_time("learn", sim, lo, args.common.steps, args.seeds, args.threads);
  std::string note;
  const std::vector<int> states = select_states(mdp, args.states, format, &note);
  const int runs = static_cast<int>(args.seeds);
  const std::int64_t steps = args.common.steps;

  // The exact references first (rational solver for small models, certified double otherwise;
  // the double solver's sweeps on --threads threads, the same values: solvers/parallel.hpp);
  // a shard computes runs only.
  std::optional<ex::LearnReference> reference;
  if (!args.runs.sharded()) {
    set_solver_threads(args.threads);
    reference = mdp.num_states() <= 50 ? ex::learn_reference(exact, lo.method)
                                       : ex::learn_reference(mdp, lo.method);
  }
  ex::RunFileOptions files;
  files.dir = args.runs.runs_folder();
  if (!files.dir.empty()) {
    files.kind = "qdecomp learn run";
    files.settings = learn_settings(args, exact, lo, root);
    files.name = method_name(lo.method);
    files.shard = shard;
    files.shards = shards;
    files.force = args.runs.force;
    files.say = [](const std::string& m) { std::cerr << "qdecomp learn: " << m << "\n"; };
  }
  std::atomic<std::int64_t> done{0};
  ex::KeptRuns kept;
  {
    const std::int64_t planned = (runs - shard + shards - 1) / shards;
    Progress progress(steps * planned, done);
    kept = ex::run_seeds_kept(sim, lo, root, runs, steps, args.threads, &done, files);
  }
  if (args.runs.sharded())
    return finish_shard("learn", args.runs.dir, shard, shards,
                        static_cast<std::size_t>(kept.computed + kept.resumed), kept.computed,
                        kept.resumed, false);
  if (!files.dir.empty())
    std::cerr << "qdecomp learn: " << runs << " runs: " << kept.computed << " computed, "
              << kept.resumed << " kept in " << files.dir.string() << "/\n";
  std::vector<LearnResult<double>> results;
  for (auto& r : kept.runs) results.push_back(std::move(*r));
  const ex::LearnSummary sum = ex::summarize_learners(results, *reference, sim, states);
  // the same arithmetic as the reference: exact up to 50 states, certified double beyond
  const ex::GreedyPolicyValues greedy = ex::greedy_policy_values(
      mdp.num_states() <= 50 ? &exact : nullptr, mdp, *reference, lo.method, results, states);
  const LearnOutput in{exact, mdp, label, lo, *reference, sum, greedy, runs, steps, root, note};
  const LearnTotals totals = learn_totals(in, results);
  const std::string text = format == Format::table ? learn_table_text(in, totals)
                           : format == Format::csv ? learn_csv_text(in, totals)
                                                   : learn_json_text(in, totals);
  if (greedy.unchecked_runs)
    std::cerr << "qdecomp learn: " << greedy.unchecked_runs
              << " run(s): the evaluation of the final greedy policy was not certified, so its "
                 "value is not reported (exit 1)\n";
  emit(args.output, text);
  return reference->converged && greedy.unchecked_runs == 0 ? 0 : 1;
}

}  // namespace

void add_learn_command(CLI::App& app, Runner& run) {
  auto a = std::make_shared<LearnCommandArgs>();
  auto* cmd = app.add_subcommand(
      "learn",
      "Run K seeds of a tabular learner (local-q, local-sarsa, global-q, global-sarsa) and show "
      "the across-seed means with 95% confidence intervals beside the exact references (Q~_j, "
      "Q*_j, Q*) and the learned greedy policy beside pi* and pi~");
  add_learn_args(cmd, a->common, "visit-count:1:0.7", "glie:100");
  a->common.steps = 100000;
  cmd->add_option("--steps", a->common.steps, "transitions per run (>= 1)")
      ->transform(decimal_integer(1, kMaxSteps))
      ->capture_default_str();
  cmd->add_option("--seeds", a->seeds, "number of runs K (>= 1): runs 0..K-1 of the root seed")
      ->transform(decimal_integer(1, kMaxSeeds))
      ->capture_default_str();
  cmd->add_option("--threads", a->threads,
                  "worker threads (>= 1); the output does not depend on it")
      ->transform(decimal_integer(1, kMaxThreads))
      ->capture_default_str();
  cmd->add_option("--seed", a->seed, "root seed, 0 .. 2^64-1")->capture_default_str();
  cmd->add_option("--states", a->states, "states to show, by name or index (comma-separated)")
      ->delimiter(',');
  cmd->add_option("--format", a->format, "table | csv | json")->capture_default_str();
  cmd->add_option("-o,--output", a->output, "write to FILE (atomically) instead of stdout");
  add_runs_dir_options(
      cmd, a->runs, "", "run", "run files of the Q tables, visit counts and greedy policy",
      "run k belongs to shard k mod N + 1; no references, no summary", "finishes the run");
  cmd->callback([&run, a] { run = [a] { return run_learn(*a); }; });
}

}  // namespace qdecomp::cli

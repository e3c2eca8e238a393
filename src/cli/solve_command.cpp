// qdecomp validate / solve.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <sstream>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/cli/learn_common.hpp"
#include "qdecomp/cli/memory.hpp"
#include "qdecomp/cli/options.hpp"
#include "qdecomp/cli/output.hpp"
#include "qdecomp/cli/solve_npz.hpp"
#include "qdecomp/cli/solve_report.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/parallel.hpp"
#include "qdecomp/solvers/references.hpp"

namespace qdecomp::cli {

using learn::kMaxThreads;

namespace {

/// --method auto on a double model: when some certificate misses the request and the model has
/// at most this many states (--exact-max-states), the model is solved again in exact
/// arithmetic instead (the estimate of "cheap": docs/solvers.md, "Exact arithmetic where it
/// is cheap").
constexpr int kAutoExactMaxStates = 200;

struct SolveOptions {
  std::string model;
  std::string what = "all";  // optimal | selfish | evaluate | all
  std::string policy;
  bool exact = false;
  std::string format = "table";
  std::string method = "auto";
  double tolerance = 1e-9;
  std::string output;
  std::vector<std::string> states;
  double memory_limit_gib = kDefaultMemoryLimitGiB;
  bool timings = false;
  std::string save_pi_star, save_pi_tilde;  ///< policy files (.qdp) to write
  int threads = 1;                          ///< the solvers' loops (solvers/parallel.hpp)
  /// --method auto: solve in exact arithmetic when a double certificate misses the request and
  /// the model has at most this many states (0: never)
  int exact_max_states = kAutoExactMaxStates;
};

/// Writes the chosen deterministic policy as a .qdp file, atomically (docs/model-format.md).
template <class Scalar>
void save_policy(const std::string& path, const DecomposedMdp<Scalar>& mdp,
                 const std::vector<int>& actions) {
  std::ostringstream out;
  write_policy(out, mdp, Policy<Scalar>::deterministic(mdp, actions));
  write_file_atomically(path, out.str());
}

/// Wall-clock seconds of the phases of one solve (--timings), printed to stderr at the end.
class PhaseTimes {
 public:
  explicit PhaseTimes(bool enabled) : enabled_(enabled) {}
  /// Closes the phase that ran since the previous mark.
  void mark(const std::string& phase) {
    const auto now = std::chrono::steady_clock::now();
    phases_.emplace_back(phase, std::chrono::duration<double>(now - last_).count());
    last_ = now;
  }
  /// A phase timed elsewhere, of `seconds`; the next mark measures from now.
  void add(const std::string& phase, double seconds) {
    phases_.emplace_back(phase, seconds);
    last_ = std::chrono::steady_clock::now();
  }
  void print() const {
    if (!enabled_) return;
    double total = 0;
    std::string line = "timings:";
    for (const auto& [phase, seconds] : phases_) {
      line += fmt::format(" {} {:.3f} s,", phase, seconds);
      total += seconds;
    }
    std::cerr << line << fmt::format(" total {:.3f} s\n", total);
  }

 private:
  bool enabled_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
  std::vector<std::pair<std::string, double>> phases_;
};

Format parse_format(const std::string& f) {
  if (f == "table" || f == "npz") return Format::table;  // npz: SolveNpz, not a text format
  if (f == "csv") return Format::csv;
  if (f == "json") return Format::json;
  throw InputError("--format: unknown format '" + f + "' (table, csv, json or npz)");
}

/// run_solve's answer when it declined to write a double result for the exact one.
constexpr int kSolveExactly = -1;

/// The message of an escalated --method auto.
std::string exact_note(int states, int max_states, const Certificate& missed) {
  return fmt::format(
      "--method auto: in double arithmetic a certificate missed the request ({}, bound {}) and "
      "the model is small ({} states <= {}), so it was solved in exact arithmetic",
      to_string(missed.status), show_bound(missed.bound), states, max_states);
}

template <class Scalar>
int run_solve(const DecomposedMdp<Scalar>& mdp, const DecomposedMdp<Rational>* exact_mdp,
              const SolveOptions& o, PhaseTimes& times,
              std::string* solve_exactly_because = nullptr, const std::string& exact_because = "") {
  const Format f = parse_format(o.format);
  ReferenceRequest request;  // threads: set for the whole command (--threads)
  request.method = parse_reference_method(o.method, "--method");
  request.tolerance = o.tolerance;
  request.optimal = o.what == "optimal" || o.what == "all";
  request.selfish = o.what == "selfish" || o.what == "all";
  request.validate();
  std::string note;
  const std::vector<int> states = select_states(mdp, o.states, f, &note);
  std::optional<Policy<Scalar>> policy;
  if (o.what == "evaluate") {
    Policy<Rational> exact_policy = read_policy_file(o.policy, *exact_mdp);  // read for evaluate
    if constexpr (ScalarTraits<Scalar>::is_exact)
      policy = std::move(exact_policy);
    else
      policy = policy_to_double(exact_policy);
  }
  // every part is solved before any output is written, so that a failure never leaves a
  // partial result on stdout (a file is written atomically in any case)
  References<Scalar> refs = solve_references(mdp, request, policy ? &*policy : nullptr);
  if (refs.optimal) times.add("solve optimal", refs.optimal_seconds);
  if (refs.selfish) times.add("solve selfish", refs.selfish_seconds);
  if (refs.evaluated) times.add("evaluate", refs.evaluate_seconds);
  // --method auto that fell back: each certificate shown says so (in every format)
  auto fallback_note = [](Certificate& c, const Certificate& first) {
    c.message = "--method auto: value iteration missed the request (" +
                std::string(to_string(first.status)) + ", bound " + show_bound(first.bound) +
                "), so policy iteration from its greedy policy" +
                (c.message.empty() ? "" : "; " + c.message);
  };
  if (refs.optimal_fallback_from) {
    fallback_note(refs.optimal->certificate, *refs.optimal_fallback_from);
    fallback_note(refs.optimal->total.certificate, *refs.optimal_fallback_from);
  }
  if (refs.selfish_fallback_from) {
    fallback_note(refs.selfish->certificate, *refs.selfish_fallback_from);
    for (auto& c : refs.selfish->selfish) fallback_note(c.certificate, *refs.selfish_fallback_from);
  }
  // exit 0 only when every reported value meets its requested accuracy (docs/solvers.md; the
  // solvers mark a bound above the tolerance not-converged, require_tolerance)
  const bool all_ok = refs.meets_request();
  if constexpr (!ScalarTraits<Scalar>::is_exact) {
    if (!all_ok && solve_exactly_because && request.method == ReferenceMethod::automatic &&
        mdp.num_states() <= o.exact_max_states) {
      // nothing written yet; the first certificate that missed, for the message
      const Certificate* missed = nullptr;
      for (const Certificate* c : {refs.optimal ? &refs.optimal->certificate : nullptr,
                                   refs.selfish ? &refs.selfish->certificate : nullptr,
                                   refs.evaluated ? &refs.evaluated->certificate : nullptr})
        if (c && !c->meets_request() && !missed) missed = c;
      *solve_exactly_because = exact_note(mdp.num_states(), o.exact_max_states, *missed);
      return kSolveExactly;
    }
  } else {
    // the exact result of an escalated --method auto: every certificate says why
    if (!exact_because.empty()) {
      auto say = [&](Certificate& c) {
        c.message = exact_because + (c.message.empty() ? "" : "; " + c.message);
      };
      if (refs.optimal) {
        say(refs.optimal->certificate);
        say(refs.optimal->total.certificate);
        say(refs.optimal->components.certificate);
      }
      if (refs.selfish) {
        say(refs.selfish->certificate);
        for (auto& c : refs.selfish->selfish) say(c.certificate);
        say(refs.selfish->policy_values.certificate);
      }
      if (refs.evaluated) say(refs.evaluated->certificate);
    }
  }
  const auto& optimal = refs.optimal;
  const auto& selfish = refs.selfish;
  const auto& evaluated = refs.evaluated;
  if (!o.save_pi_star.empty()) {
    if (!optimal || !optimal->total.certificate.has_values())
      throw InputError("--save-pi-star: no optimal policy was computed (--what optimal or all)");
    save_policy(o.save_pi_star, mdp, optimal->total.policy);
  }
  if (!o.save_pi_tilde.empty()) {
    if (!selfish || selfish->policy.empty())
      throw InputError(
          "--save-pi-tilde: no arbitrated policy was computed (--what selfish or all)");
    save_policy(o.save_pi_tilde, mdp, selfish->policy);
  }
  const auto writer = make_solve_writer(mdp, o.format, states, o.output);
  writer->header(o.model);
  writer->note(note);
  if (optimal) writer->optimal(*optimal);
  if (selfish) writer->selfish(*selfish);
  if (evaluated) writer->evaluation(*evaluated, o.policy);
  writer->finish();
  times.mark("write");
  times.print();
  return all_ok ? 0 : 1;
}

}  // namespace

void add_validate_command(CLI::App& app, Runner& run) {
  auto model = std::make_shared<std::string>();
  auto* cmd =
      app.add_subcommand("validate", "Read a model file and check it (exit 0 if valid, 2 if not)");
  cmd->add_option("MODEL", *model, "model file (.qdm)")->required();
  cmd->callback([&run, model] {
    run = [model] {
      const auto mdp = read_model_file(*model);
      int terminal = 0;
      for (int s = 0; s < mdp.num_states(); ++s) terminal += mdp.is_terminal(s);
      std::cout << fmt::format(
          "{}: valid: {} states ({} terminal), {} actions, {} components, {} transitions, gamma = "
          "{}\n",
          *model, mdp.num_states(), terminal, mdp.num_actions(), mdp.num_components(),
          mdp.num_entries(), show_with_decimal(mdp.gamma()));
      if (!mdp.double_conversion_issue().empty())
        std::cout << "note: valid, but not solvable in double (solve it with --exact): "
                  << mdp.double_conversion_issue() << "\n";
      return 0;
    };
  });
}

void add_solve_command(CLI::App& app, Runner& run) {
  auto o = std::make_shared<SolveOptions>();
  auto* cmd =
      app.add_subcommand("solve",
                         "Exact references: Q*, Q*_j, pi* (optimal), Q~_j, pi~, V^pi~ (selfish), "
                         "Q_j^pi (evaluate), each with its certificate");
  cmd->add_option("MODEL", o->model, "model file (.qdm)")->required();
  cmd->add_option("--what", o->what, "optimal | selfish | evaluate | all")
      ->check(CLI::IsMember({"optimal", "selfish", "evaluate", "all"}))
      ->capture_default_str();
  cmd->add_option("--policy", o->policy, "policy file (.qdp) for --what evaluate");
  cmd->add_flag("--exact", o->exact, "solve in exact rational arithmetic (small models)");
  cmd->add_option("--format", o->format,
                  "table | csv | json (schema qdecomp-solve 1) | npz (numpy arrays; needs -o)")
      ->check(CLI::IsMember({"table", "csv", "json", "npz"}))
      ->capture_default_str();
  auto* method = cmd->add_option("--method", o->method,
                                 "auto (value iteration, Jacobi or Gauss-Seidel by the measured "
                                 "rate of its first sweeps; then policy iteration if its "
                                 "certificate misses the request; then exact arithmetic if that "
                                 "misses too and the model has at most 200 states) | pi (policy "
                                 "iteration) | vi (value "
                                 "iteration, Jacobi) | gs (value iteration, Gauss-Seidel) | tvi "
                                 "(topological value iteration: strongly connected components "
                                 "one by one, Gauss-Seidel in each); double only")
                     ->check(CLI::IsMember({"auto", "pi", "vi", "gs", "tvi"}))
                     ->capture_default_str();
  auto* tolerance =
      cmd->add_option("--tolerance", o->tolerance, "target certified bound (absolute), double only")
          ->capture_default_str();
  cmd->add_option("--states", o->states,
                  "states to show (indices or names); default all (tables: first 20 if > 50)")
      ->delimiter(',');
  cmd->add_option("-o,--output", o->output, "write to this file (atomically) instead of stdout");
  cmd->add_option(
      "--save-pi-star", o->save_pi_star,
      "write pi* (the chosen optimal policy, tie rule applied) as a policy file (.qdp)");
  cmd->add_option("--save-pi-tilde", o->save_pi_tilde,
                  "write pi~ (the arbitrated policy of the selfish components) as a .qdp");
  cmd->add_option("--threads", o->threads,
                  "threads of the solvers' sweeps (the output is the same, byte for byte)")
      ->transform(decimal_integer(1, kMaxThreads))
      ->capture_default_str();
  auto* exact_max =
      cmd->add_option(
             "--exact-max-states", o->exact_max_states,
             "--method auto: where a double certificate misses the request, solve in exact "
             "arithmetic instead if the model has at most this many states (0: never)")
          ->transform(decimal_integer(0, 100000))
          ->capture_default_str();
  add_memory_limit_option(cmd, o->memory_limit_gib);
  cmd->add_flag("--timings", o->timings,
                "print the wall-clock seconds of each phase (read, convert, solve, write: "
                "formatting and writing the output) to stderr");
  cmd->callback([&run, o, method, tolerance, exact_max] {
    // options of the double solvers are refused with --exact, not ignored
    std::string unused;
    for (const CLI::Option* opt : {method, tolerance, exact_max})
      if (o->exact && opt->count() > 0 && unused.empty()) unused = opt->get_name();
    const bool exact_max_unused = exact_max->count() > 0 && o->method != "auto";
    run = [o, unused, exact_max_unused] {
      if (!unused.empty())
        throw InputError(unused +
                         ": not with --exact (exact solves have no method or "
                         "tolerance to choose: every value is exact)");
      if (exact_max_unused)
        throw InputError("--exact-max-states: only with --method auto (the method '" + o->method +
                         "' never changes to exact arithmetic)");
      refuse_overlapping_files({{"MODEL", o->model}, {"--policy", o->policy}},
                               {{"-o", o->output},
                                {"--save-pi-star", o->save_pi_star},
                                {"--save-pi-tilde", o->save_pi_tilde}});
      if (o->what == "evaluate" && o->policy.empty())
        throw InputError("--what evaluate needs --policy FILE");
      if (o->what != "evaluate" && !o->policy.empty())
        throw InputError("--policy is only used with --what evaluate");
      if (o->format == "npz" && (o->output.empty() || o->output == "-"))
        throw InputError("--format npz: needs -o FILE (a binary archive is not written to stdout)");
      if (o->format == "npz" && !o->states.empty())
        throw InputError("--states: not with --format npz (its arrays hold every state)");
      if (!(o->tolerance > 0) || !std::isfinite(o->tolerance))
        throw InputError("--tolerance: must be a finite number > 0");
      set_solver_threads(o->threads);
      PhaseTimes times(o->timings);
      if (!o->exact && o->what != "evaluate") {
        // no exact model needed: the double reader (bitwise the exact one's conversion,
        // without rationals when the numbers allow; model_io.hpp)
        const auto mdp = read_model_file_double(o->model);
        times.mark("read");
        check_memory("solve", estimate_solve(mdp, o->what), o->memory_limit_gib);
        std::string because;
        const int code = run_solve(mdp, static_cast<const DecomposedMdp<Rational>*>(nullptr), *o,
                                   times, &because);
        if (code != kSolveExactly) return code;
        const auto exact = read_model_file(o->model);
        times.mark("read exactly");
        return run_solve(exact, &exact, *o, times, nullptr, because);
      }
      const auto exact = read_model_file(o->model);
      times.mark("read");
      check_memory("solve", estimate_solve(exact, o->exact, o->what), o->memory_limit_gib);
      if (o->exact) return run_solve(exact, &exact, *o, times);
      const auto mdp = exact.convert<double>();
      times.mark("convert");
      std::string because;
      const int code = run_solve(mdp, &exact, *o, times, &because);
      if (code != kSolveExactly) return code;
      return run_solve(exact, &exact, *o, times, nullptr, because);
    };
  });
}

}  // namespace qdecomp::cli

// qdecomp check-trace (docs/cli.md, docs/oracle.md): replays a learner trace in exact rationals
// and reports the first step and field that differ, or with --keep-going every mismatch
// (src/oracle/trace_check.hpp). Exit 0 every field of every step matches, 1 a mismatch, 2 bad
// input.
#include <cmath>
#include <iostream>
#include <memory>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/cli/learn_common.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/oracle/check.hpp"
#include "qdecomp/oracle/trace_check.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"

namespace qdecomp::cli {

void add_check_trace_command(CLI::App& app, Runner& run) {
  struct Args {
    std::string model, trace, epsilon, gamma;
    double tolerance = 1e-9;
    bool keep_going = false;
    bool bitwise = false;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "check-trace",
      "Replay a learner trace (docs/trace-format.md) in exact rationals: the first step and "
      "field that differ from the method's update, with the expected value and why");
  cmd->add_option("MODEL", a->model, "model file (.qdm) or the built-in world 'dollars-euros'")
      ->required();
  cmd->add_option("TRACE", a->trace, "the trace file")->required();
  cmd->add_option("--epsilon", a->epsilon, "dollars-euros only: exact, in [0, 1]");
  cmd->add_option("--gamma", a->gamma, "dollars-euros only: exact, in (0, 1)");
  cmd->add_option("--tolerance", a->tolerance,
                  "double traces: |got - expected| <= tolerance (1 + |expected|)")
      ->capture_default_str();
  cmd->add_flag("--keep-going", a->keep_going,
                "report every mismatch (the first few of each kind, then counts, and the likely "
                "causes) instead of stopping at the first");
  cmd->add_flag("--bitwise", a->bitwise,
                "double traces: every value must be the IEEE double of the documented update, "
                "bit for bit (docs/trace-format.md, \"Bitwise double traces\")");
  cmd->callback([&run, a] {
    run = [a] {
      if (a->model != "dollars-euros" && (!a->epsilon.empty() || !a->gamma.empty()))
        throw InputError("--epsilon and --gamma are only for the built-in world dollars-euros");
      const auto mdp = a->model == "dollars-euros"
                           ? dollars_euros_mdp(dollars_euros_args(a->epsilon, a->gamma))
                           : read_model_file(a->model);
      if (!(a->tolerance >= 0) || !std::isfinite(a->tolerance))
        throw InputError("--tolerance: must be finite and >= 0");
      oracle::TraceCheckOptions o;
      o.tolerance = a->tolerance;
      o.keep_going = a->keep_going;
      o.bitwise = a->bitwise;
      const auto r = oracle::check_trace(mdp, oracle::read_text_file(a->trace), a->trace, o);
      std::cout << "check-trace " << a->trace << ": " << r.report()
                << "verdict: " << (r.pass ? "PASS" : "FAIL") << "\n";
      return r.pass ? 0 : 1;
    };
  });
}

void add_diff_trace_command(CLI::App& app, Runner& run) {
  struct Args {
    std::string a, b;
    double tolerance = 1e-9;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "diff-trace",
      "Compare two learner traces (docs/trace-format.md): the first differing step "
      "and field, numbers compared exactly or within a tolerance for double");
  cmd->add_option("A", a->a, "first trace")->required();
  cmd->add_option("B", a->b, "second trace")->required();
  cmd->add_option("--tolerance", a->tolerance,
                  "double traces: |x - y| <= tolerance (1 + max(|x|, |y|))")
      ->capture_default_str();
  cmd->callback([&run, a] {
    run = [a] {
      const auto d = oracle::diff_traces(oracle::read_text_file(a->a), oracle::read_text_file(a->b),
                                         a->a, a->b, a->tolerance);
      std::cout << "diff-trace: " << d.message() << "\n";
      return d.same ? 0 : 1;
    };
  });
}

}  // namespace qdecomp::cli

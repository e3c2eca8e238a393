// qdecomp convert IN OUT (docs/cli.md, docs/formats.md): a model from one format to another
// (.qdm, Storm's DRN, PRISM's explicit files), exactly; what the target cannot hold is said on
// stderr ("note: ...") and in docs/formats.md, never dropped silently.
#include <iostream>
#include <memory>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/cli/output.hpp"
#include "qdecomp/mdp/interchange.hpp"
#include "qdecomp/mdp/model_io.hpp"

namespace qdecomp::cli {

void add_convert_command(CLI::App& app, Runner& run) {
  struct Args {
    std::string input, output, from, to, gamma, policy;
    bool snap = false, discount_as_sink = false;
    double snap_tolerance = 1e-9;
  };
  auto o = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "convert",
      "Convert a model between .qdm, Storm's DRN (.drn) and PRISM's explicit files (.tra with "
      ".lab/.sta/.trew beside it), exactly (docs/formats.md)");
  cmd->add_option("IN", o->input, "model to read (.qdm, .drn, or PRISM .tra)")->required();
  cmd->add_option("OUT", o->output,
                  "model to write (atomically; .qdm, .drn or .tra; '-': standard output, with "
                  "--to qdm or drn)")
      ->required();
  cmd->add_option("--from", o->from, "format of IN: qdm | drn | prism (default: its extension)");
  cmd->add_option("--to", o->to, "format of OUT: qdm | drn | prism (default: its extension)");
  cmd->add_option("--gamma", o->gamma,
                  "the discount, exact, in (0, 1] (DRN and PRISM files hold none; qdecomp's "
                  "own exports keep it in a comment)");
  cmd->add_flag("--snap", o->snap,
                "repair rows whose probabilities miss 1 by at most --snap-tolerance (the largest "
                "is set to 1 minus the others, exactly; reported); default: refuse them");
  cmd->add_option("--snap-tolerance", o->snap_tolerance, "largest |sum - 1| --snap repairs")
      ->capture_default_str();
  cmd->add_flag("--discount-as-sink", o->discount_as_sink,
                "write the undiscounted model with the same values (probability 1 - gamma to a "
                "new terminal state), so that Storm's and PRISM's total rewards are qdecomp's "
                "values");
  cmd->add_option("--policy", o->policy,
                  "write the Markov chain this policy (.qdp) induces: one action 'pi' per "
                  "state, whose values are the policy's V_j^pi (to check them in Storm or PRISM)");
  cmd->callback([&run, o] {
    run = [o] {
      const ModelFormat from =
          o->from.empty() ? model_format_of(o->input, "IN") : parse_model_format(o->from, "--from");
      refuse_overlapping_files({{"IN", o->input}, {"--policy", o->policy}}, {{"OUT", o->output}});
      const bool to_stdout = o->output == "-";
      if (to_stdout && o->to.empty())
        throw InputError("OUT: '-' is standard output: name its format with --to qdm or --to drn");
      const ModelFormat to =
          o->to.empty() ? model_format_of(o->output, "OUT") : parse_model_format(o->to, "--to");
      if (to_stdout && to == ModelFormat::prism)
        throw InputError(
            "OUT: '-' is standard output, and PRISM's format is several files: name a .tra file");
      InterchangeReadOptions ro;
      ro.rows.snap = o->snap;
      ro.rows.snap_tolerance = o->snap_tolerance;
      ro.rows.validate();
      if (!o->gamma.empty()) ro.gamma = parse_discount(o->gamma, "--gamma");
      ArrayModelReport report;
      auto mdp = read_model_as(o->input, from, ro, &report);
      if (report.snapped_rows > 0) std::cerr << "note: " << report.text() << "\n";
      std::vector<std::string> notes;
      if (!o->policy.empty()) {
        mdp = induced_by_policy(mdp, read_policy_file(o->policy, mdp));
        notes.push_back("--policy: the chain induced by " + o->policy +
                        " (one action 'pi' per state; its values are V_j^pi)");
      }
      if (o->discount_as_sink) mdp = discount_as_sink(mdp, &notes);
      const std::string comment =
          std::string("qdecomp convert ") + to_string(from) + " " + o->input;
      if (to_stdout)
        std::cout << model_text_as(mdp, to, comment, &notes) << std::flush;
      else
        write_model_as(o->output, mdp, to, comment, &notes);
      for (const auto& n : notes) std::cerr << "note: " << n << "\n";
      return 0;
    };
  });
}

}  // namespace qdecomp::cli

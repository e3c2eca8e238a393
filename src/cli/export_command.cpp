// qdecomp export (docs/cli.md): the built-in worlds as .qdm model files, so that any tool (and
// `qdecomp solve`, `check`, the Python module) can read them. The file is exact (rationals)
// and written atomically, with the command that made it in its comment.
#include <iostream>
#include <memory>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/cli/learn_common.hpp"
#include "qdecomp/cli/racetrack_world_args.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"
#include "qdecomp/worlds/racetrack.hpp"

namespace qdecomp::cli {

namespace {
/// -o FILE (atomically) or -o - (standard output).
void write_model_or_stdout(const std::string& path, const DecomposedMdp<Rational>& mdp,
                           const std::string& comment) {
  if (path == "-") {
    write_model(std::cout, mdp, comment);
    std::cout << std::flush;
  } else {
    write_model_file(path, mdp, comment);
  }
}
}  // namespace

void add_export_command(CLI::App& app, Runner& run) {
  auto* cmd = app.add_subcommand(
      "export", "Write a built-in world as a .qdm model file (exact): dollars-euros or racetrack");
  cmd->require_subcommand(1);

  struct DeArgs {
    std::string epsilon, gamma, output;
  };
  auto de = std::make_shared<DeArgs>();
  auto* d = cmd->add_subcommand(
      "dollars-euros", "the dollars-and-euros world (paper Section 3) at (epsilon, gamma)");
  d->add_option("--epsilon", de->epsilon, "exact, in [0, 1] (default 1/10)");
  d->add_option("--gamma", de->gamma, "exact, in (0, 1) (default 9/10)");
  d->add_option("-o,--output", de->output, "model file to write (.qdm; '-': standard output)")
      ->required();
  d->callback([&run, de] {
    run = [de] {
      const DollarsEurosOptions o = dollars_euros_args(de->epsilon, de->gamma);
      write_model_or_stdout(de->output, dollars_euros_mdp(o),
                            "qdecomp export dollars-euros --epsilon " + format_rational(o.epsilon) +
                                " --gamma " + format_rational(o.gamma));
      return 0;
    };
  });

  struct RtArgs {
    RacetrackWorldArgs world;
    std::string output;
  };
  auto rt = std::make_shared<RtArgs>();
  auto* r = cmd->add_subcommand("racetrack",
                                "the racetrack (paper Section 4): a preset track and overrides");
  add_racetrack_world_options(r, rt->world);
  r->add_option("-o,--output", rt->output, "model file to write (.qdm; '-': standard output)")
      ->required();
  r->callback([&run, rt] {
    run = [rt] {
      const RacetrackOptions w = racetrack_world(rt->world);  // exit 2 before any work
      write_model_or_stdout(
          rt->output, racetrack_mdp(w),
          "qdecomp export racetrack (docs/worlds/racetrack.md); world: " + w.describe());
      return 0;
    };
  });
}

}  // namespace qdecomp::cli

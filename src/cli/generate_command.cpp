// qdecomp generate random: seeded random decomposed MDPs (src/worlds/random_mdp.hpp).
#include <fmt/format.h>

#include <memory>
#include <sstream>

#include <limits>
#include "qdecomp/cli/commands.hpp"

#include "qdecomp/cli/memory.hpp"
#include "qdecomp/cli/options.hpp"
#include "qdecomp/cli/output.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/oracle/oracle_grade.hpp"
#include "qdecomp/worlds/random_mdp.hpp"

namespace qdecomp::cli {

void add_generate_command(CLI::App& app, Runner& run) {
  auto* gen = app.add_subcommand("generate", "Generate models");
  gen->require_subcommand(1);
  auto o = std::make_shared<RandomMdpOptions>();
  auto gamma = std::make_shared<std::string>("9/10");
  auto output = std::make_shared<std::string>();
  auto* cmd =
      gen->add_subcommand("random", "A seeded random decomposed MDP with exact rational numbers");
  cmd->add_option("--states", o->states, "number of states S")
      ->transform(decimal_integer(1, std::numeric_limits<int>::max()))
      ->required();
  cmd->add_option("--actions", o->actions, "number of actions A")
      ->transform(decimal_integer(1, std::numeric_limits<int>::max()))
      ->required();
  cmd->add_option("--successors", o->successors, "distinct next states per (s, a)")
      ->transform(decimal_integer(1, std::numeric_limits<int>::max()))
      ->required();
  cmd->add_option("--components", o->components, "number of reward components")
      ->transform(decimal_integer(1, std::numeric_limits<int>::max()))
      ->required();
  cmd->add_option("--seed", o->seed, "root seed (0 .. 2^64-1)")
      ->transform(decimal_integer_of<std::uint64_t>())
      ->required()
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--gamma", *gamma, "discount in (0, 1], exact (e.g. 0.99 or 99/100)")
      ->capture_default_str();
  auto* terminals =
      cmd->add_option("--terminals", o->terminal_states,
                      "the last this many states are terminal (default 0; with --oracle-grade 1)")
          ->transform(decimal_integer(0, std::numeric_limits<int>::max()));
  auto* unavailable =
      cmd->add_option("--unavailable-every", o->unavailable_every,
                      "the last action is unavailable at the non-terminal states N-1, 2N-1, ... "
                      "(default 0: none; with --oracle-grade 3)")
          ->transform(decimal_integer(0, std::numeric_limits<int>::max()));
  cmd->add_option("-o,--output", *output, "model file to write (atomically); default stdout");
  auto grade = std::make_shared<oracle::OracleGradeOptions>();
  auto oracle_grade = std::make_shared<bool>(false);
  cmd->add_flag("--oracle-grade", *oracle_grade,
                "search the seeds from --seed for a model on which checking a learner has power "
                "(pi~ != pi*, Q~_j far from Q*_j, every state reachable; docs/oracle.md)");
  auto* differing = cmd->add_option("--min-differing-states", grade->min_differing_states,
                                    "--oracle-grade: states where pi~ != pi* (proven)")
                        ->capture_default_str();
  auto* gap =
      cmd->add_option("--min-gap", grade->min_gap_fraction,
                      "--oracle-grade: max |Q~_j - Q*_j| at least this times r_max / (1 - gamma)")
          ->capture_default_str();
  auto* attempts =
      cmd->add_option("--attempts", grade->max_attempts, "--oracle-grade: seeds to try")
          ->capture_default_str();
  auto memory_limit = std::make_shared<double>(kDefaultMemoryLimitGiB);
  add_memory_limit_option(cmd, *memory_limit);
  cmd->callback([&run, o, gamma, output, memory_limit, grade, oracle_grade, terminals, unavailable,
                 differing, gap, attempts] {
    // --oracle-grade models exercise terminal states and unavailable actions unless told not
    // to: the bugs of terminal values and of maxima over unavailable actions show only there
    if (*oracle_grade) {
      if (terminals->count() == 0) o->terminal_states = 1;
      if (unavailable->count() == 0 && o->actions >= 2) o->unavailable_every = 3;
    }
    std::string misplaced;  // a search option without the search (refused, not ignored)
    for (const CLI::Option* opt : {differing, gap, attempts})
      if (opt->count() > 0 && !*oracle_grade && misplaced.empty()) misplaced = opt->get_name();
    run = [o, gamma, output, memory_limit, grade, oracle_grade, misplaced] {
      if (!misplaced.empty()) throw InputError(misplaced + ": only with --oracle-grade");
      std::string why;
      auto g = parse_rational(*gamma, &why);
      if (!g) throw InputError("--gamma: " + why);
      o->gamma = *g;
      // Everything checked before anything is built: the options, the limits of the file
      // format (the model must read back), and the memory.
      o->validate();
      const auto limit = [](const char* opt, long long v, long long max, const char* what) {
        if (v > max)
          throw InputError(
              fmt::format("{}: {} exceeds the model format's limit of {} {}", opt, v, max, what));
      };
      limit("--states", o->states, ModelFileLimits::max_states, "states");
      limit("--actions", o->actions, ModelFileLimits::max_actions, "actions");
      limit("--components", o->components, ModelFileLimits::max_components, "components");
      limit("--states x --actions", static_cast<long long>(o->states) * o->actions,
            ModelFileLimits::max_pairs, "state-action pairs");
      check_memory("generate random",
                   estimate_generate(o->states, o->actions, o->successors, o->components),
                   *memory_limit);
      oracle::OracleGrade found;
      const auto mdp =
          *oracle_grade ? oracle::oracle_grade_random_mdp(*o, *grade, &found) : random_mdp(*o);
      std::string comment = fmt::format(
          "generated by: qdecomp generate random --states {} --actions {} --successors {} "
          "--components {} --seed {} "
          "--gamma {} --terminals {}",
          o->states, o->actions, o->successors, o->components, *oracle_grade ? found.seed : o->seed,
          format_rational(o->gamma), o->terminal_states);
      if (o->unavailable_every > 0)
        comment += fmt::format(" --unavailable-every {}", o->unavailable_every);
      if (*oracle_grade)
        comment += fmt::format(
            "\n(found by --oracle-grade --min-differing-states {} --min-gap {} from seed {})\n{}",
            grade->min_differing_states, grade->min_gap_fraction, o->seed, found.summary());
      if (output->empty() || *output == "-") {
        std::ostringstream os;
        write_model(os, mdp, comment);
        emit("", os.str());
      } else {
        write_model_file(*output, mdp, comment);
      }
      return 0;
    };
  });
}

}  // namespace qdecomp::cli

#pragma once
/// \file
/// What `qdecomp learn` and `qdecomp trace` share (docs/cli.md): the model argument
/// (a .qdm file or the built-in world `dollars-euros` with --epsilon/--gamma), and the
/// schedule options, parsed exactly and validated up front with the option's name.
///
/// Schedule specs: the one grammar of learn/schedule_text.hpp (numbers exact: 0.1, 1/10), e.g.
///   --step-size    constant:V | linear:FROM:TO:OVER[:steps|episodes] | visit-count[:C[:OMEGA]]
///   --exploration  constant:V | linear:FROM:TO:OVER[:steps|episodes] | glie[:C]
/// or the describe() spelling a trace header carries (visit_count(c=1, omega=0.7)).
#include <CLI/CLI.hpp>

#include <memory>
#include <string>
#include <vector>

#include "qdecomp/cli/memory.hpp"
#include "qdecomp/cli/options.hpp"
#include "qdecomp/learn/learner_spec.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"

namespace qdecomp::cli {

/// The options common to learn and trace, as typed: the learner's settings
/// (learn/learner_spec.hpp) and the model's.
struct LearnArgs : learn::LearnerSpec {
  std::string model;
  std::int64_t steps = 0;
  std::string epsilon, gamma;  ///< dollars-euros only; empty = the world's default
  int components = 0;          ///< expected number of components (0 = do not check)
  double memory_limit_gib = kDefaultMemoryLimitGiB;  ///< --memory-limit
};

inline void add_learn_args(CLI::App* cmd, LearnArgs& a, const std::string& step_default,
                           const std::string& exploration_default) {
  a.step_size = step_default;
  a.exploration = exploration_default;
  cmd->add_option("model", a.model, "model file (.qdm) or the built-in world 'dollars-euros'")
      ->required();
  cmd->add_option("--method", a.method, "local-q | local-sarsa | global-q | global-sarsa")
      ->required();
  cmd->add_option("--epsilon", a.epsilon,
                  "dollars-euros only: failure probability in [0, 1], exact (default 1/10)");
  cmd->add_option("--gamma", a.gamma,
                  "dollars-euros only: discount in (0, 1), exact (default 9/10)");
  cmd->add_option("--step-size", a.step_size,
                  "alpha: constant:V | linear:FROM:TO:OVER[:steps|episodes] | "
                  "visit-count[:C[:OMEGA]] (alpha = C / n(s,a)^OMEGA)")
      ->capture_default_str();
  cmd->add_option("--exploration", a.exploration,
                  "epsilon: constant:V | linear:FROM:TO:OVER[:steps|episodes] | glie[:C] "
                  "(epsilon = C / (C + n(s)))")
      ->capture_default_str();
  cmd->add_option("--initial-q", a.initial_q, "initial value of every subagent's entries, exact")
      ->capture_default_str();
  cmd->add_option("--max-episode-steps", a.max_episode_steps,
                  "time limit per episode (0 = none); a truncation bootstraps through s'")
      ->transform(decimal_integer(0, learn::kMaxSteps))
      ->capture_default_str();
  cmd->add_flag("--truncation-terminal", a.truncation_terminal,
                "treat a time-limit truncation as terminal (bootstrap 0)");
  cmd->add_option("--start-states", a.start_states,
                  "states episodes start from, drawn uniformly (names or indices, "
                  "comma-separated; default every non-terminal state)")
      ->delimiter(',');
  cmd->add_option("--components", a.components,
                  "expected number of reward components (subagents); refused if the model has "
                  "another count (0 = no check)")
      ->transform(decimal_integer_of<int>())
      ->capture_default_str();
  add_memory_limit_option(cmd, a.memory_limit_gib);
}

/// dollars-euros at (--epsilon, --gamma) (empty text: the default), checked.
inline DollarsEurosOptions dollars_euros_args(const std::string& epsilon,
                                              const std::string& gamma) {
  DollarsEurosOptions o;
  if (!epsilon.empty()) {
    o.epsilon = learn::parse_exact_number("--epsilon", epsilon);
    if (!(o.epsilon >= 0 && o.epsilon <= 1))
      throw InputError("--epsilon: must be in [0, 1], got " + format_rational(o.epsilon));
  }
  if (!gamma.empty()) {
    o.gamma = learn::parse_exact_number("--gamma", gamma);
    if (!(o.gamma > 0 && o.gamma < 1))
      throw InputError("--gamma: must be in (0, 1) (0 and 1 excluded), got " +
                       format_rational(o.gamma));
  }
  return o;
}

/// The exact model: a .qdm file, or dollars-euros at (--epsilon, --gamma). `label` gets a
/// description for the output ("dollars-euros(epsilon=1/10, gamma=9/10)" or the path).
inline DecomposedMdp<Rational> load_learn_model(const LearnArgs& a, std::string* label) {
  DecomposedMdp<Rational> m = [&] {
    if (a.model == "dollars-euros") {
      const DollarsEurosOptions o = dollars_euros_args(a.epsilon, a.gamma);
      *label = "dollars-euros(epsilon=" + format_rational(o.epsilon) +
               ", gamma=" + format_rational(o.gamma) + ")";
      return dollars_euros_mdp(o);
    }
    if (!a.epsilon.empty() || !a.gamma.empty())
      throw InputError(
          "--epsilon and --gamma are only for the built-in world dollars-euros (a "
          "model file carries its own gamma)");
    *label = a.model;
    return read_model_file(a.model);
  }();
  if (a.components < 0)
    throw InputError("--components: " + std::to_string(a.components) + " must be >= 0");
  if (a.components > 0 && a.components != m.num_components())
    throw InputError("--components: the model " + *label + " has " +
                     std::to_string(m.num_components()) + " reward components, not " +
                     std::to_string(a.components));
  return m;
}

}  // namespace qdecomp::cli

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

#include "cli/memory.hpp"
#include "cli/options.hpp"
#include "learn/learner.hpp"
#include "learn/schedule_text.hpp"
#include "mdp/error.hpp"
#include "mdp/model_io.hpp"
#include "mdp/rational.hpp"
#include "worlds/dollars_euros.hpp"

namespace qdecomp::cli {

/// The options common to learn and trace, as typed.
struct LearnArgs {
  std::string model;
  std::string method;
  std::int64_t steps = 0;
  std::string epsilon, gamma;  ///< dollars-euros only; empty = the world's default
  std::string step_size;       ///< spec; default set by the command
  std::string exploration;     ///< spec
  std::string initial_q = "0";
  std::int64_t max_episode_steps = 0;
  bool truncation_terminal = false;
  int components = 0;  ///< expected number of components (0 = do not check)
  double memory_limit_gib = kDefaultMemoryLimitGiB;  ///< --memory-limit
  std::vector<std::string> start_states;  ///< names or indices; empty = every non-terminal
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
      ->transform(decimal_integer(0, kMaxSteps))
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

/// --seed: a decimal integer in [0, 2^64 - 1] (options.hpp: no sign, no prefix, no trailing
/// characters).
inline std::uint64_t parse_seed(const std::string& text, const std::string& option = "--seed") {
  return static_cast<std::uint64_t>(
      parse_decimal_integer(option, text, 0, std::numeric_limits<std::uint64_t>::max()));
}

inline Rational parse_exact_number(const std::string& option, const std::string& text) {
  std::string why;
  auto q = parse_rational(text, &why);
  if (!q)
    throw InputError(option + ": '" + text + "' is not an exact number (" + why +
                     "); write e.g. 1/10 or 0.1");
  q->canonicalize();
  return *q;
}

template <class Scalar>
Scalar to_scalar(const Rational& q) {
  if constexpr (ScalarTraits<Scalar>::is_exact)
    return q;
  else
    return to_double_nearest(q);
}

/// The learner options (without start states), validated, each error naming its option.
template <class Scalar>
LearnerOptions<Scalar> learner_options(const LearnArgs& a) {
  LearnerOptions<Scalar> o;
  o.method = parse_method(a.method);
  o.step_size = parse_step_size<Scalar>(a.step_size, "--step-size");
  o.exploration = parse_exploration<Scalar>(a.exploration, "--exploration");
  {
    const Rational q = parse_exact_number("--initial-q", a.initial_q);
    if constexpr (!ScalarTraits<Scalar>::is_exact) {
      const std::string problem = double_conversion_problem(q);
      if (!problem.empty() && problem.rfind("underflows to a subnormal", 0) != 0)
        throw InputError("--initial-q: '" + a.initial_q + "' " + problem +
                         " (the double learner would start elsewhere)");
    }
    o.initial_q = to_scalar<Scalar>(q);
  }
  if (!(a.max_episode_steps >= 0))
    throw InputError("--max-episode-steps: " + std::to_string(a.max_episode_steps) +
                     " must be >= 0 (0 = no limit)");
  o.max_episode_steps = a.max_episode_steps;
  o.truncation_bootstraps = !a.truncation_terminal;
  o.validate();
  return o;
}

/// dollars-euros at (--epsilon, --gamma) (empty text: the default), checked.
inline DollarsEurosOptions dollars_euros_args(const std::string& epsilon,
                                              const std::string& gamma) {
  DollarsEurosOptions o;
  if (!epsilon.empty()) {
    o.epsilon = parse_exact_number("--epsilon", epsilon);
    if (!(o.epsilon >= 0 && o.epsilon <= 1))
      throw InputError("--epsilon: must be in [0, 1], got " + format_rational(o.epsilon));
  }
  if (!gamma.empty()) {
    o.gamma = parse_exact_number("--gamma", gamma);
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

/// A state by name or index (for --states and --start-states).
template <class Scalar>
int find_state(const DecomposedMdp<Scalar>& mdp, const std::string& option, const std::string& n) {
  for (int s = 0; s < mdp.num_states(); ++s)
    if (mdp.state_label(s) == n) return s;
  // an index: digits only (the one integer grammar; '+0', ' 0' and '0x1' are no indices)
  const bool digits =
      !n.empty() && std::all_of(n.begin(), n.end(), [](char c) { return c >= '0' && c <= '9'; });
  long long idx = -1;
  if (digits) {
    try {
      idx = static_cast<long long>(parse_decimal_integer(option, n, 0, mdp.num_states() - 1));
    } catch (const InputError&) {
      idx = -1;
    }
  }
  if (idx < 0) throw InputError(option + ": no state '" + n + "' in the model");
  return static_cast<int>(idx);
}

/// Sets o.start_states from --start-states and checks them against the model.
template <class Scalar>
void set_start_states(LearnerOptions<Scalar>& o, const LearnArgs& a,
                      const DecomposedMdp<Scalar>& mdp) {
  o.start_states.clear();
  for (const auto& n : a.start_states) {
    const int s = find_state(mdp, "--start-states", n);
    if (mdp.is_terminal(s)) throw InputError("--start-states: state '" + n + "' is terminal");
    o.start_states.push_back(s);
  }
}

/// One-line description of the options, for headers.
template <class Scalar>
std::string describe_options(const LearnerOptions<Scalar>& o) {
  return "step_size=" + o.step_size.describe() + " exploration=" + o.exploration.describe() +
         " initial_q=" + ScalarTraits<Scalar>::format(o.initial_q) +
         " max_episode_steps=" + std::to_string(o.max_episode_steps) +
         " truncation_bootstraps=" + (o.truncation_bootstraps ? "1" : "0");
}

}  // namespace qdecomp::cli

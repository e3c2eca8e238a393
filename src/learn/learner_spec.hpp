#pragma once
/// \file
/// A learner's settings as text, read into LearnerOptions: what the command line (`qdecomp
/// learn`, `trace`, `check-finite`, ...) and the Python module (`check_finite`) share.
///
/// Each setting is read in its one grammar: the method by parse_method, the schedules by
/// learn/schedule_text.hpp (e.g. `visit-count:1:1` or `visit_count(c=1, omega=1)`; numbers
/// exact: 0.1, 1/10), the initial value as an exact number (a double learner refuses one that
/// does not survive the conversion to double, subnormals apart), start states by name or index
/// (mdp/state_text.hpp), the seed as a decimal integer in [0, 2^64 - 1]. A refusal names the
/// setting as its caller spells it (SettingNames): `--step-size` on the command line,
/// `step_size` in Python.
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "qdecomp/learn/learner.hpp"
#include "qdecomp/learn/schedule_text.hpp"
#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/integer_text.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/mdp/scalar.hpp"
#include "qdecomp/mdp/state_text.hpp"

namespace qdecomp::learn {

/// How refusals name a setting.
enum class SettingNames { command_line, python };

/// The name of setting `field` (snake case, e.g. "step_size"): "--step-size" on the command
/// line, "step_size" in Python.
std::string setting_name(SettingNames names, std::string_view field);

/// The settings, as typed by the user.
struct LearnerSpec {
  std::string method;       ///< local-q | local-sarsa | global-q | global-sarsa
  std::string step_size;    ///< schedule text (no default here: each caller sets its own)
  std::string exploration;  ///< schedule text
  std::string initial_q = "0";
  std::int64_t max_episode_steps = 0;     ///< 0 = no limit
  bool truncation_terminal = false;       ///< a truncation bootstraps 0 instead of through s'
  std::vector<std::string> start_states;  ///< names or indices; empty = every non-terminal
  SettingNames names = SettingNames::command_line;
};

/// A seed: a decimal integer in [0, 2^64 - 1] (no sign, no prefix, no trailing characters).
std::uint64_t parse_seed(const std::string& text, const std::string& what = "--seed");

/// An exact number (a decimal or p/q), canonical; InputError naming `what` otherwise.
Rational parse_exact_number(const std::string& what, const std::string& text);

template <class Scalar>
Scalar to_scalar(const Rational& q) {
  if constexpr (ScalarTraits<Scalar>::is_exact)
    return q;
  else
    return to_double_nearest(q);
}

/// The learner options (without start states), validated, each error naming its setting.
template <class Scalar>
LearnerOptions<Scalar> learner_options(const LearnerSpec& spec) {
  const auto name = [&](std::string_view field) { return setting_name(spec.names, field); };
  LearnerOptions<Scalar> o;
  o.method = parse_method(spec.method);
  o.step_size = parse_step_size<Scalar>(spec.step_size, name("step_size"));
  o.exploration = parse_exploration<Scalar>(spec.exploration, name("exploration"));
  {
    const Rational q = parse_exact_number(name("initial_q"), spec.initial_q);
    if constexpr (!ScalarTraits<Scalar>::is_exact) {
      const std::string problem = double_conversion_problem(q);
      if (!problem.empty() && problem.rfind("underflows to a subnormal", 0) != 0)
        throw InputError(name("initial_q") + ": '" + spec.initial_q + "' " + problem +
                         " (the double learner would start elsewhere)");
    }
    o.initial_q = to_scalar<Scalar>(q);
  }
  if (!(spec.max_episode_steps >= 0))
    throw InputError(name("max_episode_steps") + ": " + std::to_string(spec.max_episode_steps) +
                     " must be >= 0 (0 = no limit)");
  o.max_episode_steps = spec.max_episode_steps;
  o.truncation_bootstraps = !spec.truncation_terminal;
  o.validate();
  return o;
}

/// Sets o.start_states from spec.start_states and checks them against the model.
template <class Scalar>
void set_start_states(LearnerOptions<Scalar>& o, const LearnerSpec& spec,
                      const DecomposedMdp<Scalar>& mdp) {
  const std::string what = setting_name(spec.names, "start_states");
  o.start_states.clear();
  for (const auto& n : spec.start_states) {
    const int s = find_state(mdp, what, n);
    if (mdp.is_terminal(s)) throw InputError(what + ": state '" + n + "' is terminal");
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

}  // namespace qdecomp::learn

#pragma once
/// \file
/// The one grammar of schedules in text (docs/learners.md, "Schedule grammar"), read by the CLI
/// options (--step-size, --exploration), the trace header (step_size=, exploration=), Python
/// and check-finite alike. Two spellings of each schedule, both exact:
///
///   step size     option form                             describe() form (trace headers)
///   constant      constant:V                              constant(V)
///   linear        linear:F:T:N[:steps|:episodes]          linear(F -> T over N steps|episodes)
///   visit count   visit-count[:C[:W]]                     visit_count(c=C, omega=W)
///
///   exploration   option form                             describe() form
///   constant      constant:V                              constant(V)
///   linear        linear:F:T:N[:steps|:episodes]          linear(F -> T over N steps|episodes)
///   glie          glie[:C]                                glie(c=C)
///
/// V, F, T, C, W are exact numbers (mdp/rational.hpp: decimals or p/q, no spaces); N is a
/// decimal integer (mdp/integer_text.hpp). Defaults: linear counts episodes, visit-count has
/// C = 1 and W = 1, glie has C = 1. The describe() form is exactly what StepSize::describe() and
/// Exploration::describe() write (single spaces where shown, none elsewhere), so every header
/// qdecomp writes reads back to the same schedule; any other text, near misses included, is
/// refused naming both forms. The result is validated (domains of learn/schedule.hpp), so in
/// exact mode visit counts need W = 1.
#include <string>
#include <string_view>

#include "qdecomp/learn/schedule.hpp"
#include "qdecomp/mdp/rational.hpp"

namespace qdecomp::learn {

/// The accepted forms, for messages and help texts.
extern const char* const kStepSizeGrammar;
extern const char* const kExplorationGrammar;

/// Parsed in exact rationals, before validation (omega as the double nearest W).
StepSize<Rational> parse_step_size_exact(std::string_view text, const std::string& what);
Exploration<Rational> parse_exploration_exact(std::string_view text, const std::string& what);

namespace detail {
/// The rational schedule `q` in Scalar (double: each number rounded to nearest), validated.
template <class Out, class In>
Out schedule_in(const In& q, const std::string& what) {
  using Scalar = decltype(Out{}.value);
  auto cv = [](const Rational& x) {
    if constexpr (ScalarTraits<Scalar>::is_exact)
      return x;
    else
      return to_double_nearest(x);
  };
  Out s;
  s.kind = static_cast<typename Out::Kind>(q.kind);
  s.value = cv(q.value);
  s.from = cv(q.from);
  s.to = cv(q.to);
  s.over = q.over;
  s.unit = q.unit;
  s.c = cv(q.c);
  if constexpr (requires { s.omega; }) s.omega = q.omega;
  s.validate(what);
  return s;
}
}  // namespace detail

/// The schedule in `Scalar` (double: each number rounded to nearest), validated; InputError
/// naming `what` (an option, a header key) on any other text or an out-of-domain value.
template <class Scalar>
StepSize<Scalar> parse_step_size(std::string_view text, const std::string& what) {
  return detail::schedule_in<StepSize<Scalar>>(parse_step_size_exact(text, what), what);
}

template <class Scalar>
Exploration<Scalar> parse_exploration(std::string_view text, const std::string& what) {
  return detail::schedule_in<Exploration<Scalar>>(parse_exploration_exact(text, what), what);
}

}  // namespace qdecomp::learn

#include "qdecomp/learn/schedule_text.hpp"

#include <optional>
#include <vector>

#include "qdecomp/mdp/integer_text.hpp"

namespace qdecomp::learn {

const char* const kStepSizeGrammar =
    "constant:V | linear:F:T:N[:steps|:episodes] | visit-count[:C[:W]], or as a trace header "
    "writes them: constant(V) | linear(F -> T over N steps|episodes) | visit_count(c=C, omega=W)";
const char* const kExplorationGrammar =
    "constant:V | linear:F:T:N[:steps|:episodes] | glie[:C], or as a trace header writes them: "
    "constant(V) | linear(F -> T over N steps|episodes) | glie(c=C)";

namespace {

std::vector<std::string> split_colons(std::string_view s) {
  std::vector<std::string> out(1);
  for (char c : s) {
    if (c == ':')
      out.emplace_back();
    else
      out.back() += c;
  }
  return out;
}

/// The text between `prefix` and a final ')', or nullopt.
std::optional<std::string> inside(std::string_view t, std::string_view prefix) {
  if (t.size() < prefix.size() + 1 || t.substr(0, prefix.size()) != prefix || t.back() != ')')
    return std::nullopt;
  return std::string(t.substr(prefix.size(), t.size() - prefix.size() - 1));
}

struct Reader {
  std::string_view text;
  const std::string& what;
  const char* grammar;
  const char* kind;  ///< "a step size", "an exploration schedule"

  InputError refuse(const std::string& why = "") const {
    return InputError(what + ": '" + abbreviated(text) + "' is not " + kind +
                      (why.empty() ? "" : " (" + why + ")") + "; accepted: " + grammar +
                      " (docs/learners.md, \"Schedule grammar\")");
  }
  Rational number(const std::string& t) const {
    std::string why;
    auto q = parse_rational(t, &why);
    if (!q)
      throw InputError(what + ": '" + abbreviated(t) + "' is not an exact number (" + why +
                       ") in '" + abbreviated(text) + "'; write e.g. 1/10 or 0.1");
    q->canonicalize();
    return *q;
  }
  std::int64_t count(const std::string& t) const {
    try {
      return static_cast<std::int64_t>(parse_decimal_integer("N", t, INT64_MIN, INT64_MAX));
    } catch (const InputError& e) {
      throw refuse(e.what());
    }
  }
  ScheduleUnit unit(const std::string& t) const {
    if (t == "steps") return ScheduleUnit::steps;
    if (t == "episodes") return ScheduleUnit::episodes;
    throw refuse("unit '" + abbreviated(t) + "': steps or episodes");
  }
  /// "F -> T over N UNIT" into (F, T, N, unit).
  template <class Schedule>
  bool linear_describe(const std::string& inner, Schedule& s) const {
    const auto arrow = inner.find(" -> "), over = inner.find(" over ");
    if (arrow == std::string::npos || over == std::string::npos || over < arrow) return false;
    const std::string rest = inner.substr(over + 6);
    const auto sp = rest.find(' ');
    if (sp == std::string::npos) return false;
    s = Schedule::linear(number(inner.substr(0, arrow)),
                         number(inner.substr(arrow + 4, over - arrow - 4)),
                         count(rest.substr(0, sp)), unit(rest.substr(sp + 1)));
    return true;
  }
  template <class Schedule>
  bool linear_option(const std::vector<std::string>& f, Schedule& s) const {
    if (f[0] != "linear" || (f.size() != 4 && f.size() != 5)) return false;
    s = Schedule::linear(number(f[1]), number(f[2]), count(f[3]),
                         f.size() == 5 ? unit(f[4]) : ScheduleUnit::episodes);
    return true;
  }
};

}  // namespace

StepSize<Rational> parse_step_size_exact(std::string_view text, const std::string& what) {
  const Reader r{text, what, kStepSizeGrammar, "a step size"};
  StepSize<Rational> s;
  if (auto v = inside(text, "constant(")) return StepSize<Rational>::constant(r.number(*v));
  if (auto l = inside(text, "linear(")) {
    if (r.linear_describe(*l, s)) return s;
    throw r.refuse();
  }
  if (auto v = inside(text, "visit_count(c=")) {
    const auto comma = v->find(", omega=");
    if (comma == std::string::npos) throw r.refuse();
    return StepSize<Rational>::visit_count(r.number(v->substr(0, comma)),
                                           to_double_nearest(r.number(v->substr(comma + 8))));
  }
  const auto f = split_colons(text);
  if (f[0] == "constant" && f.size() == 2) return StepSize<Rational>::constant(r.number(f[1]));
  if (r.linear_option(f, s)) return s;
  if (f[0] == "visit-count" && f.size() <= 3)
    return StepSize<Rational>::visit_count(f.size() >= 2 ? r.number(f[1]) : Rational(1),
                                           f.size() == 3 ? to_double_nearest(r.number(f[2])) : 1.0);
  throw r.refuse();
}

Exploration<Rational> parse_exploration_exact(std::string_view text, const std::string& what) {
  const Reader r{text, what, kExplorationGrammar, "an exploration schedule"};
  Exploration<Rational> e;
  if (auto v = inside(text, "constant(")) return Exploration<Rational>::constant(r.number(*v));
  if (auto l = inside(text, "linear(")) {
    if (r.linear_describe(*l, e)) return e;
    throw r.refuse();
  }
  if (auto v = inside(text, "glie(c=")) return Exploration<Rational>::glie(r.number(*v));
  const auto f = split_colons(text);
  if (f[0] == "constant" && f.size() == 2) return Exploration<Rational>::constant(r.number(f[1]));
  if (r.linear_option(f, e)) return e;
  if (f[0] == "glie" && f.size() <= 2)
    return Exploration<Rational>::glie(f.size() == 2 ? r.number(f[1]) : Rational(1));
  throw r.refuse();
}

}  // namespace qdecomp::learn

// Learner settings as text (learn/learner_spec.hpp).
#include "qdecomp/learn/learner_spec.hpp"

namespace qdecomp::learn {

std::string setting_name(SettingNames names, std::string_view field) {
  std::string out(field);
  if (names == SettingNames::python) return out;
  for (char& c : out)
    if (c == '_') c = '-';
  return "--" + out;
}

std::uint64_t parse_seed(const std::string& text, const std::string& what) {
  return static_cast<std::uint64_t>(
      parse_decimal_integer(what, text, 0, std::numeric_limits<std::uint64_t>::max()));
}

Rational parse_exact_number(const std::string& what, const std::string& text) {
  std::string why;
  auto q = parse_rational(text, &why);
  if (!q)
    throw InputError(what + ": '" + text + "' is not an exact number (" + why +
                     "); write e.g. 1/10 or 0.1");
  q->canonicalize();
  return *q;
}

}  // namespace qdecomp::learn

#pragma once
/// \file
/// Integer command-line options: decimal only, range-checked exactly, with limits that can
/// finish. CLI11 (2.1) converts integers with base detection, so that "010" is eight and "0x10"
/// sixteen, clamps "99999999999999999999" to the type's maximum and wraps "-1" into an unsigned
/// type. Every integer option goes through decimal_integer() instead: its text must be an
/// optional '-' (only where negative values are allowed) and decimal digits, nothing else; the
/// value, decided on the digits themselves, must lie in [min, max]; leading zeros are dropped
/// (so "010" is ten) before CLI11 sees the text. A refusal names the option and the range.
#include <CLI/CLI.hpp>

#include <cstdint>
#include <limits>
#include <string>

#include "qdecomp/learn/limits.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/integer_text.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/mdp/scalar.hpp"

namespace qdecomp::cli {

using qdecomp::Int128;
using qdecomp::parse_decimal_integer;
using qdecomp::UInt128;

/// A CLI11 transform for an integer option: decimal only, in [min, max]; passes the canonical
/// decimal text (no leading zeros) on to CLI11's conversion.
inline CLI::Validator decimal_integer(Int128 min, Int128 max) {
  return CLI::Validator(
      [min, max](std::string& text) {
        try {
          const Int128 v = parse_decimal_integer("value", text, min, max);
          std::string d;
          UInt128 u = v < 0 ? -static_cast<UInt128>(v) : v;
          do {
            d.insert(d.begin(), static_cast<char>('0' + static_cast<int>(u % 10)));
            u /= 10;
          } while (u);
          text = (v < 0 ? "-" : "") + d;
          return std::string();
        } catch (const InputError& e) {
          std::string m = e.what();
          return m.substr(std::string("value: ").size());
        }
      },
      "INT", "decimal integer");
}

/// A CLI11 transform for a real-valued option: its text must be an exact number of the model
/// file's grammar (a decimal or p/q: no hexadecimal, no spaces, no inf or nan; mdp/rational.hpp)
/// whose double does not overflow or underflow (1e-400 is refused, not read as 0); CLI11 then
/// converts the shortest decimal of that double, exactly.
inline CLI::Validator decimal_real() {
  return CLI::Validator(
      [](std::string& text) {
        std::string why;
        const auto q = parse_rational(text, &why);
        const std::string shown = text.size() > 40 ? text.substr(0, 40) + "..." : text;
        if (!q) return "'" + shown + "' is not a decimal number (" + why + ")";
        const std::string problem = double_conversion_problem(*q);
        if (!problem.empty() && problem.rfind("underflows to a subnormal", 0) != 0)
          return "'" + shown + "' " + problem;
        text = ScalarTraits<double>::format(to_double_nearest(*q));
        return std::string();
      },
      "", "decimal number");
}

/// Every real-valued option of `app` and its subcommands (CLI11's type FLOAT) gets
/// decimal_real(): one reader for the lexical kind "number" on the command line.
inline void harden_real_options(CLI::App& app) {
  for (CLI::Option* opt : app.get_options())
    if (opt->get_type_name().rfind("FLOAT", 0) == 0) opt->transform(decimal_real());
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
    harden_real_options(*sub);
}

/// The range of an integer type, for decimal_integer.
template <class T>
inline CLI::Validator decimal_integer_of() {
  return decimal_integer(std::numeric_limits<T>::min(), std::numeric_limits<T>::max());
}

}  // namespace qdecomp::cli

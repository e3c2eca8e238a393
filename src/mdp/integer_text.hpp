#pragma once
/// \file
/// The one reader of decimal integers in text that a person writes (options, trace headers and
/// step lines, schedule specs): an optional '-' and decimal digits, nothing else (no '+', no
/// spaces, no prefix such as 0x, no trailing characters); leading zeros are dropped ("010" is
/// ten); the value, decided on the digits themselves, must lie in [min, max]. A refusal names
/// `what` and the range. The bounds are int128 so that the whole uint64 range (seeds) is
/// covered.
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "qdecomp/mdp/error.hpp"

namespace qdecomp {

__extension__ using Int128 = __int128;
__extension__ using UInt128 = unsigned __int128;

/// The value of `text` as a decimal integer in [min, max] (the grammar above), or nullopt: for
/// readers that say themselves what is wrong (run files, tables).
inline std::optional<Int128> decimal_integer_value(std::string_view text, Int128 min, Int128 max) {
  std::size_t i = 0;
  const bool negative = !text.empty() && text[0] == '-';
  if (negative) i = 1;
  if (i == text.size()) return std::nullopt;
  for (std::size_t k = i; k < text.size(); ++k)
    if (text[k] < '0' || text[k] > '9') return std::nullopt;
  while (i + 1 < text.size() && text[i] == '0') ++i;  // leading zeros: "010" is ten
  if (text.size() - i > 38) return std::nullopt;
  UInt128 u = 0;
  for (std::size_t k = i; k < text.size(); ++k) u = u * 10 + static_cast<unsigned>(text[k] - '0');
  const Int128 v = negative ? -static_cast<Int128>(u) : static_cast<Int128>(u);
  if (v < min || v > max) return std::nullopt;
  return v;
}

/// The value of `text` as a decimal integer in [min, max], or an InputError naming `what`.
inline Int128 parse_decimal_integer(const std::string& what, const std::string& text, Int128 min,
                                    Int128 max) {
  const auto show = [](Int128 x) {
    if (x == 0) return std::string("0");
    const bool neg = x < 0;
    UInt128 u = neg ? -static_cast<UInt128>(x) : x;
    std::string d;
    for (; u; u /= 10) d.insert(d.begin(), static_cast<char>('0' + static_cast<int>(u % 10)));
    return (neg ? "-" : "") + d;
  };
  const std::string shown = text.size() > 40 ? text.substr(0, 40) + "..." : text;
  const std::string range = "[" + show(min) + ", " + show(max) + "]";
  const auto refuse = [&](const std::string& why) -> InputError {
    return InputError(what + ": '" + shown + "' " + why + " (a decimal integer in " + range +
                      " is expected)");
  };
  if (const auto v = decimal_integer_value(text, min, max)) return *v;
  // why not: no digits, a byte that is not one, or out of range
  const std::size_t first = !text.empty() && text[0] == '-' ? 1 : 0;
  if (first == text.size()) throw refuse("is not a number");
  for (std::size_t k = first; k < text.size(); ++k)
    if (text[k] < '0' || text[k] > '9') throw refuse("is not a decimal integer");
  throw refuse("is out of range");
}

}  // namespace qdecomp

#pragma once
/// \file
/// Exact rationals (GMP `mpq_class`) and their exact text form.
///
/// Grammar accepted by `parse_rational` (no surrounding spaces):
///   rational := integer | decimal | integer "/" digits
///   integer  := ["+"|"-"] digits
///   decimal  := ["+"|"-"] (digits ["." digits*] | "." digits) [("e"|"E") ["+"|"-"] digits]
/// A decimal is read as the exact fraction it denotes (0.1 is 1/10, not the double nearest 0.1),
/// so sums of probabilities can be checked exactly, independent of the order of the entries.
/// Denominators must be positive; `inf`, `nan`, hexadecimal and empty strings are rejected.
#include <gmpxx.h>

#include <optional>
#include <string>
#include <string_view>

namespace qdecomp {

using Rational = mpq_class;

/// Parses `text` exactly. On failure returns nullopt and, if `why` is non-null, a reason.
std::optional<Rational> parse_rational(std::string_view text, std::string* why = nullptr);

/// Canonical text: "p" for integers, otherwise "p/q" in lowest terms with q > 0.
std::string format_rational(const Rational& value);

/// The double nearest to `value` (round to nearest, ties to even), unlike mpq_get_d which
/// truncates. Relative error at most 2^-53 for normal results.
double to_double_nearest(const Rational& value);

/// The exact rational value of a finite double.
Rational from_double_exact(double value);

/// `text` for a message: unchanged up to 40 characters, else its first 24 and last 8
/// characters around "..." and the length, so that a 10-million-digit number gives a short
/// line: "12345678901234567890123...45678901 (10000000 characters)".
std::string abbreviated(std::string_view text);

/// How converting `value` to double would change it beyond rounding, or empty: "overflows
/// double", "underflows double (a non-zero number would become 0)", "underflows to a subnormal
/// double". Cheap when |value| is far from both limits (decided from the sizes of numerator
/// and denominator), exact otherwise.
std::string double_conversion_problem(const Rational& value);

}  // namespace qdecomp

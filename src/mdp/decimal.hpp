#pragma once
/// \file
/// Plain decimals read fast and exactly, for the readers that build double models without
/// rationals (model_io.hpp's read_model_file_double, array_model.hpp's doubles): a token of the
/// file grammar's decimal form split into an integer mantissa and a power of ten, a fixed-point
/// form at scale 10^-19 for probabilities (so that row sums are exact in 128-bit integers), and
/// whether the decimal is a double exactly. Anything these cannot decide goes to the exact
/// (GMP) path of the caller.
#include <cstdint>
#include <string_view>

namespace qdecomp {

__extension__ typedef unsigned __int128 Uint128;  // GCC and clang; exact fixed-point sums

/// |value| = mant x 10^exp10, with its sign.
struct DecimalParts {
  bool negative = false;
  std::uint64_t mant = 0;
  int exp10 = 0;
};
/// False unless `t` is a plain decimal (["+"|"-"] digits ["." digits] | "." digits, optional
/// exponent of at most 100000) with at most 19 significant digits.
bool split_decimal(std::string_view t, DecimalParts& d);

/// 10^19: the fixed-point scale of probabilities.
inline constexpr std::uint64_t kFixedOne = 10000000000000000000ULL;
/// A probability p = fixed / 10^19 in (0, 1] exactly, or false (negative, zero, more than 19
/// decimal places, above 1).
bool fixed_probability(const DecimalParts& d, std::uint64_t& fixed);

/// Whether mant x 10^exp10 is a double exactly: decided from the digits (a decimal is dyadic
/// iff 5^k divides its mantissa), or `unknown` when that is not enough.
enum class Exactness { exact, inexact, unknown };
Exactness decimal_exactness(const DecimalParts& d);

}  // namespace qdecomp

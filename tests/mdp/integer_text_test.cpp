// The one grammar of integers (mdp/integer_text.hpp): an optional '-' and decimal digits,
// nothing else; the range decided on the digits. Expected values written out by hand.
#include <catch2/catch.hpp>

#include <cstdint>
#include <limits>

#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/integer_text.hpp"

using namespace qdecomp;

TEST_CASE("integers: one grammar - value or nothing", "[mdp][integers]") {
  const Int128 lo = -1000, hi = 1000;
  CHECK(decimal_integer_value("0", lo, hi) == Int128(0));
  CHECK(decimal_integer_value("-0", lo, hi) == Int128(0));
  CHECK(decimal_integer_value("010", lo, hi) == Int128(10));  // decimal, not octal
  CHECK(decimal_integer_value("-1000", lo, hi) == Int128(-1000));
  CHECK(decimal_integer_value("1000", lo, hi) == Int128(1000));
  for (const char* bad :
       {"", "-", "+1", " 1", "1 ", "0x10", "1e3", "1.0", "1001", "-1001", "--1", "1-", "\xd9\xa1"})
    CHECK_FALSE(decimal_integer_value(bad, lo, hi));
  // the whole uint64 range (seeds), decided on the digits: no wrap-around
  const Int128 u64 = std::numeric_limits<std::uint64_t>::max();
  CHECK(decimal_integer_value("18446744073709551615", 0, u64) == u64);
  CHECK_FALSE(decimal_integer_value("18446744073709551616", 0, u64));
  CHECK_FALSE(decimal_integer_value("340282366920938463463374607431768211457", 0, u64));
  CHECK(decimal_integer_value("0000000000000000000000000000000000000000000042", 0, u64) ==
        Int128(42));
}

TEST_CASE("integers: the refusal names the field - the text and the range", "[mdp][integers]") {
  CHECK(parse_decimal_integer("--seeds", "12", 1, 100) == 12);
  CHECK_THROWS_WITH(parse_decimal_integer("--seeds", "+12", 1, 100),
                    "--seeds: '+12' is not a decimal integer (a decimal integer in [1, 100] is "
                    "expected)");
  CHECK_THROWS_WITH(parse_decimal_integer("--seeds", "-", 1, 100),
                    "--seeds: '-' is not a number (a decimal integer in [1, 100] is expected)");
  CHECK_THROWS_WITH(parse_decimal_integer("--seeds", "101", 1, 100),
                    "--seeds: '101' is out of range (a decimal integer in [1, 100] is expected)");
  CHECK_THROWS_AS(parse_decimal_integer("x", "0", 1, 100), InputError);
}

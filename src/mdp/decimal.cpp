#include "qdecomp/mdp/decimal.hpp"

namespace qdecomp {

bool split_decimal(std::string_view t, DecimalParts& d) {
  std::size_t i = 0;
  if (i < t.size() && (t[i] == '+' || t[i] == '-')) d.negative = t[i++] == '-';
  int digits = 0, frac = 0, sig = 0;
  bool dot = false;
  d.mant = 0;
  for (; i < t.size(); ++i) {
    const char c = t[i];
    if (c == '.') {
      if (dot) return false;
      dot = true;
      continue;
    }
    if (c < '0' || c > '9') break;
    ++digits;
    if (dot) ++frac;
    if (sig > 0 || c != '0') {
      if (++sig > 19) return false;
      d.mant = d.mant * 10 + static_cast<std::uint64_t>(c - '0');
    }
  }
  if (digits == 0) return false;
  long long e = 0;
  if (i < t.size() && (t[i] == 'e' || t[i] == 'E')) {
    ++i;
    bool eneg = false;
    if (i < t.size() && (t[i] == '+' || t[i] == '-')) eneg = t[i++] == '-';
    const std::size_t start = i;
    for (; i < t.size() && t[i] >= '0' && t[i] <= '9'; ++i) {
      e = e * 10 + (t[i] - '0');
      if (e > 100000) return false;
    }
    if (i == start) return false;
    if (eneg) e = -e;
  }
  if (i != t.size()) return false;
  d.exp10 = static_cast<int>(e) - frac;
  return true;
}

bool fixed_probability(const DecimalParts& d, std::uint64_t& fixed) {
  if (d.negative || d.mant == 0 || d.exp10 > 0 || d.exp10 < -19) return false;
  Uint128 f = d.mant;
  for (int k = 0; k < 19 + d.exp10; ++k) f *= 10;
  if (f > kFixedOne) return false;
  fixed = static_cast<std::uint64_t>(f);
  return true;
}

Exactness decimal_exactness(const DecimalParts& d) {
  if (d.mant == 0) return Exactness::exact;
  constexpr std::uint64_t kTwo53 = std::uint64_t{1} << 53;
  if (d.exp10 >= 0) {
    Uint128 v = d.mant;
    for (int k = 0; k < d.exp10; ++k) {
      v *= 10;
      if (v > kTwo53) return Exactness::unknown;
    }
    return v <= kTwo53 ? Exactness::exact : Exactness::unknown;
  }
  // mant / 10^k is dyadic iff 5^k divides mant
  std::uint64_t q = d.mant;
  for (int k = 0; k < -d.exp10; ++k) {
    if (q % 5 != 0) return Exactness::inexact;
    q /= 5;
  }
  return q <= kTwo53 && -d.exp10 < 1000 ? Exactness::exact : Exactness::unknown;
}

}  // namespace qdecomp

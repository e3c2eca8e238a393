#include "qdecomp/mdp/rational.hpp"

#include <cfloat>

#include <cmath>
#include <stdexcept>

namespace qdecomp {
namespace {

bool is_digit(char c) {
  return c >= '0' && c <= '9';
}

bool all_digits(std::string_view s) {
  if (s.empty()) return false;
  for (char c : s)
    if (!is_digit(c)) return false;
  return true;
}

std::optional<Rational> fail(std::string* why, std::string reason) {
  if (why) *why = std::move(reason);
  return std::nullopt;
}

// Exponents beyond this are refused: 10^100000 is already a 40 kB integer, and a hostile
// file must not make us allocate gigabytes.
constexpr long kMaxExponent = 4096;

}  // namespace

std::optional<Rational> parse_rational(std::string_view text, std::string* why) {
  if (text.empty()) return fail(why, "empty number");
  bool negative = false;
  std::string_view body = text;
  if (body.front() == '+' || body.front() == '-') {
    negative = body.front() == '-';
    body.remove_prefix(1);
  }
  if (body.empty()) return fail(why, "sign without digits");
  if (auto slash = body.find('/'); slash != std::string_view::npos) {
    std::string_view num = body.substr(0, slash), den = body.substr(slash + 1);
    if (!all_digits(num) || !all_digits(den))
      return fail(why, "fraction must be digits/digits, got '" + abbreviated(text) + "'");
    mpz_class n(std::string(num), 10), d(std::string(den), 10);
    if (d == 0) return fail(why, "zero denominator in '" + abbreviated(text) + "'");
    Rational q(n, d);
    q.canonicalize();
    if (negative) q = -q;
    return q;
  }
  // decimal with optional exponent
  std::string_view mantissa = body, exponent;
  if (auto e = body.find_first_of("eE"); e != std::string_view::npos) {
    mantissa = body.substr(0, e);
    exponent = body.substr(e + 1);
    if (exponent.empty())
      return fail(why, "exponent without digits in '" + abbreviated(text) + "'");
  }
  std::string_view int_part = mantissa, frac_part;
  if (auto dot = mantissa.find('.'); dot != std::string_view::npos) {
    int_part = mantissa.substr(0, dot);
    frac_part = mantissa.substr(dot + 1);
  }
  if (int_part.empty() && frac_part.empty())
    return fail(why, "not a number: '" + abbreviated(text) + "'");
  if ((!int_part.empty() && !all_digits(int_part)) ||
      (!frac_part.empty() && !all_digits(frac_part)))
    return fail(why, "not a number: '" + abbreviated(text) + "'");
  long exp10 = 0;
  if (!exponent.empty()) {
    bool eneg = false;
    std::string_view ed = exponent;
    if (ed.front() == '+' || ed.front() == '-') {
      eneg = ed.front() == '-';
      ed.remove_prefix(1);
    }
    if (!all_digits(ed) || ed.size() > 6)
      return fail(why, "bad exponent in '" + abbreviated(text) + "'");
    exp10 = std::stol(std::string(ed));
    if (eneg) exp10 = -exp10;
  }
  exp10 -= static_cast<long>(frac_part.size());
  if (exp10 > kMaxExponent || exp10 < -kMaxExponent - 1000)
    return fail(why, "exponent out of range in '" + abbreviated(text) + "'");
  std::string digits = std::string(int_part) + std::string(frac_part);
  mpz_class n(digits.empty() ? "0" : digits, 10);
  mpz_class p;
  mpz_ui_pow_ui(p.get_mpz_t(), 10, static_cast<unsigned long>(exp10 < 0 ? -exp10 : exp10));
  Rational q = exp10 < 0 ? Rational(n, p) : Rational(n * p);
  q.canonicalize();
  if (negative) q = -q;
  return q;
}

std::string format_rational(const Rational& value) {
  if (value.get_den() == 1) return value.get_num().get_str(10);
  return value.get_num().get_str(10) + "/" + value.get_den().get_str(10);
}

double to_double_nearest(const Rational& value) {
  double t = value.get_d();  // truncated toward zero: |t| <= |value| < |next(t)|
  if (!std::isfinite(t)) return t;
  double away = std::nextafter(t, value >= 0 ? HUGE_VAL : -HUGE_VAL);
  if (!std::isfinite(away)) return t;
  Rational lo = from_double_exact(t), hi = from_double_exact(away);
  Rational dlo = abs(value - lo), dhi = abs(hi - value);
  if (dlo < dhi) return t;
  if (dhi < dlo) return away;
  // tie: even mantissa
  int e;
  double m = std::frexp(t, &e);
  double scaled = std::ldexp(m, 53);
  return std::fmod(scaled, 2.0) == 0.0 ? t : away;
}

Rational from_double_exact(double value) {
  if (!std::isfinite(value)) throw std::invalid_argument("from_double_exact: value not finite");
  Rational q(value);  // mpq_set_d is exact
  return q;
}

std::string abbreviated(std::string_view text) {
  if (text.size() <= 40) return std::string(text);
  return std::string(text.substr(0, 24)) + "..." + std::string(text.substr(text.size() - 8)) +
         " (" + std::to_string(text.size()) + " characters)";
}

std::string double_conversion_problem(const Rational& value) {
  if (value == 0) return {};
  // log2 |value| lies within 1 of bits(num) - bits(den): far from +-1000, nothing to decide
  const long bits = static_cast<long>(mpz_sizeinbase(value.get_num_mpz_t(), 2)) -
                    static_cast<long>(mpz_sizeinbase(value.get_den_mpz_t(), 2));
  if (bits > -1000 && bits < 1000) return {};
  const double d = to_double_nearest(value);
  if (!std::isfinite(d)) return "overflows double";
  if (d == 0) return "underflows double (a non-zero number would become 0)";
  if (std::abs(d) < DBL_MIN) return "underflows to a subnormal double (precision lost)";
  return {};
}

}  // namespace qdecomp

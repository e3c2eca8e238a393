#pragma once
/// \file
/// Shared machinery of the dollars-and-euros proofs (proofs/dollars_euros_*.cpp): the
/// symbols eps and gamma, exact identity checks, and a sound sign certificate for rational
/// functions of (eps, gamma) on the domain D = {eps in [0, 1], gamma in (0, 1)}.
///
/// Sign certificate. A rational function is normalised, its numerator and denominator are
/// factored over Q (GiNaC::factor) and the sign of every factor is certified on D:
///  * a numeric factor has its own sign;
///  * a factor raised to an even power is >= 0;
///  * a factor f that is multilinear in (eps, gamma) (degree <= 1 in each) attains its extrema
///    over the closed box [0,1]^2 at the four corners (f is affine in each variable separately).
///    So: all corner values >= 0  =>  f >= 0 on the box, hence on D. Moreover, if f is not
///    identically zero, f > 0 on the open square (if f(p) = 0 at an interior p, then f, affine
///    along every axis-parallel segment through p and >= 0 at its ends, vanishes on it, and
///    repeating the argument f = 0 everywhere), and on the edges eps = 0 and eps = 1 (which
///    belong to D with gamma in (0,1)) f is affine in gamma, so f > 0 there unless both
///    corner values of that edge are 0. This gives "f > 0 on D" exactly.
///    The same applied to -f gives "<= 0" / "< 0".
///  * anything else is "unknown" and makes the certificate fail (never guessed).
#include <ginac/ginac.h>

#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "qdecomp/analytic/dollars_euros.hpp"

namespace qdecomp::proofs {

using GiNaC::ex;
using GiNaC::numeric;

inline const GiNaC::realsymbol& eps() {
  static const GiNaC::realsymbol s("eps");
  return s;
}
inline const GiNaC::realsymbol& gam() {
  static const GiNaC::realsymbol s("gamma");
  return s;
}

inline std::string show(const ex& e) {
  std::ostringstream os;
  os << e;
  return os.str();
}

/// normal(a - b) == 0: a and b are the same rational function.
inline bool same(const ex& a, const ex& b) {
  return (a - b).normal().is_zero();
}

/// The paper's parameters with symbolic eps, gamma and the paper's (exact) rewards.
inline analytic::dollars_euros::DollarsEurosParams<ex> symbolic_params() {
  analytic::dollars_euros::DollarsEurosParams<ex> p{eps(), gam()};
  return p;
}

enum class Sign { Positive, Nonnegative, Negative, Nonpositive, Zero, Unknown };

inline const char* sign_name(Sign s) {
  switch (s) {
    case Sign::Positive:
      return "> 0";
    case Sign::Nonnegative:
      return ">= 0";
    case Sign::Negative:
      return "< 0";
    case Sign::Nonpositive:
      return "<= 0";
    case Sign::Zero:
      return "= 0";
    case Sign::Unknown:
      return "unknown";
  }
  return "?";
}

/// Sign of a polynomial factor on D by the multilinear corner argument (see file comment).
inline Sign multilinear_sign(const ex& f_in) {
  const ex f = f_in.expand();
  if (!f.is_polynomial(GiNaC::lst{eps(), gam()})) return Sign::Unknown;
  if (f.degree(eps()) > 1 || f.degree(gam()) > 1) return Sign::Unknown;
  numeric c[2][2];
  for (int i = 0; i < 2; ++i)
    for (int k = 0; k < 2; ++k) {
      const ex v = f.subs(GiNaC::lst{eps() == i, gam() == k});
      if (!GiNaC::is_a<numeric>(v) || !GiNaC::ex_to<numeric>(v).is_rational()) return Sign::Unknown;
      c[i][k] = GiNaC::ex_to<numeric>(v);
    }
  if (f.is_zero()) return Sign::Zero;
  auto classify = [&](int s) -> Sign {  // s = +1: test f >= 0; s = -1: test f <= 0
    for (auto& row : c)
      for (auto& v : row)
        if ((numeric(s) * v).is_negative()) return Sign::Unknown;
    const bool edge0 = (c[0][0].is_zero() && c[0][1].is_zero());
    const bool edge1 = (c[1][0].is_zero() && c[1][1].is_zero());
    if (!edge0 && !edge1) return s > 0 ? Sign::Positive : Sign::Negative;
    return s > 0 ? Sign::Nonnegative : Sign::Nonpositive;
  };
  Sign s = classify(+1);
  if (s == Sign::Unknown) s = classify(-1);
  return s;
}

struct SignCertificate {
  Sign sign = Sign::Unknown;
  std::string explanation;  // factor-by-factor
};

inline void combine(int& parity, bool& strict, bool& ok, Sign s) {
  switch (s) {
    case Sign::Positive:
      break;
    case Sign::Nonnegative:
      strict = false;
      break;
    case Sign::Negative:
      parity = -parity;
      break;
    case Sign::Nonpositive:
      parity = -parity;
      strict = false;
      break;
    default:
      ok = false;
  }
}

/// Certified sign of a rational function of (eps, gamma) on D. Denominator factors must be
/// strictly signed on D (no poles), else the result is Unknown.
inline SignCertificate certify_sign(const ex& e) {
  SignCertificate out;
  const ex nd = e.normal().numer_denom();
  const ex num = nd.op(0), den = nd.op(1);
  if (num.is_zero()) {
    out.sign = Sign::Zero;
    out.explanation = "identically 0";
    return out;
  }
  int parity = 1;
  bool strict = true, ok = true;
  std::ostringstream why;
  auto visit = [&](const ex& poly, bool is_den) {
    const ex fac = GiNaC::factor(poly);
    std::vector<ex> parts;
    if (GiNaC::is_a<GiNaC::mul>(fac))
      for (std::size_t i = 0; i < fac.nops(); ++i) parts.push_back(fac.op(i));
    else
      parts.push_back(fac);
    for (const ex& part : parts) {
      ex base = part;
      long exponent = 1;
      if (GiNaC::is_a<GiNaC::power>(part) && GiNaC::is_a<numeric>(part.op(1)) &&
          GiNaC::ex_to<numeric>(part.op(1)).is_pos_integer()) {
        base = part.op(0);
        exponent = GiNaC::ex_to<numeric>(part.op(1)).to_long();
      }
      Sign s;
      if (GiNaC::is_a<numeric>(base)) {
        const numeric n = GiNaC::ex_to<numeric>(base);
        s = n.is_positive() ? Sign::Positive : n.is_negative() ? Sign::Negative : Sign::Zero;
      } else {
        s = multilinear_sign(base);
      }
      if (exponent % 2 == 0 && s != Sign::Unknown) {
        s = (s == Sign::Positive || s == Sign::Negative) ? Sign::Positive : Sign::Nonnegative;
      } else if (exponent % 2 == 0 && s == Sign::Unknown) {
        s = Sign::Nonnegative;
      }
      why << "  " << (is_den ? "denominator" : "numerator") << " factor (" << base << ")";
      if (exponent != 1) why << "^" << exponent;
      why << " " << sign_name(s) << " on D\n";
      if (is_den && !(s == Sign::Positive || s == Sign::Negative)) ok = false;
      combine(parity, strict, ok, s);
    }
  };
  visit(num, false);
  visit(den, true);
  out.explanation = why.str();
  if (!ok) return out;
  out.sign = parity > 0 ? (strict ? Sign::Positive : Sign::Nonnegative)
                        : (strict ? Sign::Negative : Sign::Nonpositive);
  return out;
}

/// Whether a certified sign implies ">= 0 on D".
inline bool implies_nonneg(Sign s) {
  return s == Sign::Positive || s == Sign::Nonnegative || s == Sign::Zero;
}

/// A running tally for a proof program: prints PASS/FAIL lines, main returns failures() != 0.
class Report {
 public:
  void check(bool ok, const std::string& what, const std::string& detail = "") {
    std::cout << (ok ? "PASS  " : "FAIL  ") << what << "\n";
    if (!detail.empty()) std::cout << detail;
    if (!ok) ++failures_;
    ++checks_;
  }
  int failures() const { return failures_; }
  int finish(const char* name) const {
    std::cout << "\n" << name << ": " << checks_ << " checks, " << failures_ << " failed\n";
    return failures_ == 0 ? 0 : 1;
  }

 private:
  int failures_ = 0, checks_ = 0;
};

}  // namespace qdecomp::proofs

#include "qdecomp/solvers/certificate.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <nlohmann/json.hpp>

#include "qdecomp/mdp/rational.hpp"

namespace qdecomp {

const char* to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::converged:
      return "converged";
    case SolveStatus::max_iterations:
      return "max-iterations";
    case SolveStatus::singular:
      return "singular";
    case SolveStatus::improper_policy:
      return "improper-policy";
    case SolveStatus::too_large:
      return "too-large";
    case SolveStatus::not_converged:
      return "not-converged";
    case SolveStatus::not_proven:
      return "not-proven";
    case SolveStatus::unbounded:
      return "unbounded";
    case SolveStatus::overflow:
      return "overflow";
  }
  return "?";
}

const char* to_string(Accuracy a) {
  switch (a) {
    case Accuracy::exact:
      return "exact";
    case Accuracy::certified_bound:
      return "certified-bound";
    case Accuracy::estimated:
      return "estimated";
    case Accuracy::none:
      return "none";
  }
  return "?";
}

std::string format_bound(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  if (x == 0) return "0";
  // Three significant digits D.DD x 10^E, rounded toward +infinity: print "%.2e" (to nearest)
  // and add one unit in the last digit if the printed decimal is below x. The printed decimal
  // is >= x if its nearest double is > x (rounding is monotone and x is a double); if that
  // double equals x, compare exactly (1 prints as "1", not "1.01").
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.2e", x);
  const bool negative = buf[0] == '-';
  const char* m = buf + (negative ? 1 : 0);
  int mant = (m[0] - '0') * 100 + (m[2] - '0') * 10 + (m[3] - '0');
  int exp = std::atoi(m + 5);
  const double near = std::strtod(buf, nullptr);
  if (near < x || (near == x && *parse_rational(buf) < from_double_exact(x))) {
    mant += negative ? -1 : 1;  // toward +infinity
    if (mant == 1000) {
      mant = 100;
      ++exp;
    } else if (mant == 99) {  // only for negative x: -1.00e+k + 0.01e+k = -9.99e+(k-1)
      mant = 999;
      --exp;
    }
  }
  // "%.3g" style from the digits themselves (a round trip through double could round the
  // decimal down again, e.g. among subnormals): fixed notation for -4 <= E < 3, else
  // scientific; trailing zeros dropped.
  std::string digits = std::to_string(mant);  // three digits
  std::string out = negative ? "-" : "";
  if (exp >= -4 && exp < 3) {
    std::string fixed;
    if (exp >= 0) {
      fixed = digits.substr(0, exp + 1) + "." + digits.substr(exp + 1);
    } else {
      fixed = "0." + std::string(-exp - 1, '0') + digits;
    }
    while (fixed.back() == '0') fixed.pop_back();
    if (fixed.back() == '.') fixed.pop_back();
    return out + fixed;
  }
  std::string frac = digits.substr(1);
  while (!frac.empty() && frac.back() == '0') frac.pop_back();
  char e[16];
  std::snprintf(e, sizeof e, "e%c%02d", exp < 0 ? '-' : '+', std::abs(exp));
  return out + digits.substr(0, 1) + (frac.empty() ? "" : "." + frac) + e;
}

namespace {
std::string shortest(double x) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  return std::string(buf, r.ptr);
}
}  // namespace

std::optional<Certificate> overflow_check(const std::vector<double>& v,
                                          const std::vector<double>& q, const std::string& method) {
  double vmax = 0;
  bool finite = true;  // apart from vmax: std::max(vmax, NaN) would keep vmax
  for (const auto* values : {&v, &q})
    for (double x : *values) {
      finite = finite && std::isfinite(x);
      vmax = std::max(vmax, std::abs(x));
    }
  if (finite && vmax <= kMaxDoubleMagnitude) return std::nullopt;
  Certificate c =
      overflow_certificate(finite ? "|V| reaches " + format_bound(vmax) : "|V| is not finite");
  c.method = method;
  return c;
}

void require_tolerance(Certificate& c, double tolerance, const std::string& advice) {
  if (!c.has_values() || c.accuracy == Accuracy::exact) return;
  if (c.accuracy == Accuracy::certified_bound && c.bound <= tolerance) return;
  const std::string reached =
      c.accuracy == Accuracy::certified_bound
          ? "certified bound " + format_bound(c.bound) +
                " does not reach the requested tolerance " + shortest(tolerance)
          : "no bound proven (accuracy estimated) for the requested tolerance " +
                shortest(tolerance);
  if (c.status == SolveStatus::converged) c.status = SolveStatus::not_converged;
  if (c.message.find(reached) == std::string::npos)
    c.message = reached + (advice.empty() ? "" : "; to reach it: " + advice) +
                (c.message.empty() ? "" : "; " + c.message);
}

nlohmann::json to_json(const Certificate& c) {
  struct Visit {
    nlohmann::json& j;
    void operator()(const char* name, const std::string& v) const { j[name] = v; }
    void operator()(const char* name, long v) const { j[name] = v; }
    void operator()(const char* name, bool v) const { j[name] = v; }
    void operator()(const char* name, BoundField v) const {
      j[name] = std::isfinite(v.value) ? nlohmann::json(v.value) : nlohmann::json("inf");
    }
    void operator()(const char* name, NumberField v) const {
      j[name] = std::isfinite(v.value) ? nlohmann::json(v.value) : nlohmann::json(nullptr);
    }
    void operator()(const char* name, const std::vector<int>& v) const { j[name] = v; }
  };
  nlohmann::json j = nlohmann::json::object();
  visit_fields(c, Visit{j});
  return j;
}

std::string brief_report(const Certificate& c) {
  std::string d = std::string(to_string(c.status)) + ", " + to_string(c.accuracy);
  if (c.accuracy != Accuracy::exact) {
    d += ", bound " + format_bound(c.bound);
    if (std::isfinite(c.residual)) d += ", residual " + format_bound(c.residual);
  }
  d += ", " + std::to_string(c.iterations) + " iterations, method " + c.method;
  return d;
}

std::string full_report(const Certificate& c) {
  std::string d = std::string(to_string(c.status)) + ", " + to_string(c.accuracy);
  if (c.accuracy == Accuracy::certified_bound)
    d += ", bound " + format_bound(c.bound);
  else if (c.accuracy == Accuracy::estimated)
    d += std::isfinite(c.bound) ? ", no proven bound (estimate " + format_bound(c.bound) + ")"
                                : ", no proven bound";
  if (std::isfinite(c.residual) && c.accuracy != Accuracy::exact)
    d += ", residual " + format_bound(c.residual);
  d += ", " + std::to_string(c.iterations) + " iterations, " + c.method;
  if (c.worst_state >= 0 && c.accuracy != Accuracy::exact)
    d += ", worst state " + std::to_string(c.worst_state);
  if (!c.improper_states.empty()) {
    d += c.status == SolveStatus::unbounded ? ", +infinity at states" : ", improper at states";
    for (std::size_t i = 0; i < c.improper_states.size() && i < 10; ++i)
      d += " " + std::to_string(c.improper_states[i]);
    if (c.improper_states.size() > 10) d += " ...";
  }
  if (!c.message.empty()) d += "\n    note: " + c.message;
  return d;
}

}  // namespace qdecomp

#pragma once
/// \file
/// Every solver result carries a Certificate: what was computed, how well, and how we know.
/// Modelled on Ceres' Solver::Summary and PRISM's result accuracy levels. A solver never
/// reports an accuracy it does not have; non-convergence is a status, not an exception.
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "qdecomp/mdp/option_names.hpp"
#include "qdecomp/mdp/scalar.hpp"

namespace qdecomp {

enum class SolveStatus {
  converged,        ///< values are reported with the stated accuracy
  max_iterations,   ///< iteration limit reached before the target bound
  singular,         ///< the linear system could not be solved
  improper_policy,  ///< gamma = 1 and termination is not certain from some state: no values
  too_large,        ///< exact (rational) method refused: model larger than the configured limit
  /// values computed, but their certified bound does not reach the requested tolerance (or no
  /// bound was proven): the message says what was reached and what to do
  not_converged,
  /// values computed (even exactly), but not proven to answer the question asked: gamma = 1 and
  /// the optimum over *all* policies is not proven to be that of the best proper policy
  not_proven,
  /// gamma = 1: the optimal value is +infinity at some states (improper_states lists them): a
  /// cycle of non-negative rewards, one of them positive, can be repeated forever; no values
  unbounded,
  /// the values exceed the range of double (about 1e301 is the limit used); no values:
  /// rescale the rewards or solve with --exact
  overflow,
};

enum class Accuracy {
  exact,            ///< rational arithmetic: the values are the exact values, bound = 0
  certified_bound,  ///< |reported - exact| <= bound for every value reported, proven a posteriori
  estimated,        ///< no proof: bound is an estimate (or infinity)
  none,             ///< no values
};

const char* to_string(SolveStatus s);
const char* to_string(Accuracy a);

struct Certificate {
  SolveStatus status = SolveStatus::converged;
  Accuracy accuracy = Accuracy::none;
  /// Sup-norm bound on |reported - exact| over every V and Q value reported; the exact
  /// value is that of the exact model (the rational model a double model was converted from).
  double bound = std::numeric_limits<double>::infinity();
  long iterations = 0;
  /// Sup-norm Bellman residual ||T V - V|| of the reported V (0 when exact).
  double residual = std::numeric_limits<double>::quiet_NaN();
  std::string method;
  int worst_state = -1;  ///< state with the largest residual (or -1)
  std::string message;  ///< human-readable detail (why not certified, which method was chosen, ...)
  std::vector<int> improper_states;  ///< for status improper_policy

  bool has_values() const {
    return status == SolveStatus::converged || status == SolveStatus::max_iterations ||
           status == SolveStatus::not_converged || status == SolveStatus::not_proven;
  }
  /// Every value meets its requested accuracy: converged, and exact or certified.
  bool meets_request() const {
    return status == SolveStatus::converged &&
           (accuracy == Accuracy::exact || accuracy == Accuracy::certified_bound);
  }
};

// ---- A certificate renders itself: one schema, three renderings -------------------------

/// A field holding an upper bound: infinite (or NaN) when no bound is proven.
struct BoundField {
  double value;
};
/// A field holding a number that may be missing: NaN when not computed.
struct NumberField {
  double value;
};

/// The one schema of a certificate, in this order, shared by every rendering (to_json below:
/// `qdecomp solve --format json`, the npz metadata, the reports' JSON; the Python module's
/// dict). `visit(name, value)` is called with value one of: std::string (text), long
/// (integer), BoundField, NumberField, bool, const std::vector<int>& (states).
///   status          to_string(SolveStatus)
///   accuracy        to_string(Accuracy)
///   bound           BoundField: the certified sup-norm error bound (infinite: none proven)
///   iterations      long
///   residual        NumberField: ||T V - V|| of the reported V (NaN: not computed)
///   method          text
///   worst_state     long: the state of the largest residual, -1 if none
///   message         text (may be empty)
///   meets_request   bool: Certificate::meets_request()
///   improper_states states, only when there are some (improper_policy, unbounded)
template <class Visit>
void visit_fields(const Certificate& c, Visit&& visit) {
  visit("status", std::string(to_string(c.status)));
  visit("accuracy", std::string(to_string(c.accuracy)));
  visit("bound", BoundField{c.bound});
  visit("iterations", static_cast<long>(c.iterations));
  visit("residual", NumberField{c.residual});
  visit("method", c.method);
  visit("worst_state", static_cast<long>(c.worst_state));
  visit("message", c.message);
  visit("meets_request", c.meets_request());
  if (!c.improper_states.empty())
    visit("improper_states", static_cast<const std::vector<int>&>(c.improper_states));
}

/// The fields of visit_fields as a JSON object: a bound that is not finite is the string
/// "inf" (JSON has no infinity), a missing number is null.
nlohmann::json to_json(const Certificate& c);

/// One line for reports: "<status>, <accuracy>[, bound B[, residual R]], N iterations, method
/// M" (bound and residual rounded up by format_bound; neither for exact values). The message is
/// left out (it is in to_json and full_report).
std::string brief_report(const Certificate& c);

/// The text of `qdecomp solve`'s tables: status and accuracy; the bound (certified), or "no
/// proven bound" with the estimate if any (estimated); the residual, iterations and method; the
/// worst state; the first 10 improper (or +infinity) states; then the message on a line of its
/// own, "    note: ...".
std::string full_report(const Certificate& c);

/// A bound printed for humans: three significant digits rounded *up* (never below x, so the
/// printed number is still a bound), "0", "inf" or "nan". E.g. 9.6907e-07 -> "9.7e-07".
std::string format_bound(double x);

/// Marks a certificate whose bound exceeds the requested tolerance: status not_converged
/// (unless already not converged), with the reached bound and the advice in the message.
/// `advice` completes "to reach it: ...". No effect if bound <= tolerance or the values are exact.
void require_tolerance(Certificate& c, double tolerance, const std::string& advice);

/// A certificate for "gamma = 1 and termination is not certain": status improper_policy,
/// no values, the states listed. `what` completes "gamma = 1 and ... from N state(s)".
inline Certificate improper_certificate(std::vector<int> states, const std::string& what) {
  Certificate c;
  c.status = SolveStatus::improper_policy;
  c.accuracy = Accuracy::none;
  c.method = "graph analysis";
  c.message =
      "gamma = 1 and " + what + " from " + std::to_string(states.size()) +
      " state(s), e.g. s=" + (states.empty() ? std::string("?") : std::to_string(states.front()));
  c.improper_states = std::move(states);
  return c;
}

/// A certificate for "the values overflow double": status overflow, no values.
/// `what` says which values and how large, e.g. "|V| may reach 1.8e+308".
inline Certificate overflow_certificate(const std::string& what) {
  Certificate c;
  c.status = SolveStatus::overflow;
  c.accuracy = Accuracy::none;
  c.method = "range check";
  c.message = "values exceed the range of double arithmetic (" + what +
              "; the limit is 1.07e+301): rescale the rewards, or solve in exact arithmetic "
              "(" +
              option_names().exact + ", small models)";
  return c;
}

/// A posteriori range check of computed values: the overflow certificate (keeping `method`) if
/// some |value| of `v` or `q` exceeds kMaxDoubleMagnitude or is not finite, else nothing.
std::optional<Certificate> overflow_check(const std::vector<double>& v,
                                          const std::vector<double>& q, const std::string& method);

/// The more pessimistic of two accuracies (exact < certified < estimated < none).
inline Accuracy weakest(Accuracy a, Accuracy b) {
  return static_cast<int>(a) > static_cast<int>(b) ? a : b;
}

}  // namespace qdecomp

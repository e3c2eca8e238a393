#pragma once
/// \file
/// The one entry point for reference values: a ReferenceRequest says which references are
/// wanted (Q*, Q*_j and pi*; Q~_j, pi~ and V^pi~; Q_j^pi of a given policy), by which method,
/// to what certified accuracy and on how many threads; solve_references returns them with
/// their certificates and, typed, the method that produced each part. The command line
/// (`qdecomp solve`), the Python module (`qdecomp.solve`), the oracle (`qdecomp check`) and
/// the worlds' experiments (racetrack and fishery references) all call it.
///
/// Methods (double models; an exact model is solved exactly whatever the method):
///   policy_iteration  certified policy iteration (optimal.hpp)
///   value_iteration   value iteration with Porteus bounds (optimal.hpp), Jacobi sweeps
///   gauss_seidel      the same with Gauss-Seidel sweeps (in place, state index order)
///   topological       the same, the strongly connected components one by one in reverse
///                     topological order, each by Gauss-Seidel sweeps (optimal.hpp,
///                     ValueIterationScheme); every value-iteration scheme is certified by
///                     the same a-posteriori bound
///   automatic         value iteration first (its scheme chosen by the measured rate of
///                     its first sweeps, ValueIterationScheme::automatic; the faster on
///                     every benchmark of
///                     docs/performance.md, "Towards --method auto"); for each part whose
///                     certificate misses the request, policy iteration started from value
///                     iteration's greedy policies. The first certificate is kept in
///                     `*_fallback_from`, so that callers can say why.
///
/// The request has one tolerance: the target certified bound (absolute) of every value
/// reported, in the optimal and selfish solves and in every evaluation (OptimalOptions::
/// tolerance and EvaluationOptions::tolerance are both set from it).
#include <optional>
#include <string>
#include <string_view>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/policy.hpp"
#include "qdecomp/solvers/certificate.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/optimal.hpp"
#include "qdecomp/solvers/policy_evaluation.hpp"

namespace qdecomp {

enum class ReferenceMethod {
  automatic,
  policy_iteration,
  value_iteration,
  gauss_seidel,
  topological
};

/// "auto", "pi", "vi", "gs", "tvi".
const char* to_string(ReferenceMethod m);
/// Inverse of to_string; InputError "<what>: unknown method '<text>' (auto, pi, vi, gs or tvi)".
ReferenceMethod parse_reference_method(std::string_view text, const std::string& what);
/// "policy iteration", "value iteration".
const char* to_string(OptimalMethod m);

struct ReferenceRequest {
  bool optimal = true;   ///< Q*, Q*_j, pi*
  bool selfish = false;  ///< Q~_j, pi~, V^pi~ (and, with `optimal`, the loss against V*)
  /// With `selfish`: also pi~'s own values V^pi~_j and (with `optimal`) the loss V* - V^pi~.
  /// false: Q~_j and pi~ only (selfish_values), for callers that judge tables against them.
  bool selfish_policy_values = true;
  /// Solve the optimal and the selfish parts side by side (they are independent; each is
  /// deterministic, so the values are the same either way, bitwise). With a fixed method on a
  /// double model and `selfish_policy_values`: the tasks of all_references (components.hpp) on
  /// up to min(threads, K + 1) threads, serial with one thread; otherwise two threads, the
  /// selfish part then solving the total problem itself where it needs V*.
  bool side_by_side = false;
  ReferenceMethod method = ReferenceMethod::automatic;
  double tolerance = 1e-9;  ///< the target certified bound of every value, > 0 and finite
  /// The solvers' loops (solvers/parallel.hpp), in [1, 1024]; results do not depend on it.
  /// 0: leave the process-wide setting as it is.
  int threads = 0;
  /// InputError naming the field, in library terms.
  void validate() const;
};

template <class Scalar>
struct References {
  std::optional<OptimalComponents<Scalar>> optimal;
  std::optional<SelfishComponents<Scalar>> selfish;
  std::optional<ComponentValues<Scalar>> evaluated;
  ReferenceMethod method_requested = ReferenceMethod::automatic;
  /// The method whose values are reported, per part.
  OptimalMethod optimal_method_used = OptimalMethod::value_iteration;
  OptimalMethod selfish_method_used = OptimalMethod::value_iteration;
  /// automatic only: value iteration's certificate, where it missed the request and policy
  /// iteration replaced it.
  std::optional<Certificate> optimal_fallback_from, selfish_fallback_from;
  /// Wall-clock seconds of each part (0 if not solved; the parts solved together by
  /// all_references each carry the time of the whole).
  double optimal_seconds = 0, selfish_seconds = 0, evaluate_seconds = 0;
  /// Every part solved meets the request (certificate.hpp, meets_request).
  bool meets_request() const;
};

/// What the worlds' experiments ask for: every reference (Q*, Q*_j, pi*; Q~_j, pi~, V^pi~ and
/// the loss) by certified policy iteration, side by side (all_references) when `threads` (0:
/// the process-wide setting) is at least 2.
ReferenceRequest every_reference_request(double tolerance = 1e-9, int threads = 0);

/// Solves what `request` asks for, every part before returning; `policy` (optional): also
/// Q_j^pi and V_j^pi of this policy.
References<double> solve_references(const DecomposedMdp<double>& mdp,
                                    const ReferenceRequest& request,
                                    const Policy<double>* policy = nullptr);
References<Rational> solve_references(const DecomposedMdp<Rational>& mdp,
                                      const ReferenceRequest& request,
                                      const Policy<Rational>* policy = nullptr);

}  // namespace qdecomp

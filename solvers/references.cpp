// The one entry point for reference values (solvers/references.hpp).
#include "qdecomp/solvers/references.hpp"

#include <chrono>
#include <cmath>
#include <exception>
#include <thread>
#include <type_traits>

#include "qdecomp/mdp/error.hpp"
#include "qdecomp/solvers/parallel.hpp"

namespace qdecomp {

const char* to_string(ReferenceMethod m) {
  switch (m) {
    case ReferenceMethod::automatic:
      return "auto";
    case ReferenceMethod::policy_iteration:
      return "pi";
    case ReferenceMethod::value_iteration:
      return "vi";
    case ReferenceMethod::gauss_seidel:
      return "gs";
    case ReferenceMethod::topological:
      return "tvi";
  }
  return "?";
}

ReferenceMethod parse_reference_method(std::string_view text, const std::string& what) {
  for (const ReferenceMethod m : {ReferenceMethod::automatic, ReferenceMethod::policy_iteration,
                                  ReferenceMethod::value_iteration, ReferenceMethod::gauss_seidel,
                                  ReferenceMethod::topological})
    if (text == to_string(m)) return m;
  throw InputError(what + ": unknown method '" + std::string(text) + "' (auto, pi, vi, gs or tvi)");
}

const char* to_string(OptimalMethod m) {
  return m == OptimalMethod::policy_iteration ? "policy iteration" : "value iteration";
}

void ReferenceRequest::validate() const {
  if (!(tolerance > 0) || !std::isfinite(tolerance))
    throw InputError("tolerance: must be a finite number > 0");
  if (threads < 0 || threads > 1024)
    throw InputError("threads: " + std::to_string(threads) + " (in [1, 1024], or 0)");
}

ReferenceRequest every_reference_request(double tolerance, int threads) {
  ReferenceRequest r;
  r.optimal = r.selfish = r.selfish_policy_values = r.side_by_side = true;
  r.method = ReferenceMethod::policy_iteration;
  r.tolerance = tolerance;
  r.threads = threads;
  return r;
}

template <class Scalar>
bool References<Scalar>::meets_request() const {
  return (!optimal || optimal->certificate.meets_request()) &&
         (!selfish || selfish->certificate.meets_request()) &&
         (!evaluated || evaluated->certificate.meets_request());
}
template struct References<double>;
template struct References<Rational>;

namespace {

/// Sets the solvers' thread count for a scope, then restores it.
class ScopedSolverThreads {
 public:
  explicit ScopedSolverThreads(int threads) : previous_(solver_threads()) {
    if (threads > 0) set_solver_threads(threads);
  }
  ~ScopedSolverThreads() { set_solver_threads(previous_); }
  ScopedSolverThreads(const ScopedSolverThreads&) = delete;
  ScopedSolverThreads& operator=(const ScopedSolverThreads&) = delete;

 private:
  int previous_;
};

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

template <class Scalar>
References<Scalar> solve_impl(const DecomposedMdp<Scalar>& mdp, const ReferenceRequest& request,
                              const Policy<Scalar>* policy) {
  request.validate();
  const ScopedSolverThreads threads(request.threads);
  References<Scalar> out;
  out.method_requested = request.method;
  OptimalOptions opt;
  // auto: value iteration first, then policy iteration where its certificate misses the
  // request (double only: an exact model is solved exactly in any case)
  const bool automatic =
      request.method == ReferenceMethod::automatic && !ScalarTraits<Scalar>::is_exact;
  opt.method = request.method == ReferenceMethod::policy_iteration ? OptimalMethod::policy_iteration
                                                                   : OptimalMethod::value_iteration;
  if (automatic)
    opt.scheme = ValueIterationScheme::automatic;
  else if (request.method == ReferenceMethod::gauss_seidel)
    opt.scheme = ValueIterationScheme::gauss_seidel;
  else if (request.method == ReferenceMethod::topological)
    opt.scheme = ValueIterationScheme::topological;
  opt.tolerance = request.tolerance;
  opt.evaluation.tolerance = request.tolerance;
  opt.validate();
  opt.evaluation.validate();
  OptimalOptions pi_opt = opt;
  pi_opt.method = OptimalMethod::policy_iteration;
  out.optimal_method_used = out.selfish_method_used = opt.method;
  const auto solve_optimal = [&] {
    const auto start = std::chrono::steady_clock::now();
    auto r = optimal_components(mdp, opt);
    if (automatic && !r.certificate.meets_request()) {
      out.optimal_fallback_from = r.certificate;
      OptimalOptions warm = pi_opt;  // policy iteration from value iteration's greedy policy
      if (r.total.certificate.has_values()) warm.initial_policy = r.total.policy;
      r = optimal_components(mdp, warm);
      out.optimal_method_used = OptimalMethod::policy_iteration;
    }
    out.optimal = std::move(r);
    out.optimal_seconds = seconds_since(start);
  };
  const auto solve_selfish = [&](const OptimalValues<Scalar>* total) {
    const auto start = std::chrono::steady_clock::now();
    const auto solve = [&](const OptimalOptions& o) {
      if constexpr (std::is_same_v<Scalar, double>) {
        if (!request.selfish_policy_values) return selfish_values(mdp, o);
      }
      return selfish_components(mdp, o, total);
    };
    auto r = solve(opt);
    if (automatic && !r.certificate.meets_request()) {
      out.selfish_fallback_from = r.certificate;
      OptimalOptions warm = pi_opt;  // each component from value iteration's greedy policy
      for (const auto& c : r.selfish)
        warm.initial_component_policies.push_back(c.certificate.has_values() ? c.policy
                                                                             : std::vector<int>{});
      r = solve(warm);
      out.selfish_method_used = OptimalMethod::policy_iteration;
    }
    out.selfish = std::move(r);
    out.selfish_seconds = seconds_since(start);
  };
  bool solved = false;
  if constexpr (std::is_same_v<Scalar, double>) {
    if (request.optimal && request.selfish && request.side_by_side && !automatic &&
        request.selfish_policy_values) {
      // the task queue of all_references: each Q~_j and the total problem side by side, then
      // pi~'s evaluation and Q*_j's as their inputs are ready (bitwise the serial result)
      const auto start = std::chrono::steady_clock::now();
      AllReferences both = all_references(mdp, opt);
      out.optimal = std::move(both.optimal);
      out.selfish = std::move(both.selfish);
      out.optimal_seconds = out.selfish_seconds = seconds_since(start);  // together
      solved = true;
    }
  }
  if (solved) {
  } else if (request.optimal && request.selfish && request.side_by_side) {
    std::exception_ptr failed;
    std::thread t([&] {
      try {
        solve_optimal();
      } catch (...) {
        failed = std::current_exception();
      }
    });
    try {
      solve_selfish(nullptr);
    } catch (...) {
      t.join();
      throw;
    }
    t.join();
    if (failed) std::rethrow_exception(failed);
  } else {
    if (request.optimal) solve_optimal();
    if (request.selfish) solve_selfish(out.optimal ? &out.optimal->total : nullptr);
  }
  if (policy) {
    const auto start = std::chrono::steady_clock::now();
    out.evaluated = evaluate_policy(mdp, *policy, opt.evaluation);
    out.evaluate_seconds = seconds_since(start);
  }
  return out;
}

}  // namespace

References<double> solve_references(const DecomposedMdp<double>& mdp,
                                    const ReferenceRequest& request, const Policy<double>* policy) {
  return solve_impl(mdp, request, policy);
}
References<Rational> solve_references(const DecomposedMdp<Rational>& mdp,
                                      const ReferenceRequest& request,
                                      const Policy<Rational>* policy) {
  return solve_impl(mdp, request, policy);
}

}  // namespace qdecomp

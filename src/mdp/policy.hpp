#pragma once
/// \file
/// Policies pi(a|s). A `Policy` is stochastic in general, stored CSR by state; a
/// deterministic policy is one action with probability 1 at each non-terminal state.
/// Terminal states have no actions (empty row).
#include <cstdint>
#include <string>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"

namespace qdecomp {

template <class Scalar>
struct Policy {
  std::vector<std::int64_t> offset;  ///< size S+1; row s is [offset[s], offset[s+1])
  std::vector<int> action;
  std::vector<Scalar> probability;
  /// Relative rounding of each probability with respect to an exact policy it was converted
  /// from (0 when built directly); solvers widen their bounds by it.
  double representation_error = 0.0;
  /// Why converting this (exact) policy to double would change a probability beyond rounding
  /// (file:line: field, set by the policy reader), or empty.
  std::string double_conversion_issue;

  int num_states() const { return static_cast<int>(offset.size()) - 1; }
  bool is_deterministic() const {
    for (int s = 0; s < num_states(); ++s)
      if (offset[s + 1] - offset[s] > 1) return false;
    return true;
  }
  /// The action at s of a deterministic policy (-1 at terminal states).
  int action_at(int s) const { return offset[s + 1] > offset[s] ? action[offset[s]] : -1; }

  /// From one action per state (-1, or any value, at terminal states is ignored).
  template <class Model>
  static Policy deterministic(const Model& mdp, const std::vector<int>& actions) {
    Policy p;
    p.offset.assign(mdp.num_states() + 1, 0);
    for (int s = 0; s < mdp.num_states(); ++s) {
      if (!mdp.is_terminal(s)) {
        p.action.push_back(actions.at(s));
        p.probability.push_back(Scalar(1));
      }
      p.offset[s + 1] = static_cast<std::int64_t>(p.action.size());
    }
    return p;
  }
};

/// Throws InputError unless `policy` is a distribution over available actions at every
/// non-terminal state (exactly for rationals, within kProbabilitySumTolerance for doubles) and
/// empty at terminal states. `what` names the policy in messages.
template <class Scalar>
void validate_policy(const DecomposedMdp<Scalar>& mdp, const Policy<Scalar>& policy,
                     const std::string& what = "policy") {
  if (policy.num_states() != mdp.num_states())
    throw InputError(what + ": has " + std::to_string(policy.num_states()) + " states, model has " +
                     std::to_string(mdp.num_states()));
  for (int s = 0; s < mdp.num_states(); ++s) {
    const auto b = policy.offset[s], e = policy.offset[s + 1];
    if (mdp.is_terminal(s)) {
      if (e != b)
        throw InputError(what + " (s=" + std::to_string(s) +
                         "): terminal state must have no action");
      continue;
    }
    if (e == b)
      throw InputError(what + " (s=" + std::to_string(s) + "): no action for a non-terminal state");
    Scalar sum(0);
    for (auto i = b; i < e; ++i) {
      const int a = policy.action[i];
      if (a < 0 || a >= mdp.num_actions())
        throw InputError(what + " (s=" + std::to_string(s) + "): action " + std::to_string(a) +
                         " out of range");
      if (!mdp.is_available(s, a))
        throw InputError(what + " (s=" + std::to_string(s) + "): action " + mdp.action_label(a) +
                         " is not available");
      if (!(policy.probability[i] > 0) || !(policy.probability[i] <= 1))
        throw InputError(what + " (s=" + std::to_string(s) + ", a=" + std::to_string(a) +
                         "): probability " + ScalarTraits<Scalar>::format(policy.probability[i]) +
                         " not in (0, 1]");
      for (auto k = b; k < i; ++k)
        if (policy.action[k] == a)
          throw InputError(what + " (s=" + std::to_string(s) + "): action " + std::to_string(a) +
                           " listed twice");
      if constexpr (ScalarTraits<Scalar>::is_exact) {
        Scalar x = policy.probability[i];
        x.canonicalize();  // GMP arithmetic needs canonical operands
        sum += x;
      } else {
        sum += policy.probability[i];
      }
    }
    bool ok;
    if constexpr (ScalarTraits<Scalar>::is_exact)
      ok = sum == 1;
    else
      ok = std::abs(sum - 1.0) <= kProbabilitySumTolerance;
    if (!ok)
      throw InputError(what + " (s=" + std::to_string(s) + "): probabilities sum to " +
                       ScalarTraits<Scalar>::format(sum) + " (must be 1)");
  }
}

/// The nearest double of every probability of an exact policy, with representation_error
/// 2^-53 if one was rounded; InputError with the reader's message if one does not survive
/// conversion (Policy::double_conversion_issue).
inline Policy<double> policy_to_double(const Policy<Rational>& exact) {
  if (!exact.double_conversion_issue.empty()) throw InputError(exact.double_conversion_issue);
  Policy<double> p;
  p.offset = exact.offset;
  p.action = exact.action;
  for (const auto& x : exact.probability) {
    p.probability.push_back(to_double_nearest(x));
    if (Rational(p.probability.back()) != x)
      p.representation_error = ScalarTraits<double>::conversion_error;
  }
  return p;
}

}  // namespace qdecomp

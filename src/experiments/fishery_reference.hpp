#pragma once
/// \file
/// The fishery's exact references on one model (src/worlds/fishery_model.hpp): V*, pi*,
/// Q*_j (= Q_j^{pi*}, the limit of local Sarsa), the selfish fixed point Q~_j of eq. 3 (each
/// boat maximising its own reward over the joint effort: the limit of local Q), the arbitrated
/// selfish policy pi~ = argmax_a sum_j Q~_j and its true value, and the diagnostic baseline in
/// which every boat executes its own selfish effort, [argmax_a Q~_j(f, a)]_j, without any
/// summation ("independent selfish").
#include <functional>
#include <string>
#include <vector>

#include "qdecomp/mdp/policy.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/references.hpp"
#include "qdecomp/worlds/fishery_model.hpp"

namespace qdecomp::experiments {

struct FisheryReference {
  FisheryModel model;
  OptimalComponents<double> optimal;
  SelfishComponents<double> selfish;
  /// The independent-selfish policy (per state; -1 at "ended") and its values; empty policy
  /// if some state's profile of selfish efforts is not an action of the model.
  std::vector<int> independent_policy;
  ComponentValues<double> independent;
  /// The symmetric tie rule for Q*_j. Permuted profiles of one optimal profile tie exactly
  /// (the boats are exchangeable: the same law, the rewards permuted), so the lowest-index
  /// rule favours the first boats and Q*_j of one boat is not determined by V* alone (the tie
  /// gap). pi*_sym(s) is uniform over the permutations of pi*(s)'s profile that are tied with
  /// it; it is optimal (a mixture of tied optimal actions) and permutation-invariant, so its
  /// V_j are equal for all boats. symmetric holds its certified component values.
  Policy<double> symmetric_policy;
  ComponentValues<double> symmetric;
  double solve_seconds = 0;
  int initial_state = 0;

  /// The model's error on one component's value (fishery_model.hpp, simulation lemma):
  /// (rho + gamma delta span) / (1 - gamma), span <= (F + zeta) / (1 - gamma).
  double component_model_error() const;
  /// The 100-season horizon's effect on a fleet value: gamma^T max(F, n zeta) / (1 - gamma).
  double horizon_error() const;

  /// One line per grid stock: stock, pi*, pi~, independent efforts and the values.
  std::string policy_csv() const;
  /// The values at f(0) as a Markdown table, with certificates and the model's error terms:
  /// the same text on every run (the build and solve seconds are not in it; the report puts
  /// them in its timings, ReportSection::timings, and `fishery reference` on stderr).
  std::string summary_markdown() const;
};

/// The model's error on one component's value, (rho + gamma delta span) / (1 - gamma) with span
/// <= (F + zeta) / (1 - gamma) (fishery_model.hpp, simulation lemma), and the 100-season
/// horizon's effect on a fleet value, gamma^T max(F, n zeta) / (1 - gamma).
double fishery_component_model_error(const FisheryModel& model);
double fishery_horizon_error(const FisheryOptions& world);

/// The exact value at f(0) of a stationary effort policy (e.g. a learner's greedy policy,
/// FisheryAgent::greedy_policy: issue 27) on the reference model's stock grid
/// (fishery_policy_model): per boat and in total, with `bound` = the evaluation's certified
/// bound plus n x the model's error (so |value - the policy's value in the world on that grid|
/// <= bound), and `horizon`, the 100-season cap's effect on a return (the learners' episodes
/// stop there, the model's do not).
struct FisheryPolicyValue {
  double value = 0, bound = 0, horizon = 0;
  std::vector<double> per_boat;
  double build_seconds = 0, solve_seconds = 0;
};
FisheryPolicyValue fishery_policy_value(
    const FisheryOptions& world, const FisheryModelOptions& model_options,
    const std::function<std::vector<double>(std::int64_t)>& efforts);

/// The reference model of `world` and its references; `request` (solvers/references.hpp): its
/// method, tolerance and threads are used, and every part is solved. The other policies
/// (independent selfish, pi*_sym) are evaluated with the default EvaluationOptions.
FisheryReference fishery_reference(const FisheryOptions& world,
                                   const FisheryModelOptions& model_options = {},
                                   const ReferenceRequest& request = every_reference_request());

/// The request of the fishery's references: every part by policy iteration, to 1e-12 of the
/// value scale F / (1 - gamma) (F = the stock bound: an absolute 1e-9 is below double
/// resolution at the paper's scale, V* ~ 3e5), on `threads` threads.
ReferenceRequest fishery_reference_request(const FisheryOptions& world, int threads = 0);

}  // namespace qdecomp::experiments

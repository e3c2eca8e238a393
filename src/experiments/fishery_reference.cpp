#include "qdecomp/experiments/fishery_reference.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "qdecomp/experiments/format.hpp"
#include "qdecomp/mdp/policy.hpp"
#include "qdecomp/solvers/policy_evaluation.hpp"

namespace qdecomp::experiments {
namespace {

std::string fmt_double(double x, int digits = 6) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*g", digits, x);
  return buf;
}

std::string efforts(const FisheryModel& m, int action) {
  return action < 0 ? "-" : m.mdp.action_label(action);
}

}  // namespace

ReferenceRequest fishery_reference_request(const FisheryOptions& world, int threads) {
  return every_reference_request(
      1e-12 * static_cast<double>(fishery_stock_bound(world)) / (1 - world.gamma), threads);
}

FisheryReference fishery_reference(const FisheryOptions& world,
                                   const FisheryModelOptions& model_options,
                                   const ReferenceRequest& request) {
  FisheryReference r;
  r.model = fishery_model(world, model_options);
  const auto start = std::chrono::steady_clock::now();
  const DecomposedMdp<double>& mdp = r.model.mdp;
  {
    ReferenceRequest every = request;
    every.optimal = every.selfish = every.selfish_policy_values = true;
    References<double> both = solve_references(mdp, every);  // side by side, threads >= 2
    r.optimal = std::move(*both.optimal);
    r.selfish = std::move(*both.selfish);
  }
  r.initial_state = r.model.state_of(world.initial_stock);
  // Independent selfish: boat j executes its own coordinate of its selfish maximiser.
  const int S = mdp.num_states(), n = world.boats;
  std::vector<int> independent(static_cast<std::size_t>(S), -1);
  bool representable = true;
  for (int s = 1; s < S && representable; ++s) {
    std::vector<double> a(static_cast<std::size_t>(n));
    for (int j = 0; j < n; ++j) a[j] = r.model.profiles[r.selfish.selfish[j].policy[s]][j];
    independent[s] = r.model.action_of(a);
    representable = independent[s] >= 0;
  }
  if (representable) {
    r.independent_policy = independent;
    r.independent =
        evaluate_policy(mdp, Policy<double>::deterministic(mdp, independent), EvaluationOptions{});
  }
  // pi*_sym: uniform over the tied permutations of pi*(s)'s profile
  {
    Policy<double>& p = r.symmetric_policy;
    p.offset.assign(static_cast<std::size_t>(S) + 1, 0);
    for (int s = 0; s < S; ++s) {
      const int chosen = r.optimal.total.policy[static_cast<std::size_t>(s)];
      if (!mdp.is_terminal(s) && chosen >= 0) {
        std::vector<double> key = r.model.profiles[static_cast<std::size_t>(chosen)];
        std::sort(key.begin(), key.end());
        std::vector<int> orbit;
        for (int a : r.optimal.total.tied[static_cast<std::size_t>(s)]) {
          std::vector<double> other = r.model.profiles[static_cast<std::size_t>(a)];
          std::sort(other.begin(), other.end());
          if (other == key) orbit.push_back(a);
        }
        if (std::find(orbit.begin(), orbit.end(), chosen) == orbit.end()) orbit.push_back(chosen);
        std::sort(orbit.begin(), orbit.end());
        for (int a : orbit) {
          p.action.push_back(a);
          p.probability.push_back(1.0 / static_cast<double>(orbit.size()));
        }
      }
      p.offset[static_cast<std::size_t>(s) + 1] = static_cast<std::int64_t>(p.action.size());
    }
    r.symmetric = evaluate_policy(mdp, p, EvaluationOptions{});
  }
  r.solve_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return r;
}

std::string FisheryReference::policy_csv() const {
  const int n = model.world.boats;
  std::vector<std::string> header{"stock",  "pi_star",      "pi_selfish",   "independent",
                                  "v_star", "v_pi_selfish", "v_independent"};
  for (int j = 0; j < n; ++j) {
    header.push_back("v_star_" + std::to_string(j + 1));
    header.push_back("v_selfish_" + std::to_string(j + 1));
  }
  std::string out = csv_row(header);
  const bool has_independent = !independent_policy.empty();
  for (int s = 1; s < model.mdp.num_states(); ++s) {
    std::vector<std::string> row{
        std::to_string(model.stocks[s]),
        efforts(model, optimal.total.policy[s]),
        efforts(model, selfish.policy[s]),
        efforts(model, has_independent ? independent_policy[s] : -1),
        fmt_double(optimal.total.v[s], 12),
        fmt_double(selfish.policy_values.total_v(s), 12),
        has_independent ? fmt_double(independent.total_v(s), 12) : std::string()};
    for (int j = 0; j < n; ++j) {
      row.push_back(fmt_double(optimal.components.V(j, s), 12));
      row.push_back(fmt_double(selfish.selfish[j].v[s], 12));
    }
    out += csv_row(row);
  }
  return out;
}

double fishery_component_model_error(const FisheryModel& model) {
  const FisheryOptions& w = model.world;
  const double F = static_cast<double>(fishery_stock_bound(w));
  return (model.reward_error + w.gamma * model.law_error * (F + w.effort_cost) / (1 - w.gamma)) /
         (1 - w.gamma);
}

double fishery_horizon_error(const FisheryOptions& w) {
  const double F = static_cast<double>(fishery_stock_bound(w));
  return std::pow(w.gamma, w.max_seasons) * std::max(F, w.boats * w.effort_cost) / (1 - w.gamma);
}

double FisheryReference::component_model_error() const {
  return fishery_component_model_error(model);
}

double FisheryReference::horizon_error() const {
  return fishery_horizon_error(model.world);
}

FisheryPolicyValue fishery_policy_value(
    const FisheryOptions& world, const FisheryModelOptions& model_options,
    const std::function<std::vector<double>(std::int64_t)>& efforts) {
  FisheryPolicyValue out;
  const FisheryModel chain = fishery_policy_model(world, model_options, efforts);
  out.build_seconds = chain.build_seconds;
  const auto t0 = std::chrono::steady_clock::now();
  const auto values = evaluate_policy(
      chain.mdp,
      Policy<double>::deterministic(chain.mdp, std::vector<int>(chain.mdp.num_states(), 0)));
  out.solve_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (!values.certificate.meets_request())
    throw std::runtime_error("fishery_policy_value: the evaluation was not certified: " +
                             values.certificate.message);
  const int s0 = chain.state_of(world.initial_stock);
  for (int j = 0; j < world.boats; ++j) out.per_boat.push_back(values.V(j, s0));
  out.value = values.total_v(s0);
  for (double b : values.component_bound) out.bound += b;
  out.bound += world.boats * fishery_component_model_error(chain);
  out.horizon = fishery_horizon_error(world);
  return out;
}

std::string FisheryReference::summary_markdown() const {
  std::ostringstream out;
  const FisheryOptions& w = model.world;
  const int s0 = initial_state;
  const double model_error = component_model_error();
  const double horizon = horizon_error();
  out << "| quantity | value at f(0) = " << w.initial_stock << " | certificate |\n|---|---|---|\n";
  out << "| V* | " << fmt_double(optimal.total.v[s0], 10) << " | "
      << to_string(optimal.total.certificate.status) << ", bound "
      << format_bound(optimal.total.certificate.bound) << " |\n";
  out << "| pi*(f(0)) | " << efforts(model, optimal.total.policy[s0]) << " | |\n";
  for (int j = 0; j < w.boats; ++j)
    out << "| V*_" << j + 1 << " (Q*_j under pi*, " << optimal.total.tie_rule << ") | "
        << fmt_double(optimal.components.V(j, s0), 10) << " | bound "
        << format_bound(optimal.components.component_bound[j]) << " (evaluation "
        << format_bound(optimal.evaluation_bound[j]) << ") |\n";
  for (int j = 0; j < w.boats; ++j)
    out << "| V*_" << j + 1 << " under pi*_sym (ties split over permutations) | "
        << fmt_double(symmetric.V(j, s0), 10) << " | evaluation bound "
        << format_bound(symmetric.component_bound.empty() ? symmetric.certificate.bound
                                                          : symmetric.component_bound[j])
        << " |\n";
  for (int j = 0; j < w.boats; ++j)
    out << "| V~_" << j + 1 << " (selfish, eq. 3) | " << fmt_double(selfish.selfish[j].v[s0], 10)
        << " | " << to_string(selfish.selfish[j].certificate.status) << ", bound "
        << format_bound(selfish.selfish[j].certificate.bound) << "; argmax "
        << efforts(model, selfish.selfish[j].policy[s0]) << " |\n";
  out << "| pi~(f(0)) = argmax sum_j Q~_j | " << efforts(model, selfish.policy[s0]) << " | |\n";
  double eval_bound = 0;
  for (double b : selfish.evaluation_bound) eval_bound += b;
  out << "| V^pi~ (true value of pi~) | " << fmt_double(selfish.policy_values.total_v(s0), 10)
      << " | evaluation bound " << format_bound(eval_bound) << " |\n";
  if (!independent_policy.empty())
    out << "| independent selfish " << efforts(model, independent_policy[s0]) << " | "
        << fmt_double(independent.total_v(s0), 10) << " | bound "
        << format_bound(independent.certificate.bound) << " |\n";
  else
    out << "| independent selfish | not an action of this model | |\n";
  out << "\nModel: " << model.mdp.num_states() << " states (stock step " << model.options.stock_step
      << (model.options.stock_step == 0 ? ": every integer" : "") << "), "
      << model.mdp.num_actions() << " effort profiles (" << to_string(model.options.actions) << ", "
      << model.options.effort_levels << " levels), " << model.mdp.num_entries() << " transitions"
      << ". Law error (total variation, max over rows) " << fmt_double(model.law_error, 3)
      << " of which capped-region approximation " << fmt_double(model.overflow_charge, 3)
      << "; mean-reward error " << fmt_double(model.reward_error, 3)
      << "; resulting bound on every value against the exact same-grid model "
      << format_bound(model_error) << ". Horizon: the world stops after " << w.max_seasons
      << " seasons, which moves a value by at most gamma^" << w.max_seasons
      << " max|V| = " << format_bound(horizon) << ".\n";
  return out.str();
}

}  // namespace qdecomp::experiments

// `qdecomp fishery reference`: the fishery's exact references on one model
// (src/experiments/fishery_reference.hpp; docs/worlds/fishery.md).
#include <iostream>
#include <limits>
#include <memory>
#include <string>

#include "cli/commands.hpp"
#include "cli/options.hpp"
#include "cli/output.hpp"
#include "experiments/fishery_reference.hpp"
#include "mdp/error.hpp"

namespace qdecomp::cli {
namespace {

struct FisheryArgs {
  std::string world = "small";
  FisheryOptions overrides;  // only the fields given are applied (see apply)
  bool has_boats = false, has_stock = false, has_r = false, has_fmax = false, has_eta = false,
       has_zeta = false, has_gamma = false, has_end = false, has_seasons = false;
  std::string growth;
  FisheryModelOptions model;
  std::string actions = "automatic";
  std::string csv;
  std::string output = "-";
};

FisheryOptions world_options(const FisheryArgs& a) {
  FisheryOptions o;
  if (a.world == "small")
    o = small_fishery_options();
  else if (a.world != "paper")
    throw InputError("--world: '" + a.world + "' (must be small or paper)");
  if (a.has_boats) o.boats = a.overrides.boats;
  if (a.has_stock) o.initial_stock = a.overrides.initial_stock;
  if (a.has_r) o.growth_rate = a.overrides.growth_rate;
  if (a.has_fmax) o.carrying_capacity = a.overrides.carrying_capacity;
  if (a.has_eta) o.efficiency = a.overrides.efficiency;
  if (a.has_zeta) o.effort_cost = a.overrides.effort_cost;
  if (a.has_gamma) o.gamma = a.overrides.gamma;
  if (a.has_end) o.end_below = a.overrides.end_below;
  if (a.has_seasons) o.max_seasons = a.overrides.max_seasons;
  if (a.growth == "pre-harvest")
    o.growth = FisheryGrowth::pre_harvest;
  else if (!a.growth.empty() && a.growth != "escapement")
    throw InputError("--growth: '" + a.growth + "' (must be escapement or pre-harvest)");
  o.validate();
  return o;
}

}  // namespace

void add_fishery_command(CLI::App& app, Runner& run) {
  auto* fishery = app.add_subcommand("fishery", "the fishery world of the paper (Section 5)");
  fishery->require_subcommand(1);
  auto* cmd = fishery->add_subcommand(
      "reference",
      "exact references on a stock grid: V*, pi*, Q*_j, the selfish Q~_j, pi~ and its value");
  auto a = std::make_shared<FisheryArgs>();
  cmd->add_option("--world", a->world, "small (n = 2, f(0) = 1500, exact on every stock) or paper")
      ->capture_default_str();
  auto flag = [&](const char* name, auto& field, bool& has, const char* help) {
    cmd->add_option(name, field, help)->each([&has](const std::string&) { has = true; });
  };
  flag("--boats", a->overrides.boats, a->has_boats, "override: n");
  cmd->get_option("--boats")->transform(decimal_integer(1, 1000));
  flag("--initial-stock", a->overrides.initial_stock, a->has_stock, "override: f(0)");
  cmd->get_option("--initial-stock")->transform(decimal_integer(0, kFisheryMaxStock));
  flag("--growth-rate", a->overrides.growth_rate, a->has_r, "override: R");
  flag("--carrying-capacity", a->overrides.carrying_capacity, a->has_fmax, "override: f_max");
  flag("--efficiency", a->overrides.efficiency, a->has_eta, "override: eta");
  flag("--effort-cost", a->overrides.effort_cost, a->has_zeta, "override: zeta");
  flag("--gamma", a->overrides.gamma, a->has_gamma, "override: gamma");
  flag("--end-below", a->overrides.end_below, a->has_end, "override: the episode ends below");
  cmd->get_option("--end-below")->transform(decimal_integer(1, kFisheryMaxStock));
  flag("--max-seasons", a->overrides.max_seasons, a->has_seasons, "override: seasons per episode");
  cmd->get_option("--max-seasons")->transform(decimal_integer(1, 1'000'000));
  cmd->add_option("--growth", a->growth, "escapement (default) or pre-harvest");
  cmd->add_option("--effort-levels", a->model.effort_levels, "effort levels per boat, 0..1")
      ->transform(decimal_integer(2, 1001))
      ->capture_default_str();
  a->model.stock_step = -1;  // the world's default, see run
  cmd->add_option("--stock-step", a->model.stock_step,
                  "stock grid spacing; 0 = every integer (default for small), 1000 for paper")
      ->transform(decimal_integer(0, kFisheryMaxStock));
  cmd->add_option("--actions", a->actions, "automatic, joint or symmetric-and-single")
      ->capture_default_str();
  cmd->add_option("--threads", a->model.threads, "model-building threads (0 = all cores)")
      ->transform(decimal_integer(0, kMaxThreads));
  cmd->add_option("--csv", a->csv, "write the policy and values per stock to this file");
  cmd->add_option("-o,--output", a->output, "the summary (Markdown); - = stdout")
      ->capture_default_str();
  cmd->callback([&run, a] {
    run = [a] {
      const FisheryOptions world = world_options(*a);
      FisheryModelOptions model = a->model;
      if (model.stock_step < 0) model.stock_step = a->world == "paper" ? 1000 : 0;
      if (a->actions == "joint")
        model.actions = FisheryActionSet::joint;
      else if (a->actions == "symmetric-and-single")
        model.actions = FisheryActionSet::symmetric_and_single;
      else if (a->actions != "automatic")
        throw InputError("--actions: '" + a->actions +
                         "' (must be automatic, joint or symmetric-and-single)");
      model.validate(world);  // exit 2 before any work
      // Values reach F / (1 - gamma) (F = the stock bound): ask for 1e-12 of that scale, as
      // an absolute 1e-9 is below double resolution at the paper's scale (V* ~ 3e5).
      OptimalOptions solver;
      solver.tolerance =
          1e-12 * static_cast<double>(fishery_stock_bound(world)) / (1 - world.gamma);
      const experiments::FisheryReference r = experiments::fishery_reference(world, model, solver);
      std::string text = "# Fishery references (" + a->world +
                         " world, n = " + std::to_string(world.boats) + ")\n\n" +
                         r.summary_markdown();
      emit(a->output, text);
      if (!a->csv.empty()) emit(a->csv, r.policy_csv());
      const bool ok = r.optimal.total.certificate.status == SolveStatus::converged &&
                      r.selfish.policy_values.certificate.status != SolveStatus::improper_policy;
      return ok ? 0 : 1;
    };
  });
}

}  // namespace qdecomp::cli

// qdecomp td-fixed-point (docs/cli.md): the exact limit of linear Sarsa(0) evaluation of a
// policy with the user's features (solvers/td_fixed_point.hpp), with the TD bias and the
// projection floors of Q^pi, Q*_j and Q~_j: the point a user's linear learner should reach.
#include <fmt/format.h>

#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/cli/output.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/mdp/state_text.hpp"
#include "qdecomp/oracle/features_io.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/td_fixed_point.hpp"

namespace qdecomp::cli {

namespace {

struct TdArgs {
  std::string model, features, policy = "pi*", epsilon = "0", weighting = "visits";
  std::vector<std::string> start_states;
  std::string format = "table", output;
};

Format td_format(const std::string& f) {
  if (f == "table") return Format::table;
  if (f == "csv") return Format::csv;
  if (f == "json") return Format::json;
  throw InputError("--format: unknown format '" + f + "' (table, csv or json)");
}

int run_td(const TdArgs& args) {
  const Format format = td_format(args.format);
  TdFixedPointOptions opt;
  if (args.weighting == "visits")
    opt.weighting = TdWeighting::visits;
  else if (args.weighting == "discounted")
    opt.weighting = TdWeighting::discounted;
  else
    throw InputError("--weighting: unknown weighting '" + args.weighting +
                     "' (visits or discounted)");
  std::string why;
  const auto eps = parse_rational(args.epsilon, &why);
  if (!eps || *eps < 0 || *eps > 1)
    throw InputError("--epsilon: '" + args.epsilon + "' is not an exact number in [0, 1]" +
                     (why.empty() ? "" : " (" + why + ")"));
  refuse_overlapping_files({{"MODEL", args.model}, {"--features", args.features}},
                           {{"-o", args.output}});
  const auto mdp = read_model_file(args.model);
  const auto phi = oracle::read_features_file(args.features, mdp);
  for (const auto& name : args.start_states)
    opt.start_states.push_back(find_state(mdp, "--start-states", name));
  for (int s : opt.start_states)
    if (mdp.is_terminal(s))
      throw InputError("--start-states: state '" + mdp.state_label(s) + "' is terminal");
  Policy<Rational> base;
  std::string policy_text;
  if (args.policy == "pi*" || args.policy == "pi~") {
    base = reference_policy(mdp, args.policy == "pi*", &policy_text);
  } else {
    base = read_policy_file(args.policy, mdp);
    policy_text = args.policy;
  }
  const Policy<Rational> pi = *eps == 0 ? base : epsilon_soft(mdp, base, *eps);
  if (*eps != 0) policy_text += ", epsilon-soft with epsilon = " + format_rational(*eps);

  const auto td = td_fixed_point(mdp, pi, phi, opt);
  const bool ok = td.certificate.status == SolveStatus::converged;
  ReferenceFloors floors;
  if (ok) floors = reference_floors(mdp, phi, td.pair_weight);
  const auto& floor_star = floors.optimal;
  const auto& floor_tilde = floors.selfish;
  const int K = mdp.num_components(), F = phi.num_features;
  auto feature_name = [&](int f) {
    return phi.names.empty() ? "phi" + std::to_string(f + 1) : phi.names[f];
  };
  auto num = [](double x) { return fmt::format("{:.6g}", x); };
  std::ostringstream os;
  if (format == Format::table) {
    std::string comps;
    for (int j = 0; j < K; ++j) comps += (j ? ", " : "") + mdp.component_names()[j];
    os << fmt::format("model {}: {} states, {} actions, {} components ({}), gamma = {}\n",
                      args.model, mdp.num_states(), mdp.num_actions(), K, comps,
                      show_with_decimal(mdp.gamma()));
    os << "policy: " << policy_text << "\n";
    os << "weighting D: " << td.weighting
       << (opt.weighting == TdWeighting::visits ? " (expected visits per episode"
                                                : " (discounted occupancy")
       << " from a uniform start state)\n";
    os << "features: " << F << " (" << args.features << ")\n";
    os << "status: " << to_string(td.certificate.status) << " (" << td.certificate.method << "; "
       << td.certificate.message << ")\n";
    if (ok) {
      Table t;
      t.header = {"component", "feature", "theta*", "projection w"};
      for (int j = 0; j < K; ++j)
        for (int f = 0; f < F; ++f) {
          const Rational& th = td.theta[static_cast<std::size_t>(j) * F + f];
          const Rational& w = td.projection_weights[static_cast<std::size_t>(j) * F + f];
          t.rows.push_back({mdp.component_names()[j], feature_name(f), show_with_decimal(th),
                            show_with_decimal(w)});
        }
      os << "\ntheta* solves Phi theta = Pi_D T^pi Phi theta (the limit of linear Sarsa(0) "
            "evaluation); w: the best D-norm fit of Q_j^pi:\n"
         << t.render();
      Table d;
      d.header = {"component",      "TD - Q^pi rms",  "TD - Q^pi max", "floor Q^pi rms",
                  "floor Q^pi max", "floor Q*_j rms", "floor Q~_j rms"};
      for (int j = 0; j < K; ++j)
        d.rows.push_back({mdp.component_names()[j], num(td.td_bias[j].rms), num(td.td_bias[j].max),
                          num(td.floor[j].rms), num(td.floor[j].max),
                          floor_star.empty() ? "-" : num(floor_star[j].rms),
                          floor_tilde.empty() ? "-" : num(floor_tilde[j].rms)});
      os << "\ndistances in the D-norm sqrt(sum d x^2 / sum d) (rms) and over the pairs with d >= "
            "1e-3 sum d (max); floor = ||Pi_D Q - Q||:\n"
         << d.render();
    }
  } else if (format == Format::csv) {
    os << csv_line(
        {"kind", "component", "feature", "state", "action", "value", "text", "rms", "max"});
    if (ok) {
      for (int j = 0; j < K; ++j)
        for (int f = 0; f < F; ++f) {
          const Rational& th = td.theta[static_cast<std::size_t>(j) * F + f];
          os << csv_line({"theta", mdp.component_names()[j], feature_name(f), "", "",
                          show(to_double_nearest(th)), format_rational(th), "", ""});
          const Rational& w = td.projection_weights[static_cast<std::size_t>(j) * F + f];
          os << csv_line({"projection_weight", mdp.component_names()[j], feature_name(f), "", "",
                          show(to_double_nearest(w)), format_rational(w), "", ""});
        }
      for (int j = 0; j < K; ++j) {
        auto row = [&](const std::string& kind, const WeightedDistance& x) {
          os << csv_line(
              {kind, mdp.component_names()[j], "", "", "", "", "", show(x.rms), show(x.max)});
        };
        row("td_bias", td.td_bias[j]);
        row("floor_q_pi", td.floor[j]);
        if (!floor_star.empty()) row("floor_q_star", floor_star[j]);
        if (!floor_tilde.empty()) row("floor_q_tilde", floor_tilde[j]);
      }
      for (int s = 0; s < mdp.num_states(); ++s) {
        if (mdp.is_terminal(s)) continue;
        for (int a : mdp.available_actions(s)) {
          const Rational& d = td.pair_weight[mdp.pair(s, a)];
          os << csv_line({"pair_weight", "", "", mdp.state_label(s), mdp.action_label(a),
                          show(to_double_nearest(d)), format_rational(d), "", ""});
        }
      }
    }
  } else {
    using nlohmann::json;
    json j;
    j["model"] = {{"path", args.model},
                  {"states", mdp.num_states()},
                  {"actions", mdp.action_names()},
                  {"components", mdp.component_names()},
                  {"gamma", format_rational(mdp.gamma())}};
    j["policy"] = policy_text;
    j["epsilon"] = format_rational(*eps);
    j["weighting"] = td.weighting;
    std::vector<std::string> names;
    for (int f = 0; f < F; ++f) names.push_back(feature_name(f));
    j["features"] = names;
    j["certificate"] = to_json(td.certificate);
    if (ok) {
      json comps = json::array();
      for (int c = 0; c < K; ++c) {
        json theta = json::array(), w = json::array();
        for (int f = 0; f < F; ++f) {
          const Rational& th = td.theta[static_cast<std::size_t>(c) * F + f];
          const Rational& pw = td.projection_weights[static_cast<std::size_t>(c) * F + f];
          theta.push_back({{"value", to_double_nearest(th)}, {"text", format_rational(th)}});
          w.push_back({{"value", to_double_nearest(pw)}, {"text", format_rational(pw)}});
        }
        auto dist = [](const WeightedDistance& x) { return json{{"rms", x.rms}, {"max", x.max}}; };
        json entry = {{"component", mdp.component_names()[c]},
                      {"theta", theta},
                      {"projection_weights", w},
                      {"td_bias", dist(td.td_bias[c])},
                      {"floor_q_pi", dist(td.floor[c])}};
        entry["floor_q_star"] = floor_star.empty() ? json(nullptr) : dist(floor_star[c]);
        entry["floor_q_tilde"] = floor_tilde.empty() ? json(nullptr) : dist(floor_tilde[c]);
        comps.push_back(entry);
      }
      j["components"] = comps;
      json pairs = json::array();
      for (int s = 0; s < mdp.num_states(); ++s) {
        if (mdp.is_terminal(s)) continue;
        for (int a : mdp.available_actions(s)) {
          const auto p = mdp.pair(s, a);
          json qpi = json::array(), qtd = json::array();
          for (int c = 0; c < K; ++c) {
            qpi.push_back(to_double_nearest(td.policy_values.Q(c, s, a)));
            qtd.push_back(to_double_nearest(td.q_td[c * mdp.num_pairs() + p]));
          }
          pairs.push_back({{"state", mdp.state_label(s)},
                           {"action", mdp.action_label(a)},
                           {"weight", format_rational(td.pair_weight[p])},
                           {"q_pi", qpi},
                           {"q_td", qtd}});
        }
      }
      j["pairs"] = pairs;
    }
    os << j.dump(2) << "\n";
  }
  emit(args.output, os.str());
  if (!ok)
    std::cerr << "qdecomp td-fixed-point: " << to_string(td.certificate.status) << ": "
              << td.certificate.message << "\n";
  return ok ? 0 : 1;
}

}  // namespace

void add_td_command(CLI::App& app, Runner& run) {
  auto a = std::make_shared<TdArgs>();
  auto* cmd = app.add_subcommand(
      "td-fixed-point",
      "The exact limit of linear Sarsa(0) evaluation of a policy with your features (the "
      "projected TD fixed point), with the TD bias and the projection floors of Q^pi, Q*_j and "
      "Q~_j; exact rational arithmetic");
  cmd->add_option("model", a->model, "model file (.qdm)")->required();
  cmd->add_option("--features", a->features, "feature file (docs/formats.md, \"Features\")")
      ->required();
  cmd->add_option("--policy", a->policy, "pi* | pi~ | a policy file (.qdp); default pi*");
  cmd->add_option("--epsilon", a->epsilon,
                  "evaluate the epsilon-soft policy (1 - epsilon) pi + epsilon uniform, exact in "
                  "[0, 1] (default 0)");
  cmd->add_option("--weighting", a->weighting,
                  "visits (expected visits per episode: episodic TD's sampling distribution) | "
                  "discounted (discounted occupancy); default visits");
  cmd->add_option("--start-states", a->start_states,
                  "start states, uniform (names or indices; default every non-terminal state)")
      ->delimiter(',');
  cmd->add_option("--format", a->format, "table | csv | json (default table)");
  cmd->add_option("-o,--output", a->output, "write to FILE (atomically) instead of stdout");
  cmd->callback([&run, a] { run = [a] { return run_td(*a); }; });
}

}  // namespace qdecomp::cli

// qdecomp validate / solve.
#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <sstream>

#include "cli/commands.hpp"
#include "cli/memory.hpp"
#include "cli/output.hpp"
#include "mdp/model_io.hpp"
#include "solvers/components.hpp"

namespace qdecomp::cli {
namespace {

struct SolveOptions {
  std::string model;
  std::string what = "all";  // optimal | selfish | evaluate | all
  std::string policy;
  bool exact = false;
  std::string format = "table";
  std::string method = "auto";
  double tolerance = 1e-9;
  std::string output;
  std::vector<std::string> states;
  double memory_limit_gib = kDefaultMemoryLimitGiB;
  bool timings = false;
};

/// Wall-clock seconds of the phases of one solve (--timings), printed to stderr at the end.
class PhaseTimes {
 public:
  explicit PhaseTimes(bool enabled) : enabled_(enabled) {}
  /// Closes the phase that ran since the previous mark.
  void mark(const std::string& phase) {
    const auto now = std::chrono::steady_clock::now();
    phases_.emplace_back(phase, std::chrono::duration<double>(now - last_).count());
    last_ = now;
  }
  void print() const {
    if (!enabled_) return;
    double total = 0;
    std::string line = "timings:";
    for (const auto& [phase, seconds] : phases_) {
      line += fmt::format(" {} {:.3f} s,", phase, seconds);
      total += seconds;
    }
    std::cerr << line << fmt::format(" total {:.3f} s\n", total);
  }

 private:
  bool enabled_;
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
  std::vector<std::pair<std::string, double>> phases_;
};

Format parse_format(const std::string& f) {
  if (f == "table") return Format::table;
  if (f == "csv") return Format::csv;
  if (f == "json") return Format::json;
  throw InputError("--format: unknown format '" + f + "' (table, csv or json)");
}

template <class Scalar>
std::vector<int> selected_states(const DecomposedMdp<Scalar>& mdp,
                                 const std::vector<std::string>& names, Format f,
                                 std::string* note) {
  std::vector<int> out;
  if (names.empty()) {
    const int limit = f == Format::table && mdp.num_states() > 50 ? 20 : mdp.num_states();
    for (int s = 0; s < limit; ++s) out.push_back(s);
    if (limit < mdp.num_states())
      *note =
          fmt::format("(showing the first {} of {} states; use --states or --format csv for more)",
                      limit, mdp.num_states());
    return out;
  }
  for (const auto& n : names) {
    int found = -1;
    for (int s = 0; s < mdp.num_states() && found < 0; ++s)
      if (mdp.state_label(s) == n) found = s;
    if (found < 0) {
      std::size_t pos = 0;
      int idx = -1;
      try {
        idx = std::stoi(n, &pos);
      } catch (...) {
        pos = 0;
      }
      if (pos != n.size() || idx < 0 || idx >= mdp.num_states())
        throw InputError("--states: no state '" + n + "' in the model");
      found = idx;
    }
    out.push_back(found);
  }
  return out;
}

template <class Scalar>
nlohmann::json jvalue(const Scalar& x) {
  if constexpr (ScalarTraits<Scalar>::is_exact)
    return nlohmann::json{{"exact", format_rational(x)}, {"decimal", to_double_nearest(x)}};
  else
    return nlohmann::json(x);
}

/// Collects the output of one solve in the three formats.
template <class Scalar>
class Report {
 public:
  Report(const DecomposedMdp<Scalar>& mdp, Format f, std::vector<int> states)
      : mdp_(mdp), format_(f), states_(std::move(states)) {}

  void header(const std::string& model_path) {
    const auto& comps = mdp_.component_names();
    std::string names;
    for (std::size_t j = 0; j < comps.size(); ++j) names += (j ? ", " : "") + comps[j];
    text_ << fmt::format("model {} ({}): {} states, {} actions, {} components ({}), gamma = {}\n",
                         model_path, mdp_.name().empty() ? "unnamed" : mdp_.name(),
                         mdp_.num_states(), mdp_.num_actions(), comps.size(), names,
                         show_with_decimal(mdp_.gamma()));
    text_ << "arithmetic: "
          << (ScalarTraits<Scalar>::is_exact ? "exact rational" : "double, certified bounds")
          << "\n";
    json_["model"] = {{"file", model_path},
                      {"name", mdp_.name()},
                      {"states", mdp_.num_states()},
                      {"actions", mdp_.action_names()},
                      {"components", comps},
                      {"gamma", jvalue(mdp_.gamma())},
                      {"arithmetic", ScalarTraits<Scalar>::is_exact ? "exact" : "double"}};
    csv_ << csv_line({"section", "quantity", "component", "state", "action", "value", "decimal",
                      "bound", "accuracy", "flags"});
  }

  void note(const std::string& n) {
    if (!n.empty()) text_ << n << "\n";
  }

  void optimal(const OptimalComponents<Scalar>& r) {
    const int K = mdp_.num_components();
    text_ << "\n== Q* (total reward, eq. 1) and Q*_j = Q_j^{pi*} (eq. 4; the limit of local Sarsa) "
             "==\n";
    text_ << "certificate (Q*): " << describe(r.total.certificate) << "\n";
    nlohmann::json j;
    j["certificate_total"] = to_json(r.total.certificate);
    j["certificate"] = to_json(r.certificate);
    j["tie_rule"] = r.total.tie_rule;
    if (!r.total.certificate.has_values()) {
      json_["optimal"] = j;
      return;
    }
    text_ << "certificate (Q*_j): " << describe(r.components.certificate) << "\n";
    j["certificate_components"] = to_json(r.components.certificate);
    text_ << "tie rule: " << r.total.tie_rule
          << (r.total.policy_certified_optimal ? " (no ties: pi* is unique)\n" : "\n");
    Table t;
    t.header = {"state", "action", "Q*"};
    for (int c = 0; c < K; ++c) t.header.push_back("Q*_" + mdp_.component_names()[c]);
    t.header.push_back("");
    nlohmann::json rows = nlohmann::json::array();
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      for (int a = 0; a < mdp_.num_actions(); ++a) {
        if (!mdp_.is_available(s, a)) continue;
        std::vector<std::string> row;
        if (want_text_) row = {mdp_.state_label(s), mdp_.action_label(a), show(r.total.Q(s, a))};
        nlohmann::json jr;
        if (want_json_)
          jr = nlohmann::json{{"state", mdp_.state_label(s)},
                              {"action", mdp_.action_label(a)},
                              {"Q", jvalue(r.total.Q(s, a))}};
        const bool tied = is_tied(r.total.tied[s], a);
        const std::string flags = flag_list(r.total.policy[s] == a ? "pi*" : "", tied);
        add_csv("optimal", "Q*", "total", s, a, r.total.Q(s, a), r.total.certificate.bound,
                r.total.certificate, flags);
        const bool have = r.components.certificate.has_values();
        nlohmann::json jc;
        for (int c = 0; c < K; ++c) {
          if (have) {
            if (want_text_) row.push_back(show(r.components.Q(c, s, a)));
            if (want_json_) jc[mdp_.component_names()[c]] = jvalue(r.components.Q(c, s, a));
            add_csv("optimal", "Q*_j", mdp_.component_names()[c], s, a, r.components.Q(c, s, a),
                    component_bound(r.components, c), r.components.certificate, flags);
          } else {
            if (want_text_) row.push_back("-");
          }
        }
        if (want_json_) jr["Q_j"] = jc;
        std::string mark;
        if (r.total.policy[s] == a) mark = "pi*";
        if (tied) mark += mark.empty() ? "tie" : " (tie)";
        if (want_json_) jr["pi_star"] = r.total.policy[s] == a;
        if (want_json_) jr["tied"] = tied;
        if (want_text_) row.push_back(mark);
        if (want_text_) t.rows.push_back(row);
        if (want_json_) rows.push_back(jr);
      }
    }
    text_ << t.render();
    text_ << "pi*:" << policy_line(r.total.policy) << "\n";
    for (int s : states_)
      if (r.total.tied[s].size() > 1 && r.components.certificate.has_values()) {
        text_ << fmt::format("  tie at {}: ", mdp_.state_label(s));
        for (int a : r.total.tied[s]) text_ << mdp_.action_label(a) << " ";
        text_ << "are optimal within the certified error; Q*_j(s, .) over them ranges:";
        for (int c = 0; c < K; ++c)
          text_ << fmt::format(
              " {} [{}, {}]", mdp_.component_names()[c],
              show(r.range_lo[static_cast<std::size_t>(c) * mdp_.num_states() + s]),
              show(r.range_hi[static_cast<std::size_t>(c) * mdp_.num_states() + s]));
        text_ << "\n";
      }
    j["q"] = rows;
    j["policy"] = policy_json(r.total.policy);
    json_["optimal"] = j;
    if (want_csv_)
      for (int s : states_)
        if (!mdp_.is_terminal(s))
          csv_ << csv_line({"optimal", "pi*", "", mdp_.state_label(s),
                            mdp_.action_label(r.total.policy[s]), "", "", "", "",
                            r.total.tied[s].size() > 1 ? "tie" : ""});
  }

  void selfish(const SelfishComponents<Scalar>& r) {
    const int K = mdp_.num_components();
    text_ << "\n== Q~_j: each component's own optimum (eq. 3; the limit of local Q-learning) and "
             "pi~ = argmax "
             "sum_j Q~_j ==\n";
    nlohmann::json j;
    j["certificate"] = to_json(r.certificate);
    j["certificates_selfish"] = nlohmann::json::array();
    for (int c = 0; c < static_cast<int>(r.selfish.size()); ++c) {
      text_ << "certificate (Q~_" << mdp_.component_names()[c]
            << "): " << describe(r.selfish[c].certificate) << "\n";
      j["certificates_selfish"].push_back(to_json(r.selfish[c].certificate));
    }
    if (static_cast<int>(r.selfish.size()) < K || r.policy.empty()) {
      json_["selfish"] = j;
      return;
    }
    // bound of a sum: the sum of the component bounds (plus the rounding of the K-1 additions)
    double sum_bound = 0;
    Certificate sum_cert;
    sum_cert.accuracy = Accuracy::exact;
    for (const auto& c : r.selfish) {
      sum_bound += c.certificate.bound;
      sum_cert.accuracy = weakest(sum_cert.accuracy, c.certificate.accuracy);
    }
    sum_bound *= 1 + 1e-15 * K;
    Table t;
    t.header = {"state", "action"};
    for (int c = 0; c < K; ++c) t.header.push_back("Q~_" + mdp_.component_names()[c]);
    t.header.push_back("sum_j Q~_j");
    t.header.push_back("");
    nlohmann::json rows = nlohmann::json::array();
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      for (int a = 0; a < mdp_.num_actions(); ++a) {
        if (!mdp_.is_available(s, a)) continue;
        std::vector<std::string> row;
        if (want_text_) row = {mdp_.state_label(s), mdp_.action_label(a)};
        nlohmann::json jr;
        if (want_json_)
          jr = nlohmann::json{{"state", mdp_.state_label(s)}, {"action", mdp_.action_label(a)}};
        nlohmann::json jc;
        std::string mark;
        const bool tied = is_tied(r.tied[s], a);
        for (int c = 0; c < K; ++c) {
          if (want_text_) row.push_back(show(r.selfish[c].Q(s, a)));
          if (want_json_) jc[mdp_.component_names()[c]] = jvalue(r.selfish[c].Q(s, a));
          add_csv("selfish", "Q~_j", mdp_.component_names()[c], s, a, r.selfish[c].Q(s, a),
                  r.selfish[c].certificate.bound, r.selfish[c].certificate,
                  flag_list(r.selfish[c].policy[s] == a ? "best" : "",
                            is_tied(r.selfish[c].tied[s], a)));
          if (r.selfish[c].policy[s] == a)
            mark += (mark.empty() ? "" : ", ") + ("best for " + mdp_.component_names()[c]);
        }
        const Scalar sum = r.selfish_sum(s, a);
        if (want_text_) row.push_back(show(sum));
        add_csv("selfish", "sum_j Q~_j", "total", s, a, sum, sum_bound, sum_cert,
                flag_list(r.policy[s] == a ? "pi~" : "", tied));
        if (r.policy[s] == a) mark = "pi~" + (mark.empty() ? "" : ", " + mark);
        if (tied) mark += mark.empty() ? "tie" : " (tie)";
        if (want_text_) row.push_back(mark);
        if (want_json_) jr["Q_j"] = jc;
        if (want_json_) jr["sum"] = jvalue(sum);
        if (want_json_) jr["pi_tilde"] = r.policy[s] == a;
        if (want_json_) jr["tied"] = tied;
        if (want_text_) t.rows.push_back(row);
        if (want_json_) rows.push_back(jr);
      }
    }
    text_ << t.render();
    text_ << "pi~:" << policy_line(r.policy) << " (tie rule: " << r.tie_rule << ")\n";
    j["tie_rule"] = r.tie_rule;
    j["q"] = rows;
    j["policy"] = policy_json(r.policy);
    text_ << "value of pi~ per component (what local Q-learning really earns): "
          << describe(r.policy_values.certificate) << "\n";
    j["policy_value_certificate"] = to_json(r.policy_values.certificate);
    if (r.policy_values.certificate.has_values()) {
      Table v;
      v.header = {"state"};
      for (int c = 0; c < K; ++c) v.header.push_back("V^pi~_" + mdp_.component_names()[c]);
      v.header.push_back("V^pi~");
      v.header.push_back("V*");
      v.header.push_back("loss V* - V^pi~");
      nlohmann::json vr = nlohmann::json::array();
      for (int s : states_) {
        if (mdp_.is_terminal(s)) continue;
        std::vector<std::string> row;
        if (want_text_) row = {mdp_.state_label(s)};
        nlohmann::json jr;
        if (want_json_) jr = nlohmann::json{{"state", mdp_.state_label(s)}};
        for (int c = 0; c < K; ++c) {
          if (want_text_) row.push_back(show(r.policy_values.V(c, s)));
          if (want_json_) jr["V_j"][mdp_.component_names()[c]] = jvalue(r.policy_values.V(c, s));
          add_csv("selfish", "V^pi~_j", mdp_.component_names()[c], s, -1, r.policy_values.V(c, s),
                  component_bound(r.policy_values, c), r.policy_values.certificate, "");
        }
        if (want_text_) row.push_back(show(r.policy_values.total_v(s)));
        if (!r.loss.empty()) {
          if (want_text_) row.push_back(show(r.optimal_total.v[s]));
          if (want_text_) row.push_back(show(r.loss[s]));
          if (want_json_) jr["V_star"] = jvalue(r.optimal_total.v[s]);
          if (want_json_) jr["loss"] = jvalue(r.loss[s]);
          double loss_bound = r.optimal_total.certificate.bound;
          for (int c = 0; c < K; ++c) loss_bound += component_bound(r.policy_values, c);
          Certificate loss_cert;
          loss_cert.accuracy =
              weakest(r.optimal_total.certificate.accuracy, r.policy_values.certificate.accuracy);
          add_csv("selfish", "loss", "total", s, -1, r.loss[s], loss_bound * (1 + 1e-15 * (K + 1)),
                  loss_cert, "");
        }
        if (want_text_) v.rows.push_back(row);
        if (want_json_) vr.push_back(jr);
      }
      text_ << v.render();
      j["policy_values"] = vr;
    }
    json_["selfish"] = j;
    if (want_csv_)
      for (int s : states_)
        if (!mdp_.is_terminal(s))
          csv_ << csv_line({"selfish", "pi~", "", mdp_.state_label(s),
                            mdp_.action_label(r.policy[s]), "", "", "", "",
                            r.tied[s].size() > 1 ? "tie" : ""});
  }

  void evaluation(const ComponentValues<Scalar>& r, const std::string& policy_path) {
    const int K = mdp_.num_components();
    text_ << "\n== Q_j^pi for the policy in " << policy_path << " ==\n";
    text_ << "certificate: " << describe(r.certificate) << "\n";
    nlohmann::json j;
    j["certificate"] = to_json(r.certificate);
    j["policy_file"] = policy_path;
    if (r.certificate.has_values()) {
      Table t;
      t.header = {"state", "action"};
      for (int c = 0; c < K; ++c) t.header.push_back("Q^pi_" + mdp_.component_names()[c]);
      t.header.push_back("Q^pi");
      nlohmann::json rows = nlohmann::json::array();
      for (int s : states_) {
        if (mdp_.is_terminal(s)) continue;
        for (int a = 0; a < mdp_.num_actions(); ++a) {
          if (!mdp_.is_available(s, a)) continue;
          std::vector<std::string> row;
          if (want_text_) row = {mdp_.state_label(s), mdp_.action_label(a)};
          nlohmann::json jr;
          if (want_json_)
            jr = nlohmann::json{{"state", mdp_.state_label(s)}, {"action", mdp_.action_label(a)}};
          for (int c = 0; c < K; ++c) {
            if (want_text_) row.push_back(show(r.Q(c, s, a)));
            if (want_json_) jr["Q_j"][mdp_.component_names()[c]] = jvalue(r.Q(c, s, a));
            add_csv("evaluate", "Q^pi_j", mdp_.component_names()[c], s, a, r.Q(c, s, a),
                    component_bound(r, c), r.certificate, "");
          }
          if (want_text_) row.push_back(show(r.total_q(s, a)));
          if (want_json_) jr["Q"] = jvalue(r.total_q(s, a));
          if (want_text_) t.rows.push_back(row);
          if (want_json_) rows.push_back(jr);
        }
      }
      text_ << t.render();
      Table v;
      v.header = {"state"};
      for (int c = 0; c < K; ++c) v.header.push_back("V^pi_" + mdp_.component_names()[c]);
      v.header.push_back("V^pi");
      for (int s : states_) {
        std::vector<std::string> row;
        if (want_text_) row = {mdp_.state_label(s)};
        for (int c = 0; c < K; ++c) {
          if (want_text_) row.push_back(show(r.V(c, s)));
          add_csv("evaluate", "V^pi_j", mdp_.component_names()[c], s, -1, r.V(c, s),
                  component_bound(r, c), r.certificate, "");
        }
        if (want_text_) row.push_back(show(r.total_v(s)));
        if (want_text_) v.rows.push_back(row);
      }
      text_ << v.render();
      j["q"] = rows;
    }
    json_["evaluate"] = j;
  }

  std::string render() const {
    switch (format_) {
      case Format::table:
        return text_.str();
      case Format::csv:
        return csv_.str();
      case Format::json:
        return json_.dump(2) + "\n";
    }
    return {};
  }

 private:
  std::string policy_line(const std::vector<int>& policy) const {
    std::string l;
    int shown = 0;
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      if (++shown > 30) {
        l += " ...";
        break;
      }
      l += " " + mdp_.state_label(s) + "->" + mdp_.action_label(policy[s]);
    }
    return l;
  }
  nlohmann::json policy_json(const std::vector<int>& policy) const {
    nlohmann::json p = nlohmann::json::object();
    for (int s = 0; s < mdp_.num_states(); ++s)
      if (!mdp_.is_terminal(s)) p[mdp_.state_label(s)] = mdp_.action_label(policy[s]);
    return p;
  }
  /// Per-component bound (rationals: the vector holds zeros; missing entries are unproven).
  static double component_bound(const ComponentValues<Scalar>& r, int c) {
    return static_cast<std::size_t>(c) < r.component_bound.size()
               ? r.component_bound[c]
               : std::numeric_limits<double>::infinity();
  }
  /// Whether action a is one of several tied at its state.
  static bool is_tied(const std::vector<int>& tied, int a) {
    return tied.size() > 1 && std::find(tied.begin(), tied.end(), a) != tied.end();
  }
  static std::string flag_list(const std::string& first, bool tied) {
    if (!tied) return first;
    return first.empty() ? "tie" : first + " tie";
  }
  /// One value row. The bound column is a bound only where the accuracy is exact (0) or
  /// certified; an estimated value gets "inf" (its estimate is in the certificate's message),
  /// so that no printed bound claims what was not proven.
  void add_csv(const std::string& section, const std::string& quantity,
               const std::string& component, int s, int a, const Scalar& value, double bound,
               const Certificate& cert, const std::string& flags) {
    if (!want_csv_) return;
    std::string b;
    if (cert.accuracy == Accuracy::exact)
      b = "0";
    else if (cert.accuracy == Accuracy::certified_bound)
      b = show_bound(bound);
    else
      b = "inf";
    csv_ << csv_line({section, quantity, component, mdp_.state_label(s),
                      a >= 0 ? mdp_.action_label(a) : "", show(value), show(approx(value)), b,
                      to_string(cert.accuracy), flags});
  }

  const DecomposedMdp<Scalar>& mdp_;
  Format format_;
  /// Only the requested format's rows are built (the others cost as much as the solve on large
  /// models: docs/performance.md, "Solve phases").
  const bool want_text_ = format_ == Format::table, want_json_ = format_ == Format::json,
             want_csv_ = format_ == Format::csv;
  std::vector<int> states_;
  std::ostringstream text_, csv_;
  nlohmann::json json_;
};

template <class Scalar>
int run_solve(const DecomposedMdp<Scalar>& mdp, const DecomposedMdp<Rational>* exact_mdp,
              const SolveOptions& o, PhaseTimes& times) {
  const Format f = parse_format(o.format);
  OptimalOptions opt;
  // auto: value iteration first (the faster on every benchmark of docs/performance.md, "Towards
  // --method auto"), and policy iteration when its certificate misses the request (near ties
  // left unresolved, W3); pi and vi: as asked
  const bool automatic = o.method == "auto" && !ScalarTraits<Scalar>::is_exact;
  opt.method = o.method == "pi" ? OptimalMethod::policy_iteration : OptimalMethod::value_iteration;
  opt.tolerance = o.tolerance;
  opt.evaluation.tolerance = o.tolerance;  // --what evaluate
  opt.validate();
  OptimalOptions pi_opt = opt;
  pi_opt.method = OptimalMethod::policy_iteration;
  auto fallback_note = [](Certificate& c, const Certificate& first) {
    c.message = "--method auto: value iteration missed the request (" +
                std::string(to_string(first.status)) + ", bound " + show_bound(first.bound) +
                "), so policy iteration" + (c.message.empty() ? "" : "; " + c.message);
  };
  std::string note;
  Report<Scalar> rep(mdp, f, selected_states(mdp, o.states, f, &note));
  rep.header(o.model);
  rep.note(note);
  bool all_ok = true;
  auto ok = [&](const Certificate& c) {
    // exit 0 only when every reported value meets its requested accuracy (docs/solvers.md; the
    // solvers mark a bound above the tolerance not-converged, require_tolerance)
    all_ok = all_ok && c.meets_request();
  };
  std::optional<OptimalValues<Scalar>> total;
  if (o.what == "optimal" || o.what == "all") {
    auto r = optimal_components(mdp, opt);
    if (automatic && !r.certificate.meets_request()) {
      const Certificate first = r.certificate;
      r = optimal_components(mdp, pi_opt);
      fallback_note(r.certificate, first);
      fallback_note(r.total.certificate, first);  // shown in every format
    }
    times.mark("solve optimal");
    ok(r.certificate);
    rep.optimal(r);
    times.mark("report optimal");
    total = r.total;
  }
  if (o.what == "selfish" || o.what == "all") {
    auto r = selfish_components(mdp, opt, total ? &*total : nullptr);
    if (automatic && !r.certificate.meets_request()) {
      const Certificate first = r.certificate;
      r = selfish_components(mdp, pi_opt, total ? &*total : nullptr);
      fallback_note(r.certificate, first);
      for (auto& c : r.selfish) fallback_note(c.certificate, first);
    }
    times.mark("solve selfish");
    ok(r.certificate);
    rep.selfish(r);
    times.mark("report selfish");
  }
  if (o.what == "evaluate") {
    Policy<Rational> exact_policy = read_policy_file(o.policy, *exact_mdp);  // read for evaluate
    ComponentValues<Scalar> r;
    if constexpr (ScalarTraits<Scalar>::is_exact) {
      r = evaluate_policy(mdp, exact_policy, opt.evaluation);
    } else {
      r = evaluate_policy(mdp, policy_to_double(exact_policy), opt.evaluation);
    }
    times.mark("evaluate");
    ok(r.certificate);
    rep.evaluation(r, o.policy);
    times.mark("report evaluate");
  }
  const std::string out = rep.render();
  times.mark("render");
  emit(o.output, out);
  times.mark("write");
  times.print();
  return all_ok ? 0 : 1;
}

}  // namespace

void add_validate_command(CLI::App& app, Runner& run) {
  auto model = std::make_shared<std::string>();
  auto* cmd =
      app.add_subcommand("validate", "Read a model file and check it (exit 0 if valid, 2 if not)");
  cmd->add_option("MODEL", *model, "model file (.qdm)")->required();
  cmd->callback([&run, model] {
    run = [model] {
      const auto mdp = read_model_file(*model);
      int terminal = 0;
      for (int s = 0; s < mdp.num_states(); ++s) terminal += mdp.is_terminal(s);
      std::cout << fmt::format(
          "{}: valid: {} states ({} terminal), {} actions, {} components, {} transitions, gamma = "
          "{}\n",
          *model, mdp.num_states(), terminal, mdp.num_actions(), mdp.num_components(),
          mdp.num_entries(), show_with_decimal(mdp.gamma()));
      if (!mdp.double_conversion_issue().empty())
        std::cout << "note: valid, but not solvable in double (solve it with --exact): "
                  << mdp.double_conversion_issue() << "\n";
      return 0;
    };
  });
}

void add_solve_command(CLI::App& app, Runner& run) {
  auto o = std::make_shared<SolveOptions>();
  auto* cmd =
      app.add_subcommand("solve",
                         "Exact references: Q*, Q*_j, pi* (optimal), Q~_j, pi~, V^pi~ (selfish), "
                         "Q_j^pi (evaluate), each with its certificate");
  cmd->add_option("MODEL", o->model, "model file (.qdm)")->required();
  cmd->add_option("--what", o->what, "optimal | selfish | evaluate | all")
      ->check(CLI::IsMember({"optimal", "selfish", "evaluate", "all"}))
      ->capture_default_str();
  cmd->add_option("--policy", o->policy, "policy file (.qdp) for --what evaluate");
  cmd->add_flag("--exact", o->exact, "solve in exact rational arithmetic (small models)");
  cmd->add_option("--format", o->format, "table | csv | json")
      ->check(CLI::IsMember({"table", "csv", "json"}))
      ->capture_default_str();
  cmd->add_option("--method", o->method,
                  "auto (value iteration, then policy iteration if its certificate misses the "
                  "request) | pi (policy iteration) | vi (value iteration); double only")
      ->check(CLI::IsMember({"auto", "pi", "vi"}))
      ->capture_default_str();
  cmd->add_option("--tolerance", o->tolerance, "target certified bound (absolute), double only")
      ->capture_default_str();
  cmd->add_option("--states", o->states,
                  "states to show (indices or names); default all (tables: first 20 if > 50)")
      ->delimiter(',');
  cmd->add_option("-o,--output", o->output, "write to this file (atomically) instead of stdout");
  add_memory_limit_option(cmd, o->memory_limit_gib);
  cmd->add_flag("--timings", o->timings,
                "print the wall-clock seconds of each phase (read, convert, solve, report, render, "
                "write) to stderr");
  cmd->callback([&run, o] {
    run = [o] {
      if (o->what == "evaluate" && o->policy.empty())
        throw InputError("--what evaluate needs --policy FILE");
      if (o->what != "evaluate" && !o->policy.empty())
        throw InputError("--policy is only used with --what evaluate");
      if (!(o->tolerance > 0) || !std::isfinite(o->tolerance))
        throw InputError("--tolerance: must be a finite number > 0");
      PhaseTimes times(o->timings);
      if (!o->exact && o->what != "evaluate") {
        // no exact model needed: the double reader (bitwise the exact one's conversion,
        // without rationals when the numbers allow; model_io.hpp)
        const auto mdp = read_model_file_double(o->model);
        times.mark("read");
        check_memory("solve", estimate_solve(mdp, o->what), o->memory_limit_gib);
        return run_solve(mdp, static_cast<const DecomposedMdp<Rational>*>(nullptr), *o, times);
      }
      const auto exact = read_model_file(o->model);
      times.mark("read");
      check_memory("solve", estimate_solve(exact, o->exact, o->what), o->memory_limit_gib);
      if (o->exact) return run_solve(exact, &exact, *o, times);
      const auto mdp = exact.convert<double>();
      times.mark("convert");
      return run_solve(mdp, &exact, *o, times);
    };
  });
}

}  // namespace qdecomp::cli

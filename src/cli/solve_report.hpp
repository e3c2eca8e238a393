#pragma once
/// \file
/// The output of `qdecomp solve`: one writer interface, SolveWriter, and one writer per format
/// (docs/cli.md, "solve"), made by make_solve_writer:
/// - `table`: aligned text, built in memory (meant for reading; large models show 20 states);
/// - `csv`: one row per value (section, quantity, component, state, action, value, decimal,
///   bound, accuracy, flags), streamed;
/// - `json`: the versioned schema "qdecomp-solve" version 1, streamed: every value is an object
///   {"decimal": D, "exact": "p/q" (exact arithmetic only), "bound": B}, where B bounds
///   |D - exact value| (0 when exact, null when no bound is proven) and, for Q*_j and V^pi~_j,
///   covers every policy that a certified tie admits (docs/solvers.md, "Ties"); states, actions
///   and components are given by index, with their names beside ("state_name", ...; the model
///   block lists every name once).
/// The CSV and JSON writers format numbers with std::to_chars into a buffered stream
/// (StreamSink), so that a model of 10^5 states and 10^6 values is written in about a second
/// and never held in memory as text (docs/performance.md, "Output").
/// - `npz`: numpy arrays (SolveNpz, solve_npz.hpp).
/// A new output field goes into each writer's method for its part (a test of each format pins
/// it: tests/cli/solve_output_test.cpp).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "qdecomp/cli/output.hpp"
#include "qdecomp/cli/solve_npz.hpp"
#include "qdecomp/cli/stream_sink.hpp"
#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/solvers/components.hpp"

namespace qdecomp::cli {

/// The version of the JSON schema written by `solve --format json`; bump on any change that a
/// reader could notice (a renamed or removed key, a changed meaning).
inline constexpr int kSolveJsonSchemaVersion = 1;

/// A value's proven accuracy: what the CSV column `bound` and the JSON key "bound" print.
struct ValueBound {
  double bound = 0;
  Accuracy accuracy = Accuracy::exact;
  std::string text = "0";  ///< format_bound (three digits, rounded up), "inf" when not proven
  bool proven() const {
    return accuracy == Accuracy::exact || accuracy == Accuracy::certified_bound;
  }
};

/// The bounds the writers print, computed once for every format.
namespace solve_bounds {

/// The bound a value prints: 0 when exact, the bound when certified, none otherwise.
inline ValueBound bound_of(Accuracy accuracy, double bound) {
  ValueBound b;
  b.accuracy = accuracy;
  b.bound = accuracy == Accuracy::exact ? 0.0 : bound;
  b.text = b.proven() ? show_bound(b.bound) : "inf";
  return b;
}
inline ValueBound bound_of(const Certificate& c, double bound) {
  return bound_of(c.accuracy, bound);
}
/// Per-component bound (rationals: the vector holds zeros; missing entries are unproven).
template <class Scalar>
double component_bound(const ComponentValues<Scalar>& r, int c) {
  return static_cast<std::size_t>(c) < r.component_bound.size()
             ? r.component_bound[c]
             : std::numeric_limits<double>::infinity();
}
/// Each component's bound of an evaluation.
template <class Scalar>
std::vector<ValueBound> component_bounds(const ComponentValues<Scalar>& r, int K) {
  std::vector<ValueBound> b(K);
  for (int c = 0; c < K; ++c) b[c] = bound_of(r.certificate, component_bound(r, c));
  return b;
}
/// The bound of a sum of the K components of an evaluation: the sum of their bounds (plus the
/// rounding of the K - 1 additions).
template <class Scalar>
ValueBound total_bound(const ComponentValues<Scalar>& r, int K) {
  double total = 0;
  for (int c = 0; c < K; ++c) total += component_bound(r, c);
  return bound_of(r.certificate, total * (1 + 1e-15 * K));
}
/// Whether action a is one of several tied at its state.
inline bool is_tied(const std::vector<int>& tied, int a) {
  return tied.size() > 1 && std::find(tied.begin(), tied.end(), a) != tied.end();
}
inline std::string_view flag_list(std::string_view first, bool tied) {
  if (!tied) return first;
  if (first.empty()) return "tie";
  if (first == "pi*") return "pi* tie";
  if (first == "pi~") return "pi~ tie";
  return "best tie";
}

/// Q~_j's bounds, and that of their sum.
struct SelfishBounds {
  std::vector<ValueBound> component;
  ValueBound sum;
};
template <class Scalar>
SelfishBounds selfish_bounds(const SelfishComponents<Scalar>& r, int K) {
  // bound of a sum: the sum of the component bounds (plus the rounding of the K-1 additions)
  SelfishBounds b;
  b.sum.accuracy = Accuracy::exact;
  b.component.resize(K);
  for (int c = 0; c < K; ++c) {
    b.component[c] = bound_of(r.selfish[c].certificate, r.selfish[c].certificate.bound);
    b.sum.bound += r.selfish[c].certificate.bound;
    b.sum.accuracy = weakest(b.sum.accuracy, r.selfish[c].certificate.accuracy);
  }
  b.sum = bound_of(b.sum.accuracy, b.sum.bound * (1 + 1e-15 * K));
  return b;
}

/// pi~'s values: its components, their sum, V* and the loss V* - V^pi~.
struct PolicyValueBounds {
  std::vector<ValueBound> component;
  ValueBound total, star, loss;
};
template <class Scalar>
PolicyValueBounds policy_value_bounds(const SelfishComponents<Scalar>& r, int K) {
  PolicyValueBounds b;
  b.component = component_bounds(r.policy_values, K);
  double total = 0;
  for (int c = 0; c < K; ++c) total += component_bound(r.policy_values, c);
  b.total = bound_of(r.policy_values.certificate, total * (1 + 1e-15 * K));
  b.star = bound_of(r.optimal_total.certificate, r.optimal_total.certificate.bound);
  b.loss =
      bound_of(weakest(r.optimal_total.certificate.accuracy, r.policy_values.certificate.accuracy),
               (r.optimal_total.certificate.bound + total) * (1 + 1e-15 * (K + 1)));
  return b;
}

}  // namespace solve_bounds

// ---------------------------------------------------------------------------------------
// table: aligned text, built in memory
// ---------------------------------------------------------------------------------------

template <class Scalar>
class SolveTable final : public SolveWriter<Scalar> {
 public:
  SolveTable(const DecomposedMdp<Scalar>& mdp, std::vector<int> states, std::string output_path)
      : mdp_(mdp), states_(std::move(states)), output_path_(std::move(output_path)) {}

  void header(const std::string& model_path) override {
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
  }

  void note(const std::string& n) override {
    if (!n.empty()) text_ << n << "\n";
  }

  void optimal(const OptimalComponents<Scalar>& r) override {
    using solve_bounds::is_tied;
    const int K = mdp_.num_components();
    const bool have_total = r.total.certificate.has_values();
    const bool have = have_total && r.components.certificate.has_values();
    text_ << "\n== Q* (total reward, eq. 1) and Q*_j = Q_j^{pi*} (eq. 4; the limit of local "
             "Sarsa) ==\n";
    text_ << "certificate (Q*): " << full_report(r.total.certificate) << "\n";
    if (!have_total) return;
    text_ << "certificate (Q*_j): " << full_report(r.components.certificate) << "\n";
    text_ << "tie rule: " << r.total.tie_rule
          << (r.total.policy_certified_optimal ? " (no ties: pi* is unique)\n" : "\n");
    Table t;
    t.header = {"state", "action", "Q*"};
    for (int c = 0; c < K; ++c) t.header.push_back("Q*_" + mdp_.component_names()[c]);
    t.header.push_back("");
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      for (int a = 0; a < mdp_.num_actions(); ++a) {
        if (!mdp_.is_available(s, a)) continue;
        const bool chosen = r.total.policy[s] == a;
        const bool tied = is_tied(r.total.tied[s], a);
        std::vector<std::string> row = {mdp_.state_label(s), mdp_.action_label(a),
                                        show(r.total.Q(s, a))};
        for (int c = 0; c < K; ++c) row.push_back(have ? show(r.components.Q(c, s, a)) : "-");
        std::string mark = chosen ? "pi*" : "";
        if (tied) mark += mark.empty() ? "tie" : " (tie)";
        row.push_back(mark);
        t.rows.push_back(std::move(row));
      }
    }
    text_ << t.render();
    text_ << "pi*:" << policy_line(r.total.policy) << "\n";
    for (int s : states_)
      if (r.total.tied[s].size() > 1 && have) {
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
  }

  void selfish(const SelfishComponents<Scalar>& r) override {
    using solve_bounds::is_tied;
    const int K = mdp_.num_components();
    const bool complete = static_cast<int>(r.selfish.size()) == K && !r.policy.empty();
    text_ << "\n== Q~_j: each component's own optimum (eq. 3; the limit of local Q-learning) "
             "and pi~ = argmax sum_j Q~_j ==\n";
    for (int c = 0; c < static_cast<int>(r.selfish.size()); ++c)
      text_ << "certificate (Q~_" << mdp_.component_names()[c]
            << "): " << full_report(r.selfish[c].certificate) << "\n";
    if (!complete) return;
    Table t;
    t.header = {"state", "action"};
    for (int c = 0; c < K; ++c) t.header.push_back("Q~_" + mdp_.component_names()[c]);
    t.header.push_back("sum_j Q~_j");
    t.header.push_back("");
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      for (int a = 0; a < mdp_.num_actions(); ++a) {
        if (!mdp_.is_available(s, a)) continue;
        const bool chosen = r.policy[s] == a;
        const bool tied = is_tied(r.tied[s], a);
        std::vector<std::string> row = {mdp_.state_label(s), mdp_.action_label(a)};
        std::string mark;
        for (int c = 0; c < K; ++c) {
          row.push_back(show(r.selfish[c].Q(s, a)));
          if (r.selfish[c].policy[s] == a)
            mark += (mark.empty() ? "" : ", ") + ("best for " + mdp_.component_names()[c]);
        }
        row.push_back(show(r.selfish_sum(s, a)));
        if (chosen) mark = "pi~" + (mark.empty() ? "" : ", " + mark);
        if (tied) mark += mark.empty() ? "tie" : " (tie)";
        row.push_back(mark);
        t.rows.push_back(std::move(row));
      }
    }
    text_ << t.render();
    text_ << "pi~:" << policy_line(r.policy) << " (tie rule: " << r.tie_rule << ")\n";
    text_ << "value of pi~ per component (what local Q-learning really earns): "
          << full_report(r.policy_values.certificate) << "\n";
    if (!r.policy_values.certificate.has_values()) return;
    Table v;
    v.header = {"state"};
    for (int c = 0; c < K; ++c) v.header.push_back("V^pi~_" + mdp_.component_names()[c]);
    v.header.push_back("V^pi~");
    v.header.push_back("V*");
    v.header.push_back("loss V* - V^pi~");
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      std::vector<std::string> row = {mdp_.state_label(s)};
      for (int c = 0; c < K; ++c) row.push_back(show(r.policy_values.V(c, s)));
      row.push_back(show(r.policy_values.total_v(s)));
      if (!r.loss.empty()) {
        row.push_back(show(r.optimal_total.v[s]));
        row.push_back(show(r.loss[s]));
      }
      v.rows.push_back(std::move(row));
    }
    text_ << v.render();
  }

  void evaluation(const ComponentValues<Scalar>& r, const std::string& policy_path) override {
    const int K = mdp_.num_components();
    text_ << "\n== Q_j^pi for the policy in " << policy_path << " ==\n";
    text_ << "certificate: " << full_report(r.certificate) << "\n";
    if (!r.certificate.has_values()) return;
    Table t;
    t.header = {"state", "action"};
    for (int c = 0; c < K; ++c) t.header.push_back("Q^pi_" + mdp_.component_names()[c]);
    t.header.push_back("Q^pi");
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      for (int a = 0; a < mdp_.num_actions(); ++a) {
        if (!mdp_.is_available(s, a)) continue;
        std::vector<std::string> row = {mdp_.state_label(s), mdp_.action_label(a)};
        for (int c = 0; c < K; ++c) row.push_back(show(r.Q(c, s, a)));
        row.push_back(show(r.total_q(s, a)));
        t.rows.push_back(std::move(row));
      }
    }
    text_ << t.render();
    Table v;
    v.header = {"state"};
    for (int c = 0; c < K; ++c) v.header.push_back("V^pi_" + mdp_.component_names()[c]);
    v.header.push_back("V^pi");
    for (int s : states_) {
      std::vector<std::string> row = {mdp_.state_label(s)};
      for (int c = 0; c < K; ++c) row.push_back(show(r.V(c, s)));
      row.push_back(show(r.total_v(s)));
      v.rows.push_back(std::move(row));
    }
    text_ << v.render();
  }

  void finish() override { emit(output_path_, text_.str()); }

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

  const DecomposedMdp<Scalar>& mdp_;
  std::vector<int> states_;
  std::string output_path_;
  std::ostringstream text_;
};

// ---------------------------------------------------------------------------------------
// csv and json: streamed
// ---------------------------------------------------------------------------------------

/// What the streamed writers share: the buffered sink and the labels, quoted once.
template <class Scalar>
class StreamedSolveWriter : public SolveWriter<Scalar> {
 protected:
  StreamedSolveWriter(const DecomposedMdp<Scalar>& mdp, std::vector<int> states,
                      const std::string& output_path, std::string (*quote)(const std::string&))
      : mdp_(mdp), states_(std::move(states)), sink_(std::make_unique<StreamSink>(output_path)) {
    for (int s = 0; s < mdp_.num_states(); ++s) state_text_.push_back(quote(mdp_.state_label(s)));
    for (int a = 0; a < mdp_.num_actions(); ++a)
      action_text_.push_back(quote(mdp_.action_label(a)));
    for (const auto& c : mdp_.component_names()) component_text_.push_back(quote(c));
  }

  const DecomposedMdp<Scalar>& mdp_;
  std::vector<int> states_;
  std::unique_ptr<StreamSink> sink_;
  std::vector<std::string> state_text_, action_text_, component_text_;  ///< quoted labels
};

template <class Scalar>
class SolveCsv final : public StreamedSolveWriter<Scalar> {
  using Base = StreamedSolveWriter<Scalar>;
  using Base::action_text_;
  using Base::component_text_;
  using Base::mdp_;
  using Base::sink_;
  using Base::state_text_;
  using Base::states_;

 public:
  SolveCsv(const DecomposedMdp<Scalar>& mdp, std::vector<int> states,
           const std::string& output_path)
      : Base(mdp, std::move(states), output_path, &csv_field) {}

  void header(const std::string&) override {
    *sink_ << "section,quantity,component,state,action,value,decimal,bound,accuracy,flags\n";
  }

  void optimal(const OptimalComponents<Scalar>& r) override {
    using namespace solve_bounds;
    const int K = mdp_.num_components();
    if (!r.total.certificate.has_values()) return;  // no rows
    const bool have = r.components.certificate.has_values();
    const ValueBound total = bound_of(r.total.certificate, r.total.certificate.bound);
    const std::vector<ValueBound> comp = component_bounds(r.components, K);
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      for (int a = 0; a < mdp_.num_actions(); ++a) {
        if (!mdp_.is_available(s, a)) continue;
        const std::string_view flags =
            flag_list(r.total.policy[s] == a ? "pi*" : "", is_tied(r.total.tied[s], a));
        row("optimal", "Q*", "total", s, a, r.total.Q(s, a), total, flags);
        if (have)
          for (int c = 0; c < K; ++c)
            row("optimal", "Q*_j", component_text_[c], s, a, r.components.Q(c, s, a), comp[c],
                flags);
      }
    }
    policy_rows("optimal", "pi*", r.total.policy, r.total.tied);
  }

  void selfish(const SelfishComponents<Scalar>& r) override {
    using namespace solve_bounds;
    const int K = mdp_.num_components();
    if (static_cast<int>(r.selfish.size()) != K || r.policy.empty()) return;
    const SelfishBounds b = selfish_bounds(r, K);
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      for (int a = 0; a < mdp_.num_actions(); ++a) {
        if (!mdp_.is_available(s, a)) continue;
        for (int c = 0; c < K; ++c)
          row("selfish", "Q~_j", component_text_[c], s, a, r.selfish[c].Q(s, a), b.component[c],
              flag_list(r.selfish[c].policy[s] == a ? "best" : "",
                        is_tied(r.selfish[c].tied[s], a)));
        row("selfish", "sum_j Q~_j", "total", s, a, r.selfish_sum(s, a), b.sum,
            flag_list(r.policy[s] == a ? "pi~" : "", is_tied(r.tied[s], a)));
      }
    }
    if (r.policy_values.certificate.has_values()) {
      const PolicyValueBounds v = policy_value_bounds(r, K);
      for (int s : states_) {
        if (mdp_.is_terminal(s)) continue;
        for (int c = 0; c < K; ++c)
          row("selfish", "V^pi~_j", component_text_[c], s, -1, r.policy_values.V(c, s),
              v.component[c], "");
        if (!r.loss.empty()) row("selfish", "loss", "total", s, -1, r.loss[s], v.loss, "");
      }
    }
    policy_rows("selfish", "pi~", r.policy, r.tied);
  }

  void evaluation(const ComponentValues<Scalar>& r, const std::string&) override {
    using namespace solve_bounds;
    const int K = mdp_.num_components();
    if (!r.certificate.has_values()) return;
    const std::vector<ValueBound> comp = component_bounds(r, K);
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      for (int a = 0; a < mdp_.num_actions(); ++a) {
        if (!mdp_.is_available(s, a)) continue;
        for (int c = 0; c < K; ++c)
          row("evaluate", "Q^pi_j", component_text_[c], s, a, r.Q(c, s, a), comp[c], "");
      }
    }
    for (int s : states_)
      for (int c = 0; c < K; ++c)
        row("evaluate", "V^pi_j", component_text_[c], s, -1, r.V(c, s), comp[c], "");
  }

  void finish() override { sink_->commit(); }

 private:
  static std::string csv_field(const std::string& s) {
    std::string line = csv_line({s});
    line.pop_back();  // the newline
    return line;
  }

  /// One CSV value row. The bound column is a bound only where the accuracy is exact (0) or
  /// certified; an estimated value gets "inf" (its estimate is in the certificate's message),
  /// so that no printed bound claims what was not proven.
  void row(std::string_view section, std::string_view quantity, std::string_view component, int s,
           int a, const Scalar& x, const ValueBound& b, std::string_view flags) {
    auto& o = *sink_;
    o << section << ',' << quantity << ',' << component << ',' << state_text_[s] << ',';
    if (a >= 0) o << action_text_[a];
    o << ',';
    if constexpr (ScalarTraits<Scalar>::is_exact) {
      o << show(x) << ',';
      o.put_double(approx(x));
    } else {
      o.put_double(x);
      o << ',';
      o.put_double(x);
    }
    o << ',' << b.text << ',' << to_string(b.accuracy) << ',' << flags << '\n';
  }

  void policy_rows(const char* section, const char* quantity, const std::vector<int>& policy,
                   const std::vector<std::vector<int>>& tied) {
    auto& o = *sink_;
    for (int s : states_)
      if (!mdp_.is_terminal(s))
        o << section << ',' << quantity << ",," << state_text_[s] << ',' << action_text_[policy[s]]
          << ",,,,," << (tied[s].size() > 1 ? "tie" : "") << '\n';
  }
};

template <class Scalar>
class SolveJson final : public StreamedSolveWriter<Scalar> {
  using Base = StreamedSolveWriter<Scalar>;
  using Base::action_text_;
  using Base::component_text_;
  using Base::mdp_;
  using Base::sink_;
  using Base::state_text_;
  using Base::states_;

 public:
  SolveJson(const DecomposedMdp<Scalar>& mdp, std::vector<int> states,
            const std::string& output_path)
      : Base(mdp, std::move(states), output_path, &quote) {}

  void header(const std::string& model_path) override {
    auto& o = *sink_;
    o << "{\n\"schema\": \"qdecomp-solve\",\n\"version\": ";
    o.put_int(kSolveJsonSchemaVersion);
    o << ",\n\"model\": {\"file\": " << json_quote(model_path)
      << ", \"name\": " << json_quote(mdp_.name()) << ", \"arithmetic\": \""
      << (ScalarTraits<Scalar>::is_exact ? "exact" : "double") << "\", \"gamma\": ";
    // gamma of a double model is the nearest double of the file's number: half an ulp at most
    ValueBound gamma_bound;
    if constexpr (!ScalarTraits<Scalar>::is_exact)
      gamma_bound = solve_bounds::bound_of(Accuracy::certified_bound,
                                           (std::nextafter(mdp_.gamma(), 2.0) - mdp_.gamma()) / 2);
    value(mdp_.gamma(), gamma_bound);
    o << ", \"num_states\": ";
    o.put_int(mdp_.num_states());
    o << ", \"num_actions\": ";
    o.put_int(mdp_.num_actions());
    o << ", \"num_components\": ";
    o.put_int(mdp_.num_components());
    o << ",\n  \"component_names\": [";
    for (std::size_t j = 0; j < component_text_.size(); ++j)
      o << (j ? ", " : "") << component_text_[j];
    o << "],\n  \"action_names\": [";
    for (std::size_t a = 0; a < action_text_.size(); ++a) o << (a ? ", " : "") << action_text_[a];
    o << "],\n  \"state_names\": [";
    for (std::size_t s = 0; s < state_text_.size(); ++s) o << (s ? ", " : "") << state_text_[s];
    o << "],\n  \"terminal_states\": [";
    bool first = true;
    for (int s = 0; s < mdp_.num_states(); ++s)
      if (mdp_.is_terminal(s)) {
        o << (first ? "" : ", ");
        o.put_int(s);
        first = false;
      }
    o << "]},\n\"states_shown\": [";
    for (std::size_t i = 0; i < states_.size(); ++i) {
      o << (i ? ", " : "");
      o.put_int(states_[i]);
    }
    o << "]";
  }

  void optimal(const OptimalComponents<Scalar>& r) override {
    using namespace solve_bounds;
    const int K = mdp_.num_components();
    const bool have_total = r.total.certificate.has_values();
    const bool have = have_total && r.components.certificate.has_values();
    auto& o = *sink_;
    o << ",\n\"optimal\": {\"certificate\": " << to_json(r.certificate).dump()
      << ",\n  \"certificate_total\": " << to_json(r.total.certificate).dump();
    if (have_total)
      o << ",\n  \"certificate_components\": " << to_json(r.components.certificate).dump();
    o << ",\n  \"tie_rule\": " << json_quote(r.total.tie_rule)
      << ", \"policy_unique\": " << (r.total.policy_certified_optimal ? "true" : "false");
    if (!have_total) {
      o << "}";
      return;
    }
    o << ",\n\"q\": [";
    const ValueBound total = bound_of(r.total.certificate, r.total.certificate.bound);
    const std::vector<ValueBound> comp = component_bounds(r.components, K);
    bool first_row = true;
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      for (int a = 0; a < mdp_.num_actions(); ++a) {
        if (!mdp_.is_available(s, a)) continue;
        begin_row(first_row, s, a);
        o << ", \"Q\": ";
        value(r.total.Q(s, a), total);
        o << ", \"Q_j\": ";
        components(
            have ? K : 0, [&](int c) { return r.components.Q(c, s, a); }, comp);
        o << ", \"pi_star\": " << (r.total.policy[s] == a ? "true" : "false")
          << ", \"tied\": " << (is_tied(r.total.tied[s], a) ? "true" : "false") << "}";
      }
    }
    o << "],\n\"policy\": [";
    policy_json(r.total.policy, r.total.tied);
    o << "]}";
  }

  void selfish(const SelfishComponents<Scalar>& r) override {
    using namespace solve_bounds;
    const int K = mdp_.num_components();
    const bool complete = static_cast<int>(r.selfish.size()) == K && !r.policy.empty();
    auto& o = *sink_;
    o << ",\n\"selfish\": {\"certificate\": " << to_json(r.certificate).dump()
      << ",\n  \"certificates_selfish\": [";
    for (std::size_t c = 0; c < r.selfish.size(); ++c)
      o << (c ? ", " : "") << to_json(r.selfish[c].certificate).dump();
    o << "]";
    if (!complete) {
      o << "}";
      return;
    }
    o << ",\n  \"policy_value_certificate\": " << to_json(r.policy_values.certificate).dump()
      << ",\n  \"tie_rule\": " << json_quote(r.tie_rule) << ",\n\"q\": [";
    const SelfishBounds b = selfish_bounds(r, K);
    bool first_row = true;
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      for (int a = 0; a < mdp_.num_actions(); ++a) {
        if (!mdp_.is_available(s, a)) continue;
        begin_row(first_row, s, a);
        o << ", \"Q_j\": ";
        components(
            K, [&](int c) { return r.selfish[c].Q(s, a); }, b.component);
        o << ", \"sum\": ";
        value(r.selfish_sum(s, a), b.sum);
        o << ", \"pi_tilde\": " << (r.policy[s] == a ? "true" : "false")
          << ", \"tied\": " << (is_tied(r.tied[s], a) ? "true" : "false") << ", \"best_for\": [";
        bool first = true;
        for (int c = 0; c < K; ++c)
          if (r.selfish[c].policy[s] == a) {
            o << (first ? "" : ", ");
            o.put_int(c);
            first = false;
          }
        o << "]}";
      }
    }
    o << "],\n\"policy\": [";
    policy_json(r.policy, r.tied);
    o << "]";
    if (r.policy_values.certificate.has_values()) {
      const PolicyValueBounds v = policy_value_bounds(r, K);
      o << ",\n\"policy_values\": [";
      first_row = true;
      for (int s : states_) {
        if (mdp_.is_terminal(s)) continue;
        begin_row(first_row, s, -1);
        o << ", \"V_j\": ";
        components(
            K, [&](int c) { return r.policy_values.V(c, s); }, v.component);
        o << ", \"V\": ";
        value(r.policy_values.total_v(s), v.total);
        if (!r.loss.empty()) {
          o << ", \"V_star\": ";
          value(r.optimal_total.v[s], v.star);
          o << ", \"loss\": ";
          value(r.loss[s], v.loss);
        }
        o << "}";
      }
      o << "]";
    }
    o << "}";
  }

  void evaluation(const ComponentValues<Scalar>& r, const std::string& policy_path) override {
    using namespace solve_bounds;
    const int K = mdp_.num_components();
    auto& o = *sink_;
    o << ",\n\"evaluate\": {\"certificate\": " << to_json(r.certificate).dump()
      << ",\n  \"policy_file\": " << json_quote(policy_path);
    if (!r.certificate.has_values()) {
      o << "}";
      return;
    }
    o << ",\n\"q\": [";
    const std::vector<ValueBound> comp = component_bounds(r, K);
    const ValueBound total = total_bound(r, K);
    bool first_row = true;
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      for (int a = 0; a < mdp_.num_actions(); ++a) {
        if (!mdp_.is_available(s, a)) continue;
        begin_row(first_row, s, a);
        o << ", \"Q_j\": ";
        components(
            K, [&](int c) { return r.Q(c, s, a); }, comp);
        o << ", \"Q\": ";
        value(r.total_q(s, a), total);
        o << "}";
      }
    }
    o << "],\n\"v\": [";
    first_row = true;
    for (int s : states_) {
      begin_row(first_row, s, -1);
      o << ", \"V_j\": ";
      components(
          K, [&](int c) { return r.V(c, s); }, comp);
      o << ", \"V\": ";
      value(r.total_v(s), total);
      o << "}";
    }
    o << "]}";
  }

  void finish() override {
    *sink_ << "\n}\n";
    sink_->commit();
  }

 private:
  static std::string quote(const std::string& s) { return json_quote(s); }

  /// One JSON value object {"decimal": D[, "exact": "p/q"], "bound": B}.
  void value(const Scalar& x, const ValueBound& b) {
    auto& o = *sink_;
    o << "{\"decimal\": ";
    const double d = approx(x);
    if (std::isfinite(d))
      o.put_double(d);
    else
      o << "null";
    if constexpr (ScalarTraits<Scalar>::is_exact) o << ", \"exact\": \"" << show(x) << "\"";
    o << ", \"bound\": " << (b.proven() ? std::string_view(b.text) : "null") << "}";
  }

  /// A JSON array of the first k components' values, each with its component's bound.
  template <class F>
  void components(int k, F value_of, const std::vector<ValueBound>& bound) {
    *sink_ << "[";
    for (int c = 0; c < k; ++c) {
      *sink_ << (c ? ", " : "");
      value(value_of(c), bound[c]);
    }
    *sink_ << "]";
  }

  /// The separator before a row of a JSON array (none before the first), then its start.
  void begin_row(bool& first, int s, int a) {
    *sink_ << (first ? "\n" : ",\n");
    first = false;
    row_start(s, a);
  }

  void row_start(int s, int a) {
    auto& o = *sink_;
    o << "{\"state\": ";
    o.put_int(s);
    o << ", \"state_name\": " << state_text_[s];
    if (a >= 0) {
      o << ", \"action\": ";
      o.put_int(a);
      o << ", \"action_name\": " << action_text_[a];
    }
  }

  void policy_json(const std::vector<int>& policy, const std::vector<std::vector<int>>& tied) {
    auto& o = *sink_;
    bool first = true;
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      o << (first ? "\n" : ",\n");
      first = false;
      row_start(s, policy[s]);
      o << ", \"tied_actions\": [";
      if (tied[s].size() > 1)
        for (std::size_t i = 0; i < tied[s].size(); ++i) {
          o << (i ? ", " : "");
          o.put_int(tied[s][i]);
        }
      o << "]}";
    }
  }
};

/// The writer of `format` (table, csv, json or npz) to `output_path` (stdout when empty or
/// "-"; npz needs a file, checked by the command). `states`: the states shown (every state for
/// npz, whose arrays hold them all).
template <class Scalar>
std::unique_ptr<SolveWriter<Scalar>> make_solve_writer(const DecomposedMdp<Scalar>& mdp,
                                                       const std::string& format,
                                                       std::vector<int> states,
                                                       const std::string& output_path) {
  if (format == "npz") return std::make_unique<SolveNpz<Scalar>>(mdp, output_path);
  if (format == "csv")
    return std::make_unique<SolveCsv<Scalar>>(mdp, std::move(states), output_path);
  if (format == "json")
    return std::make_unique<SolveJson<Scalar>>(mdp, std::move(states), output_path);
  return std::make_unique<SolveTable<Scalar>>(mdp, std::move(states), output_path);
}

}  // namespace qdecomp::cli

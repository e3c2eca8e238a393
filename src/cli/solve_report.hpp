#pragma once
/// \file
/// The output of `qdecomp solve` in its three formats (docs/cli.md, "solve"):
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
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "qdecomp/cli/output.hpp"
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

template <class Scalar>
class SolveReport {
 public:
  SolveReport(const DecomposedMdp<Scalar>& mdp, Format f, std::vector<int> states,
              const std::string& output_path)
      : mdp_(mdp), format_(f), states_(std::move(states)), output_path_(output_path) {
    if (format_ == Format::table) return;
    sink_ = std::make_unique<StreamSink>(output_path_);
    const auto quote = [&](const std::string& s) {
      return format_ == Format::csv ? csv_field(s) : json_quote(s);
    };
    for (int s = 0; s < mdp_.num_states(); ++s) state_text_.push_back(quote(mdp_.state_label(s)));
    for (int a = 0; a < mdp_.num_actions(); ++a)
      action_text_.push_back(quote(mdp_.action_label(a)));
    for (const auto& c : mdp_.component_names()) component_text_.push_back(quote(c));
  }

  void header(const std::string& model_path) {
    const auto& comps = mdp_.component_names();
    if (format_ == Format::table) {
      std::string names;
      for (std::size_t j = 0; j < comps.size(); ++j) names += (j ? ", " : "") + comps[j];
      text_ << fmt::format("model {} ({}): {} states, {} actions, {} components ({}), gamma = {}\n",
                           model_path, mdp_.name().empty() ? "unnamed" : mdp_.name(),
                           mdp_.num_states(), mdp_.num_actions(), comps.size(), names,
                           show_with_decimal(mdp_.gamma()));
      text_ << "arithmetic: "
            << (ScalarTraits<Scalar>::is_exact ? "exact rational" : "double, certified bounds")
            << "\n";
      return;
    }
    if (format_ == Format::csv) {
      *sink_ << "section,quantity,component,state,action,value,decimal,bound,accuracy,flags\n";
      return;
    }
    auto& o = *sink_;
    o << "{\n\"schema\": \"qdecomp-solve\",\n\"version\": ";
    o.put_int(kSolveJsonSchemaVersion);
    o << ",\n\"model\": {\"file\": " << json_quote(model_path)
      << ", \"name\": " << json_quote(mdp_.name()) << ", \"arithmetic\": \""
      << (ScalarTraits<Scalar>::is_exact ? "exact" : "double") << "\", \"gamma\": ";
    // gamma of a double model is the nearest double of the file's number: half an ulp at most
    ValueBound gamma_bound;
    if constexpr (!ScalarTraits<Scalar>::is_exact)
      gamma_bound = bound_of(Accuracy::certified_bound,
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

  void note(const std::string& n) {
    if (!n.empty() && format_ == Format::table) text_ << n << "\n";
  }

  void optimal(const OptimalComponents<Scalar>& r) {
    const int K = mdp_.num_components();
    const ValueBound total_bound = bound_of(r.total.certificate, r.total.certificate.bound);
    const bool have_total = r.total.certificate.has_values();
    const bool have = have_total && r.components.certificate.has_values();
    if (format_ == Format::table) {
      text_ << "\n== Q* (total reward, eq. 1) and Q*_j = Q_j^{pi*} (eq. 4; the limit of local "
               "Sarsa) ==\n";
      text_ << "certificate (Q*): " << full_report(r.total.certificate) << "\n";
      if (!have_total) return;
      text_ << "certificate (Q*_j): " << full_report(r.components.certificate) << "\n";
      text_ << "tie rule: " << r.total.tie_rule
            << (r.total.policy_certified_optimal ? " (no ties: pi* is unique)\n" : "\n");
    }
    if (format_ == Format::json) {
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
    }
    if (!have_total) return;  // csv: no rows
    Table t;
    t.header = {"state", "action", "Q*"};
    for (int c = 0; c < K; ++c) t.header.push_back("Q*_" + mdp_.component_names()[c]);
    t.header.push_back("");
    std::vector<ValueBound> comp_bound(K);
    for (int c = 0; c < K; ++c)
      comp_bound[c] = bound_of(r.components.certificate, component_bound(r.components, c));
    bool first_row = true;
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      for (int a = 0; a < mdp_.num_actions(); ++a) {
        if (!mdp_.is_available(s, a)) continue;
        const bool chosen = r.total.policy[s] == a;
        const bool tied = is_tied(r.total.tied[s], a);
        switch (format_) {
          case Format::table: {
            std::vector<std::string> row = {mdp_.state_label(s), mdp_.action_label(a),
                                            show(r.total.Q(s, a))};
            for (int c = 0; c < K; ++c) row.push_back(have ? show(r.components.Q(c, s, a)) : "-");
            std::string mark = chosen ? "pi*" : "";
            if (tied) mark += mark.empty() ? "tie" : " (tie)";
            row.push_back(mark);
            t.rows.push_back(std::move(row));
            break;
          }
          case Format::csv: {
            const std::string_view flags = flag_list(chosen ? "pi*" : "", tied);
            csv_row("optimal", "Q*", "total", s, a, r.total.Q(s, a), total_bound, flags);
            if (have)
              for (int c = 0; c < K; ++c)
                csv_row("optimal", "Q*_j", component_text_[c], s, a, r.components.Q(c, s, a),
                        comp_bound[c], flags);
            break;
          }
          case Format::json: {
            auto& o = *sink_;
            begin_row(first_row, s, a);
            o << ", \"Q\": ";
            value(r.total.Q(s, a), total_bound);
            o << ", \"Q_j\": ";
            components(
                have ? K : 0, [&](int c) { return r.components.Q(c, s, a); }, comp_bound);
            o << ", \"pi_star\": " << (chosen ? "true" : "false")
              << ", \"tied\": " << (tied ? "true" : "false") << "}";
            break;
          }
        }
      }
    }
    switch (format_) {
      case Format::table:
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
        break;
      case Format::csv:
        policy_csv("optimal", "pi*", r.total.policy, r.total.tied);
        break;
      case Format::json:
        *sink_ << "],\n\"policy\": [";
        policy_json(r.total.policy, r.total.tied);
        *sink_ << "]}";
        break;
    }
  }

  void selfish(const SelfishComponents<Scalar>& r) {
    const int K = mdp_.num_components();
    const bool complete = static_cast<int>(r.selfish.size()) == K && !r.policy.empty();
    if (format_ == Format::table) {
      text_ << "\n== Q~_j: each component's own optimum (eq. 3; the limit of local Q-learning) "
               "and pi~ = argmax sum_j Q~_j ==\n";
      for (int c = 0; c < static_cast<int>(r.selfish.size()); ++c)
        text_ << "certificate (Q~_" << mdp_.component_names()[c]
              << "): " << full_report(r.selfish[c].certificate) << "\n";
      if (!complete) return;
    }
    if (format_ == Format::json) {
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
    }
    if (!complete) return;  // csv
    // bound of a sum: the sum of the component bounds (plus the rounding of the K-1 additions)
    ValueBound sum_bound;
    sum_bound.accuracy = Accuracy::exact;
    std::vector<ValueBound> comp_bound(K);
    for (int c = 0; c < K; ++c) {
      comp_bound[c] = bound_of(r.selfish[c].certificate, r.selfish[c].certificate.bound);
      sum_bound.bound += r.selfish[c].certificate.bound;
      sum_bound.accuracy = weakest(sum_bound.accuracy, r.selfish[c].certificate.accuracy);
    }
    sum_bound = bound_of(sum_bound.accuracy, sum_bound.bound * (1 + 1e-15 * K));
    Table t;
    t.header = {"state", "action"};
    for (int c = 0; c < K; ++c) t.header.push_back("Q~_" + mdp_.component_names()[c]);
    t.header.push_back("sum_j Q~_j");
    t.header.push_back("");
    bool first_row = true;
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      for (int a = 0; a < mdp_.num_actions(); ++a) {
        if (!mdp_.is_available(s, a)) continue;
        const bool chosen = r.policy[s] == a;
        const bool tied = is_tied(r.tied[s], a);
        const Scalar sum = r.selfish_sum(s, a);
        switch (format_) {
          case Format::table: {
            std::vector<std::string> row = {mdp_.state_label(s), mdp_.action_label(a)};
            std::string mark;
            for (int c = 0; c < K; ++c) {
              row.push_back(show(r.selfish[c].Q(s, a)));
              if (r.selfish[c].policy[s] == a)
                mark += (mark.empty() ? "" : ", ") + ("best for " + mdp_.component_names()[c]);
            }
            row.push_back(show(sum));
            if (chosen) mark = "pi~" + (mark.empty() ? "" : ", " + mark);
            if (tied) mark += mark.empty() ? "tie" : " (tie)";
            row.push_back(mark);
            t.rows.push_back(std::move(row));
            break;
          }
          case Format::csv:
            for (int c = 0; c < K; ++c)
              csv_row("selfish", "Q~_j", component_text_[c], s, a, r.selfish[c].Q(s, a),
                      comp_bound[c],
                      flag_list(r.selfish[c].policy[s] == a ? "best" : "",
                                is_tied(r.selfish[c].tied[s], a)));
            csv_row("selfish", "sum_j Q~_j", "total", s, a, sum, sum_bound,
                    flag_list(chosen ? "pi~" : "", tied));
            break;
          case Format::json: {
            auto& o = *sink_;
            begin_row(first_row, s, a);
            o << ", \"Q_j\": ";
            components(
                K, [&](int c) { return r.selfish[c].Q(s, a); }, comp_bound);
            o << ", \"sum\": ";
            value(sum, sum_bound);
            o << ", \"pi_tilde\": " << (chosen ? "true" : "false")
              << ", \"tied\": " << (tied ? "true" : "false") << ", \"best_for\": [";
            bool first = true;
            for (int c = 0; c < K; ++c)
              if (r.selfish[c].policy[s] == a) {
                o << (first ? "" : ", ");
                o.put_int(c);
                first = false;
              }
            o << "]}";
            break;
          }
        }
      }
    }
    switch (format_) {
      case Format::table:
        text_ << t.render();
        text_ << "pi~:" << policy_line(r.policy) << " (tie rule: " << r.tie_rule << ")\n";
        text_ << "value of pi~ per component (what local Q-learning really earns): "
              << full_report(r.policy_values.certificate) << "\n";
        break;
      case Format::csv:
        break;
      case Format::json:
        *sink_ << "],\n\"policy\": [";
        policy_json(r.policy, r.tied);
        *sink_ << "]";
        break;
    }
    if (r.policy_values.certificate.has_values()) policy_values(r);
    if (format_ == Format::csv) policy_csv("selfish", "pi~", r.policy, r.tied);
    if (format_ == Format::json) *sink_ << "}";
  }

  void evaluation(const ComponentValues<Scalar>& r, const std::string& policy_path) {
    const int K = mdp_.num_components();
    const bool have = r.certificate.has_values();
    if (format_ == Format::table) {
      text_ << "\n== Q_j^pi for the policy in " << policy_path << " ==\n";
      text_ << "certificate: " << full_report(r.certificate) << "\n";
    }
    if (format_ == Format::json) {
      *sink_ << ",\n\"evaluate\": {\"certificate\": " << to_json(r.certificate).dump()
             << ",\n  \"policy_file\": " << json_quote(policy_path);
      if (!have) {
        *sink_ << "}";
        return;
      }
      *sink_ << ",\n\"q\": [";
    }
    if (!have) return;
    std::vector<ValueBound> comp_bound(K);
    double total = 0;
    for (int c = 0; c < K; ++c) {
      comp_bound[c] = bound_of(r.certificate, component_bound(r, c));
      total += component_bound(r, c);
    }
    const ValueBound total_bound = bound_of(r.certificate, total * (1 + 1e-15 * K));
    Table t;
    t.header = {"state", "action"};
    for (int c = 0; c < K; ++c) t.header.push_back("Q^pi_" + mdp_.component_names()[c]);
    t.header.push_back("Q^pi");
    bool first_row = true;
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      for (int a = 0; a < mdp_.num_actions(); ++a) {
        if (!mdp_.is_available(s, a)) continue;
        switch (format_) {
          case Format::table: {
            std::vector<std::string> row = {mdp_.state_label(s), mdp_.action_label(a)};
            for (int c = 0; c < K; ++c) row.push_back(show(r.Q(c, s, a)));
            row.push_back(show(r.total_q(s, a)));
            t.rows.push_back(std::move(row));
            break;
          }
          case Format::csv:
            for (int c = 0; c < K; ++c)
              csv_row("evaluate", "Q^pi_j", component_text_[c], s, a, r.Q(c, s, a), comp_bound[c],
                      "");
            break;
          case Format::json: {
            auto& o = *sink_;
            begin_row(first_row, s, a);
            o << ", \"Q_j\": ";
            components(
                K, [&](int c) { return r.Q(c, s, a); }, comp_bound);
            o << ", \"Q\": ";
            value(r.total_q(s, a), total_bound);
            o << "}";
            break;
          }
        }
      }
    }
    if (format_ == Format::table) text_ << t.render();
    if (format_ == Format::json) *sink_ << "],\n\"v\": [";
    Table v;
    v.header = {"state"};
    for (int c = 0; c < K; ++c) v.header.push_back("V^pi_" + mdp_.component_names()[c]);
    v.header.push_back("V^pi");
    first_row = true;
    for (int s : states_) {
      switch (format_) {
        case Format::table: {
          std::vector<std::string> row = {mdp_.state_label(s)};
          for (int c = 0; c < K; ++c) row.push_back(show(r.V(c, s)));
          row.push_back(show(r.total_v(s)));
          v.rows.push_back(std::move(row));
          break;
        }
        case Format::csv:
          for (int c = 0; c < K; ++c)
            csv_row("evaluate", "V^pi_j", component_text_[c], s, -1, r.V(c, s), comp_bound[c], "");
          break;
        case Format::json: {
          auto& o = *sink_;
          begin_row(first_row, s, -1);
          o << ", \"V_j\": ";
          components(
              K, [&](int c) { return r.V(c, s); }, comp_bound);
          o << ", \"V\": ";
          value(r.total_v(s), total_bound);
          o << "}";
          break;
        }
      }
    }
    if (format_ == Format::table) text_ << v.render();
    if (format_ == Format::json) *sink_ << "]}";
  }

  /// Ends the output: the text is written (atomically to a file), the stream committed.
  void finish() {
    if (format_ == Format::table) {
      emit(output_path_, text_.str());
      return;
    }
    if (format_ == Format::json) *sink_ << "\n}\n";
    sink_->commit();
  }

 private:
  void policy_values(const SelfishComponents<Scalar>& r) {
    const int K = mdp_.num_components();
    std::vector<ValueBound> comp_bound(K);
    double total = 0;
    for (int c = 0; c < K; ++c) {
      comp_bound[c] = bound_of(r.policy_values.certificate, component_bound(r.policy_values, c));
      total += component_bound(r.policy_values, c);
    }
    const ValueBound total_bound = bound_of(r.policy_values.certificate, total * (1 + 1e-15 * K));
    const ValueBound star_bound =
        bound_of(r.optimal_total.certificate, r.optimal_total.certificate.bound);
    const ValueBound loss_bound = bound_of(
        weakest(r.optimal_total.certificate.accuracy, r.policy_values.certificate.accuracy),
        (r.optimal_total.certificate.bound + total) * (1 + 1e-15 * (K + 1)));
    Table v;
    v.header = {"state"};
    for (int c = 0; c < K; ++c) v.header.push_back("V^pi~_" + mdp_.component_names()[c]);
    v.header.push_back("V^pi~");
    v.header.push_back("V*");
    v.header.push_back("loss V* - V^pi~");
    if (format_ == Format::json) *sink_ << ",\n\"policy_values\": [";
    bool first_row = true;
    for (int s : states_) {
      if (mdp_.is_terminal(s)) continue;
      switch (format_) {
        case Format::table: {
          std::vector<std::string> row = {mdp_.state_label(s)};
          for (int c = 0; c < K; ++c) row.push_back(show(r.policy_values.V(c, s)));
          row.push_back(show(r.policy_values.total_v(s)));
          if (!r.loss.empty()) {
            row.push_back(show(r.optimal_total.v[s]));
            row.push_back(show(r.loss[s]));
          }
          v.rows.push_back(std::move(row));
          break;
        }
        case Format::csv:
          for (int c = 0; c < K; ++c)
            csv_row("selfish", "V^pi~_j", component_text_[c], s, -1, r.policy_values.V(c, s),
                    comp_bound[c], "");
          if (!r.loss.empty())
            csv_row("selfish", "loss", "total", s, -1, r.loss[s], loss_bound, "");
          break;
        case Format::json: {
          auto& o = *sink_;
          begin_row(first_row, s, -1);
          o << ", \"V_j\": ";
          components(
              K, [&](int c) { return r.policy_values.V(c, s); }, comp_bound);
          o << ", \"V\": ";
          value(r.policy_values.total_v(s), total_bound);
          if (!r.loss.empty()) {
            o << ", \"V_star\": ";
            value(r.optimal_total.v[s], star_bound);
            o << ", \"loss\": ";
            value(r.loss[s], loss_bound);
          }
          o << "}";
          break;
        }
      }
    }
    if (format_ == Format::table) text_ << v.render();
    if (format_ == Format::json) *sink_ << "]";
  }

  /// The bound a value prints: 0 when exact, the bound when certified, none otherwise.
  static ValueBound bound_of(Accuracy accuracy, double bound) {
    ValueBound b;
    b.accuracy = accuracy;
    b.bound = accuracy == Accuracy::exact ? 0.0 : bound;
    b.text = b.proven() ? show_bound(b.bound) : "inf";
    return b;
  }
  static ValueBound bound_of(const Certificate& c, double bound) {
    return bound_of(c.accuracy, bound);
  }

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

  void policy_csv(const char* section, const char* quantity, const std::vector<int>& policy,
                  const std::vector<std::vector<int>>& tied) {
    auto& o = *sink_;
    for (int s : states_)
      if (!mdp_.is_terminal(s))
        o << section << ',' << quantity << ",," << state_text_[s] << ',' << action_text_[policy[s]]
          << ",,,,," << (tied[s].size() > 1 ? "tie" : "") << '\n';
  }

  /// One CSV value row. The bound column is a bound only where the accuracy is exact (0) or
  /// certified; an estimated value gets "inf" (its estimate is in the certificate's message),
  /// so that no printed bound claims what was not proven.
  void csv_row(std::string_view section, std::string_view quantity, std::string_view component,
               int s, int a, const Scalar& x, const ValueBound& b, std::string_view flags) {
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

  static std::string csv_field(const std::string& s) {
    std::string line = csv_line({s});
    line.pop_back();  // the newline
    return line;
  }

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
  static std::string_view flag_list(std::string_view first, bool tied) {
    if (!tied) return first;
    if (first.empty()) return "tie";
    if (first == "pi*") return "pi* tie";
    if (first == "pi~") return "pi~ tie";
    return "best tie";
  }

  const DecomposedMdp<Scalar>& mdp_;
  Format format_;
  std::vector<int> states_;
  std::string output_path_;
  std::ostringstream text_;                                             ///< table format
  std::unique_ptr<StreamSink> sink_;                                    ///< csv and json
  std::vector<std::string> state_text_, action_text_, component_text_;  ///< quoted labels
};

}  // namespace qdecomp::cli

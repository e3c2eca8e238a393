#pragma once
// The promise of every certificate (docs/solvers.md, "Exit codes and accuracy"): every double value
// that qdecomp prints with a certified bound is within that bound of the exact value of the exact
// model, in every output format. check_certificate_invariant runs `qdecomp solve` on a model file
// in double (CSV, JSON and table) and with --exact (CSV), and checks, decided exactly in rationals:
//  - CSV: every row whose accuracy is certified-bound has |value - exact| <= its printed bound
//    (the printed decimal itself, parsed exactly), and the exact run has that row, exact;
//  - JSON: every value of a block whose certificate is certified-bound is within the block's
//    bound of the exact value (Q* with certificate_total, Q*_j with certificate, Q~_j with the
//    selfish certificate, V^pi~_j with policy_value_certificate);
//  - table: every "certificate (...)" line prints the status of the JSON certificate it shows
//    and a bound no smaller than the JSON bound.
//  - exit codes: the double run exits 0 only if every certificate meets the request (JSON).
// A certified double value whose exact counterpart is missing or not exact (e.g. the exact run
// could not prove optimality) is a failure too: the double run claimed what cannot be known.
#include <nlohmann/json.hpp>

#include <map>
#include <optional>
#include <regex>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "qdecomp/mdp/rational.hpp"
#include "support/csv.hpp"
#include "support/run_cli.hpp"

namespace qdecomp::testing {

struct InvariantStats {
  int checked = 0;    ///< certified values compared with their exact value
  int estimated = 0;  ///< values printed without a certified bound
  int double_exit = -1, exact_exit = -1;
  std::vector<std::string> violations;  ///< empty iff the invariant holds
};

namespace detail_invariant {

inline std::string key(const std::vector<std::string>& r) {
  return r[0] + "|" + r[1] + "|" + r[2] + "|" + r[3] + "|" + r[4];
}

inline Rational exact_decimal(const std::string& text) {
  auto x = parse_rational(text);
  if (!x) throw std::runtime_error("not a number: '" + text + "'");
  return *x;
}

}  // namespace detail_invariant

/// `extra` is appended to the double runs (e.g. "--method vi --tolerance 1e-12"). With the
/// default method (auto) they also get --exact-max-states 0, so that they stay double (auto
/// would otherwise answer a missed request on a small model in exact arithmetic: the double
/// certificates are what is checked here). Never throws for a violation: they are collected
/// in `violations` (so that the same check serves Catch tests and RapidCheck properties).
inline InvariantStats check_certificate_invariant(const std::string& model,
                                                  const std::string& extra_args = "") {
  const bool automatic = extra_args.find("--method") == std::string::npos ||
                         extra_args.find("--method auto") != std::string::npos;
  const std::string extra = extra_args + (automatic ? " --exact-max-states 0" : "");
  using detail_invariant::exact_decimal;
  using detail_invariant::key;
  InvariantStats st;
  const auto fail = [&](const std::string& what) {
    st.violations.push_back(model + " " + extra + ": " + what);
  };
  try {
    const CliResult xc = run_cli("solve '" + model + "' --exact --format csv");
    st.exact_exit = xc.exit_code;
    if (xc.exit_code != 0 && xc.exit_code != 1) {
      fail("exact run exit " + std::to_string(xc.exit_code) + ": " + xc.err);
      return st;
    }
    std::map<std::string, std::vector<std::string>> exact;
    const auto xrows = parse_csv(xc.out);
    if (xrows.empty() || xrows[0].size() != 10) {
      fail("exact CSV header");
      return st;
    }
    for (std::size_t i = 1; i < xrows.size(); ++i) exact[key(xrows[i])] = xrows[i];
    const auto exact_value = [&](const std::string& k) -> std::optional<Rational> {
      const auto it = exact.find(k);
      if (it == exact.end() || it->second[8] != "exact") return std::nullopt;
      return exact_decimal(it->second[5]);
    };
    const auto compare = [&](const std::string& where, const std::string& k, double value,
                             const Rational& bound) {
      const auto x = exact_value(k);
      if (!x) {
        fail(where + " " + k + ": certified in double but not exact in the exact run");
        return;
      }
      const Rational err = abs(from_double_exact(value) - *x);
      if (err > bound) {
        std::ostringstream os;
        os.precision(17);
        os << where << " " << k << ": double " << value << ", exact " << format_rational(*x)
           << ", error " << err.get_d() << " > bound " << bound.get_d();
        fail(os.str());
      }
      ++st.checked;
    };

    // CSV
    const CliResult dc = run_cli("solve '" + model + "' --format csv " + extra);
    st.double_exit = dc.exit_code;
    if (dc.exit_code != 0 && dc.exit_code != 1) {
      fail("double run exit " + std::to_string(dc.exit_code) + ": " + dc.err);
      return st;
    }
    const auto drows = parse_csv(dc.out);
    for (std::size_t i = 1; i < drows.size(); ++i) {
      const auto& r = drows[i];
      if (r.size() != 10) {
        fail("CSV row of " + std::to_string(r.size()) + " fields");
        continue;
      }
      if (r[5].empty()) continue;  // policy rows
      if (r[8] != "certified-bound") {
        if (r[7] != "inf") fail("CSV " + key(r) + ": " + r[8] + " with bound " + r[7]);
        ++st.estimated;
        continue;
      }
      compare("CSV", key(r), std::strtod(r[5].c_str(), nullptr), exact_decimal(r[7]));
    }

    // JSON
    const CliResult dj = run_cli("solve '" + model + "' --format json " + extra);
    if (dj.exit_code != dc.exit_code) fail("JSON run exit differs from CSV run");
    const nlohmann::json j = nlohmann::json::parse(dj.out);
    bool all_meet = true;
    const auto certified = [&](const nlohmann::json& c) {
      const std::string status = c.at("status"), accuracy = c.at("accuracy");
      all_meet = all_meet && status == "converged" &&
                 (accuracy == "certified-bound" || accuracy == "exact");
      return accuracy == "certified-bound";
    };
    // JSON (schema qdecomp-solve 1): every value carries its own bound (null: none proven),
    // which must hold against the exact run and equal the CSV's bound column for that entry
    std::map<std::string, std::string> csv_bound;
    for (std::size_t i = 1; i < drows.size(); ++i)
      if (drows[i].size() == 10 && !drows[i][5].empty()) csv_bound[key(drows[i])] = drows[i][7];
    if (j.value("schema", "") != "qdecomp-solve" || j.value("version", 0) != 1)
      fail("JSON schema/version missing");
    const auto& names = j.at("model").at("component_names");
    const auto check_json = [&](const std::string& k, const nlohmann::json& v) {
      const auto& b = v.at("bound");
      const auto it = csv_bound.find(k);
      if (it == csv_bound.end()) {
        fail("JSON " + k + ": no CSV row");
        return;
      }
      // the same text in both (format_bound's); compared as the doubles they read as
      if (b.is_null()
              ? it->second != "inf"
              : it->second == "inf" || std::strtod(it->second.c_str(), nullptr) != b.get<double>())
        fail("JSON " + k + ": bound " + b.dump() + ", CSV " + it->second);
      if (!b.is_null() && !v.at("decimal").is_null())
        compare("JSON", k, v["decimal"].get<double>(), exact_decimal(it->second));
    };
    const auto sa = [](const nlohmann::json& row) {
      return std::string(row.at("state_name")) + "|" +
             (row.contains("action_name") ? std::string(row["action_name"]) : "");
    };
    if (j.contains("optimal")) {
      const auto& o = j["optimal"];
      certified(o.at("certificate_total"));
      certified(o.at("certificate"));
      if (o.contains("q"))
        for (const auto& row : o["q"]) {
          check_json("optimal|Q*|total|" + sa(row), row.at("Q"));
          for (std::size_t c = 0; c < row.at("Q_j").size(); ++c)
            check_json("optimal|Q*_j|" + std::string(names.at(c)) + "|" + sa(row), row["Q_j"][c]);
        }
    }
    if (j.contains("selfish")) {
      const auto& o = j["selfish"];
      certified(o.at("certificate"));
      if (o.contains("q"))
        for (const auto& row : o["q"]) {
          for (std::size_t c = 0; c < row.at("Q_j").size(); ++c)
            check_json("selfish|Q~_j|" + std::string(names.at(c)) + "|" + sa(row), row["Q_j"][c]);
          check_json("selfish|sum_j Q~_j|total|" + sa(row), row.at("sum"));
        }
      if (o.contains("policy_value_certificate")) certified(o["policy_value_certificate"]);
      if (o.contains("policy_values"))
        for (const auto& row : o["policy_values"]) {
          for (std::size_t c = 0; c < row.at("V_j").size(); ++c)
            check_json("selfish|V^pi~_j|" + std::string(names.at(c)) + "|" + sa(row),
                       row["V_j"][c]);
          if (row.contains("loss")) check_json("selfish|loss|total|" + sa(row), row["loss"]);
        }
    }
    if ((dc.exit_code == 0) != all_meet)
      fail("exit " + std::to_string(dc.exit_code) + " but the certificates " +
           (all_meet ? "all" : "do not all") + " meet the request");

    // table: certificate lines in the order optimal (Q*, Q*_j), selfish (Q~_j..., V^pi~)
    const CliResult dt = run_cli("solve '" + model + "' --format table " + extra);
    if (dt.exit_code != dc.exit_code) fail("table run exit differs from CSV run");
    std::vector<nlohmann::json> certs;
    if (j.contains("optimal")) {
      certs.push_back(j["optimal"]["certificate_total"]);
      if (j["optimal"].contains("certificate_components"))
        certs.push_back(j["optimal"]["certificate_components"]);
    }
    if (j.contains("selfish")) {
      for (const auto& c : j["selfish"]["certificates_selfish"]) certs.push_back(c);
      if (j["selfish"].contains("policy_value_certificate"))
        certs.push_back(j["selfish"]["policy_value_certificate"]);
    }
    const std::regex line(
        R"((certificate \([^)]*\)|value of pi~ per component[^:]*): ([a-z-]+), ([a-z-]+)(, bound ([^,]+))?)");
    std::size_t n = 0;
    for (auto it = std::sregex_iterator(dt.out.begin(), dt.out.end(), line);
         it != std::sregex_iterator(); ++it, ++n) {
      if (n >= certs.size()) {
        fail("table has more certificate lines than JSON");
        break;
      }
      const auto& c = certs[n];
      if ((*it)[2].str() != std::string(c["status"]) ||
          (*it)[3].str() != std::string(c["accuracy"]))
        fail("table line '" + it->str() + "' differs from JSON " + c.dump());
      if ((*it)[5].matched && c["bound"].is_number() &&
          exact_decimal((*it)[5].str()) < from_double_exact(c["bound"].get<double>()))
        fail("table line '" + it->str() + "' prints a bound below " + c["bound"].dump());
    }
    if (n != certs.size()) fail("table and JSON certificate counts differ");
  } catch (const std::exception& e) {
    fail(std::string("exception: ") + e.what());
  }
  return st;
}

}  // namespace qdecomp::testing

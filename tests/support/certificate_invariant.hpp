#pragma once
// The promise of every certificate (issue 9): every double value that qdecomp prints with a
// certified bound is within that bound of the exact value of the exact model, in every output
// format. check_certificate_invariant runs `qdecomp solve` on a model file in double (CSV, JSON
// and table) and with --exact (CSV), and checks, decided exactly in rationals:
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
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include <map>
#include <regex>
#include <string>
#include <vector>

#include "mdp/rational.hpp"
#include "support/csv.hpp"
#include "support/run_cli.hpp"

namespace qdecomp::testing {

struct InvariantStats {
  int checked = 0;    ///< certified values compared with their exact value
  int estimated = 0;  ///< values printed without a certified bound
  int double_exit = -1, exact_exit = -1;
};

namespace detail_invariant {

inline std::string key(const std::vector<std::string>& r) {
  return r[0] + "|" + r[1] + "|" + r[2] + "|" + r[3] + "|" + r[4];
}

inline Rational exact_decimal(const std::string& text) {
  auto x = parse_rational(text);
  INFO("not a number: '" << text << "'");
  REQUIRE(x.has_value());
  return *x;
}

}  // namespace detail_invariant

/// `extra` is appended to the double runs (e.g. "--method vi --tolerance 1e-12").
inline InvariantStats check_certificate_invariant(const std::string& model,
                                                  const std::string& extra = "") {
  using detail_invariant::exact_decimal;
  using detail_invariant::key;
  InvariantStats st;
  const CliResult xc = run_cli("solve '" + model + "' --exact --format csv");
  INFO("model " << model << " " << extra << "\nexact stderr: " << xc.err);
  REQUIRE((xc.exit_code == 0 || xc.exit_code == 1));
  st.exact_exit = xc.exit_code;
  std::map<std::string, std::vector<std::string>> exact;
  const auto xrows = parse_csv(xc.out);
  REQUIRE(!xrows.empty());
  REQUIRE(xrows[0].size() == 10);
  for (std::size_t i = 1; i < xrows.size(); ++i) exact[key(xrows[i])] = xrows[i];
  const auto exact_value = [&](const std::string& k) -> std::optional<Rational> {
    const auto it = exact.find(k);
    if (it == exact.end() || it->second[8] != "exact") return std::nullopt;
    return exact_decimal(it->second[5]);
  };

  // CSV
  const CliResult dc = run_cli("solve '" + model + "' --format csv " + extra);
  INFO("double stderr: " << dc.err);
  REQUIRE((dc.exit_code == 0 || dc.exit_code == 1));
  st.double_exit = dc.exit_code;
  const auto drows = parse_csv(dc.out);
  REQUIRE(!drows.empty());
  for (std::size_t i = 1; i < drows.size(); ++i) {
    const auto& r = drows[i];
    REQUIRE(r.size() == 10);
    if (r[5].empty()) continue;  // policy rows
    if (r[8] != "certified-bound") {
      INFO("row " << key(r) << " accuracy " << r[8] << " bound " << r[7]);
      CHECK(r[7] == "inf");  // no bound printed without a proof
      ++st.estimated;
      continue;
    }
    const auto x = exact_value(key(r));
    INFO("CSV row " << key(r) << ": double " << r[5] << " +- " << r[7]);
    REQUIRE(x.has_value());
    const Rational err = abs(from_double_exact(std::stod(r[5])) - *x);
    INFO("exact " << format_rational(*x) << ", error " << err.get_d());
    CHECK(err <= exact_decimal(r[7]));
    ++st.checked;
  }

  // JSON
  const CliResult dj = run_cli("solve '" + model + "' --format json " + extra);
  REQUIRE(dj.exit_code == dc.exit_code);
  const nlohmann::json j = nlohmann::json::parse(dj.out);
  bool all_meet = true;
  const auto certified = [&](const nlohmann::json& c) {
    const std::string status = c.at("status"), accuracy = c.at("accuracy");
    all_meet =
        all_meet && status == "converged" && (accuracy == "certified-bound" || accuracy == "exact");
    return accuracy == "certified-bound";
  };
  const auto check_json = [&](const std::string& k, const nlohmann::json& v, double bound) {
    const auto x = exact_value(k);
    INFO("JSON value " << k << " = " << v.dump() << " +- " << bound);
    REQUIRE(x.has_value());
    CHECK(abs(from_double_exact(v.get<double>()) - *x) <= from_double_exact(bound));
    ++st.checked;
  };
  if (j.contains("optimal")) {
    const auto& o = j["optimal"];
    const bool total_ok = certified(o.at("certificate_total"));
    const bool comp_ok = certified(o.at("certificate"));
    if (o.contains("q"))
      for (const auto& row : o["q"]) {
        const std::string sa = std::string(row["state"]) + "|" + std::string(row["action"]);
        if (total_ok)
          check_json("optimal|Q*|total|" + sa, row["Q"], o["certificate_total"]["bound"]);
        if (comp_ok && row.contains("Q_j"))
          for (const auto& [c, v] : row["Q_j"].items())
            check_json("optimal|Q*_j|" + c + "|" + sa, v, o["certificate"]["bound"]);
      }
  }
  if (j.contains("selfish")) {
    const auto& o = j["selfish"];
    const bool q_ok = certified(o.at("certificate"));
    if (o.contains("q") && q_ok)
      for (const auto& row : o["q"]) {
        const std::string sa = std::string(row["state"]) + "|" + std::string(row["action"]);
        for (const auto& [c, v] : row["Q_j"].items())
          check_json("selfish|Q~_j|" + c + "|" + sa, v, o["certificate"]["bound"]);
      }
    if (o.contains("policy_value_certificate") && certified(o["policy_value_certificate"]) &&
        o.contains("policy_values"))
      for (const auto& row : o["policy_values"])
        for (const auto& [c, v] : row["V_j"].items())
          check_json("selfish|V^pi~_j|" + c + "|" + std::string(row["state"]) + "|", v,
                     o["policy_value_certificate"]["bound"]);
  }
  CHECK((dc.exit_code == 0) == all_meet);

  // table: certificate lines in the order optimal (Q*, Q*_j), selfish (Q~_j..., V^pi~)
  const CliResult dt = run_cli("solve '" + model + "' --format table " + extra);
  REQUIRE(dt.exit_code == dc.exit_code);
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
  std::vector<std::smatch> found;
  std::size_t n = 0;
  for (auto it = std::sregex_iterator(dt.out.begin(), dt.out.end(), line);
       it != std::sregex_iterator(); ++it, ++n) {
    INFO("table line: " << it->str());
    REQUIRE(n < certs.size());
    CHECK((*it)[2].str() == std::string(certs[n]["status"]));
    CHECK((*it)[3].str() == std::string(certs[n]["accuracy"]));
    if ((*it)[5].matched && (*it)[5].str() != "inf")
      CHECK(exact_decimal((*it)[5].str()) >= from_double_exact(certs[n]["bound"].get<double>()));
  }
  CHECK(n == certs.size());
  return st;
}

}  // namespace qdecomp::testing

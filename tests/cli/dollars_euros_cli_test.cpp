// The dollars-and-euros commands through the built CLI: `table dollars-euros`, `map
// dollars-euros`, `reproduce`. Expected numbers are derived by hand in the comments (not by the
// code under test): with c = 1 - eps*gamma,
//   V~_d = (1-eps)/c,  Q~_d(a) = (1-eps) r_d(a) + eps*gamma*V~_d (moves), Q~_d(NoOp) = gamma V~_d
//   pi* = Up, V*_d = (3/5)(1-eps)/c,  Q*_d(a) = (1-eps) r_d(a) + eps*gamma*V*_d, NoOp gamma V*_d
// and the paper's printed lines (Sections 3.1.2, 3.2.2) evaluated by hand.
#include <sys/wait.h>

#include <catch2/catch.hpp>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "support/csv.hpp"
#include "support/run_cli.hpp"

using qdecomp::testing::parse_csv;
using qdecomp::testing::run_cli;
using qdecomp::testing::slurp;
namespace fs = std::filesystem;

namespace {

/// CSV rows keyed by "quantity/action" (header row dropped), columns by header name.
std::map<std::string, std::map<std::string, std::string>> table_rows(const std::string& csv) {
  const auto rows = parse_csv(csv);
  REQUIRE(rows.size() > 1);
  std::map<std::string, std::map<std::string, std::string>> out;
  for (std::size_t r = 1; r < rows.size(); ++r) {
    REQUIRE(rows[r].size() == rows[0].size());
    std::map<std::string, std::string> m;
    for (std::size_t c = 0; c < rows[0].size(); ++c) m[rows[0][c]] = rows[r][c];
    out[m["quantity"] + "/" + m["action"]] = m;
  }
  return out;
}

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("qdecomp_de_cli_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  return d;
}

}  // namespace

TEST_CASE("table dollars-euros at eps = 1/3 - gamma = 1/2: hand-derived fractions", "[cli]") {
  // c = 1 - 1/6 = 5/6.  Selfish: V~_d = (2/3)/(5/6) = 4/5.
  //   Q~_d: Left 2/3 + (1/6)(4/5) = 4/5; Up (2/3)(3/5) + 2/15 = 8/15; Right 2/15; NoOp 2/5.
  //   Q~: Left = Right = 4/5 + 2/15 = 14/15; Up 16/15; NoOp 4/5. pi~ = Up, V^pi~ = V* = 24/25.
  //   Paper: Q~_d(Up) = (2/3)(3/5 + (1/2)(1/3)(2/3)/(5/6)) = (2/3)(11/15) = 22/45 (wrong);
  //          Q~(Left) = 1/(5/6) = 6/5 (wrong); Q~(NoOp) = 2(2/3)(1/2)/(5/6) = 4/5 (right).
  // Optimal: V*_d = (3/5)(2/3)/(5/6) = 12/25.
  //   Q*_d: Left 2/3 + (1/6)(12/25) = 56/75; Up 12/25; Right 2/25; NoOp 6/25.
  //   Q*: Left 56/75 + 2/25 = 62/75; Up 24/25; NoOp 12/25.
  //   Paper: Q*_d(Up) = 0.6 (1/3)/(5/6) = 6/25 (wrong); Q*_d(NoOp) printed = Q*_d(Right) = 2/25.
  const auto r = run_cli("table dollars-euros --epsilon 1/3 --gamma 0.5 --format csv");
  REQUIRE(r.exit_code == 0);
  auto rows = table_rows(r.out);
  struct Want {
    const char* key;
    const char* paper;
    const char* exact;
    const char* flag;
  };
  const Want want[] = {
      {"Q~_d/Left", "4/5", "4/5", "same"},
      {"Q~_d/Up", "22/45", "8/15", "DIFFERS"},
      {"Q~_d/Right", "2/15", "2/15", "same"},
      {"Q~_d/NoOp", "2/5", "2/5", "same"},
      {"Q~_e/Left", "2/15", "2/15", "same"},
      {"Q~_e/Right", "4/5", "4/5", "same"},
      {"Q~/Left", "6/5", "14/15", "DIFFERS"},
      {"Q~/Right", "6/5", "14/15", "DIFFERS"},
      {"Q~/Up", "", "16/15", ""},
      {"Q~/NoOp", "4/5", "4/5", "same"},
      {"Q*_d/Left", "56/75", "56/75", "same"},
      {"Q*_d/Up", "6/25", "12/25", "DIFFERS"},
      {"Q*_d/Right", "2/25", "2/25", "same"},
      {"Q*_d/NoOp", "2/25", "6/25", "DIFFERS"},
      {"Q*_e/Right", "56/75", "56/75", "same"},
      {"Q*/Left", "", "62/75", ""},
      {"Q*/Up", "", "24/25", ""},
      {"Q*/NoOp", "", "12/25", ""},
      {"V*/", "", "24/25", ""},
      {"V^pi~/", "", "24/25", ""},
      {"loss V* - V^pi~/", "", "0", ""},
      {"pi~(s0)/", "", "Up", ""},
      {"pi*(s0)/", "Up", "Up", "same"},
  };
  for (const auto& w : want) {
    INFO(w.key);
    REQUIRE(rows.count(w.key) == 1);
    auto& row = rows[w.key];
    CHECK(row["paper"] == w.paper);
    CHECK(row["exact"] == w.exact);
    CHECK(row["closed"] == w.exact);
    CHECK(row["paper_vs_exact"] == w.flag);
  }
  // the double column is within its bound of the hand value 8/15
  const double d = std::stod(rows["Q~_d/Up"]["double"]);
  const double b = std::stod(rows["Q~_d/Up"]["bound"]);
  CHECK(b < 1e-12);
  CHECK(std::abs(d - 8.0 / 15.0) <= b + 1e-16);

  // Markdown is the default and shows the same fractions
  const auto md = run_cli("table dollars-euros --epsilon 1/3 --gamma 1/2");
  REQUIRE(md.exit_code == 0);
  CHECK(md.out.find("| Q\\~\\_d | Up | 22/45 | 8/15 | 8/15 |") != std::string::npos);
  CHECK(md.out.find("**DIFFERS**") != std::string::npos);
  CHECK(md.out.find("## Certificates") != std::string::npos);
}

TEST_CASE("table dollars-euros --format json parses and holds the exact values", "[cli]") {
  // eps = 0, gamma = 9/10: Q~(NoOp) = 2 gamma = 9/5 > Q~(Up) = 6/5 > Q~(Left) = 1, so
  // pi~ = NoOp, V^pi~ = 0, V* = 6/5, loss = 6/5; Q*_d(NoOp) = gamma (3/5) = 27/50.
  const auto r = run_cli("table dollars-euros --epsilon 0 --gamma 9/10 --format json");
  REQUIRE(r.exit_code == 0);
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["epsilon"]["exact"] == "0");
  CHECK(j["gamma"]["exact"] == "9/10");
  CHECK(j["internal_errors"].empty());
  std::map<std::string, nlohmann::json> by;
  for (const auto& row : j["rows"])
    by[row["quantity"].get<std::string>() + "/" + row["action"].get<std::string>()] = row;
  CHECK(by["Q~/NoOp"]["exact"]["exact"] == "9/5");
  CHECK(by["Q~/Up"]["exact"]["exact"] == "6/5");
  CHECK(by["Q~/Up"]["paper"].is_null());
  CHECK(by["Q~/Left"]["exact"]["exact"] == "1");
  CHECK(by["V*/"]["exact"]["exact"] == "6/5");
  CHECK(by["V^pi~/"]["exact"]["exact"] == "0");
  CHECK(by["loss V* - V^pi~/"]["exact"]["exact"] == "6/5");
  CHECK(by["Q*_d/NoOp"]["exact"]["exact"] == "27/50");
  CHECK(by["pi~(s0)/"]["exact"] == "NoOp");
  CHECK(by["pi~(s0)/"]["paper"] == "NoOp");  // 9/10 > 0.5: the paper's claim holds here
  CHECK(by["pi~(s0)/"]["paper_vs_exact"] == "same");

  // eps = 0, gamma = 11/20 (docs/errata.md E3): Q~(Up) = 6/5 > Q~(NoOp) = 11/10: Up, while the
  // paper's "gamma > 0.5" says NoOp
  const auto w = run_cli("table dollars-euros --epsilon 0 --gamma 0.55 --format json");
  REQUIRE(w.exit_code == 0);
  const auto k = nlohmann::json::parse(w.out);
  bool found = false;
  for (const auto& row : k["rows"])
    if (row["quantity"] == "pi~(s0)") {
      found = true;
      CHECK(row["exact"] == "Up");
      CHECK(row["paper"] == "NoOp");
      CHECK(row["paper_vs_exact"] == "DIFFERS");
    } else if (row["quantity"] == "Q~" && row["action"] == "NoOp") {
      CHECK(row["exact"]["exact"] == "11/10");
    }
  CHECK(found);
}

TEST_CASE("table dollars-euros refuses bad parameters with exit code 2", "[cli]") {
  struct Bad {
    const char* args;
    const char* message;
  };
  const Bad bad[] = {
      {"--epsilon 1.5", "--epsilon: must be in [0, 1], got '1.5' = 3/2"},
      {"--epsilon -1/10", "--epsilon: must be in [0, 1]"},
      {"--gamma 1", "--gamma: must be in (0, 1)"},
      {"--gamma 0", "--gamma: must be in (0, 1)"},
      {"--gamma abc", "--gamma: 'abc' is not an exact number"},
      {"--gamma nan", "--gamma: 'nan' is not an exact number"},
      {"--epsilon 1/0", "--epsilon: '1/0' is not an exact number"},
      {"--gamma", "--gamma"},  // missing value (CLI11 parse error)
      {"--left-dollars -1", "--left-dollars: must be >= 0"},
      {"--up-euros x", "--up-euros: 'x' is not an exact number"},
      {"--format xml", "--format"},
  };
  for (const auto& b : bad) {
    INFO(b.args);
    const auto r = run_cli(std::string("table dollars-euros ") + b.args);
    CHECK(r.exit_code == 2);
    CHECK(r.out.empty());
    CHECK(r.err.find(b.message) != std::string::npos);
  }
  const auto none = run_cli("table");
  CHECK(none.exit_code == 2);
}

TEST_CASE("map dollars-euros writes map.csv with hand-checked classes", "[cli]") {
  // N = 11: eps = i/10, gamma = k/12. NoOp iff eps < 1 and gamma > 3/(5 - 2 eps):
  //   (0, 7/12): 7/12 < 3/5 -> Up;       (0, 2/3): 2/3 > 3/5 -> NoOp
  //   (1/2, 3/4): 3/(5-1) = 3/4 -> tie {Up, NoOp} -> other;  (1, 1/2): all tie -> other
  //   (1/5, 2/3): 3/4.6 = 15/23 < 2/3 -> NoOp;  (9/10, 11/12): 3/3.2 = 15/16 > 11/12 -> Up
  //   (1/10, 1/2): Up (below both the paper's 0.5 and 5/8)
  const fs::path dir = fresh_dir("map");
  const auto r =
      run_cli("map dollars-euros --resolution 11 --no-figure --output-dir '" + dir.string() + "'");
  REQUIRE(r.exit_code == 0);
  const auto rows = parse_csv(slurp(dir / "map.csv"));
  REQUIRE(rows.size() == 1 + 11 * 11);
  std::map<std::string, std::vector<std::string>> at;
  for (std::size_t i = 1; i < rows.size(); ++i) at[rows[i][0] + " " + rows[i][1]] = rows[i];
  auto cls = [&](const char* key) { return at.at(key)[4]; };
  CHECK(cls("0 7/12") == "Up");
  CHECK(cls("0 2/3") == "NoOp");
  CHECK(cls("1/2 3/4") == "other");
  CHECK(at.at("1/2 3/4")[6] == "{Up,NoOp}");
  CHECK(at.at("1/2 3/4")[10] == "1");  // ties are always re-solved exactly
  CHECK(cls("1 1/2") == "other");
  CHECK(at.at("1 1/2")[6] == "{Left,Up,Right,NoOp}");
  CHECK(cls("1/5 2/3") == "NoOp");
  CHECK(cls("9/10 11/12") == "Up");
  CHECK(cls("1/10 1/2") == "Up");
  CHECK(at.at("1/2 3/4")[9] == "3/4");  // exact boundary 3/(5 - 2 eps)
  CHECK(!fs::exists(dir / "map.png"));
  fs::remove_all(dir);
}

TEST_CASE("map dollars-euros draws map.png and map.svg with gnuplot", "[cli]") {
  const fs::path dir = fresh_dir("fig");
  const auto r = run_cli("map dollars-euros --resolution 21 --output-dir '" + dir.string() + "'");
  REQUIRE(r.exit_code == 0);
  const std::string png = slurp(dir / "map.png"), svg = slurp(dir / "map.svg");
  REQUIRE(png.size() > 1000);
  CHECK(png.compare(0, 4, "\x89PNG") == 0);
  CHECK(svg.find("<svg") != std::string::npos);
  CHECK(fs::exists(dir / "map.csv"));
  fs::remove_all(dir);

  // gnuplot missing: a clear message and exit 3 (nothing computed)
  const std::string cmd_env = "env QDECOMP_GNUPLOT=/nonexistent/gnuplot ";
  const std::string cmd =
      cmd_env + "'" + QDECOMP_CLI_PATH + "' map dollars-euros --resolution 5 --output-dir '" +
      dir.string() + "' >/dev/null 2>'" + (fs::temp_directory_path() / "qd_gp_err").string() + "'";
  const int status = std::system(cmd.c_str());
  CHECK(WEXITSTATUS(status) == 3);
  const std::string err = slurp(fs::temp_directory_path() / "qd_gp_err");
  CHECK(err.find("gnuplot-nox") != std::string::npos);
  CHECK(err.find("internal error") == std::string::npos);
  fs::remove(fs::temp_directory_path() / "qd_gp_err");
  fs::remove_all(dir);
}

TEST_CASE("reproduce --quick writes the report folder", "[cli]") {
  const fs::path dir = fresh_dir("report");
  const auto r = run_cli("reproduce --quick --output '" + dir.string() + "'");
  REQUIRE(r.exit_code == 0);
  for (const char* f :
       {"report.md", "map.png", "map.svg", "map.csv", "tables/dollars_euros_default.csv",
        "tables/dollars_euros_outside.csv", "tables/dollars_euros_paper-wrong.csv",
        "racetrack/references.csv", "racetrack/figure2.png", "racetrack/figure2.svg",
        "racetrack/figure2_curves.csv", "racetrack/figure2_final.csv"}) {
    INFO(f);
    CHECK(fs::exists(dir / f));
  }
  const std::string md = slurp(dir / "report.md");
  for (const char* s : {"## What was run", "reproduce --output", "## Dollars and euros",
                        "### Tables at the paper-relevant points",
                        "#### Dollars and euros at epsilon = 1/10, gamma = 9/10",
                        "#### Dollars and euros at epsilon = 1/10, gamma = 3/5", "![", "(map.png)",
                        "build/qdecomp map dollars-euros --resolution 41", "## Errata of the paper",
                        "E3.", "## Claims of the paper and their verdicts", "##### Certificates",
                        "Printed values this run finds wrong", "## Files written",
                        "## The racetrack (paper Section 4, Figure 2)", "### Exact references",
                        "(racetrack/figure2.png)", "### The paper's findings"}) {
    INFO(s);
    CHECK(md.find(s) != std::string::npos);
  }
  // no temporary files left behind by the atomic writer
  for (const auto& e : fs::recursive_directory_iterator(dir))
    CHECK(e.path().filename().string().find(".tmp.") == std::string::npos);
  // the report's table is the one `qdecomp table` writes for the same point
  // (with the learned columns the report turns on in --quick mode: docs/report.md)
  const auto t = run_cli(
      "table dollars-euros --epsilon 1/10 --gamma 3/5 --learn-steps 20000 --learn-seeds 10 "
      "--learn-seed 1 --format csv");
  REQUIRE(t.exit_code == 0);
  CHECK(slurp(dir / "tables/dollars_euros_paper-wrong.csv") == t.out);
  fs::remove_all(dir);
}

// The dollars-and-euros part of `qdecomp reproduce`, and the errata and claims parts.
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>

#include "qdecomp/analytic/dollars_euros.hpp"
#include "qdecomp/analytic/dollars_euros_paper.hpp"
#include "qdecomp/experiments/dollars_euros_map.hpp"
#include "qdecomp/experiments/dollars_euros_table.hpp"
#include "qdecomp/experiments/format.hpp"
#include "qdecomp/experiments/gnuplot.hpp"
#include "qdecomp/experiments/report.hpp"

namespace qdecomp::experiments {
namespace {

namespace de = analytic::dollars_euros;
namespace fs = std::filesystem;

struct ReportPoint {
  std::string id, description;
  Rational epsilon, gamma;
};

/// The paper-relevant points: the default (inside the NoOp region), one outside the region and
/// below the paper's gamma = 0.5, and one with 0.5 < gamma < 3/(5 - 2 eps) where the paper's
/// statement "gamma > 0.5 => NoOp" is wrong.
std::vector<ReportPoint> report_points() {
  return {
      {"default", "the world's default, inside the selfish-NoOp region (9/10 > 3/(5 - 1/5) = 5/8)",
       Rational(1, 10), Rational(9, 10)},
      {"outside", "outside the NoOp region (2/5 < 5/8; also below the paper's 0.5)",
       Rational(1, 10), Rational(2, 5)},
      {"paper-wrong",
       "0.5 < gamma = 3/5 < 3/(5 - 2 eps) = 5/8: the paper's \"gamma > 0.5\" predicts NoOp, the "
       "selfish arbitrator chooses Up",
       Rational(1, 10), Rational(3, 5)},
  };
}

std::string table_file(const ReportPoint& p) {
  return "tables/dollars_euros_" + p.id + ".csv";
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

}  // namespace

ReportSection dollars_euros_report_part(ReportContext& ctx) {
  ReportSection s;
  s.title = "Dollars and euros (paper Figure 1, Sections 1, 3.1.2, 3.2.2)";
  std::ostringstream md;
  md << "One decision state s0; Left pays 1 dollar, Up 0.6 dollars and 0.6 euros, Right 1 euro "
        "(each move fails with probability epsilon and stays in s0), NoOp stays. World: "
        "`src/worlds/dollars_euros.hpp`; closed forms: `analytic/dollars_euros.hpp` "
        "(docs/worlds/dollars-euros.md); the paper's printed formulas: "
        "`analytic/dollars_euros_paper.hpp`.\n\n";
  // Learned columns with small defaults (docs/report.md): local Q beside Q~, local Sarsa beside Q*.
  DeLearnOptions learn;
  learn.steps = ctx.quick() ? 20000 : 100000;
  learn.seeds = 10;
  learn.root_seed = 1;
  learn.threads = 2;
  md << "### Tables at the paper-relevant points\n\n";
  for (const auto& pt : report_points()) {
    DollarsEurosOptions o;
    o.epsilon = pt.epsilon;
    o.gamma = pt.gamma;
    DeTable t = dollars_euros_table(o);
    add_learned_columns(t, learn);
    s.converged = s.converged && t.all_converged;
    for (const auto& e : t.internal_errors)
      s.internal_errors.push_back("table " + pt.id + ": " + e);
    const std::string file = table_file(pt);
    ctx.write(file, render_csv(t));
    md << "Point **" << pt.id << "**: " << pt.description << ". CSV: `" << file
       << "`, regenerate with `"
       << dollars_euros_table_command(o, "csv", (fs::path(ctx.output_arg) / file).string(), learn)
       << "`.\n\n";
    md << render_markdown(t, 4);
  }

  const int N = ctx.quick() ? 41 : 201;
  DeMapOptions mo;
  mo.resolution = N;
  const DeMap map = dollars_euros_map(mo);
  for (const auto& e : map.internal_errors) s.internal_errors.push_back("map: " + e);
  ctx.write("map.csv", map_csv(map));
  const MapFigure fig = plot_map(map);
  ctx.write("map.png", fig.png);
  ctx.write("map.svg", fig.svg);
  const int total = N * N;
  const double area = 1 - 1.5 * std::log(5.0 / 3.0);
  md << "### Where the selfish arbitrator chooses NoOp\n\n"
     << "![pi~(s0) over the (epsilon, gamma) plane](map.png)\n\n"
     << "Figure: `map.png` (also `map.svg`), data `map.csv`; regenerate with `"
     << dollars_euros_map_command(mo, ctx.output_arg) << "`. Each pixel is an exact rational "
     << "grid point (epsilon = i/" << N - 1 << ", gamma = k/" << N + 1
     << ") classified by the exact argmax of sum_j Q~_j(s0, .) from the closed forms; "
     << map.solver_checked << " of the " << total
     << " points (every tie and a regular subset) were re-solved with the exact rational "
        "solver and agree"
     << (map.internal_errors.empty() ? "" : " EXCEPT AS LISTED BELOW") << ".\n\n"
     << "| class | grid points |\n|---|---|\n";
  for (int c = 0; c < 4; ++c)
    md << "| " << class_name(static_cast<SelfishClass>(c)) << " | " << map.counts[c] << " |\n";
  md << "\n"
     << "The dashed line is the paper's stated boundary gamma = 0.5; the solid line is the exact "
        "boundary gamma = 3/(5 - 2 epsilon) (docs/errata.md E3): NoOp is chosen iff eps < 1 and "
        "gamma is above it. \"other\" points are ties: {Up, NoOp} exactly on the curve and the "
        "four-way tie at epsilon = 1. At "
     << map.paper_wrong << " of the " << total
     << " grid points gamma > 0.5 but pi~(s0) is not NoOp (the paper's statement fails). "
     << fmt::format(
            "The NoOp fraction of the grid is {}/{} = {:.4f}; the exact area of the region in "
            "the unit square is 1 - (3/2) ln(5/3) = {:.4f}.\n\n",
            map.counts[0], total, static_cast<double>(map.counts[0]) / total, area);
  s.markdown = md.str();
  return s;
}

ReportSection errata_report_part(ReportContext& ctx) {
  ReportSection s;
  s.title = "Errata of the paper";
  std::ostringstream md;
  if (ctx.source_dir()) {
    const std::string text = read_text(*ctx.source_dir() / "docs" / "errata.md");
    md << "Summary of `docs/errata.md` (read from the source tree at run time): each erratum, "
          "its corrected statement, and the command that proves it (proof programs are in "
          "`build/proofs/`, ctest label `proofs`: `ctest -L proofs` in the build directory).\n\n";
    std::istringstream in(text);
    std::string line, section;
    struct Entry {
      std::string heading, correct, command;
    };
    std::vector<std::pair<std::string, Entry>> entries;
    std::string* target = nullptr;
    while (std::getline(in, line)) {
      if (line.rfind("## ", 0) == 0) {
        section = line.substr(3);
        target = nullptr;
      } else if (line.rfind("### ", 0) == 0) {
        entries.push_back({section, Entry{line.substr(4), "", ""}});
        target = nullptr;
      } else if (!entries.empty() && line.rfind("- ", 0) == 0) {
        auto& e = entries.back().second;
        if (line.rfind("- Correct:", 0) == 0) {
          e.correct = line.substr(10);
          target = &e.correct;
        } else if (line.rfind("- Command:", 0) == 0) {
          e.command = line.substr(10);
          target = &e.command;
        } else {
          target = nullptr;
        }
      } else if (target && !line.empty() && line[0] == ' ') {
        *target += " " + line.substr(line.find_first_not_of(' '));
      } else {
        target = nullptr;
      }
    }
    std::string last;
    for (const auto& [sec, e] : entries) {
      if (sec != last) md << (last.empty() ? "" : "\n") << "**" << sec << "**\n\n";
      last = sec;
      md << "- **" << e.heading << "**";
      if (!e.correct.empty()) md << " Correct:" << e.correct;
      if (!e.command.empty()) md << " Proof:" << e.command;
      md << "\n";
    }
    md << "\n" << entries.size() << " errata listed in docs/errata.md.\n\n";
  } else {
    md << "`docs/errata.md` is not available (binary run outside its source tree). Summary "
          "generated by the code: the printed formulas transcribed in "
          "`analytic/dollars_euros_paper.hpp` that disagree with the exact solver below, plus "
          "the stated NoOp region (paper: gamma > 0.5; exact: eps < 1 and gamma > 3/(5 - 2 "
          "eps)). Symbolic proofs: `build/proofs/dollars_euros_paper_check` and "
          "`build/proofs/dollars_euros_noop_region`.\n\n";
  }
  md << "### Printed values this run finds wrong\n\n"
     << "Generated by the code (independent of docs/errata.md): every row of the tables above "
        "where the paper's printed formula or statement differs from the exact solver.\n\n"
     << "| quantity | action | printed formula | points where it differs (printed vs exact) "
        "|\n|---|---|---|---|\n";
  struct Key {
    std::string q, a, f;
    std::vector<std::string> where;
  };
  std::vector<Key> keys;
  for (const auto& pt : report_points()) {
    DollarsEurosOptions o;
    o.epsilon = pt.epsilon;
    o.gamma = pt.gamma;
    const DeTable t = dollars_euros_table(o);
    for (const auto& r : t.rows) {
      if (!r.paper_differs) continue;
      auto it = std::find_if(keys.begin(), keys.end(),
                             [&](const Key& k) { return k.q == r.quantity && k.a == r.action; });
      if (it == keys.end()) {
        keys.push_back({r.quantity, r.action, r.paper_formula, {}});
        it = keys.end() - 1;
      }
      const std::string pv = r.is_policy ? r.paper_text : exact_text(*r.paper);
      const std::string ev = r.is_policy ? r.exact_text : exact_text(r.exact);
      it->where.push_back(
          fmt::format("({}, {}): {} vs {}", exact_text(pt.epsilon), exact_text(pt.gamma), pv, ev));
    }
  }
  for (const auto& k : keys) {
    std::string w;
    for (const auto& x : k.where) w += (w.empty() ? "" : "; ") + x;
    md << "| " << escape_markdown(k.q) << " | " << k.a << " | " << escape_markdown(k.f) << " | "
       << w << " |\n";
  }
  md << "\nRegenerate any row with `build/qdecomp table dollars-euros --epsilon E --gamma G`.\n";
  s.markdown = md.str();
  return s;
}

ReportSection claims_report_part(ReportContext& ctx) {
  ReportSection s;
  s.title = "Claims of the paper and their verdicts";
  std::ostringstream md;
  if (ctx.source_dir()) {
    const std::string text = read_text(*ctx.source_dir() / "docs" / "claims.md");
    md << "From `docs/claims.md` (read from the source tree at run time; proofs are ctests "
          "`proof_<name>`, label `proofs`).\n\n";
    std::istringstream in(text);
    std::string line;
    bool started = false;
    while (std::getline(in, line)) {
      if (line.rfind("# ", 0) == 0) continue;  // the page title
      if (line.rfind("## ", 0) == 0) {
        started = true;
        md << "#" << line << "\n";  // demote to ###
        continue;
      }
      if (started) md << line << "\n";
    }
    md << "\n";
  } else {
    md << "`docs/claims.md` is not available; claims checked by this run:\n\n";
    DollarsEurosOptions o;
    const DeTable t = dollars_euros_table(o);
    for (const auto& r : t.rows)
      if (r.is_policy && !r.paper_text.empty())
        md << "- " << r.paper_formula
           << " at the default point: " << (r.paper_differs ? "wrong" : "holds")
           << " (exact: " << r.exact_text << ")\n";
    md << "- \"gamma > 0.5 => NoOp\": wrong (see the map; exact boundary 3/(5 - 2 eps))\n";
  }
  s.markdown = md.str();
  return s;
}

}  // namespace qdecomp::experiments

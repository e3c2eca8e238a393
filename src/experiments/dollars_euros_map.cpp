#include "qdecomp/experiments/dollars_euros_map.hpp"

#include <fmt/format.h>

#include <sstream>

#include "qdecomp/analytic/dollars_euros_paper.hpp"
#include "qdecomp/experiments/dollars_euros_table.hpp"
#include "qdecomp/experiments/format.hpp"
#include "qdecomp/experiments/gnuplot.hpp"
#include "qdecomp/experiments/resumable_runs.hpp"
#include "qdecomp/experiments/run_file.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/solvers/components.hpp"

namespace qdecomp::experiments {
namespace {

namespace de = analytic::dollars_euros;
using de::Action;

de::ActionSet set_of(std::initializer_list<Action> actions) {
  de::ActionSet s;
  for (Action a : actions) s.insert(a);
  return s;
}

SelfishClass classify(const de::ActionSet& s) {
  if (s == set_of({Action::NoOp})) return SelfishClass::noop;
  if (s == set_of({Action::Up})) return SelfishClass::up;
  if (s == set_of({Action::Left, Action::Right})) return SelfishClass::left_right_tie;
  return SelfishClass::other;
}

de::DollarsEurosParams<Rational> params(const DollarsEurosOptions& w, const Rational& eps,
                                        const Rational& gamma) {
  de::DollarsEurosParams<Rational> p{eps, gamma};
  p.left_dollars = w.left_dollars;
  p.up_dollars = w.up_dollars;
  p.up_euros = w.up_euros;
  p.right_euros = w.right_euros;
  return p;
}

}  // namespace

const char* class_name(SelfishClass c) {
  switch (c) {
    case SelfishClass::noop:
      return "NoOp";
    case SelfishClass::up:
      return "Up";
    case SelfishClass::left_right_tie:
      return "Left-Right tie";
    case SelfishClass::other:
      return "other";
  }
  return "?";
}

void DeMapOptions::validate() const {
  if (resolution < 2 || resolution > 2001)
    throw InputError("--resolution: must be in [2, 2001], got " + std::to_string(resolution));
  if (cross_check_stride < 0)
    throw InputError("cross_check_stride: must be >= 0, got " + std::to_string(cross_check_stride));
  DollarsEurosOptions w = world;
  w.epsilon = Rational(1, 2);
  w.gamma = Rational(1, 2);
  w.validate();
}

namespace {

int cross_check_stride(const DeMapOptions& options) {
  const int N = options.resolution;
  return options.cross_check_stride > 0 ? options.cross_check_stride : std::max(1, N / 20);
}

/// The exact point (i, k) of the grid.
DeMapPoint grid_point(int N, int i, int k) {
  DeMapPoint pt;
  pt.i = i;
  pt.k = k;
  pt.epsilon = Rational(i, N - 1);
  pt.epsilon.canonicalize();
  pt.gamma = Rational(k, N + 1);
  pt.gamma.canonicalize();
  return pt;
}

}  // namespace

DeMapRow dollars_euros_map_row(const DeMapOptions& options, int k) {
  const auto& w = options.world;
  const int N = options.resolution;
  const int stride = cross_check_stride(options);
  DeMapRow row;
  row.k = k;
  row.points.reserve(static_cast<std::size_t>(N));
  for (int i = 0; i < N; ++i) {
    DeMapPoint pt = grid_point(N, i, k);
    const auto p = params(w, pt.epsilon, pt.gamma);
    pt.argmax = de::selfish_action_set(p);
    pt.pi_tilde = pt.argmax.first();
    pt.cls = classify(pt.argmax);
    // the closed-form region predicate must agree with the argmax classification
    if (de::in_noop_region(p) != (pt.cls == SelfishClass::noop))
      row.internal_errors.push_back(fmt::format(
          "eps={}, gamma={}: in_noop_region = {} but the closed-form argmax is {}",
          exact_text(pt.epsilon), exact_text(pt.gamma), de::in_noop_region(p), pt.argmax.str()));
    const bool check = pt.argmax.size() > 1 || ((i % stride == 0) && (k % stride == 0));
    if (check) {
      DollarsEurosOptions o = w;
      o.epsilon = pt.epsilon;
      o.gamma = pt.gamma;
      const auto r = selfish_components(dollars_euros_mdp(o));
      pt.solver_checked = true;
      if (r.certificate.status != SolveStatus::converged ||
          r.certificate.accuracy != Accuracy::exact || r.policy.empty()) {
        row.internal_errors.push_back(fmt::format("eps={}, gamma={}: exact solver: {}",
                                                  exact_text(pt.epsilon), exact_text(pt.gamma),
                                                  brief_report(r.certificate)));
      } else {
        de::ActionSet s;
        for (int a : r.tied[kDollarsEurosS0]) s.insert(static_cast<Action>(a));
        if (s != pt.argmax || r.policy[kDollarsEurosS0] != static_cast<int>(pt.pi_tilde))
          row.internal_errors.push_back(
              fmt::format("eps={}, gamma={}: closed form argmax {} != exact solver {}",
                          exact_text(pt.epsilon), exact_text(pt.gamma), pt.argmax.str(), s.str()));
      }
    }
    row.points.push_back(std::move(pt));
  }
  return row;
}

DeMap assemble_map(const DeMapOptions& options, std::vector<DeMapRow> rows) {
  DeMap m;
  m.options = options;
  const DollarsEurosOptions d;
  const auto& w = options.world;
  m.paper_rewards = w.left_dollars == d.left_dollars && w.up_dollars == d.up_dollars &&
                    w.up_euros == d.up_euros && w.right_euros == d.right_euros;
  const int N = options.resolution;
  if (static_cast<int>(rows.size()) != N)
    throw InputError("assemble_map: " + std::to_string(rows.size()) + " rows for " +
                     std::to_string(N));
  m.points.reserve(static_cast<std::size_t>(N) * N);
  for (int k = 1; k <= N; ++k) {
    DeMapRow& row = rows[static_cast<std::size_t>(k - 1)];
    if (row.k != k || static_cast<int>(row.points.size()) != N)
      throw InputError("assemble_map: row " + std::to_string(k) + " is not complete");
    for (auto& pt : row.points) {
      ++m.counts[static_cast<int>(pt.cls)];
      if (analytic::dollars_euros::paper::states_selfish_noop(pt.gamma) &&
          pt.cls != SelfishClass::noop)
        ++m.paper_wrong;
      if (pt.solver_checked) ++m.solver_checked;
      m.points.push_back(std::move(pt));
    }
    for (auto& e : row.internal_errors) m.internal_errors.push_back(std::move(e));
  }
  return m;
}

DeMap dollars_euros_map(const DeMapOptions& options) {
  options.validate();
  std::vector<DeMapRow> rows;
  for (int k = 1; k <= options.resolution; ++k) rows.push_back(dollars_euros_map_row(options, k));
  return assemble_map(options, std::move(rows));
}

std::string map_row_fingerprint(const DeMapOptions& o, int k) {
  return fmt::format(
      "qdecomp map dollars-euros row v1; k={}; resolution={} cross_check_stride={} "
      "left_dollars={} up_dollars={} up_euros={} right_euros={}",
      k, o.resolution, cross_check_stride(o), exact_text(o.world.left_dollars),
      exact_text(o.world.up_dollars), exact_text(o.world.up_euros),
      exact_text(o.world.right_euros));
}

std::string map_row_file_name(int k) {
  return fmt::format("row-k{:04d}.csv", k);
}

std::string map_row_text(const DeMapRow& row, const std::string& fingerprint) {
  std::string out = "# " + fingerprint + "\n";
  for (const auto& pt : row.points)
    out += fmt::format("p,{},{},{},{},{}\n", pt.i, pt.argmax.bits, static_cast<int>(pt.pi_tilde),
                       static_cast<int>(pt.cls), pt.solver_checked ? 1 : 0);
  for (const auto& e : row.internal_errors) out += "error " + e + "\n";
  return with_checksum(std::move(out));
}

std::optional<DeMapRow> parse_map_row(const std::string& text, const std::string& fingerprint,
                                      const DeMapOptions& options, int k) {
  const auto body = checked_body(text);
  if (!body) return std::nullopt;
  std::istringstream in{std::string(*body)};
  std::string line;
  if (!std::getline(in, line) || line != "# " + fingerprint) return std::nullopt;
  const int N = options.resolution;
  DeMapRow row;
  row.k = k;
  while (std::getline(in, line)) {
    if (line.rfind("error ", 0) == 0) {
      row.internal_errors.push_back(line.substr(6));
      continue;
    }
    const std::vector<std::string> f = split_commas(line);
    int i = 0, bits = 0, pi = 0, cls = 0, checked = 0;
    if (f.size() != 6 || f[0] != "p" || !parse_int(f[1], i) || !parse_int(f[2], bits) ||
        !parse_int(f[3], pi) || !parse_int(f[4], cls) || !parse_int(f[5], checked) ||
        i != static_cast<int>(row.points.size()) || i >= N || bits < 1 || bits > 15 || pi < 0 ||
        pi > 3 || cls < 0 || cls > 3 || checked < 0 || checked > 1 || !row.internal_errors.empty())
      return std::nullopt;
    DeMapPoint pt = grid_point(N, i, k);
    pt.argmax.bits = static_cast<unsigned>(bits);
    pt.pi_tilde = static_cast<de::Action>(pi);
    pt.cls = static_cast<SelfishClass>(cls);
    pt.solver_checked = checked == 1;
    row.points.push_back(std::move(pt));
  }
  if (static_cast<int>(row.points.size()) != N) return std::nullopt;
  return row;
}

std::optional<DeMap> dollars_euros_map_kept(const DeMapOptions& options, const MapRunFiles& files,
                                            int* computed, int* resumed) {
  options.validate();
  if (!(files.shards >= 1 && files.shard >= 0 && files.shard < files.shards))
    throw InputError("--shard: " + std::to_string(files.shard + 1) + "/" +
                     std::to_string(files.shards));
  const int N = options.resolution;
  std::vector<std::pair<std::string, std::string>> planned;
  for (int k = 1; k <= N; ++k)  // every row: shards sharing the folder keep each other's
    planned.emplace_back(map_row_file_name(k), map_row_fingerprint(options, k));
  prepare_run_files(files.dir, planned, files.force, {}, "--runs-dir");
  std::vector<int> jobs;  // the shard's rows, in order, one at a time
  for (int k = 1; k <= N; ++k)
    if ((k - 1) % files.shards == files.shard) jobs.push_back(k);
  ResumableRunSpec<int, DeMapRow> spec;
  spec.path = [&](int k) { return files.dir / map_row_file_name(k); };
  spec.fingerprint = [&](int k) { return map_row_fingerprint(options, k); };
  spec.parse = [&](const std::string& text, const std::string& fp, int k) {
    return parse_map_row(text, fp, options, k);
  };
  spec.compute = [&](int k, const std::function<bool()>&) {
    return std::optional<DeMapRow>(dollars_euros_map_row(options, k));
  };
  spec.text = [](const DeMapRow& row, const std::string& fp) { return map_row_text(row, fp); };
  auto done = run_resumable(jobs, 1, spec);
  *computed += done.computed;
  *resumed += done.resumed;
  std::vector<DeMapRow> rows;
  for (auto& row : done.runs) rows.push_back(std::move(*row));
  if (files.shards > 1) return std::nullopt;
  return assemble_map(options, std::move(rows));
}

std::string map_csv(const DeMap& m) {
  std::ostringstream os;
  os << csv_row({"epsilon", "gamma", "epsilon_decimal", "gamma_decimal", "class", "class_code",
                 "selfish_argmax", "pi_tilde", "paper_states_noop", "exact_boundary_gamma",
                 "solver_checked"});
  const auto& w = m.options.world;
  for (const auto& pt : m.points) {
    const auto p = params(w, pt.epsilon, pt.gamma);
    // boundary g(eps) is defined when its denominator is positive (paper's rewards: always)
    std::string boundary;
    const Rational M = de::best_component_reward(p, de::Component::Dollars) +
                       de::best_component_reward(p, de::Component::Euros);
    const Rational r = de::best_move_reward(p);
    if ((1 - pt.epsilon) * M + pt.epsilon * r > 0)
      boundary = exact_text(de::noop_boundary_gamma(p));
    os << csv_row({exact_text(pt.epsilon), exact_text(pt.gamma),
                   ScalarTraits<double>::format(to_double_nearest(pt.epsilon)),
                   ScalarTraits<double>::format(to_double_nearest(pt.gamma)), class_name(pt.cls),
                   std::to_string(static_cast<int>(pt.cls)), pt.argmax.str(),
                   de::action_name(pt.pi_tilde),
                   analytic::dollars_euros::paper::states_selfish_noop(pt.gamma) ? "1" : "0",
                   boundary, pt.solver_checked ? "1" : "0"});
  }
  return os.str();
}

std::string dollars_euros_map_command(const DeMapOptions& o, const std::string& output_dir) {
  std::string c = "build/qdecomp map dollars-euros --resolution " + std::to_string(o.resolution);
  const DollarsEurosOptions d;
  const auto& w = o.world;
  if (w.left_dollars != d.left_dollars) c += " --left-dollars " + exact_text(w.left_dollars);
  if (w.up_dollars != d.up_dollars) c += " --up-dollars " + exact_text(w.up_dollars);
  if (w.up_euros != d.up_euros) c += " --up-euros " + exact_text(w.up_euros);
  if (w.right_euros != d.right_euros) c += " --right-euros " + exact_text(w.right_euros);
  if (!output_dir.empty()) c += " --output-dir " + output_dir;
  return c;
}

MapFigure plot_map(const DeMap& m) {
  const int N = m.options.resolution;
  // gnuplot data: x y code, one scan line per gamma, blank line between scans
  std::ostringstream data;
  int last_k = -1;
  for (const auto& pt : m.points) {
    if (last_k != -1 && pt.k != last_k) data << "\n";
    last_k = pt.k;
    data << ScalarTraits<double>::format(to_double_nearest(pt.epsilon)) << ' '
         << ScalarTraits<double>::format(to_double_nearest(pt.gamma)) << ' '
         << static_cast<int>(pt.cls) << '\n';
  }
  // exact boundary g(eps) = r_max / ((1-eps) M + eps r_max), coefficients from the closed forms
  const auto p = params(m.options.world, Rational(0), Rational(1, 2));
  const Rational M = de::best_component_reward(p, de::Component::Dollars) +
                     de::best_component_reward(p, de::Component::Euros);
  const Rational r = de::best_move_reward(p);
  const std::string Ms = ScalarTraits<double>::format(to_double_nearest(M));
  const std::string rs = ScalarTraits<double>::format(to_double_nearest(r));
  const std::string exact_title =
      m.paper_rewards ? "exact boundary {/Symbol g} = 3/(5-2{/Symbol e})"
                      : "exact boundary {/Symbol g} = r_{max}/((1-{/Symbol e})M + {/Symbol e} "
                        "r_{max}), r_{max} = " +
                            exact_text(r) + ", M = " + exact_text(M);
  const double dx = 1.0 / (N - 1);
  const std::string body = fmt::format(
      R"GP(set datafile separator whitespace
set xrange [{xlo}:{xhi}]
set yrange [0:1]
set xlabel "failure probability {{/Symbol e}}"
set ylabel "discount factor {{/Symbol g}}"
set title "Dollars and euros: selfish arbitrated action {{/Symbol p}}\\~(s_0) = argmax_a {{/Symbol S}}_j Q\\~_j(s_0, a)\n{N} x {N} exact rational grid ({{/Symbol e}} = i/{Nm1}, {{/Symbol g}} = k/{Np1}); qdecomp map dollars-euros --resolution {N}"
set palette defined (0 "#f4a582", 1 "#92c5de", 2 "#fee08b", 3 "#4d4d4d")
set palette maxcolors 4
set cbrange [-0.5:3.5]
set cbtics ("NoOp" 0, "Up" 1, "Left-Right tie" 2, "other (tie)" 3) scale 0
set colorbox user origin graph 1.02, graph 0 size character 2, graph 1
set rmargin 16
set key at graph 0.98, graph 0.04 right bottom opaque box width 1 height 0.5 samplen 3
set samples 1001
set grid front lc rgb "#808080" lw 0.5 dt 3
g(x) = {r} / ((1 - x) * {M} + x * {r})
plot "map.dat" using 1:2:3 with image notitle, \
     0.5 with lines dt (8,6) lw 3 lc rgb "#000000" title "paper: NoOp when {{/Symbol g}} > 0.5", \
     (g(x) <= 1 ? g(x) : NaN) with lines lw 3 lc rgb "#7b3294" title "{exact_title}"
)GP",
      fmt::arg("xlo", -dx / 2), fmt::arg("xhi", 1 + dx / 2), fmt::arg("N", N),
      fmt::arg("Nm1", N - 1), fmt::arg("Np1", N + 1), fmt::arg("r", rs), fmt::arg("M", Ms),
      fmt::arg("exact_title", exact_title));
  auto out = plot_png_and_svg("map", 1000, 800, body, {{"map.dat", data.str()}});
  return MapFigure{out.png, out.svg};
}

}  // namespace qdecomp::experiments

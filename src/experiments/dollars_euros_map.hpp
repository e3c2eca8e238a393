#pragma once
/// \file
/// The (epsilon, gamma) map of the selfish arbitrated action pi~(s0) in the dollars-and-euros
/// world, on an N x N grid of exact rational points
///   epsilon_i = i / (N - 1),  i = 0 .. N-1   (both ends included: eps in [0, 1])
///   gamma_k   = k / (N + 1),  k = 1 .. N     (gamma = 0 and 1 excluded: gamma in (0, 1)).
/// Each point is classified from the exact closed forms (analytic/dollars_euros.hpp, mpq_class)
/// by the full argmax set of sum_j Q~_j(s0, .):
///   NoOp            {NoOp}
///   Up              {Up}
///   Left-Right tie  {Left, Right}
///   other           anything else (with the paper's rewards: the tie {Up, NoOp} on the curve
///                   gamma = 3/(5 - 2 eps), and the four-way tie at eps = 1)
/// A subset is cross-checked against the exact rational solver (selfish_components on
/// dollars_euros_mdp): every tied point and every point with i and k multiples of a stride.
/// The figure overlays the paper's stated boundary gamma = 0.5 and the exact boundary
/// gamma = g(eps) (paper's rewards: 3/(5 - 2 eps)).
#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "qdecomp/analytic/dollars_euros.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"

namespace qdecomp::experiments {

enum class SelfishClass : int { noop = 0, up = 1, left_right_tie = 2, other = 3 };
const char* class_name(SelfishClass c);

struct DeMapOptions {
  int resolution = 101;  ///< N >= 2 (and <= 2001)
  /// Rewards (epsilon and gamma of this struct are ignored).
  DollarsEurosOptions world;
  /// Cross-check points with i % stride == 0 and k % stride == 0 (plus every tie); 0 = auto
  /// (about 20 x 20 points).
  int cross_check_stride = 0;
  void validate() const;  ///< InputError naming the field
};

struct DeMapPoint {
  int i = 0, k = 0;
  Rational epsilon, gamma;
  analytic::dollars_euros::ActionSet argmax;  ///< argmax of sum_j Q~_j(s0, .)
  analytic::dollars_euros::Action pi_tilde{};
  SelfishClass cls = SelfishClass::other;
  bool solver_checked = false;
};

struct DeMap {
  DeMapOptions options;
  std::vector<DeMapPoint> points;  ///< k-major: gamma_1 row first, eps increasing in a row
  std::array<int, 4> counts{};     ///< per SelfishClass
  int solver_checked = 0;
  int paper_wrong = 0;  ///< points with gamma > 1/2 where pi~(s0) is not uniquely NoOp
  bool paper_rewards = true;
  std::vector<std::string> internal_errors;  ///< closed form vs exact solver: must stay empty
};

DeMap dollars_euros_map(const DeMapOptions& options);

/// One row of the grid (gamma_k, every epsilon_i), with its internal errors: the unit of
/// `map --runs-dir` and `--shard I/N` (row k belongs to shard (k - 1) mod N + 1).
struct DeMapRow {
  int k = 0;
  std::vector<DeMapPoint> points;            ///< i = 0 .. N-1
  std::vector<std::string> internal_errors;  ///< in point order
};
DeMapRow dollars_euros_map_row(const DeMapOptions& options, int k);
/// The map from its rows k = 1..N in order: counts, paper_wrong, solver_checked and the
/// errors, as dollars_euros_map computes them.
DeMap assemble_map(const DeMapOptions& options, std::vector<DeMapRow> rows);

/// Row files (experiments/run_file.hpp), `row-k<KKKK>.csv`: "# <fingerprint>", one line
/// "p,<i>,<argmax bits>,<pi~>,<class>,<solver checked>" per point, "error <text>" lines, the
/// checksum. The fingerprint names the resolution, the cross-check stride and the rewards.
std::string map_row_fingerprint(const DeMapOptions& options, int k);
std::string map_row_file_name(int k);
std::string map_row_text(const DeMapRow& row, const std::string& fingerprint);
std::optional<DeMapRow> parse_map_row(const std::string& text, const std::string& fingerprint,
                                      const DeMapOptions& options, int k);

/// Where the rows are kept.
struct MapRunFiles {
  std::filesystem::path dir;  ///< the row files' folder (created)
  int shard = 0, shards = 1;  ///< compute (or load) only the rows of this shard
  bool force = false;         ///< recompute row files that cannot be resumed
};
/// dollars_euros_map, each row loaded from its file when one matches and computed (then
/// written atomically) otherwise; nullopt when shards > 1 (the rows are written only).
std::optional<DeMap> dollars_euros_map_kept(const DeMapOptions& options, const MapRunFiles& files,
                                            int* computed, int* resumed);

/// map.csv: one line per grid point.
std::string map_csv(const DeMap& map);

/// The command line that regenerates the map.
std::string dollars_euros_map_command(const DeMapOptions& o, const std::string& output_dir);

/// The gnuplot script and data for the figure; writes png and svg bytes (throws ToolError if
/// gnuplot is missing or fails).
struct MapFigure {
  std::string png, svg;
};
MapFigure plot_map(const DeMap& map);

}  // namespace qdecomp::experiments

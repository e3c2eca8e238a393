#pragma once
/// \file
/// The racetrack world of the paper (Section 4) as an exact DecomposedMdp and a sampling
/// simulator, both built on ONE enumeration of a step's outcomes
/// (RacetrackWorld::raw_outcomes). Every modelling choice, with its reason, is in
/// docs/worlds/racetrack.md; the summary below is what the code does.
///
/// Geometry. Cell (x, y), 0 <= x < W, 0 <= y < H, is the closed unit square centred at (x, y);
/// the car sits at its cell's centre. The infield I is the union of the cells
/// [x0, x1] x [y0, y1], i.e. the rectangle [x0 - 1/2, x1 + 1/2] x [y0 - 1/2, y1 + 1/2]; the
/// track is every other cell. Its centre c = ((x0 + x1)/2, (y0 + y1)/2); the start/finish line
/// is the column of cells (c_x, 0 .. y0 - 1) below the infield (x0 + x1 must be even).
///
/// Step from (p, v, w) with executed acceleration a (rules of docs/worlds/racetrack.md; all tests
/// exact, in doubled integer coordinates):
///   v' = clamp(v + a, -V_MAX, V_MAX) componentwise; tentative q = p + v'.
///   The segment S = [p, q] collides with the outer boundary iff q is outside the grid, and
///   with the infield iff S meets the OPEN rectangle I (Liang-Barsky clip with exact rational
///   parameters: t_in < t_out). Touching I only at a corner point is no collision.
///   The first contact (smallest parameter t; the outer and infield contacts never coincide)
///   decides the response:
///     outer wall:   p'' = clamp(q) to the grid (normal coordinate onto the last track cell,
///                   tangential kept; a tangential overshoot stops in the corner cell);
///     infield face: normal coordinate onto the adjacent track line (x0 - 1 or x1 + 1 for a
///                   vertical face, y0 - 1 or y1 + 1 for a horizontal one), tangential = q's,
///                   clamped to the grid; at an exact corner hit (both slabs entered at the
///                   same t) both coordinates are projected;
///   then each velocity component moves one unit toward zero; one collision is counted.
///   Without a collision p'' = q, v'' = v'.
/// Lap. phi(p) in [0, 2 pi) is the angle of p - c counter-clockwise from straight down (so the
/// start line has phi = 0). The winding counter w (net counter-clockwise crossings of the
/// finish ray {c_x} x (-inf, c_y)) is part of the state; the accumulated angle since the start
/// is 2 pi w + phi(p). A step's swept angle is the short-way difference between phi(p) and
/// phi(p'') (|swept| < pi is checked). Crossing forward from w = 0 completes the lap
/// (terminal); crossing backward decrements w, which is capped at -max_backward_laps.
/// Rewards. progress = step_reward + lap_reward [lap] + shaping, collision = collision_reward
/// [collision]. Shaping is potential-based (Ng, Harada & Russell 1999):
///   shaping = Phi(s'') - Phi(s),  Phi(x, y, vx, vy, w) = c * q * (K_L w + k(x, y)),
///   Phi(finish) = c * q * K_L,
/// with q = angle_quantum, k(x, y) = round(phi(x, y) / q) and K_L = round(2 pi / q): the
/// quantised angle swept, exactly rational, within 1.5 q of c times the true angle per step,
/// and telescoping exactly (every completed lap from the start line pays c q K_L in total).
/// Noise: the 8 non-zero accelerations form a ring counter-clockwise from (1, 0); an intended
/// non-zero acceleration is executed as itself, one ring step CCW / CW, two ring steps CCW / CW,
/// or as zero, with p_intended, p_rotate_45 (each), p_rotate_90 (each), p_zero. The zero action
/// is executed as zero.
///
/// States: (x, y, vx, vy, w) for every track cell, |vx|, |vy| <= V_MAX, w in
/// {-max_backward_laps, .., 0}, then two absorbing terminal states: finish (the lap step had no
/// collision) and finish_collision (it had one). Actions: a = 3 (ax + 1) + (ay + 1).
/// Components: 0 = progress, 1 = collision. gamma = 1.
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/random/rng.hpp"

namespace qdecomp {

struct RacetrackOptions {
  // ---- geometry (defaults of docs/worlds/racetrack.md: a 35 x 40 grid, 15 x 20 infield,
  // 10-cell-wide track) ----
  int grid_width = 35;     ///< W: cells x = 0 .. W-1
  int grid_height = 40;    ///< H: cells y = 0 .. H-1
  int infield_x_min = 10;  ///< x0 (the infield is x0..x1 by y0..y1, inclusive)
  int infield_x_max = 24;  ///< x1
  int infield_y_min = 10;  ///< y0
  int infield_y_max = 29;  ///< y1
  // The start/finish line is derived: cells ((x0 + x1)/2, 0 .. y0 - 1) = (17, 0..9).

  int max_speed = 7;  ///< V_MAX: |vx|, |vy| <= V_MAX

  // ---- noise (paper 4.1); must sum to 1 exactly: p_intended + 2 p_rotate_45 + 2 p_rotate_90
  // + p_zero ----
  Rational p_intended{9, 10};    ///< executed as intended
  Rational p_rotate_45{3, 100};  ///< rotated one ring step, each way
  Rational p_rotate_90{1, 100};  ///< rotated two ring steps, each way
  Rational p_zero{1, 50};        ///< executed as zero acceleration (0.02)

  // ---- rewards ----
  Rational step_reward{-1, 10};        ///< progress, every step (paper 4.2: -0.1); must be <= 0
  Rational lap_reward{10};             ///< progress, on completing the lap (paper 4.1); >= 0
  Rational collision_reward{-1};       ///< collision component, per step with a collision; <= 0
  Rational shaping_per_radian{1};      ///< c: shaping coefficient per radian swept; >= 0
  Rational angle_quantum{1, 1 << 20};  ///< q: the angle grid of the shaping potential (rad)

  // ---- lap bookkeeping and episodes ----
  /// Cap B of the backward winding: w >= -B (a car that has gone more than B laps backwards
  /// is forgiven the excess). Must be >= 1 (B = 0 would pay a lap for crossing the line
  /// backwards and forwards again). States per cell and velocity: B + 1.
  int max_backward_laps = 1;
  /// Episode truncation (paper 4.2: 1000). Not part of the MDP (which is undiscounted and
  /// infinite-horizon); used by episode runners.
  int max_episode_steps = 1000;

  /// Throws InputError naming the field (a track narrower than 1, an infield outside the grid
  /// or with no centre column, V_MAX < 1, probabilities not in [0, 1] or not summing to 1,
  /// rewards of the wrong sign, ...). Rationals are compared as given (canonicalised first
  /// by every consumer).
  void validate() const;
  /// Every field as "name=value" separated by spaces (rationals exact), e.g. for file headers.
  std::string describe() const;

  /// A 5 x 5 grid with a 1 x 1 infield at (2, 2) (track 2 cells wide), V_MAX = 2: 24 cells,
  /// 1,200 non-terminal states. For fast tests with the double solvers and learners.
  static RacetrackOptions small();
  /// The named preset: "default" (RacetrackOptions{}), "small" or "tiny"; InputError
  /// "<what>: '<name>' is not one of default, small, tiny" otherwise.
  static RacetrackOptions preset(const std::string& name, const std::string& what = "track");
  /// A 3 x 3 grid with a 1 x 1 infield at (1, 1) (track 1 cell wide), V_MAX = 1: 8 cells,
  /// 144 non-terminal states. Small enough for the exact rational solvers.
  static RacetrackOptions tiny();
};

/// A non-terminal state: position, velocity and winding counter w in [-B, 0].
struct RacetrackState {
  int x = 0, y = 0, vx = 0, vy = 0, winding = 0;
  friend bool operator==(const RacetrackState&, const RacetrackState&) = default;
};
std::string to_string(const RacetrackState& s);

inline constexpr int kRacetrackActions = 9;
/// Action index of the acceleration (ax, ay) in {-1, 0, 1}^2.
constexpr int racetrack_action(int ax, int ay) {
  return 3 * (ax + 1) + (ay + 1);
}
constexpr int racetrack_action_ax(int a) {
  return a / 3 - 1;
}
constexpr int racetrack_action_ay(int a) {
  return a % 3 - 1;
}
inline constexpr int kRacetrackNoAcceleration = racetrack_action(0, 0);  // = 4

/// The executed-acceleration classes of the noise model, in the fixed order in which
/// raw_outcomes lists them (and the simulator's thresholds accumulate them).
enum class RacetrackNoise : int {
  intended = 0,
  ccw45 = 1,
  cw45 = 2,
  ccw90 = 3,
  cw90 = 4,
  zero = 5,
};
inline constexpr int kRacetrackNoiseClasses = 6;
const char* to_string(RacetrackNoise n);

/// The first wall the path touched (none without a collision).
enum class RacetrackHit : int {
  none = 0,
  outer_vertical,      ///< left or right outer wall (x clamped)
  outer_horizontal,    ///< bottom or top outer wall (y clamped)
  outer_corner,        ///< both outer walls at the same parameter
  infield_vertical,    ///< left or right face of the infield (x projected)
  infield_horizontal,  ///< bottom or top face (y projected)
  infield_corner,      ///< exact corner hit (both projected)
};
const char* to_string(RacetrackHit h);

/// The deterministic result of one executed acceleration.
struct RacetrackStep {
  RacetrackState next;  ///< after collision response; winding == 1 when the lap completed
  bool collision = false;
  bool lap_completed = false;
  bool winding_capped = false;  ///< a backward crossing at w = -B (w stayed at -B)
  RacetrackHit hit = RacetrackHit::none;
  /// Phi(next) - Phi(s) in units of c * q: K_L w'' + k(p'') - K_L w - k(p), or K_L - K_L w - k(p)
  /// into the finish state.
  std::int64_t shaping_quanta = 0;
};

/// One executed acceleration of an action: its class, the acceleration, its probability.
struct RacetrackNoiseEntry {
  RacetrackNoise noise;
  int ax, ay;
  Rational probability;
};

/// One raw outcome (one executed acceleration) of a step, as the enumeration produces it.
struct RacetrackRawOutcome {
  int noise_entry = 0;  ///< index into RacetrackWorld::noise(action)
  RacetrackStep step;
  int next_state = -1;  ///< state index (a terminal index when the lap completed)
};

/// A validated world with its geometry, indexing and the ONE step enumeration.
class RacetrackWorld {
 public:
  /// Canonicalises the rationals, validates, precomputes the angle of every cell.
  explicit RacetrackWorld(const RacetrackOptions& options = {});

  const RacetrackOptions& options() const { return o_; }

  // ---- geometry ----
  bool in_grid(int x, int y) const {
    return x >= 0 && x < o_.grid_width && y >= 0 && y < o_.grid_height;
  }
  bool in_infield(int x, int y) const {
    return x >= o_.infield_x_min && x <= o_.infield_x_max && y >= o_.infield_y_min &&
           y <= o_.infield_y_max;
  }
  bool is_track(int x, int y) const { return in_grid(x, y) && !in_infield(x, y); }
  int num_track_cells() const { return static_cast<int>(track_x_.size()); }
  int start_x() const { return (o_.infield_x_min + o_.infield_x_max) / 2; }
  /// The infield centre c in doubled coordinates (2 c_x, 2 c_y), both integers.
  int centre2_x() const { return o_.infield_x_min + o_.infield_x_max; }
  int centre2_y() const { return o_.infield_y_min + o_.infield_y_max; }

  // ---- indexing: s = ((layer * cells + cell) * (2V+1) + vx + V) * (2V+1) + vy + V, layer
  // = -w, cell = the track cell's rank in row-major order (y, then x); then finish, then
  // finish_collision ----
  int num_states() const { return num_nonterminal_ + 2; }
  int num_nonterminal_states() const { return num_nonterminal_; }
  int finish_state() const { return num_nonterminal_; }
  int finish_collision_state() const { return num_nonterminal_ + 1; }
  bool is_terminal(int s) const { return s >= num_nonterminal_; }
  bool is_valid(const RacetrackState& s) const;
  /// Throws InputError unless is_valid(s).
  int encode(const RacetrackState& s) const;
  /// Non-terminal s only (InputError otherwise).
  RacetrackState decode(int s) const;
  std::string state_name(int s) const;
  static std::string action_name(int a);
  /// Start states: the start-line cells with zero velocity and w = 0, increasing y.
  const std::vector<RacetrackState>& start_states() const { return starts_; }

  // ---- angle and potential ----
  /// k(x, y) = round(phi(x, y) / q) (0 on the finish ray), for a track cell.
  std::int64_t angle_quanta(int x, int y) const { return angle_k_[y * o_.grid_width + x]; }
  /// K_L = round(2 pi / q).
  std::int64_t lap_quanta() const { return lap_k_; }
  /// Phi(s) = c q (K_L w + k(p)) for a non-terminal state; c q K_L for the finish states.
  Rational potential(int s) const;

  // ---- dynamics: the one source of truth ----
  /// The executed accelerations of action a with positive probability, in RacetrackNoise
  /// order. The zero action has the single entry {zero, 0, 0, 1}.
  const std::vector<RacetrackNoiseEntry>& noise(int a) const { return noise_[a]; }
  /// The deterministic kinematics of executed acceleration (ax, ay) from s (rules above).
  RacetrackStep step(const RacetrackState& s, int ax, int ay) const;
  /// THE enumeration: for each entry of noise(a), in order, its step and next state index.
  /// Returns the count (<= 6). The exact model merges these by next state; the simulator
  /// samples one of them.
  int raw_outcomes(const RacetrackState& s, int a,
                   std::array<RacetrackRawOutcome, kRacetrackNoiseClasses>& out) const;

  // ---- rewards of a raw outcome (exact; the double is the nearest double) ----
  Rational progress_reward(const RacetrackStep& st) const;
  Rational collision_reward(const RacetrackStep& st) const;

 private:
  RacetrackOptions o_;
  int vel_side_ = 0;  // 2V + 1
  int num_nonterminal_ = 0;
  std::vector<int> cell_rank_;          // W*H, -1 outside the track
  std::vector<int> track_x_, track_y_;  // by rank
  std::vector<std::int64_t> angle_k_;   // W*H
  std::int64_t lap_k_ = 0;
  Rational shaping_unit_;  // c * q
  std::array<std::vector<RacetrackNoiseEntry>, kRacetrackActions> noise_;
  std::vector<RacetrackState> starts_;
};

/// One outcome of a step with exact probability and rewards (a raw outcome, unmerged).
struct RacetrackOutcome {
  RacetrackNoise noise;
  int ax, ay;  ///< executed acceleration
  Rational probability;
  RacetrackStep step;
  int next_state;
  Rational progress, collision;  ///< rewards of the two components
};

/// The raw outcomes of (s, a) with exact probabilities and rewards: raw_outcomes plus the
/// reward functions. Probabilities sum to 1.
std::vector<RacetrackOutcome> racetrack_outcomes(const RacetrackWorld& world,
                                                 const RacetrackState& s, int a);
/// Convenience: constructs (and validates) a world first.
std::vector<RacetrackOutcome> racetrack_outcomes(const RacetrackOptions& options,
                                                 const RacetrackState& s, int a);

/// Sizes and costs of a built model.
struct RacetrackModelStats {
  int states = 0, nonterminal_states = 0;
  std::int64_t pairs = 0, entries = 0;
  /// Merged entries whose raw outcomes disagree on the collision flag (their collision reward
  /// is the conditional expectation collision_reward * P(collision | s, a, s')).
  std::int64_t mixed_collision_entries = 0;
  double build_seconds = 0;  ///< wall clock
};

/// The exact model: the raw outcomes of every (s, a), merged by next state (probabilities
/// summed; the progress reward is a function of (s, s''); the collision reward is its
/// conditional expectation given s''). Entries sorted by next state. gamma = 1; components
/// progress, collision; state names "(x,y,vx,vy,w)", "finish", "finish_collision"; action
/// names "(ax,ay)". Use the small presets: the default track needs several GB in rationals.
DecomposedMdp<Rational> racetrack_mdp(const RacetrackOptions& options = {},
                                      RacetrackModelStats* stats = nullptr);
DecomposedMdp<Rational> racetrack_mdp(const RacetrackWorld& world,
                                      RacetrackModelStats* stats = nullptr);
/// The same model with every probability and reward the double nearest the exact value
/// (representation_error 2^-53), built directly (no rational model in between).
DecomposedMdp<double> racetrack_mdp_double(const RacetrackOptions& options = {},
                                           RacetrackModelStats* stats = nullptr);
DecomposedMdp<double> racetrack_mdp_double(const RacetrackWorld& world,
                                           RacetrackModelStats* stats = nullptr);

/// Samples steps of a world without building a model: one raw_outcomes call per step, one
/// 53-bit draw k = g() >> 11 choosing the first noise entry i with k < T_i = ceil(C_i 2^53),
/// C_i the exact cumulative probability of entries 0..i in RacetrackNoise order (the last
/// entry gets 2^53), as src/learn/simulator.hpp does for a model's entries. Rewards are
/// returned exactly as integers of collisions and the nearest doubles of the exact values.
/// (Learners can instead use Simulator<double>(racetrack_mdp_double(o)), which samples the
/// merged entries of the same enumeration.)
class RacetrackSimulator {
 public:
  static constexpr std::uint64_t kOne = std::uint64_t{1} << 53;

  /// Keeps a reference to `world`, which must outlive the simulator.
  explicit RacetrackSimulator(const RacetrackWorld& world);
  const RacetrackWorld& world() const { return world_; }

  struct Sample {
    RacetrackRawOutcome outcome;  ///< the chosen raw outcome (noise entry, step, next state)
    double progress = 0;          ///< nearest double of the exact progress reward
    double collision = 0;         ///< collision_reward (nearest double) or 0
  };

  /// A start state, uniform over the start line: one uniform_below draw (none if one cell).
  template <class G>
  RacetrackState sample_start(G& g) const {
    const auto& st = world_.start_states();
    if (st.size() == 1) return st[0];
    return st[static_cast<std::size_t>(uniform_below(g, st.size()))];
  }
  /// One step of action a from s (one word of g).
  template <class G>
  Sample sample(const RacetrackState& s, int a, G& g) const {
    std::array<RacetrackRawOutcome, kRacetrackNoiseClasses> raw;
    const int n = world_.raw_outcomes(s, a, raw);
    const std::uint64_t k = g() >> 11;
    int i = 0;
    while (i + 1 < n && k >= threshold_[a][i]) ++i;
    Sample out;
    out.outcome = raw[i];
    out.progress = progress_double(raw[i].step);
    out.collision = raw[i].step.collision ? collision_double_ : 0.0;
    return out;
  }
  /// T_i of action a's noise entries (for tests).
  const std::vector<std::uint64_t>& thresholds(int a) const { return threshold_[a]; }
  /// Nearest double of progress_reward(st).
  double progress_double(const RacetrackStep& st) const;

 private:
  const RacetrackWorld& world_;
  std::array<std::vector<std::uint64_t>, kRacetrackActions> threshold_;
  double collision_double_ = 0;
};

}  // namespace qdecomp

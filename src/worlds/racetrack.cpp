#include "qdecomp/worlds/racetrack.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "qdecomp/mdp/scalar.hpp"

namespace qdecomp {
namespace {

[[noreturn]] void fail(const std::string& field, const std::string& what) {
  throw InputError("RacetrackOptions." + field + ": " + what);
}

std::string show(const Rational& q) {
  return format_rational(q);
}

void canonicalize_all(RacetrackOptions& o) {
  for (Rational* q : {&o.p_intended, &o.p_rotate_45, &o.p_rotate_90, &o.p_zero, &o.step_reward,
                      &o.lap_reward, &o.collision_reward, &o.shaping_per_radian, &o.angle_quantum})
    q->canonicalize();
}

void check_probability(const Rational& p, const char* field) {
  if (!(p >= 0 && p <= 1)) fail(field, "must be in [0, 1], got " + show(p));
}

/// A non-negative rational parameter t = n / d of a segment (d > 0), compared exactly.
struct Frac {
  std::int64_t n, d;
};
bool less(const Frac& a, const Frac& b) {
  return a.n * b.d < b.n * a.d;
}
bool equal(const Frac& a, const Frac& b) {
  return a.n * b.d == b.n * a.d;
}

/// The parameter interval of the segment P + t D (doubled coordinates) inside the open slab
/// (lo, hi) of one axis.
struct Slab {
  bool empty = false, unbounded = false;
  Frac enter{0, 1}, exit{1, 1};
};
Slab slab(std::int64_t P, std::int64_t D, std::int64_t lo, std::int64_t hi) {
  Slab s;
  if (D == 0) {
    if (lo < P && P < hi)
      s.unbounded = true;
    else
      s.empty = true;
  } else if (D > 0) {
    s.enter = {lo - P, D};
    s.exit = {hi - P, D};
  } else {
    s.enter = {P - hi, -D};
    s.exit = {P - lo, -D};
  }
  return s;
}

int toward_zero(int v) {
  return v > 0 ? v - 1 : v < 0 ? v + 1 : 0;
}

constexpr long double kPi = 3.141592653589793238462643383279502884L;

/// round(x) for x >= 0, refusing values within 1e-6 of a rounding boundary (where a libm
/// differing in the last bits could round the other way).
std::int64_t round_checked(long double x, const std::string& what) {
  const long double f = x - std::floor(x);
  if (std::fabs(f - 0.5L) < 1e-6L)
    fail("angle_quantum", what +
                              " lies within 1e-6 quanta of a rounding boundary; choose another "
                              "quantum");
  return static_cast<std::int64_t>(std::llround(x));
}

constexpr std::array<std::array<int, 2>, 8> kRing = {
    {{1, 0}, {1, 1}, {0, 1}, {-1, 1}, {-1, 0}, {-1, -1}, {0, -1}, {1, -1}}};

int ring_index(int ax, int ay) {
  for (int i = 0; i < 8; ++i)
    if (kRing[i][0] == ax && kRing[i][1] == ay) return i;
  return -1;
}

}  // namespace

// ---------------------------------------------------------------------------------------
// Options
// ---------------------------------------------------------------------------------------

void RacetrackOptions::validate() const {
  RacetrackOptions o = *this;
  canonicalize_all(o);
  auto range = [](int v, int lo, int hi, const char* field) {
    if (v < lo || v > hi)
      fail(field, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                      std::to_string(v));
  };
  range(o.grid_width, 3, 1000, "grid_width");
  range(o.grid_height, 3, 1000, "grid_height");
  if (o.infield_x_max < o.infield_x_min)
    fail("infield_x_max", "must be >= infield_x_min (the infield must not be empty), got " +
                              std::to_string(o.infield_x_max) + " < " +
                              std::to_string(o.infield_x_min));
  if (o.infield_y_max < o.infield_y_min)
    fail("infield_y_max", "must be >= infield_y_min (the infield must not be empty), got " +
                              std::to_string(o.infield_y_max) + " < " +
                              std::to_string(o.infield_y_min));
  auto inside = [](int v, int n, const char* field, const char* dim) {
    if (v < 0 || v > n - 1)
      fail(field, std::string("infield outside the grid: must be in [0, ") + dim +
                      " - 1 = " + std::to_string(n - 1) + "], got " + std::to_string(v));
  };
  inside(o.infield_x_min, o.grid_width, "infield_x_min", "grid_width");
  inside(o.infield_x_max, o.grid_width, "infield_x_max", "grid_width");
  inside(o.infield_y_min, o.grid_height, "infield_y_min", "grid_height");
  inside(o.infield_y_max, o.grid_height, "infield_y_max", "grid_height");
  auto width = [](int w, const char* field, const char* side) {
    if (w < 1)
      fail(field, std::string("the track ") + side +
                      " the infield is narrower than 1 cell (width " + std::to_string(w) + ")");
  };
  width(o.infield_x_min, "infield_x_min", "left of");
  width(o.grid_width - 1 - o.infield_x_max, "infield_x_max", "right of");
  width(o.infield_y_min, "infield_y_min", "below");
  width(o.grid_height - 1 - o.infield_y_max, "infield_y_max", "above");
  if ((o.infield_x_min + o.infield_x_max) % 2 != 0)
    fail("infield_x_max",
         "infield_x_min + infield_x_max must be even (the start/finish line is the infield's "
         "centre column), got " +
             std::to_string(o.infield_x_min) + " + " + std::to_string(o.infield_x_max));
  range(o.max_speed, 1, 100, "max_speed");
  check_probability(o.p_intended, "p_intended");
  check_probability(o.p_rotate_45, "p_rotate_45");
  check_probability(o.p_rotate_90, "p_rotate_90");
  check_probability(o.p_zero, "p_zero");
  const Rational sum = o.p_intended + 2 * o.p_rotate_45 + 2 * o.p_rotate_90 + o.p_zero;
  if (sum != 1)
    fail("p_intended",
         "p_intended + 2 p_rotate_45 + 2 p_rotate_90 + p_zero must be exactly 1, got " + show(sum));
  if (!(o.step_reward <= 0))
    fail("step_reward",
         "must be <= 0 (gamma = 1: a positive step reward makes never finishing "
         "unboundedly good), got " +
             show(o.step_reward));
  if (!(o.lap_reward >= 0)) fail("lap_reward", "must be >= 0, got " + show(o.lap_reward));
  if (!(o.collision_reward <= 0))
    fail("collision_reward", "must be <= 0, got " + show(o.collision_reward));
  if (!(o.shaping_per_radian >= 0))
    fail("shaping_per_radian", "must be >= 0, got " + show(o.shaping_per_radian));
  const Rational qmin(mpz_class(1), mpz_class(1) << 30);
  if (!(o.angle_quantum >= qmin && o.angle_quantum <= Rational(1, 8)))
    fail("angle_quantum", "must be in [2^-30, 1/8], got " + show(o.angle_quantum));
  range(o.max_backward_laps, 1, 64, "max_backward_laps");
  if (o.max_episode_steps < 1)
    fail("max_episode_steps", "must be >= 1, got " + std::to_string(o.max_episode_steps));
  const std::int64_t cells =
      std::int64_t{o.grid_width} * o.grid_height -
      std::int64_t{o.infield_x_max - o.infield_x_min + 1} * (o.infield_y_max - o.infield_y_min + 1);
  const std::int64_t side = 2 * std::int64_t{o.max_speed} + 1;
  const std::int64_t states = (o.max_backward_laps + 1) * cells * side * side + 2;
  if (states > (std::int64_t{1} << 30))
    fail("max_speed", "the state space would have " + std::to_string(states) +
                          " states (more than 2^30); reduce max_speed, max_backward_laps or the "
                          "grid");
}

RacetrackOptions RacetrackOptions::preset(const std::string& name, const std::string& what) {
  if (name == "default") return RacetrackOptions{};
  if (name == "small") return small();
  if (name == "tiny") return tiny();
  throw InputError(what + ": '" + name + "' is not one of default, small, tiny");
}

RacetrackOptions RacetrackOptions::small() {
  RacetrackOptions o;
  o.grid_width = 5;
  o.grid_height = 5;
  o.infield_x_min = o.infield_x_max = 2;
  o.infield_y_min = o.infield_y_max = 2;
  o.max_speed = 2;
  return o;
}

RacetrackOptions RacetrackOptions::tiny() {
  RacetrackOptions o;
  o.grid_width = 3;
  o.grid_height = 3;
  o.infield_x_min = o.infield_x_max = 1;
  o.infield_y_min = o.infield_y_max = 1;
  o.max_speed = 1;
  return o;
}

std::string to_string(const RacetrackState& s) {
  return "(" + std::to_string(s.x) + "," + std::to_string(s.y) + "," + std::to_string(s.vx) + "," +
         std::to_string(s.vy) + "," + std::to_string(s.winding) + ")";
}

const char* to_string(RacetrackNoise n) {
  switch (n) {
    case RacetrackNoise::intended:
      return "intended";
    case RacetrackNoise::ccw45:
      return "ccw45";
    case RacetrackNoise::cw45:
      return "cw45";
    case RacetrackNoise::ccw90:
      return "ccw90";
    case RacetrackNoise::cw90:
      return "cw90";
    case RacetrackNoise::zero:
      return "zero";
  }
  return "?";
}

const char* to_string(RacetrackHit h) {
  switch (h) {
    case RacetrackHit::none:
      return "none";
    case RacetrackHit::outer_vertical:
      return "outer_vertical";
    case RacetrackHit::outer_horizontal:
      return "outer_horizontal";
    case RacetrackHit::outer_corner:
      return "outer_corner";
    case RacetrackHit::infield_vertical:
      return "infield_vertical";
    case RacetrackHit::infield_horizontal:
      return "infield_horizontal";
    case RacetrackHit::infield_corner:
      return "infield_corner";
  }
  return "?";
}

// ---------------------------------------------------------------------------------------
// World
// ---------------------------------------------------------------------------------------

RacetrackWorld::RacetrackWorld(const RacetrackOptions& options) : o_(options) {
  canonicalize_all(o_);
  o_.validate();
  const int W = o_.grid_width, H = o_.grid_height;
  vel_side_ = 2 * o_.max_speed + 1;
  cell_rank_.assign(static_cast<std::size_t>(W) * H, -1);
  angle_k_.assign(static_cast<std::size_t>(W) * H, 0);
  const long double q =
      static_cast<long double>(to_double_nearest(o_.angle_quantum));  // q in [2^-30, 1/8]
  // q is dyadic by default (exact); otherwise its nearest double, within 2^-53 relative, is
  // good enough: the rounding check below keeps every k(p) away from ambiguity.
  lap_k_ = round_checked(2 * kPi / q, "2 pi / q");
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      if (!is_track(x, y)) continue;
      cell_rank_[y * W + x] = static_cast<int>(track_x_.size());
      track_x_.push_back(x);
      track_y_.push_back(y);
      const long ux = 2L * x - centre2_x(), uy = 2L * y - centre2_y();
      std::int64_t k = 0;
      if (!(ux == 0 && uy < 0)) {
        long double phi =
            std::atan2(static_cast<long double>(uy), static_cast<long double>(ux)) + kPi / 2;
        if (phi < 0) phi += 2 * kPi;
        k = round_checked(
            phi / q, "the angle of cell (" + std::to_string(x) + ", " + std::to_string(y) + ")");
      }
      angle_k_[y * W + x] = k;
    }
  num_nonterminal_ = (o_.max_backward_laps + 1) * num_track_cells() * vel_side_ * vel_side_;
  shaping_unit_ = o_.shaping_per_radian * o_.angle_quantum;
  for (int a = 0; a < kRacetrackActions; ++a) {
    const int ax = racetrack_action_ax(a), ay = racetrack_action_ay(a);
    auto& list = noise_[a];
    if (ax == 0 && ay == 0) {
      list.push_back({RacetrackNoise::zero, 0, 0, Rational(1)});
      continue;
    }
    const int i = ring_index(ax, ay);
    auto add = [&](RacetrackNoise n, int shift, const Rational& p) {
      if (p == 0) return;
      const auto& r = kRing[static_cast<std::size_t>(((i + shift) % 8 + 8) % 8)];
      list.push_back({n, r[0], r[1], p});
    };
    add(RacetrackNoise::intended, 0, o_.p_intended);
    add(RacetrackNoise::ccw45, 1, o_.p_rotate_45);
    add(RacetrackNoise::cw45, -1, o_.p_rotate_45);
    add(RacetrackNoise::ccw90, 2, o_.p_rotate_90);
    add(RacetrackNoise::cw90, -2, o_.p_rotate_90);
    if (o_.p_zero > 0) list.push_back({RacetrackNoise::zero, 0, 0, o_.p_zero});
  }
  for (int y = 0; y < o_.infield_y_min; ++y) starts_.push_back({start_x(), y, 0, 0, 0});
}

bool RacetrackWorld::is_valid(const RacetrackState& s) const {
  const int V = o_.max_speed;
  return is_track(s.x, s.y) && s.vx >= -V && s.vx <= V && s.vy >= -V && s.vy <= V &&
         s.winding <= 0 && s.winding >= -o_.max_backward_laps;
}

int RacetrackWorld::encode(const RacetrackState& s) const {
  if (!is_valid(s))
    throw InputError("racetrack: " + to_string(s) +
                     " is not a state (track cell, |v| <= max_speed, winding in [-" +
                     std::to_string(o_.max_backward_laps) + ", 0])");
  const int layer = -s.winding;
  const int cell = cell_rank_[s.y * o_.grid_width + s.x];
  const int V = o_.max_speed;
  return ((layer * num_track_cells() + cell) * vel_side_ + s.vx + V) * vel_side_ + s.vy + V;
}

RacetrackState RacetrackWorld::decode(int s) const {
  if (s < 0 || s >= num_nonterminal_)
    throw InputError("racetrack: state index " + std::to_string(s) + " is not in [0, " +
                     std::to_string(num_nonterminal_) + ") (non-terminal states)");
  const int V = o_.max_speed;
  RacetrackState r;
  r.vy = s % vel_side_ - V;
  s /= vel_side_;
  r.vx = s % vel_side_ - V;
  s /= vel_side_;
  const int cell = s % num_track_cells();
  r.winding = -(s / num_track_cells());
  r.x = track_x_[cell];
  r.y = track_y_[cell];
  return r;
}

std::string RacetrackOptions::describe() const {
  auto q = [](const Rational& r) {
    Rational c(r);
    c.canonicalize();
    return c.get_str();
  };
  return "grid=" + std::to_string(grid_width) + "x" + std::to_string(grid_height) +
         " infield=" + std::to_string(infield_x_min) + ".." + std::to_string(infield_x_max) + "," +
         std::to_string(infield_y_min) + ".." + std::to_string(infield_y_max) +
         " max_speed=" + std::to_string(max_speed) + " p_intended=" + q(p_intended) +
         " p_rotate_45=" + q(p_rotate_45) + " p_rotate_90=" + q(p_rotate_90) +
         " p_zero=" + q(p_zero) + " step_reward=" + q(step_reward) +
         " lap_reward=" + q(lap_reward) + " collision_reward=" + q(collision_reward) +
         " shaping_per_radian=" + q(shaping_per_radian) + " angle_quantum=" + q(angle_quantum) +
         " max_backward_laps=" + std::to_string(max_backward_laps) +
         " max_episode_steps=" + std::to_string(max_episode_steps);
}

std::string RacetrackWorld::state_name(int s) const {
  if (s == finish_state()) return "finish";
  if (s == finish_collision_state()) return "finish_collision";
  return to_string(decode(s));
}

std::string RacetrackWorld::action_name(int a) {
  return "(" + std::to_string(racetrack_action_ax(a)) + "," +
         std::to_string(racetrack_action_ay(a)) + ")";
}

Rational RacetrackWorld::potential(int s) const {
  if (is_terminal(s)) return shaping_unit_ * Rational(lap_k_);
  const RacetrackState r = decode(s);
  return shaping_unit_ * Rational(lap_k_ * r.winding + angle_quanta(r.x, r.y));
}

RacetrackStep RacetrackWorld::step(const RacetrackState& s, int ax, int ay) const {
  const int V = o_.max_speed, W = o_.grid_width, H = o_.grid_height;
  const int vx = std::clamp(s.vx + ax, -V, V), vy = std::clamp(s.vy + ay, -V, V);
  const int qx = s.x + vx, qy = s.y + vy;
  RacetrackStep out;
  int fx = qx, fy = qy;
  if (vx != 0 || vy != 0) {
    // Doubled coordinates: cell centres are even, cell boundaries odd.
    const std::int64_t Px = 2 * s.x, Py = 2 * s.y, Dx = 2 * vx, Dy = 2 * vy;
    // Outer boundary: the segment leaves the grid iff q does (the grid is convex).
    const bool out_x = qx < 0 || qx > W - 1, out_y = qy < 0 || qy > H - 1;
    Frac tx{0, 1}, ty{0, 1};
    if (qx > W - 1) tx = {2 * W - 1 - Px, Dx};
    if (qx < 0) tx = {Px + 1, -Dx};
    if (qy > H - 1) ty = {2 * H - 1 - Py, Dy};
    if (qy < 0) ty = {Py + 1, -Dy};
    bool outer = out_x || out_y;
    Frac t_outer = out_x && (!out_y || less(tx, ty)) ? tx : ty;
    // Infield: Liang-Barsky clip against the open rectangle.
    const Slab sx = slab(Px, Dx, 2 * o_.infield_x_min - 1, 2 * o_.infield_x_max + 1);
    const Slab sy = slab(Py, Dy, 2 * o_.infield_y_min - 1, 2 * o_.infield_y_max + 1);
    bool infield = false;
    Frac t_in{0, 1}, t_out{1, 1};
    if (!sx.empty && !sy.empty) {
      if (!sx.unbounded) {
        if (less(t_in, sx.enter)) t_in = sx.enter;
        if (less(sx.exit, t_out)) t_out = sx.exit;
      }
      if (!sy.unbounded) {
        if (less(t_in, sy.enter)) t_in = sy.enter;
        if (less(sy.exit, t_out)) t_out = sy.exit;
      }
      infield = less(t_in, t_out);
    }
    if (infield && (!outer || less(t_in, t_outer))) {
      const bool corner = !sx.unbounded && !sy.unbounded && equal(sx.enter, sy.enter);
      const bool vertical = !corner && !sx.unbounded && (sy.unbounded || less(sy.enter, sx.enter));
      fx = std::clamp(qx, 0, W - 1);
      fy = std::clamp(qy, 0, H - 1);
      if (corner || vertical) fx = vx > 0 ? o_.infield_x_min - 1 : o_.infield_x_max + 1;
      if (corner || !vertical) fy = vy > 0 ? o_.infield_y_min - 1 : o_.infield_y_max + 1;
      out.hit = corner     ? RacetrackHit::infield_corner
                : vertical ? RacetrackHit::infield_vertical
                           : RacetrackHit::infield_horizontal;
      out.collision = true;
    } else if (outer) {
      fx = std::clamp(qx, 0, W - 1);
      fy = std::clamp(qy, 0, H - 1);
      out.hit = out_x && out_y && equal(tx, ty)     ? RacetrackHit::outer_corner
                : out_x && (!out_y || less(tx, ty)) ? RacetrackHit::outer_vertical
                                                    : RacetrackHit::outer_horizontal;
      out.collision = true;
    }
  }
  out.next.x = fx;
  out.next.y = fy;
  out.next.vx = out.collision ? toward_zero(vx) : vx;
  out.next.vy = out.collision ? toward_zero(vy) : vy;
  if (!is_track(fx, fy))
    throw std::logic_error("racetrack step: landed off the track at (" + std::to_string(fx) + ", " +
                           std::to_string(fy) + ") from " + to_string(s));
  // Winding: the short-way angle from p to p'' about the centre, exactly.
  const std::int64_t ux = 2 * s.x - centre2_x(), uy = 2 * s.y - centre2_y();
  const std::int64_t wx = 2 * fx - centre2_x(), wy = 2 * fy - centre2_y();
  const std::int64_t cross = ux * wy - uy * wx, dot = ux * wx + uy * wy;
  if (cross == 0 && dot < 0)
    throw std::logic_error("racetrack step: a half turn about the centre from " + to_string(s) +
                           " to (" + std::to_string(fx) + ", " + std::to_string(fy) +
                           ") (swept angle ambiguous)");
  const bool on_ray_u = ux == 0 && uy < 0, on_ray_w = wx == 0 && wy < 0;
  const bool forward = ux < 0 && (wx > 0 || on_ray_w) && cross > 0;
  const bool backward = (ux > 0 || on_ray_u) && wx < 0 && cross < 0;
  int w = s.winding;
  if (forward) ++w;
  if (backward) {
    if (w == -o_.max_backward_laps)
      out.winding_capped = true;
    else
      --w;
  }
  out.next.winding = w;
  out.lap_completed = w == 1;
  const std::int64_t phi_before = lap_k_ * s.winding + angle_quanta(s.x, s.y);
  out.shaping_quanta =
      (out.lap_completed ? lap_k_ : lap_k_ * w + angle_quanta(fx, fy)) - phi_before;
  return out;
}

int RacetrackWorld::raw_outcomes(
    const RacetrackState& s, int a,
    std::array<RacetrackRawOutcome, kRacetrackNoiseClasses>& out) const {
  if (a < 0 || a >= kRacetrackActions)
    throw InputError("racetrack: action " + std::to_string(a) + " is not in [0, 9)");
  if (!is_valid(s)) encode(s);  // throws the message
  const auto& list = noise_[a];
  for (std::size_t i = 0; i < list.size(); ++i) {
    RacetrackRawOutcome& r = out[i];
    r.noise_entry = static_cast<int>(i);
    r.step = step(s, list[i].ax, list[i].ay);
    r.next_state = r.step.lap_completed
                       ? (r.step.collision ? finish_collision_state() : finish_state())
                       : encode(r.step.next);
  }
  return static_cast<int>(list.size());
}

Rational RacetrackWorld::progress_reward(const RacetrackStep& st) const {
  Rational r = o_.step_reward + shaping_unit_ * Rational(st.shaping_quanta);
  if (st.lap_completed) r += o_.lap_reward;
  return r;
}

Rational RacetrackWorld::collision_reward(const RacetrackStep& st) const {
  return st.collision ? o_.collision_reward : Rational(0);
}

std::vector<RacetrackOutcome> racetrack_outcomes(const RacetrackWorld& world,
                                                 const RacetrackState& s, int a) {
  std::array<RacetrackRawOutcome, kRacetrackNoiseClasses> raw;
  const int n = world.raw_outcomes(s, a, raw);
  std::vector<RacetrackOutcome> out;
  out.reserve(n);
  for (int i = 0; i < n; ++i) {
    const RacetrackNoiseEntry& e = world.noise(a)[raw[i].noise_entry];
    out.push_back({e.noise, e.ax, e.ay, e.probability, raw[i].step, raw[i].next_state,
                   world.progress_reward(raw[i].step), world.collision_reward(raw[i].step)});
  }
  return out;
}

std::vector<RacetrackOutcome> racetrack_outcomes(const RacetrackOptions& options,
                                                 const RacetrackState& s, int a) {
  const RacetrackWorld world(options);
  return racetrack_outcomes(world, s, a);
}

// ---------------------------------------------------------------------------------------
// Exact and double models
// ---------------------------------------------------------------------------------------

namespace {

template <class Scalar>
Scalar from_exact(const Rational& q) {
  if constexpr (std::is_same_v<Scalar, double>)
    return to_double_nearest(q);
  else
    return q;
}

template <class Scalar>
DecomposedMdp<Scalar> build_model(const RacetrackWorld& w, RacetrackModelStats* stats) {
  const auto t0 = std::chrono::steady_clock::now();
  const int S = w.num_states(), N = w.num_nonterminal_states();
  DecomposedMdpBuilder<Scalar> b(S, kRacetrackActions, {"progress", "collision"});
  b.set_name("racetrack").set_gamma(Scalar(1));
  {
    std::vector<std::string> names(kRacetrackActions);
    for (int a = 0; a < kRacetrackActions; ++a) names[a] = RacetrackWorld::action_name(a);
    b.set_action_names(std::move(names));
  }
  {
    std::vector<std::string> names(S);
    for (int s = 0; s < S; ++s) names[s] = w.state_name(s);
    b.set_state_names(std::move(names));
  }
  b.set_terminal(w.finish_state()).set_terminal(w.finish_collision_state());
  if constexpr (std::is_same_v<Scalar, double>) b.set_representation_error(0x1p-53);
  b.reserve(static_cast<std::size_t>(N) * (8 * 6 + 1));

  // P(mask) of every subset of each action's noise entries, exactly and as Scalar.
  std::array<std::array<Rational, 64>, kRacetrackActions> pmask_exact;
  std::array<std::array<Scalar, 64>, kRacetrackActions> pmask;
  for (int a = 0; a < kRacetrackActions; ++a) {
    const auto& list = w.noise(a);
    for (unsigned m = 0; m < 64; ++m) {
      Rational p = 0;
      for (std::size_t i = 0; i < list.size(); ++i)
        if (m & (1u << i)) p += list[i].probability;
      pmask_exact[a][m] = p;
      pmask[a][m] = from_exact<Scalar>(p);
    }
  }
  const Rational& cr = w.options().collision_reward;
  const Scalar collision_full = from_exact<Scalar>(cr), zero(0);
  std::unordered_map<std::int64_t, Scalar> progress_cache;
  auto progress = [&](std::int64_t dk, bool lap) -> const Scalar& {
    const std::int64_t key = dk * 2 + (lap ? 1 : 0);
    auto it = progress_cache.find(key);
    if (it == progress_cache.end()) {
      RacetrackStep st;
      st.shaping_quanta = dk;
      st.lap_completed = lap;
      it = progress_cache.emplace(key, from_exact<Scalar>(w.progress_reward(st))).first;
    }
    return it->second;
  };

  struct Merged {
    int next;
    unsigned mask, coll;
    std::int64_t dk;
    bool lap;
  };
  std::array<RacetrackRawOutcome, kRacetrackNoiseClasses> raw;
  std::array<Merged, kRacetrackNoiseClasses> merged;
  std::int64_t mixed = 0;
  std::array<Scalar, 2> rewards;
  for (int s = 0; s < N; ++s) {
    const RacetrackState st = w.decode(s);
    for (int a = 0; a < kRacetrackActions; ++a) {
      const int n = w.raw_outcomes(st, a, raw);
      int m = 0;
      for (int i = 0; i < n; ++i) {
        const RacetrackRawOutcome& r = raw[i];
        int j = 0;
        while (j < m && merged[j].next != r.next_state) ++j;
        if (j == m) {
          merged[m++] = {r.next_state, 0u, 0u, r.step.shaping_quanta, r.step.lap_completed};
        } else if (merged[j].dk != r.step.shaping_quanta || merged[j].lap != r.step.lap_completed) {
          throw std::logic_error("racetrack model: outcomes of " + to_string(st) +
                                 " reaching one state disagree on the progress reward");
        }
        merged[j].mask |= 1u << i;
        if (r.step.collision) merged[j].coll |= 1u << i;
      }
      for (int j = 1; j < m; ++j)  // insertion sort by next state (m <= 6)
        for (int k = j; k > 0 && merged[k - 1].next > merged[k].next; --k)
          std::swap(merged[k - 1], merged[k]);
      for (int j = 0; j < m; ++j) {
        const Merged& e = merged[j];
        rewards[0] = progress(e.dk, e.lap);
        if (e.coll == 0) {
          rewards[1] = zero;
        } else if (e.coll == e.mask) {
          rewards[1] = collision_full;
        } else {
          ++mixed;
          rewards[1] = from_exact<Scalar>(cr * pmask_exact[a][e.coll] / pmask_exact[a][e.mask]);
        }
        b.add_transition(s, a, e.next, pmask[a][e.mask],
                         std::span<const Scalar>(rewards.data(), rewards.size()));
      }
    }
  }
  DecomposedMdp<Scalar> model = b.build();
  if (stats) {
    stats->states = S;
    stats->nonterminal_states = N;
    stats->pairs = model.num_pairs();
    stats->entries = model.num_entries();
    stats->mixed_collision_entries = mixed;
    stats->build_seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  return model;
}

}  // namespace

DecomposedMdp<Rational> racetrack_mdp(const RacetrackWorld& world, RacetrackModelStats* stats) {
  return build_model<Rational>(world, stats);
}
DecomposedMdp<Rational> racetrack_mdp(const RacetrackOptions& options, RacetrackModelStats* stats) {
  const RacetrackWorld world(options);
  return build_model<Rational>(world, stats);
}
DecomposedMdp<double> racetrack_mdp_double(const RacetrackWorld& world,
                                           RacetrackModelStats* stats) {
  return build_model<double>(world, stats);
}
DecomposedMdp<double> racetrack_mdp_double(const RacetrackOptions& options,
                                           RacetrackModelStats* stats) {
  const RacetrackWorld world(options);
  return build_model<double>(world, stats);
}

RacetrackSimulator::RacetrackSimulator(const RacetrackWorld& world) : world_(world) {
  for (int a = 0; a < kRacetrackActions; ++a) {
    const auto& list = world_.noise(a);
    Rational cum = 0;
    for (std::size_t i = 0; i < list.size(); ++i) {
      cum += list[i].probability;
      std::uint64_t t = kOne;
      if (i + 1 < list.size() && cum < 1) {
        mpz_class num = cum.get_num();
        num <<= 53;
        mpz_class q;
        mpz_cdiv_q(q.get_mpz_t(), num.get_mpz_t(), cum.get_den().get_mpz_t());
        t = static_cast<std::uint64_t>(q.get_ui());
      }
      threshold_[a].push_back(t);
    }
  }
  collision_double_ = to_double_nearest(world_.options().collision_reward);
}

double RacetrackSimulator::progress_double(const RacetrackStep& st) const {
  return to_double_nearest(world_.progress_reward(st));
}

}  // namespace qdecomp

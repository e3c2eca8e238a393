// Tests of the racetrack world (src/worlds/racetrack): worked geometry cases derived by hand,
// the noise enumeration, lap and winding bookkeeping, the potential-based shaping, the exact
// model's invariants, the simulator against the enumeration (chi-square), bad options.
//
// Default track: W x H = 35 x 40, infield x 10..24, y 10..29, so in doubled coordinates the
// infield is the open rectangle (19, 49) x (19, 59), the grid (-1, 69) x (-1, 79), and the
// centre C = (34, 39), i.e. c = (17, 19.5). A step from p with velocity v' is the segment
// 2p + t * 2v', t in [0, 1].
#include <catch2/catch.hpp>

#include <boost/math/distributions/chi_squared.hpp>
#include <cmath>
#include <map>
#include <numbers>
#include <set>
#include <string>
#include <vector>

#include "qdecomp/learn/learner.hpp"
#include "qdecomp/learn/racetrack_simulator.hpp"
#include "qdecomp/learn/simulator.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/random/rng.hpp"
#include "qdecomp/solvers/optimal.hpp"
#include "qdecomp/worlds/racetrack.hpp"

using namespace qdecomp;
using learn::Exploration;
using learn::Learner;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::racetrack_learning_simulator;
using learn::Simulator;
using learn::StepSize;

namespace {

const RacetrackWorld& default_world() {
  static const RacetrackWorld w{RacetrackOptions{}};
  return w;
}

RacetrackStep drift(const RacetrackWorld& w, RacetrackState s) {
  return w.step(s, 0, 0);
}

/// The true angle phi(x, y) in [0, 2 pi), counter-clockwise from straight down, in double.
double true_phi(const RacetrackWorld& w, int x, int y) {
  const double ux = 2.0 * x - w.centre2_x(), uy = 2.0 * y - w.centre2_y();
  double phi = std::atan2(uy, ux) + std::numbers::pi / 2;
  if (phi < 0) phi += 2 * std::numbers::pi;
  return phi;
}

double q_default() {
  return std::ldexp(1.0, -20);
}

/// Upper 1e-9 quantile of chi-square with df degrees of freedom.
double chi2_threshold(int df) {
  boost::math::chi_squared dist(df);
  return boost::math::quantile(boost::math::complement(dist, 1e-9));
}

void require_field(const RacetrackOptions& o, const std::string& field,
                   const std::string& also = "") {
  try {
    o.validate();
    FAIL("validate() accepted bad " << field);
  } catch (const InputError& e) {
    const std::string msg = e.what();
    INFO(msg);
    CHECK(msg.find("RacetrackOptions." + field + ":") != std::string::npos);
    if (!also.empty()) CHECK(msg.find(also) != std::string::npos);
  }
  // The world and the model builders refuse it too, before any work.
  CHECK_THROWS_AS(RacetrackWorld(o), InputError);
  CHECK_THROWS_AS(racetrack_mdp(o), InputError);
}

}  // namespace

TEST_CASE("racetrack: default geometry - start line - indexing", "[racetrack]") {
  const RacetrackWorld& w = default_world();
  CHECK(w.num_track_cells() == 1100);  // 35 * 40 - 15 * 20
  CHECK(w.start_x() == 17);
  CHECK(w.num_nonterminal_states() == 2 * 1100 * 15 * 15);  // B + 1 = 2 winding layers
  CHECK(w.num_states() == 495002);
  REQUIRE(w.start_states().size() == 10);
  for (int y = 0; y < 10; ++y) CHECK(w.start_states()[y] == RacetrackState{17, y, 0, 0, 0});
  CHECK_FALSE(w.is_track(10, 10));
  CHECK_FALSE(w.is_track(24, 29));
  CHECK(w.is_track(9, 10));
  CHECK(w.is_track(25, 29));
  CHECK(w.is_track(17, 9));
  // encode/decode are inverse on every non-terminal index (sampled) and on chosen states.
  for (int s = 0; s < w.num_nonterminal_states(); s += 997) CHECK(w.encode(w.decode(s)) == s);
  for (RacetrackState st : {RacetrackState{0, 0, -7, -7, -1}, RacetrackState{34, 39, 7, 7, 0},
                            RacetrackState{9, 15, 3, -2, 0}})
    CHECK(w.decode(w.encode(st)) == st);
  CHECK(w.encode({0, 0, -7, -7, 0}) == 0);
  CHECK(w.encode({34, 39, 7, 7, -1}) == w.num_nonterminal_states() - 1);
  CHECK(w.state_name(w.finish_state()) == "finish");
  CHECK(w.state_name(w.finish_collision_state()) == "finish_collision");
  CHECK(w.state_name(w.encode({17, 5, 0, -1, 0})) == "(17,5,0,-1,0)");
  CHECK(RacetrackWorld::action_name(racetrack_action(-1, 1)) == "(-1,1)");
  CHECK_THROWS_AS(w.encode({12, 12, 0, 0, 0}), InputError);  // infield
  CHECK_THROWS_AS(w.encode({5, 5, 8, 0, 0}), InputError);    // |v| > V_MAX
  CHECK_THROWS_AS(w.encode({5, 5, 0, 0, 1}), InputError);    // w = 1 is the finish
  CHECK_THROWS_AS(w.encode({5, 5, 0, 0, -2}), InputError);   // below the cap
  CHECK_THROWS_AS(w.decode(w.finish_state()), InputError);
  CHECK_THROWS_AS(w.decode(-1), InputError);
}

TEST_CASE("racetrack: angle quanta approximate the true angle", "[racetrack]") {
  const RacetrackWorld& w = default_world();
  const double q = q_default();
  CHECK(w.lap_quanta() == std::llround(2 * std::numbers::pi / q));
  CHECK(std::abs(w.lap_quanta() * q - 2 * std::numbers::pi) <= q / 2);
  for (int y = 0; y < 10; ++y) CHECK(w.angle_quanta(17, y) == 0);  // the finish ray
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 35; ++x) {
      if (!w.is_track(x, y) || (x == 17 && y < 10)) continue;
      INFO("cell " << x << "," << y);
      CHECK(std::abs(w.angle_quanta(x, y) * q - true_phi(w, x, y)) <= q / 2 + 1e-12);
    }
  // Right of the line is just past 0, left of it just below 2 pi; the top straight is at pi.
  CHECK(w.angle_quanta(18, 5) < w.lap_quanta() / 4);
  CHECK(w.angle_quanta(16, 5) > 3 * w.lap_quanta() / 4);
  CHECK(std::abs(w.angle_quanta(17, 35) * q - std::numbers::pi) <= q);
}

TEST_CASE("racetrack: worked geometry cases", "[racetrack]") {
  const RacetrackWorld& w = default_world();
  const double q = q_default();

  SECTION("straight move") {
    // (5,5) v=(2,0), no acceleration: q = (7,5). Infield y-slab: Py = 10 is not in (19, 59),
    // so the slab is empty: no infield contact; (7,5) is in the grid.
    const RacetrackStep st = drift(w, {5, 5, 2, 0, 0});
    CHECK(st.next == RacetrackState{7, 5, 2, 0, 0});
    CHECK_FALSE(st.collision);
    CHECK(st.hit == RacetrackHit::none);
    CHECK_FALSE(st.lap_completed);
    // Moving right below the centre is counter-clockwise: phi grows by
    // atan(12/14.5) - atan(10/14.5) (both cells are left of the finish ray).
    CHECK(st.shaping_quanta == w.angle_quanta(7, 5) - w.angle_quanta(5, 5));
    CHECK(std::abs(st.shaping_quanta * q - (std::atan(12 / 14.5) - std::atan(10 / 14.5))) <=
          q + 1e-12);
  }

  SECTION("velocity is clamped to V_MAX") {
    const RacetrackStep st = w.step({5, 5, 7, 0, 0}, 1, 0);
    CHECK(st.next == RacetrackState{12, 5, 7, 0, 0});
    CHECK_FALSE(st.collision);
  }

  SECTION("outer wall with slip") {
    // (33,20) v=(2,3): q = (35,23), x beyond W-1 = 34. Contact with x = 34.5 (doubled 69) at
    // t = (69 - 66)/4 = 3/4. Response: x onto the last track column 34, y kept (23): the car
    // slips along the wall; then v = (2,3) -> (1,2) (one unit toward zero each).
    const RacetrackStep st = drift(w, {33, 20, 2, 3, 0});
    CHECK(st.next == RacetrackState{34, 23, 1, 2, 0});
    CHECK(st.collision);
    CHECK(st.hit == RacetrackHit::outer_vertical);
    CHECK_FALSE(st.lap_completed);
  }

  SECTION("outer wall, tangential overshoot stops in the corner") {
    // (33,37) v=(2,3): q = (35,40). t_x = (69 - 66)/4 = 3/4 < t_y = (79 - 74)/6 = 5/6: the
    // right wall is hit first; the slide up the wall then stops at y = 39.
    const RacetrackStep st = drift(w, {33, 37, 2, 3, 0});
    CHECK(st.next == RacetrackState{34, 39, 1, 2, 0});
    CHECK(st.hit == RacetrackHit::outer_vertical);
  }

  SECTION("outer corner hit") {
    // (33,38) v=(2,2): q = (35,40); t_x = (69-66)/4 = 3/4 = t_y = (79-76)/4: exact corner,
    // both coordinates projected: (34,39); v = (1,1).
    const RacetrackStep st = drift(w, {33, 38, 2, 2, 0});
    CHECK(st.next == RacetrackState{34, 39, 1, 1, 0});
    CHECK(st.hit == RacetrackHit::outer_corner);
    CHECK(st.collision);
  }

  SECTION("infield face") {
    // (8,15) v=(3,1): q = (11,16) inside the infield. x-slab: enter (19-16)/6 = 1/2, exit
    // (49-16)/6; y-slab: enter (19-30)/2 < 0, exit (59-30)/2: t_in = 1/2 < t_out = 1, entered
    // through the left face (the x-slab is entered last). x onto x0 - 1 = 9, y kept = 16;
    // v = (2,0).
    const RacetrackStep st = drift(w, {8, 15, 3, 1, 0});
    CHECK(st.next == RacetrackState{9, 16, 2, 0, 0});
    CHECK(st.hit == RacetrackHit::infield_vertical);
    CHECK(st.collision);
  }

  SECTION("infield bottom face while driving up") {
    // (20,8) v=(1,4): q = (21,12). y-slab enter (19-16)/8 = 3/8; x-slab (19,49) contains 40
    // at t = 0 (enter (19-40)/2 < 0): bottom face. y onto y0 - 1 = 9, x kept 21; v = (0,3).
    const RacetrackStep st = drift(w, {20, 8, 1, 4, 0});
    CHECK(st.next == RacetrackState{21, 9, 0, 3, 0});
    CHECK(st.hit == RacetrackHit::infield_horizontal);
  }

  SECTION("infield corner hit") {
    // (8,8) v=(3,3): q = (11,11). Both slabs are entered at (19-16)/6 = 1/2: the path hits
    // the corner (9.5, 9.5) exactly; both coordinates projected: (9,9); v = (2,2).
    const RacetrackStep st = drift(w, {8, 8, 3, 3, 0});
    CHECK(st.next == RacetrackState{9, 9, 2, 2, 0});
    CHECK(st.hit == RacetrackHit::infield_corner);
    CHECK(st.collision);
  }

  SECTION("a path that would jump across a corner of the infield") {
    // (8,12) v=(4,-4): q = (12,8) is a track cell, but the segment cuts the infield's
    // bottom-left corner: x-slab enter (19-16)/8 = 3/8, exit 33/8; y-slab (moving down)
    // enter (24-59)/8 < 0, exit (24-19)/8 = 5/8; t_in = 3/8 < t_out = 5/8. Entered through the
    // left face: x onto 9, y kept 8: (9,8); v = (3,-3).
    const RacetrackStep st = drift(w, {8, 12, 4, -4, 0});
    CHECK(st.next == RacetrackState{9, 8, 3, -3, 0});
    CHECK(st.hit == RacetrackHit::infield_vertical);
    CHECK(st.collision);
  }

  SECTION("grazing the infield corner is allowed") {
    // (10,9) v=(-1,1): q = (9,10). The segment passes exactly through the corner (9.5, 9.5):
    // x-slab (moving left) enter (20-49)/2 < 0, exit (20-19)/2 = 1/2; y-slab enter
    // (19-18)/2 = 1/2: t_in = t_out = 1/2, no interior point: no collision.
    const RacetrackStep st = drift(w, {10, 9, -1, 1, 0});
    CHECK(st.next == RacetrackState{9, 10, -1, 1, 0});
    CHECK_FALSE(st.collision);
  }

  SECTION("no jumping across the whole infield") {
    // (9,20) v=(7,0): q = (16,20) inside; from (5,20) v=(7,0) q = (12,20) too. Both hit the
    // left face and stay at x = 9.
    CHECK(drift(w, {9, 20, 7, 0, 0}).next == RacetrackState{9, 20, 6, 0, 0});
    CHECK(drift(w, {5, 20, 7, 0, 0}).next == RacetrackState{9, 20, 6, 0, 0});
  }

  SECTION("diagonal pass beside the infield, and a corner hit from above") {
    // (9,30) v=(-7,-7): q = (2,23). x-slab (moving left) enter (18-49)/14 < 0, exit
    // (18-19)/14 < 0: the path is left of the infield all along: no contact.
    const RacetrackStep st = drift(w, {9, 30, -7, -7, 0});
    CHECK(st.next == RacetrackState{2, 23, -7, -7, 0});
    CHECK_FALSE(st.collision);
    // (26,31) v=(-7,-7): q = (19,24) inside. x-slab enter (52-49)/14 = 3/14, y-slab enter
    // (62-59)/14 = 3/14: exact hit of the corner (24.5, 29.5): both projected, (25,30).
    const RacetrackStep c = drift(w, {26, 31, -7, -7, 0});
    CHECK(c.hit == RacetrackHit::infield_corner);
    CHECK(c.next == RacetrackState{25, 30, -6, -6, 0});
  }
}

TEST_CASE("racetrack: the first contact decides", "[racetrack]") {
  // 5 x 5 grid, infield (2,2), V_MAX = 4. (1,2) v=(4,0): q = (5,2) is beyond the right wall
  // (t = (9-2)/8 = 7/8), but the infield's left face comes first (t = (3-2)/8 = 1/8): x onto
  // 1, y kept: (1,2), v = (3,0).
  RacetrackOptions o = RacetrackOptions::small();
  o.max_speed = 4;
  const RacetrackWorld w(o);
  const RacetrackStep st = drift(w, {1, 2, 4, 0, 0});
  CHECK(st.hit == RacetrackHit::infield_vertical);
  CHECK(st.next == RacetrackState{1, 2, 3, 0, 0});
  // (4,0) v=(-4,0): passes below the infield (row 0), then the left wall at t = (8+1)/8:
  // q = (0,0) is in the grid: no collision.
  CHECK_FALSE(drift(w, {4, 0, -4, 0, 0}).collision);
}

TEST_CASE("racetrack: laps - winding - backwards", "[racetrack]") {
  const RacetrackWorld& w = default_world();
  const Rational cq = Rational(1, 1 << 20);  // c * q with the defaults
  const std::int64_t KL = w.lap_quanta();

  SECTION("lap completion") {
    // (16,5) v=(1,0), w = 0: the car has gone round (a backward step from the line would
    // have w = -1). Doubled u = (-2,-29) (left of the ray), u'' = (0,-29) on the ray,
    // cross = (-2)(-29) - (-29)(0) = 58 > 0: a forward crossing, w -> 1: the lap.
    const RacetrackState s{16, 5, 1, 0, 0};
    const RacetrackStep st = drift(w, s);
    CHECK(st.lap_completed);
    CHECK_FALSE(st.collision);
    CHECK(st.shaping_quanta == KL - w.angle_quanta(16, 5));
    CHECK(std::abs(st.shaping_quanta * q_default() - std::atan(1 / 14.5)) <= 1.5 * q_default());
    const auto out = racetrack_outcomes(w, s, kRacetrackNoAcceleration);
    REQUIRE(out.size() == 1);
    CHECK(out[0].next_state == w.finish_state());
    CHECK(out[0].probability == 1);
    CHECK(out[0].progress == Rational(-1, 10) + 10 + cq * Rational(KL - w.angle_quanta(16, 5)));
    CHECK(out[0].collision == 0);
  }

  SECTION("lap completed with a collision goes to finish_collision") {
    // (16,0) v=(1,-1): q = (17,-1), below the grid: t_y = (0+1)/2 = 1/2, clamp -> (17,0) on
    // the ray, v -> (0,0). u = (-2,-39), u'' = (0,-39): cross = 78 > 0: the lap.
    const auto out = racetrack_outcomes(w, {16, 0, 1, -1, 0}, kRacetrackNoAcceleration);
    REQUIRE(out.size() == 1);
    CHECK(out[0].step.next == RacetrackState{17, 0, 0, 0, 1});
    CHECK(out[0].step.hit == RacetrackHit::outer_horizontal);
    CHECK(out[0].next_state == w.finish_collision_state());
    CHECK(out[0].collision == -1);
    CHECK(out[0].progress == Rational(-1, 10) + 10 + cq * Rational(KL - w.angle_quanta(16, 0)));
  }

  SECTION("a backwards start earns nothing") {
    // Start (17,5) at rest, accelerate (-1,0) (executed as intended): (16,5), v = (-1,0).
    // u = (0,-29) on the ray, u'' = (-2,-29): cross = -58 < 0, a backward crossing: w = -1.
    const RacetrackStep back = w.step({17, 5, 0, 0, 0}, -1, 0);
    CHECK(back.next == RacetrackState{16, 5, -1, 0, -1});
    CHECK_FALSE(back.lap_completed);
    CHECK(back.shaping_quanta == -(KL - w.angle_quanta(16, 5)));  // about -0.069 rad
    // Brake, then drive forward across the line: w back to 0, no lap reward.
    const RacetrackStep stop = w.step(back.next, 1, 0);
    CHECK(stop.next == RacetrackState{16, 5, 0, 0, -1});
    const RacetrackStep fwd = w.step(stop.next, 1, 0);
    CHECK(fwd.next == RacetrackState{17, 5, 1, 0, 0});
    CHECK_FALSE(fwd.lap_completed);
    CHECK(fwd.shaping_quanta == KL - w.angle_quanta(16, 5));
    const auto out = racetrack_outcomes(w, stop.next, racetrack_action(1, 0));
    CHECK(out[0].progress == Rational(-1, 10) + cq * Rational(KL - w.angle_quanta(16, 5)));
    // Over the three steps the shaping telescopes to 0.
    CHECK(back.shaping_quanta + stop.shaping_quanta + fwd.shaping_quanta == 0);
  }

  SECTION("backward crossing at the cap") {
    // w = -1 = -B on the line, crossing backwards again: w stays -1 (capped) and the
    // potential jumps by K_L (Phi = c q (K_L w + k)): shaping_quanta = k(16,5) - 0.
    const RacetrackStep st = drift(w, {17, 5, -1, 0, -1});
    CHECK(st.next == RacetrackState{16, 5, -1, 0, -1});
    CHECK(st.winding_capped);
    CHECK(st.shaping_quanta == w.angle_quanta(16, 5));
  }

  SECTION("landing on the line from the right is not a crossing") {
    // (18,5) v=(-1,0) -> (17,5): u = (2,-29), u'' = (0,-29): cross = 2(-29) - 0 = -58 < 0,
    // but u'' is not left of the ray: w unchanged (phi goes to 0 from above).
    const RacetrackStep st = drift(w, {18, 5, -1, 0, 0});
    CHECK(st.next == RacetrackState{17, 5, -1, 0, 0});
    CHECK(st.shaping_quanta == -w.angle_quanta(18, 5));
  }
}

TEST_CASE("racetrack: noise enumeration", "[racetrack]") {
  const RacetrackWorld& w = default_world();
  // Intended (1,0) from rest at (5,5): the ring CCW from (1,0) is (1,0), (1,1), (0,1), ...
  const auto out = racetrack_outcomes(w, {5, 5, 0, 0, 0}, racetrack_action(1, 0));
  REQUIRE(out.size() == 6);
  struct Want {
    RacetrackNoise n;
    int ax, ay;
    Rational p;
  };
  const Want want[] = {{RacetrackNoise::intended, 1, 0, Rational(9, 10)},
                       {RacetrackNoise::ccw45, 1, 1, Rational(3, 100)},
                       {RacetrackNoise::cw45, 1, -1, Rational(3, 100)},
                       {RacetrackNoise::ccw90, 0, 1, Rational(1, 100)},
                       {RacetrackNoise::cw90, 0, -1, Rational(1, 100)},
                       {RacetrackNoise::zero, 0, 0, Rational(1, 50)}};
  Rational sum = 0;
  for (int i = 0; i < 6; ++i) {
    INFO(i);
    CHECK(out[i].noise == want[i].n);
    CHECK(out[i].ax == want[i].ax);
    CHECK(out[i].ay == want[i].ay);
    CHECK(out[i].probability == want[i].p);
    CHECK(out[i].step.next ==
          RacetrackState{5 + want[i].ax, 5 + want[i].ay, want[i].ax, want[i].ay, 0});
    CHECK(out[i].collision == 0);
    sum += out[i].probability;
  }
  CHECK(sum == 1);
  // Diagonal (-1,-1) is ring index 5: CCW neighbour (0,-1), CW (-1,0), then (1,-1), (-1,1).
  const auto d = racetrack_outcomes(w, {5, 5, 0, 0, 0}, racetrack_action(-1, -1));
  REQUIRE(d.size() == 6);
  CHECK((d[1].ax == 0 && d[1].ay == -1));
  CHECK((d[2].ax == -1 && d[2].ay == 0));
  CHECK((d[3].ax == 1 && d[3].ay == -1));
  CHECK((d[4].ax == -1 && d[4].ay == 1));
  // The zero action is executed as zero.
  const auto z = racetrack_outcomes(w, {5, 5, 2, -1, 0}, kRacetrackNoAcceleration);
  REQUIRE(z.size() == 1);
  CHECK(z[0].probability == 1);
  CHECK(z[0].step.next == RacetrackState{7, 4, 2, -1, 0});
  // Zero-probability classes are omitted.
  RacetrackOptions o;
  o.p_rotate_90 = 0;
  o.p_zero = Rational(4, 100);
  const RacetrackWorld w2(o);
  CHECK(w2.noise(racetrack_action(1, 0)).size() == 4);
  std::array<RacetrackRawOutcome, kRacetrackNoiseClasses> raw;
  CHECK_THROWS_AS(w.raw_outcomes({5, 5, 0, 0, 0}, 9, raw), InputError);
  CHECK_THROWS_AS(w.raw_outcomes({12, 12, 0, 0, 0}, 0, raw), InputError);
}

TEST_CASE("racetrack: enumeration sums to 1 on sampled default-track states", "[racetrack]") {
  const RacetrackWorld& w = default_world();
  Rng g = derive_stream(2003, 0, Purpose::kTest);
  for (int i = 0; i < 3000; ++i) {
    const int s = static_cast<int>(uniform_below(g, w.num_nonterminal_states()));
    const RacetrackState st = w.decode(s);
    for (int a = 0; a < kRacetrackActions; ++a) {
      const auto out = racetrack_outcomes(w, st, a);
      Rational sum = 0;
      for (const auto& o : out) {
        sum += o.probability;
        REQUIRE(o.next_state >= 0);
        REQUIRE(o.next_state < w.num_states());
        if (!w.is_terminal(o.next_state)) REQUIRE(w.decode(o.next_state) == o.step.next);
      }
      INFO(to_string(st) << " a=" << a);
      REQUIRE(sum == 1);
    }
  }
}

namespace {

/// Invariants of an exact model of `w` (checked entry by entry).
void check_model_invariants(const RacetrackWorld& w, const DecomposedMdp<Rational>& m) {
  const RacetrackOptions& o = w.options();
  REQUIRE(m.num_states() == w.num_states());
  REQUIRE(m.num_actions() == 9);
  REQUIRE(m.component_names() == std::vector<std::string>{"progress", "collision"});
  REQUIRE(m.gamma() == 1);
  REQUIRE(m.is_terminal(w.finish_state()));
  REQUIRE(m.is_terminal(w.finish_collision_state()));
  for (int s = 0; s < m.num_states(); ++s) {
    if (m.is_terminal(s)) {
      REQUIRE(w.is_terminal(s));
      REQUIRE(m.available_actions(s).empty());
      continue;
    }
    const RacetrackState st = w.decode(s);
    REQUIRE(w.is_track(st.x, st.y));  // no state inside the infield
    REQUIRE(std::abs(st.vx) <= o.max_speed);
    REQUIRE(std::abs(st.vy) <= o.max_speed);
    REQUIRE(m.state_label(s) == to_string(st));
    for (int a = 0; a < 9; ++a) {
      const auto p = m.pair(s, a);
      REQUIRE(m.row_end(p) > m.row_begin(p));
      Rational sum = 0;
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
        const int t = m.next_state(e);
        sum += m.probability(e);
        // Potential-based shaping, exactly: progress = step + lap [terminal] + Phi(t) - Phi(s).
        Rational expect = o.step_reward + w.potential(t) - w.potential(s);
        if (w.is_terminal(t)) {
          expect += o.lap_reward;
          REQUIRE(st.winding == 0);  // only a w = 0 car can finish
        }
        REQUIRE(m.reward(e, 0) == expect);
        REQUIRE(m.reward(e, 1) <= 0);
        REQUIRE(m.reward(e, 1) >= o.collision_reward);
        if (t == w.finish_collision_state()) REQUIRE(m.reward(e, 1) == o.collision_reward);
        if (t == w.finish_state()) REQUIRE(m.reward(e, 1) == 0);
        if (e > m.row_begin(p)) REQUIRE(m.next_state(e - 1) < t);
      }
      REQUIRE(sum == 1);
    }
  }
}

}  // namespace

TEST_CASE("racetrack: exact model invariants on the tiny and small tracks", "[racetrack]") {
  for (const RacetrackOptions& o : {RacetrackOptions::tiny(), RacetrackOptions::small()}) {
    const RacetrackWorld w(o);
    RacetrackModelStats stats;
    const auto m = racetrack_mdp(w, &stats);
    INFO(o.grid_width << "x" << o.grid_height);
    check_model_invariants(w, m);
    CHECK(stats.states == m.num_states());
    CHECK(stats.entries == m.num_entries());
    // The double model is the nearest double of every exact number.
    const auto md = racetrack_mdp_double(w);
    REQUIRE(md.num_entries() == m.num_entries());
    CHECK(md.representation_error() == 0x1p-53);
    for (std::int64_t e = 0; e < m.num_entries(); ++e) {
      REQUIRE(md.next_state(e) == m.next_state(e));
      REQUIRE(md.probability(e) == to_double_nearest(m.probability(e)));
      REQUIRE(md.reward(e, 0) == to_double_nearest(m.reward(e, 0)));
      REQUIRE(md.reward(e, 1) == to_double_nearest(m.reward(e, 1)));
    }
  }
  // Pinned sizes (docs/worlds/racetrack.md).
  CHECK(RacetrackWorld(RacetrackOptions::tiny()).num_states() == 146);
  CHECK(RacetrackWorld(RacetrackOptions::small()).num_states() == 1202);
}

TEST_CASE("racetrack: merged collision rewards are conditional expectations", "[racetrack]") {
  // At the right wall at rest, intended (1,0) hits the wall (clamped back to (34,20), v = 0),
  // while the zero class (2/100) stays without a collision: the same next state. Its entry has
  // probability 9/10 + 2/100 = 23/25 and collision reward -1 * (9/10) / (92/100) = -45/46.
  const RacetrackWorld w(RacetrackOptions{});
  const auto out = racetrack_outcomes(w, {34, 20, 0, 0, 0}, racetrack_action(1, 0));
  REQUIRE(out[0].step.next == RacetrackState{34, 20, 0, 0, 0});
  REQUIRE(out[0].step.collision);
  REQUIRE(out[5].step.next == RacetrackState{34, 20, 0, 0, 0});
  REQUIRE_FALSE(out[5].step.collision);
  // Check on a small model built from the same rule: tiny track, right column at rest.
  const RacetrackWorld t(RacetrackOptions::tiny());
  const auto m = racetrack_mdp(t);
  const int s = t.encode({2, 1, 0, 0, 0});
  const auto p = m.pair(s, racetrack_action(1, 0));
  bool found = false;
  for (auto e = m.row_begin(p); e < m.row_end(p); ++e)
    if (m.next_state(e) == s) {
      found = true;
      CHECK(m.probability(e) == Rational(23, 25));
      CHECK(m.reward(e, 1) == Rational(-45, 46));
    }
  CHECK(found);
}

TEST_CASE("racetrack: the simulator matches the enumeration (chi-square)", "[racetrack]") {
  // For each (s, a) below, N draws from RacetrackSimulator are binned by next state and compared
  // with the merged probabilities of racetrack_outcomes. Threshold: the upper 1e-9 quantile of
  // chi-square with (bins - 1) degrees of freedom, so a correct simulator fails a given pair
  // with probability 1e-9 and the whole test (< 40 pairs) with probability < 4e-8 (union
  // bound). The stream is fixed, so the outcome is reproducible.
  const RacetrackWorld& w = default_world();
  const RacetrackSimulator sim(w);
  Rng pick = derive_stream(2003, 1, Purpose::kTest);
  std::vector<std::pair<RacetrackState, int>> cases = {
      {{5, 5, 0, 0, 0}, racetrack_action(1, 0)},    {{34, 20, 0, 0, 0}, racetrack_action(1, 0)},
      {{8, 8, 2, 2, 0}, racetrack_action(1, 1)},    {{16, 5, 1, 0, 0}, racetrack_action(1, 1)},
      {{17, 5, 0, 0, 0}, racetrack_action(-1, -1)}, {{9, 20, 3, 0, -1}, racetrack_action(1, -1)},
      {{33, 38, 2, 2, 0}, racetrack_action(0, 1)},
  };
  for (int i = 0; i < 25; ++i)
    cases.push_back({w.decode(static_cast<int>(uniform_below(pick, w.num_nonterminal_states()))),
                     static_cast<int>(uniform_below(pick, 9))});
  const int N = 20000;
  Rng g = derive_stream(2003, 2, Purpose::kTest);
  for (const auto& [s, a] : cases) {
    const auto out = racetrack_outcomes(w, s, a);
    std::map<int, double> p;
    for (const auto& o : out) p[o.next_state] += to_double_nearest(o.probability);
    std::map<int, int> count;
    for (int k = 0; k < N; ++k) {
      const auto smp = sim.sample(s, a, g);
      const RacetrackOutcome& o = out[smp.outcome.noise_entry];
      REQUIRE(smp.outcome.next_state == o.next_state);
      REQUIRE(smp.outcome.step.next == o.step.next);
      REQUIRE(smp.progress == to_double_nearest(o.progress));
      REQUIRE(smp.collision == to_double_nearest(o.collision));
      ++count[smp.outcome.next_state];
    }
    double chi2 = 0;
    for (const auto& [t, pt] : p) {
      const double expected = N * pt;
      const double d = count[t] - expected;
      chi2 += d * d / expected;
    }
    INFO(to_string(s) << " a=" << a << " bins=" << p.size() << " chi2=" << chi2);
    REQUIRE(count.size() <= p.size());
    if (p.size() > 1) CHECK(chi2 <= chi2_threshold(static_cast<int>(p.size()) - 1));
  }
  // Start states: uniform over the 10 start-line cells.
  std::map<int, int> starts;
  const int M = 20000;
  for (int k = 0; k < M; ++k) ++starts[sim.sample_start(g).y];
  double chi2 = 0;
  for (int y = 0; y < 10; ++y) chi2 += std::pow(starts[y] - M / 10.0, 2) / (M / 10.0);
  CHECK(starts.size() == 10);
  CHECK(chi2 <= chi2_threshold(9));
}

TEST_CASE("racetrack: simulator thresholds", "[racetrack]") {
  const RacetrackWorld& w = default_world();
  const RacetrackSimulator sim(w);
  // C = 9/10, 93/100, 96/100, 97/100, 98/100, 1: T_i = ceil(C_i 2^53), the last 2^53.
  const auto& t = sim.thresholds(racetrack_action(0, 1));
  REQUIRE(t.size() == 6);
  const double two53 = 0x1p53;
  CHECK(t[0] == static_cast<std::uint64_t>(std::ceil(0.9L * two53)));
  CHECK(t[5] == RacetrackSimulator::kOne);
  for (int i = 1; i < 6; ++i) CHECK(t[i] > t[i - 1]);
  CHECK(sim.thresholds(kRacetrackNoAcceleration) ==
        std::vector<std::uint64_t>{RacetrackSimulator::kOne});
}

TEST_CASE("racetrack: the model drives the learners' simulator", "[racetrack]") {
  const auto m = racetrack_mdp_double(RacetrackOptions::small());
  const Simulator<double> sim(m);
  CHECK(sim.num_states() == 1202);
  CHECK(sim.has_terminal_states());
  CHECK(sim.actions(0).size() == 9);
}

TEST_CASE("racetrack: bad options are refused naming the field", "[racetrack]") {
  const RacetrackOptions ok;
  CHECK_NOTHROW(ok.validate());
  CHECK_NOTHROW(RacetrackOptions::small().validate());
  CHECK_NOTHROW(RacetrackOptions::tiny().validate());
  auto with = [&](auto f) {
    RacetrackOptions o = ok;
    f(o);
    return o;
  };
  require_field(with([](auto& o) { o.grid_width = 2; }), "grid_width");
  require_field(with([](auto& o) { o.grid_height = -1; }), "grid_height");
  require_field(with([](auto& o) { o.infield_x_max = 9; }), "infield_x_max", "empty");
  require_field(with([](auto& o) { o.infield_y_max = 5; }), "infield_y_max", "empty");
  require_field(with([](auto& o) { o.infield_x_max = 40; }), "infield_x_max", "outside the grid");
  require_field(with([](auto& o) { o.infield_y_min = -3; }), "infield_y_min", "outside the grid");
  require_field(with([](auto& o) { o.infield_x_min = 0; }), "infield_x_min", "narrower than 1");
  require_field(with([](auto& o) { o.infield_y_max = 39; }), "infield_y_max", "narrower than 1");
  require_field(with([](auto& o) { o.infield_x_max = 34; }), "infield_x_max", "narrower than 1");
  require_field(with([](auto& o) { o.infield_y_min = 0; }), "infield_y_min", "narrower than 1");
  require_field(with([](auto& o) { o.infield_x_max = 23; }), "infield_x_max", "even");
  require_field(with([](auto& o) { o.max_speed = 0; }), "max_speed");
  require_field(with([](auto& o) { o.p_intended = Rational(8, 10); }), "p_intended", "exactly 1");
  require_field(with([](auto& o) { o.p_zero = Rational(-2, 100); }), "p_zero");
  require_field(with([](auto& o) { o.p_rotate_45 = 2; }), "p_rotate_45");
  require_field(with([](auto& o) { o.p_rotate_90 = Rational(3, 2); }), "p_rotate_90");
  require_field(with([](auto& o) { o.step_reward = Rational(1, 10); }), "step_reward");
  require_field(with([](auto& o) { o.lap_reward = -1; }), "lap_reward");
  require_field(with([](auto& o) { o.collision_reward = 1; }), "collision_reward");
  require_field(with([](auto& o) { o.shaping_per_radian = -1; }), "shaping_per_radian");
  require_field(with([](auto& o) { o.angle_quantum = 0; }), "angle_quantum");
  require_field(with([](auto& o) { o.angle_quantum = 1; }), "angle_quantum");
  require_field(with([](auto& o) { o.max_backward_laps = 0; }), "max_backward_laps");
  require_field(with([](auto& o) { o.max_episode_steps = 0; }), "max_episode_steps");
  require_field(with([](auto& o) { o.max_episode_steps = -5; }), "max_episode_steps");
  // A non-canonical rational is accepted (canonicalised first).
  CHECK_NOTHROW(with([](auto& o) { o.p_intended = Rational(18, 20); }).validate());
  // A zero shaping coefficient is allowed (the unshaped world).
  CHECK_NOTHROW(with([](auto& o) { o.shaping_per_radian = 0; }).validate());
}

TEST_CASE("racetrack: default-track double model", "[racetrack][slow]") {
  const RacetrackWorld& w = default_world();
  RacetrackModelStats stats;
  const auto m = racetrack_mdp_double(w, &stats);
  CHECK(m.num_states() == 495002);
  CHECK(stats.entries == m.num_entries());
  CHECK(m.num_entries() == 22334680);
  CHECK(stats.mixed_collision_entries == 85664);
  // Every next state is a track state or a finish; entries into a finish only from w = 0.
  for (int s = 0; s < w.num_nonterminal_states(); ++s)
    for (int a = 0; a < 9; ++a) {
      const auto p = m.pair(s, a);
      double sum = 0;
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
        sum += m.probability(e);
        if (w.is_terminal(m.next_state(e))) REQUIRE(w.decode(s).winding == 0);
      }
      REQUIRE(std::abs(sum - 1) <= 1e-15);
    }
}

TEST_CASE("racetrack: shaping is potential-based (Ng et al. 1999) - exactly", "[racetrack]") {
  // Tiny track, exact policy iteration on the total reward. With shaping F = Phi(s') - Phi(s)
  // and Phi(finish) = c q K_L, every proper policy's value shifts by Phi(finish) - Phi(s), so
  //   Q*_shaped(s, a) = Q*_unshaped(s, a) + Phi(finish) - Phi(s)
  // exactly, and the optimal actions (and ties) are the same.
  RacetrackOptions plain = RacetrackOptions::tiny();
  plain.shaping_per_radian = 0;
  const RacetrackWorld shaped_world(RacetrackOptions::tiny()), plain_world(plain);
  const auto shaped = solve_optimal_total(racetrack_mdp(shaped_world));
  const auto unshaped = solve_optimal_total(racetrack_mdp(plain_world));
  REQUIRE(shaped.certificate.status == SolveStatus::converged);
  REQUIRE(unshaped.certificate.status == SolveStatus::converged);
  const Rational phi_finish = shaped_world.potential(shaped_world.finish_state());
  for (int s = 0; s < shaped_world.num_nonterminal_states(); ++s) {
    INFO(shaped_world.state_name(s));
    REQUIRE(shaped.tied[s] == unshaped.tied[s]);
    for (int a = 0; a < 9; ++a)
      REQUIRE(shaped.Q(s, a) == unshaped.Q(s, a) + phi_finish - shaped_world.potential(s));
  }
}

TEST_CASE("racetrack: the learning simulator is the enumeration - unmerged", "[racetrack]") {
  // racetrack_learning_simulator lists every raw outcome of (s, a) as its own entry, in noise
  // order, with RacetrackSimulator's thresholds: so for the same stream both samplers pick
  // the same raw outcome, draw for draw (bitwise the same rewards), and the expected rewards
  // equal those of the merged model exactly where no rounding intervenes.
  const RacetrackWorld w(RacetrackOptions::small());
  const Simulator<double> learn = racetrack_learning_simulator(w);
  const RacetrackSimulator raw(w);
  REQUIRE(learn.num_states() == w.num_states());
  REQUIRE(learn.num_components() == 2);
  CHECK(learn.is_terminal(w.finish_state()));
  CHECK(learn.is_terminal(w.finish_collision_state()));
  CHECK(learn.default_start_states().size() ==
        static_cast<std::size_t>(w.num_nonterminal_states()));
  const double cr = to_double_nearest(w.options().collision_reward);
  Rng g1 = derive_stream(7, 0, Purpose::kTest), g2 = derive_stream(7, 0, Purpose::kTest);
  Rng pick = derive_stream(7, 1, Purpose::kTest);
  for (int k = 0; k < 20000; ++k) {
    const int s = static_cast<int>(uniform_below(pick, w.num_nonterminal_states()));
    const int a = static_cast<int>(uniform_below(pick, 9));
    const auto e = learn.sample(learn.pair(s, a), g1);
    const auto x = raw.sample(w.decode(s), a, g2);
    REQUIRE(learn.next_state(e) == x.outcome.next_state);
    REQUIRE(learn.rewards(e)[0] == x.progress);
    REQUIRE(learn.rewards(e)[1] == x.collision);
    REQUIRE((learn.rewards(e)[1] == cr) == x.outcome.step.collision);
  }
  // Every row: one entry per noise entry, thresholds of RacetrackSimulator.
  for (int s = 0; s < w.num_nonterminal_states(); s += 37)
    for (int a = 0; a < 9; ++a) {
      const auto p = learn.pair(s, a);
      REQUIRE(learn.row_end(p) - learn.row_begin(p) ==
              static_cast<std::int64_t>(w.noise(a).size()));
      for (auto e = learn.row_begin(p); e < learn.row_end(p); ++e)
        CHECK(learn.threshold(e) == raw.thresholds(a)[e - learn.row_begin(p)]);
    }
}

TEST_CASE("racetrack: learner episodes on the learning simulator", "[racetrack]") {
  // run_episodes stops exactly at episode boundaries; an episode ends at the lap or at the
  // 1000-step truncation, so each call of n episodes adds between n and 1000 n steps.
  const RacetrackWorld w(RacetrackOptions::small());
  const Simulator<double> sim = racetrack_learning_simulator(w);
  LearnerOptions<double> o;
  o.method = LearnMethod::local_sarsa;
  o.step_size = StepSize<double>::linear(0.3, 0.01, 100);
  o.exploration = Exploration<double>::linear(0.25, 0.0625, 50);
  o.max_episode_steps = 1000;
  for (const auto& s : w.start_states()) o.start_states.push_back(w.encode(s));
  Learner<double> L(sim, o, 1, 0);
  std::int64_t steps = 0;
  for (int k = 1; k <= 5; ++k) {
    L.run_episodes(10);
    CHECK(L.episodes() == 10 * k);
    CHECK(L.steps() - steps >= 10);
    CHECK(L.steps() - steps <= 10000);
    steps = L.steps();
  }
  CHECK_THROWS_AS(L.run_episodes(-1), InputError);
}

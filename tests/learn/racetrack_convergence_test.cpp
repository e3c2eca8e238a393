// Convergence of local Q and local Sarsa on the racetrack's small tracks, against exact
// references (the issue's "small-track variant where the exact and the learned values can be
// compared quickly in CI"): local Q -> Q~_j (Theorem 1), local Sarsa -> Q*_j = Q_j^{pi*}
// (Theorem 2), and optimism sum_j Q~_j >= Q* (Section 3.3), in the learned tables.
//
// World and references. RacetrackOptions::tiny(): 3 x 3 grid, 1 x 1 infield, V_MAX = 1, 146
// states, one start state s0 = (1,0,0,0,0), gamma = 1, components progress (j = 0) and collision
// (j = 1). References from the exact rational solvers on racetrack_mdp(tiny) (0.2 s); pi* has no
// exact ties. small() (slow case, 1,202 states, two start states): the certified double solvers
// on racetrack_mdp_double (bounds < 1e-12; its 10 tied states have identical rows, so Q*_j is
// the same for every optimal policy). At s0 on tiny: pi*(s0) = pi~(s0) = (1,1);
// Q*_c(s0,(1,1)) = -0.2627 but Q~_c(s0,(1,1)) = -0.0994; Q~_c(s0,(0,0)) = 0 (standing still
// never collides) but Q*_c(s0,(0,0)) = -0.2627; V*(s0) = 15.3895 < sum_j Q~_j(s0, pi~(s0)) =
// 15.5609.
//
// Learners. The learning simulator racetrack_learning_simulator (raw outcomes: a step's
// collision reward is exactly 0 or -1), alpha = n(s,a)^-0.7 and GLIE epsilon = c / (c + n(s)) (the
// theorems' conditions, as in convergence_test.cpp), episodes from world.start_states()
// (encoded), truncated after kMaxEpisodeSteps = 50 steps, the last update bootstrapping through
// the truncation.
//   - Truncation. The time limit is not part of the MDP; bootstrapping through it leaves every
//     update's target, hence both fixed points, unchanged: it only restarts episodes at s0.
//     Ending episodes at the limit without bootstrapping would change the targets (the progress
//     component would lose the lap reward beyond the limit). No limit at all is correct too but
//     slow for local Q: its greedy policy tends to pi~, which stands still at 25 of the 144
//     non-terminal states (Q~_collision = 0 is attained by standing still, an improper policy
//     at gamma = 1), so its episodes end only through exploration. Without the limit (root
//     12345, 1e6 steps): c = 100 gave 8,200 episodes and Q_progress(s0, .) 0.16-0.25 low;
//     c = 1e4 gave 9,000 episodes instead of 23,000, 2,300 instead of 3,700 updates of the
//     rarest action at s0 (worst run) and largest deviation 0.009 instead of 0.006. A lap under
//     pi* takes about 6.5 steps; a limit of 20 cut local Sarsa's rare long episodes and raised
//     its largest deviation from 0.084 to 0.115; 200 and 1000 (the paper's) gave 0.096, 0.102.
//   - Exploration. Local Q is off-policy, so its fixed point does not depend on the behaviour:
//     c = 10^4 spreads the updates over all 9 actions at s0 (about 4,000 each in 10^6 steps;
//     with c = 100 fewer than 100, and those estimates were 0.05-0.44 low). Local Sarsa is
//     on-policy: it evaluates its own exploring, not yet optimal behaviour, so c trades exploration
//     bias against lock-in (c = 100: in 2 of 30 runs the greedy action at s0 stuck at (1,0), 0.034
//     below (1,1) in Q*; c = 3000: deviation 0.14 at 3e6 steps). c = 300 (fast) and 1000 (long
//     runs) were the best (or tied best) of 100, 150, 300, 500, 1000, 3000 on root 12345.
//
// Which entries are compared. Only pairs (s, a) updated at least min_visits times in every one
// of the R runs (so every mean is over all R runs): 3000 (0.3% or less of N), and 200,000 (1% of
// N) for the long Sarsa runs. Rarely tried pairs are stale: they were updated mostly early, when
// the values they bootstrap on were still far off (local Sarsa's (s0,(0,0)), about 200 updates
// in 2e6 steps, sits 0.2-0.33 below Q*_j although its transition is deterministic), and pairs
// after a backward crossing (w = -1) have long, rarely visited continuations (at 3e7 steps
// local Sarsa's (0,1,-1,1,-1) (1,-1), 25,000 updates, was still 0.17 off). Each case REQUIREs
// that the start pairs (s0, pi*(s0)) (Sarsa) or (s0, pi~(s0)) (local Q) are among the compared
// ones. The checks:
//   - values: |m - q| <= b + t s / sqrt(R) for j = progress, collision, m the across-run mean,
//     s the sample standard deviation, q = Q*_j (Sarsa) or Q~_j (local Q);
//   - local Q, optimism: m(sum_j Q_j(s,a)) >= Q*(s,a) - (K b + t s / sqrt(R)) at every compared
//     pair, and m(sum_j Q_j(s0, pi~(s0))) >= V*(s0) - (K b + t s / sqrt(R)) (exact margin 0.171);
//   - local Sarsa, on-policy: m(sum_j Q_j(s,a)) <= Q*(s,a) + b_up + t s / sqrt(R). Sarsa's sum is
//     an estimate of the value of the policy it follows, which no policy can make exceed Q*;
//     b_up allows for an upward bias (bootstrapping on the greedy, i.e. maximal, estimate);
//   - greedy action at s0 (as convergence_test.cpp): for each other compared action a with
//     reference gap g_a = (sum at the expected action) - (sum at a) > 2 K b, REQUIRE
//     g_a - 2 K b >= t se(D_a) and CHECK mean D_a > 0, D_a the per-run difference of the learned
//     sums. Local Q on tiny: pi~(s0) = (1,1) beats (0,0) by only 0.0006 and (1,0) by 0.027 in
//     sum_j Q~_j, below 2 K b = 0.1, so those two are not resolved (the learned greedy action at
//     s0 was (0,0) in 28-29 of 30 calibration runs: Q_c(s0,(1,1)) about 0.006 low flips a gap
//     of 0.0006); the other six actions are checked. Local Sarsa's non-greedy actions at s0 are not
//     compared (too few updates), so there is no greedy check for it (its greedy action at s0
//     was pi*(s0) in 30 of 30 runs of each calibration seed and length).
//
// Statistical argument (docs/learners.md, "Bands"). R = 30 runs (runs 0..29 of root seed
// kRootSeed = 2003). t s / sqrt(R) covers the sampling error of m: for approximately normal
// per-run estimates (m - E m) / (s / sqrt(R)) is Student-t with 29 degrees of freedom and
// P(|T_29| > 10) = 6.6e-11 (learn_support.hpp). b (and b_up) are stated accuracy claims for the
// bias E m - q of the compared entries after N steps, calibrated on the other root seeds 12345
// and 777 (R = 30, the same N, options and visit filter) as about 3 times the largest deviation
// seen there, which itself includes sampling noise (`QDECOMP_RACETRACK_CALIBRATION=1
// qdecomp_tests "[.racetrack-calibration]"` and "[.racetrack-calibration-slow]"):
//   tiny, local Q, N = 1e6, c = 1e4: max |m - Q~_j| 0.0062 (12345), 0.0076 (777) -> b = 0.025;
//   tiny, local Sarsa, N = 2e6, c = 300: max |m - Q*_j| 0.0838, 0.0832 -> b = 0.25; max of
//     m(sum) - Q* -0.0011, -0.0015 (never above Q*) -> b_up = 0.01 (about 7 times the closest
//     approach);
//   tiny, local Sarsa, N = 2e7, c = 1000 [slow]: max |m - Q*_j| 0.0295, 0.0359 -> b = 0.1; max of
//     m(sum) - Q* -0.0006, -0.0002 -> b_up = 0.01;
//   small, local Q, N = 4e6, c = 1e4 [slow]: max |m - Q~_j| 0.0062, 0.0085 -> b = 0.025.
// Each case REQUIREs that its number of checks M satisfies M * 6.6e-11 < 1e-6 (on tiny M is at
// most 3,897: 1,296 pairs times 2 values and 1 sum, 1 start sum, 8 greedy; the cases make 13 to
// about 420), so by the union bound a correct implementation (bias within b) fails a case with
// probability below 1e-6, and the two fast cases together below 5.2e-7. The greedy check fails
// with the same t tail, as in convergence_test.cpp.
//
// Not passing trivially (checked by swapping, on the test's root seed 2003):
//   - local Q, references swapped (Q*_j for Q~_j): 31 checks fail, e.g. the collision
//     component at (s0,(-1,-1)): mean -0.9425 vs Q*_c -1.2560 (band 0.038), and at (s0,(1,1))
//     Q~_c - Q*_c = 0.163 against a band of about 0.035;
//   - local Sarsa, long runs, references swapped: fails at (s0,(1,1)) j = collision (mean
//     -0.2919, Q~_c -0.0994, band 0.139);
//   - local Sarsa, fast: its component band (b = 0.25) is wider than |Q*_c - Q~_c| = 0.163 at
//     (s0,(1,1)), so swapping the references alone passes; what rejects a learner converging
//     to Q~_j is the on-policy sum check: local Q's tables fed to the Sarsa checks fail 20-25
//     of them (e.g. sum_j Q_j at (0,2,0,0,-1) (0,0): 17.696 vs Q* 17.305 + 0.01 + t se), and
//     fed to the long-run Sarsa checks 3 of 4.
//
// Findings.
//   - Local Q converges fast at gamma = 1, standing still included: on tiny Q_c(s, (0,0)) at
//     rest is exactly 0 in every run (an update at rest bootstraps on max_a Q_c(s,a) = 0), the
//     largest deviation over the compared entries is below 0.013 after 1e6 steps (root 2003:
//     0.0125), below 0.009 on small after 4e6.
//   - Local Sarsa converges slowly: after 2e6 steps its Q_c(s0,(1,1)) is still about 0.08
//     below Q*_c, after 2e7 steps 0.03. The learned value is accurate for the behaviour
//     (evaluated exactly, root 12345, N = 3e6: learned -0.316, the epsilon-greedy behaviour's
//     exact value -0.316, its greedy policy's -0.306): the greedy policy still differs from
//     pi* on about 95 of the 144 states (mostly rarely visited ones), and those choices cost
//     collisions (the greedy policy's total at s0 is 0.04 below V*).
//     On small() the deviation at the start pair was 0.165 after 2e7 steps (R = 10), more
//     than |Q*_c - Q~_c| = 0.074 there, so local Sarsa is not tested on small().
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "learn/learn_support.hpp"
#include "qdecomp/learn/racetrack_simulator.hpp"
#include "qdecomp/learn/runner.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/mdp/scalar.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/worlds/racetrack.hpp"

using namespace qdecomp;
using learn::Exploration;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::LearnResult;
using learn::method_name;
using learn::racetrack_learning_simulator;
using learn::run_seeds;
using learn::RunSeedsOptions;
using learn::Simulator;
using learn::StepSize;
using qdecomp::testing::seed_stats;
using qdecomp::testing::SeedStats;

namespace {

constexpr std::uint64_t kRootSeed = 2003;
constexpr std::int64_t kMaxEpisodeSteps = 50;
constexpr int kComponents = 2;  // progress, collision

/// The references of one track: the doubles nearest the exact (or certified) values.
struct References {
  int S = 0, A = kRacetrackActions;
  std::vector<int> starts;
  std::vector<int> pi_star, pi_tilde;
  std::vector<double> q_star;     ///< Q*(s,a), [s*A + a]
  std::vector<double> v_star;     ///< V*(s)
  std::vector<double> q_star_j;   ///< Q*_j(s,a) = Q_j^{pi*}(s,a), [(j*S + s)*A + a]
  std::vector<double> q_tilde_j;  ///< Q~_j(s,a), same layout
  double qs(int s, int a) const { return q_star[static_cast<std::size_t>(s) * A + a]; }
  double qsj(int j, int s, int a) const {
    return q_star_j[(static_cast<std::size_t>(j) * S + s) * A + a];
  }
  double qtj(int j, int s, int a) const {
    return q_tilde_j[(static_cast<std::size_t>(j) * S + s) * A + a];
  }
  double qt_sum(int s, int a) const {
    double x = 0;
    for (int j = 0; j < kComponents; ++j) x += qtj(j, s, a);
    return x;
  }
};

double to_d(double x) {
  return x;
}
double to_d(const Rational& x) {
  return to_double_nearest(x);
}

/// Rational models: exact references. Double models: certified bounds, which must be far below
/// the bands (they are below 1e-12 on small()).
template <class Scalar>
References make_references(const RacetrackWorld& world, const DecomposedMdp<Scalar>& model) {
  constexpr bool exact = ScalarTraits<Scalar>::is_exact;
  const auto star = optimal_components(model);
  const auto tilde = selfish_components(model, {}, &star.total);
  References r;
  r.S = model.num_states();
  for (const auto& st : world.start_states()) r.starts.push_back(world.encode(st));
  INFO("optimal: " << star.certificate.message);
  REQUIRE(star.certificate.accuracy == (exact ? Accuracy::exact : Accuracy::certified_bound));
  REQUIRE(star.certificate.bound <= 1e-9);
  for (const auto& c : tilde.selfish) {
    INFO("selfish: " << c.certificate.message);
    REQUIRE(c.certificate.accuracy == (exact ? Accuracy::exact : Accuracy::certified_bound));
    REQUIRE(c.certificate.bound <= 1e-9);
  }
  r.pi_star = star.total.policy;
  r.pi_tilde = tilde.policy;
  r.q_star.resize(static_cast<std::size_t>(r.S) * r.A);
  r.v_star.resize(r.S);
  r.q_star_j.resize(static_cast<std::size_t>(kComponents) * r.S * r.A);
  r.q_tilde_j.resize(r.q_star_j.size());
  for (int s = 0; s < r.S; ++s) {
    r.v_star[s] = to_d(star.total.v[s]);
    for (int a = 0; a < r.A; ++a) {
      r.q_star[static_cast<std::size_t>(s) * r.A + a] = to_d(star.total.Q(s, a));
      for (int j = 0; j < kComponents; ++j) {
        const std::size_t i = (static_cast<std::size_t>(j) * r.S + s) * r.A + a;
        r.q_star_j[i] = to_d(star.components.Q(j, s, a));
        r.q_tilde_j[i] = to_d(tilde.selfish[j].Q(s, a));
      }
    }
    // Q*_j must not depend on which optimal policy is meant: every exactly tied optimal action
    // has the chosen action's Q*_j (then every optimal policy has the same Q*_j, by the
    // identity in solvers/components.hpp). In double the solver certifies this itself
    // (distinct_candidate_states == 0 below).
    if constexpr (exact)
      if (!model.is_terminal(s))
        for (int a : star.total.tied[s])
          for (int j = 0; j < kComponents; ++j) {
            INFO("s=" << world.state_name(s) << " tied a=" << a << " j=" << j);
            REQUIRE(star.components.Q(j, s, a) == star.components.Q(j, s, r.pi_star[s]));
          }
  }
  if constexpr (!exact) REQUIRE(star.distinct_candidate_states == 0);
  return r;
}

/// tiny(): exact rational solvers (146 states); small(): the certified double solvers.
References make_references(const RacetrackWorld& world) {
  if (world.num_nonterminal_states() <= 400) return make_references(world, racetrack_mdp(world));
  return make_references(world, racetrack_mdp_double(world));
}

struct Config {
  LearnMethod method;
  double glie_c;            ///< epsilon = c / (c + n(s))
  int runs;                 ///< R
  std::int64_t steps;       ///< N per run
  std::int64_t min_visits;  ///< a pair is compared iff n(s,a) >= this in every run
  double bias;              ///< b: per component, both sides (calibrated, see the header)
  /// local Sarsa only: b_up, the upward allowance of sum_j Q_j over Q* (one-sided, see the
  /// header).
  double bias_up = 0;
};

/// Which fixed point the checks compare with: Q*_j (local Sarsa) or Q~_j (local Q).
enum class Target { optimal, selfish };
Target target_of(LearnMethod m) {
  return m == LearnMethod::local_sarsa ? Target::optimal : Target::selfish;
}

LearnerOptions<double> learner_options(const References& refs, const Config& c) {
  LearnerOptions<double> o;
  o.method = c.method;
  o.step_size = StepSize<double>::visit_count(1.0, 0.7);  // alpha = n(s,a)^-0.7
  o.exploration = Exploration<double>::glie(c.glie_c);
  o.max_episode_steps = kMaxEpisodeSteps;
  o.truncation_bootstraps = true;
  o.start_states = refs.starts;
  return o;
}

std::vector<LearnResult<double>> learn(const Simulator<double>& sim, const References& refs,
                                       const Config& c, std::uint64_t root) {
  RunSeedsOptions ro;
  ro.runs = c.runs;
  ro.steps = c.steps;
  ro.threads = 2;
  return run_seeds(sim, learner_options(refs, c), root, ro);
}

bool well_visited(const std::vector<LearnResult<double>>& res, int s, int a, std::int64_t m) {
  for (const auto& r : res)
    if (r.visits[static_cast<std::size_t>(s) * r.num_actions + a] < m) return false;
  return true;
}

/// One comparison: its description, whether it holds, and its size (for calibration: the
/// deviation it tests, `excess` > 0 iff it fails).
struct Verdict {
  std::string what;
  bool require = false;  ///< a precondition (REQUIRE) rather than a check
  double excess = 0;     ///< lhs - allowed; the comparison holds iff excess <= 0
  double deviation = 0;  ///< the raw deviation the allowance covers (for calibration)
  enum Kind { coverage, value, sum_up, optimism, greedy_margin, greedy } kind = value;
};

/// All comparisons of results `res` with the fixed point `target`, allowances b and b_up.
std::vector<Verdict> judge(const RacetrackWorld& world, const References& refs,
                           const std::vector<LearnResult<double>>& res, Target target,
                           std::int64_t min_visits, double b, double b_up) {
  std::vector<Verdict> out;
  const double t = testing::t_quantile(static_cast<int>(res.size()));
  const bool star = target == Target::optimal;
  auto name = [&](int s, int a) {
    return world.state_name(s) + " a=" + RacetrackWorld::action_name(a);
  };
  auto num = [](double x) {
    std::ostringstream os;
    os.precision(6);
    os << x;
    return os.str();
  };
  std::vector<char> checked(static_cast<std::size_t>(refs.S) * refs.A, 0);
  for (int s0 : refs.starts) {
    const int expect = star ? refs.pi_star[s0] : refs.pi_tilde[s0];
    Verdict v;
    v.kind = Verdict::coverage;
    v.require = true;
    v.what = "start pair " + name(s0, expect) + " visited >= " + std::to_string(min_visits) +
             " times in every run";
    v.excess = well_visited(res, s0, expect, min_visits) ? -1 : 1;
    out.push_back(v);
  }
  for (int s = 0; s < refs.S; ++s) {
    if (refs.pi_star[s] < 0) continue;  // terminal
    for (int a = 0; a < refs.A; ++a) {
      if (!well_visited(res, s, a, min_visits)) continue;
      checked[static_cast<std::size_t>(s) * refs.A + a] = 1;
      for (int j = 0; j < kComponents; ++j) {
        const auto st = seed_stats(res, [&](const LearnResult<double>& r) { return r.Q(j, s, a); });
        const double ref = star ? refs.qsj(j, s, a) : refs.qtj(j, s, a);
        const double w = b + t * st.se();
        Verdict v;
        v.deviation = std::abs(st.mean - ref);
        v.excess = v.deviation - w;
        v.what = name(s, a) + " j=" + std::to_string(j) + ": |mean " + num(st.mean) + " - " +
                 (star ? "Q*_j " : "Q~_j ") + num(ref) + "| <= b + t se = " + num(w);
        out.push_back(v);
      }
      const auto st =
          seed_stats(res, [&](const LearnResult<double>& r) { return r.total_q(s, a); });
      const double q = refs.qs(s, a);
      Verdict v;
      if (star) {
        // On-policy: sum_j Q_j estimates the value of the behaviour, which is <= Q*.
        v.kind = Verdict::sum_up;
        v.deviation = st.mean - q;
        v.excess = st.mean - (q + b_up + t * st.se());
        v.what =
            name(s, a) + ": sum_j Q_j mean " + num(st.mean) + " <= Q* " + num(q) + " + b_up + t se";
      } else {
        // Optimism (Section 3.3): sum_j Q~_j(s,a) >= Q*(s,a); K bias allowances.
        v.kind = Verdict::optimism;
        v.deviation = q - st.mean;
        v.excess = q - kComponents * b - t * st.se() - st.mean;
        v.what =
            name(s, a) + ": sum_j Q_j mean " + num(st.mean) + " >= Q* " + num(q) + " - K b - t se";
      }
      out.push_back(v);
    }
  }
  for (int s0 : refs.starts) {
    const int expect = star ? refs.pi_star[s0] : refs.pi_tilde[s0];
    if (!star) {
      // Optimism at the start: sum_j Q~_j(s0, pi~(s0)) >= V*(s0).
      const auto st =
          seed_stats(res, [&](const LearnResult<double>& r) { return r.total_q(s0, expect); });
      Verdict v;
      v.kind = Verdict::optimism;
      v.deviation = refs.v_star[s0] - st.mean;
      v.excess = refs.v_star[s0] - kComponents * b - t * st.se() - st.mean;
      v.what = "start " + name(s0, expect) + ": sum_j Q_j mean " + num(st.mean) + " >= V*(s0) " +
               num(refs.v_star[s0]) + " - K b - t se";
      out.push_back(v);
    }
    if (!checked[static_cast<std::size_t>(s0) * refs.A + expect]) continue;
    for (int a = 0; a < refs.A; ++a) {
      if (a == expect || !checked[static_cast<std::size_t>(s0) * refs.A + a]) continue;
      // As convergence_test.cpp: if the value claims hold, E D_a >= gap_a - 2 K b, D_a the
      // per-seed difference of the arbitrated sums (expected action minus a).
      const double gap = star ? refs.qs(s0, expect) - refs.qs(s0, a)
                              : refs.qt_sum(s0, expect) - refs.qt_sum(s0, a);
      const double margin = gap - 2.0 * kComponents * b;
      if (margin <= 0) continue;  // the reference gap is too small to be resolved with b
      const auto d = seed_stats(res, [&](const LearnResult<double>& r) {
        return r.total_q(s0, expect) - r.total_q(s0, a);
      });
      Verdict m;
      m.kind = Verdict::greedy_margin;
      m.require = true;
      m.excess = t * d.se() - margin;
      m.what = "greedy at " + world.state_name(s0) + ": margin gap - 2 K b = " + num(margin) +
               " over " + RacetrackWorld::action_name(a) + " >= t se(D) = " + num(t * d.se());
      out.push_back(m);
      Verdict g;
      g.kind = Verdict::greedy;
      g.excess = d.mean > 0 ? -d.mean : 1;
      g.deviation = gap - d.mean;
      g.what = "greedy at " + world.state_name(s0) + ": mean D = " + num(d.mean) + " > 0 for " +
               RacetrackWorld::action_name(expect) + " over " + RacetrackWorld::action_name(a) +
               " (gap " + num(gap) + ")";
      out.push_back(g);
    }
  }
  return out;
}

/// The test: every comparison of one learner's runs (root seed kRootSeed) with its fixed point.
void check_case(const RacetrackOptions& o, const Config& c) {
  const RacetrackWorld world(o);
  const References refs = make_references(world);
  const Simulator<double> sim = racetrack_learning_simulator(world);
  const auto res = learn(sim, refs, c, kRootSeed);
  const auto verdicts =
      judge(world, refs, res, target_of(c.method), c.min_visits, c.bias, c.bias_up);
  INFO(method_name(c.method) << ": root seed " << kRootSeed << ", runs " << c.runs << ", steps "
                             << c.steps << ", GLIE c " << c.glie_c << ", b " << c.bias << ", b_up "
                             << c.bias_up << ", min visits " << c.min_visits);
  long checks = 0;
  for (const auto& v : verdicts) {
    INFO(v.what << " (excess " << v.excess << ")");
    if (v.require) {
      REQUIRE(v.excess <= 0);
    } else {
      CHECK(v.excess <= 0);
      ++checks;
    }
  }
  INFO(checks << " checks");
  REQUIRE(checks > 0);
  REQUIRE(checks * testing::t_tail(c.runs) < 1e-6);
}

/// Calibration (not a test): the largest deviations on root seed `root`, and whether the
/// comparisons with the configured allowances hold, and reject the other fixed point (swapped
/// references) and the other learner's tables.
void calibrate_case(const char* track, const RacetrackOptions& o, const Config& c,
                    const Config& other_learner, std::uint64_t root) {
  const RacetrackWorld world(o);
  const References refs = make_references(world);
  const Simulator<double> sim = racetrack_learning_simulator(world);
  const auto res = learn(sim, refs, c, root);
  const Target own = target_of(c.method);
  const Target other = own == Target::optimal ? Target::selfish : Target::optimal;
  const auto v0 = judge(world, refs, res, own, c.min_visits, 0, 0);
  double max_value = 0, max_sum = -1e300;
  std::string at_value, at_sum;
  int values = 0;
  for (const auto& v : v0) {
    if (v.kind == Verdict::value) {
      ++values;
      if (v.deviation > max_value) max_value = v.deviation, at_value = v.what;
    }
    if ((v.kind == Verdict::sum_up || v.kind == Verdict::optimism) && v.deviation > max_sum)
      max_sum = v.deviation, at_sum = v.what;
  }
  const double b = c.bias, b_up = c.bias_up;  // the configured allowances
  auto failures = [&](const std::vector<Verdict>& vs) {
    int n = 0;
    double worst = -1e300;
    std::string at;
    for (const auto& v : vs) {
      if (v.excess > 0) ++n;
      if (!v.require && v.excess > worst) worst = v.excess, at = v.what;
    }
    return std::to_string(n) + " of " + std::to_string(vs.size()) + " fail (largest excess " +
           std::to_string(worst) + ": " + at + ")";
  };
  std::ostringstream os;
  os << "== " << track << " " << method_name(c.method) << " root " << root << " R " << c.runs
     << " N " << c.steps << " c " << c.glie_c << " min visits " << c.min_visits << ": " << values
     << " value entries\n   max |mean - ref| " << max_value << " at " << at_value
     << "\n   max one-sided sum deviation " << max_sum << " at " << at_sum << "\n   with b = " << b
     << ", b_up = " << b_up << ": own "
     << failures(judge(world, refs, res, own, c.min_visits, b, b_up)) << "\n   swapped references: "
     << failures(judge(world, refs, res, other, c.min_visits, b, b_up));
  const auto res2 = learn(sim, refs, other_learner, root);
  os << "\n   the other learner's tables (" << method_name(other_learner.method)
     << ", its own options): " << failures(judge(world, refs, res2, own, c.min_visits, b, b_up));
  for (int s0 : refs.starts) {
    const int expect = own == Target::optimal ? refs.pi_star[s0] : refs.pi_tilde[s0];
    int ok = 0;
    for (const auto& r : res) ok += r.greedy[s0] == expect;
    os << "\n   greedy at " << world.state_name(s0) << " = " << RacetrackWorld::action_name(expect)
       << " in " << ok << " of " << res.size() << " runs";
  }
  std::cout << os.str() << std::endl;
}

bool calibration_requested() {
  return std::getenv("QDECOMP_RACETRACK_CALIBRATION") != nullptr;
}

// ---- configurations (calibration numbers in the header) ----
const Config kTinyLocalQ{LearnMethod::local_q, 1e4, 30, 1000000, 3000, 0.025};
const Config kTinyLocalSarsa{LearnMethod::local_sarsa, 300, 30, 2000000, 3000, 0.25, 0.01};
const Config kTinyLocalSarsaLong{LearnMethod::local_sarsa, 1000, 30, 20000000, 200000, 0.1, 0.01};
const Config kSmallLocalQ{LearnMethod::local_q, 1e4, 30, 4000000, 3000, 0.025};
/// Only for calibration (the other learner's tables on small()): local Sarsa is not tested on
/// small() (see the header).
const Config kSmallLocalSarsa{LearnMethod::local_sarsa, 300, 30, 2000000, 3000, 0, 0};

}  // namespace

TEST_CASE("racetrack convergence: tiny track local Q -> Q~_j", "[learn][convergence][racetrack]") {
  check_case(RacetrackOptions::tiny(), kTinyLocalQ);
}

TEST_CASE("racetrack convergence: tiny track local Sarsa -> Q*_j",
          "[learn][convergence][racetrack]") {
  check_case(RacetrackOptions::tiny(), kTinyLocalSarsa);
}

TEST_CASE("racetrack convergence: tiny track local Sarsa -> Q*_j (long runs)",
          "[learn][convergence][racetrack][slow]") {
  check_case(RacetrackOptions::tiny(), kTinyLocalSarsaLong);
}

TEST_CASE("racetrack convergence: small track local Q -> Q~_j",
          "[learn][convergence][racetrack][slow]") {
  check_case(RacetrackOptions::small(), kSmallLocalQ);
}

// Not tests: the calibration runs behind the bias allowances (other root seeds), printed. Hidden
// test cases still run under an exclusion-only filter such as ctest's "~[slow]", so they do
// nothing unless QDECOMP_RACETRACK_CALIBRATION is set:
//   QDECOMP_RACETRACK_CALIBRATION=1 qdecomp_tests "[.racetrack-calibration]"       (~15 s CPU)
//   QDECOMP_RACETRACK_CALIBRATION=1 qdecomp_tests "[.racetrack-calibration-slow]"  (minutes)
TEST_CASE("racetrack convergence: calibration", "[.racetrack-calibration]") {
  if (!calibration_requested()) return;
  for (std::uint64_t root : {12345, 777}) {
    calibrate_case("tiny", RacetrackOptions::tiny(), kTinyLocalQ, kTinyLocalSarsa, root);
    calibrate_case("tiny", RacetrackOptions::tiny(), kTinyLocalSarsa, kTinyLocalQ, root);
  }
}

TEST_CASE("racetrack convergence: calibration of the slow cases", "[.racetrack-calibration-slow]") {
  if (!calibration_requested()) return;
  for (std::uint64_t root : {12345, 777}) {
    calibrate_case("tiny", RacetrackOptions::tiny(), kTinyLocalSarsaLong, kTinyLocalQ, root);
    calibrate_case("small", RacetrackOptions::small(), kSmallLocalQ, kSmallLocalSarsa, root);
  }
}

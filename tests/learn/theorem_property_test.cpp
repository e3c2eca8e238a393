// The paper's theorems as properties over generated models (issue 27, section 5): for each
// small decomposed MDP drawn by testing::gen_theorem_model (terminal states, unavailable
// actions, K = 2..3) that passes a power filter decided on its exact references before any
// learner runs,
//   - local Sarsa's tables lie inside their bands around Q*_j (Theorem 2),
//   - local Q's inside theirs around Q~_j (Theorem 1, the selfish fixed point of eq. 3),
//   - local Q's summed tables are optimistic: sum_j Q_j >= Q* (Section 3.3),
//   - global Sarsa and global Q inside their bands around Q*,
//   - local Sarsa is global Sarsa (Section 3.2.1): in lockstep from one seed, sum_j Q_j of
//     local Sarsa equals the global table within the rounding bound of
//     testing::sarsa_lockstep at every step.
//
// Learners: alpha = n(s,a)^-0.7 and GLIE epsilon = c / (c + n(s)) (the theorems' conditions),
// c = 1000 for the Q-learners (off-policy: more exploration only helps) and c = 300 for the
// Sarsa learners (on-policy: they evaluate the exploring policy, so exploration is bias);
// episodes from a uniform non-terminal state, truncated every 20 steps with bootstrapping
// (which leaves every fixed point unchanged); N = 200,000 steps; R = 30 runs (runs 0..29 of
// root seed 2003).
//
// Power filter (on the exact rational references, before learning; a model that fails it is
// discarded, RC_PRE; about 1 model in 3 passes: "[.theorem-filter]"):
//   - pi* is unique and its action gap min_s (Q*(s, best) - Q*(s, second)) over the states
//     with two or more actions is at least kMinActionGap: Sarsa's greedy policy has to settle
//     on pi* for its tables to approach Q*_j = Q_j^{pi*};
//   - mixing: in the chain of the uniformly random policy, restarted from a uniform
//     non-terminal state at termination and with probability 1/20 per step (the truncation),
//     every non-terminal state has stationary mass >= kMinVisitShare / S;
//   - distinguishability: some available (s, a, j) has |Q~_j(s,a) - Q*_j(s,a)| >=
//     kMinSeparation, so that the model separates Theorem 1 from Theorem 2: local Q, within
//     its band of Q~_j, is then outside its band of Q*_j (the case "the references swapped
//     fail" checks that the swapped checks fail).
// Which entries are checked: the pairs every run updated at least kMinLateUpdates times in
// its second half, and at least 1/kMaxEarlyToLate as often as in its first (TheoremRuns::
// current). This leaves out entries the learner stopped updating: an action that was greedy
// early (tens of thousands of updates) and is tried only by exploration afterwards keeps its
// early value for millions of steps under a visit-count step size (measured: a Sarsa entry
// 0.53 from Q*_j after 2e5 steps and still 0.40 after 2e6). Decided on visit counts only.
//
// Statistical argument (docs/learners.md, "Bands"). Each check is |m - q| <= b + t s/sqrt(R)
// (one-sided for the optimism: m >= Q* - (K b + t s/sqrt(R))), m and s the mean and sample sd
// over the R = 30 runs, t = 10: P(|T_29| > 10) = 6.6e-11 for approximately normal per-run
// estimates. b (per learner, kBias*) is the stated accuracy claim for the finite-time bias of
// every checked entry after N steps on every model the filter admits; it was calibrated on
// RapidCheck seeds other than ctest's (the hidden case "[.theorem-calibration]", seeds 777 and
// 12345, 150 admitted models each, R = 100) as 3 times the largest |m - q| over every checked
// entry there (local Q 0.0217, global Q 0.0312, local Sarsa 0.0676, global Sarsa 0.109; the
// Sarsa learners' tail is the heavier: seed 777 alone gave 0.057 and 0.058; docs/testing.md). A
// case makes at most 4 * 3 * 3 * 2 + 3 * 12 = 108 checks (S <= 4, A <= 3, K <= 3), so a correct
// implementation whose bias is within b fails a case with probability below 108 * 6.6e-11 = 7.2e-9,
// and ctest's 25 cases with probability below 1.8e-7. The long run (QDECOMP_THEOREM_CASES=1000)
// fails falsely with probability below 7.2e-6.
#include <rapidcheck.h>
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <string>

#include "learn/learn_support.hpp"
#include "qdecomp/learn/runner.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/solvers/components.hpp"
#include "support/random_models.hpp"

using namespace qdecomp;
using learn::Exploration;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::LearnResult;
using learn::run_seeds;
using learn::RunSeedsOptions;
using learn::Simulator;
using learn::StepSize;
using qdecomp::testing::band;
using qdecomp::testing::seed_stats;

namespace {

constexpr double kBiasLocalQ = 0.065, kBiasGlobalQ = 0.095;
constexpr double kBiasLocalSarsa = 0.2, kBiasGlobalSarsa = 0.33;
constexpr double kMinActionGap = 0.15;
constexpr double kMinVisitShare = 0.1;
constexpr double kMinSeparation = 0.3;
constexpr std::uint64_t kRootSeed = 2003;
constexpr std::int64_t kSteps = 200000;
constexpr int kRuns = 30;
constexpr int kCtestCases = 25;
constexpr std::int64_t kMinLateUpdates = 50;
constexpr int kMaxEarlyToLate = 8;
constexpr double kGlieQ = 1000, kGlieSarsa = 300;

LearnerOptions<double> theorem_options(LearnMethod m) {
  LearnerOptions<double> o;
  o.method = m;
  o.step_size = StepSize<double>::visit_count(1.0, 0.7);
  o.exploration = Exploration<double>::glie(learn::is_sarsa(m) ? kGlieSarsa : kGlieQ);
  o.max_episode_steps = 20;
  return o;
}

/// The model's exact references, in double (nearest), and the filter's three quantities.
struct TheoremReferences {
  int S = 0, A = 0, K = 0;
  std::vector<char> available;            // [s * A + a], non-terminal s only
  std::vector<double> q_star;             // Q*(s,a)
  std::vector<double> q_star_j, q_tilde;  // [(j * S + s) * A + a]
  bool unique_optimum = false;
  double action_gap = 0;   // min over states with >= 2 actions
  double visit_share = 0;  // min_s S * mu(s), mu the restart chain's stationary law
  double separation = 0;   // max |Q~_j - Q*_j|
  std::size_t at(int j, int s, int a) const {
    return (static_cast<std::size_t>(j) * S + s) * A + a;
  }
};

TheoremReferences theorem_references(const DecomposedMdp<Rational>& exact) {
  TheoremReferences r;
  r.S = exact.num_states(), r.A = exact.num_actions(), r.K = exact.num_components();
  const int S = r.S, A = r.A, K = r.K;
  const auto star = optimal_components(exact);
  const auto tilde = selfish_components(exact);
  r.unique_optimum = star.total.policy_certified_optimal;
  r.available.assign(static_cast<std::size_t>(S) * A, 0);
  r.q_star.assign(static_cast<std::size_t>(S) * A, 0);
  r.q_star_j.assign(static_cast<std::size_t>(K) * S * A, 0);
  r.q_tilde = r.q_star_j;
  r.action_gap = 1e300;
  for (int s = 0; s < S; ++s) {
    if (exact.is_terminal(s)) continue;
    std::vector<Rational> values;
    for (int a : exact.available_actions(s)) {
      r.available[s * A + a] = 1;
      r.q_star[s * A + a] = to_double_nearest(star.total.Q(s, a));
      values.push_back(star.total.Q(s, a));
      for (int j = 0; j < K; ++j) {
        r.q_star_j[r.at(j, s, a)] = to_double_nearest(star.components.Q(j, s, a));
        r.q_tilde[r.at(j, s, a)] = to_double_nearest(tilde.selfish[j].Q(s, a));
        r.separation =
            std::max(r.separation,
                     to_double_nearest(abs(star.components.Q(j, s, a) - tilde.selfish[j].Q(s, a))));
      }
    }
    if (values.size() >= 2) {
      std::sort(values.begin(), values.end(), std::greater<>());
      r.action_gap = std::min(r.action_gap, to_double_nearest(values[0] - values[1]));
    }
  }
  // Stationary law of the uniformly random policy's chain with restarts (power iteration: the
  // restart probability >= 1/20 per step makes it a contraction by 19/20 in total variation).
  std::vector<int> starts;
  for (int s = 0; s < S; ++s)
    if (!exact.is_terminal(s)) starts.push_back(s);
  const auto mdp = exact.convert<double>();
  std::vector<double> mu(S, 0.0), next(S);
  for (int s : starts) mu[s] = 1.0 / starts.size();
  for (int it = 0; it < 2000; ++it) {
    std::fill(next.begin(), next.end(), 0.0);
    for (int s = 0; s < S; ++s) {
      double restart = mu[s];
      if (!mdp.is_terminal(s)) {
        restart = mu[s] / 20;
        const auto acts = mdp.available_actions(s);
        for (int a : acts)
          for (auto e = mdp.row_begin(mdp.pair(s, a)); e < mdp.row_end(mdp.pair(s, a)); ++e)
            next[mdp.next_state(e)] +=
                mu[s] * (19.0 / 20) * mdp.probability(e) / static_cast<double>(acts.size());
      }
      for (int t : starts) next[t] += restart / starts.size();
    }
    mu.swap(next);
  }
  r.visit_share = 1e300;
  for (int s : starts) r.visit_share = std::min(r.visit_share, mu[s] * starts.size());
  return r;
}

/// The model's references if the power filter admits it (the file comment); a discard
/// (RC_PRE) otherwise.
TheoremReferences admitted(const DecomposedMdp<Rational>& exact) {
  auto ref = theorem_references(exact);
  RC_PRE(ref.unique_optimum);
  RC_PRE(ref.action_gap >= kMinActionGap);
  RC_PRE(ref.visit_share >= kMinVisitShare);
  RC_PRE(ref.separation >= kMinSeparation);
  return ref;
}

bool calibrating() {
  const char* v = std::getenv("QDECOMP_THEOREM_CALIBRATION");
  return v && std::string(v) == "1";
}

/// Runs `property` on `cases` models (QDECOMP_THEOREM_CASES overrides it: the long run),
/// with RapidCheck's configured seed (RC_PARAMS), reporting like rc::prop.
template <class Property>
void prop_cases(const std::string& description, int cases, Property&& property) {
  SECTION(description) {
    rc::detail::TestParams params = rc::detail::configuration().testParams;
    params.maxSuccess = cases;
    params.maxDiscardRatio = 100;  // the filter admits about 1 model in 5
    if (const char* v = std::getenv("QDECOMP_THEOREM_CASES")) params.maxSuccess = std::atoi(v);
    rc::detail::TestMetadata metadata;
    metadata.id = metadata.description = description;
    const auto result =
        rc::detail::checkTestable(std::forward<Property>(property), metadata, params);
    std::ostringstream message;
    rc::detail::printResultMessage(result, message);
    if (result.template is<rc::detail::SuccessResult>()) {
      std::cout << "- " << description << "\n" << message.str() << "\n";
      SUCCEED();
    } else {
      INFO(message.str() << "\n");
      FAIL();
    }
  }
}

struct Checks {
  int failed = 0, made = 0, skipped = 0;  // skipped: pairs not current
  double worst_bias = 0;                  // largest |m - q| (calibration)
  std::int64_t worst_visits = 0;          // the fewest updates of that entry in a run
  std::string worst_entry;
  std::string first;
  void expect(bool ok, const std::string& what) {
    ++made;
    if (!ok && failed++ == 0) first = what;
  }
};

/// R runs of one learner, each in two halves of N/2 steps (Learner::run continues, so the
/// results are those of one run of N steps), with the visit counts at half time.
struct TheoremRuns {
  std::vector<LearnResult<double>> results;
  std::vector<std::vector<std::int64_t>> half_visits;  // n(s,a) after N/2 steps, per run
  /// Whether (s, a) is current: in every run it was updated at least kMinLateUpdates times in
  /// the second half, and at least half as often as in the first. An entry the learner stopped
  /// updating is not (for example the Sarsa entry of an action that was greedy early on, with
  /// tens of thousands of updates, and is tried only by exploration afterwards: its visit-count
  /// step size is then so small that it keeps its early value for millions of steps).
  bool current(int s, int a) const {
    const int A = results.front().num_actions;
    for (std::size_t r = 0; r < results.size(); ++r) {
      const std::int64_t early = half_visits[r][s * A + a];
      const std::int64_t late = results[r].visits[s * A + a] - early;
      if (late < kMinLateUpdates || kMaxEarlyToLate * late < early) return false;
    }
    return true;
  }
};

TheoremRuns learn_runs(const Simulator<double>& sim, LearnMethod m, int runs) {
  TheoremRuns out;
  out.results.resize(runs);
  out.half_visits.resize(runs);
  learn::run_jobs(static_cast<std::size_t>(runs), 2,
                  [&](std::size_t i, const std::function<bool()>&) {
                    learn::Learner<double> learner(sim, theorem_options(m), kRootSeed, i);
                    learner.run(kSteps / 2);
                    out.half_visits[i] = learner.result().visits;
                    learner.run(kSteps - kSteps / 2);
                    out.results[i] = learner.result();
                  });
  return out;
}

/// The band checks of one learner's runs against `reference` (per entry), and for local Q the
/// optimism against Q*.
void check_learner(const TheoremReferences& ref, LearnMethod m, const TheoremRuns& runs,
                   bool swapped, Checks& c) {
  const auto& res = runs.results;
  const int S = ref.S, A = ref.A, K = ref.K;
  const bool local = learn::is_local(m);
  const bool selfish = (m == LearnMethod::local_q) != swapped;
  const double b = m == LearnMethod::local_q       ? kBiasLocalQ
                   : m == LearnMethod::global_q    ? kBiasGlobalQ
                   : m == LearnMethod::local_sarsa ? kBiasLocalSarsa
                                                   : kBiasGlobalSarsa;
  for (int s = 0; s < S; ++s)
    for (int a = 0; a < A; ++a) {
      if (!ref.available[s * A + a]) continue;
      if (!runs.current(s, a)) {
        ++c.skipped;
        continue;
      }
      for (int t = 0; t < (local ? K : 1); ++t) {
        const double q = !local    ? ref.q_star[s * A + a]
                         : selfish ? ref.q_tilde[ref.at(t, s, a)]
                                   : ref.q_star_j[ref.at(t, s, a)];
        const auto st = seed_stats(res, [&](const LearnResult<double>& x) { return x.Q(t, s, a); });
        if (std::abs(st.mean - q) > c.worst_bias) {
          c.worst_bias = std::abs(st.mean - q);
          c.worst_visits = res[0].visits[s * A + a];
          for (const auto& x : res) c.worst_visits = std::min(c.worst_visits, x.visits[s * A + a]);
          c.worst_entry = "(" + std::to_string(s) + ", " + std::to_string(a) + ")";
        }
        c.expect(std::abs(st.mean - q) <= band(st, b),
                 std::string(learn::method_name(m)) + " table " + std::to_string(t) + " at (" +
                     std::to_string(s) + ", " + std::to_string(a) + "): mean " +
                     std::to_string(st.mean) + ", reference " + std::to_string(q) + ", band " +
                     std::to_string(band(st, b)));
      }
      if (m == LearnMethod::local_q) {
        const double q = ref.q_star[s * A + a];
        const auto st =
            seed_stats(res, [&](const LearnResult<double>& x) { return x.total_q(s, a); });
        c.expect(st.mean >= q - band(st, K * b),
                 "local-q optimism at (" + std::to_string(s) + ", " + std::to_string(a) +
                     "): mean of sum_j Q_j " + std::to_string(st.mean) + " < Q* " +
                     std::to_string(q) + " - band");
      }
    }
}

}  // namespace

TEST_CASE(
    "theorems over generated models: local Sarsa -> Q*_j, local Q -> Q~_j, optimism, "
    "local Sarsa = global Sarsa",
    "[learn][property][heavy]") {
  prop_cases("the learners inside their bands", kCtestCases, [] {
    const auto exact = *qdecomp::testing::gen_theorem_model();
    const auto ref = admitted(exact);
    RC_CLASSIFY(ref.K == 3, "K = 3");
    bool terminals = false, unavailable = false;
    for (int s = 0; s < exact.num_states(); ++s) {
      terminals = terminals || exact.is_terminal(s);
      unavailable = unavailable ||
                    (!exact.is_terminal(s) && exact.available_actions(s).size() <
                                                  static_cast<std::size_t>(exact.num_actions()));
    }
    RC_CLASSIFY(terminals, "terminal states");
    RC_CLASSIFY(unavailable, "unavailable actions");
    const auto mdp = exact.convert<double>();
    Simulator<double> sim(mdp);
    Checks c;
    for (LearnMethod m : {LearnMethod::local_sarsa, LearnMethod::local_q, LearnMethod::global_sarsa,
                          LearnMethod::global_q}) {
      const int before = c.made;
      check_learner(ref, m, learn_runs(sim, m, kRuns), false, c);
      // no pass over zero judged entries: every learner keeps updating its greedy pairs
      RC_ASSERT(c.made > before);
    }
    RC_LOG() << c.made << " checks\n";
    if (c.failed)
      RC_FAIL(std::to_string(c.failed) + " of " + std::to_string(c.made) +
              " checks outside their bands; first: " + c.first);
    const auto lockstep = qdecomp::testing::sarsa_lockstep(
        mdp, sim, theorem_options(LearnMethod::local_sarsa), kRootSeed, kSteps);
    RC_ASSERT(lockstep.actions_agree);
    RC_ASSERT(lockstep.ok);
    RC_CLASSIFY(lockstep.diverged, "local and global Sarsa diverged at a near tie");
  });
}

// Power: with the references swapped (local Q against Q*_j, local Sarsa against Q~_j) the same
// checks fail on every admitted model, which the distinguishability filter is for.
TEST_CASE("theorems over generated models: the references swapped fail",
          "[learn][property][heavy]") {
  prop_cases("local learners against the other reference", 5, [] {
    const auto exact = *qdecomp::testing::gen_theorem_model();
    const auto ref = admitted(exact);
    const auto mdp = exact.convert<double>();
    Simulator<double> sim(mdp);
    Checks q, sarsa;
    check_learner(ref, LearnMethod::local_q, learn_runs(sim, LearnMethod::local_q, kRuns), true, q);
    check_learner(ref, LearnMethod::local_sarsa, learn_runs(sim, LearnMethod::local_sarsa, kRuns),
                  true, sarsa);
    RC_ASSERT(q.failed + sarsa.failed > 0);
  });
}

// The calibration of the kBias* (hidden; docs/testing.md): R = 100 runs per learner on admitted
// models, printing the largest |mean - reference| of each model. Run with
//   QDECOMP_THEOREM_CALIBRATION=1 QDECOMP_THEOREM_CASES=300 RC_PARAMS="seed=777" \
//     build/tests/qdecomp_tests "[.theorem-calibration]"
TEST_CASE("theorems over generated models: bias calibration", "[.theorem-calibration]") {
  if (!calibrating()) return;
  prop_cases("calibration", 300, [] {
    const auto exact = *qdecomp::testing::gen_theorem_model();
    const auto ref = admitted(exact);
    const auto mdp = exact.convert<double>();
    Simulator<double> sim(mdp);
    for (LearnMethod m : {LearnMethod::local_sarsa, LearnMethod::local_q, LearnMethod::global_sarsa,
                          LearnMethod::global_q}) {
      Checks c;
      check_learner(ref, m, learn_runs(sim, m, 100), false, c);
      if (const char* dir = std::getenv("QDECOMP_THEOREM_DUMP"); dir && c.worst_bias > 0.15)
        write_model_file(std::string(dir) + "/" + learn::method_name(m) + "-" +
                             std::to_string(c.worst_bias) + ".qdm",
                         exact);
      std::cerr << "calibration " << learn::method_name(m) << " " << c.worst_bias << " S " << ref.S
                << " A " << ref.A << " K " << ref.K << " gap " << ref.action_gap << " share "
                << ref.visit_share << " gamma " << mdp.gamma() << " at " << c.worst_entry
                << " visits >= " << c.worst_visits << " checks " << c.made << " pairs skipped "
                << c.skipped << "\n";
    }
  });
}

// How often the filter admits a generated model (hidden; docs/testing.md): run with
//   build/tests/qdecomp_tests "[.theorem-filter]"
TEST_CASE("theorems over generated models: the filter's admission rate", "[.theorem-filter]") {
  int total = 0, unique = 0, gap = 0, share = 0, separation = 0, all = 0;
  rc::detail::TestParams params = rc::detail::configuration().testParams;
  params.maxSuccess = 2000;
  rc::detail::TestMetadata metadata;
  rc::detail::checkTestable(
      [&] {
        const auto ref = theorem_references(*qdecomp::testing::gen_theorem_model());
        ++total;
        unique += ref.unique_optimum;
        gap += ref.action_gap >= kMinActionGap;
        share += ref.visit_share >= kMinVisitShare;
        separation += ref.separation >= kMinSeparation;
        all += ref.unique_optimum && ref.action_gap >= kMinActionGap &&
               ref.visit_share >= kMinVisitShare && ref.separation >= kMinSeparation;
      },
      metadata, params);
  std::cout << total << " models: unique pi* " << unique << ", action gap " << gap
            << ", visit share " << share << ", separation " << separation << ", all " << all
            << "\n";
}

#pragma once
/// \file
/// The four tabular learners of the paper (Section 3), with the Q-decomposition arbitrator.
///
///   local Q      (eq. 2)  Q_j(s,a) <- (1 - alpha) Q_j(s,a) + alpha [r_j + gamma max_a' Q_j(s',a')]
///   local Sarsa  (eq. 5)  Q_j(s,a) <- (1 - alpha) Q_j(s,a) + alpha [r_j + gamma Q_j(s',a')],
///                         a' the action the arbitrator executes next
///   global Q              Q(s,a) <- (1 - alpha) Q(s,a) + alpha [r + gamma max_a' Q(s',a')]
///   global Sarsa (eq. 6)  Q(s,a) <- (1 - alpha) Q(s,a) + alpha [r + gamma Q(s',a')]
/// with r = sum_j r_j. Local learners own K tables (one per subagent j, fed r_j only); global
/// learners own one table fed r. The max runs over the actions available at s'. The update is
/// computed as Q + alpha (target - Q), equal to the paper's form in exact arithmetic.
///
/// Arbitration (Section 1). At state s the arbitrator draws one 53-bit word k from the
/// exploration stream and explores iff k / 2^53 < epsilon (decided exactly, also for rational
/// epsilon); exploring, it takes actions(s)[uniform_below(|actions(s)|)] (a second word), else
/// arbitrate(): argmax_a sum_j Q_j(s,a) over the available actions with the tie rule
/// "lowest-index" (src/mdp/arbitrator.hpp; global learners: argmax_a Q(s,a)). It then tells
/// every subagent the executed action: the local Sarsa subagents bootstrap on it.
///
/// One step (transition) of the loop, state s, action a already chosen:
///   1. e = simulator.sample((s,a), environment stream); s' = next(e); rewards r_j(e);
///   2. terminal = s' is terminal; truncated = not terminal and the episode has reached
///      max_episode_steps (when > 0);
///   3. Sarsa: if s' is not terminal (and not a truncation that does not bootstrap), a' is
///      chosen at s' now, with the Q-values before this update;
///   4. n(s,a) += 1; alpha = step_size.at(n(s,a), episodes, steps); every table is updated with
///      bootstrap 0 at terminal states (and at truncations when truncation_bootstraps is
///      false), otherwise through s' (Q: max; Sarsa: Q(s', a'));
///   5. Q-learning: if the episode continues, a' is chosen at s' with the updated values;
///   6. the observer (if any) sees the StepRecord; on termination or truncation a new episode
///      starts from a start state (environment stream) with a fresh decision.
/// A continuing task (no terminal states, max_episode_steps = 0) is one endless episode.
///
/// Randomness: for (root_seed, run), the environment stream is derive_stream(root_seed, run,
/// Purpose::kEnvironment) (start states and transitions) and the exploration stream
/// derive_stream(root_seed, run, Purpose::kExploration) (explore-or-not, random action), so a
/// run is determined by (root_seed, run, options, model) whatever thread executes it.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "qdecomp/learn/schedule.hpp"
#include "qdecomp/learn/simulator.hpp"
#include "qdecomp/mdp/arbitrator.hpp"
#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/scalar.hpp"
#include "qdecomp/random/rng.hpp"

namespace qdecomp::learn {

enum class LearnMethod { local_q, local_sarsa, global_q, global_sarsa };

/// "local-q", "local-sarsa", "global-q", "global-sarsa".
const char* method_name(LearnMethod m);
/// Inverse of method_name; throws InputError naming the unknown method.
LearnMethod parse_method(std::string_view name);
inline bool is_local(LearnMethod m) {
  return m == LearnMethod::local_q || m == LearnMethod::local_sarsa;
}
inline bool is_sarsa(LearnMethod m) {
  return m == LearnMethod::local_sarsa || m == LearnMethod::global_sarsa;
}

template <class Scalar>
struct LearnerOptions {
  LearnMethod method = LearnMethod::local_sarsa;
  /// alpha; default visit_count(c = 1, omega = 1), the sample average (Robbins-Monro).
  StepSize<Scalar> step_size = StepSize<Scalar>::visit_count();
  /// epsilon; default glie(c = 1): epsilon = 1 / (1 + n(s)).
  Exploration<Scalar> exploration = Exploration<Scalar>::glie();
  /// Initial value of every entry of every subagent's table Q_j. A global learner's table
  /// starts at K * initial_q, the sum of the subagents' initial values, so that all four
  /// learners start from the same total estimate.
  Scalar initial_q{0};
  /// Time limit per episode in steps; 0 = none.
  std::int64_t max_episode_steps = 0;
  /// A time-limit truncation is not a terminal state: by default the last update bootstraps
  /// through s' (true); false treats it as terminal (bootstrap 0).
  bool truncation_bootstraps = true;
  /// States episodes start from, drawn uniformly; empty = every non-terminal state.
  std::vector<int> start_states;

  /// Checks the options alone; throws InputError naming the field ("LearnerOptions.<field>").
  void validate() const {
    step_size.validate("LearnerOptions.step_size");
    exploration.validate("LearnerOptions.exploration");
    if constexpr (!ScalarTraits<Scalar>::is_exact)
      if (!std::isfinite(initial_q)) throw InputError("LearnerOptions.initial_q: not finite");
    if (!(max_episode_steps >= 0))
      throw InputError("LearnerOptions.max_episode_steps: " + std::to_string(max_episode_steps) +
                       " must be >= 0 (0 = no limit)");
    switch (method) {
      case LearnMethod::local_q:
      case LearnMethod::local_sarsa:
      case LearnMethod::global_q:
      case LearnMethod::global_sarsa:
        break;
      default:
        throw InputError("LearnerOptions.method: unknown method");
    }
  }
  /// Also checks start_states against a model (in range, not terminal).
  void validate(const Simulator<Scalar>& sim) const {
    validate();
    for (std::size_t i = 0; i < start_states.size(); ++i) {
      const int s = start_states[i];
      const std::string where = "LearnerOptions.start_states[" + std::to_string(i) + "]: state ";
      if (s < 0 || s >= sim.num_states())
        throw InputError(where + std::to_string(s) + " out of range [0, " +
                         std::to_string(sim.num_states()) + ")");
      if (sim.is_terminal(s)) throw InputError(where + std::to_string(s) + " is terminal");
    }
  }
};

/// What the observer sees after each step (spans are valid during the call only).
template <class Scalar>
struct StepRecord {
  std::int64_t step;     ///< 0-based index of this step in the run
  std::int64_t episode;  ///< 0-based episode index
  int state, action, next_state;
  /// The action chosen at next_state (executed next if the episode continues; for Sarsa at a
  /// truncation, the action bootstrapped on); -1 when none was chosen.
  int next_action;
  bool explored;  ///< `action` was a random exploration action
  bool terminal, truncated;
  std::span<const Scalar> rewards;   ///< r_0..r_{K-1} of this transition
  Scalar alpha;                      ///< step size of this update
  std::span<const Scalar> q_before;  ///< table t's Q(state, action) before, t = 0..T-1
  std::span<const Scalar> q_after;   ///< and after the update
};

/// A snapshot of a learner: its tables, counts and greedy policy.
template <class Scalar>
struct LearnResult {
  LearnMethod method{};
  std::uint64_t root_seed = 0, run = 0;
  std::int64_t steps = 0, episodes = 0;
  int num_states = 0, num_actions = 0, num_tables = 0;  ///< tables: K (local) or 1 (global)
  std::vector<Scalar> q;             ///< q[(s * num_tables + t) * num_actions + a]
  std::vector<std::int64_t> visits;  ///< n(s,a) = updates of (s,a), [s * A + a]
  std::vector<int> greedy;           ///< arbitrated greedy action, -1 at terminals

  const Scalar& Q(int t, int s, int a) const {
    return q[(static_cast<std::size_t>(s) * num_tables + t) * num_actions + a];
  }
  /// sum_t Q_t(s, a), summed t = 0..T-1 (the arbitrator's sum).
  Scalar total_q(int s, int a) const {
    Scalar x(0);
    for (int t = 0; t < num_tables; ++t) x += Q(t, s, a);
    return x;
  }
};

/// FNV-1a 64 of a result's tables and counts (bit patterns for double, canonical text for
/// rationals): equal hashes for bitwise equal tables.
std::uint64_t hash_result(const LearnResult<double>& r);
std::uint64_t hash_result(const LearnResult<Rational>& r);

/// Observer that does nothing (compiled away).
struct NoObserver {
  template <class R>
  void operator()(const R&) const {}
};

template <class Scalar>
class Learner {
 public:
  using Index = std::int64_t;

  /// The simulator must outlive the learner. Validates the options (InputError).
  Learner(const Simulator<Scalar>& sim, LearnerOptions<Scalar> options, std::uint64_t root_seed,
          std::uint64_t run = 0)
      : sim_(&sim),
        opt_(std::move(options)),
        root_seed_(root_seed),
        run_(run),
        env_(derive_stream(root_seed, run, Purpose::kEnvironment)),
        explore_(derive_stream(root_seed, run, Purpose::kExploration)) {
    opt_.validate(sim);
    S_ = sim.num_states();
    A_ = sim.num_actions();
    K_ = sim.num_components();
    T_ = is_local(opt_.method) ? K_ : 1;
    if (opt_.start_states.empty()) opt_.start_states = sim.default_start_states();
    // visit-count step sizes c / n^omega with omega != 1 cost a std::pow per step: tabulate
    // them for small n with the very same expression (same values, bit for bit).
    if constexpr (!ScalarTraits<Scalar>::is_exact) {
      if (opt_.step_size.kind == StepSize<Scalar>::Kind::visit_count &&
          opt_.step_size.omega != 1.0) {
        alpha_table_.resize(kAlphaTable);
        for (std::int64_t n = 1; n < kAlphaTable; ++n) alpha_table_[n] = opt_.step_size.at(n, 0, 0);
      }
    }
    const Scalar init = is_local(opt_.method) ? opt_.initial_q : Scalar(opt_.initial_q * K_);
    q_.assign(static_cast<std::size_t>(S_) * T_ * A_, init);
    counts_.assign(static_cast<std::size_t>(S_) * (A_ + 1), 0);
    rows_.assign(T_, nullptr);
    before_.assign(T_, Scalar(0));
    after_.assign(T_, Scalar(0));
    boot_.assign(T_, Scalar(0));
    gamma_ = sim.gamma();
  }

  const LearnerOptions<Scalar>& options() const { return opt_; }

 private:
  static constexpr std::int64_t kAlphaTable = 1 << 16;
  std::vector<Scalar> alpha_table_;  ///< tabulated visit-count step sizes (double, omega != 1)
  Scalar step_size(std::int64_t n) const {
    if (!alpha_table_.empty() && n < kAlphaTable) return alpha_table_[n];
    return opt_.step_size.at(n, episodes_, steps_);
  }

 public:
  const Simulator<Scalar>& simulator() const { return *sim_; }
  int num_tables() const { return T_; }
  std::int64_t steps() const { return steps_; }
  std::int64_t episodes() const { return episodes_; }
  const Scalar& Q(int t, int s, int a) const { return q_[index(s, t, a)]; }
  Scalar total_q(int s, int a) const {
    Scalar x(0);
    for (int t = 0; t < T_; ++t) x += Q(t, s, a);
    return x;
  }
  std::int64_t visits(int s, int a) const { return counts_[visit_index(s, a)]; }
  /// The greedy arbitrated action at s (lowest-index ties), -1 at terminal states.
  int greedy_action(int s) const {
    if (sim_->is_terminal(s)) return -1;
    return greedy(s);
  }

  /// Runs `steps` more transitions (continuing the current episode, if any).
  void run(std::int64_t steps) { run(steps, NoObserver{}); }
  /// Same, calling observer(const StepRecord<Scalar>&) after every step.
  template <class Observer>
  void run(std::int64_t steps, Observer&& observer) {
    if (!(steps >= 0)) throw InputError("Learner::run: steps " + std::to_string(steps) + " < 0");
    switch (opt_.method) {
      case LearnMethod::local_q:
      case LearnMethod::global_q:
        loop<false>(steps, observer);
        break;
      case LearnMethod::local_sarsa:
      case LearnMethod::global_sarsa:
        loop<true>(steps, observer);
        break;
    }
  }

  /// Runs until `episodes` more episodes have ended (by termination or truncation; the
  /// current episode, if one is under way, is the first of them). With no terminal states and
  /// no step limit an episode never ends: then `max_steps` (> 0) caps the transitions, else
  /// InputError.
  void run_episodes(std::int64_t episodes, std::int64_t max_steps = 0) {
    run_episodes(episodes, NoObserver{}, max_steps);
  }
  template <class Observer>
  void run_episodes(std::int64_t episodes, Observer&& observer, std::int64_t max_steps = 0) {
    if (!(episodes >= 0))
      throw InputError("Learner::run_episodes: episodes " + std::to_string(episodes) + " < 0");
    if (!(max_steps >= 0))
      throw InputError("Learner::run_episodes: max_steps " + std::to_string(max_steps) + " < 0");
    if (max_steps == 0 && !sim_->has_terminal_states() && opt_.max_episode_steps == 0)
      throw InputError(
          "Learner::run_episodes: the model has no terminal state and max_episode_steps is 0, "
          "so episodes never end (give max_steps)");
    if (episodes == 0) return;
    const std::int64_t count = max_steps > 0 ? max_steps : INT64_MAX;
    const std::int64_t stop = episodes_ + episodes;
    switch (opt_.method) {
      case LearnMethod::local_q:
      case LearnMethod::global_q:
        loop<false>(count, observer, stop);
        break;
      case LearnMethod::local_sarsa:
      case LearnMethod::global_sarsa:
        loop<true>(count, observer, stop);
        break;
    }
  }

  LearnResult<Scalar> result() const {
    LearnResult<Scalar> r;
    r.method = opt_.method;
    r.root_seed = root_seed_;
    r.run = run_;
    r.steps = steps_;
    r.episodes = episodes_;
    r.num_states = S_;
    r.num_actions = A_;
    r.num_tables = T_;
    r.q = q_;
    r.visits.resize(static_cast<std::size_t>(S_) * A_);
    for (int s = 0; s < S_; ++s)
      for (int a = 0; a < A_; ++a) r.visits[static_cast<std::size_t>(s) * A_ + a] = visits(s, a);
    r.greedy.resize(S_);
    for (int s = 0; s < S_; ++s) r.greedy[s] = greedy_action(s);
    return r;
  }

 private:
  /// A double learner's value left the range of double (|x| > kMaxDoubleMagnitude, or NaN):
  /// no number computed from here on would mean anything, so the run stops. An InputError,
  /// because the model's rewards (with gamma) are what makes the values this large.
  [[noreturn]] void overflow(int s, int a, int t, double x) const {
    throw InputError("learned values overflow double arithmetic at step " + std::to_string(steps_) +
                     " (table " + std::to_string(t) + ", state " + std::to_string(s) + ", action " +
                     std::to_string(a) + ": " + ScalarTraits<double>::format(x) +
                     ", the limit is 1.07e+301): rescale the model's rewards");
  }
  /// counts_ per state: [n(s) decisions, n(s,0), ..., n(s,A-1)] (one cache line or two).
  std::size_t visit_index(int s, int a) const {
    return static_cast<std::size_t>(s) * (A_ + 1) + 1 + a;
  }
  std::size_t index(int s, int t, int a) const {
    return (static_cast<std::size_t>(s) * T_ + t) * A_ + a;
  }

  int greedy(int s) const {
    const Scalar* base = &q_[index(s, 0, 0)];
    for (int t = 0; t < T_; ++t) rows_[t] = base + static_cast<std::size_t>(t) * A_;
    return arbitrate<Scalar>(std::span<const Scalar* const>(rows_), sim_->actions(s));
  }

  /// Whether the draw k (k / 2^53 = uniform01) is below epsilon, exactly.
  static bool below(std::uint64_t k, const Scalar& eps) {
    if constexpr (ScalarTraits<Scalar>::is_exact)
      return k < Simulator<Scalar>::scaled_ceiling(eps);
    else
      return static_cast<double>(k) * 0x1p-53 < eps;
  }

  /// The arbitrator's decision at non-terminal s (epsilon-greedy; see the file comment).
  int choose(int s, bool& explored) {
    const std::int64_t n = counts_[static_cast<std::size_t>(s) * (A_ + 1)]++;
    const std::uint64_t k = explore_() >> 11;
    if (below(k, opt_.exploration.at(n, episodes_, steps_))) {
      explored = true;
      const auto& acts = sim_->actions(s);
      return acts[static_cast<std::size_t>(uniform_below(explore_, acts.size()))];
    }
    explored = false;
    return greedy(s);
  }

  /// `count` transitions, or fewer: stops once episodes_ reaches stop_episode (-1: never).
  template <bool Sarsa, class Observer>
  void loop(std::int64_t count, Observer& observer, std::int64_t stop_episode = -1) {
    constexpr bool kObserve = !std::is_same_v<std::decay_t<Observer>, NoObserver>;
    const Simulator<Scalar>& sim = *sim_;
    const bool local = is_local(opt_.method);
    const int T = T_, A = A_, K = K_;
    const std::int64_t limit = opt_.max_episode_steps;
    for (std::int64_t i = 0; i < count; ++i) {
      if (need_start_) {
        s_ = Simulator<Scalar>::sample_start(opt_.start_states, env_);
        a_ = choose(s_, explored_);
        episode_steps_ = 0;
        need_start_ = false;
      }
      const int s = s_, a = a_;
      const Index p = sim.pair(s, a);
      const Index e = sim.sample(p, env_);
      const int s2 = sim.next_state(e);
      const Scalar* r = sim.rewards(e);
      ++episode_steps_;
      const bool terminal = sim.next_is_terminal(e);
      const bool truncated = !terminal && limit > 0 && episode_steps_ >= limit;
      const bool bootstrap = !terminal && (!truncated || opt_.truncation_bootstraps);
      int a2 = -1;
      bool explored2 = false;
      if constexpr (Sarsa)
        if (bootstrap) a2 = choose(s2, explored2);
      const std::int64_t n = ++counts_[visit_index(s, a)];
      const Scalar alpha = step_size(n);
      Scalar* row = &q_[index(s, 0, a)];  // table t at row[t * A]
      // Bootstraps first (they may read the entry being updated: s' = s).
      if (bootstrap) {
        const Scalar* next = &q_[index(s2, 0, 0)];
        for (int t = 0; t < T; ++t) {
          const Scalar* qt = next + static_cast<std::size_t>(t) * A;
          if constexpr (Sarsa) {
            boot_[t] = qt[a2];
          } else {
            const auto& acts = sim.actions(s2);
            Scalar m = qt[acts[0]];
            for (std::size_t i2 = 1; i2 < acts.size(); ++i2)
              if (qt[acts[i2]] > m) m = qt[acts[i2]];
            boot_[t] = m;
          }
        }
      }
      for (int t = 0; t < T; ++t) {
        Scalar& x = row[static_cast<std::size_t>(t) * A];
        if constexpr (kObserve) before_[t] = x;
        const Scalar& rt = local ? r[t] : r[K];
        if (bootstrap)
          x += alpha * (rt + gamma_ * boot_[t] - x);
        else
          x += alpha * (rt - x);
        if constexpr (!ScalarTraits<Scalar>::is_exact)
          if (!(std::abs(x) <= kMaxDoubleMagnitude)) overflow(s, a, t, x);
        if constexpr (kObserve) after_[t] = x;
      }
      if constexpr (!Sarsa)
        if (!terminal && !truncated) a2 = choose(s2, explored2);
      if constexpr (kObserve) {
        StepRecord<Scalar> rec{steps_,
                               episodes_,
                               s,
                               a,
                               s2,
                               a2,
                               explored_,
                               terminal,
                               truncated,
                               std::span<const Scalar>(r, static_cast<std::size_t>(K)),
                               alpha,
                               std::span<const Scalar>(before_),
                               std::span<const Scalar>(after_)};
        observer(rec);
      }
      ++steps_;
      if (terminal || truncated) {
        ++episodes_;
        need_start_ = true;
        if (episodes_ == stop_episode) return;
      } else {
        s_ = s2;
        a_ = a2;
        explored_ = explored2;
      }
    }
  }

  const Simulator<Scalar>* sim_;
  LearnerOptions<Scalar> opt_;
  std::uint64_t root_seed_, run_;
  Rng env_, explore_;
  int S_ = 0, A_ = 0, K_ = 0, T_ = 0;
  Scalar gamma_{0};
  std::vector<Scalar> q_;
  std::vector<std::int64_t> counts_;
  mutable std::vector<const Scalar*> rows_;
  std::vector<Scalar> before_, after_, boot_;
  std::int64_t steps_ = 0, episodes_ = 0, episode_steps_ = 0;
  bool need_start_ = true, explored_ = false;
  int s_ = -1, a_ = -1;
};

}  // namespace qdecomp::learn

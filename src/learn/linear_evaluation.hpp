#pragma once
/// \file
/// Linear Sarsa(0) evaluation of a fixed policy (issue 27, section 3): the learner whose limit
/// is the projected TD fixed point of solvers/td_fixed_point.hpp. Per component j, with
/// features phi(s, a) in R^F,
///   theta_j += alpha_t (r_j + gamma phi(s', a')^T theta_j - phi(s, a)^T theta_j) phi(s, a),
/// a ~ pi(.|s) and a' ~ pi(.|s') (bootstrap 0 when s' is terminal), in episodes that start
/// from a uniform start state and run until termination; alpha_t = alpha0 / (1 + t /
/// decay)^omega with t the steps so far (Robbins-Monro for omega in (0.5, 1]). The pairs are
/// then sampled in proportion to the expected visits per episode, the `visits` weighting, so
/// theta_j converges to the solution of A theta_j = b_j with that D (Tsitsiklis & Van Roy 1997).
///
/// Randomness: the environment stream derive_stream(root, run, kEnvironment) draws the start
/// states and transitions, the exploration stream (kExploration) the actions, each action
/// with one uniform01 against the cumulative probabilities of pi(.|s) in its stored order.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "qdecomp/learn/simulator.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/policy.hpp"
#include "qdecomp/random/rng.hpp"

namespace qdecomp::learn {

struct LinearEvaluationOptions {
  double alpha0 = 0.1;            ///< in (0, 1]
  double decay = 1000;            ///< steps, > 0
  double omega = 0.7;             ///< in (0.5, 1]
  std::vector<int> start_states;  ///< uniform; empty = every non-terminal state
  void validate() const {
    if (!(alpha0 > 0 && alpha0 <= 1))
      throw InputError("LinearEvaluationOptions.alpha0: " + std::to_string(alpha0) +
                       " not in (0, 1]");
    if (!(decay > 0))
      throw InputError("LinearEvaluationOptions.decay: " + std::to_string(decay) + " must be > 0");
    if (!(omega > 0.5 && omega <= 1))
      throw InputError("LinearEvaluationOptions.omega: " + std::to_string(omega) +
                       " not in (0.5, 1] (Robbins-Monro)");
  }
};

class LinearSarsaEvaluation {
 public:
  /// features: phi(s, a) at [(s * A + a) * F + f] (the layout of solvers' FeatureMatrix); the
  /// simulator, policy and features must outlive the learner.
  LinearSarsaEvaluation(const Simulator<double>& sim, const Policy<double>& policy,
                        const std::vector<double>& features, int num_features,
                        LinearEvaluationOptions options, std::uint64_t root_seed,
                        std::uint64_t run = 0)
      : sim_(&sim),
        pi_(&policy),
        phi_(&features),
        F_(num_features),
        opt_(std::move(options)),
        env_(derive_stream(root_seed, run, Purpose::kEnvironment)),
        explore_(derive_stream(root_seed, run, Purpose::kExploration)) {
    opt_.validate();
    if (F_ < 1) throw InputError("LinearSarsaEvaluation: no features");
    if (static_cast<std::int64_t>(features.size()) !=
        static_cast<std::int64_t>(sim.num_states()) * sim.num_actions() * F_)
      throw InputError("LinearSarsaEvaluation: feature matrix of the wrong size");
    if (policy.num_states() != sim.num_states())
      throw InputError("LinearSarsaEvaluation: policy of the wrong size");
    if (opt_.start_states.empty()) opt_.start_states = sim.default_start_states();
    K_ = sim.num_components();
    theta_.assign(static_cast<std::size_t>(K_) * F_, 0.0);
  }

  /// theta_j at [j * F + f].
  const std::vector<double>& theta() const { return theta_; }
  std::int64_t steps() const { return steps_; }
  std::int64_t episodes() const { return episodes_; }

  void run(std::int64_t steps) {
    const double gamma = sim_->gamma();
    const int A = sim_->num_actions();
    for (std::int64_t i = 0; i < steps; ++i) {
      if (s_ < 0) {
        s_ = Simulator<double>::sample_start(opt_.start_states, env_);
        a_ = draw_action(s_);
      }
      const auto e = sim_->sample(static_cast<std::int64_t>(s_) * A + a_, env_);
      const int s2 = sim_->next_state(e);
      const bool terminal = sim_->next_is_terminal(e);
      const int a2 = terminal ? -1 : draw_action(s2);
      const double alpha =
          opt_.alpha0 / std::pow(1.0 + static_cast<double>(steps_) / opt_.decay, opt_.omega);
      const double* x = feature_row(s_, a_);
      const double* y = terminal ? nullptr : feature_row(s2, a2);
      const double* r = sim_->rewards(e);
      for (int j = 0; j < K_; ++j) {
        double* th = &theta_[static_cast<std::size_t>(j) * F_];
        double qx = 0, qy = 0;
        for (int f = 0; f < F_; ++f) qx += x[f] * th[f];
        if (y)
          for (int f = 0; f < F_; ++f) qy += y[f] * th[f];
        const double delta = r[j] + gamma * qy - qx;
        for (int f = 0; f < F_; ++f) th[f] += alpha * delta * x[f];
      }
      ++steps_;
      if (terminal) {
        ++episodes_;
        s_ = -1;
      } else {
        s_ = s2;
        a_ = a2;
      }
    }
  }

 private:
  const double* feature_row(int s, int a) const {
    return phi_->data() + (static_cast<std::size_t>(s) * sim_->num_actions() + a) * F_;
  }
  int draw_action(int s) {
    const auto b = pi_->offset[s], e = pi_->offset[s + 1];
    if (e == b) throw InputError("LinearSarsaEvaluation: no action at state " + std::to_string(s));
    const double u = uniform01(explore_);
    double acc = 0;
    for (auto k = b; k < e; ++k) {
      acc += pi_->probability[k];
      if (u < acc) return pi_->action[k];
    }
    return pi_->action[e - 1];
  }

  const Simulator<double>* sim_;
  const Policy<double>* pi_;
  const std::vector<double>* phi_;
  int F_ = 0, K_ = 0;
  LinearEvaluationOptions opt_;
  Rng env_, explore_;
  std::vector<double> theta_;
  std::int64_t steps_ = 0, episodes_ = 0;
  int s_ = -1, a_ = -1;
};

}  // namespace qdecomp::learn

#pragma once
// RapidCheck generators of small well-formed decomposed MDPs, valid by construction, exact
// rational, shrinking towards fewer states/actions/components and simpler numbers.
#include <rapidcheck.h>

#include <string>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/policy.hpp"

namespace qdecomp::testing {

struct ModelShape {
  int states;     // non-terminal
  int terminals;  // terminal states (indices after the non-terminal ones)
  int actions;
  int components;
};

/// gamma: a rational in (0, 1) with small denominator, or exactly 1 when `allow_gamma_one`
/// (then every non-terminal state gets a direct route to a terminal with one action, so a
/// proper policy exists).
inline rc::Gen<DecomposedMdp<Rational>> gen_model(bool allow_gamma_one = false,
                                                  int max_states = 5) {
  return rc::gen::exec([=] {
    const int S = *rc::gen::inRange(1, max_states + 1);
    const int T = *rc::gen::inRange(allow_gamma_one ? 1 : 0, 3);
    const int A = *rc::gen::inRange(1, 4);
    const int K = *rc::gen::inRange(1, 4);
    Rational gamma;
    const bool one = allow_gamma_one && *rc::gen::arbitrary<bool>();
    if (one) {
      gamma = 1;
    } else {
      const int den = *rc::gen::inRange(2, 11);
      const int num = *rc::gen::inRange(1, den);
      gamma = Rational(num, den);
    }
    std::vector<std::string> names;
    for (int j = 0; j < K; ++j) names.push_back("c" + std::to_string(j));
    DecomposedMdpBuilder<Rational> b(S + T, A, names);
    b.set_gamma(gamma);
    for (int t = 0; t < T; ++t) b.set_terminal(S + t);
    for (int s = 0; s < S; ++s)
      for (int a = 0; a < A; ++a) {
        const int n_total = S + T;
        const int support = *rc::gen::inRange(1, std::min(3, n_total) + 1);
        std::vector<int> next =
            *rc::gen::unique<std::vector<int>>(support, rc::gen::inRange(0, n_total));
        if (one && a == 0) next = {S};  // a direct route to a terminal state
        std::vector<int> weight;
        int total = 0;
        for (std::size_t i = 0; i < next.size(); ++i) {
          weight.push_back(*rc::gen::inRange(1, 6));
          total += weight.back();
        }
        for (std::size_t i = 0; i < next.size(); ++i) {
          std::vector<Rational> r;
          for (int j = 0; j < K; ++j)
            r.push_back(Rational(*rc::gen::inRange(-6, 7), *rc::gen::inRange(1, 4)));
          b.add_transition(s, a, next[i], Rational(weight[i], total), std::span<const Rational>(r));
        }
      }
    return b.build();
  });
}

/// gamma = 1, for comparisons with the enumeration of every policy (policy_enumeration.hpp):
/// 1..4 non-terminal states, 0..1 terminal, 1..2 actions all available, one or two successors
/// with weights 1..3, each transition's reward drawn uniformly from `values`. `components` is
/// 1 (the reward itself) or 2: (r, 0), or, in half the models ("split"), (r + x, -x) with x
/// drawn from `split_values`, so that the components are non-zero where their sum is 0.
inline rc::Gen<DecomposedMdp<Rational>> gen_total_reward_model(std::vector<Rational> values,
                                                               int components,
                                                               std::vector<Rational> split_values) {
  return rc::gen::exec([values, components, split_values] {
    const int S = *rc::gen::inRange(1, 5), T = *rc::gen::inRange(0, 2), A = *rc::gen::inRange(1, 3);
    const bool split = components == 2 && *rc::gen::arbitrary<bool>();
    DecomposedMdpBuilder<Rational> b(
        S + T, A,
        components == 1 ? std::vector<std::string>{"r"} : std::vector<std::string>{"c0", "c1"});
    b.set_gamma(Rational(1));
    for (int t = 0; t < T; ++t) b.set_terminal(S + t);
    for (int s = 0; s < S; ++s)
      for (int a = 0; a < A; ++a) {
        const int support = *rc::gen::inRange(1, std::min(2, S + T) + 1);
        const auto next = *rc::gen::unique<std::vector<int>>(support, rc::gen::inRange(0, S + T));
        std::vector<int> w;
        int total = 0;
        for (std::size_t i = 0; i < next.size(); ++i)
          total += w.emplace_back(*rc::gen::inRange(1, 4));
        for (std::size_t i = 0; i < next.size(); ++i) {
          Rational r = values[*rc::gen::inRange<std::size_t>(0, values.size())];
          Rational p(w[i], total);
          p.canonicalize();
          if (components == 1) {
            b.add_transition(s, a, next[i], p, {r});
          } else {
            Rational x =
                split ? split_values[*rc::gen::inRange<std::size_t>(0, split_values.size())] : 0;
            b.add_transition(s, a, next[i], p, {r + x, -x});
          }
        }
      }
    return b.build();
  });
}

/// The models of the learner-theorem properties (tests/learn/theorem_property_test.cpp):
/// 2..4 non-terminal states, 0..2 terminal states, 2..3 actions, K = 2..3 components, gamma
/// 1/2 or 2/3; every action but 0 is unavailable at a state with probability 1/4; each
/// available pair has 1..3 distinct successors (terminal states included) with integer weights
/// 1..5, and each transition reward component is a multiple of 1/4 in [-1, 1]. The size is
/// fixed at 100 (rc::gen::inRange scales its range with RapidCheck's size, which starts at 0
/// and grows only with successes: a filtered property would otherwise redraw the one size-0
/// model until it gives up).
inline rc::Gen<DecomposedMdp<Rational>> gen_theorem_model() {
  return rc::gen::resize(
      100, rc::gen::exec([] {
        const int S = *rc::gen::inRange(2, 5), T = *rc::gen::inRange(0, 3);
        const int A = *rc::gen::inRange(2, 4), K = *rc::gen::inRange(2, 4);
        std::vector<std::string> names;
        for (int j = 0; j < K; ++j) names.push_back("c" + std::to_string(j));
        DecomposedMdpBuilder<Rational> b(S + T, A, names);
        b.set_gamma(*rc::gen::arbitrary<bool>() ? Rational(1, 2) : Rational(2, 3));
        for (int t = 0; t < T; ++t) b.set_terminal(S + t);
        for (int s = 0; s < S; ++s)
          for (int a = 0; a < A; ++a) {
            if (a > 0 && *rc::gen::inRange(0, 4) == 0) {
              b.set_unavailable(s, a);
              continue;
            }
            const int support = *rc::gen::inRange(1, std::min(3, S + T) + 1);
            const auto next =
                *rc::gen::unique<std::vector<int>>(support, rc::gen::inRange(0, S + T));
            std::vector<int> w;
            int total = 0;
            for (std::size_t i = 0; i < next.size(); ++i)
              total += w.emplace_back(*rc::gen::inRange(1, 6));
            for (std::size_t i = 0; i < next.size(); ++i) {
              std::vector<Rational> r;
              for (int j = 0; j < K; ++j) {
                r.emplace_back(*rc::gen::inRange(-4, 5), 4);
                r.back().canonicalize();
              }
              Rational p(w[i], total);
              p.canonicalize();
              b.add_transition(s, a, next[i], std::move(p), std::span<const Rational>(r));
            }
          }
        return b.build();
      }));
}

/// A random stochastic policy over available actions.
inline rc::Gen<Policy<Rational>> gen_policy(const DecomposedMdp<Rational>& mdp) {
  return rc::gen::exec([&mdp] {
    Policy<Rational> p;
    p.offset.assign(mdp.num_states() + 1, 0);
    for (int s = 0; s < mdp.num_states(); ++s) {
      if (!mdp.is_terminal(s)) {
        std::vector<int> acts = mdp.available_actions(s);
        std::vector<int> w;
        int total = 0;
        for (std::size_t i = 0; i < acts.size(); ++i) {
          w.push_back(*rc::gen::inRange(0, 4));
          total += w.back();
        }
        if (total == 0) {
          w[0] = 1;
          total = 1;
        }
        for (std::size_t i = 0; i < acts.size(); ++i)
          if (w[i] > 0) {
            p.action.push_back(acts[i]);
            p.probability.push_back(Rational(w[i], total));
            p.probability.back().canonicalize();
          }
      }
      p.offset[s + 1] = static_cast<std::int64_t>(p.action.size());
    }
    return p;
  });
}

/// The same policy in double (probabilities rounded to nearest).
inline Policy<double> to_double(const Policy<Rational>& p) {
  Policy<double> d;
  d.offset = p.offset;
  d.action = p.action;
  for (const auto& x : p.probability) {
    d.probability.push_back(to_double_nearest(x));
    if (Rational(d.probability.back()) != x) d.representation_error = 0x1p-53;
  }
  return d;
}

/// |double - exact| <= bound, decided exactly in rationals.
inline bool within(double x, const Rational& exact, double bound) {
  return abs(from_double_exact(x) - exact) <= from_double_exact(bound);
}

}  // namespace qdecomp::testing

#pragma once
// RapidCheck generators of small well-formed decomposed MDPs, valid by construction, exact
// rational, shrinking towards fewer states/actions/components and simpler numbers.
#include <rapidcheck.h>

#include <vector>

#include "mdp/decomposed_mdp.hpp"
#include "mdp/policy.hpp"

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

// The project's general solvers on the dollars-and-euros world against the closed forms of
// analytic/dollars_euros.hpp: exact (==) in rationals for RapidCheck-generated rational
// (epsilon, gamma), and within the certificates in double. The core properties (decomposition
// identity, optimistic bounds) are checked on this world too.
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include "qdecomp/analytic/dollars_euros.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"
#include "support/random_models.hpp"

using namespace qdecomp;
namespace de = qdecomp::analytic::dollars_euros;

namespace {

/// A rational in [0, 1] with denominator <= 40; the end points only when allowed.
rc::Gen<Rational> gen_fraction(bool allow_zero, bool allow_one) {
  return rc::gen::exec([=] {
    const int den = *rc::gen::inRange(1, 41);
    const int lo = allow_zero ? 0 : 1;
    const int hi = allow_one ? den : den - 1;
    RC_PRE(hi >= lo);
    Rational q(*rc::gen::inRange(lo, hi + 1), den);
    q.canonicalize();
    return q;
  });
}

de::Action action_of(int a) {
  return static_cast<de::Action>(a);
}
de::Component component_of(int j) {
  return static_cast<de::Component>(j);
}

}  // namespace

TEST_CASE("dollars-euros: exact solvers equal the closed forms",
          "[dollars-euros][solvers][property]") {
  rc::prop("optimal and selfish references, exactly", [] {
    DollarsEurosOptions o;
    o.epsilon = *gen_fraction(true, true);  // [0, 1]
    o.gamma = *gen_fraction(false, false);  // (0, 1)
    const auto mdp = dollars_euros_mdp(o);
    const de::DollarsEurosParams<Rational> p{o.epsilon, o.gamma};
    const auto opt = optimal_components(mdp);
    const auto self = selfish_components(mdp);
    RC_ASSERT(opt.certificate.accuracy == Accuracy::exact);
    RC_ASSERT(self.certificate.accuracy == Accuracy::exact);
    const int s0 = kDollarsEurosS0;
    RC_ASSERT(opt.total.v[s0] == de::optimal_value(p));
    for (int a = 0; a < 4; ++a) {
      RC_ASSERT(opt.total.Q(s0, a) == de::optimal_q(p, action_of(a)));
      for (int j = 0; j < 2; ++j) {
        RC_ASSERT(self.selfish[j].Q(s0, a) == de::selfish_q(p, component_of(j), action_of(a)));
        // Q*_j depends on the chosen optimal policy; the solver's tie rule (lowest index) is the
        // closed form's pi_star.
        RC_ASSERT(opt.components.Q(j, s0, a) ==
                  de::component_optimal_q_given(p, component_of(j), action_of(opt.total.policy[s0]),
                                                action_of(a)));
      }
      RC_ASSERT(self.selfish_sum(s0, a) == de::selfish_sum(p, action_of(a)));
    }
    RC_ASSERT(static_cast<int>(de::pi_star(p)) == opt.total.policy[s0]);
    RC_ASSERT(static_cast<int>(de::pi_tilde(p)) == self.policy[s0]);
    // the tied sets agree with the closed forms' argmax sets
    for (int a = 0; a < 4; ++a) {
      const bool tied_opt = std::find(opt.total.tied[s0].begin(), opt.total.tied[s0].end(), a) !=
                            opt.total.tied[s0].end();
      const bool tied_self =
          std::find(self.tied[s0].begin(), self.tied[s0].end(), a) != self.tied[s0].end();
      RC_ASSERT(tied_opt == de::optimal_action_set(p).contains(action_of(a)));
      RC_ASSERT(tied_self == de::selfish_action_set(p).contains(action_of(a)));
    }
    for (int j = 0; j < 2; ++j)
      RC_ASSERT(self.policy_values.V(j, s0) == de::selfish_policy_value(p, component_of(j)));
    RC_ASSERT(self.loss[s0] == de::selfish_loss(p));
    // core properties on this world
    for (int a = 0; a < 4; ++a) {
      RC_ASSERT(opt.components.total_q(s0, a) == opt.total.Q(s0, a));
      RC_ASSERT(self.selfish_sum(s0, a) >= opt.total.Q(s0, a));
      for (int j = 0; j < 2; ++j) RC_ASSERT(self.selfish[j].Q(s0, a) >= opt.components.Q(j, s0, a));
    }
  });
}

TEST_CASE("dollars-euros: double solvers contain the closed forms",
          "[dollars-euros][solvers][property]") {
  rc::prop("within the certificates", [] {
    DollarsEurosOptions o;
    o.epsilon = *gen_fraction(true, false);
    o.gamma = *gen_fraction(false, false);
    const auto mdp = dollars_euros_mdp(o).convert<double>();
    const de::DollarsEurosParams<Rational> p{o.epsilon, o.gamma};
    for (auto method : {OptimalMethod::policy_iteration, OptimalMethod::value_iteration}) {
      OptimalOptions opt_options;
      opt_options.method = method;
      const auto opt = optimal_components(mdp, opt_options);
      const auto self = selfish_components(mdp, opt_options);
      RC_ASSERT(opt.certificate.accuracy == Accuracy::certified_bound);
      const int s0 = kDollarsEurosS0;
      using qdecomp::testing::within;
      for (int a = 0; a < 4; ++a) {
        RC_ASSERT(within(opt.total.Q(s0, a), de::optimal_q(p, action_of(a)),
                         opt.total.certificate.bound));
        for (int j = 0; j < 2; ++j)
          RC_ASSERT(within(self.selfish[j].Q(s0, a),
                           de::selfish_q(p, component_of(j), action_of(a)),
                           self.selfish[j].certificate.bound));
      }
      // Up is the unique optimum for epsilon < 1: the double solver must find it, untied.
      RC_ASSERT(opt.total.policy[s0] == kDollarsEurosUp);
      RC_ASSERT(opt.total.tied[s0].size() == 1u);
      // pi~: when the closed form has a unique selfish action, the double arbitrator finds it
      // (possibly reporting a tie only if the exact gap is within the certified error).
      const auto exact_set = de::selfish_action_set(p);
      if (self.tied[s0].size() == 1) RC_ASSERT(exact_set.contains(action_of(self.policy[s0])));
      for (int a = 0; a < 4; ++a)
        if (exact_set.contains(action_of(a)))
          RC_ASSERT(std::find(self.tied[s0].begin(), self.tied[s0].end(), a) !=
                    self.tied[s0].end());
    }
  });
}

#include "qdecomp/worlds/dollars_euros.hpp"

#include <string>

namespace qdecomp {
namespace {

void require_nonnegative(const Rational& x, const char* field) {
  if (!(x >= 0))
    throw InputError(std::string("DollarsEurosOptions.") + field + ": must be >= 0, got " +
                     format_rational(x));
}

}  // namespace

void DollarsEurosOptions::validate() const {
  if (!(epsilon >= 0 && epsilon <= 1))
    throw InputError("DollarsEurosOptions.epsilon: must be in [0, 1], got " +
                     format_rational(epsilon));
  if (!(gamma > 0 && gamma < 1))
    throw InputError("DollarsEurosOptions.gamma: must be in (0, 1), got " + format_rational(gamma));
  require_nonnegative(left_dollars, "left_dollars");
  require_nonnegative(up_dollars, "up_dollars");
  require_nonnegative(up_euros, "up_euros");
  require_nonnegative(right_euros, "right_euros");
}

DecomposedMdp<Rational> dollars_euros_mdp(const DollarsEurosOptions& options) {
  // GMP arithmetic assumes canonical fractions; a caller's Rational(2, 4) is accepted.
  DollarsEurosOptions o = options;
  for (Rational* q :
       {&o.epsilon, &o.gamma, &o.left_dollars, &o.up_dollars, &o.up_euros, &o.right_euros})
    q->canonicalize();
  o.validate();
  DecomposedMdpBuilder<Rational> b(4, 4, {"dollars", "euros"});
  b.set_name("dollars_euros")
      .set_gamma(o.gamma)
      .set_state_names({"s0", "S_L", "S_U", "S_R"})
      .set_action_names({"Left", "Up", "Right", "NoOp"});
  b.set_terminal(kDollarsEurosSL).set_terminal(kDollarsEurosSU).set_terminal(kDollarsEurosSR);
  const Rational zero(0), success = 1 - o.epsilon;
  struct Move {
    int action, target;
    Rational dollars, euros;
  };
  const Move moves[] = {{kDollarsEurosLeft, kDollarsEurosSL, o.left_dollars, zero},
                        {kDollarsEurosUp, kDollarsEurosSU, o.up_dollars, o.up_euros},
                        {kDollarsEurosRight, kDollarsEurosSR, zero, o.right_euros}};
  for (const Move& m : moves) {
    if (success > 0)
      b.add_transition(kDollarsEurosS0, m.action, m.target, success, {m.dollars, m.euros});
    if (o.epsilon > 0)
      b.add_transition(kDollarsEurosS0, m.action, kDollarsEurosS0, o.epsilon, {zero, zero});
  }
  b.add_transition(kDollarsEurosS0, kDollarsEurosNoOp, kDollarsEurosS0, Rational(1), {zero, zero});
  return b.build();
}

}  // namespace qdecomp

/// Proof: the exact region of the (eps, gamma) plane where the selfish arbitrator's action
/// pi~(s0) = argmax_a sum_j Q~_j(s0, a) is NoOp, for the paper's rewards, and its comparison
/// with the paper's statement "gamma > 0.5" (Section 3.1.2).
///
/// Derivation (docs/worlds/dollars-euros.md): for a movement a,
///   Q~(NoOp) - Q~(a) = (1 - eps) * m_a / (1 - eps gamma),  m_a = gamma((1-eps)M + eps r(a)) -
///   r(a),
/// with M = m_d + m_e = 2; m_Up = (2/5)(gamma(5 - 2 eps) - 3), m_Left = m_Right = gamma(2-eps) - 1.
/// Q~(Up) - Q~(Left) = Q~(Up) - Q~(Right) = (1-eps)/5 >= 0, so Up is the action NoOp must beat:
///   pi~(s0) = NoOp (uniquely)  <=>  eps < 1 and gamma > g(eps) = 3/(5 - 2 eps).
/// On gamma = g(eps), eps < 1, NoOp ties with Up; at eps = 1 all four actions tie at 0.
/// Checked symbolically and at exact rational sample points (including points on the curve).
#include <ginac/ginac.h>

#include <iostream>

#include "dollars_euros_proof_util.hpp"
#include "qdecomp/analytic/dollars_euros.hpp"

using namespace qdecomp::proofs;
namespace de = qdecomp::analytic::dollars_euros;
using de::Action;
using GiNaC::ex;

namespace {
bool less_num(const ex& a, const ex& b) {
  return qdecomp::analytic::ScalarOrder<ex>::less(a, b);
}
}  // namespace

int main() {
  Report rep;
  const ex e = eps(), g = gam();
  const auto P = symbolic_params();
  const Action L = Action::Left, U = Action::Up, R = Action::Right, N = Action::NoOp;
  std::cout << "Dollars-and-euros: the selfish-NoOp region (paper's rewards)\n\n-- symbolic --\n";

  for (Action a : de::kMoves) {
    const ex diff = de::selfish_sum(P, N) - de::selfish_sum(P, a);
    rep.check(same(diff, (1 - e) * de::noop_margin(P, a) / (1 - e * g)),
              std::string("Q~(NoOp) - Q~(") + de::action_name(a) +
                  ") == (1-eps) noop_margin / (1-eps gamma), noop_margin = " +
                  show(GiNaC::factor(de::noop_margin(P, a).expand())));
  }
  rep.check(same(de::noop_margin(P, U), ex(2) / 5 * (g * (5 - 2 * e) - 3)),
            "noop_margin(Up) == (2/5)(gamma(5 - 2 eps) - 3)");
  rep.check(
      same(de::noop_margin(P, L), g * (2 - e) - 1) && same(de::noop_margin(P, R), g * (2 - e) - 1),
      "noop_margin(Left) == noop_margin(Right) == gamma(2 - eps) - 1");
  for (Action a : {L, R}) {
    const SignCertificate c = certify_sign(de::selfish_sum(P, U) - de::selfish_sum(P, a));
    rep.check(implies_nonneg(c.sign),
              std::string("Q~(Up) - Q~(") + de::action_name(a) + ") = " +
                  show(GiNaC::factor((de::selfish_sum(P, U) - de::selfish_sum(P, a)).normal())) +
                  " certified >= 0 on D (Up is the best non-NoOp action)",
              c.explanation);
  }
  {
    const SignCertificate c = certify_sign(1 - e * g);
    rep.check(c.sign == Sign::Positive, "1 - eps gamma > 0 on D (the common denominator)");
  }
  const ex gb = de::noop_boundary_gamma(P);
  rep.check(same(gb, 3 / (5 - 2 * e)), "boundary curve noop_boundary_gamma == 3/(5 - 2 eps)");
  rep.check(same(de::noop_boundary_vs(P, L), 1 / (2 - e)) &&
                same(de::noop_boundary_vs(P, R), 1 / (2 - e)),
            "NoOp-vs-Left/Right boundary == 1/(2 - eps)");
  rep.check(same(de::noop_boundary_vs(P, U), gb), "NoOp-vs-Up boundary == the region boundary");
  // on the curve, NoOp ties with Up
  rep.check(same((de::selfish_sum(P, N) - de::selfish_sum(P, U)).subs(g == 3 / (5 - 2 * e)), 0),
            "on gamma = 3/(5-2eps): Q~(NoOp) == Q~(Up) (tie)");
  // properties of g on [0, 1]
  rep.check(same(gb.subs(e == 0), ex(3) / 5) && same(gb.subs(e == 1), 1), "g(0) = 3/5, g(1) = 1");
  {
    const ex dg = GiNaC::diff(gb, GiNaC::ex_to<GiNaC::symbol>(ex(e)));
    rep.check(certify_sign(dg).sign == Sign::Positive,
              "g'(eps) = " + show(GiNaC::factor(dg.normal())) + " > 0: g increasing");
    const ex above_half = (gb - ex(1) / 2).normal();
    rep.check(certify_sign(above_half).sign == Sign::Positive,
              "g(eps) - 1/2 = " + show(GiNaC::factor(above_half)) +
                  " > 0: 'gamma > 0.5' is necessary for NoOp but never sufficient");
    const ex above_left = (gb - 1 / (2 - e)).normal();
    rep.check(implies_nonneg(certify_sign(above_left).sign),
              "g(eps) - 1/(2-eps) = " + show(GiNaC::factor(above_left)) +
                  " >= 0: beating Up is the binding condition");
    const ex below_one = (1 - gb).normal();
    rep.check(implies_nonneg(certify_sign(below_one).sign),
              "1 - g(eps) = " + show(GiNaC::factor(below_one)) +
                  " >= 0, = 0 only at eps = 1: the region is non-empty for every eps < 1");
    std::cout << "      area of the region in [0,1]x(0,1): 1 - (3/2) ln(5/3) = "
              << GiNaC::evalf(1 - ex(3) / 2 * GiNaC::log(ex(5) / 3))
              << " (paper's gamma > 0.5: 0.5)\n";
  }
  {
    // loss of the selfish policy inside the region: V* - V^NoOp = V*
    const ex vstar = de::optimal_value(P);
    rep.check(
        same(vstar, ex(6) / 5 * (1 - e) / (1 - e * g)) && same(de::policy_total_value(P, N), 0),
        "inside the region the loss V*(s0) - V^{pi~}(s0) = V*(s0) = (6/5)(1-eps)/(1-eps gamma)");
  }

  std::cout << "\n-- exact rational sample points --\n";
  int points = 0, bad = 0, paper_disagree = 0, ties = 0;
  auto check_point = [&](const ex& en, const ex& gn) {
    ++points;
    const de::DollarsEurosParams<ex> p{en, gn};
    const de::ActionSet s = de::selfish_action_set(p);
    const bool eps_lt_1 = less_num(en, 1);
    const ex m = (gn * (5 - 2 * en) - 3).normal();
    const bool strict = eps_lt_1 && less_num(0, m), on_curve = eps_lt_1 && m.is_zero();
    de::ActionSet expect;
    if (!eps_lt_1)
      expect.bits = 0xF;
    else if (strict)
      expect.insert(N);
    else if (on_curve)
      expect.bits = (1u << 1) | (1u << 3);
    else
      expect.insert(U);
    const bool region = s == de::ActionSet{1u << 3};
    const ex loss = de::selfish_loss(p);
    const bool loss_ok = region ? same(loss, de::optimal_value(p)) : same(loss, 0);
    const bool ok = s == expect && region == de::in_noop_region(p) && region == strict && loss_ok;
    if (s.size() > 1) ++ties;
    if (!ok) {
      ++bad;
      std::cout << "  point eps=" << en << " gamma=" << gn << ": argmax " << s.str() << " expected "
                << expect.str() << "\n";
    }
    if (region != less_num(ex(1) / 2, gn)) ++paper_disagree;
  };
  for (int k = 0; k <= 20; ++k)
    for (int m = 1; m <= 39; ++m) check_point(ex(k) / 20, ex(m) / 40);
  for (int k = 0; k < 10; ++k) {  // exactly on the curve
    const ex en = ex(k) / 10;
    check_point(en, 3 / (5 - 2 * en));
  }
  rep.check(bad == 0, std::to_string(points) +
                          " points: selfish argmax set == closed-form region "
                          "(strict / tie on curve / all tie at eps=1), "
                          "in_noop_region and selfish_loss agree; " +
                          std::to_string(ties) + " points with ties");
  rep.check(paper_disagree > 0, "the paper's 'gamma > 0.5' disagrees with the exact region at " +
                                    std::to_string(paper_disagree) + " of " +
                                    std::to_string(points) +
                                    " points (expected: it is not the region)");
  {
    const de::DollarsEurosParams<ex> p{0, ex(11) / 20};
    rep.check(de::pi_tilde(p) == U, "witness eps=0, gamma=11/20 (> 0.5): pi~ = Up, not NoOp");
    const de::DollarsEurosParams<ex> q{ex(1) / 2, ex(3) / 4};
    rep.check(de::selfish_action_set(q).str() == "{Up,NoOp}" && de::pi_tilde(q) == U,
              "on the curve eps=1/2, gamma=3/4: tie {Up,NoOp}, tie rule picks Up");
  }
  return rep.finish("dollars_euros_noop_region");
}

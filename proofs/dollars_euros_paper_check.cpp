/// Proof: every formula and claim the paper prints about the dollars-and-euros world
/// (Sections 3.1.2 and 3.2.2, plus the related claims of Sections 1, 2, 3.2.1 and 3.3),
/// transcribed exactly as printed and checked against the derivation (analytic/, proven to be
/// the Bellman fixed points by proof_dollars_euros_fixed_points).
///
/// Each line carries the verdict we derived by hand (docs/errata.md): MATCH / MISMATCH for a
/// printed formula (with the simplified difference derived - printed), HOLDS / FAILS for a
/// claim. A mismatch in the paper is expected output; the program fails (non-zero exit) if
/// any verdict differs from the expected one, i.e. if a documented erratum disappears or a
/// new one appears. The paper's "0.6" is read as the exact decimal 3/5.
#include <ginac/ginac.h>

#include <functional>
#include <iostream>

#include "dollars_euros_proof_util.hpp"
#include "qdecomp/analytic/dollars_euros.hpp"
#include "qdecomp/analytic/dollars_euros_paper.hpp"

using namespace qdecomp::proofs;
namespace de = qdecomp::analytic::dollars_euros;
namespace paper = qdecomp::analytic::dollars_euros::paper;
using de::Action;
using de::Component;
using GiNaC::ex;

namespace {

Report rep;
int n_paper_mismatch = 0;

void formula(const std::string& id, const std::string& text, const ex& printed, const ex& derived,
             bool expect_match, const std::string& vs = "derivation") {
  const ex diff = (derived - printed).normal();
  const bool match = diff.is_zero();
  if (!match) ++n_paper_mismatch;
  std::cout << "[" << id << "] printed: " << text << "\n";
  rep.check(match == expect_match,
            std::string(match ? "MATCH   " : "MISMATCH") + " vs " + vs +
                (match == expect_match ? " (as expected)" : " (UNEXPECTED)") +
                (match ? std::string() : "   " + vs + " - printed = " + show(GiNaC::factor(diff))));
}

void claim(const std::string& id, const std::string& text, bool holds, bool expect_holds,
           const std::string& detail) {
  if (!holds) ++n_paper_mismatch;
  std::cout << "[" << id << "] claim: " << text << "\n";
  rep.check(holds == expect_holds, std::string(holds ? "HOLDS   " : "FAILS   ") +
                                       (holds == expect_holds ? "(as expected)" : "(UNEXPECTED)") +
                                       "  " + detail);
}

void note(const std::string& id, const std::string& text) {
  std::cout << "[" << id << "] NOTE (notation, no verdict): " << text << "\n";
}

/// Certificate that e >= 0 on D, as a bool plus its explanation.
bool nonneg(const ex& e, std::string* why = nullptr) {
  const SignCertificate c = certify_sign(e);
  if (why)
    *why = "certified " + std::string(sign_name(c.sign)) + ": " + show(GiNaC::factor(e.normal()));
  return implies_nonneg(c.sign);
}
bool positive(const ex& e) {
  return certify_sign(e).sign == Sign::Positive;
}

/// a < b for numeric expressions (throws for symbolic ones).
bool less_num(const ex& a, const ex& b) {
  return qdecomp::analytic::ScalarOrder<ex>::less(a, b);
}

de::DollarsEurosParams<ex> at(const ex& e, const ex& g) {
  return de::DollarsEurosParams<ex>{e, g};
}

}  // namespace

int main() {
  std::cout << "Dollars-and-euros: the paper's printed formulas and claims vs the derivation\n"
               "(eps, gamma symbolic; D = eps in [0,1], gamma in (0,1); 0.6 read as 3/5)\n";
  const ex e = eps(), g = gam(), six = ex(3) / 5;
  const auto P = symbolic_params();
  auto Qd = [&](Action a) { return de::selfish_q(P, Component::Dollars, a); };
  auto Qe = [&](Action a) { return de::selfish_q(P, Component::Euros, a); };
  auto Qs = [&](Action a) { return de::selfish_sum(P, a); };
  // pi*(s0) = Up on D (proof_dollars_euros_fixed_points certifies it)
  auto Sd = [&](Action a) {
    return de::component_optimal_q_given(P, Component::Dollars, Action::Up, a);
  };
  auto Se = [&](Action a) {
    return de::component_optimal_q_given(P, Component::Euros, Action::Up, a);
  };
  auto Qstar = [&](Action a) { return de::optimal_q(P, a); };
  const Action L = Action::Left, U = Action::Up, R = Action::Right, N = Action::NoOp;
  // the paper's printed final lines, transcribed once in analytic/dollars_euros_paper.hpp
  auto Pd = [&](Action a) { return paper::selfish_q<ex>(Component::Dollars, a, e, g); };
  auto Pe = [&](Action a) { return paper::selfish_q<ex>(Component::Euros, a, e, g); };
  auto Ps = [&](Action a) { return paper::selfish_sum<ex>(a, e, g).value(); };
  auto Pstar = [&](Component j, Action a) { return paper::optimal_q<ex>(j, a, e, g); };

  // ------------------------------------------------------------------ Section 3.1.2
  std::cout << "\n=== Section 3.1.2 (local Q learning in the dollars-and-euros world) ===\n";
  {
    // the series (1-eps) sum_k eps^k gamma^k: partial sums leave the remainder
    // (1-eps)(eps gamma)^K/(1-eps gamma), which -> 0 because 0 <= eps gamma < 1 on D.
    const int K = 8;
    ex partial = 0;
    for (int k = 0; k < K; ++k) partial += (1 - e) * GiNaC::pow(e * g, k);
    const bool ok = same(Qd(L) - partial, (1 - e) * GiNaC::pow(e * g, K) / (1 - e * g));
    claim("3.1.2-a", "Q~_d(s0,Left) = (1-eps) sum_{k>=0} eps^k gamma^k", ok, true,
          "Q~_d(Left) - (first 8 terms) == (1-eps)(eps gamma)^8/(1-eps gamma) -> 0");
  }
  formula("3.1.2-b", "          = (1-eps)/(1-gamma eps)", Pd(L), Qd(L), true);
  formula("3.1.2-c", "Q~_d(s0,NoOp) = gamma Q~_d(s0,Left)", g * Qd(L), Qd(N), true);
  formula("3.1.2-d", "          = (1-eps) gamma/(1-eps gamma)", Pd(N), Qd(N), true);
  formula("3.1.2-e", "Q~_d(s0,Right) = eps gamma Q~_d(s0,Left)", e * g * Qd(L), Qd(R), true);
  formula("3.1.2-f", "          = gamma eps (1-eps)/(1-eps gamma)", Pd(R), Qd(R), true);
  formula("3.1.2-g", "Q~_d(s0,Up) = 0.6(1-eps) + gamma eps Q~_d(s0,Left)",
          six * (1 - e) + g * e * Qd(L), Qd(U), true);
  {
    const ex printed = Pd(U);
    formula("3.1.2-h", "          = (1-eps)(0.6 + gamma eps (1-eps)/(1-eps gamma))", printed, Qd(U),
            false);
    formula("3.1.2-h'", "          (same line vs the printed previous line 3.1.2-g)", printed,
            six * (1 - e) + g * e * Pd(L), false, "previous line");
  }
  {
    std::string why;
    bool ok = true;
    for (Action a : {U, R, N}) ok = nonneg(Qd(L) - Qd(a), &why) && ok;
    claim("3.1.2-i", "the policy s0 -> Left optimizes Q~_d", ok, true,
          "Q~_d(Left) - Q~_d(a) >= 0 on D for a = Up, Right, NoOp (ties only at eps = 1)");
    const bool sym =
        same(Qe(R), Qd(L)) && same(Qe(L), Qd(R)) && same(Qe(U), Qd(U)) && same(Qe(N), Qd(N));
    bool ok_e = sym;
    for (Action a : {L, U, N}) ok_e = nonneg(Qe(R) - Qe(a)) && ok_e;
    claim("3.1.2-j", "values symmetric for Q~_e, optimal action for Q~_e is Right", ok_e, true,
          "Q~_e(Right)=Q~_d(Left), Q~_e(Left)=Q~_d(Right), Up and NoOp equal; Right argmax on D");
  }
  formula("3.1.2-k", "Q~(s0,Left) = Q~_d(s0,Left) + Q~_e(s0,Left)", Qd(L) + Qe(L), Qs(L), true);
  {
    const ex printed_l = ((1 - e) + e) / (1 - e * g);
    formula("3.1.2-l", "          = ((1-eps) + eps)/(1 - eps gamma)", printed_l, Qs(L), false);
    // the paper's own printed values: Q~_d(Left) = (1-eps)/(1-eps g), Q~_e(Left) = Q~_d(Right)
    const ex paper_sum = Pd(L) + Pe(L);
    formula("3.1.2-l'", "          (same line vs the sum of the paper's printed values)", printed_l,
            paper_sum, false, "printed sum");
    formula("3.1.2-m", "          = 1/(1 - eps gamma)", Ps(L), Qs(L), false);
    formula("3.1.2-m'", "          (same line vs the printed previous line 3.1.2-l)", Ps(L),
            printed_l, true, "previous line");
  }
  formula("3.1.2-n", "          = Q~(s0,Right)", Qs(R), Qs(L), true);
  formula("3.1.2-o", "Q~(s0,NoOp) = 2(1-eps) gamma/(1-eps gamma)", Ps(N), Qs(N), true);
  {
    std::string why;
    const bool up_beats_left = nonneg(Qs(U) - Qs(L), &why);
    claim("3.1.2-p",
          "(implicit) Left/Right are the alternatives NoOp must beat; the paper never prints "
          "Q~(s0,Up) = " +
              show(GiNaC::factor(Qs(U).normal())),
          !up_beats_left, false,
          "in fact Q~(Up) - Q~(Left) " + why + " >= 0: Up is the binding alternative");
  }
  {
    // "When gamma > 0.5, the sum of selfish estimates indicates the agent is better off doing
    //  nothing": read as  gamma > 1/2  =>  pi~(s0) = NoOp  for all eps in [0,1].
    const ex e0 = 0, g0 = ex(11) / 20;
    const auto set0 = de::selfish_action_set(at(e0, g0));
    claim("3.1.2-q", "gamma > 0.5 => the selfish arbitrator prefers NoOp (for all eps)",
          !paper::states_selfish_noop(g0) || set0 == de::ActionSet{1u << 3}, false,
          "counterexample eps=0, gamma=11/20: selfish argmax " + set0.str() +
              " (Q~(Up) = 6/5 > Q~(NoOp) = 11/10); exact region: gamma > 3/(5-2eps)");
    // weaker reading: only against Left/Right, as printed
    const ex e1 = ex(1) / 2, g1 = ex(3) / 5;
    const auto p1 = at(e1, g1);
    claim("3.1.2-q'", "gamma > 0.5 => Q~(NoOp) > Q~(Left) = Q~(Right) (the comparison printed)",
          less_num(de::selfish_sum(p1, R), de::selfish_sum(p1, N)), false,
          "counterexample eps=1/2, gamma=3/5: Q~(NoOp) = " + show(de::selfish_sum(p1, N)) +
              " < Q~(Left) = " + show(de::selfish_sum(p1, L)) +
              "; NoOp beats Left iff gamma > 1/(2-eps)");
    // even with the paper's own (wrong) values, NoOp > Left iff 2(1-eps)gamma > 1
    const ex lhs = paper::selfish_sum_noop(e1, g1), rhs = paper::selfish_sum_left_right(e1, g1);
    claim("3.1.2-q''", "gamma > 0.5 => printed Q~(NoOp) > printed Q~(Left) (paper's own values)",
          GiNaC::ex_to<GiNaC::numeric>((lhs - rhs).normal()).is_positive(), false,
          "eps=1/2, gamma=3/5: printed NoOp " + show(lhs.normal()) + " < printed Left " +
              show(rhs.normal()));
    const auto set2 = de::selfish_action_set(at(ex(1) / 10, ex(9) / 10));
    claim("3.1.2-r", "for certain eps, gamma the selfish 'optimal' behaviour is NoOp",
          set2 == de::ActionSet{1u << 3}, true,
          "eps=1/10, gamma=9/10: selfish argmax " + set2.str());
  }

  // ------------------------------------------------------------------ Section 3.2.2
  std::cout << "\n=== Section 3.2.2 (local Sarsa; Q*_j = Q_j^{pi*}, pi*(s0) = Up) ===\n";
  formula("3.2.2-a", "Q*_d(s0,Left) = Q*_e(s0,Right)", Se(R), Sd(L), true);
  formula("3.2.2-b", "          = (1-eps) + 0.6 gamma eps (1-eps)/(1-gamma eps)",
          Pstar(Component::Dollars, L), Sd(L), true);
  formula("3.2.2-c", "Q*_d(s0,Right) = Q*_e(s0,Left)", Se(L), Sd(R), true);
  formula("3.2.2-d", "          = 0.6 gamma eps (1-eps)/(1-gamma eps)",
          Pstar(Component::Dollars, R), Sd(R), true);
  formula("3.2.2-e", "Q*_d(s0,Up) = Q*_e(s0,Up)", Se(U), Sd(U), true);
  formula("3.2.2-f", "          = 0.6 eps/(1-gamma eps)", Pstar(Component::Dollars, U), Sd(U),
          false);
  formula("3.2.2-g", "Q*_d(s0,NoOp) = Q*_e(s0,NoOp)", Se(N), Sd(N), true);
  formula("3.2.2-h", "          = 0.6 gamma eps (1-eps)/(1-gamma eps)",
          Pstar(Component::Dollars, N), Sd(N), false);
  {
    bool ok = true;
    for (Action a : {L, R, N}) ok = nonneg(Qstar(U) - Qstar(a)) && ok;
    // unique for eps < 1: each difference is (1-eps) times a function positive on D
    bool unique = true;
    for (Action a : {L, R, N}) unique = positive((Qstar(U) - Qstar(a)) / (1 - e)) && unique;
    const auto set1 = de::optimal_action_set(at(1, ex(1) / 2));
    claim("3.2.2-i", "Up is optimal for all eps in [0,1] and gamma in (0,1)", ok && unique, true,
          "Q*(Up) - Q*(a) = (1-eps) * (positive on D): unique optimum for eps < 1; at eps = 1 all "
          "actions tie, argmax " +
              set1.str());
    // "easily shown from these values": with the printed Q*_j values
    const ex pUp = Pstar(Component::Dollars, U) + Pstar(Component::Euros, U);
    const ex pLeft = Pstar(Component::Dollars, L) + Pstar(Component::Euros, L);
    const ex d0 = (pUp - pLeft).subs(e == 0).normal();
    claim("3.2.2-j", "... easily shown from these (printed) values",
          !GiNaC::ex_to<GiNaC::numeric>(d0).is_negative(), false,
          "printed Q*(Up) - printed Q*(Left) at eps=0 is " + show(d0) + " < 0");
    claim("3.2.2-k", "the net value of NoOp in s0 vanishes (literally: Q*(s0,NoOp) = 0)",
          same(Qstar(N), 0), false, "Q*(s0,NoOp) = " + show(GiNaC::factor(Qstar(N).normal())));
    claim("3.2.2-k'", "(intended) NoOp loses its advantage: Q*(Up) > Q*(NoOp) for eps < 1",
          positive((Qstar(U) - Qstar(N)) / (1 - e)), true,
          "Q*(Up) - Q*(NoOp) = " + show(GiNaC::factor((Qstar(U) - Qstar(N)).normal())));
  }

  // ------------------------------------------------------------------ Section 1
  std::cout << "\n=== Section 1 (command arbitration / fusion) ===\n";
  {
    auto V = [&](Action b) { return de::policy_total_value(P, b); };
    claim("1-a", "command arbitration (Left or Right) is worse off than Up",
          positive((V(U) - V(L)) / (1 - e)) && positive((V(U) - V(R)) / (1 - e)), true,
          "V^Up - V^Left = " + show(GiNaC::factor((V(U) - V(L)).normal())) + " (> 0 for eps < 1)");
    claim("1-b", "NoOp is the worst possible choice (as a stationary policy: V^NoOp = 0)",
          same(V(N), 0) && nonneg(V(L)) && nonneg(V(U)) && nonneg(V(R)), true, "V^b >= 0 = V^NoOp");
    const auto p = at(0, ex(9) / 10);
    claim("1-b'", "NoOp is the worst possible choice (as one action followed by optimal play, Q*)",
          !less_num(de::optimal_q(p, L), de::optimal_q(p, N)), false,
          "eps=0, gamma=9/10: Q*(NoOp) = " + show(de::optimal_q(p, N)) + " > Q*(Left) = " +
              show(de::optimal_q(p, L)) + " (NoOp beats Left iff gamma > 5/(6-eps))");
  }

  // ------------------------------------------------------------------ Section 2
  std::cout << "\n=== Section 2 (definitions) ===\n";
  {
    // Literal reading of Q_j^pi(s,a) = E[ sum_{a in A} r_j(s,a,s') + gamma Q_j^pi(s',pi(s')) ]
    // on a one-state world with two self-loop actions paying 1 each (one component).
    GiNaC::symbol q0("q0"), q1("q1");
    const ex sol_lit =
        GiNaC::lsolve(GiNaC::lst{q0 == 2 + g * q0, q1 == 2 + g * q0}, GiNaC::lst{q0, q1});
    const ex sol_int =
        GiNaC::lsolve(GiNaC::lst{q0 == 1 + g * q0, q1 == 1 + g * q0}, GiNaC::lst{q0, q1});
    formula("2-a",
            "Q_j^pi(s,a) = E[ sum_{a in A} r_j(s,a,s') + gamma Q_j^pi(s',pi(s')) ] "
            "(one state, two self-loops paying 1, pi = a0; vs Q^pi of the second display)",
            ex(q0).subs(sol_lit), ex(q0).subs(sol_int), false, "Q^pi = E[r + gamma Q^pi]");
    note("2-b",
         "eq. (3) and Sections 3.2.1, 3.3 write R_j(s,a,s') for the r_j(s,a,s') of Section 2 "
         "(and R for r; R is also the Ricker growth rate of Section 5)");
    note("2-c",
         "eq. (4) writes Q_i^*(s,a) = E[r_j(s,a,s') + gamma Q_i^*(s',pi*(s'))]: index i on Q, j on "
         "r");
    note("2-d",
         "eq. (4) depends on which optimal policy pi* is used when Q* has ties; the paper names "
         "none");
  }

  // ------------------------------------------------------------------ Section 3.2.1
  std::cout << "\n=== Section 3.2.1 (local Sarsa as monolithic Sarsa) ===\n";
  {
    GiNaC::symbol a1("alpha1"), a2("alpha2"), a("alpha"), Q1("Q1"), Q2("Q2"), T1("T1"), T2("T2");
    const ex local = (1 - a1) * Q1 + a1 * T1 + (1 - a2) * Q2 + a2 * T2;
    const ex mono = (1 - a) * (Q1 + Q2) + a * (T1 + T2);
    const ex residual = (a1 - a) * (T1 - Q1) + (a2 - a) * (T2 - Q2);
    formula(
        "3.2.1-a",
        "sum_j [(1-alpha_j)Q_j + alpha_j T_j] - monolithic = sum_j (alpha_j - alpha)(T_j - Q_j)",
        residual, local - mono, true, "algebra");
    // instance 1: Q=(1,0), T=(0,0) forces alpha = alpha1; instance 2: Q=(0,1) forces alpha = alpha2
    const ex r1 = residual.subs(GiNaC::lst{Q1 == 1, Q2 == 0, T1 == 0, T2 == 0});
    const ex r2 = residual.subs(GiNaC::lst{Q1 == 0, Q2 == 1, T1 == 0, T2 == 0});
    const ex need = GiNaC::lsolve(GiNaC::lst{r1 == 0}, GiNaC::lst{a});
    const bool both = same(r2.subs(need), 0);
    claim("3.2.1-b",
          "the local Sarsa sum is the monolithic Sarsa update for per-subagent step sizes alpha_j",
          both, false,
          "one alpha for all Q, T requires alpha = alpha1 and alpha = alpha2; residual left: " +
              show(r2.subs(need)) + " (holds iff all alpha_j are equal)");
  }

  // ------------------------------------------------------------------ Section 3.3
  std::cout << "\n=== Section 3.3 (optimism of the selfish estimates) ===\n";
  {
    bool ok = true;
    std::string worst;
    for (Component j : de::kComponents)
      for (Action a : de::kActions) {
        const ex d = de::selfish_q(P, j, a) - de::component_optimal_q_given(P, j, Action::Up, a);
        if (!nonneg(d)) {
          ok = false;
          worst += std::string(" ") + de::component_name(j) + "/" + de::action_name(a);
        }
      }
    claim("3.3-a", "Q~_j provides an optimistic estimate of Q*_j (Q~_j >= Q*_j)", ok, true,
          "Q~_j(s0,a) - Q*_j(s0,a) certified >= 0 on D for both j and all a" + worst);
    // the chain, at exact rational points (the max over a' is piecewise in (eps, gamma))
    bool chain = true;
    int points = 0;
    for (int ie = 0; ie <= 4; ++ie)
      for (int ig : {1, 5, 9, 19}) {
        const ex en = ex(ie) / 4, gn = ex(ig) / 20;
        const auto p = at(en, gn);
        for (Action a : de::kActions) {
          // s' = s0 with prob eps (moves) or 1 (NoOp); terminal otherwise (value 0)
          const ex stay = a == N ? ex(1) : en;
          const ex r = de::total_reward(p, a) * (a == N ? ex(0) : ex(1) - en);
          ex sum_max = 0, max_sum = 0, max_star = 0;
          for (Component j : de::kComponents) sum_max += de::selfish_value(p, j);
          for (Action b : de::kActions) {
            max_sum = de::max_of(max_sum, de::selfish_sum(p, b));
            ex qs = 0;
            for (Component j : de::kComponents) qs += de::component_optimal_q(p, j, b);
            max_star = de::max_of(max_star, qs);
          }
          const ex line1 = r + stay * gn * sum_max, line2 = r + stay * gn * max_sum,
                   line3 = r + stay * gn * max_star;
          const bool here = same(line1, de::selfish_sum(p, a)) && !less_num(line1, line2) &&
                            !less_num(line2, line3) && same(line3, de::optimal_q(p, a));
          chain = chain && here;
          ++points;
        }
      }
    claim("3.3-b", "Q~(s,a) = ... >= ... >= ... = Q*(s,a) (each line evaluated exactly)", chain,
          true, "all 4 lines at " + std::to_string(points) + " (eps, gamma, a) points");
    // "For equality of the selfish and globally-optimal policies, we require Q* = Q~"
    const auto p = at(ex(1) / 2, ex(1) / 2);
    const bool same_policy = de::pi_tilde(p) == de::pi_star(p);
    const bool values_equal = same(de::selfish_sum(p, U), de::optimal_q(p, U));
    claim("3.3-c", "equal selfish and optimal policies require Q*(s,a) = Q~(s,a)",
          !(same_policy && !values_equal), false,
          "eps=gamma=1/2: pi~ = pi* = Up but Q~(s0,Up) = " + show(de::selfish_sum(p, U)) +
              " != Q*(s0,Up) = " + show(de::optimal_q(p, U)) +
              " (equality is sufficient, not necessary)");
  }

  std::cout << "\nPaper lines that do not hold (expected, see docs/errata.md): " << n_paper_mismatch
            << "\n";
  return rep.finish("dollars_euros_paper_check");
}

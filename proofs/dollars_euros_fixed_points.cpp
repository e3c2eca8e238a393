/// Proof: the closed forms of analytic/dollars_euros.hpp are the fixed points of the Bellman
/// equations of the dollars-and-euros world, symbolically in eps and gamma.
///
/// For each reward set below, the Bellman equations are built from the world's transition
/// table (not from the closed forms): Q(s0,a) = sum_s' P(s'|s0,a) [r(s0,a,s') + gamma V(s')]
/// with V(terminal) = 0 and V(s0) = Q(s0, b) for the continuation action b.
///  * Selfish Q~_j (eq. 3): V(s0) = max_a Q~_j(s0,a). The max is resolved by a claimed argmax
///    b_j; the linear system is solved (GiNaC::lsolve); then the claim Q~_j(s0,b_j) >= Q~_j(s0,a)
///    for every a is certified on D = {eps in [0,1], gamma in (0,1)} by factoring each
///    difference and signing every factor (proofs/dollars_euros_proof_util.hpp). Then the
///    solution satisfies eq. (3) with the max, and since the eq. (3) operator is a
///    gamma-contraction in the sup norm it is THE fixed point.
///  * Q* (eq. 1): the same, for the total reward, claimed argmax b*.
///  * Q*_j = Q_j^{pi*} (eq. 4): policy evaluation with pi*(s0) = b* (no max).
/// Each solution is compared with the analytic formula instantiated with T = GiNaC::ex:
/// normal(difference) == 0. Returns non-zero if any check fails.
#include <ginac/ginac.h>

#include <iostream>

#include "dollars_euros_proof_util.hpp"
#include "qdecomp/analytic/dollars_euros.hpp"

using namespace qdecomp::proofs;
namespace de = qdecomp::analytic::dollars_euros;
using de::Action;
using de::Component;
using GiNaC::ex;

namespace {

struct RewardSet {
  const char* name;
  ex L, Ud, Ue, R;
  Action argmax_d, argmax_e, argmax_total;  // the claims, certified below
};

struct Entry {
  int next;  // 0 = s0, 1..3 terminals
  ex p, rd, re;
};

/// The world's transition table, written from the description (paper Figure 1).
std::vector<Entry> transitions(const RewardSet& w, Action a) {
  const ex e = eps();
  switch (a) {
    case Action::Left:
      return {{1, 1 - e, w.L, 0}, {0, e, 0, 0}};
    case Action::Up:
      return {{2, 1 - e, w.Ud, w.Ue}, {0, e, 0, 0}};
    case Action::Right:
      return {{3, 1 - e, 0, w.R}, {0, e, 0, 0}};
    case Action::NoOp:
      return {{0, 1, 0, 0}};
  }
  return {};
}

/// Solves Q(s0,a) = sum P [r + gamma V(s')], V(s0) = Q(s0,b), V(terminal) = 0, for the reward
/// weights (wd, we) (dollars: (1,0), euros: (0,1), total: (1,1)).
std::array<ex, 4> solve(const RewardSet& w, int wd, int we, Action b) {
  GiNaC::symbol q[4] = {GiNaC::symbol("qL"), GiNaC::symbol("qU"), GiNaC::symbol("qR"),
                        GiNaC::symbol("qN")};
  GiNaC::lst eqs, vars;
  for (Action a : de::kActions) {
    ex rhs = 0;
    for (const Entry& t : transitions(w, a)) {
      const ex v_next = t.next == 0 ? ex(q[static_cast<int>(b)]) : ex(0);
      rhs += t.p * (wd * t.rd + we * t.re + gam() * v_next);
    }
    eqs.append(q[static_cast<int>(a)] == rhs);
    vars.append(q[static_cast<int>(a)]);
  }
  const ex sol = GiNaC::lsolve(eqs, vars);
  std::array<ex, 4> out;
  for (Action a : de::kActions)
    out[static_cast<int>(a)] = ex(q[static_cast<int>(a)]).subs(sol).normal();
  return out;
}

/// Certifies q[b] - q[a] >= 0 on D for all a.
void certify_argmax(Report& rep, const std::string& what, const std::array<ex, 4>& q, Action b) {
  for (Action a : de::kActions) {
    if (a == b) continue;
    const ex diff = (q[static_cast<int>(b)] - q[static_cast<int>(a)]).normal();
    const SignCertificate c = certify_sign(diff);
    rep.check(implies_nonneg(c.sign),
              what + ": Q(" + de::action_name(b) + ") - Q(" + de::action_name(a) +
                  ") = " + show(GiNaC::factor(diff)) + "  certified " + sign_name(c.sign) + " on D",
              c.explanation);
  }
}

void prove(Report& rep, const RewardSet& w) {
  std::cout << "\n=== reward set '" << w.name << "': L=" << w.L << " U_d=" << w.Ud
            << " U_e=" << w.Ue << " R=" << w.R << " ===\n";
  de::DollarsEurosParams<ex> P{eps(), gam(), w.L, w.Ud, w.Ue, w.R};

  // selfish, per component
  const struct {
    Component j;
    int wd, we;
    Action b;
  } comps[] = {{Component::Dollars, 1, 0, w.argmax_d}, {Component::Euros, 0, 1, w.argmax_e}};
  for (const auto& c : comps) {
    const std::string name = std::string("Q~_") + de::component_name(c.j);
    std::cout << "-- " << name << " (eq. 3), claimed argmax " << de::action_name(c.b) << "\n";
    const auto q = solve(w, c.wd, c.we, c.b);
    certify_argmax(rep, name, q, c.b);
    for (Action a : de::kActions) {
      const ex closed = de::selfish_q(P, c.j, a);
      rep.check(same(q[static_cast<int>(a)], closed), name + "(s0," + de::action_name(a) +
                                                          ") = " + show(q[static_cast<int>(a)]) +
                                                          "  == analytic selfish_q");
    }
    rep.check(same(q[static_cast<int>(c.b)], de::selfish_value(P, c.j)),
              "V~_" + std::string(de::component_name(c.j)) + " == analytic selfish_value");
  }

  // optimal total Q* (eq. 1)
  std::cout << "-- Q* (eq. 1), claimed argmax " << de::action_name(w.argmax_total) << "\n";
  const auto qs = solve(w, 1, 1, w.argmax_total);
  certify_argmax(rep, "Q*", qs, w.argmax_total);
  for (Action a : de::kActions)
    rep.check(same(qs[static_cast<int>(a)], de::optimal_q(P, a)),
              std::string("Q*(s0,") + de::action_name(a) + ") = " + show(qs[static_cast<int>(a)]) +
                  "  == analytic optimal_q");
  rep.check(same(qs[static_cast<int>(w.argmax_total)], de::optimal_value(P)),
            "V* == analytic optimal_value");

  // Q*_j = Q_j^{pi*} (eq. 4), pi*(s0) = argmax_total
  std::array<ex, 4> sum{0, 0, 0, 0};
  for (const auto& c : comps) {
    const std::string name = std::string("Q*_") + de::component_name(c.j);
    const auto q = solve(w, c.wd, c.we, w.argmax_total);
    for (Action a : de::kActions) {
      sum[static_cast<int>(a)] += q[static_cast<int>(a)];
      rep.check(
          same(q[static_cast<int>(a)], de::component_optimal_q_given(P, c.j, w.argmax_total, a)),
          name + "(s0," + de::action_name(a) + ") = " + show(q[static_cast<int>(a)]) +
              "  == analytic component_optimal_q");
    }
  }
  for (Action a : de::kActions)
    rep.check(same(sum[static_cast<int>(a)], qs[static_cast<int>(a)]),
              std::string("decomposition: Q*_d + Q*_e == Q* at ") + de::action_name(a));
}

}  // namespace

int main() {
  Report rep;
  std::cout << "Dollars-and-euros: symbolic Bellman fixed points vs analytic/dollars_euros.hpp\n"
               "Domain D: eps in [0,1], gamma in (0,1). Sign certificates: see "
               "proofs/dollars_euros_proof_util.hpp\n";
  const ex f35 = ex(3) / 5;
  const RewardSet sets[] = {
      {"paper", 1, f35, f35, 1, Action::Left, Action::Right, Action::Up},
      {"asymmetric", 2, ex(1) / 2, ex(1) / 3, 1, Action::Left, Action::Right, Action::Left},
      {"no-conflict", ex(1) / 2, 1, 1, ex(1) / 2, Action::Up, Action::Up, Action::Up},
  };
  for (const RewardSet& w : sets) prove(rep, w);
  return rep.finish("dollars_euros_fixed_points");
}

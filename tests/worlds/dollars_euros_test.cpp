// Tests of the dollars-and-euros world (src/worlds/dollars_euros) and of its closed forms
// (analytic/dollars_euros.hpp). The reference here is independent of the closed forms: the
// exact model from dollars_euros_mdp() is read entry by entry and every deterministic
// stationary policy is evaluated exactly (one decision state: V^b = sum p r / (1 - gamma
// P(s0|s0,b))); optimal and selfish values are the best policy values (an optimal
// deterministic stationary policy exists for gamma < 1), and Q-values are one Bellman
// backup of those values. Exact paths compare mpq_class with ==.
#include <rapidcheck.h>
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>

#include "qdecomp/analytic/dollars_euros.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"

using namespace qdecomp;
namespace de = qdecomp::analytic::dollars_euros;
using de::Action;
using de::Component;

namespace {

/// Exact reference computed from the model alone.
struct Reference {
  // values of the stationary policy b at s0, per component
  std::array<std::array<Rational, 2>, 4> policy_value;
  std::array<Rational, 2> selfish_value;               // V~_j = max_b V_j^b
  Rational optimal_value;                              // V* = max_b sum_j V_j^b
  std::array<std::array<Rational, 4>, 2> selfish_q;    // Q~_j(s0, a)
  std::array<Rational, 4> optimal_q;                   // Q*(s0, a)
  std::array<std::array<Rational, 4>, 2> component_q;  // Q*_j(s0, a) = Q_j^{pi*}
  int pi_star = -1, pi_tilde = -1;                     // lowest-index tie rule
  unsigned optimal_set = 0, selfish_set = 0;
};

/// sum_e p_e [r_j(e) + gamma * (next == s0 ? c : 0)] for pair (s0, a).
Rational backup(const DecomposedMdp<Rational>& m, int a, int j, const Rational& c) {
  Rational out = 0;
  const auto p = m.pair(kDollarsEurosS0, a);
  for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
    Rational cont = m.next_state(e) == kDollarsEurosS0 ? Rational(m.gamma() * c) : Rational(0);
    out += m.probability(e) * (m.reward(e, j) + cont);
  }
  return out;
}

Reference reference(const DecomposedMdp<Rational>& m) {
  Reference R;
  for (int b = 0; b < 4; ++b) {
    const auto p = m.pair(kDollarsEurosS0, b);
    Rational stay = 0;
    std::array<Rational, 2> paid{0, 0};
    for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
      if (m.next_state(e) == kDollarsEurosS0) stay += m.probability(e);
      for (int j = 0; j < 2; ++j) paid[j] += m.probability(e) * m.reward(e, j);
    }
    for (int j = 0; j < 2; ++j) R.policy_value[b][j] = paid[j] / (1 - m.gamma() * stay);
  }
  R.optimal_value = R.policy_value[0][0] + R.policy_value[0][1];
  for (int j = 0; j < 2; ++j) R.selfish_value[j] = R.policy_value[0][j];
  for (int b = 1; b < 4; ++b) {
    R.optimal_value =
        std::max(R.optimal_value, Rational(R.policy_value[b][0] + R.policy_value[b][1]));
    for (int j = 0; j < 2; ++j)
      R.selfish_value[j] = std::max(R.selfish_value[j], R.policy_value[b][j]);
  }
  for (int a = 0; a < 4; ++a) {
    // Q*(s0,a) = sum_e p [r_d + r_e + gamma V*(s')]
    Rational q = 0;
    const auto p = m.pair(kDollarsEurosS0, a);
    for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
      Rational cont =
          m.next_state(e) == kDollarsEurosS0 ? Rational(m.gamma() * R.optimal_value) : Rational(0);
      q += m.probability(e) * (m.reward(e, 0) + m.reward(e, 1) + cont);
    }
    R.optimal_q[a] = q;
    for (int j = 0; j < 2; ++j) R.selfish_q[j][a] = backup(m, a, j, R.selfish_value[j]);
  }
  auto argmax = [](const std::array<Rational, 4>& q, unsigned& set) {
    Rational best = *std::max_element(q.begin(), q.end());
    int first = -1;
    for (int a = 0; a < 4; ++a)
      if (q[a] == best) {
        set |= 1u << a;
        if (first < 0) first = a;
      }
    return first;
  };
  R.pi_star = argmax(R.optimal_q, R.optimal_set);
  std::array<Rational, 4> sum;
  for (int a = 0; a < 4; ++a) sum[a] = R.selfish_q[0][a] + R.selfish_q[1][a];
  R.pi_tilde = argmax(sum, R.selfish_set);
  for (int j = 0; j < 2; ++j)
    for (int a = 0; a < 4; ++a) R.component_q[j][a] = backup(m, a, j, R.policy_value[R.pi_star][j]);
  return R;
}

de::DollarsEurosParams<Rational> params(const DollarsEurosOptions& o) {
  return {o.epsilon, o.gamma, o.left_dollars, o.up_dollars, o.up_euros, o.right_euros};
}

/// Every closed form against the reference, exactly. Returns a description of the first
/// disagreement, or an empty string.
std::string compare(DollarsEurosOptions o) {
  for (Rational* q :
       {&o.epsilon, &o.gamma, &o.left_dollars, &o.up_dollars, &o.up_euros, &o.right_euros})
    q->canonicalize();
  const auto m = dollars_euros_mdp(o);
  const Reference R = reference(m);
  const auto p = params(o);
  const std::string at =
      " at eps=" + format_rational(o.epsilon) + " gamma=" + format_rational(o.gamma) +
      " rewards=(" + format_rational(o.left_dollars) + "," + format_rational(o.up_dollars) + "," +
      format_rational(o.up_euros) + "," + format_rational(o.right_euros) + ")";
  if (de::optimal_value(p) != R.optimal_value) return "V*" + at;
  for (Component j : de::kComponents) {
    const int jj = static_cast<int>(j);
    if (de::selfish_value(p, j) != R.selfish_value[jj]) return "V~_j" + at;
    for (Action a : de::kActions) {
      const int aa = static_cast<int>(a);
      if (de::selfish_q(p, j, a) != R.selfish_q[jj][aa])
        return std::string("Q~_j ") + de::action_name(a) + at;
      if (de::component_optimal_q(p, j, a) != R.component_q[jj][aa])
        return std::string("Q*_j ") + de::action_name(a) + at;
      for (Action b : de::kActions)
        if (de::policy_value(p, j, b) != R.policy_value[static_cast<int>(b)][jj])
          return "V_j^b" + at;
    }
  }
  for (Action a : de::kActions)
    if (de::optimal_q(p, a) != R.optimal_q[static_cast<int>(a)]) return "Q*" + at;
  if (de::optimal_action_set(p).bits != R.optimal_set) return "argmax Q*" + at;
  if (de::selfish_action_set(p).bits != R.selfish_set) return "argmax Q~" + at;
  if (static_cast<int>(de::pi_star(p)) != R.pi_star) return "pi*" + at;
  if (static_cast<int>(de::pi_tilde(p)) != R.pi_tilde) return "pi~" + at;
  const Rational loss =
      R.optimal_value - R.policy_value[R.pi_tilde][0] - R.policy_value[R.pi_tilde][1];
  if (de::selfish_loss(p) != loss) return "loss" + at;
  if (loss < 0) return "negative loss" + at;
  for (Component j : de::kComponents)
    if (de::selfish_policy_value(p, j) != R.policy_value[R.pi_tilde][static_cast<int>(j)])
      return "V_j^{pi~}" + at;
  const bool noop_region = R.selfish_set == (1u << 3);
  if (de::in_noop_region(p) != noop_region) return "in_noop_region" + at;
  // NoOp against each move: sign of Q~(NoOp) - Q~(a) is the sign of noop_margin (eps < 1)
  if (o.epsilon < 1)
    for (Action a : de::kMoves) {
      const Rational d = R.selfish_q[0][3] + R.selfish_q[1][3] -
                         R.selfish_q[0][static_cast<int>(a)] - R.selfish_q[1][static_cast<int>(a)];
      if (sgn(d) != sgn(de::noop_margin(p, a))) return "noop_margin sign" + at;
    }
  return {};
}

Rational rational_in(int lo_num, int n, int hi_num) {  // lo_num/n .. hi_num/n, exact
  Rational q(*rc::gen::inRange(lo_num, hi_num + 1), n);
  q.canonicalize();
  return q;
}

}  // namespace

TEST_CASE("dollars_euros_mdp has the world's transitions", "[dollars-euros]") {
  const DollarsEurosOptions o;  // eps = 1/10, gamma = 9/10
  const auto m = dollars_euros_mdp(o);
  REQUIRE(m.num_states() == 4);
  REQUIRE(m.num_actions() == 4);
  REQUIRE(m.component_names() == std::vector<std::string>{"dollars", "euros"});
  REQUIRE(m.action_names() == std::vector<std::string>{"Left", "Up", "Right", "NoOp"});
  REQUIRE(m.state_names() == std::vector<std::string>{"s0", "S_L", "S_U", "S_R"});
  REQUIRE(m.gamma() == Rational(9, 10));
  REQUIRE(!m.is_terminal(0));
  for (int s = 1; s < 4; ++s) REQUIRE(m.is_terminal(s));
  const int target[] = {kDollarsEurosSL, kDollarsEurosSU, kDollarsEurosSR};
  const Rational rd[] = {1, Rational(3, 5), 0}, re[] = {0, Rational(3, 5), 1};
  for (int a = 0; a < 3; ++a) {
    const auto p = m.pair(0, a);
    REQUIRE(m.row_end(p) - m.row_begin(p) == 2);
    const auto e0 = m.row_begin(p), e1 = e0 + 1;  // sorted by next state: s0 first
    CHECK(m.next_state(e0) == 0);
    CHECK(m.probability(e0) == Rational(1, 10));
    CHECK(m.reward(e0, 0) == 0);
    CHECK(m.reward(e0, 1) == 0);
    CHECK(m.next_state(e1) == target[a]);
    CHECK(m.probability(e1) == Rational(9, 10));
    CHECK(m.reward(e1, 0) == rd[a]);
    CHECK(m.reward(e1, 1) == re[a]);
  }
  const auto pn = m.pair(0, kDollarsEurosNoOp);
  REQUIRE(m.row_end(pn) - m.row_begin(pn) == 1);
  CHECK(m.next_state(m.row_begin(pn)) == 0);
  CHECK(m.probability(m.row_begin(pn)) == 1);
  CHECK(m.reward(m.row_begin(pn), 0) == 0);
  CHECK(m.reward(m.row_begin(pn), 1) == 0);
}

TEST_CASE("dollars_euros_mdp omits zero-probability entries at eps = 0 and eps = 1",
          "[dollars-euros]") {
  DollarsEurosOptions o;
  o.epsilon = 0;
  auto m = dollars_euros_mdp(o);
  for (int a = 0; a < 3; ++a) {
    const auto p = m.pair(0, a);
    REQUIRE(m.row_end(p) - m.row_begin(p) == 1);
    CHECK(m.next_state(m.row_begin(p)) != 0);
    CHECK(m.probability(m.row_begin(p)) == 1);
  }
  o.epsilon = 1;
  m = dollars_euros_mdp(o);
  for (int a = 0; a < 4; ++a) {
    const auto p = m.pair(0, a);
    REQUIRE(m.row_end(p) - m.row_begin(p) == 1);
    CHECK(m.next_state(m.row_begin(p)) == 0);
  }
}

TEST_CASE("DollarsEurosOptions::validate names the bad field", "[dollars-euros]") {
  auto bad = [](auto mutate) {
    DollarsEurosOptions o;
    mutate(o);
    return o;
  };
  REQUIRE_THROWS_WITH(bad([](auto& o) { o.epsilon = Rational(-1, 10); }).validate(),
                      Catch::Contains("epsilon"));
  REQUIRE_THROWS_WITH(bad([](auto& o) { o.epsilon = Rational(11, 10); }).validate(),
                      Catch::Contains("epsilon"));
  REQUIRE_THROWS_WITH(bad([](auto& o) { o.gamma = 0; }).validate(), Catch::Contains("gamma"));
  REQUIRE_THROWS_WITH(bad([](auto& o) { o.gamma = 1; }).validate(), Catch::Contains("gamma"));
  REQUIRE_THROWS_WITH(bad([](auto& o) { o.left_dollars = -1; }).validate(),
                      Catch::Contains("left_dollars"));
  REQUIRE_THROWS_WITH(bad([](auto& o) { o.up_dollars = -1; }).validate(),
                      Catch::Contains("up_dollars"));
  REQUIRE_THROWS_WITH(bad([](auto& o) { o.up_euros = -1; }).validate(),
                      Catch::Contains("up_euros"));
  REQUIRE_THROWS_WITH(bad([](auto& o) { o.right_euros = -1; }).validate(),
                      Catch::Contains("right_euros"));
  REQUIRE_THROWS_AS(dollars_euros_mdp(bad([](auto& o) { o.gamma = 2; })), InputError);
  REQUIRE_NOTHROW(DollarsEurosOptions{}.validate());
  REQUIRE_NOTHROW(bad([](auto& o) { o.epsilon = 1; }).validate());
  REQUIRE_NOTHROW(bad([](auto& o) { o.epsilon = 0; }).validate());
}

TEST_CASE("closed forms equal the exact policy-enumeration reference on a rational grid",
          "[dollars-euros]") {
  for (int k = 0; k <= 20; ++k)
    for (int m = 1; m <= 19; ++m) {
      DollarsEurosOptions o;
      o.epsilon = Rational(k, 20);
      o.gamma = Rational(m, 20);
      INFO(compare(o));
      REQUIRE(compare(o).empty());
    }
}

TEST_CASE("paper's rewards: key values at the default options", "[dollars-euros]") {
  const auto p = params(DollarsEurosOptions{});  // eps = 1/10, gamma = 9/10
  // V~_d = (1-eps)/(1-eps gamma) = (9/10)/(91/100) = 90/91
  CHECK(de::selfish_value(p, Component::Dollars) == Rational(90, 91));
  // Q~_d(Up) = (1-eps)(3/5 + eps gamma/(1-eps gamma)): NOT the printed (1-eps)(0.6 +
  // ge(1-e)/(1-ge))
  CHECK(de::selfish_q(p, Component::Dollars, Action::Up) ==
        Rational(9, 10) * (Rational(3, 5) + Rational(9, 100) / Rational(91, 100)));
  // Q*_d(Up) = 0.6(1-eps)/(1-gamma eps), not the printed 0.6 eps/(1-gamma eps)
  CHECK(de::component_optimal_q(p, Component::Dollars, Action::Up) ==
        Rational(3, 5) * Rational(9, 10) / Rational(91, 100));
  CHECK(de::pi_star(p) == Action::Up);
  CHECK(de::pi_tilde(p) == Action::NoOp);  // 9/10 > 3/(5 - 1/5) = 5/8
  CHECK(de::noop_boundary_gamma(p) == Rational(5, 8));
  CHECK(de::selfish_loss(p) == de::optimal_value(p));
  CHECK(de::optimal_value(p) == Rational(6, 5) * Rational(90, 91));
}

TEST_CASE("analytic closed forms instantiate with double", "[dollars-euros]") {
  de::DollarsEurosParams<double> p{0.1, 0.9};
  CHECK(de::selfish_q(p, Component::Dollars, Action::Left) == Approx(0.9 / 0.91).epsilon(1e-14));
  CHECK(de::pi_tilde(p) == Action::NoOp);
  CHECK(de::noop_boundary_gamma(p) == Approx(0.625).epsilon(1e-14));
}

TEST_CASE("closed forms equal the exact reference at random rationals (RapidCheck)",
          "[dollars-euros]") {
  rc::prop("paper's rewards, eps in [0,1], gamma in (0,1)", [] {
    const int n = *rc::gen::inRange(1, 60);
    DollarsEurosOptions o;
    o.epsilon = rational_in(0, n, n);
    const int d = *rc::gen::inRange(2, 60);
    o.gamma = rational_in(1, d, d - 1);
    const std::string why = compare(o);
    RC_ASSERT(why.empty());
    // the exact region: NoOp iff eps < 1 and gamma > 3/(5 - 2 eps)
    const bool region = o.epsilon < 1 && o.gamma * (5 - 2 * o.epsilon) > 3;
    RC_ASSERT(de::in_noop_region(params(o)) == region);
  });
  rc::prop("general non-negative rewards", [] {
    const int n = *rc::gen::inRange(1, 30);
    DollarsEurosOptions o;
    o.epsilon = rational_in(0, n, n);
    const int d = *rc::gen::inRange(2, 30);
    o.gamma = rational_in(1, d, d - 1);
    auto reward = [] {
      Rational q(*rc::gen::inRange(0, 13), *rc::gen::inRange(1, 7));
      q.canonicalize();
      return q;
    };
    o.left_dollars = reward();
    o.up_dollars = reward();
    o.up_euros = reward();
    o.right_euros = reward();
    const std::string why = compare(o);
    RC_ASSERT(why.empty());
  });
  rc::prop("eps at the degenerate boundaries 0 and 1", [] {
    DollarsEurosOptions o;
    o.epsilon = *rc::gen::element(0, 1);
    const int d = *rc::gen::inRange(2, 60);
    o.gamma = rational_in(1, d, d - 1);
    RC_ASSERT(compare(o).empty());
    if (o.epsilon == 1) {  // nothing can move: every action ties at 0, the tie rule picks Left
      RC_ASSERT(de::selfish_action_set(params(o)).size() == 4);
      RC_ASSERT(de::pi_star(params(o)) == Action::Left);
      RC_ASSERT(de::optimal_value(params(o)) == 0);
    }
  });
}

// The solvers' threads (solvers/parallel.hpp): the same results, bitwise, for 1, 2 and 3
// threads, on models large enough that the loops are split (the Jacobi sweep splits above
// 2 x 16384 / A states, Q from V above 2 x 16384 pairs).
#include <catch2/catch.hpp>

#include <bit>
#include <cstdint>
#include <string>
#include <vector>

#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/parallel.hpp"
#include "qdecomp/solvers/references.hpp"
#include "qdecomp/worlds/random_mdp.hpp"

using namespace qdecomp;

namespace {

std::vector<std::uint64_t> bits(const std::vector<double>& v) {
  std::vector<std::uint64_t> out;
  for (double x : v) out.push_back(std::bit_cast<std::uint64_t>(x));
  return out;
}

struct Threads {
  explicit Threads(int n) { set_solver_threads(n); }
  ~Threads() { set_solver_threads(1); }
};

}  // namespace

TEST_CASE("solver threads: bitwise the same values - policies and certificates", "[solvers]") {
  RandomMdpOptions ro;
  ro.states = 20000;
  ro.actions = 4;
  ro.successors = 3;
  ro.components = 2;
  ro.seed = 7;
  ro.gamma = Rational(95, 100);
  const auto mdp = random_mdp_double(ro);
  {
    // a generated parameter: a failure names the method
    const OptimalMethod method =
        GENERATE(OptimalMethod::value_iteration, OptimalMethod::policy_iteration);
    INFO("method: " << to_string(method));
    OptimalOptions o;
    o.method = method;
    o.tolerance = 1e-8;
    std::vector<std::vector<std::uint64_t>> q, qj, qt;
    std::vector<std::vector<int>> pi;
    std::vector<double> bound;
    for (int t : {1, 2, 3}) {
      Threads use(t);
      const auto opt = optimal_components(mdp, o);
      const auto sel = selfish_components(mdp, o, &opt.total);
      q.push_back(bits(opt.total.q));
      qj.push_back(bits(opt.components.q));
      std::vector<double> tilde;
      for (const auto& c : sel.selfish) tilde.insert(tilde.end(), c.q.begin(), c.q.end());
      qt.push_back(bits(tilde));
      pi.push_back(sel.policy);
      bound.push_back(opt.certificate.bound);
      CHECK(opt.certificate.meets_request());
    }
    for (std::size_t k = 1; k < q.size(); ++k) {
      CHECK(q[k] == q[0]);
      CHECK(qj[k] == qj[0]);
      CHECK(qt[k] == qt[0]);
      CHECK(pi[k] == pi[0]);
      CHECK(bound[k] == bound[0]);
    }
  }
  CHECK_THROWS_AS(set_solver_threads(0), InputError);
}

namespace {

/// Every number of both references, bitwise, with the policies, ties and certificates' text.
struct Fingerprint {
  std::vector<std::vector<std::uint64_t>> numbers;
  std::vector<std::vector<int>> policies;
  std::vector<std::string> certificates;
  bool operator==(const Fingerprint&) const = default;
};

std::string describe(const Certificate& c) {
  return std::string(to_string(c.status)) + "|" + to_string(c.accuracy) + "|" +
         std::to_string(std::bit_cast<std::uint64_t>(c.bound)) + "|" + c.method + "|" + c.message;
}

Fingerprint fingerprint(const OptimalComponents<double>& o, const SelfishComponents<double>& s) {
  Fingerprint f;
  f.numbers = {bits(o.total.q),         bits(o.total.v),          bits(o.components.q),
               bits(o.components.v),    bits(o.range_lo),         bits(o.range_hi),
               bits(s.policy_values.q), bits(s.policy_values.v),  bits(s.loss),
               bits(s.optimal_total.v), bits(o.evaluation_bound), bits(s.tie_gap)};
  for (const auto& c : s.selfish) f.numbers.push_back(bits(c.q));
  f.policies = {o.total.policy, s.policy, s.optimal_total.policy};
  for (const auto& t : s.tied) f.policies.push_back(t);
  f.certificates = {describe(o.certificate), describe(o.components.certificate),
                    describe(s.certificate), describe(s.policy_values.certificate), s.tie_rule};
  for (const auto& c : s.selfish) f.certificates.push_back(describe(c.certificate));
  return f;
}

}  // namespace

TEST_CASE("all_references: bitwise optimal_components then selfish_components - any threads",
          "[solvers][heavy]") {
  // discounted (K = 2 and 3) and undiscounted with terminal states (the SSP solvers, pi~ made
  // proper or improper); 3 and 4 threads exceed the K + 1 first tasks for K = 2
  std::vector<DecomposedMdp<double>> models;
  for (int k : {2, 3}) {
    RandomMdpOptions ro;
    ro.states = 1000;
    ro.actions = 3;
    ro.successors = 3;
    ro.components = k;
    ro.seed = 11 + k;
    models.push_back(random_mdp_double(ro));
  }
  {
    RandomMdpOptions ro;
    ro.states = 800;
    ro.actions = 3;
    ro.successors = 2;
    ro.components = 2;
    ro.seed = 5;
    ro.gamma = Rational(1);
    ro.terminal_states = 3;
    models.push_back(random_mdp_double(ro));
  }
  for (const auto& mdp : models) {
    OptimalOptions o;
    o.tolerance = 1e-8;
    const auto serial_optimal = optimal_components(mdp, o);
    const auto serial_selfish = selfish_components(mdp, o, &serial_optimal.total);
    const Fingerprint want = fingerprint(serial_optimal, serial_selfish);
    for (int t : {1, 2, 3, 4}) {
      Threads use(t);
      for (int repeat = 0; repeat < (t == 2 ? 2 : 1); ++repeat) {  // whichever finishes first
        const auto both = all_references(mdp, o);
        CHECK(fingerprint(both.optimal, both.selfish) == want);
      }
    }
  }
}

TEST_CASE("solver threads: iterative policy evaluation and its certificate bitwise the same",
          "[solvers][heavy]") {
  // without terminal states (no all-ones column: one or three columns) and with them (ones
  // column: two or four columns, the last the general loop), one and three components; 40000 rows:
  // the sweep is split into blocks of 8192 rows and more, and the certificate's per-state passes
  // into blocks of 16384 states and more
  for (int terminals : {0, 5})
    for (int k : {1, 3}) {
      RandomMdpOptions ro;
      ro.states = 40000;
      ro.actions = 3;
      ro.successors = 4;
      ro.components = k;
      ro.seed = 21 + k;
      ro.gamma = Rational(97, 100);
      ro.terminal_states = terminals;
      const auto mdp = random_mdp_double(ro);
      std::vector<int> pi(mdp.num_states(), -1);
      for (int s = 0; s < mdp.num_states(); ++s)
        if (!mdp.is_terminal(s)) pi[s] = s % 3;
      const auto policy = Policy<double>::deterministic(mdp, pi);
      EvaluationOptions eo;
      eo.method = LinearMethod::iterative;
      eo.tolerance = 1e-9;
      std::vector<std::vector<std::uint64_t>> q, v;
      std::vector<std::uint64_t> bound;
      for (int t : {1, 2, 3}) {
        Threads use(t);
        const auto e = evaluate_policy(mdp, policy, eo);
        REQUIRE(e.certificate.meets_request());
        q.push_back(bits(e.q));
        v.push_back(bits(e.v));
        bound.push_back(std::bit_cast<std::uint64_t>(e.certificate.bound));
      }
      for (std::size_t i = 1; i < q.size(); ++i) {
        CHECK(q[i] == q[0]);
        CHECK(v[i] == v[0]);
        CHECK(bound[i] == bound[0]);
      }
    }
}

// Tests of worlds/random_mdp.hpp: validation, determinism, the documented draw order,
// rational/double agreement, and uniformity of the successor sets.
#include <catch2/catch.hpp>

#include <algorithm>
#include <boost/math/distributions/chi_squared.hpp>
#include <chrono>
#include <map>
#include <set>
#include <vector>

#include "qdecomp/random/rng.hpp"
#include "qdecomp/worlds/random_mdp.hpp"

using namespace qdecomp;

namespace {

RandomMdpOptions small_options(uint64_t seed) {
  RandomMdpOptions o;
  o.states = 40;
  o.actions = 3;
  o.successors = 4;
  o.components = 3;
  o.seed = seed;
  o.terminal_states = 5;
  return o;
}

template <class A, class B>
void require_same_model(const DecomposedMdp<A>& x, const DecomposedMdp<B>& y) {
  REQUIRE(x.num_states() == y.num_states());
  REQUIRE(x.num_actions() == y.num_actions());
  REQUIRE(x.num_components() == y.num_components());
  REQUIRE(x.num_entries() == y.num_entries());
  REQUIRE(x.gamma() == y.gamma());
  REQUIRE(x.name() == y.name());
  for (int s = 0; s < x.num_states(); ++s) REQUIRE(x.is_terminal(s) == y.is_terminal(s));
  for (int64_t p = 0; p < x.num_pairs(); ++p) {
    REQUIRE(x.row_begin(p) == y.row_begin(p));
    REQUIRE(x.row_end(p) == y.row_end(p));
  }
  for (int64_t e = 0; e < x.num_entries(); ++e) {
    REQUIRE(x.next_state(e) == y.next_state(e));
    REQUIRE(x.probability(e) == y.probability(e));
    for (int j = 0; j < x.num_components(); ++j) REQUIRE(x.reward(e, j) == y.reward(e, j));
  }
}

/// n / d in lowest terms (gmpxx's two-argument constructor does not canonicalize).
Rational q(long n, long d) {
  Rational r(n, d);
  r.canonicalize();
  return r;
}

double chi_square_threshold(int df) {
  boost::math::chi_squared dist(df);
  return boost::math::quantile(boost::math::complement(dist, 1e-9));
}

}  // namespace

TEST_CASE("RandomMdpOptions::validate names the bad field", "[worlds]") {
  auto expect_bad = [](auto mutate, const char* field) {
    RandomMdpOptions o;
    mutate(o);
    CHECK_THROWS_WITH(o.validate(),
                      Catch::StartsWith(std::string("RandomMdpOptions.") + field + ":"));
    CHECK_THROWS_AS(random_mdp(o), InputError);
    CHECK_THROWS_AS(random_mdp_double(o), InputError);
  };
  expect_bad([](RandomMdpOptions& o) { o.states = 0; }, "states");
  expect_bad([](RandomMdpOptions& o) { o.actions = 0; }, "actions");
  expect_bad([](RandomMdpOptions& o) { o.successors = 0; }, "successors");
  expect_bad([](RandomMdpOptions& o) { o.successors = 11; }, "successors");
  expect_bad([](RandomMdpOptions& o) { o.components = 0; }, "components");
  expect_bad([](RandomMdpOptions& o) { o.gamma = 0; }, "gamma");
  expect_bad([](RandomMdpOptions& o) { o.gamma = Rational(11, 10); }, "gamma");
  expect_bad([](RandomMdpOptions& o) { o.terminal_states = 10; }, "terminal_states");
  expect_bad([](RandomMdpOptions& o) { o.terminal_states = -1; }, "terminal_states");
  expect_bad([](RandomMdpOptions& o) { o.weight_max = 0; }, "weight_max");
  expect_bad([](RandomMdpOptions& o) { o.reward_max = -1; }, "reward_max");
  expect_bad([](RandomMdpOptions& o) { o.reward_denominator = 0; }, "reward_denominator");
  RandomMdpOptions ok;
  CHECK_NOTHROW(ok.validate());
  ok.gamma = 1;
  ok.successors = ok.states;
  ok.terminal_states = ok.states - 1;
  CHECK_NOTHROW(random_mdp(ok));
}

TEST_CASE("random_mdp: sizes - validity and ranges", "[worlds]") {
  const RandomMdpOptions o = small_options(7);
  const auto m = random_mdp(o);
  CHECK(m.num_states() == 40);
  CHECK(m.num_actions() == 3);
  CHECK(m.num_components() == 3);
  CHECK(m.component_names() == std::vector<std::string>{"r0", "r1", "r2"});
  CHECK(m.gamma() == Rational(9, 10));
  CHECK(m.num_entries() == 35 * 3 * 4);
  bool into_terminal = false, self_loop = false;
  for (int s = 0; s < 40; ++s) {
    CHECK(m.is_terminal(s) == (s >= 35));
    for (int a = 0; a < 3; ++a) {
      const auto p = m.pair(s, a);
      if (s >= 35) {
        CHECK(m.row_begin(p) == m.row_end(p));
        continue;
      }
      REQUIRE(m.row_end(p) - m.row_begin(p) == 4);
      Rational sum = 0;
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
        sum += m.probability(e);
        // w / W with 1 <= w <= 1000 and W <= 4000: so p >= 1/4000 and p*W is an integer
        CHECK(m.probability(e) >= Rational(1, 4000));
        into_terminal = into_terminal || m.is_terminal(m.next_state(e));
        self_loop = self_loop || m.next_state(e) == s;
        for (int j = 0; j < 3; ++j) {
          const Rational r100 = m.reward(e, j) * 100;
          CHECK(r100.get_den() == 1);
          CHECK(abs(r100) <= 100);
        }
      }
      CHECK(sum == 1);
    }
  }
  // with 420 entries over 40 states, never hitting a terminal state (5/40) or a self loop
  // (probability 4/40 per row) has probability < (35/40)^420 resp. (36/40)^105: below 1e-4.
  CHECK(into_terminal);
  CHECK(self_loop);
}

TEST_CASE("random_mdp follows the documented draw order", "[worlds]") {
  // A straightforward re-implementation of the procedure in worlds/random_mdp.hpp (Floyd with
  // a std::set, Rationals built from the integer draws) for the whole model.
  RandomMdpOptions o = small_options(123);
  o.weight_max = 7;  // small weights make coinciding weights (and reduced fractions) common
  const auto m = random_mdp(o);
  Rng g = derive_stream(123, 0, Purpose::kModel);
  for (int s = 0; s < o.states - o.terminal_states; ++s)
    for (int a = 0; a < o.actions; ++a) {
      std::set<int> chosen;
      for (int j = o.states - o.successors; j < o.states; ++j) {
        const int t = static_cast<int>(uniform_below(g, j + 1));
        chosen.insert(chosen.count(t) ? j : t);
      }
      std::vector<int> next(chosen.begin(), chosen.end());
      std::vector<long> w;
      long W = 0;
      for (int i = 0; i < o.successors; ++i)
        W += w.emplace_back(1 + static_cast<long>(uniform_below(g, 7)));
      const auto p = m.pair(s, a);
      for (int i = 0; i < o.successors; ++i) {
        const auto e = m.row_begin(p) + i;
        REQUIRE(m.next_state(e) == next[i]);
        REQUIRE(m.probability(e) == q(w[i], W));
        for (int j = 0; j < o.components; ++j) {
          const auto n = uniform_int(g, -100, 100);
          REQUIRE(m.reward(e, j) == q(n, 100));
        }
      }
    }
}

TEST_CASE("random_mdp is deterministic in the seed", "[worlds]") {
  const auto a = random_mdp(small_options(42));
  const auto b = random_mdp(small_options(42));
  require_same_model(a, b);
  const auto c = random_mdp(small_options(43));
  int differ = 0;
  for (int64_t e = 0; e < a.num_entries(); ++e) differ += a.next_state(e) != c.next_state(e);
  CHECK(differ > 0);
  // the seed is printed in the model name, for reproduction
  CHECK(a.name() == "random(S=40,A=3,k=4,K=3,seed=42)");
}

TEST_CASE("random_mdp_double equals random_mdp converted to double", "[worlds]") {
  for (uint64_t seed : {1ULL, 2ULL, 0xfeedULL}) {
    RandomMdpOptions o = small_options(seed);
    o.gamma = Rational(99, 100);
    o.reward_denominator = 7;  // rewards n/7 are not exact doubles
    const auto exact = random_mdp(o).convert<double>();
    const auto fast = random_mdp_double(o);
    require_same_model(exact, fast);
    CHECK(exact.representation_error() == 0x1p-53);
    CHECK(fast.representation_error() == 0x1p-53);  // rounded, so certificates widen
  }
}

TEST_CASE("random_mdp_double records rounding exactly when convert<double> does", "[worlds]") {
  // all numbers exact doubles: weights 1 over 4 successors (1/4), rewards n/4, gamma 1/2
  RandomMdpOptions o = small_options(7);
  o.successors = 4;
  o.weight_max = 1;
  o.reward_denominator = 4;
  o.gamma = Rational(1, 2);
  CHECK(random_mdp(o).convert<double>().representation_error() == 0.0);
  CHECK(random_mdp_double(o).representation_error() == 0.0);
  // only gamma rounded
  o.gamma = Rational(9, 10);
  CHECK(random_mdp(o).convert<double>().representation_error() == 0x1p-53);
  CHECK(random_mdp_double(o).representation_error() == 0x1p-53);
  // only the rewards rounded
  o.gamma = Rational(1, 2);
  o.reward_denominator = 10;
  CHECK(random_mdp(o).convert<double>().representation_error() == 0x1p-53);
  CHECK(random_mdp_double(o).representation_error() == 0x1p-53);
  // only the probabilities rounded (weights in [1, 1000] over 4 successors)
  o.reward_denominator = 4;
  o.weight_max = 1000;
  CHECK(random_mdp(o).convert<double>().representation_error() == 0x1p-53);
  CHECK(random_mdp_double(o).representation_error() == 0x1p-53);
}

TEST_CASE("random_mdp successor sets are uniform (chi-square)", "[worlds]") {
  // (1) S = 6, k = 3: each (s, a) row's successor set is an independent uniform draw from the
  // C(6,3) = 20 subsets, so the subset counts over 6 * 4000 rows are multinomial with
  // expected count 1200 each; Pearson's statistic ~ chi2(19), threshold at 1 - 1e-9.
  {
    RandomMdpOptions o;
    o.states = 6;
    o.actions = 4000;
    o.successors = 3;
    o.components = 1;
    o.seed = 2718;
    const auto m = random_mdp_double(o);
    std::map<int, int64_t> count;
    for (int64_t p = 0; p < m.num_pairs(); ++p) {
      int mask = 0;
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e) mask |= 1 << m.next_state(e);
      count[mask]++;
    }
    REQUIRE(count.size() == 20);
    const double expected = static_cast<double>(m.num_pairs()) / 20;
    double stat = 0;
    for (auto [mask, c] : count) stat += (c - expected) * (c - expected) / expected;
    INFO("seed " << o.seed << " chi2 " << stat);
    CHECK(stat < chi_square_threshold(19));
  }
  // (2) S = 50, k = 5, 100000 rows: occurrence counts O_j of each next state. Within a row the
  // indicators are a uniform k-subset, with covariance c (I - J/S), c = (k/S)(1-k/S) S/(S-1);
  // so Pearson's X^2 = sum (O_j - E)^2 / E, E = rows k / S, is asymptotically
  // (S-k)/(S-1) chi2(S-1), and X^2 (S-1)/(S-k) is compared with the chi2(S-1) quantile.
  {
    RandomMdpOptions o;
    o.states = 50;
    o.actions = 2000;
    o.successors = 5;
    o.components = 1;
    o.seed = 1618;
    const auto m = random_mdp_double(o);
    std::vector<int64_t> occ(50, 0);
    for (int64_t e = 0; e < m.num_entries(); ++e) occ[m.next_state(e)]++;
    const double E = static_cast<double>(m.num_pairs()) * 5 / 50;
    double stat = 0;
    for (auto c : occ) stat += (c - E) * (c - E) / E;
    const double scaled = stat * 49 / 45;
    INFO("seed " << o.seed << " scaled chi2 " << scaled);
    CHECK(scaled < chi_square_threshold(49));
  }
}

TEST_CASE("random_mdp speed at 100000 x 9 x 6", "[.][perf]") {
  RandomMdpOptions o;
  o.states = 100000;
  o.actions = 9;
  o.successors = 6;
  o.components = 2;
  o.seed = 1;
  auto t0 = std::chrono::steady_clock::now();
  const auto d = random_mdp_double(o);
  auto t1 = std::chrono::steady_clock::now();
  const auto q = random_mdp(o);
  auto t2 = std::chrono::steady_clock::now();
  CHECK(d.num_entries() == 5'400'000);
  CHECK(q.num_entries() == 5'400'000);
  WARN("double path " << std::chrono::duration<double>(t1 - t0).count() << " s, rational path "
                      << std::chrono::duration<double>(t2 - t1).count() << " s");
}

TEST_CASE("random_mdp: unavailable_every drops the last action's rows - nothing else", "[worlds]") {
  RandomMdpOptions o = small_options(7);
  const auto full = random_mdp(o);
  o.unavailable_every = 3;
  const auto some = random_mdp(o);
  CHECK(some.name() == "random(S=40,A=3,k=4,K=3,seed=7,u=3)");
  const int first_terminal = o.states - o.terminal_states;
  for (int s = 0; s < o.states; ++s)
    for (int a = 0; a < o.actions; ++a) {
      if (s >= first_terminal) continue;
      const bool dropped = a == 2 && s % 3 == 2;
      INFO("s " << s << " a " << a);
      REQUIRE(some.is_available(s, a) == !dropped);
      if (dropped) continue;
      // every other row is the row of the model without unavailable actions
      const auto p = full.pair(s, a), q = some.pair(s, a);
      REQUIRE(full.row_end(p) - full.row_begin(p) == some.row_end(q) - some.row_begin(q));
      for (auto e = full.row_begin(p), f = some.row_begin(q); e < full.row_end(p); ++e, ++f) {
        CHECK(full.next_state(e) == some.next_state(f));
        CHECK(full.probability(e) == some.probability(f));
        for (int j = 0; j < o.components; ++j) CHECK(full.reward(e, j) == some.reward(f, j));
      }
    }
  require_same_model(random_mdp(o).convert<double>(), random_mdp_double(o));
  o.actions = 1;
  CHECK_THROWS_WITH(random_mdp(o), Catch::Contains("unavailable_every: needs at least 2 actions"));
  o.actions = 3;
  o.unavailable_every = -1;
  CHECK_THROWS_WITH(random_mdp(o), Catch::Contains("unavailable_every: must be >= 0"));
}

// Random decomposed MDPs: see worlds/random_mdp.hpp for the exact generation procedure.
#include "qdecomp/worlds/random_mdp.hpp"

#include <algorithm>
#include <bit>
#include <numeric>
#include <string>
#include <vector>

#include "qdecomp/random/rng.hpp"

namespace qdecomp {

namespace {

[[noreturn]] void bad(const char* field, const std::string& what) {
  throw InputError(std::string("RandomMdpOptions.") + field + ": " + what);
}

/// Draws the structure of one (s, a) row: sorted distinct successors, weights, reward numerators.
struct RowDraw {
  std::vector<int> next;
  std::vector<std::int64_t> weight;
  std::vector<int> reward;  // k * K numerators, entry-major
  std::vector<std::uint32_t> stamp;
  std::uint32_t generation = 0;
  std::int64_t total = 0;

  explicit RowDraw(const RandomMdpOptions& o)
      : next(o.successors),
        weight(o.successors),
        reward(static_cast<std::size_t>(o.successors) * o.components),
        stamp(o.states, 0) {}

  void draw(Rng& g, const RandomMdpOptions& o) {
    const int S = o.states, k = o.successors, K = o.components;
    // Floyd's algorithm: a uniform k-subset of {0..S-1} with exactly k draws.
    if (++generation == 0) {
      std::fill(stamp.begin(), stamp.end(), 0);
      generation = 1;
    }
    int n = 0;
    for (int j = S - k; j < S; ++j) {
      int t = static_cast<int>(uniform_below(g, static_cast<std::uint64_t>(j) + 1));
      if (stamp[t] == generation) t = j;
      stamp[t] = generation;
      next[n++] = t;
    }
    std::sort(next.begin(), next.end());
    total = 0;
    for (int i = 0; i < k; ++i) {
      weight[i] =
          1 + static_cast<std::int64_t>(uniform_below(g, static_cast<std::uint64_t>(o.weight_max)));
      total += weight[i];
    }
    for (int i = 0; i < k * K; ++i)
      reward[i] = static_cast<int>(uniform_int(g, -o.reward_max, o.reward_max));
  }
};

std::vector<std::string> component_names(int K) {
  std::vector<std::string> names(K);
  for (int j = 0; j < K; ++j) names[j] = "r" + std::to_string(j);
  return names;
}

std::string model_name(const RandomMdpOptions& o) {
  return "random(S=" + std::to_string(o.states) + ",A=" + std::to_string(o.actions) +
         ",k=" + std::to_string(o.successors) + ",K=" + std::to_string(o.components) +
         ",seed=" + std::to_string(o.seed) +
         (o.unavailable_every > 0 ? ",u=" + std::to_string(o.unavailable_every) : "") + ")";
}

/// Shared driver: Emit(builder, row, s, a) adds the row's transitions; Finish(builder) runs
/// just before build().
template <class Scalar, class Emit, class Finish>
DecomposedMdp<Scalar> generate(const RandomMdpOptions& o, const Scalar& gamma, Emit emit,
                               Finish finish) {
  o.validate();
  DecomposedMdpBuilder<Scalar> b(o.states, o.actions, component_names(o.components));
  b.set_name(model_name(o)).set_gamma(gamma);
  const int first_terminal = o.states - o.terminal_states;
  for (int s = first_terminal; s < o.states; ++s) b.set_terminal(s);
  b.reserve(static_cast<std::size_t>(first_terminal) * o.actions * o.successors);
  Rng g = derive_stream(o.seed, 0, Purpose::kModel);
  RowDraw row(o);
  for (int s = 0; s < first_terminal; ++s)
    for (int a = 0; a < o.actions; ++a) {
      row.draw(g, o);
      if (o.unavailable_every > 0 && a == o.actions - 1 &&
          s % o.unavailable_every == o.unavailable_every - 1)
        b.set_unavailable(s, a);  // drawn all the same: the other rows do not change
      else
        emit(b, row, s, a);
    }
  finish(b);
  return b.build();
}

}  // namespace

void RandomMdpOptions::validate() const {
  if (states < 1) bad("states", "must be >= 1, got " + std::to_string(states));
  if (actions < 1) bad("actions", "must be >= 1, got " + std::to_string(actions));
  if (successors < 1 || successors > states)
    bad("successors",
        "must be in [1, states=" + std::to_string(states) + "], got " + std::to_string(successors));
  if (components < 1) bad("components", "must be >= 1, got " + std::to_string(components));
  if (!(gamma > 0 && gamma <= 1)) bad("gamma", "must be in (0, 1], got " + format_rational(gamma));
  if (terminal_states < 0 || terminal_states >= states)
    bad("terminal_states", "must be in [0, states-1=" + std::to_string(states - 1) + "], got " +
                               std::to_string(terminal_states));
  if (weight_max < 1) bad("weight_max", "must be >= 1, got " + std::to_string(weight_max));
  if (static_cast<double>(weight_max) * successors > 0x1p53)
    bad("weight_max", "weight_max * successors must be <= 2^53 (exact double sums), got " +
                          std::to_string(weight_max) + " * " + std::to_string(successors));
  if (reward_max < 0 || reward_max > 1000000)
    bad("reward_max", "must be in [0, 1000000], got " + std::to_string(reward_max));
  if (reward_denominator < 1)
    bad("reward_denominator", "must be >= 1, got " + std::to_string(reward_denominator));
  if (unavailable_every < 0)
    bad("unavailable_every", "must be >= 0, got " + std::to_string(unavailable_every));
  if (unavailable_every > 0 && actions < 2)
    bad("unavailable_every", "needs at least 2 actions (one stays available)");
  const double entries = static_cast<double>(states - terminal_states) * actions * successors;
  if (entries * components > 4e9)
    bad("states", "model too large: " + std::to_string(entries) + " transitions x " +
                      std::to_string(components) + " components exceeds 4e9 numbers");
}

DecomposedMdp<Rational> random_mdp(const RandomMdpOptions& o) {
  o.validate();
  // Only 2*reward_max+1 distinct rewards: build them once.
  std::vector<Rational> reward_value(2 * static_cast<std::size_t>(o.reward_max) + 1);
  for (int n = -o.reward_max; n <= o.reward_max; ++n) {
    Rational& q = reward_value[n + o.reward_max];
    q = Rational(n, o.reward_denominator);
    q.canonicalize();
  }
  std::vector<Rational> rewards(o.components);
  const int K = o.components;
  return generate<Rational>(
      o, o.gamma,
      [&](DecomposedMdpBuilder<Rational>& b, const RowDraw& row, int s, int a) {
        for (int i = 0; i < o.successors; ++i) {
          // a fresh value each time, moved into the builder (which canonicalizes it)
          Rational p;
          mpq_set_si(p.get_mpq_t(), row.weight[i], static_cast<unsigned long>(row.total));
          for (int j = 0; j < K; ++j)
            rewards[j] = reward_value[row.reward[i * K + j] + o.reward_max];
          b.add_transition(s, a, row.next[i], std::move(p), std::span<const Rational>(rewards));
        }
      },
      [](DecomposedMdpBuilder<Rational>&) {});
}

DecomposedMdp<double> random_mdp_double(const RandomMdpOptions& o) {
  o.validate();
  std::vector<double> reward_value(2 * static_cast<std::size_t>(o.reward_max) + 1);
  const double den = o.reward_denominator;
  // Integers below 2^53 are exact doubles and IEEE division is correctly rounded, so n / den
  // is the double nearest the rational n / den.
  // n / den is exact iff den / gcd(n, den) is a power of two (then n/den = m / 2^e, m < 2^53).
  auto exact_quotient = [](std::int64_t n, std::int64_t d) {
    const std::int64_t g = std::gcd(n, d);
    return std::has_single_bit(static_cast<std::uint64_t>(d / g));
  };
  std::vector<char> reward_rounded(reward_value.size());
  for (int n = -o.reward_max; n <= o.reward_max; ++n) {
    reward_value[n + o.reward_max] = n / den;
    reward_rounded[n + o.reward_max] = !exact_quotient(n, o.reward_denominator);
  }
  const double gamma = to_double_nearest(o.gamma);
  bool rounded = Rational(gamma) != o.gamma;
  std::vector<double> rewards(o.components);
  const int K = o.components;
  return generate<double>(
      o, gamma,
      [&](DecomposedMdpBuilder<double>& b, const RowDraw& row, int s, int a) {
        const double total = static_cast<double>(row.total);
        for (int i = 0; i < o.successors; ++i) {
          for (int j = 0; j < K; ++j) {
            const int at = row.reward[i * K + j] + o.reward_max;
            rewards[j] = reward_value[at];
            rounded = rounded || reward_rounded[at];
          }
          rounded = rounded || !exact_quotient(row.weight[i], row.total);
          b.add_transition(s, a, row.next[i], static_cast<double>(row.weight[i]) / total,
                           std::span<const double>(rewards));
        }
      },
      [&](DecomposedMdpBuilder<double>& b) {
        // certificates then cover the exact rational model random_mdp(o)
        if (rounded) b.set_representation_error(ScalarTraits<double>::conversion_error);
      });
}

}  // namespace qdecomp

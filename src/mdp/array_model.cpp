#include "qdecomp/mdp/array_model.hpp"

#include <cfloat>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <numeric>

#include "qdecomp/mdp/decimal.hpp"

namespace qdecomp {
namespace {

/// The rule of array_model.hpp: at a non-terminal state that has entries for some action, an
/// action without entries is unavailable; a state with none at all is left to the builder,
/// which refuses it, naming it.
template <class Builder, class IsTerminal>
void mark_unavailable(Builder& b, int S, int A, const std::vector<char>& has_entries,
                      IsTerminal is_terminal) {
  for (int s = 0; s < S; ++s) {
    if (is_terminal(s)) continue;
    const char* row = has_entries.data() + static_cast<std::size_t>(s) * A;
    if (std::find(row, row + A, 1) == row + A) continue;
    for (int a = 0; a < A; ++a)
      if (!row[a]) b.set_unavailable(s, a);
  }
}

}  // namespace

Rational shortest_decimal(double x, const std::string& what) {
  if (!std::isfinite(x))
    throw InputError(what + ": " + (std::isnan(x) ? std::string("NaN") : std::string("infinite")) +
                     " (every number must be finite)");
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  std::string why;
  auto q = parse_rational(std::string_view(buf, static_cast<std::size_t>(r.ptr - buf)), &why);
  if (!q) throw InputError(what + ": " + why);  // unreachable for finite doubles
  return *q;
}

void ArrayModelOptions::validate() const {
  if (!(snap_tolerance >= 0 && snap_tolerance <= 0.5))
    throw InputError("snap tolerance: must be in [0, 0.5], got " +
                     ScalarTraits<double>::format(snap_tolerance));
}

std::string ArrayModelReport::text() const {
  return std::to_string(entries) + " entries: " + std::to_string(merged) + " merged, " +
         std::to_string(zero_dropped) + " with probability 0 dropped, " +
         std::to_string(terminal_dropped) + " leaving terminal states dropped, " +
         std::to_string(snapped_rows) + " rows snapped" +
         (snapped_rows > 0 ? " (largest change " + ScalarTraits<double>::format(max_snap) + ")"
                           : std::string());
}

DecomposedMdp<Rational> build_array_model(const ArrayTransitions& in,
                                          const ArrayModelOptions& options,
                                          ArrayModelReport* report) {
  options.validate();
  const int S = in.num_states, A = in.num_actions;
  const int K = static_cast<int>(in.components.size());
  const std::size_t n = in.s.size();
  if (in.a.size() != n || in.next.size() != n || in.probability.size() != n)
    throw InputError("transitions: s, a, next and probability have different lengths");
  if (in.reward.size() != n * static_cast<std::size_t>(K))
    throw InputError("transitions: " + std::to_string(in.reward.size()) + " rewards for " +
                     std::to_string(n) + " entries and " + std::to_string(K) +
                     " components (need entries x components)");
  if (!in.terminal.empty() && in.terminal.size() != static_cast<std::size_t>(S))
    throw InputError("terminal: " + std::to_string(in.terminal.size()) + " flags for " +
                     std::to_string(S) + " states");
  DecomposedMdpBuilder<Rational> b(S, A, in.components);  // checks S, A, names
  b.set_gamma(in.gamma);
  if (!in.name.empty()) b.set_name(in.name);
  if (!in.action_names.empty()) b.set_action_names(in.action_names);
  if (!in.state_names.empty()) b.set_state_names(in.state_names);
  for (std::size_t i = 0; i < n; ++i) {
    if (in.s[i] < 0 || in.s[i] >= S || in.a[i] < 0 || in.a[i] >= A || in.next[i] < 0 ||
        in.next[i] >= S)
      throw InputError("transition " + std::to_string(i) + ": (s=" + std::to_string(in.s[i]) +
                       ", a=" + std::to_string(in.a[i]) + ") -> " + std::to_string(in.next[i]) +
                       " out of range (" + std::to_string(S) + " states, " + std::to_string(A) +
                       " actions)");
    if (in.probability[i] < 0 || in.probability[i] > 1)
      throw InputError("transition (s=" + std::to_string(in.s[i]) +
                       ", a=" + std::to_string(in.a[i]) + ") -> " + std::to_string(in.next[i]) +
                       ": probability " + detail::show_with_decimal(in.probability[i]) +
                       " outside [0, 1]");
  }
  ArrayModelReport rep;
  rep.entries = static_cast<std::int64_t>(n);
  const auto is_terminal = [&](int s) { return !in.terminal.empty() && in.terminal[s] != 0; };
  for (int s = 0; s < S; ++s)
    if (is_terminal(s)) b.set_terminal(s);
  // entries in (s, a, next) order; stable, so merged duplicates keep the given order
  std::vector<std::size_t> order;
  order.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (is_terminal(in.s[i])) {
      ++rep.terminal_dropped;
      continue;
    }
    if (sgn(in.probability[i]) == 0) {
      ++rep.zero_dropped;
      continue;
    }
    order.push_back(i);
  }
  std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    if (in.s[x] != in.s[y]) return in.s[x] < in.s[y];
    if (in.a[x] != in.a[y]) return in.a[x] < in.a[y];
    return in.next[x] < in.next[y];
  });
  struct Entry {
    int next;
    Rational p;
    std::vector<Rational> r;  // merged: sum of p_i r_i until the row is finished
    bool merged;
  };
  std::vector<Entry> row;
  std::vector<char> has_entries(static_cast<std::size_t>(S) * A, 0);
  auto flush = [&](int s, int a) {
    if (row.empty()) return;
    Rational sum(0);
    for (auto& e : row) {
      if (e.merged)
        for (auto& r : e.r) {
          r /= e.p;
          r.canonicalize();
        }
      sum += e.p;
    }
    const std::string where = "(s=" + std::to_string(s) + ", a=" + std::to_string(a) + ")";
    if (sum != 1) {
      const Rational off = sum - 1;
      const double off_d = std::abs(to_double_nearest(off));
      if (!options.snap || off_d > options.snap_tolerance)
        throw InputError("row " + where + ": the probabilities (" + std::to_string(row.size()) +
                         " entries, each read as its shortest decimal) sum to " +
                         detail::show_with_decimal(sum) + ", not exactly 1" +
                         (options.snap
                              ? " (off by more than the snap tolerance " +
                                    ScalarTraits<double>::format(options.snap_tolerance) + ")"
                              : " (give exact probabilities, or ask to snap)"));
      auto largest = std::max_element(row.begin(), row.end(),
                                      [](const Entry& x, const Entry& y) { return x.p < y.p; });
      largest->p -= off;
      if (sgn(largest->p) <= 0)
        throw InputError("row " + where + ": snapping would make a probability <= 0");
      ++rep.snapped_rows;
      rep.max_snap = std::max(rep.max_snap, off_d);
    }
    for (auto& e : row) b.add_transition(s, a, e.next, std::move(e.p), std::move(e.r));
    has_entries[static_cast<std::size_t>(s) * A + a] = 1;
    row.clear();
  };
  int cur_s = -1, cur_a = -1;
  for (const std::size_t i : order) {
    const int s = in.s[i], a = in.a[i];
    if (s != cur_s || a != cur_a) {
      flush(cur_s, cur_a);
      cur_s = s;
      cur_a = a;
    }
    const Rational* r = in.reward.data() + i * static_cast<std::size_t>(K);
    if (!row.empty() && row.back().next == in.next[i]) {
      Entry& e = row.back();
      if (!e.merged) {
        for (auto& x : e.r) x *= e.p;
        e.merged = true;
      }
      for (int j = 0; j < K; ++j) e.r[j] += in.probability[i] * r[j];
      e.p += in.probability[i];
      ++rep.merged;
      continue;
    }
    row.push_back(Entry{in.next[i], in.probability[i], std::vector<Rational>(r, r + K), false});
  }
  flush(cur_s, cur_a);
  mark_unavailable(b, S, A, has_entries, is_terminal);
  if (report) *report = rep;
  return b.build();
}

namespace {

/// The shortest round-trip decimal of a finite double, split; false if it is not plain.
bool shortest_parts(double x, DecimalParts& d, char (&buf)[64], std::string_view& text) {
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  text = std::string_view(buf, static_cast<std::size_t>(r.ptr - buf));
  return split_decimal(text, d);
}

}  // namespace

std::optional<DecomposedMdp<double>> build_array_model_fast(const DoubleTransitions& in,
                                                            ArrayModelReport* report) {
  const int S = in.num_states, A = in.num_actions;
  const int K = static_cast<int>(in.components.size());
  const std::size_t n = in.s.size();
  if (S <= 0 || A <= 0 || K == 0 || in.a.size() != n || in.next.size() != n ||
      in.probability.size() != n || in.reward.size() != n * static_cast<std::size_t>(K) ||
      (!in.terminal.empty() && in.terminal.size() != static_cast<std::size_t>(S)))
    return std::nullopt;
  const auto is_terminal = [&](int s) { return !in.terminal.empty() && in.terminal[s] != 0; };
  ArrayModelReport rep;
  rep.entries = static_cast<std::int64_t>(n);
  bool rounded = false;
  char buf[64];
  std::string_view text;
  DecimalParts d;
  auto note_rounding = [&](double v) {
    if (rounded) return;
    const Exactness e = decimal_exactness(d);
    rounded = e == Exactness::inexact ||
              (e == Exactness::unknown && from_double_exact(v) != *parse_rational(text));
  };
  std::vector<std::size_t> order;
  order.reserve(n);
  std::vector<std::uint64_t> fixed(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    if (in.s[i] < 0 || in.s[i] >= S || in.a[i] < 0 || in.a[i] >= A || in.next[i] < 0 ||
        in.next[i] >= S)
      return std::nullopt;
    const double p = in.probability[i];
    if (!std::isfinite(p) || p < 0 || p > 1) return std::nullopt;
    for (int j = 0; j < K; ++j) {
      const double r = in.reward[i * static_cast<std::size_t>(K) + j];
      if (!std::isfinite(r) || (r != 0 && !(std::abs(r) >= DBL_MIN))) return std::nullopt;
    }
    if (is_terminal(in.s[i])) {
      ++rep.terminal_dropped;
      continue;
    }
    if (p == 0) {
      ++rep.zero_dropped;
      continue;
    }
    if (!(p >= DBL_MIN) || !shortest_parts(p, d, buf, text) || !fixed_probability(d, fixed[i]))
      return std::nullopt;
    note_rounding(p);
    order.push_back(i);
  }
  std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    if (in.s[x] != in.s[y]) return in.s[x] < in.s[y];
    if (in.a[x] != in.a[y]) return in.a[x] < in.a[y];
    return in.next[x] < in.next[y];
  });
  for (std::size_t k = 0; k < order.size();) {
    const std::size_t i0 = order[k];
    Uint128 sum = 0;
    std::size_t m = k;
    for (; m < order.size() && in.s[order[m]] == in.s[i0] && in.a[order[m]] == in.a[i0]; ++m) {
      if (m > k && in.next[order[m]] == in.next[order[m - 1]]) return std::nullopt;  // merge
      sum += fixed[order[m]];
    }
    if (sum != kFixedOne) return std::nullopt;  // refuse or snap: the exact path
    k = m;
  }
  const double g = to_double_nearest(in.gamma);
  if (!(in.gamma > 0 && in.gamma <= 1) || !(g >= DBL_MIN) || (g == 1 && in.gamma != 1))
    return std::nullopt;
  rounded = rounded || from_double_exact(g) != in.gamma;
  try {
    DecomposedMdpBuilder<double> b(S, A, in.components);
    b.set_gamma(g);
    if (!in.name.empty()) b.set_name(in.name);
    if (!in.action_names.empty()) b.set_action_names(in.action_names);
    if (!in.state_names.empty()) b.set_state_names(in.state_names);
    for (int s = 0; s < S; ++s)
      if (is_terminal(s)) b.set_terminal(s);
    b.reserve(order.size());
    std::vector<char> has_entries(static_cast<std::size_t>(S) * A, 0);
    std::vector<double> r(static_cast<std::size_t>(K));
    for (const std::size_t i : order) {
      for (int j = 0; j < K; ++j) {
        const double x = in.reward[i * static_cast<std::size_t>(K) + j];
        // the exact value is x's shortest decimal, whose nearest double is x (+0 for -0)
        if (x != 0 && !rounded) {
          if (!shortest_parts(x, d, buf, text)) return std::nullopt;
          note_rounding(x);
        }
        r[static_cast<std::size_t>(j)] = x == 0 ? 0.0 : x;
      }
      b.add_transition(in.s[i], in.a[i], in.next[i], in.probability[i],
                       std::span<const double>(r.data(), r.size()));
      has_entries[static_cast<std::size_t>(in.s[i]) * A + in.a[i]] = 1;
    }
    mark_unavailable(b, S, A, has_entries, is_terminal);
    b.set_representation_error(rounded ? ScalarTraits<double>::conversion_error : 0.0);
    auto m = b.build();
    if (report) *report = rep;
    return m;
  } catch (const InputError&) {
    return std::nullopt;  // the exact path names it
  }
}

}  // namespace qdecomp

#include "oracle/trace_check.hpp"

#include <cmath>
#include <map>
#include <optional>
#include <sstream>
#include <vector>

#include "learn/schedule.hpp"
#include "mdp/rational.hpp"

namespace qdecomp::oracle {
namespace {

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == sep) {
      if (sep != ' ' || !cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (sep != ' ' || !cur.empty()) out.push_back(cur);
  return out;
}

std::string show(const Rational& q) {
  std::string s = abbreviated(format_rational(q));
  if (q.get_den() != 1) s += " (~" + ScalarTraits<double>::format(to_double_nearest(q)) + ")";
  return s;
}

}  // namespace

std::string TraceCheckResult::message() const {
  if (pass)
    return "replayed " + std::to_string(steps) + " steps (" + method + ", " + arithmetic +
           "): every transition, reward and update matches" +
           (snapshots > 0 ? ", and the " + std::to_string(snapshots) + " full-table snapshots"
                          : std::string());
  return "step " + std::to_string(step) + " (line " + std::to_string(line) + "): " + field + " = " +
         got + ", expected " + expected + (why.empty() ? "" : " (" + why + ")");
}

TraceCheckResult check_trace(const DecomposedMdp<Rational>& mdp, const std::string& text,
                             const std::string& source, const TraceCheckOptions& o) {
  if (!(o.tolerance >= 0) || !std::isfinite(o.tolerance))
    throw InputError("--tolerance: must be finite and >= 0");
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  auto fail = [&](const std::string& m) -> void {
    throw InputError(source + ":" + std::to_string(lineno) + ": " + m);
  };
  // header
  if (!std::getline(in, line)) throw InputError(source + ": empty (expected 'qdecomp-trace 1')");
  ++lineno;
  const auto hf = split(line, '\t');
  if (hf.empty() || hf[0] != "qdecomp-trace 1")
    fail("first field must be 'qdecomp-trace 1' (docs/trace-format.md)");
  std::map<std::string, std::string> h;
  for (std::size_t i = 1; i < hf.size(); ++i) {
    const auto eq = hf[i].find('=');
    if (eq == std::string::npos) fail("header field '" + abbreviated(hf[i]) + "' is not key=value");
    h[hf[i].substr(0, eq)] = hf[i].substr(eq + 1);
  }
  auto key = [&](const std::string& k) -> const std::string& {
    auto it = h.find(k);
    if (it == h.end()) fail("header: no '" + k + "'");
    return it->second;
  };
  auto number = [&](const std::string& t, const std::string& what) {
    std::string why;
    auto q = parse_rational(t, &why);
    if (!q) fail(what + ": '" + abbreviated(t) + "' is not a number (" + why + ")");
    return *q;
  };
  auto integer = [&](const std::string& t, const std::string& what, long long lo, long long hi) {
    long long v = 0;
    std::size_t pos = 0;
    try {
      v = std::stoll(t, &pos);
    } catch (...) {
      pos = 0;
    }
    if (pos != t.size() || t.empty() || v < lo || v > hi)
      fail(what + ": '" + abbreviated(t) + "' is not an integer in [" + std::to_string(lo) + ", " +
           std::to_string(hi) + "]");
    return v;
  };
  TraceCheckResult res;
  res.method = key("method");
  res.arithmetic = key("arithmetic");
  const bool local = res.method == "local-q" || res.method == "local-sarsa";
  const bool q_learning = res.method == "local-q" || res.method == "global-q";
  if (!local && res.method != "global-q" && res.method != "global-sarsa")
    fail("header: method '" + res.method + "' (local-q, local-sarsa, global-q or global-sarsa)");
  if (res.arithmetic != "exact" && res.arithmetic != "double")
    fail("header: arithmetic '" + res.arithmetic + "' (exact or double)");
  const bool exact = res.arithmetic == "exact";
  const int S = mdp.num_states(), A = mdp.num_actions(), K = mdp.num_components();
  if (integer(key("states"), "header: states", 1, 1LL << 31) != S ||
      integer(key("actions"), "header: actions", 1, 1LL << 31) != A ||
      integer(key("components"), "header: components", 1, 1LL << 31) != K)
    fail("header: sizes " + key("states") + " x " + key("actions") + " x " + key("components") +
         " differ from the model's " + std::to_string(S) + " x " + std::to_string(A) + " x " +
         std::to_string(K));
  const int T = local ? K : 1;
  if (integer(key("tables"), "header: tables", 1, 1LL << 31) != T)
    fail("header: tables " + key("tables") + " (the method has " + std::to_string(T) + ")");
  const Rational gamma = number(key("gamma"), "header: gamma");
  const Rational initial = number(key("initial_q"), "header: initial_q");
  const bool bootstraps = key("truncation_bootstraps") == "1";
  // the step-size schedule of the header (StepSize::describe's text), to check every alpha:
  // constant(V), linear(F -> T over N steps|episodes), visit_count(c=C, omega=W)
  std::optional<StepSize<Rational>> schedule;
  double omega = 1;
  {
    const std::string& t = key("step_size");
    auto inner = [&](const std::string& prefix) -> std::optional<std::string> {
      if (t.rfind(prefix, 0) != 0 || t.back() != ')') return std::nullopt;
      return t.substr(prefix.size(), t.size() - prefix.size() - 1);
    };
    if (auto v = inner("constant(")) {
      schedule = StepSize<Rational>::constant(number(*v, "header: step_size"));
    } else if (auto l = inner("linear(")) {
      const auto arrow = l->find(" -> "), over = l->find(" over ");
      if (arrow == std::string::npos || over == std::string::npos)
        fail("header: step_size '" + t + "' is not linear(F -> T over N steps|episodes)");
      const std::string rest = l->substr(over + 6);
      const auto sp = rest.find(' ');
      const std::string unit = sp == std::string::npos ? "" : rest.substr(sp + 1);
      if (unit != "steps" && unit != "episodes")
        fail("header: step_size '" + t + "': the unit must be steps or episodes");
      schedule = StepSize<Rational>::linear(
          number(l->substr(0, arrow), "header: step_size"),
          number(l->substr(arrow + 4, over - arrow - 4), "header: step_size"),
          integer(rest.substr(0, sp), "header: step_size", 1, 1LL << 62),
          unit == "steps" ? ScheduleUnit::steps : ScheduleUnit::episodes);
    } else if (auto v2 = inner("visit_count(c=")) {
      const auto comma = v2->find(", omega=");
      if (comma == std::string::npos)
        fail("header: step_size '" + t + "' is not visit_count(c=C, omega=W)");
      omega = to_double_nearest(number(v2->substr(comma + 8), "header: step_size"));
      schedule = StepSize<Rational>::visit_count(number(v2->substr(0, comma), "header: step_size"));
    }  // any other text: alpha is taken as given
  }
  if (schedule && omega != 1 && exact)
    fail(
        "header: step_size visit_count with omega != 1 in an exact trace (c / n^omega is "
        "irrational)");
  std::vector<std::int64_t> updates(static_cast<std::size_t>(S) * A, 0);
  auto close = [&](const Rational& got, const Rational& want) {
    if (exact) return got == want;
    const double g = to_double_nearest(got), w = to_double_nearest(want);
    return std::abs(g - w) <= o.tolerance * (1 + std::abs(w));
  };
  if (!close(gamma, mdp.gamma()))
    fail("header: gamma " + show(gamma) + " differs from the model's " + show(mdp.gamma()));
  // the replayed tables
  const Rational init_t = local ? initial : initial * K;
  std::vector<Rational> q(static_cast<std::size_t>(T) * S * A, init_t);
  auto Q = [&](int t, int s, int a) -> Rational& {
    return q[(static_cast<std::size_t>(t) * S + s) * A + a];
  };
  for (int s = 0; s < S; ++s)
    if (mdp.is_terminal(s))
      for (int t = 0; t < T; ++t)
        for (int a = 0; a < A; ++a) Q(t, s, a) = 0;
  auto best = [&](int t, int s) {
    std::optional<Rational> m;
    for (int a = 0; a < A; ++a)
      if (mdp.is_available(s, a) && (!m || Q(t, s, a) > *m)) m = Q(t, s, a);
    return m ? *m : Rational(0);
  };
  const std::size_t width = 10 + static_cast<std::size_t>(K) + 2 * static_cast<std::size_t>(T);
  bool continues = false;
  int prev_next = -1, prev_next_action = -1;
  // entries of a snapshot line: every available action of every non-terminal state, in order
  std::vector<std::pair<int, int>> entries;
  for (int s = 0; s < S; ++s)
    for (int a = 0; a < A && !mdp.is_terminal(s); ++a)
      if (mdp.is_available(s, a)) entries.emplace_back(s, a);
  const long long snapshot_every =
      h.count("snapshot_every")
          ? integer(h.at("snapshot_every"), "header: snapshot_every", 0, 1LL << 62)
          : 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.empty() || line[0] == '#') continue;
    const auto f = split(line, ' ');
    if (f.empty()) continue;  // a line of spaces only is blank, as an empty one
    if (f[0] == "snapshot") {
      // "snapshot STEPS t v...": table t in full after STEPS steps (docs/trace-format.md)
      if (f.size() != 3 + entries.size())
        fail(std::to_string(f.size()) + " fields in a snapshot line, expected " +
             std::to_string(3 + entries.size()) +
             " (snapshot steps table, then one value per "
             "available action of every non-terminal state)");
      const long long after = integer(f[1], "snapshot steps", 0, 1LL << 62);
      const int t = static_cast<int>(integer(f[2], "snapshot table", 0, T - 1));
      auto mismatch = [&](const std::string& field, const std::string& got,
                          const std::string& expected, const std::string& why) {
        res.pass = false;
        res.step = after;
        res.line = lineno;
        res.field = field;
        res.got = got;
        res.expected = expected;
        res.why = why;
      };
      if (after != res.steps || (snapshot_every > 0 && after % snapshot_every != 0)) {
        mismatch("snapshot steps", f[1], std::to_string(res.steps),
                 "a snapshot holds the tables after the steps written before it" +
                     std::string(snapshot_every > 0 ? ", at multiples of snapshot_every" : ""));
        return res;
      }
      for (std::size_t i = 0; i < entries.size(); ++i) {
        const auto [s, a] = entries[i];
        const Rational v = number(f[3 + i], "snapshot value");
        if (!close(v, Q(t, s, a))) {
          mismatch("snapshot q" + std::to_string(t) + "(" + std::to_string(s) + ", " +
                       std::to_string(a) + ")",
                   show(v), show(Q(t, s, a)),
                   "the replayed table after " + std::to_string(after) + " steps");
          return res;
        }
      }
      ++res.snapshots;
      continue;
    }
    if (f.size() != width)
      fail(std::to_string(f.size()) + " fields, expected " + std::to_string(width) +
           " (step episode s a r_0..r_" + std::to_string(K - 1) + " s' a' " + std::to_string(T) +
           " before/after pairs alpha explored terminal truncated)");
    const long long step = integer(f[0], "step", 0, 1LL << 62);
    const int s = static_cast<int>(integer(f[2], "s", 0, S - 1));
    const int a = static_cast<int>(integer(f[3], "a", 0, A - 1));
    std::vector<Rational> r;
    for (int j = 0; j < K; ++j) r.push_back(number(f[4 + j], "r_" + std::to_string(j)));
    const int sn = static_cast<int>(integer(f[4 + K], "s'", 0, S - 1));
    const int an = static_cast<int>(integer(f[5 + K], "a'", -1, A - 1));
    std::vector<Rational> before, after;
    for (int t = 0; t < T; ++t) {
      before.push_back(number(f[6 + K + 2 * t], "q" + std::to_string(t) + "_before"));
      after.push_back(number(f[7 + K + 2 * t], "q" + std::to_string(t) + "_after"));
    }
    const Rational alpha = number(f[6 + K + 2 * T], "alpha");
    const long long episode = integer(f[1], "episode", 0, 1LL << 62);
    const bool terminal = integer(f[8 + K + 2 * T], "terminal", 0, 1) == 1;
    const bool truncated = integer(f[9 + K + 2 * T], "truncated", 0, 1) == 1;
    ++res.steps;
    auto mismatch = [&](const std::string& field, const std::string& got,
                        const std::string& expected, const std::string& why = "") {
      res.pass = false;
      res.step = step;
      res.line = lineno;
      res.field = field;
      res.got = got;
      res.expected = expected;
      res.why = why;
    };
    // 1. the transition
    if (continues && s != prev_next) {
      mismatch("s", std::to_string(s), std::to_string(prev_next),
               "the episode goes on from the previous step's s'");
      return res;
    }
    if (continues && prev_next_action >= 0 && a != prev_next_action) {
      mismatch("a", std::to_string(a), std::to_string(prev_next_action),
               "the previous step chose a' = " + std::to_string(prev_next_action));
      return res;
    }
    if (mdp.is_terminal(s)) {
      mismatch("s", std::to_string(s), "a non-terminal state", "terminal states have no actions");
      return res;
    }
    if (!mdp.is_available(s, a)) {
      mismatch("a", std::to_string(a), "an available action", "unavailable at s");
      return res;
    }
    const auto p = mdp.pair(s, a);
    std::int64_t entry = -1;
    for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e)
      if (mdp.next_state(e) == sn) entry = e;
    if (entry < 0) {
      mismatch("s'", std::to_string(sn), "a successor of (s, a)", "P(s'|s,a) = 0 in the model");
      return res;
    }
    for (int j = 0; j < K; ++j)
      if (!close(r[j], mdp.reward(entry, j))) {
        mismatch("r_" + std::to_string(j), show(r[j]), show(mdp.reward(entry, j)),
                 "the model's reward of component '" + mdp.component_names()[j] + "'");
        return res;
      }
    if (terminal != mdp.is_terminal(sn)) {
      mismatch("terminal", terminal ? "1" : "0", mdp.is_terminal(sn) ? "1" : "0");
      return res;
    }
    const bool bootstrap = !terminal && !(truncated && !bootstraps);
    if (!q_learning && bootstrap && (an < 0 || !mdp.is_available(sn, an))) {
      mismatch("a'", std::to_string(an), "an action available at s'",
               "Sarsa bootstraps on the next action");
      return res;
    }
    // the step size of this update: the n-th of (s, a), after `episode` episodes and `step`
    // steps completed
    const std::int64_t n = ++updates[static_cast<std::size_t>(s) * A + a];
    if (schedule) {
      bool ok;
      Rational want;
      if (omega == 1) {
        want = schedule->at(n, episode, step);
        ok = close(alpha, want);
      } else {
        const double w = to_double_nearest(schedule->c) / std::pow(static_cast<double>(n), omega);
        want = from_double_exact(w);
        ok = std::abs(to_double_nearest(alpha) - w) <= o.tolerance * (1 + w);
      }
      if (!ok) {
        mismatch("alpha", show(alpha), show(want),
                 "the schedule " + key("step_size") + " at the " + std::to_string(n) +
                     "-th update of (s, a), after " + std::to_string(episode) + " episodes and " +
                     std::to_string(step) + " steps");
        return res;
      }
    }
    Rational total_r(0);
    for (const auto& x : r) total_r += x;
    // 2. and 3. each table
    for (int t = 0; t < T; ++t) {
      const std::string name = "q" + std::to_string(t);
      if (!close(before[t], Q(t, s, a))) {
        mismatch(name + "_before", show(before[t]), show(Q(t, s, a)),
                 "the replayed value after the earlier steps (initial " + show(init_t) + ")");
        return res;
      }
      const Rational& reward = local ? r[t] : total_r;
      auto updated = [&](const Rational& boot) {
        Rational y = reward + gamma * boot;
        return Rational(before[t] + alpha * (y - before[t]));
      };
      const Rational own = q_learning ? best(t, sn) : (an >= 0 ? Q(t, sn, an) : Rational(0));
      const Rational expected = updated(bootstrap ? own : Rational(0));
      if (!close(after[t], expected)) {
        std::string why;
        const Rational other = q_learning ? (an >= 0 ? Q(t, sn, an) : Rational(0)) : best(t, sn);
        if (bootstrap && close(after[t], updated(other)))
          why = q_learning ? "your value is the update with Q(s', a') of the next action: "
                             "Sarsa's target; Q-learning's is max_a' Q(s', a')"
                           : "your value is the update with max_a' Q(s', a'): Q-learning's "
                             "target; Sarsa's is Q(s', a') of the next action";
        else if (!bootstrap && terminal && close(after[t], updated(init_t)))
          why =
              "your value bootstraps on Q(s', .) = initial_q at the terminal s': terminal "
              "values must be 0";
        else if (local && K > 1)
          for (int j = 0; j < K; ++j)
            if (j != t) {
              Rational y = r[j] + gamma * (bootstrap ? own : Rational(0));
              if (close(after[t], Rational(before[t] + alpha * (y - before[t]))))
                why = "your value uses component " + std::to_string(j) + "'s reward in table " +
                      std::to_string(t);
            }
        mismatch(name + "_after", show(after[t]), show(expected), why);
        return res;
      }
      Q(t, s, a) = after[t];
    }
    continues = !terminal && !truncated;
    prev_next = sn;
    prev_next_action = an;
  }
  return res;
}

std::string TraceDiff::message() const {
  if (same) return "the traces agree (" + std::to_string(lines) + " step lines)";
  return "line " + std::to_string(line) + ": " + field + " = " + a + " in the first, " + b +
         " in the second";
}

TraceDiff diff_traces(const std::string& ta, const std::string& tb, const std::string& source_a,
                      const std::string& source_b, double tolerance) {
  if (!(tolerance >= 0) || !std::isfinite(tolerance))
    throw InputError("--tolerance: must be finite and >= 0");
  std::istringstream ia(ta), ib(tb);
  std::string la, lb;
  TraceDiff d;
  auto header = [](const std::string& line, const std::string& src) {
    const auto f = split(line, '\t');
    if (f.empty() || f[0] != "qdecomp-trace 1")
      throw InputError(src + ":1: first field must be 'qdecomp-trace 1' (docs/trace-format.md)");
    std::map<std::string, std::string> h;
    for (std::size_t i = 1; i < f.size(); ++i) {
      const auto eq = f[i].find('=');
      if (eq != std::string::npos) h[f[i].substr(0, eq)] = f[i].substr(eq + 1);
    }
    return h;
  };
  if (!std::getline(ia, la)) throw InputError(source_a + ": empty");
  if (!std::getline(ib, lb)) throw InputError(source_b + ": empty");
  const auto ha = header(la, source_a), hb = header(lb, source_b);
  const bool exact = ha.count("arithmetic") && hb.count("arithmetic") &&
                     ha.at("arithmetic") == "exact" && hb.at("arithmetic") == "exact";
  d.line = 1;
  for (const auto& [k, v] : ha) {
    if (k == "model" || k == "arithmetic" || k == "gamma") continue;
    const auto it = hb.find(k);
    const std::string other = it == hb.end() ? "(absent)" : it->second;
    if (other != v) {
      d.same = false;
      d.field = "header " + k;
      d.a = v;
      d.b = other;
      return d;
    }
  }
  std::vector<std::string> columns;
  int line = 1;
  while (true) {
    const bool more_a = static_cast<bool>(std::getline(ia, la));
    const bool more_b = static_cast<bool>(std::getline(ib, lb));
    ++line;
    if (!more_a && !more_b) return d;
    if (more_a != more_b) {
      d.same = false;
      d.line = line;
      d.field = "end of trace";
      d.a = more_a ? "a step line" : "end";
      d.b = more_b ? "a step line" : "end";
      return d;
    }
    if (!la.empty() && la[0] == '#') {
      columns = split(la.substr(1), ' ');
      continue;
    }
    const auto fa = split(la, ' '), fb = split(lb, ' ');
    ++d.lines;
    for (std::size_t i = 0; i < std::max(fa.size(), fb.size()); ++i) {
      const std::string x = i < fa.size() ? fa[i] : "(none)";
      const std::string y = i < fb.size() ? fb[i] : "(none)";
      bool equal = x == y;
      if (!equal && i < fa.size() && i < fb.size()) {
        const auto qx = parse_rational(x), qy = parse_rational(y);
        if (qx && qy) {
          if (exact)
            equal = *qx == *qy;
          else {
            const double dx = to_double_nearest(*qx), dy = to_double_nearest(*qy);
            equal = std::abs(dx - dy) <= tolerance * (1 + std::max(std::abs(dx), std::abs(dy)));
          }
        }
      }
      if (!equal) {
        d.same = false;
        d.line = line;
        if (!fa.empty() && fa[0] == "snapshot" && fa.size() >= 3)
          d.field = i < 3 ? std::string(i == 0   ? "line kind"
                                        : i == 1 ? "snapshot steps"
                                                 : "snapshot table")
                          : "snapshot after " + fa[1] + " steps, table " + fa[2] + ", entry " +
                                std::to_string(i - 3);
        else
          d.field = i < columns.size() ? columns[i] : "field " + std::to_string(i + 1);
        d.a = x;
        d.b = y;
        return d;
      }
    }
  }
}

}  // namespace qdecomp::oracle

#include "qdecomp/oracle/trace_check.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "qdecomp/learn/schedule.hpp"
#include "qdecomp/learn/schedule_text.hpp"
#include "qdecomp/mdp/integer_text.hpp"
#include "qdecomp/mdp/line_reader.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/mdp/rational.hpp"

namespace qdecomp::oracle {

using learn::Exploration;
using learn::parse_exploration;
using learn::parse_step_size;
using learn::parse_step_size_exact;
using learn::ScheduleUnit;
using learn::StepSize;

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

/// The header's keys in the format's order (docs/trace-format.md); `snapshot_every` and
/// `ties` are optional.
const std::vector<std::string>& header_keys() {
  static const std::vector<std::string> keys = {"seed",
                                                "run",
                                                "method",
                                                "model",
                                                "arithmetic",
                                                "states",
                                                "actions",
                                                "components",
                                                "tables",
                                                "gamma",
                                                "step_size",
                                                "exploration",
                                                "initial_q",
                                                "max_episode_steps",
                                                "truncation_bootstraps",
                                                "start_states",
                                                "steps",
                                                "snapshot_every",
                                                "ties"};
  return keys;
}
bool optional_key(const std::string& k) {
  return k == "snapshot_every" || k == "ties";
}

std::string join_keys() {
  std::string s;
  for (const auto& k : header_keys()) s += (s.empty() ? "" : ", ") + k;
  return s;
}

/// "1st", "2nd", "3rd", "4th", "11th", ...
std::string ordinal(std::int64_t n) {
  const std::int64_t m100 = n % 100, m10 = n % 10;
  const char* suffix = (m100 >= 11 && m100 <= 13) ? "th"
                       : m10 == 1                 ? "st"
                       : m10 == 2                 ? "nd"
                       : m10 == 3                 ? "rd"
                                                  : "th";
  return std::to_string(n) + suffix;
}

/// Bound on |X - sum eps| (see the header): Freedman's inequality, peeled over dyadic levels.
double exploration_allowed(double variance, double risk) {
  double v = 1;
  while (v < variance) v *= 2;
  const double L = std::log(2.0 * 63.0 / risk);
  return L / 3 + std::sqrt(L * L / 9 + 2 * v * L);
}

}  // namespace

std::string TraceMismatch::message() const {
  std::string where = line > 0
                          ? "step " + std::to_string(step) + " (line " + std::to_string(line) + ")"
                          : "end of trace (after step " + std::to_string(step) + ")";
  return where + ": " + field + " = " + got + ", expected " + expected +
         (why.empty() ? "" : " (" + why + ")");
}

std::string TraceCheckResult::message() const {
  if (pass) {
    std::string m =
        "replayed " + std::to_string(steps) + " steps (" + method + ", " + arithmetic +
        (bitwise ? ", bit for bit" : "") +
        "): every transition, reward, action and update matches" +
        (snapshots > 0 ? ", and the " + std::to_string(snapshots) + " full-table snapshots"
                       : std::string());
    m += fmt::format("; {} greedy decisions checked", greedy_checked);
    if (decisions > 0 && exploration_allowed > 0)
      m += fmt::format(
          "; {} of {} decisions explored, the schedule expects {:.6g} (allowed "
          "deviation {:.4g})",
          explored, decisions, exploration_expected, exploration_allowed);
    return m;
  }
  std::string m = TraceMismatch{step, line, "", field, got, expected, why, ""}.message();
  if (mismatches > 1) m += fmt::format(" [{} mismatches in all]", mismatches);
  return m;
}

std::string TraceCheckResult::report() const {
  std::string out = message() + "\n";
  if (!advice.empty()) out += "note: " + advice + "\n";
  if (pass || stopped || mismatches <= 1) return out;
  out += "mismatches by kind:\n";
  for (const auto& [kind, n] : kinds) {
    out += fmt::format("  {}: {}\n", kind, n);
    for (const auto& e : examples)
      if (e.kind == kind) out += "    " + e.message() + "\n";
  }
  if (!causes.empty()) {
    out += "likely causes:\n";
    for (const auto& [cause, n] : causes) out += fmt::format("  {} ({} mismatches)\n", cause, n);
  }
  return out;
}

struct TraceChecker::Impl {
  const DecomposedMdp<Rational>& mdp;
  std::string source;
  TraceCheckOptions o;
  TraceCheckResult res;
  int S = 0, A = 0, K = 0, T = 0;
  bool local = false, q_learning = false, exact = true, bootstraps = true, ties_any = false;
  Rational gamma, init_t;
  StepSize<Rational> step_size;
  Exploration<Rational> exploration;
  std::string step_size_text, exploration_text, start_text;
  std::int64_t max_episode_steps = 0, declared_steps = 0, snapshot_every = 0;
  std::vector<char> is_start;
  std::vector<Rational> q;
  std::vector<std::int64_t> updates, state_updates, decisions;
  std::vector<std::pair<int, int>> entries;  ///< of a snapshot line
  int lineno = 1;
  bool stopped = false, finished = false;
  // the replay's position
  std::int64_t next_step = 0, episode = 0, episode_steps = 0;
  bool continues = false;
  int prev_next = -1, prev_next_action = -1;
  int snapshot_table = -1;  ///< the next snapshot table due (-1: none due)
  std::int64_t snapshot_at = 0;
  /// The decision behind a step's `a`: its epsilon and the greedy actions when it was made.
  struct Decision {
    bool valid = false;
    Rational eps;
    double eps_per_step = 0;  ///< the schedule at the run's decision count (for a hint)
    std::vector<int> greedy;  ///< the accepted greedy actions
    std::vector<int> ties;    ///< every exact maximiser (for the tie hint)
    std::vector<int> other;   ///< greedy under the other timing (Sarsa: after the update)
    std::int64_t n = 0;       ///< decisions at the state before this one
  } pending;
  // exploration statistics over decisions whose flag is seen
  double sum_eps = 0, sum_var = 0, sum_eps_per_step = 0;
  std::int64_t all_decisions = 0;  ///< every decision, for the per-step alternative
  std::map<std::string, std::int64_t> kind_index, cause_index;

  Impl(const DecomposedMdp<Rational>& m, std::string src, const TraceCheckOptions& opt)
      : mdp(m), source(std::move(src)), o(opt) {}
  void set_bitwise() { res.bitwise = o.bitwise && !exact; }
  /// res.advice: an initial value that exposes terminal-value and unavailable-action bugs
  void set_advice() {
    bool terminal = false, unavailable = false;
    for (int s = 0; s < S; ++s) {
      if (mdp.is_terminal(s)) {
        terminal = true;
        continue;
      }
      for (int a = 0; a < A; ++a) unavailable = unavailable || !mdp.is_available(s, a);
    }
    if (!terminal && !unavailable) return;
    // |Q_t| <= max |r_t| / (1 - gamma) for every table and policy (gamma < 1)
    Rational rmax(0);
    for (std::int64_t e = 0; e < mdp.num_entries(); ++e) {
      Rational total(0);
      for (int j = 0; j < K; ++j) {
        const Rational& r = mdp.reward(e, j);
        total += r;
        if (local) rmax = std::max(rmax, Rational(abs(r)));
      }
      if (!local) rmax = std::max(rmax, Rational(abs(total)));
    }
    const std::string what = std::string(terminal ? "terminal values that are not zeroed" : "") +
                             (terminal && unavailable ? " and " : "") +
                             (unavailable ? "maxima over unavailable actions" : "");
    if (mdp.gamma() < 1) {
      const Rational bound = rmax / (1 - mdp.gamma());
      if (init_t > bound) return;
      // the header's initial_q is per subagent: a global table starts at K times it
      const Rational per = local ? bound : Rational(bound / K);
      const mpz_class above = per.get_num() / per.get_den() + 1;
      res.advice = "initial_q = " + show(init_t / (local ? 1 : K)) + " may hide " + what +
                   " on this model: every |Q| of a table is at most " + show(bound) +
                   " here; test again with initial_q = " + above.get_str() + " (a table then " +
                   "starts above every value it can reach)";
    } else if (init_t == 0) {
      res.advice = "initial_q = 0 hides " + what +
                   "; test again with a non-zero initial_q above every |Q| of the model";
    }
  }

  [[noreturn]] void fail(const std::string& m) const {
    throw InputError(source + ":" + std::to_string(lineno) + ": " + m);
  }
  Rational number(const std::string& t, const std::string& what) const {
    std::string why;
    auto v = parse_rational(t, &why);
    if (!v) fail(what + ": '" + abbreviated(t) + "' is not a number (" + why + ")");
    v->canonicalize();
    return *v;
  }
  long long integer(const std::string& t, const std::string& what, long long lo,
                    long long hi) const {
    try {
      return static_cast<long long>(parse_decimal_integer(what, t, lo, hi));
    } catch (const InputError& e) {
      fail(e.what());
    }
  }
  std::string show(const Rational& v) const {
    if (!exact) return ScalarTraits<double>::format(to_double_nearest(v));
    std::string s = abbreviated(format_rational(v));
    if (v.get_den() != 1) s += " (~" + ScalarTraits<double>::format(to_double_nearest(v)) + ")";
    return s;
  }
  bool close(const Rational& got, const Rational& want) const {
    if (exact) return got == want;
    const double g = to_double_nearest(got), w = to_double_nearest(want);
    return std::abs(g - w) <= o.tolerance * (1 + std::abs(w));
  }
  Rational& Q(int t, int s, int a) { return q[(static_cast<std::size_t>(t) * S + s) * A + a]; }
  /// A stored value against the replayed one: within the tolerance, or (bitwise) the same double.
  bool same(const Rational& got, const Rational& want) const {
    if (o.bitwise && !exact) return to_double_nearest(got) == to_double_nearest(want);
    return close(got, want);
  }
  /// alpha as a double learner computes it (StepSize<double>::at, operation by operation).
  double double_alpha(std::int64_t n, std::int64_t step) const {
    const auto d = [](const Rational& x) { return to_double_nearest(x); };
    switch (step_size.kind) {
      case StepSize<Rational>::Kind::constant:
        return d(step_size.value);
      case StepSize<Rational>::Kind::linear: {
        const std::int64_t t = step_size.unit == ScheduleUnit::episodes ? episode : step;
        if (t >= step_size.over) return d(step_size.to);
        return d(step_size.from) +
               (d(step_size.to) - d(step_size.from)) *
                   (static_cast<double>(t) / static_cast<double>(step_size.over));
      }
      case StepSize<Rational>::Kind::visit_count:
      default: {
        const double nd = static_cast<double>(n);
        return step_size.omega == 1.0 ? d(step_size.c) / nd
                                      : d(step_size.c) / std::pow(nd, step_size.omega);
      }
    }
  }

  /// Records a mismatch; false when the replay must stop here.
  bool mismatch(std::int64_t step, const std::string& kind, const std::string& field,
                const std::string& got, const std::string& expected, const std::string& why = "",
                const std::string& cause = "") {
    TraceMismatch m{step, lineno, kind, field, got, expected, why, cause};
    if (res.pass) {
      res.pass = false;
      res.step = step;
      res.line = m.line;
      res.field = field;
      res.got = got;
      res.expected = expected;
      res.why = why;
    }
    ++res.mismatches;
    auto bump = [](std::vector<std::pair<std::string, std::int64_t>>& v,
                   std::map<std::string, std::int64_t>& index, const std::string& k) {
      auto it = index.find(k);
      if (it == index.end()) {
        index[k] = static_cast<std::int64_t>(v.size());
        v.emplace_back(k, 1);
        return std::int64_t{1};
      }
      return ++v[static_cast<std::size_t>(it->second)].second;
    };
    const std::int64_t n = bump(res.kinds, kind_index, kind);
    if (!cause.empty()) bump(res.causes, cause_index, cause);
    if (n <= std::max(1, o.examples_per_kind)) res.examples.push_back(m);
    if (!o.keep_going) {
      stopped = res.stopped = true;
      return false;
    }
    return true;
  }

  // ---- header
  void read_header(std::string line) {
    if (!line.empty() && line.back() == '\r') line.pop_back();  // CRLF line ends (LineReader)
    const auto hf = split(line, '\t');
    if (hf.empty() || hf[0] != "qdecomp-trace 1") {
      if (line.rfind("qdecomp-trace 1 ", 0) == 0)
        fail(
            "the header's fields are separated by TAB characters, not spaces "
            "(docs/trace-format.md)");
      fail("first field must be 'qdecomp-trace 1' (docs/trace-format.md)");
    }
    std::map<std::string, std::string> h;
    for (std::size_t i = 1; i < hf.size(); ++i) {
      const auto eq = hf[i].find('=');
      if (eq == std::string::npos)
        fail("header field '" + abbreviated(hf[i]) + "' is not key=value" +
             (hf[i].find(' ') != std::string::npos
                  ? " (fields are separated by TAB characters, not spaces)"
                  : ""));
      const std::string k = hf[i].substr(0, eq);
      if (std::find(header_keys().begin(), header_keys().end(), k) == header_keys().end())
        fail("header: unknown key '" + abbreviated(k) + "' (the keys are " + join_keys() + ")");
      if (!h.emplace(k, hf[i].substr(eq + 1)).second)
        fail("header: the key '" + k + "' is given twice");
    }
    for (const auto& k : header_keys())
      if (!optional_key(k) && !h.count(k)) fail("header: no '" + k + "'");
    try {
      (void)parse_decimal_integer("header: seed", h["seed"], 0,
                                  std::numeric_limits<std::uint64_t>::max());
    } catch (const InputError& e) {
      fail(e.what());
    }
    integer(h["run"], "header: run", 0, std::numeric_limits<long long>::max());
    res.method = h["method"];
    res.arithmetic = h["arithmetic"];
    local = res.method == "local-q" || res.method == "local-sarsa";
    q_learning = res.method == "local-q" || res.method == "global-q";
    if (!local && res.method != "global-q" && res.method != "global-sarsa")
      fail("header: method '" + abbreviated(res.method) +
           "' (local-q, local-sarsa, global-q or global-sarsa)");
    if (res.arithmetic != "exact" && res.arithmetic != "double")
      fail("header: arithmetic '" + abbreviated(res.arithmetic) + "' (exact or double)");
    exact = res.arithmetic == "exact";
    S = mdp.num_states();
    A = mdp.num_actions();
    K = mdp.num_components();
    if (integer(h["states"], "header: states", 1, 1LL << 31) != S ||
        integer(h["actions"], "header: actions", 1, 1LL << 31) != A ||
        integer(h["components"], "header: components", 1, 1LL << 31) != K)
      fail("header: sizes " + h["states"] + " x " + h["actions"] + " x " + h["components"] +
           " differ from the model's " + std::to_string(S) + " x " + std::to_string(A) + " x " +
           std::to_string(K));
    T = local ? K : 1;
    if (integer(h["tables"], "header: tables", 1, 1LL << 31) != T)
      fail("header: tables " + h["tables"] + " (the method " + res.method + " has " +
           std::to_string(T) + ")");
    gamma = number(h["gamma"], "header: gamma");
    if (!close(gamma, mdp.gamma()))
      fail("header: gamma " + show(gamma) + " differs from the model's " + show(mdp.gamma()));
    const Rational initial = number(h["initial_q"], "header: initial_q");
    init_t = local ? initial : Rational(initial * K);
    step_size_text = h["step_size"];
    exploration_text = h["exploration"];
    try {
      step_size = parse_step_size_exact(step_size_text, "header: step_size");
      // the domains of the schedule (a double trace may use omega != 1)
      StepSize<double> d = parse_step_size<double>(step_size_text, "header: step_size");
      (void)d;
      if (exact && step_size.kind == StepSize<Rational>::Kind::visit_count &&
          step_size.omega != 1.0)
        fail(
            "header: step_size visit_count with omega != 1 in an exact trace (c / n^omega is "
            "irrational)");
      exploration = parse_exploration<Rational>(exploration_text, "header: exploration");
    } catch (const InputError& e) {
      fail(e.what());
    }
    max_episode_steps = integer(h["max_episode_steps"], "header: max_episode_steps", 0,
                                std::numeric_limits<long long>::max());
    const std::string& tb = h["truncation_bootstraps"];
    if (tb != "0" && tb != "1")
      fail("header: truncation_bootstraps '" + abbreviated(tb) + "' (0 or 1)");
    bootstraps = tb == "1";
    start_text = h["start_states"];
    is_start.assign(static_cast<std::size_t>(S), 0);
    if (start_text == "default") {
      for (int s = 0; s < S; ++s) is_start[s] = !mdp.is_terminal(s);
    } else {
      for (const auto& f : split(start_text, ',')) {
        const int s = static_cast<int>(integer(f, "header: start_states", 0, S - 1));
        if (mdp.is_terminal(s))
          fail("header: start_states: state " + std::to_string(s) +
               " is terminal (episodes start at non-terminal states)");
        is_start[s] = 1;
      }
    }
    declared_steps = integer(h["steps"], "header: steps", 0, std::numeric_limits<long long>::max());
    if (h.count("snapshot_every"))
      snapshot_every = integer(h["snapshot_every"], "header: snapshot_every", 1,
                               std::numeric_limits<long long>::max());
    if (h.count("ties")) {
      if (h["ties"] != "lowest-index" && h["ties"] != "any")
        fail("header: ties '" + abbreviated(h["ties"]) + "' (lowest-index or any)");
      ties_any = h["ties"] == "any";
    }
    // the replayed tables and counts
    q.assign(static_cast<std::size_t>(T) * S * A, init_t);
    for (int s = 0; s < S; ++s)
      if (mdp.is_terminal(s))
        for (int t = 0; t < T; ++t)
          for (int a = 0; a < A; ++a) Q(t, s, a) = 0;
    updates.assign(static_cast<std::size_t>(S) * A, 0);
    state_updates.assign(static_cast<std::size_t>(S), 0);
    decisions.assign(static_cast<std::size_t>(S), 0);
    for (int s = 0; s < S; ++s)
      for (int a = 0; a < A && !mdp.is_terminal(s); ++a)
        if (mdp.is_available(s, a)) entries.emplace_back(s, a);
  }

  // ---- helpers of the replay
  Rational best(int t, int s, bool available_only = true) {
    std::optional<Rational> m;
    for (int a = 0; a < A; ++a)
      if ((!available_only || mdp.is_available(s, a)) && (!m || Q(t, s, a) > *m)) m = Q(t, s, a);
    return m ? *m : Rational(0);
  }
  /// The maximisers of sum_t Q_t(s, .) over the actions available at non-terminal s with the
  /// current tables (double traces: every action within the tolerance of the maximum).
  std::vector<int> maximisers(int s) {
    std::vector<Rational> sum(static_cast<std::size_t>(A));
    std::optional<Rational> m;
    for (int a = 0; a < A; ++a) {
      if (!mdp.is_available(s, a)) continue;
      for (int t = 0; t < T; ++t) sum[a] += Q(t, s, a);
      if (!m || sum[a] > *m) m = sum[a];
    }
    std::vector<int> out;
    for (int a = 0; a < A && m; ++a)
      if (mdp.is_available(s, a) && (exact ? sum[a] == *m : close(sum[a], *m))) out.push_back(a);
    return out;
  }
  /// The greedy actions accepted at s: the lowest-index maximiser (exact traces; double traces
  /// with at most 2 tables, whose sums fl(Q_0 + Q_1) every learner forms alike: the first
  /// action with the largest double sum), or (ties=any, or double with 3 or more tables, whose
  /// sums depend on the order of the additions) every maximiser in `max`.
  std::vector<int> accepted(int s, const std::vector<int>& max) {
    if (ties_any || max.empty()) return max;
    if (exact) return {max.front()};
    if (T > 2) return max;
    int best = -1;
    double best_sum = 0;
    for (int a = 0; a < A; ++a) {
      if (!mdp.is_available(s, a)) continue;
      double sum = 0;
      for (int t = 0; t < T; ++t) sum += to_double_nearest(Q(t, s, a));
      if (best < 0 || sum > best_sum) {
        best = a;
        best_sum = sum;
      }
    }
    return {best};
  }
  Decision decide(int s, std::int64_t step) {
    Decision d;
    d.valid = true;
    d.n = decisions[s]++;
    d.eps = exploration.at(d.n, episode, step);
    d.eps_per_step = to_double_nearest(exploration.at(all_decisions++, episode, step));
    d.ties = maximisers(s);
    d.greedy = accepted(s, d.ties);
    return d;
  }
  static std::string list(const std::vector<int>& v) {
    std::string s;
    for (int a : v) s += (s.empty() ? "" : " or ") + std::to_string(a);
    return s.empty() ? "none" : s;
  }

  /// The flag and action of the decision `d` that took action a at s.
  bool check_decision(std::int64_t step, const Decision& d, int s, int a, bool explored) {
    if (!d.valid) return true;
    ++res.decisions;
    if (explored) ++res.explored;
    const double e = to_double_nearest(d.eps);
    sum_eps += e;
    sum_var += e * (1 - e);
    sum_eps_per_step += d.eps_per_step;
    const std::string sched = fmt::format("the exploration schedule {} at the {} decision at s",
                                          exploration_text, ordinal(d.n + 1));
    if (explored && d.eps == 0)
      return mismatch(step, "exploration", "explored", "1", "0",
                      "epsilon is 0 here (" + sched + "): no decision explores");
    if (!explored && d.eps == 1)
      return mismatch(step, "exploration", "explored", "0", "1",
                      "epsilon is 1 here (" + sched + "): every decision explores");
    if (explored) return true;
    ++res.greedy_checked;
    if (std::find(d.greedy.begin(), d.greedy.end(), a) != d.greedy.end()) return true;
    std::string why =
        "explored = 0, so a maximises sum_t Q_t(s, .) over the actions available "
        "at s = " +
        std::to_string(s) + (exact && !ties_any ? ", the lowest index among ties," : "") +
        " with the tables when the action was chosen";
    std::string cause;
    if (std::find(d.other.begin(), d.other.end(), a) != d.other.end()) {
      why +=
          "; your action is greedy with the tables after the previous step's update: Sarsa "
          "chooses a' at s' before updating Q(s, a)";
      cause = "Sarsa's a' chosen after the update";
    } else if (!ties_any && (exact || T <= 2)) {
      if (std::find(d.ties.begin(), d.ties.end(), a) != d.ties.end()) {
        why +=
            "; your action ties with it: break ties by the lowest index, or write ties=any "
            "in the header";
        cause = "ties broken otherwise than by the lowest index";
      }
    }
    return mismatch(step, "action", "a", std::to_string(a), list(d.greedy), why, cause);
  }
  // ---- lines
  bool feed(std::string line) {
    ++lineno;
    if (stopped) return false;
    if (!line.empty() && line.back() == '\r') line.pop_back();  // CRLF line ends (LineReader)
    if (line.empty() || line[0] == '#') return true;
    const auto f = split(line, ' ');
    if (f.empty()) return true;  // a line of spaces only is blank, as an empty one
    if (f[0] == "snapshot") return snapshot(f);
    return step_line(f);
  }

  bool snapshot(const std::vector<std::string>& f) {
    if (f.size() != 3 + entries.size())
      fail(std::to_string(f.size()) + " fields in a snapshot line, expected " +
           std::to_string(3 + entries.size()) +
           " (snapshot steps table, then one value per available action of every non-terminal "
           "state)");
    const long long after = integer(f[1], "snapshot steps", 0, 1LL << 62);
    const int t = static_cast<int>(integer(f[2], "snapshot table", 0, T - 1));
    const std::int64_t step = next_step - 1;
    if (snapshot_every == 0)
      return mismatch(step, "snapshot", "snapshot line", "present", "none",
                      "the header has no snapshot_every");
    if (snapshot_table < 0 || after != snapshot_at || t != snapshot_table) {
      const std::string want = snapshot_table < 0 ? "no snapshot here"
                                                  : "snapshot " + std::to_string(snapshot_at) +
                                                        " " + std::to_string(snapshot_table);
      if (!mismatch(step, "snapshot", "snapshot steps and table", f[1] + " " + f[2], want,
                    "snapshot_every=" + std::to_string(snapshot_every) + ": after the step " +
                        "lines of steps N - 1, 2N - 1, ... come the tables 0.." +
                        std::to_string(T - 1) + " in order, after N, 2N, ... steps"))
        return false;
      if (snapshot_table < 0) return true;
    }
    for (std::size_t i = 0; i < entries.size(); ++i) {
      const auto [s, a] = entries[i];
      const Rational v = number(f[3 + i], "snapshot value");
      if (!same(v, Q(t, s, a))) {
        if (!mismatch(step, "snapshot",
                      "snapshot q" + std::to_string(t) + "(" + std::to_string(s) + ", " +
                          std::to_string(a) + ")",
                      show(v), show(Q(t, s, a)),
                      "the replayed table after " + std::to_string(after) + " steps"))
          return false;
        break;
      }
    }
    ++res.snapshots;
    if (t == snapshot_table) snapshot_table = t + 1 < T ? t + 1 : -1;
    return true;
  }

  bool missing_snapshot(std::int64_t step) {
    if (snapshot_table < 0) return true;
    const int t = snapshot_table;
    snapshot_table = -1;
    return mismatch(step, "snapshot", "snapshot line", "missing",
                    "snapshot " + std::to_string(snapshot_at) + " " + std::to_string(t),
                    "snapshot_every=" + std::to_string(snapshot_every) + ": the tables 0.." +
                        std::to_string(T - 1) + " follow the step line of step " +
                        std::to_string(snapshot_at - 1));
  }

  bool step_line(const std::vector<std::string>& f) {
    const std::size_t width = 10 + static_cast<std::size_t>(K) + 2 * static_cast<std::size_t>(T);
    if (f.size() != width)
      fail(std::to_string(f.size()) + " fields, expected " + std::to_string(width) +
           " (step episode s a r_0..r_" + std::to_string(K - 1) + " s' a' " + std::to_string(T) +
           " before/after pairs alpha explored terminal truncated)");
    const long long step = integer(f[0], "step", 0, 1LL << 62);
    const long long ep = integer(f[1], "episode", 0, 1LL << 62);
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
    const bool explored = integer(f[7 + K + 2 * T], "explored", 0, 1) == 1;
    const bool terminal = integer(f[8 + K + 2 * T], "terminal", 0, 1) == 1;
    const bool truncated = integer(f[9 + K + 2 * T], "truncated", 0, 1) == 1;
    ++res.steps;
    // numbering (resynchronised on the trace's own numbers)
    if (!missing_snapshot(step)) return false;
    if (step != next_step &&
        !mismatch(step, "numbering", "step", std::to_string(step), std::to_string(next_step),
                  "step lines are numbered 0, 1, 2, ... in order, one per step"))
      return false;
    next_step = step + 1;
    if (ep != episode &&
        !mismatch(step, "numbering", "episode", std::to_string(ep), std::to_string(episode),
                  "the episodes ended before this step (a new one begins after terminal = 1 or "
                  "truncated = 1)"))
      return false;
    episode = ep;
    // the episode
    Decision d;
    if (!continues) {
      episode_steps = 0;
      if (mdp.is_terminal(s) || !is_start[s]) {
        const bool kept = prev_next == s;
        if (!mismatch(step, "episode", "s", std::to_string(s),
                      "a start state (start_states=" + start_text + ")",
                      "a new episode starts at a start state" +
                          std::string(kept ? "; yours starts at the previous episode's s'" : ""),
                      kept ? "an episode reset that keeps the last state" : ""))
          return false;
      }
      if (!mdp.is_terminal(s)) d = decide(s, step);
    } else {
      if (s != prev_next &&
          !mismatch(step, "episode", "s", std::to_string(s), std::to_string(prev_next),
                    "the episode goes on from the previous step's s'"))
        return false;
      if (prev_next_action >= 0 && a != prev_next_action &&
          !mismatch(step, "episode", "a", std::to_string(a), std::to_string(prev_next_action),
                    "the previous step chose a' = " + std::to_string(prev_next_action)))
        return false;
      d = pending;
      if (s != prev_next || a != prev_next_action) d.valid = false;
    }
    pending = Decision{};
    // the transition
    std::int64_t entry = -1;
    bool transition_ok = true;
    if (mdp.is_terminal(s)) {
      transition_ok = false;
      if (!mismatch(step, "transition", "s", std::to_string(s), "a non-terminal state",
                    "terminal states have no actions"))
        return false;
    } else if (!mdp.is_available(s, a)) {
      transition_ok = false;
      if (!mismatch(step, "transition", "a", std::to_string(a), "an action available at s",
                    "unavailable at s = " + std::to_string(s)))
        return false;
    } else {
      const auto p = mdp.pair(s, a);
      for (auto e = mdp.row_begin(p); e < mdp.row_end(p); ++e)
        if (mdp.next_state(e) == sn) entry = e;
      if (entry < 0) {
        transition_ok = false;
        if (!mismatch(step, "transition", "s'", std::to_string(sn), "a successor of (s, a)",
                      "P(s'|s,a) = 0 in the model"))
          return false;
      }
    }
    if (entry >= 0)
      for (int j = 0; j < K; ++j)
        if (!close(r[j], mdp.reward(entry, j))) {
          std::string cause;
          for (int i = 0; i < K; ++i)
            if (i != j && close(r[j], mdp.reward(entry, i)) && !close(r[i], r[j]))
              cause = "rewards of the components swapped";
          if (!mismatch(step, "transition", "r_" + std::to_string(j), show(r[j]),
                        show(mdp.reward(entry, j)),
                        "the model's reward of component '" + mdp.component_names()[j] + "'",
                        cause))
            return false;
        }
    if (terminal != mdp.is_terminal(sn) &&
        !mismatch(step, "transition", "terminal", terminal ? "1" : "0",
                  mdp.is_terminal(sn) ? "1" : "0", "whether s' is a terminal state of the model"))
      return false;
    ++episode_steps;
    const bool want_truncated =
        !mdp.is_terminal(sn) && max_episode_steps > 0 && episode_steps >= max_episode_steps;
    if (truncated != want_truncated &&
        !mismatch(step, "episode", "truncated", truncated ? "1" : "0", want_truncated ? "1" : "0",
                  max_episode_steps > 0
                      ? "max_episode_steps=" + std::to_string(max_episode_steps) +
                            ": an episode is cut at its " + ordinal(max_episode_steps) +
                            " step unless s' is terminal (this is its " + ordinal(episode_steps) +
                            ")"
                      : "max_episode_steps=0: no time limit"))
      return false;
    // the decision that chose a
    if (transition_ok && !check_decision(step, d, s, a, explored)) return false;
    // a': chosen (Sarsa: whenever it bootstraps; Q-learning: whenever the episode goes on)
    const bool bootstrap = !terminal && !(truncated && !bootstraps);
    const bool chooses = q_learning ? !terminal && !truncated : bootstrap;
    if (chooses && (an < 0 || !mdp.is_available(sn, an) || mdp.is_terminal(sn))) {
      if (!mismatch(step, "transition", "a'", std::to_string(an), "an action available at s'",
                    q_learning ? "the episode goes on, so an action is chosen at s'"
                               : "Sarsa bootstraps on the next action"))
        return false;
    } else if (!chooses && an != -1) {
      if (!mismatch(step, "transition", "a'", std::to_string(an), "-1",
                    terminal     ? "no action is chosen at a terminal s'"
                    : q_learning ? "Q-learning chooses no action at a truncation"
                                 : "no action is chosen at a truncation that does not bootstrap"))
        return false;
    }
    const bool have_next =
        chooses && an >= 0 && an < A && !mdp.is_terminal(sn) && mdp.is_available(sn, an);
    Decision next;
    if (!q_learning && have_next) next = decide(sn, step);  // Sarsa: before the update
    // alpha
    if (s >= 0 && a >= 0) {
      const std::int64_t n = ++updates[static_cast<std::size_t>(s) * A + a];
      const std::int64_t ns = ++state_updates[s];
      if (!check_alpha(step, alpha, n, ns)) return false;
    }
    // each table
    Rational total_r(0);
    double total_d = 0;  // the total as a double learner sums it (j = 0..K-1, from 0)
    for (const auto& x : r) {
      total_r += x;
      total_d += to_double_nearest(x);
    }
    for (int t = 0; t < T; ++t) {
      if (!check_update(step, t, s, a, sn, an, before[t], after[t],
                        local ? r : std::vector<Rational>{}, local ? r[t] : total_r,
                        local ? to_double_nearest(r[t]) : total_d, alpha, bootstrap, terminal,
                        have_next, truncated))
        return false;
      Q(t, s, a) = after[t];
    }
    if (!q_learning && have_next)
      next.other = accepted(sn, maximisers(sn));           // after the update: the hint
    if (q_learning && have_next) next = decide(sn, step);  // Q-learning: after the update
    pending = next;
    continues = !terminal && !truncated;
    prev_next = sn;
    prev_next_action = an;
    if (!continues) ++episode;
    if (snapshot_every > 0 && next_step % snapshot_every == 0) {
      snapshot_table = 0;
      snapshot_at = next_step;
    }
    return true;
  }
  bool check_alpha(std::int64_t step, const Rational& alpha, std::int64_t n, std::int64_t ns) {
    auto at = [&](std::int64_t count, std::int64_t episodes, std::int64_t steps,
                  const StepSize<Rational>& sched) -> Rational {
      if (sched.kind == StepSize<Rational>::Kind::visit_count && sched.omega != 1.0)
        return from_double_exact(to_double_nearest(sched.c) /
                                 std::pow(static_cast<double>(count), sched.omega));
      return sched.at(count, episodes, steps);
    };
    const Rational want = at(n, episode, step, step_size);
    if (o.bitwise && !exact) {
      if (to_double_nearest(alpha) == double_alpha(n, step)) return true;
    } else if (close(alpha, want)) {
      return true;
    }
    // which count or unit the value matches
    std::string cause, hint;
    auto matches = [&](const Rational& v) { return close(alpha, v); };
    if (step_size.kind == StepSize<Rational>::Kind::visit_count) {
      if (matches(at(n + 1, episode, step, step_size))) {
        cause = "alpha counted off by one";
        hint = "your alpha is the schedule at n = " + std::to_string(n + 1) +
               ": n(s, a) counts the updates of (s, a) including this one";
      } else if (n > 1 && matches(at(n - 1, episode, step, step_size))) {
        cause = "alpha counted off by one";
        hint = "your alpha is the schedule at n = " + std::to_string(n - 1) +
               ": n(s, a) counts the updates of (s, a) including this one";
      } else if (ns != n && matches(at(ns, episode, step, step_size))) {
        cause = "alpha counted per state instead of per state-action";
        hint = "your alpha is the schedule at n = " + std::to_string(ns) +
               ", the updates of s over all its actions: the count is per (s, a)";
      } else if (matches(at(step + 1, episode, step, step_size))) {
        cause = "alpha counted per step instead of per state-action";
        hint = "your alpha is the schedule at n = " + std::to_string(step + 1) +
               ", the steps of the run: the count is per (s, a)";
      }
    } else if (step_size.kind == StepSize<Rational>::Kind::linear) {
      StepSize<Rational> other = step_size;
      other.unit =
          step_size.unit == ScheduleUnit::steps ? ScheduleUnit::episodes : ScheduleUnit::steps;
      const std::int64_t t = step_size.unit == ScheduleUnit::steps ? step : episode;
      if (matches(at(n, episode, step, other))) {
        cause = "linear alpha in the other unit";
        hint = std::string("your alpha counts ") +
               (other.unit == ScheduleUnit::steps ? "steps" : "episodes") +
               "; the header's schedule counts the other unit";
      } else if (matches(step_size.unit == ScheduleUnit::steps
                             ? at(n, episode, step + 1, step_size)
                             : at(n, episode + 1, step, step_size))) {
        cause = "alpha counted off by one";
        hint = "your alpha is the schedule at t = " + std::to_string(t + 1) +
               ": t counts the units completed before this update";
      }
    }
    const std::string why = "the schedule " + step_size_text + " at update " + std::to_string(n) +
                            " of (s, a), after " + std::to_string(episode) + " episodes and " +
                            std::to_string(step) + " steps" + (hint.empty() ? "" : "; " + hint);
    return mismatch(step, "alpha", "alpha", show(alpha), show(want), why, cause);
  }

  bool check_update(std::int64_t step, int t, int s, int a, int sn, int an, const Rational& before,
                    const Rational& after, const std::vector<Rational>& rewards,
                    const Rational& reward, double reward_d, const Rational& alpha, bool bootstrap,
                    bool terminal, bool have_next, bool truncated_step) {
    const std::string name = "q" + std::to_string(t);
    if (!same(before, Q(t, s, a)) &&
        !mismatch(step, "update", name + "_before", show(before), show(Q(t, s, a)),
                  "the replayed value after the earlier steps (initial " + show(init_t) + ")"))
      return false;
    auto updated = [&](const Rational& y) { return Rational(before + alpha * (y - before)); };
    const bool sn_ok = sn >= 0 && !mdp.is_terminal(sn);
    const Rational sarsa_boot = have_next ? Q(t, sn, an) : Rational(0);
    const Rational q_boot = sn_ok ? best(t, sn) : Rational(0);
    const Rational own = q_learning ? q_boot : sarsa_boot;
    const Rational y = reward + (bootstrap ? Rational(gamma * own) : Rational(0));
    const Rational expected = updated(y);
    if (o.bitwise && !exact) {
      // the documented update in IEEE double, operation by operation:
      // x + alpha ((r + gamma boot) - x), or x + alpha (r - x) without a bootstrap
      const double x = to_double_nearest(before), al = to_double_nearest(alpha);
      const double target =
          bootstrap ? reward_d + to_double_nearest(gamma) * to_double_nearest(own) : reward_d;
      const double want = x + al * (target - x);
      const double got = to_double_nearest(after);
      if (got == want) return true;
      if (close(after, expected))
        return mismatch(step, "update", name + "_after", show(after),
                        ScalarTraits<double>::format(want),
                        "bitwise: the value is the update up to rounding, but not the IEEE "
                        "double of before + alpha ((r + gamma next) - before) computed in this "
                        "order",
                        "the update's operations in another order");
    } else if (close(after, expected)) {
      return true;
    }
    std::string why, cause;
    auto explain = [&](const Rational& candidate, const std::string& w, const std::string& c) {
      if (cause.empty() && close(after, candidate)) {
        why = w;
        cause = c;
      }
    };
    if (bootstrap) {
      const Rational other = q_learning ? sarsa_boot : q_boot;
      if (q_learning ? have_next : sn_ok)
        explain(updated(reward + gamma * other),
                q_learning ? "your value is the update with Q(s', a') of the next action: Sarsa's "
                             "target; Q-learning's is max_a' Q(s', a')"
                           : "your value is the update with max_a' Q(s', a'): Q-learning's "
                             "target; Sarsa's is Q(s', a') of the next action",
                q_learning ? "Sarsa's target in a Q-learner" : "Q-learning's target in Sarsa");
      if (q_learning && sn_ok) {
        const Rational all = best(t, sn, false);
        if (all != q_boot)
          explain(updated(reward + gamma * all),
                  "your max runs over every action, also those unavailable at s' = " +
                      std::to_string(sn) + " (their entries keep initial_q)",
                  "a max over actions unavailable at s'");
      }
    }
    if (terminal) {
      explain(updated(reward + gamma * init_t),
              "your value bootstraps on Q(s', .) = initial_q at the terminal s': terminal values "
              "must be 0",
              "a terminal value that is not zeroed");
    }
    explain(updated(gamma * y),
            "your target is gamma times the method's: the reward r of this step is not "
            "discounted, y = r + gamma (next value)" +
                std::string(terminal ? " and y = r at a terminal s'" : ""),
            terminal ? "the terminal target scaled by gamma" : "the target scaled by gamma");
    explain(Rational(updated(y) + alpha * (y - updated(y))),
            "your value is the update applied twice", "an update applied twice");
    if (truncated_step && bootstrap)
      explain(updated(reward),
              "your value bootstraps with 0 at this truncation; the header says "
              "truncation_bootstraps=1: a time limit is not a terminal state",
              "a truncation treated as terminal");
    if (truncated_step && !bootstrap && !terminal && sn_ok)
      explain(updated(reward + gamma * q_boot),
              "your value bootstraps through s' at this truncation; the header says "
              "truncation_bootstraps=0",
              "a truncation that bootstraps");
    if (!rewards.empty())
      for (int j = 0; j < static_cast<int>(rewards.size()); ++j)
        if (j != t) {
          const Rational yj = rewards[j] + (bootstrap ? Rational(gamma * own) : Rational(0));
          explain(updated(yj),
                  "your value uses component " + std::to_string(j) + "'s reward in table " +
                      std::to_string(t),
                  "rewards of the components swapped");
        }
    return mismatch(step, "update", name + "_after", show(after), show(expected), why, cause);
  }

  TraceCheckResult finish(std::int64_t declared) {
    if (declared >= 0) declared_steps = declared;
    if (finished) return res;
    finished = true;
    lineno = 0;
    if (stopped) return res;
    const std::int64_t last = next_step - 1;
    if (!missing_snapshot(last)) return res;
    if (res.steps != declared_steps &&
        !mismatch(last, "length", "step lines", std::to_string(res.steps),
                  std::to_string(declared_steps),
                  "the header says steps=" + std::to_string(declared_steps)))
      return res;
    res.exploration_expected = sum_eps;
    if (sum_var > 0) {
      res.exploration_allowed = exploration_allowed(sum_var, o.exploration_risk);
      const double dev = static_cast<double>(res.explored) - sum_eps;
      if (std::abs(dev) > res.exploration_allowed) {
        std::string cause, why = fmt::format(
                               "the exploration schedule {} expects {:.6g} explored "
                               "decisions of {}, within {:.4g} (Freedman's inequality, "
                               "false-failure probability {:.0e})",
                               exploration_text, sum_eps, res.decisions, res.exploration_allowed,
                               o.exploration_risk);
        if (exploration.kind == Exploration<Rational>::Kind::glie &&
            std::abs(static_cast<double>(res.explored) - sum_eps_per_step) <=
                res.exploration_allowed) {
          why += fmt::format(
              "; the count fits epsilon decayed per decision of the run ({:.6g} "
              "expected): glie counts the decisions at each state",
              sum_eps_per_step);
          cause = "epsilon decayed per step instead of per state visit";
        }
        mismatch(last, "exploration", "explored decisions", std::to_string(res.explored),
                 fmt::format("{:.6g}", sum_eps), why, cause);
      }
    }
    return res;
  }
};

TraceChecker::TraceChecker(const DecomposedMdp<Rational>& mdp, const std::string& header,
                           std::string source, const TraceCheckOptions& options)
    : impl_(std::make_unique<Impl>(mdp, std::move(source), options)) {
  const auto& o = impl_->o;
  if (!(o.tolerance >= 0) || !std::isfinite(o.tolerance))
    throw InputError("tolerance: must be finite and >= 0");
  if (!(o.exploration_risk > 0 && o.exploration_risk < 1))
    throw InputError("exploration_risk: must be in (0, 1)");
  impl_->read_header(header);
  impl_->set_bitwise();
  impl_->set_advice();
}
TraceChecker::~TraceChecker() = default;
TraceChecker::TraceChecker(TraceChecker&&) noexcept = default;
TraceChecker& TraceChecker::operator=(TraceChecker&&) noexcept = default;
bool TraceChecker::feed(const std::string& line) {
  return impl_->feed(line);
}
TraceCheckResult TraceChecker::finish(std::int64_t declared_steps) {
  return impl_->finish(declared_steps);
}
const TraceCheckResult& TraceChecker::result() const {
  return impl_->res;
}

TraceCheckResult check_trace(const DecomposedMdp<Rational>& mdp, const std::string& text,
                             const std::string& source, const TraceCheckOptions& o) {
  std::istringstream in(text);
  LineReader lines(in, source, ModelFileLimits::max_line_bytes);  // CRLF reads as LF
  std::string line;
  if (!lines.next(line)) throw InputError(source + ": empty (expected 'qdecomp-trace 1')");
  TraceChecker checker(mdp, line, source, o);
  while (lines.next(line))
    if (!checker.feed(line)) break;
  return checker.finish();
}

std::string TraceDiff::message() const {
  if (same) return "the traces agree (" + std::to_string(lines) + " step lines)";
  const std::string where =
      step >= 0
          ? "step " + std::to_string(step) + " (line " + std::to_string(line) +
                (line_b != line ? " of the first, line " + std::to_string(line_b) + " of the second"
                                : "") +
                ")"
          : "line " + std::to_string(line) +
                (line_b != line ? " of the first, line " + std::to_string(line_b) + " of the second"
                                : "");
  return where + ": " + field + " = " + a + " in the first, " + b + " in the second";
}

namespace {

/// A trace read for diff-trace: its header fields and its step and snapshot lines with their
/// file line numbers (comments and blank lines dropped), the last comment naming the columns.
struct DiffTrace {
  std::map<std::string, std::string> header;
  std::vector<std::pair<int, std::vector<std::string>>> lines;
  std::vector<std::string> columns;
};

DiffTrace read_for_diff(const std::string& text, const std::string& src) {
  std::istringstream in(text);
  LineReader lines(in, src, ModelFileLimits::max_line_bytes);  // CRLF reads as LF
  std::string line;
  if (!lines.next(line)) throw InputError(src + ": empty");
  DiffTrace t;
  const auto f = split(line, '\t');
  if (f.empty() || f[0] != "qdecomp-trace 1")
    throw InputError(src + ":1: first field must be 'qdecomp-trace 1' (docs/trace-format.md)");
  for (std::size_t i = 1; i < f.size(); ++i) {
    const auto eq = f[i].find('=');
    if (eq == std::string::npos)
      throw InputError(src + ":1: header field '" + abbreviated(f[i]) + "' is not key=value");
    if (!t.header.emplace(f[i].substr(0, eq), f[i].substr(eq + 1)).second)
      throw InputError(src + ":1: header: the key '" + f[i].substr(0, eq) + "' is given twice");
  }
  while (lines.next(line)) {
    const int lineno = lines.line_number();
    if (!line.empty() && line[0] == '#') {
      if (t.lines.empty()) t.columns = split(line.substr(1), ' ');
      continue;
    }
    auto fields = split(line, ' ');
    if (fields.empty()) continue;  // blank
    t.lines.emplace_back(lineno, std::move(fields));
  }
  return t;
}

}  // namespace

TraceDiff diff_traces(const std::string& ta, const std::string& tb, const std::string& source_a,
                      const std::string& source_b, double tolerance) {
  if (!(tolerance >= 0) || !std::isfinite(tolerance))
    throw InputError("--tolerance: must be finite and >= 0");
  const DiffTrace A = read_for_diff(ta, source_a), B = read_for_diff(tb, source_b);
  TraceDiff d;
  const bool exact = A.header.count("arithmetic") && B.header.count("arithmetic") &&
                     A.header.at("arithmetic") == "exact" && B.header.at("arithmetic") == "exact";
  d.line = d.line_b = 1;
  auto header_diff = [&](const std::map<std::string, std::string>& x,
                         const std::map<std::string, std::string>& y, bool x_first) {
    for (const auto& [k, v] : x) {
      if (k == "model") continue;
      const auto it = y.find(k);
      const std::string other = it == y.end() ? "(absent)" : it->second;
      bool equal = other == v;
      if (!equal && it != y.end() && (k == "gamma" || k == "initial_q")) {
        // a number in the two traces' number formats (exact p/q, double shortest decimal)
        const auto qx = parse_rational(v), qy = parse_rational(other);
        equal = qx && qy && (exact ? *qx == *qy : to_double_nearest(*qx) == to_double_nearest(*qy));
      }
      if (!equal && !(k == "arithmetic" && it != y.end())) {
        d.same = false;
        d.field = "header " + k;
        d.a = x_first ? v : other;
        d.b = x_first ? other : v;
        return true;
      }
    }
    return false;
  };
  if (header_diff(A.header, B.header, true) || header_diff(B.header, A.header, false)) return d;
  const std::size_t n = std::max(A.lines.size(), B.lines.size());
  for (std::size_t k = 0; k < n; ++k) {
    if (k >= A.lines.size() || k >= B.lines.size()) {
      d.same = false;
      d.line = k < A.lines.size() ? A.lines[k].first : 0;
      d.line_b = k < B.lines.size() ? B.lines[k].first : 0;
      d.field = "end of trace";
      d.a = k < A.lines.size() ? "a step line" : "end";
      d.b = k < B.lines.size() ? "a step line" : "end";
      const auto& other = k < A.lines.size() ? A.lines[k].second : B.lines[k].second;
      if (!other.empty() && other[0] != "snapshot") {
        try {
          d.step = static_cast<std::int64_t>(parse_decimal_integer("step", other[0], 0, 1LL << 62));
        } catch (const InputError&) {
        }
      }
      return d;
    }
    const auto& fa = A.lines[k].second;
    const auto& fb = B.lines[k].second;
    if (fa[0] != "snapshot") ++d.lines;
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
      if (equal) continue;
      d.same = false;
      d.line = A.lines[k].first;
      d.line_b = B.lines[k].first;
      if (fa[0] == "snapshot" && fa.size() >= 3) {
        d.field = i < 3 ? std::string(i == 0   ? "line kind"
                                      : i == 1 ? "snapshot steps"
                                               : "snapshot table")
                        : "snapshot after " + fa[1] + " steps, table " + fa[2] + ", entry " +
                              std::to_string(i - 3);
      } else {
        d.field = i < A.columns.size() ? A.columns[i] : "field " + std::to_string(i + 1);
        try {
          d.step = static_cast<std::int64_t>(parse_decimal_integer("step", fa[0], 0, 1LL << 62));
        } catch (const InputError&) {
        }
      }
      d.a = x;
      d.b = y;
      return d;
    }
  }
  return d;
}

}  // namespace qdecomp::oracle

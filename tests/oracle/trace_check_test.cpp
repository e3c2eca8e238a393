// The trace checker (src/oracle/trace_check.hpp) in process: qdecomp's own traces of the four
// learners replay with PASS (exact and double, with truncations, unavailable actions, terminal
// states and snapshots); every header it cannot read completely is refused; and each edit of a
// correct trace (a wrong alpha under the CLI's schedule spelling, cut, renumbered, a flipped
// explored flag, a moved snapshot, ...) is a mismatch of the right kind, with the likely cause
// where the edit is one of the classic learner bugs. Expected values in comments are derived by
// hand from the update rules of docs/learners.md.
#include <catch2/catch.hpp>

#include <sstream>
#include <string>
#include <vector>

#include "qdecomp/learn/schedule_text.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/oracle/trace_check.hpp"
#include "qdecomp/oracle/trace_write.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"

using namespace qdecomp;
using learn::is_local;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::method_name;
using learn::parse_exploration;
using learn::parse_step_size;
using namespace qdecomp::oracle;

namespace {

/// s0: stay -> s0 pays (1, 0); leave -> s1 pays (0, 3); jump -> T pays (0, 0).
/// s1: stay -> T pays (0, 1); leave -> T pays (1, 0); jump unavailable. gamma = 1/2.
const char* kHintModel =
    "qdecomp-model 1\nname hint\ngamma 1/2\nstates 3 s0 s1 T\nactions 3 stay leave jump\n"
    "components 2 first second\nterminal 2\nunavailable 1 2\n"
    "t 0 0 0 1 1 0\nt 0 1 1 1 0 3\nt 0 2 2 1 0 0\nt 1 0 2 1 0 1\nt 1 1 2 1 1 0\n";

DecomposedMdp<Rational> hint_model() {
  std::istringstream in(kHintModel);
  return read_model(in, "hint.qdm");
}

DecomposedMdp<Rational> model_file(const std::string& name) {
  return read_model_file(std::string(QDECOMP_TEST_DATA_DIR) + "/models/" + name);
}

template <class Scalar>
LearnerOptions<Scalar> options(LearnMethod m, const std::string& alpha, const std::string& eps,
                               const std::string& initial = "0") {
  LearnerOptions<Scalar> o;
  o.method = m;
  o.step_size = parse_step_size<Scalar>(alpha, "alpha");
  o.exploration = parse_exploration<Scalar>(eps, "eps");
  const Rational q = *parse_rational(initial);
  if constexpr (ScalarTraits<Scalar>::is_exact)
    o.initial_q = q;
  else
    o.initial_q = to_double_nearest(q);
  return o;
}

std::string exact_trace(const DecomposedMdp<Rational>& mdp, const LearnerOptions<Rational>& o,
                        std::int64_t steps, std::uint64_t seed = 1, std::int64_t snapshots = 0) {
  return learner_trace(mdp, o, seed, "m.qdm", steps, snapshots);
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> v;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) v.push_back(l);
  return v;
}
std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& l : v) s += l + "\n";
  return s;
}
std::vector<std::string> fields(const std::string& line) {
  std::vector<std::string> f;
  std::istringstream in(line);
  for (std::string x; in >> x;) f.push_back(x);
  return f;
}
std::string unfields(const std::vector<std::string>& f) {
  std::string s;
  for (const auto& x : f) s += (s.empty() ? "" : " ") + x;
  return s;
}
/// The trace with header key k set to v.
std::string with_header(const std::string& text, const std::string& k, const std::string& v) {
  auto l = lines_of(text);
  const auto at = l[0].find("\t" + k + "=");
  REQUIRE(at != std::string::npos);
  const auto end = l[0].find('\t', at + 1);
  l[0] =
      l[0].substr(0, at) + "\t" + k + "=" + v + (end == std::string::npos ? "" : l[0].substr(end));
  return join(l);
}

TraceCheckResult check(const DecomposedMdp<Rational>& mdp, const std::string& text,
                       bool keep_going = false) {
  TraceCheckOptions o;
  o.keep_going = keep_going;
  return check_trace(mdp, text, "t.trace", o);
}

std::string first_kind(const TraceCheckResult& r) {
  return r.examples.empty() ? std::string("(none)") : r.examples.front().kind;
}

}  // namespace

TEST_CASE("trace check: qdecomp's own traces of the four learners pass", "[oracle][trace]") {
  const LearnMethod methods[] = {LearnMethod::local_q, LearnMethod::local_sarsa,
                                 LearnMethod::global_q, LearnMethod::global_sarsa};
  const auto de = dollars_euros_mdp(DollarsEurosOptions{});
  const auto unavailable = model_file("unavailable_action.qdm");
  const auto hint = hint_model();
  for (LearnMethod m : methods) {
    INFO(method_name(m));
    // exact, the trace command's defaults
    auto r = check(de, exact_trace(de, options<Rational>(m, "visit-count:1:1", "glie:100"), 400));
    CHECK(r.pass);
    CHECK(r.steps == 400);
    CHECK(r.greedy_checked > 0);
    CHECK(r.exploration_allowed > 0);
    // truncations that bootstrap and that do not, initial values above the limits, snapshots
    for (bool boots : {true, false}) {
      auto o = options<Rational>(m, "constant:1/2", "constant:1/3", "5");
      o.max_episode_steps = 3;
      o.truncation_bootstraps = boots;
      r = check(unavailable, exact_trace(unavailable, o, 200, 4, 7));
      CHECK(r.pass);
      CHECK(r.snapshots == 200 / 7);  // K = 1: one table
    }
    r = check(hint, exact_trace(hint, options<Rational>(m, "linear:1:1/10:50:steps", "glie:2", "5"),
                                300, 9, 10));
    CHECK(r.pass);
    CHECK(r.snapshots == 30 * (is_local(m) ? 2 : 1));
    // double arithmetic, omega != 1
    const auto d = hint.convert<double>();
    auto od = options<double>(m, "visit-count:1:0.7", "glie:10", "1");
    r = check(hint, learner_trace(d, od, 7, "m.qdm", 500));
    CHECK(r.pass);
    INFO(r.message());
  }
}

TEST_CASE("trace check: the header's schedules in the one grammar - every alpha checked",
          "[oracle][trace]") {
  // a false PASS once found: alpha(n + 1) under a header that spells the schedule as the
  // CLI's option does. Local Q on the hint model, alpha = 1/n: the first update of any (s, a)
  // has alpha 1; the off-by-one learner writes 1/2.
  const auto mdp = hint_model();
  const std::string good =
      exact_trace(mdp, options<Rational>(LearnMethod::local_q, "visit-count:1:1", "glie:10"), 40);
  REQUIRE(check(mdp, good).pass);
  for (const char* spelling : {"visit-count:1:1", "visit-count", "visit-count:1",
                               "visit_count(c=1, omega=1)", "visit_count(c=1/1, omega=1.0)"}) {
    INFO(spelling);
    const std::string t = with_header(good, "step_size", spelling);
    CHECK(check(mdp, t).pass);
    // the first step with alpha 1/2 instead of 1 (and after consistent with it)
    auto l = lines_of(t);
    auto f = fields(l[2]);
    REQUIRE(f[12] == "1");  // alpha of step 0: the first update of its (s, a)
    f[12] = "1/2";
    l[2] = unfields(f);
    const auto r = check(mdp, join(l));
    CHECK_FALSE(r.pass);
    CHECK(r.field == "alpha");
    CHECK(r.why.find("n = 2: n(s, a) counts the updates of (s, a) including this one") !=
          std::string::npos);
    CHECK(r.examples.front().cause == "alpha counted off by one");
  }
  // anything else is refused, naming the accepted forms (never "alpha taken as given")
  for (const char* bad :
       {"banana", "Visit_count(c=1, omega=1)", "glie(c=100)", "visit_count(c=1,omega=1)",
        "visit_count (c=1, omega=1)", "visit_count(c=1, omega=1) ", "constant(1/2", "constant(0)",
        "visit-count:1:0.7:1", "linear(1 -> 1/10 over 0 steps)",
        "linear(1 -> 1/10 over 10 hours)"}) {
    INFO(bad);
    try {
      check(mdp, with_header(good, "step_size", bad));
      FAIL("accepted");
    } catch (const InputError& e) {
      CHECK(std::string(e.what()).find("header: step_size") != std::string::npos);
    }
  }
  // omega != 1 is irrational: refused in exact traces
  CHECK_THROWS_WITH(check(mdp, with_header(good, "step_size", "visit-count:1:0.7")),
                    Catch::Contains("irrational"));
}

TEST_CASE("trace check: every header field is read - once", "[oracle][trace]") {
  const auto mdp = hint_model();
  const std::string good =
      exact_trace(mdp, options<Rational>(LearnMethod::local_sarsa, "constant:1/2", "glie:10"), 30);
  REQUIRE(check(mdp, good).pass);
  const std::pair<const char*, const char*> bad[] = {{"exploration", "banana"},
                                                     {"exploration", "visit-count:1:1"},
                                                     {"run", "-5"},
                                                     {"run", "+1"},
                                                     {"seed", "18446744073709551616"},
                                                     {"truncation_bootstraps", "2"},
                                                     {"truncation_bootstraps", ""},
                                                     {"start_states", "2"},  // T is terminal
                                                     {"start_states", "0,,1"},
                                                     {"start_states", "3"},
                                                     {"max_episode_steps", "-1"},
                                                     {"steps", "1e3"},
                                                     {"initial_q", "0x10"}};
  for (const auto& [k, v] : bad) {
    INFO(k << "=" << v);
    CHECK_THROWS_AS(check(mdp, with_header(good, k, v)), InputError);
  }
  auto l = lines_of(good);
  // a duplicated key, an unknown key, a missing key
  CHECK_THROWS_WITH(check(mdp, join({l[0] + "\tsteps=30", l[1]})), Catch::Contains("twice"));
  CHECK_THROWS_WITH(check(mdp, join({l[0] + "\tlearner=mine", l[1]})),
                    Catch::Contains("unknown key 'learner'"));
  std::string no_run = l[0];
  no_run.erase(no_run.find("\trun=0"), 6);
  CHECK_THROWS_WITH(check(mdp, join({no_run, l[1]})), Catch::Contains("no 'run'"));
  // spaces instead of TABs: the message says so
  std::string spaced = l[0];
  for (auto& c : spaced)
    if (c == '\t') c = ' ';
  CHECK_THROWS_WITH(check(mdp, join({spaced})), Catch::Contains("TAB"));
}

TEST_CASE("trace check: CRLF line ends read as LF ones (LineReader)", "[oracle][trace]") {
  // the same trace with CRLF line ends: the same verdict and counts, line for line; a '\r'
  // inside a line stays a byte of it (refused where the grammar has no room for it)
  const auto mdp = model_file("three_components.qdm");
  const auto o = options<Rational>(LearnMethod::local_q, "visit-count:1:1", "glie:10");
  const std::string good = exact_trace(mdp, o, 30, 2, 0);
  std::string crlf;
  for (char c : good) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  REQUIRE(crlf != good);
  const TraceCheckResult lf_result = check(mdp, good);
  const TraceCheckResult crlf_result = check(mdp, crlf);
  CHECK(lf_result.pass);
  CHECK(crlf_result.pass);
  CHECK(crlf_result.steps == 30);
  CHECK(crlf_result.steps == lf_result.steps);
  CHECK(crlf_result.report() == lf_result.report());
  auto l = lines_of(good);
  l[2].insert(l[2].size() / 2, "\r");
  CHECK_THROWS_AS(check(mdp, join(l)), InputError);
}

TEST_CASE("trace check: numbering - episodes - truncations and length", "[oracle][trace]") {
  const auto mdp = model_file("unavailable_action.qdm");  // no terminal state: truncations
  auto o = options<Rational>(LearnMethod::local_q, "visit-count:1:1", "glie:10");
  o.max_episode_steps = 10;
  const std::string good = exact_trace(mdp, o, 40, 3, 0);
  REQUIRE(check(mdp, good).pass);
  const auto l = lines_of(good);  // l[2 + k] is step k
  auto edit = [&](int k, int field, const std::string& v) {
    auto c = l;
    auto f = fields(c[2 + k]);
    f[field] = v;
    c[2 + k] = unfields(f);
    return join(c);
  };
  // cut after 15 of the header's 40 steps
  {
    const auto r = check(mdp, join(std::vector<std::string>(l.begin(), l.begin() + 17)));
    CHECK_FALSE(r.pass);
    CHECK(first_kind(r) == "length");
  }
  // renumbered, duplicated, another episode
  CHECK(first_kind(check(mdp, edit(5, 0, "6"))) == "numbering");
  {
    auto c = l;
    c.insert(c.begin() + 8, c[7]);
    CHECK(first_kind(check(mdp, join(c))) == "numbering");
  }
  CHECK(first_kind(check(mdp, edit(3, 1, "77"))) == "numbering");
  // truncated = 1 in the middle of an episode (step 3 is its 4th step) and a missing truncation
  // (step 9 is the 10th step of episode 0)
  // (K = 1, T = 1: the fields are step episode s a r_0 s' a' before after alpha explored
  // terminal truncated)
  REQUIRE(fields(l[2 + 9])[12] == "1");
  CHECK(first_kind(check(mdp, edit(3, 12, "1"))) == "episode");
  CHECK(first_kind(check(mdp, edit(9, 12, "0"))) == "episode");
  // the header's limit differs from the episodes' length
  CHECK(first_kind(check(mdp, with_header(good, "max_episode_steps", "3"))) == "episode");
  CHECK(first_kind(check(mdp, with_header(good, "max_episode_steps", "0"))) == "episode");
  // a start state outside start_states
  {
    const int s0 = std::stoi(fields(l[2])[2]);
    const auto r = check(mdp, with_header(good, "start_states", std::to_string(1 - s0)));
    CHECK(first_kind(r) == "episode");
  }
}

TEST_CASE("trace check: snapshots are where the header says", "[oracle][trace]") {
  const auto mdp = hint_model();
  const std::string good = exact_trace(
      mdp, options<Rational>(LearnMethod::global_q, "constant:1/2", "glie:10", "1"), 30, 2, 10);
  REQUIRE(check(mdp, good).pass);
  auto l = lines_of(good);
  std::size_t snap = 0;
  for (std::size_t i = 0; i < l.size(); ++i)
    if (l[i].rfind("snapshot 10 ", 0) == 0) snap = i;
  REQUIRE(snap > 0);
  auto deleted = l;
  deleted.erase(deleted.begin() + static_cast<long>(snap));
  CHECK(first_kind(check(mdp, join(deleted))) == "snapshot");
  auto moved = l;
  std::swap(moved[snap], moved[snap + 1]);  // after step 10's line instead of step 9's
  CHECK(first_kind(check(mdp, join(moved))) == "snapshot");
  // a snapshot line in a trace without snapshot_every
  auto plain = lines_of(exact_trace(
      mdp, options<Rational>(LearnMethod::global_q, "constant:1/2", "glie:10", "1"), 30, 2, 0));
  plain.insert(plain.begin() + 12, l[snap]);
  CHECK(first_kind(check(mdp, join(plain))) == "snapshot");
}

TEST_CASE("trace check: greedy actions and exploration flags", "[oracle][trace]") {
  const auto mdp = hint_model();
  const std::string good = exact_trace(
      mdp, options<Rational>(LearnMethod::local_q, "constant:1/2", "constant:1/2", "5"), 300, 4);
  REQUIRE(check(mdp, good).pass);
  // explored 1 -> 0 on a step whose action is not the greedy one
  auto l = lines_of(good);
  bool edited = false;
  for (std::size_t i = 2; i < l.size() && !edited; ++i) {
    auto f = fields(l[i]);
    if (f[13] != "1") continue;
    auto c = l;
    f[13] = "0";
    c[i] = unfields(f);
    const auto r = check(mdp, join(c));
    if (r.pass) continue;  // the random action happened to be the greedy one
    CHECK(first_kind(r) == "action");
    CHECK(r.field == "a");
    edited = true;
  }
  CHECK(edited);
  // epsilon 0 or 1: the flags are checked exactly
  auto g0 = with_header(good, "exploration", "constant(0)");
  CHECK(first_kind(check(mdp, g0)) == "exploration");
  CHECK(first_kind(check(mdp, with_header(good, "exploration", "constant(1)"))) == "exploration");
  // the count of explored decisions: the learner explored with 1/2, the header says 1/5. In
  // 300 decisions the expectation is 60 against about 150 explored; the allowed deviation at
  // risk 1e-9 is about 8.5 + sqrt(73 + 2 * 64 * 25.6) = 66 (W = 300 * 4/25 = 48, v = 64).
  {
    const auto r = check(mdp, with_header(good, "exploration", "constant(1/5)"), true);
    CHECK_FALSE(r.pass);
    bool found = false;
    for (const auto& e : r.examples) found = found || e.field == "explored decisions";
    CHECK(found);
  }
  // ... while the true schedule passes, with the counts reported
  const auto ok = check(mdp, good);
  CHECK(ok.decisions == 300);
  CHECK(ok.exploration_expected == Approx(150));
  CHECK(std::abs(static_cast<double>(ok.explored) - 150) <= ok.exploration_allowed);
}

TEST_CASE("trace check: --keep-going shows every bug - with its likely cause", "[oracle][trace]") {
  const auto mdp = hint_model();
  // local Q, initial Q 5 (above every value), constant alpha 1/2, no exploration: from s0 the
  // greedy action is stay (lowest index among ties), later others.
  const std::string good = exact_trace(
      mdp, options<Rational>(LearnMethod::local_q, "constant:1/2", "constant:1/2", "5"), 200, 5);
  REQUIRE(check(mdp, good).pass);
  auto l = lines_of(good);
  // plant two bugs: a wrong q0_after on the first terminal step, and a wrong alpha later on
  int terminal_line = -1, later = -1;
  for (int i = 2; i < static_cast<int>(l.size()); ++i) {
    const auto f = fields(l[i]);
    if (f[14] == "1" && terminal_line < 0)
      terminal_line = i;
    else if (terminal_line > 0 && i > terminal_line + 20 && later < 0)
      later = i;
  }
  REQUIRE(terminal_line > 0);
  REQUIRE(later > 0);
  auto c = l;
  {
    auto f = fields(c[terminal_line]);
    // q0_after at a terminal step with initial_q bootstrapped: before + 1/2 (r0 + 1/2 * 5 - before)
    const Rational before = *parse_rational(f[8]), r0 = *parse_rational(f[4]);
    f[9] = format_rational(Rational(before + Rational(1, 2) * (r0 + Rational(5, 2) - before)));
    c[terminal_line] = unfields(f);
  }
  {
    auto f = fields(c[later]);
    f[12] = "1/3";
    c[later] = unfields(f);
  }
  const auto stop = check(mdp, join(c));
  CHECK_FALSE(stop.pass);
  CHECK(stop.mismatches == 1);
  const auto all = check(mdp, join(c), true);
  CHECK_FALSE(all.pass);
  CHECK(all.mismatches >= 2);
  bool terminal_cause = false, alpha_kind = false;
  for (const auto& [cause, n] : all.causes)
    terminal_cause = terminal_cause || cause == "a terminal value that is not zeroed";
  for (const auto& [kind, n] : all.kinds) alpha_kind = alpha_kind || kind == "alpha";
  CHECK(terminal_cause);
  CHECK(alpha_kind);
  CHECK(all.report().find("likely causes:") != std::string::npos);
}

TEST_CASE("trace check: hints for the classic update bugs", "[oracle][trace]") {
  const auto mdp = hint_model();
  // hand-made local-Q steps from initial Q 5 with alpha 1/2 (gamma 1/2):
  const std::string header = lines_of(exact_trace(
      mdp, options<Rational>(LearnMethod::local_q, "constant:1/2", "constant:0", "5"), 1))[0];
  auto one = [&](const std::string& step) {
    return check(mdp, with_header(header + "\n" + step + "\n", "steps", "1"));
  };
  // s1 --stay--> T pays (0, 1): q1 = 5 + 1/2 (1 - 5) = 3; scaled by gamma: 5 + 1/2 (1/2 - 5) =
  // 11/4
  auto r = one("0 0 1 0 0 1 2 -1 5 5/2 5 11/4 1/2 0 1 0");
  CHECK(r.field == "q1_after");
  CHECK(r.examples.front().cause == "the terminal target scaled by gamma");
  // s0 --leave--> s1 pays (0, 3): the max over s1's available actions is 5 (nothing updated
  // yet), so no difference; first update s1's entries by one step each, then leave:
  // step 0: s1 stay -> T: q0 = 5 + 1/2 (0 - 5) = 5/2, q1 = 3; ends the episode.
  // step 1: s1 leave -> T: q0 = 5 + 1/2 (1 - 5) = 3, q1 = 5/2.
  // step 2: s0 leave -> s1 (0, 3): q0 = 5 + 1/2 (0 + 1/2 max(5/2, 3) - 5) = 13/4; with the max
  //   over all of s1's entries (jump keeps 5): 5 + 1/2 (5/2 - 5) = 15/4.
  const std::string s0 = "0 0 1 0 0 1 2 -1 5 5/2 5 3 1/2 0 1 0";
  const std::string s1 = "1 1 1 1 1 0 2 -1 5 3 5 5/2 1/2 0 1 0";
  auto three = [&](const std::string& step2) {
    return check(mdp,
                 with_header(header + "\n" + s0 + "\n" + s1 + "\n" + step2 + "\n", "steps", "3"));
  };
  // (the first step of episode 2 is greedy at s0: every sum is 10, lowest index is stay; so
  // this step is marked explored)
  REQUIRE(three("2 2 0 1 0 3 1 0 5 13/4 5 19/4 1/2 1 0 0").pass == false);  // eps 0: explored
  auto header2 = with_header(header, "exploration", "constant(1/2)");
  auto three2 = [&](const std::string& step2) {
    return check(mdp,
                 with_header(header2 + "\n" + s0 + "\n" + s1 + "\n" + step2 + "\n", "steps", "3"));
  };
  // q1 = 5 + 1/2 (3 + 1/2 max(3, 5/2) - 5) = 19/4 (the max over all: also 5 -> 5 + 1/2 (3 +
  // 5/2 - 5) = 21/4)
  CHECK(three2("2 2 0 1 0 3 1 0 5 13/4 5 19/4 1/2 1 0 0").pass);
  r = three2("2 2 0 1 0 3 1 0 5 15/4 5 19/4 1/2 1 0 0");
  CHECK(r.field == "q0_after");
  CHECK(r.examples.front().cause == "a max over actions unavailable at s'");
  // the update applied twice at step 0: 5/2 -> 5/2 + 1/2 (0 - 5/2) = 5/4
  r = one("0 0 1 0 0 1 2 -1 5 5/4 5 3 1/2 0 1 0");
  CHECK(r.examples.front().cause == "an update applied twice");
  // swapped components: table 0 fed r_1 = 1: 5 + 1/2 (1 - 5) = 3
  r = one("0 0 1 0 0 1 2 -1 5 3 5 3 1/2 0 1 0");
  CHECK(r.examples.front().cause == "rewards of the components swapped");
  // an episode reset that keeps the last state: the second episode starts at T
  r = check(mdp, with_header(header + "\n" + s0 + "\n1 1 2 0 0 0 2 -1 0 0 0 0 1/2 0 1 0\n", "steps",
                             "2"));
  CHECK(r.examples.front().cause == "an episode reset that keeps the last state");
}

TEST_CASE("trace check: the schedule grammar reads back every describe() text", "[oracle][trace]") {
  for (const char* spec :
       {"constant:1/2", "constant:0.25", "linear:1:1/10:100", "linear:1:0.1:7:steps", "visit-count",
        "visit-count:1/2", "visit-count:1:0.7", "visit-count:0.9:0.55"}) {
    INFO(spec);
    const auto d = parse_step_size<double>(spec, "s");
    const auto back = parse_step_size<double>(d.describe(), "s");
    CHECK(back.describe() == d.describe());
    CHECK(back.at(7, 3, 11) == d.at(7, 3, 11));
  }
  for (const char* spec :
       {"constant:0", "linear:1:0:10:episodes", "glie", "glie:100", "glie:1/3"}) {
    INFO(spec);
    const auto q = parse_exploration<Rational>(spec, "e");
    const auto back = parse_exploration<Rational>(q.describe(), "e");
    CHECK(back.describe() == q.describe());
    CHECK(back.at(5, 2, 9) == q.at(5, 2, 9));
  }
  CHECK_THROWS_WITH(parse_step_size<double>("glie:100", "--step-size"),
                    Catch::Contains("accepted: constant:V"));
}

TEST_CASE("diff-trace: comments - header keys and lengths on both sides", "[oracle][trace]") {
  const auto mdp = hint_model();
  const std::string a =
      exact_trace(mdp, options<Rational>(LearnMethod::local_q, "constant:1/2", "glie:10"), 20);
  CHECK(diff_traces(a, a, "a", "b").same);
  // a step line replaced by a comment in one trace (was: "agree")
  auto l = lines_of(a);
  auto c = l;
  c[6] = "# " + c[6];
  CHECK_FALSE(diff_traces(join(c), a, "a", "b").same);
  CHECK_FALSE(diff_traces(a, join(c), "a", "b").same);
  // a header key only in the second
  const auto d =
      diff_traces(a, join({l[0] + "\tties=any"}) + join({l.begin() + 1, l.end()}), "a", "b");
  CHECK_FALSE(d.same);
  CHECK(d.field == "header ties");
  // the differing step is named
  auto e = l;
  auto f = fields(e[9]);
  f[9] = "12345";
  e[9] = unfields(f);
  const auto dd = diff_traces(a, join(e), "a", "b");
  CHECK(dd.step == 7);
  CHECK(dd.message().find("step 7") != std::string::npos);
}

TEST_CASE("trace check: bitwise double traces", "[oracle][trace]") {
  // qdecomp's double learner computes x + alpha ((r + gamma boot) - x) in this order, so its
  // double traces replay bit for bit, under every schedule kind and for the four learners
  const auto mdp = hint_model();
  const auto d = mdp.convert<double>();
  TraceCheckOptions bitwise;
  bitwise.bitwise = true;
  const LearnMethod methods[] = {LearnMethod::local_q, LearnMethod::local_sarsa,
                                 LearnMethod::global_q, LearnMethod::global_sarsa};
  for (LearnMethod m : methods)
    for (const char* alpha : {"visit-count:1:0.7", "visit-count:1/3", "linear:1:0.1:77:steps",
                              "linear:0.9:0.2:7", "constant:0.3"}) {
      INFO(method_name(m) << " " << alpha);
      auto o = options<double>(m, alpha, "glie:10", "1.5");
      o.max_episode_steps = 5;
      const std::string t = learner_trace(d, o, 3, "m.qdm", 600, 50);
      const auto r = check_trace(mdp, t, "t", bitwise);
      CHECK(r.pass);
      INFO(r.message());
    }
  // one value moved by one unit in the last place: within the tolerance, not bitwise
  const std::string t =
      learner_trace(d, options<double>(LearnMethod::local_q, "visit-count:1:0.7", "glie:10", "1.5"),
                    3, "m.qdm", 50);
  auto l = lines_of(t);
  auto f = fields(l[12]);
  const double x = std::stod(f[9]);
  f[9] = ScalarTraits<double>::format(std::nextafter(x, 1e300));
  l[12] = unfields(f);
  CHECK(check(mdp, join(l)).pass);
  const auto r = check_trace(mdp, join(l), "t", bitwise);
  CHECK_FALSE(r.pass);
  CHECK(r.field == "q0_after");
}

TEST_CASE("trace check: the advice on initial values that hide bugs", "[oracle][trace]") {
  // the hint model: terminal T and an unavailable action; |r_j| <= 3, gamma 1/2, so every
  // |Q_j| <= 3 / (1 - 1/2) = 6: initial values up to 6 may hide the bugs, 7 does not
  const auto mdp = hint_model();
  for (const char* init : {"0", "5", "6"}) {
    INFO(init);
    const auto r = check(
        mdp, exact_trace(
                 mdp, options<Rational>(LearnMethod::local_q, "constant:1/2", "glie:2", init), 20));
    CHECK(r.pass);
    CHECK(r.advice.find("test again with initial_q = 7") != std::string::npos);
    CHECK(r.report().find("note: initial_q = ") != std::string::npos);
  }
  CHECK(check(mdp,
              exact_trace(
                  mdp, options<Rational>(LearnMethod::local_q, "constant:1/2", "glie:2", "7"), 20))
            .advice.empty());
  // a model with neither terminal states nor unavailable actions: no advice
  std::istringstream in(
      "qdecomp-model 1\ngamma 1/2\nstates 1\nactions 1\ncomponents 1 r\n"
      "t 0 0 0 1 1\n");
  const auto loop = read_model(in, "loop.qdm");
  CHECK(
      check(loop, exact_trace(
                      loop, options<Rational>(LearnMethod::local_q, "constant:1/2", "glie:2"), 10))
          .advice.empty());
}

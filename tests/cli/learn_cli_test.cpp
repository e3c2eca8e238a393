// `qdecomp learn` and `qdecomp trace` through the built CLI (docs/cli.md, docs/trace-format.md).
// Expected values are derived independently of the code under test: the references by hand
// from the dollars-euros closed forms (comments), the learned means by re-running the library
// learner (src/learn, itself tested against hand-computed updates in tests/learn), the t
// quantiles from printed tables, and the trace lines by hand (derivation below).
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "qdecomp/learn/runner.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"
#include "support/run_cli.hpp"

using qdecomp::testing::run_cli;
using qdecomp::testing::slurp;
namespace fs = std::filesystem;
using namespace qdecomp;
using learn::Exploration;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::run_seeds;
using learn::RunSeedsOptions;
using learn::Simulator;
using learn::StepSize;

namespace {

fs::path fresh_dir(const std::string& name) {
  const fs::path d =
      fs::temp_directory_path() / ("qdecomp_learn_cli_" + std::to_string(::getpid()) + "_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  std::string l;
  while (std::getline(in, l)) out.push_back(l);
  return out;
}

std::vector<std::string> words(const std::string& line, char sep = ' ') {
  std::vector<std::string> out;
  std::string cur;
  for (char c : line) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

/// The tiny hand model of the trace test (see "trace --exact: hand-derived lines").
const char* kTinyModel =
    "qdecomp-model 1\n"
    "name tiny\n"
    "gamma 1/2\n"
    "states 3 A B T\n"
    "actions 2 x y\n"
    "components 2 c0 c1\n"
    "terminal 2\n"
    "t 0 0 2 1 1 0\n"
    "t 0 1 1 1 0 0\n"
    "t 1 0 0 1 0 1\n"
    "t 1 1 2 1 2 -1\n";

/// Dyadic probabilities and rewards: doubles represent every number of the model exactly.
const char* kDyadicModel =
    "qdecomp-model 1\n"
    "name dyadic\n"
    "gamma 1/2\n"
    "states 3 A B T\n"
    "actions 2 x y\n"
    "components 2 c0 c1\n"
    "terminal 2\n"
    "t 0 0 0 1/4 1 0\n"
    "t 0 0 1 1/2 0 1/2\n"
    "t 0 0 2 1/4 1 1\n"
    "t 0 1 1 3/4 -1/4 1\n"
    "t 0 1 2 1/4 0 0\n"
    "t 1 0 0 1/2 1/2 1/2\n"
    "t 1 0 1 1/2 0 -1\n"
    "t 1 1 2 1/8 2 0\n"
    "t 1 1 0 7/8 0 1/4\n";

std::string write_model(const fs::path& dir, const std::string& name, const char* text) {
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p.string();
}

}  // namespace

TEST_CASE("learn dollars-euros: JSON structure - references - means and intervals", "[cli]") {
  // 5 seeds of 2000 steps: quick, and enough to check the plumbing exactly.
  const auto r = run_cli(
      "learn dollars-euros --method local-q --steps 2000 --seeds 5 --seed 42 --format json");
  REQUIRE(r.exit_code == 0);
  CHECK(r.err.empty());  // no progress indicator when stderr is not a terminal
  const auto j = nlohmann::json::parse(r.out);
  CHECK(j["method"] == "local-q");
  CHECK(j["root_seed"] == "42");
  CHECK(j["runs"] == 5);
  CHECK(j["run_indices"] == "0..4");
  CHECK(j["steps"] == 2000);
  CHECK(j["reference"]["target"] == "Q~_j");
  CHECK(j["schedules"]["step_size"] == "visit_count(c=1, omega=0.7)");
  CHECK(j["schedules"]["exploration"] == "glie(c=100)");
  // s0 only (the other states are terminal): 4 actions x 2 components, one policy row.
  REQUIRE(j["entries"].size() == 8);
  REQUIRE(j["policy"].size() == 1);
  CHECK(j["policy"][0]["pi_star"] == "Up");
  CHECK(j["policy"][0]["pi_tilde"] == "NoOp");
  // Hand-derived references at (1/10, 9/10), c = 1 - eps gamma = 91/100:
  // V~_d = (1 - eps)/c = 90/91 = Q~_d(Left) = (1-eps) 1 + eps gamma V~_d; Q~_d(NoOp) = gamma V~_d
  // = 81/91; Q~_d(Right) = eps gamma V~_d = 81/910; Q~_d(Up) = (1-eps)(3/5) + eps gamma V~_d =
  // 27/50 + 81/910 = 1431/2275.
  std::map<std::string, std::string> want = {
      {"Left/dollars", "90/91"},   {"NoOp/dollars", "81/91"}, {"Right/dollars", "81/910"},
      {"Up/dollars", "1431/2275"}, {"Right/euros", "90/91"},  {"Left/euros", "81/910"}};
  // Independent recomputation of the means with the library learner (same runs, options).
  const auto mdp = dollars_euros_mdp().convert<double>();
  Simulator<double> sim(mdp);
  LearnerOptions<double> o;
  o.method = LearnMethod::local_q;
  o.step_size = StepSize<double>::visit_count(1.0, 0.7);
  o.exploration = Exploration<double>::glie(100.0);
  RunSeedsOptions ro;
  ro.runs = 5;
  ro.steps = 2000;
  const auto res = run_seeds(sim, o, 42, ro);
  const double t4 = 2.7764451051977987;  // t_4(0.975), printed tables: 2.776
  CHECK(j["t_quantile"].get<double>() == Approx(t4).epsilon(1e-12));
  const char* names[] = {"Left", "Up", "Right", "NoOp"};
  for (const auto& e : j["entries"]) {
    const std::string key = e["action"].get<std::string>() + "/" + e["table"].get<std::string>();
    INFO(key);
    if (want.count(key)) CHECK(e["reference_text"] == want[key]);
    int a = 0;
    while (names[a] != e["action"].get<std::string>()) ++a;
    const int t = e["table"] == "dollars" ? 0 : 1;
    double mean = 0;
    for (const auto& x : res) mean += x.Q(t, 0, a);
    mean /= 5;
    double ss = 0;
    for (const auto& x : res) ss += (x.Q(t, 0, a) - mean) * (x.Q(t, 0, a) - mean);
    const double hw = t4 * std::sqrt(ss / 4) / std::sqrt(5.0);
    CHECK(e["mean"].get<double>() == mean);
    CHECK(e["ci_half_width"].get<double>() == Approx(hw).epsilon(1e-12));
    CHECK(e["inside"].get<bool>() ==
          (std::fabs(mean - e["reference"].get<double>()) <= e["ci_half_width"].get<double>()));
  }
  int noop = 0;
  for (const auto& x : res) noop += x.greedy[0] == 3;
  CHECK(j["policy"][0]["agreeing"].get<int>() >= noop);  // majority count >= any action's count
  // The exact values of the runs' greedy policies at s0, hand-derived: NoOp forever is worth 0
  // (= V^pi~ at (1/10, 9/10), pi~ = NoOp); Up is worth V*(s0) = Q*(s0, Up) = (1 - eps)(6/5) +
  // eps gamma V*(s0), i.e. V* = (27/25) / (91/100) = 108/91; Left and Right (each reward 1 with
  // probability 1 - eps, else back to s0 and again) are worth (1 - eps)/c = 90/91.
  const auto& g = j["greedy_values"];
  CHECK(g["limit"] == "V^pi~");
  CHECK(g["evaluation"] == "exact rational evaluation");
  CHECK(g["bound"].get<double>() == 0.0);
  CHECK(g["improper_runs"] == 0);
  CHECK(g["unchecked_runs"] == 0);
  REQUIRE(g["states"].size() == 1);
  CHECK(g["states"][0]["v_star_text"] == "108/91");
  CHECK(g["states"][0]["v_pi_tilde_text"] == "0");
  const double by_action[] = {90.0 / 91, 108.0 / 91, 90.0 / 91, 0.0};  // Left, Up, Right, NoOp
  REQUIRE(g["per_run"].size() == 5);
  int at_star = 0, at_tilde = 0;
  for (std::size_t r = 0; r < res.size(); ++r) {
    const int a = res[r].greedy[0];
    CHECK(g["per_run"][r][0].get<double>() == Approx(by_action[a]).epsilon(1e-15));
    at_star += a == 1;
    at_tilde += a == 3;
  }
  CHECK(g["states"][0]["runs_at_v_star"] == at_star);
  CHECK(g["states"][0]["runs_at_v_pi_tilde"] == at_tilde);
}

TEST_CASE("learn: global learners report the total against Q*", "[cli]") {
  for (const char* m : {"global-q", "global-sarsa"}) {
    const auto r = run_cli(std::string("learn dollars-euros --method ") + m +
                           " --steps 1000 --seeds 3 --format json");
    REQUIRE(r.exit_code == 0);
    const auto j = nlohmann::json::parse(r.out);
    CHECK(j["reference"]["target"] == "Q*");
    REQUIRE(j["entries"].size() == 4);
    // Q*(s0, Up) = V* = (3/5 + 3/5)(1 - eps) / (1 - eps gamma) = (6/5)(9/10)/(91/100) = 108/91
    for (const auto& e : j["entries"]) {
      CHECK(e["table"] == "total");
      if (e["action"] == "Up") CHECK(e["reference_text"] == "108/91");
    }
  }
}

TEST_CASE("learn: same seed - 1 and 2 threads - identical bytes in every format", "[cli]") {
  const fs::path dir = fresh_dir("threads");
  for (const char* f : {"table", "csv", "json"}) {
    const std::string base = std::string(
                                 "learn dollars-euros --method local-sarsa --steps 3000 "
                                 "--seeds 7 --seed 9 --format ") +
                             f;
    const auto a = run_cli(base + " --threads 1");
    const auto b = run_cli(base + " --threads 2");
    REQUIRE(a.exit_code == 0);
    REQUIRE(b.exit_code == 0);
    CHECK(a.out == b.out);
    CHECK(!a.out.empty());
    // -o writes the same bytes atomically (no temporary file left).
    const fs::path out = dir / (std::string("out.") + f);
    const auto c = run_cli(base + " --threads 2 -o '" + out.string() + "'");
    REQUIRE(c.exit_code == 0);
    CHECK(c.out.empty());
    CHECK(slurp(out) == a.out);
  }
  for (const auto& e : fs::directory_iterator(dir))
    CHECK(e.path().filename().string().find(".tmp.") == std::string::npos);
  // a different root seed changes the numbers (the seed is really used)
  const auto x = run_cli(
      "learn dollars-euros --method local-sarsa --steps 3000 --seeds 7 --seed 9 "
      "--format csv");
  const auto y = run_cli(
      "learn dollars-euros --method local-sarsa --steps 3000 --seeds 7 "
      "--seed 10 --format csv");
  CHECK(x.out != y.out);
  fs::remove_all(dir);
}

TEST_CASE("learn: table format and a model file", "[cli]") {
  const auto r = run_cli("learn dollars-euros --method local-sarsa --steps 2000 --seeds 4");
  REQUIRE(r.exit_code == 0);
  for (const char* s : {"runs 0..3 of root seed 1", "reference Q*_j from the exact rational solver",
                        "t = t_3(0.975) = 3.1824", "greedy policy", "summary:"}) {
    INFO(s);
    CHECK(r.out.find(s) != std::string::npos);
  }
  const auto m = run_cli("learn '" + qdecomp::testing::data_path("../../examples/illusion.qdm") +
                         "' --method local-q --steps 500 --seeds 3 --format json --states s0");
  REQUIRE(m.exit_code == 0);
  const auto j = nlohmann::json::parse(m.out);
  // illusion (examples/illusion.qdm): Q~_first = (2, 0), Q~_second = (3/2, 3); pi* = leave,
  // pi~ = stay.
  REQUIRE(j["entries"].size() == 4);
  CHECK(j["policy"][0]["pi_star"] == "leave");
  CHECK(j["policy"][0]["pi_tilde"] == "stay");
  for (const auto& e : j["entries"])
    if (e["action"] == "stay" && e["table"] == "second") CHECK(e["reference_text"] == "3/2");
}

TEST_CASE("learn / trace: bad input exits 2 with one line naming the problem", "[cli]") {
  const fs::path dir = fresh_dir("bad");
  const std::string tiny = write_model(dir, "tiny.qdm", kTinyModel);
  const std::string de = "learn dollars-euros --steps 10 --seeds 2 ";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {de + "--method local-x", "unknown method 'local-x'"},
      {"learn dollars-euros --method local-q --steps 0",
       "--steps: '0' is out of range (a decimal integer in [1, 1000000000000]"},
      {"learn dollars-euros --method local-q --steps -5", "--steps: '-5' is out of range"},
      {"learn dollars-euros --method local-q --seeds 0",
       "--seeds: '0' is out of range (a decimal integer in [1, 1000000]"},
      {de + "--method local-q --threads 0",
       "--threads: '0' is out of range (a decimal integer in [1, 1024]"},
      {de + "--method local-q --step-size visit-count:1:0.5",
       "--step-size.omega: 0.5 not in (0.5, 1]"},
      {de + "--method local-q --step-size constant:3/2", "--step-size.value: 1.5 not in (0, 1]"},
      {de + "--method local-q --step-size constant:0", "--step-size.value: 0 not in (0, 1]"},
      {de + "--method local-q --step-size constant:nan",
       "--step-size: 'nan' is not an exact number"},
      {de + "--method local-q --step-size cubic:1", "--step-size: 'cubic:1' is not a step size"},
      {de + "--method local-q --exploration constant:1.5",
       "--exploration.value: 1.5 not in [0, 1]"},
      {de + "--method local-q --exploration glie:0", "--exploration.c: 0 must be > 0"},
      {de + "--method local-q --exploration linear:1:0:0", "--exploration.over: 0 must be >= 1"},
      {de + "--method local-q --components 3",
       "--components: the model dollars-euros(epsilon=1/10, gamma=9/10) has 2 reward components, "
       "not 3"},
      {de + "--method local-q --epsilon 2", "--epsilon: must be in [0, 1]"},
      {de + "--method local-q --gamma 1", "--gamma: must be in (0, 1)"},
      {de + "--method local-q --states nowhere", "--states: no state 'nowhere'"},
      {de + "--method local-q --start-states 2", "--start-states: state '2' is terminal"},
      {de + "--method local-q --format xml", "--format: unknown format 'xml'"},
      {de + "--method local-q --seed -1",
       "--seed: '-1' is out of range (a decimal integer in [0, 18446744073709551615]"},
      {"learn '" + tiny + "' --method local-q --steps 10 --gamma 1/2",
       "--epsilon and --gamma are only for the built-in world dollars-euros"},
      {"learn '" + (dir / "missing.qdm").string() + "' --method local-q", "missing.qdm"},
      {"trace dollars-euros --method local-q --steps 10 --seed 1 --exact --step-size "
       "visit-count:1:0.7",
       "--step-size.omega: 0.7 must be 1 in exact (rational) mode"},
      {"trace dollars-euros --method local-q --steps 0 --seed 1",
       "--steps: '0' is out of range (a decimal integer in [1, 1000000000000]"},
      {"trace dollars-euros --method sarsa --steps 5 --seed 1", "unknown method 'sarsa'"},
      // 10^11 lines of ~100 bytes: far above 10 GB
      {"trace dollars-euros --method local-q --steps 100000000000 --seed 1",
       "exceeds the 10 GB limit"},
  };
  for (const auto& [args, msg] : cases) {
    INFO(args);
    const auto r = run_cli(args);
    CHECK(r.exit_code == 2);
    INFO(r.err);
    CHECK(r.err.find(msg) != std::string::npos);
    CHECK(r.out.empty());
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
  }
  // the refused trace wrote nothing
  const fs::path never = dir / "never.trace";
  const auto r = run_cli("trace dollars-euros --method local-q --steps 100000000000 --seed 1 -o '" +
                         never.string() + "'");
  CHECK(r.exit_code == 2);
  CHECK(!fs::exists(never));
  for (const auto& e : fs::directory_iterator(dir))
    CHECK(e.path().filename().string().find(".tmp.") == std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("trace --exact: hand-derived lines on a tiny model", "[cli]") {
  // Model kTinyModel: states A = 0, B = 1, T = 2 (terminal); actions x = 0, y = 1; gamma = 1/2;
  // deterministic: (A,x) -> T r = (1, 0); (A,y) -> B r = (0, 0); (B,x) -> A r = (0, 1);
  // (B,y) -> T r = (2, -1). Local Q, alpha = 1/2 constant, epsilon = 0 (greedy, ties to the
  // lowest index), Q = 0 initially, episodes start at B.
  // step 0 (episode 0): at B all sums 0 -> x. B,x -> A, r = (0, 1). Bootstraps max_a Q_j(A, a)
  //   = 0, 0. Q_0(B,x) = 0 + 1/2 (0 - 0) = 0; Q_1(B,x) = 1/2 (1) = 1/2. Then a' at A (after the
  //   update): all 0 -> x.
  // step 1: A,x -> T (terminal, bootstrap 0), r = (1, 0). Q_0(A,x) = 1/2 (1) = 1/2, Q_1(A,x) =
  //   0. a' = -1; the episode ends.
  // step 2 (episode 1): at B sums x: 0 + 1/2, y: 0 -> x. B,x -> A, r = (0, 1). Bootstraps:
  //   max Q_0(A, .) = max(1/2, 0) = 1/2, max Q_1(A, .) = 0. Q_0(B,x) = 0 + 1/2 (0 + 1/4 - 0) =
  //   1/8; Q_1(B,x) = 1/2 + 1/2 (1 + 0 - 1/2) = 3/4. a' at A: x (1/2 > 0).
  // step 3: A,x -> T, r = (1, 0). Q_0(A,x) = 1/2 + 1/2 (1 - 1/2) = 3/4; Q_1(A,x) = 0.
  // Columns: step episode s a r_0 r_1 s' a' q0_before q0_after q1_before q1_after alpha explored
  // terminal truncated.
  const std::vector<std::string> expected = {
      "0 0 1 0 0 1 0 0 0 0 0 1/2 1/2 0 0 0",
      "1 0 0 0 1 0 2 -1 0 1/2 0 0 1/2 0 1 0",
      "2 1 1 0 0 1 0 0 0 1/8 1/2 3/4 1/2 0 0 0",
      "3 1 0 0 1 0 2 -1 1/2 3/4 0 0 1/2 0 1 0",
  };
  const fs::path dir = fresh_dir("trace");
  const std::string tiny = write_model(dir, "tiny.qdm", kTinyModel);
  const std::string args = "trace '" + tiny +
                           "' --method local-q --steps 4 --seed 7 --step-size constant:1/2 "
                           "--exploration constant:0 --start-states B";
  const auto r = run_cli(args + " --exact");
  REQUIRE(r.exit_code == 0);
  const auto L = lines_of(r.out);
  REQUIRE(L.size() == 2 + expected.size());
  const auto h = words(L[0], '\t');
  CHECK(h[0] == "qdecomp-trace 1");
  for (const char* f : {"seed=7", "run=0", "method=local-q", "arithmetic=exact", "gamma=1/2",
                        "step_size=constant(1/2)", "exploration=constant(0)", "start_states=1",
                        "steps=4", "tables=2", "components=2"}) {
    INFO(f);
    CHECK(std::find(h.begin(), h.end(), f) != h.end());
  }
  CHECK(L[1].rfind("# step episode s a r_0 r_1 s' a' q0_before q0_after", 0) == 0);
  for (std::size_t i = 0; i < expected.size(); ++i) CHECK(L[2 + i] == expected[i]);
  // The double trace prints the same dyadic numbers as shortest decimals.
  const auto d = run_cli(args);
  REQUIRE(d.exit_code == 0);
  const auto D = lines_of(d.out);
  REQUIRE(D.size() == L.size());
  CHECK(D[3] == "1 0 0 0 1 0 2 -1 0 0.5 0 0 0.5 0 1 0");
  CHECK(D[4] == "2 1 1 0 0 1 0 0 0 0.125 0.5 0.75 0.5 0 0 0");
  // -o: the same bytes, atomically
  const fs::path out = dir / "tiny.trace";
  const auto o = run_cli(args + " --exact -o '" + out.string() + "'");
  REQUIRE(o.exit_code == 0);
  CHECK(slurp(out) == r.out);
  fs::remove_all(dir);
}

TEST_CASE("trace: double and exact runs take the same path on a dyadic model", "[cli]") {
  // Every probability is dyadic (k/2^m) and so is epsilon = 1/2, so the simulator's thresholds
  // and the exploration test are the same integers in both arithmetics (learn/simulator.hpp);
  // the greedy choices agree as long as the double values order the actions like the exact ones.
  const fs::path dir = fresh_dir("dyadic");
  const std::string model = write_model(dir, "dyadic.qdm", kDyadicModel);
  for (const char* m : {"local-q", "local-sarsa", "global-q", "global-sarsa"}) {
    const std::string args = "trace '" + model + "' --method " + m +
                             " --steps 400 --seed 11 --exploration constant:1/2 "
                             "--step-size visit-count:1:1 --max-episode-steps 9";
    const auto e = run_cli(args + " --exact");
    const auto d = run_cli(args);
    REQUIRE(e.exit_code == 0);
    REQUIRE(d.exit_code == 0);
    const auto E = lines_of(e.out), D = lines_of(d.out);
    REQUIRE(E.size() == 402);
    REQUIRE(D.size() == 402);
    const std::size_t K = 2, T = std::string(m).rfind("local", 0) == 0 ? 2 : 1;
    int terminals = 0, truncations = 0, explored = 0;
    for (std::size_t i = 2; i < E.size(); ++i) {
      const auto we = words(E[i]), wd = words(D[i]);
      REQUIRE(we.size() == 4 + K + 2 + 2 * T + 4);
      REQUIRE(wd.size() == we.size());
      INFO(m << " line " << i << "\n" << E[i] << "\n" << D[i]);
      // step episode s a ... s' a' and the three flags
      for (std::size_t c : {0, 1, 2, 3}) CHECK(we[c] == wd[c]);
      CHECK(we[4 + K] == wd[4 + K]);
      CHECK(we[5 + K] == wd[5 + K]);
      for (std::size_t c = we.size() - 3; c < we.size(); ++c) CHECK(we[c] == wd[c]);
      terminals += we[we.size() - 2] == "1";
      truncations += we.back() == "1";
      explored += we[we.size() - 4] == "1";
    }
    // the comparison covered terminal states, truncations and both kinds of decision
    CHECK(terminals > 0);
    CHECK(truncations > 0);
    CHECK(explored > 0);
    CHECK(explored < 400);
  }
  fs::remove_all(dir);
}

// Other tools' formats (src/mdp/interchange.hpp): Storm's DRN and PRISM's explicit files,
// written and read back exactly. The references of a model read back equal the original's
// exactly (rational solvers), which is what "nothing lost" means here: the formats keep only
// each choice's expected reward, on which every reference depends (a per-transition reward is
// not kept, by the formats' design). Also discount_as_sink, whose undiscounted model has the
// same values, and the readers' refusals (file, line, field).
#include <rapidcheck.h>
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "qdecomp/mdp/interchange.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/policy_evaluation.hpp"
#include "support/random_models.hpp"
#include "support/run_cli.hpp"

using namespace qdecomp;
using qdecomp::testing::gen_model;
namespace fs = std::filesystem;

namespace {

/// The exact references of a model, restricted to its first `S` states, as one text.
std::string references(const DecomposedMdp<Rational>& m, int S) {
  const auto o = optimal_components(m);
  const auto s = selfish_components(m);
  std::ostringstream t;
  t << to_string(o.certificate.status) << " " << to_string(s.certificate.status) << "\n";
  const bool values = o.total.certificate.has_values() && o.components.certificate.has_values() &&
                      s.certificate.has_values() && !s.policy.empty() &&
                      static_cast<int>(s.selfish.size()) == m.num_components();
  for (int x = 0; x < S && values; ++x) {
    if (m.is_terminal(x)) continue;
    for (int a = 0; a < m.num_actions(); ++a) {
      if (!m.is_available(x, a)) continue;
      t << x << " " << m.action_label(a) << " " << format_rational(o.total.Q(x, a));
      for (int j = 0; j < m.num_components(); ++j)
        t << " " << format_rational(o.components.Q(j, x, a)) << " "
          << format_rational(s.selfish[j].Q(x, a));
      t << "\n";
    }
    t << "pi* " << m.action_label(o.total.policy[x]) << " pi~ " << m.action_label(s.policy[x])
      << "\n";
  }
  return t.str();
}

fs::path temp_dir() {
  const fs::path d =
      fs::temp_directory_path() / ("qdecomp_interchange_" + std::to_string(::getpid()));
  fs::create_directories(d);
  return d;
}

std::string write_file(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
  return p.string();
}

DecomposedMdp<Rational> drn_round_trip(const DecomposedMdp<Rational>& m) {
  std::ostringstream o;
  write_drn(o, m);
  std::istringstream in(o.str());
  return read_drn(in, "x.drn");
}

}  // namespace

TEST_CASE("exact_number_text: decimals when exact - fractions otherwise", "[mdp][interchange]") {
  CHECK(exact_number_text(Rational(3, 8)) == "0.375");
  CHECK(exact_number_text(Rational(-12)) == "-12");
  CHECK(exact_number_text(Rational(0)) == "0");
  CHECK(exact_number_text(Rational(1, 20)) == "0.05");
  CHECK(exact_number_text(Rational(-7, 1000)) == "-0.007");
  CHECK(exact_number_text(Rational(1, 3)) == "1/3");
  CHECK(exact_number_text(Rational(5, 6)) == "5/6");
  // each reads back as itself
  for (const auto& q :
       {Rational(3, 8), Rational(-7, 1000), Rational(1, 3), Rational(123456789, 1024)})
    CHECK(*parse_rational(exact_number_text(q)) == q);
}

TEST_CASE("DRN: write then read gives the same references - on every model of tests/data",
          "[mdp][interchange]") {
  int n = 0;
  for (const auto& f : fs::directory_iterator(std::string(QDECOMP_TEST_DATA_DIR) + "/models")) {
    if (f.path().extension() != ".qdm") continue;
    const auto m = read_model_file(f.path().string());
    if (m.num_states() > 40) continue;  // the exact solver's small models
    INFO(f.path());
    const auto back = drn_round_trip(m);
    CHECK(back.num_states() == m.num_states());
    CHECK(back.gamma() == m.gamma());
    CHECK(back.component_names() == m.component_names());
    CHECK(references(back, m.num_states()) == references(m, m.num_states()));
    ++n;
  }
  CHECK(n >= 10);
}

TEST_CASE("DRN and PRISM: random models round-trip (property)", "[mdp][interchange]") {
  const fs::path dir = temp_dir();
  rc::prop("same references after DRN; after PRISM when every number is a decimal", [&] {
    const auto m = *gen_model(true);
    // the formats keep each choice's expected reward: the same equations for every policy at
    // gamma < 1; at gamma = 1 an improper policy's analysis can differ when rewards cancel
    // only in expectation (interchange.cpp, expected_reward_consequence), so those are compared
    // on models whose rewards do not vary between a choice's successors
    bool varying = false;
    for (std::int64_t p = 0; p < m.num_pairs(); ++p)
      for (auto e = m.row_begin(p); e + 1 < m.row_end(p); ++e)
        for (int j = 0; j < m.num_components(); ++j)
          varying = varying || m.reward(e, j) != m.reward(e + 1, j);
    RC_PRE(m.gamma() != 1 || !varying);
    const auto want = references(m, m.num_states());
    RC_ASSERT(references(drn_round_trip(m), m.num_states()) == want);
    // PRISM reads decimals only: write_prism must refuse, naming DRN, exactly when a number it
    // writes (a probability, gamma, a choice's expected reward) is not a decimal
    const std::string tra = (dir / "m.tra").string();
    auto is_decimal = [](const Rational& x) {
      return exact_number_text(x).find('/') == std::string::npos;
    };
    bool decimal = is_decimal(m.gamma());
    for (const auto& p : m.probabilities()) decimal = decimal && is_decimal(p);
    for (std::int64_t p = 0; p < m.num_pairs(); ++p)
      for (int j = 0; j < m.num_components(); ++j) {
        Rational r(0);
        for (auto e = m.row_begin(p); e < m.row_end(p); ++e) r += m.probability(e) * m.reward(e, j);
        decimal = decimal && is_decimal(r);
      }
    for (const auto& f : fs::directory_iterator(dir)) fs::remove(f.path());
    if (!decimal) {
      try {
        write_prism(tra, m);
        RC_FAIL("write_prism accepted a model with fractions");
      } catch (const InputError& e) {
        RC_ASSERT(std::string(e.what()).find("DRN") != std::string::npos);
      }
      return;
    }
    write_prism(tra, m);
    RC_ASSERT(references(read_prism(tra), m.num_states()) == want);
  });
}

TEST_CASE("PRISM: a decimal model round-trips - names and terminal states kept",
          "[mdp][interchange]") {
  const fs::path dir = temp_dir() / "prism";
  fs::create_directories(dir);
  const auto m =
      read_model_file(std::string(QDECOMP_TEST_DATA_DIR) + "/../../examples/illusion.qdm");
  std::vector<std::string> notes;
  write_prism((dir / "ill.tra").string(), m, &notes);
  CHECK(fs::exists(dir / "ill.lab"));
  CHECK(fs::exists(dir / "ill1.trew"));
  CHECK(fs::exists(dir / "ill2.trew"));
  // the sum of the components, for PRISM's V*: a third structure named "total"
  std::ifstream total(dir / "ill3.trew");
  std::stringstream t;
  t << total.rdbuf();
  CHECK(t.str().find("# Reward structure \"total\"") == 0);
  CHECK(t.str().find("0 0 0 1\n0 1 1 3\n") != std::string::npos);
  CHECK(notes.size() == 2);  // the discount, the terminal state
  const auto back = read_prism((dir / "ill.tra").string());
  CHECK(back.state_label(0) == "s0");
  CHECK(back.action_names() == m.action_names());
  CHECK(back.component_names() == m.component_names());
  CHECK(back.is_terminal(1));
  CHECK(references(back, 2) == references(m, 2));
  std::ostringstream a, b;
  write_model(a, back);
  write_model(b, m);
  CHECK(a.str() == b.str());
  fs::remove_all(dir);
}

TEST_CASE("PRISM: actions named a<k> keep their place when choices are labelled by index",
          "[mdp][interchange]") {
  // 'b-c' is not a PRISM identifier, so the choices are labelled a0, a1 by index;
  // the action *named* a1 is index 0 and must not be taken for index 1
  const fs::path dir = temp_dir() / "prism_ak";
  fs::create_directories(dir);
  for (const bool both : {false, true}) {
    INFO("both actions available: " << both);
    std::istringstream in(std::string("qdecomp-model 1\ngamma 1/2\nstates 2\nactions 2 a1 b-c\n"
                                      "components 1 r\nterminal 1\n") +
                          (both ? "t 0 0 1 1 3\n" : "unavailable 0 0\n") + "t 0 1 1 1 2\n");
    const auto m = read_model(in, "ak.qdm");
    const std::string tra = (dir / (both ? "both.tra" : "one.tra")).string();
    write_prism(tra, m);
    const auto back = read_prism(tra);
    std::ostringstream a, b;
    write_model(a, back);
    write_model(b, m);
    CHECK(a.str() == b.str());
  }
  fs::remove_all(dir);
}

TEST_CASE("PRISM: the files are one set - a partial write is refused - not read as a third model",
          "[mdp][interchange]") {
  // write model A, then model B with other rewards over it; a failure after
  // B's reward files but before its .tra (simulated: A's .tra put back) left a folder that read
  // as a third model. The .tra names every file's fingerprint and is published last.
  const fs::path dir = temp_dir() / "prism_set";
  fs::create_directories(dir);
  const auto a =
      read_model_file(std::string(QDECOMP_TEST_DATA_DIR) + "/../../examples/illusion.qdm");
  std::istringstream in(
      "qdecomp-model 1\nname illusion\ngamma 1/2\nstates 2 s0 T\nactions 2 stay leave\n"
      "components 2 first second\nterminal 1\nt 0 0 0 1 2 0\nt 0 1 1 1 0 7\n");
  const auto b = read_model(in, "b.qdm");
  const std::string tra = (dir / "m.tra").string();
  write_prism(tra, a);
  const std::string tra_a = qdecomp::testing::slurp(dir / "m.tra");
  CHECK(references(read_prism(tra), 2) == references(a, 2));
  write_prism(tra, b);
  CHECK(references(read_prism(tra), 2) == references(b, 2));
  write_file(dir / "m.tra", tra_a);  // B's .lab and .trew, A's .tra
  CHECK_THROWS_WITH(read_prism(tra), Catch::Contains("not the file written with"));
  // a .trew edited by hand is named too
  write_prism(tra, a);
  std::ofstream(dir / "m1.trew", std::ios::app) << "\n";
  CHECK_THROWS_WITH(read_prism(tra), Catch::Contains("m1.trew: not the file written with"));
  fs::remove_all(dir);
}

TEST_CASE("PRISM: two choices with one label in a state are two actions", "[mdp][interchange]") {
  // state 0 has choices 'a' (to 1, reward 5) and 'a' (stay); gamma 1/2.
  // Q*(0, a) = 5, Q*(0, a~2) = 0 + 1/2 * 5 = 5/2
  const fs::path dir = temp_dir() / "prism_twice";
  fs::create_directories(dir);
  write_file(dir / "m.tra", "# qdecomp-gamma 1/2\n2 3 3\n0 0 1 1 a\n0 1 0 1 a\n1 0 1 1\n");
  write_file(dir / "m.trew", "2 3 1\n0 0 1 5\n");
  write_file(dir / "m.lab", "0=\"init\" 1=\"terminal\"\n0: 0\n1: 1\n");
  const auto m = read_prism((dir / "m.tra").string());
  REQUIRE(m.action_names() == std::vector<std::string>{"a", "a~2"});
  const auto o = optimal_components(m);
  CHECK(o.total.Q(0, 0) == 5);
  CHECK(o.total.Q(0, 1) == Rational(5, 2));
  // the round trip through PRISM keeps both (labelled by index, as '~' is no identifier)
  write_prism((dir / "back.tra").string(), m);
  const auto back = read_prism((dir / "back.tra").string());
  std::ostringstream a, b;
  write_model(a, back);
  write_model(b, m);
  CHECK(a.str() == b.str());
  fs::remove_all(dir);
}

TEST_CASE("DRN: the total reward model is written for Storm and checked on reading",
          "[mdp][interchange]") {
  const auto m =
      read_model_file(std::string(QDECOMP_TEST_DATA_DIR) + "/../../examples/illusion.qdm");
  std::ostringstream o;
  write_drn(o, m);
  const std::string text = o.str();
  CHECK(text.find("@reward_models\nfirst second total\n") != std::string::npos);
  CHECK(text.find("action stay [1, 0, 1]") != std::string::npos);
  CHECK(text.find("action leave [0, 3, 3]") != std::string::npos);
  // a total that is not the sum is refused
  std::string bad = text;
  bad.replace(bad.find("[0, 3, 3]"), 9, "[0, 3, 4]");
  std::istringstream in(bad);
  CHECK_THROWS_WITH(read_drn(in, "bad.drn"), Catch::Contains("not the sum of the others"));
  // the committed examples (tests/data/interchange) are what the writers produce today
  std::ifstream committed(std::string(QDECOMP_TEST_DATA_DIR) + "/interchange/illusion.drn");
  std::stringstream c;
  c << committed.rdbuf();
  std::string body = c.str();
  body = body.substr(body.find('\n') + 1);  // the line naming the command
  CHECK(body == text);
}

TEST_CASE("induced_by_policy: the chain's values are the policy's V_j^pi", "[mdp][interchange]") {
  rc::prop("V_j equal exactly", [] {
    const auto m = *gen_model(false);
    const auto pi = *qdecomp::testing::gen_policy(m);
    const auto chain = induced_by_policy(m, pi);
    RC_ASSERT(chain.num_actions() == 1);
    const auto want = evaluate_policy(m, pi);
    const auto got = optimal_components(chain).components;  // one action: Q*_j = V_j^pi
    for (int j = 0; j < m.num_components(); ++j)
      for (int s = 0; s < m.num_states(); ++s) RC_ASSERT(got.V(j, s) == want.V(j, s));
  });
}

TEST_CASE("discount_as_sink: gamma 1 - the same values on the original states",
          "[mdp][interchange]") {
  rc::prop("references equal", [] {
    const auto m = *gen_model(false);
    const auto sink = discount_as_sink(m);
    RC_ASSERT(sink.gamma() == 1);
    RC_ASSERT(sink.num_states() == m.num_states() + 1);
    RC_ASSERT(sink.is_terminal(m.num_states()));
    RC_ASSERT(references(sink, m.num_states()) == references(m, m.num_states()));
    // and the sink model reads back from its .qdm file (unnamed states stay unnamed: their
    // labels 0, 1, ... are no names a .qdm can hold)
    std::ostringstream text;
    write_model(text, sink);
    std::istringstream in(text.str());
    const auto back = read_model(in, "sink.qdm");
    RC_ASSERT(references(back, m.num_states()) == references(m, m.num_states()));
  });
}

TEST_CASE("DRN: a file as Storm writes it (state rewards with unlabelled choices and comments)",
          "[mdp][interchange]") {
  // two states; state 0: choice a (to 0 or 1, 1/2 each) with action reward 1 in model r1, an
  // unlabelled choice to 1; state reward 2 in model r2 at state 0; state 1 terminal by label.
  // With gamma = 1/2: Q_r2 of every choice at 0 carries the state reward 2.
  std::istringstream in(
      "// Exported by storm\n// Original model type: MDP\n@type: MDP\n@value_type: double\n"
      "@parameters\n\n@reward_models\nr1 r2\n@nr_states\n2\n@nr_choices\n3\n@model\n"
      "state 0 [0, 2] init\n\taction a [1, 0]\n\t\t0 : 0.5\n\t\t1 : 0.5\n"
      "\taction __NOLABEL__ [0, 0]\n\t\t1 : 1\nstate 1 terminal\n\taction __NOLABEL__ [0, 0]\n"
      "\t\t1 : 1\n");
  InterchangeReadOptions o;
  o.gamma = Rational(1, 2);
  const auto m = read_drn(in, "storm.drn", o);
  REQUIRE(m.num_actions() == 2);
  CHECK(m.action_names() == std::vector<std::string>{"a", "c1"});
  CHECK(m.is_terminal(1));
  // choice a: expected r1 = 1, r2 = 2 on both successors; choice c1: r2 = 2
  const auto p = m.pair(0, 0);
  CHECK(m.row_end(p) - m.row_begin(p) == 2);
  CHECK(m.reward(m.row_begin(p), 0) == 1);
  CHECK(m.reward(m.row_begin(p), 1) == 2);
  CHECK(m.reward(m.row_begin(m.pair(0, 1)), 1) == 2);
}

TEST_CASE("DRN and PRISM: bad input names the file - line and field", "[mdp][interchange]") {
  const std::string head =
      "@type: MDP\n@parameters\n\n@reward_models\nr\n@nr_states\n2\n@nr_choices\n2\n@model\n";
  const std::string ok_body =
      "state 0\n\taction go [1]\n\t\t1 : 1\nstate 1 terminal\n\taction __NOLABEL__ [0]\n\t\t1 : "
      "1\n";
  struct Case {
    std::string text, message;
  };
  const std::vector<Case> cases = {
      {head + ok_body, "no discount"},  // no gamma anywhere
      {"// qdecomp-gamma 1/2\n@type: CTMC\n", "x.drn:2: @type: 'CTMC' is not read"},
      {"// qdecomp-gamma 1/2\n@type: MDP\n@parameters\np q\n", "x.drn:4: @parameters: parametric"},
      {"// qdecomp-gamma 1/2\n" + head + "state 1\n", "x.drn:12: state 1: expected state 0"},
      {"// qdecomp-gamma 1/2\n" + head + "state 0\n\taction go [1]\n\t\t5 : 1\n",
       "x.drn:14: target state 5: beyond @nr_states"},
      {"// qdecomp-gamma 1/2\n" + head + "state 0\n\taction go [1]\n\t\t1 : [0.2,0.4]\n",
       "x.drn:14: probability: intervals"},
      {"// qdecomp-gamma 1/2\n" + head + "state 0\n\taction go [1]\n\t\t1 : 0.3x\n",
       "x.drn:14: probability: '0.3x' is not an exact number"},
      {"// qdecomp-gamma 1/2\n" + head + "state 0\n\taction go [1]\n\t\t1 : 0.5\n" +
           "state 1 terminal\n\taction __NOLABEL__ [0]\n\t\t1 : 1\n",
       "sum to 1/2"},
      {"// qdecomp-gamma 1/2\n" + head + "state 0\n\taction go [1]\n\t\t1 : 1\n" +
           "state 1 terminal\n\taction __NOLABEL__ [3]\n\t\t1 : 1\n",
       "labelled 'terminal' but is not absorbing with zero reward"},
      {"// qdecomp-gamma 1/2\n" + head + "state 0\n\taction go [1]\n\t\t1 : 1\n\taction go [1]\n",
       "x.drn:15: state 0: choice 'go' appears twice"},
      // (a transition before any action line opens an unlabelled choice, as DTMC files omit
      // the action line: beside an 'action c0' it is c0~, no duplicate; tested below)
      {"// qdecomp-gamma 1/2\n" + head + "state 0\n\taction go [1]\n\t\t1 : 1\nstate 1\n" +
           "\taction go [1]\n\t\t1 : 1\n\taction go [1]\n",
       "x.drn:18: state 1: choice 'go' appears twice"},
      {"// qdecomp-gamma 1/2\n" + head + "state 0\n\taction go [1]\n\t\t1 : 1\n",
       "@nr_states is 2 but 1 states"},
  };
  for (const auto& c : cases) {
    INFO(c.text);
    std::istringstream in(c.text);
    CHECK_THROWS_WITH(read_drn(in, "x.drn"), Catch::Contains(c.message));
  }
  const fs::path dir = temp_dir() / "bad_prism";
  fs::create_directories(dir);
  const std::string tra = write_file(dir / "b.tra", "# qdecomp-gamma 1/2\n2 1 1\n0 0 1 1\n");
  CHECK_THROWS_WITH(read_prism(tra), Catch::Contains("no reward files"));
  write_file(dir / "b.trew", "2 1 1\n0 0 1 x\n");
  CHECK_THROWS_WITH(read_prism(tra),
                    Catch::Contains("b.trew:2: reward: 'x' is not an exact number"));
  write_file(dir / "b.trew", "2 1 2\n0 0 1 1\n0 0 1 2\n");
  CHECK_THROWS_WITH(read_prism(tra),
                    Catch::Contains("b.trew:3: choice 0 of state 0 has two rewards"));
  write_file(dir / "b.trew", "2 1 1\n0 0 1 1\n");
  write_file(dir / "b.tra", "# qdecomp-gamma 1/2\n2 1 1\n0 1 1 1\n");
  CHECK_THROWS_WITH(read_prism(tra),
                    Catch::Contains("b.tra:3: choice 1 of state 0 before choice 0"));
  write_file(dir / "b.tra", "# qdecomp-gamma 1/2\n2 1 1 9\n");
  CHECK_THROWS_WITH(read_prism(tra), Catch::Contains("POMDP"));
  fs::remove_all(dir);
}

TEST_CASE("DRN: names that are not tokens are refused - naming them", "[mdp][interchange]") {
  // found by fuzz_interchange: a PRISM reward structure named with a vertical tab was written
  // to DRN's whitespace-separated @reward_models line and read back as two components
  // (tests/data/interchange/fuzz_regression_vt_name)
  for (const std::string& bad :
       {std::string("a\vb"), std::string("a b"), std::string("x\ny"), std::string("\x7f")}) {
    DecomposedMdpBuilder<Rational> b(1, 1, {bad});
    b.set_gamma(Rational(1, 2));
    b.add_transition(0, 0, 0, Rational(1), {Rational(1)});
    const auto m = b.build();
    std::ostringstream o;
    CHECK_THROWS_WITH(write_drn(o, m), Catch::Contains("component name"));
  }
}

TEST_CASE("the malformed DRN and PRISM catalogue: every file refused - naming file and line",
          "[mdp][interchange]") {
  const std::string dir = std::string(QDECOMP_TEST_DATA_DIR) + "/malformed_interchange";
  std::ifstream tsv(dir + "/EXPECTED.tsv");
  REQUIRE(tsv);
  std::set<std::string> listed;
  for (std::string line; std::getline(tsv, line);) {
    if (line.empty() || line[0] == '#') continue;
    const auto t1 = line.find('\t'), t2 = line.find('\t', t1 + 1);
    const std::string file = line.substr(0, t1), where = line.substr(t1 + 1, t2 - t1 - 1),
                      message = line.substr(t2 + 1);
    listed.insert(file);
    INFO(file);
    const std::string path = dir + "/" + file;
    try {
      (void)read_model_as(path, model_format_of(path, "file"));
      FAIL("accepted");
    } catch (const InputError& e) {
      const std::string m = e.what();
      CHECK(m.rfind(dir + "/" + where + ": ", 0) == 0);
      CHECK_THAT(m, Catch::Contains(message));
    }
  }
  for (const auto& f : fs::directory_iterator(dir)) {
    const auto ext = f.path().extension();
    if (ext == ".drn" || ext == ".tra") CHECK(listed.count(f.path().filename().string()) == 1);
  }
  CHECK(listed.size() >= 25);
}

TEST_CASE("read_model_as: --gamma replaces a .qdm's own discount - nothing else",
          "[mdp][interchange]") {
  const std::string path = std::string(QDECOMP_TEST_DATA_DIR) + "/../../examples/illusion.qdm";
  InterchangeReadOptions o;
  o.gamma = Rational(1, 3);
  const auto m = read_model_as(path, ModelFormat::qdm, o);
  const auto original = read_model_file(path);
  CHECK(m.gamma() == Rational(1, 3));
  std::ostringstream a, b;
  write_model(a, m);
  write_model(b, original);
  std::string expected = b.str();
  expected.replace(expected.find("gamma 1/2"), 9, "gamma 1/3");
  CHECK(a.str() == expected);
}

TEST_CASE("DRN: Storm's numeric choice labels become actions a0 - a1 - ...", "[mdp][interchange]") {
  // 'action 0', 'action 1' as Storm writes them were once read as actions named
  // "0" and "1", which no .qdm can hold (and which read as indices in check's tables)
  std::istringstream in(
      "// qdecomp-gamma 1/2\n@type: MDP\n@parameters\n\n@reward_models\nr\n@nr_states\n2\n"
      "@nr_choices\n3\n@model\nstate 0\n\taction 0 [1]\n\t\t1 : 1\n\taction 1 [2]\n\t\t0 : 1\n"
      "state 1 terminal\n\taction 0 [0]\n\t\t1 : 1\n");
  const auto m = read_drn(in, "storm.drn");
  CHECK(m.action_names() == std::vector<std::string>{"a0", "a1"});
  std::ostringstream out;
  write_model(out, m);  // writable as .qdm
  std::istringstream back(out.str());
  CHECK(references(read_model(back, "m.qdm"), 2) == references(m, 2));
}

TEST_CASE("DRN: an unlabelled choice beside one labelled c0 is its own action",
          "[mdp][interchange]") {
  // __NOLABEL__ (position 0, so c0) next to 'action c0' was once refused as a
  // duplicate; the unlabelled one is now c0~ (state 0: c0~ stays, c0 leaves; gamma 1/2)
  std::istringstream in(
      "// qdecomp-gamma 1/2\n@type: MDP\n@parameters\n\n@reward_models\nr\n@nr_states\n2\n"
      "@nr_choices\n3\n@model\nstate 0\n\taction __NOLABEL__ [1]\n\t\t0 : 1\n\taction c0 "
      "[3]\n\t\t1 : 1\nstate 1 terminal\n\taction __NOLABEL__ [0]\n\t\t1 : 1\n");
  const auto m = read_drn(in, "nolabel.drn");
  CHECK(m.action_names() == std::vector<std::string>{"c0~", "c0"});
  const auto o = optimal_components(m);
  CHECK(o.total.Q(0, 1) == 3);               // c0: 3 into the terminal state
  CHECK(o.total.Q(0, 0) == Rational(5, 2));  // c0~: 1 + 1/2 * 3
}

TEST_CASE("DRN: CRLF line ends read as LF ones - header lines included", "[mdp][interchange]") {
  // every line through the one line reader: the lines after @reward_models, @nr_states and
  // @nr_choices too, which were once read raw (a reward model named "r\r")
  const std::string lf =
      "// qdecomp-gamma 1/2\n@type: MDP\n@parameters\n\n@reward_models\nr s\n@nr_states\n2\n"
      "@nr_choices\n3\n@model\nstate 0\n\taction 0 [1, 0]\n\t\t1 : 1\n\taction 1 [2, 1]\n\t\t0 : "
      "1\n"
      "state 1 terminal\n\taction 0 [0, 0]\n\t\t1 : 1\n";
  std::string crlf;
  for (char c : lf) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  std::istringstream a(lf), b(crlf);
  const auto from_lf = read_drn(a, "lf.drn");
  const auto from_crlf = read_drn(b, "crlf.drn");
  CHECK(from_crlf.component_names() == std::vector<std::string>{"r", "s"});
  std::ostringstream x, y;
  write_model(x, from_lf);
  write_model(y, from_crlf);
  CHECK(x.str() == y.str());
}

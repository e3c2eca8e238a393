// `qdecomp check-finite` through the built CLI (docs/cli.md, docs/oracle.md): tables of the
// library's own learner with another root seed (the same law: a correct user) pass; local
// Sarsa's tables judged as local Q fail, though neither learner is at its limit after 2000
// steps; bad input exits 2.
//
// False failures: "their" runs (root 77) and qdecomp's (root 1) are independent samples of the
// same law, so under the normal model the pass fails with probability at most alpha = 1e-9
// (Bonferroni over the 8 entries); the seeds are fixed, so the test is deterministic.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>

#include "qdecomp/learn/runner.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"
#include "support/run_cli.hpp"

using qdecomp::testing::run_cli;
namespace fs = std::filesystem;
using namespace qdecomp;
using learn::Exploration;
using learn::is_local;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::run_seeds;
using learn::RunSeedsOptions;
using learn::Simulator;
using learn::StepSize;

namespace {

/// 20 runs of the library's learner on dollars-euros, as the CSV a user would write.
std::string their_tables(LearnMethod method, const std::string& name) {
  const auto mdp = dollars_euros_mdp().convert<double>();
  Simulator<double> sim(mdp);
  LearnerOptions<double> o;
  o.method = method;
  o.step_size = StepSize<double>::visit_count(1.0, 0.7);
  o.exploration = Exploration<double>::glie(100.0);
  RunSeedsOptions ro;
  ro.runs = 20;
  ro.steps = 2000;
  const auto res = run_seeds(sim, o, 77, ro);
  const bool global = !is_local(method);  // one table of the total: component "total"
  const fs::path p = fs::temp_directory_path() /
                     ("qdecomp_checkfinite_" + std::to_string(::getpid()) + "_" + name + ".csv");
  std::ofstream f(p);
  f.precision(17);
  f << "run,component,state,action,value,visits\n";
  for (int r = 0; r < 20; ++r)
    for (int j = 0; j < (global ? 1 : 2); ++j)
      for (int a = 0; a < 4; ++a)
        f << r << "," << (global ? std::string("total") : std::to_string(j)) << ",0," << a << ","
          << res[r].Q(j, 0, a) << "," << res[r].visits[static_cast<std::size_t>(a)] << "\n";
  return p.string();
}

}  // namespace

TEST_CASE("CLI: check-finite judges global learners' one table", "[cli][oracle]") {
  // the same false-failure argument as below (alpha = 1e-9, independent seeds 77 and 1)
  const std::string q = their_tables(LearnMethod::global_q, "gq");
  const std::string common =
      " --steps 2000 --seeds 20 --alpha 1e-9 --step-size visit-count:1:0.7 --exploration glie:100";
  const auto same =
      run_cli("check-finite dollars-euros --method global-q --tables '" + q + "'" + common);
  CHECK(same.exit_code == 0);
  CHECK(same.out.find("4 pass, 0 fail, 0 untested") != std::string::npos);
  CHECK(same.out.find("(total, s0, Left)") != std::string::npos);
  const std::string s = their_tables(LearnMethod::global_sarsa, "gs");
  const auto other =
      run_cli("check-finite dollars-euros --method global-q --tables '" + s + "'" + common);
  CHECK(other.exit_code == 1);
  const auto local =
      run_cli("check-finite dollars-euros --method local-q --tables '" + q + "'" + common);
  CHECK(local.exit_code == 2);
  CHECK(local.err.find("your tables have 1 table(s) per run, the method has 2") !=
        std::string::npos);
  fs::remove(q);
  fs::remove(s);
}

TEST_CASE("CLI: check-finite passes the same learner and fails another", "[cli][oracle]") {
  const std::string q = their_tables(LearnMethod::local_q, "q");
  const std::string common =
      " --steps 2000 --seeds 20 --alpha 1e-9 --step-size visit-count:1:0.7 --exploration glie:100";
  const auto same =
      run_cli("check-finite dollars-euros --method local-q --tables '" + q + "'" + common);
  CHECK(same.exit_code == 0);
  CHECK(same.out.find("verdict: PASS") != std::string::npos);
  CHECK(same.out.find("8 pass, 0 fail, 0 untested") != std::string::npos);
  const std::string s = their_tables(LearnMethod::local_sarsa, "s");
  const auto other =
      run_cli("check-finite dollars-euros --method local-q --tables '" + s + "'" + common);
  CHECK(other.exit_code == 1);
  CHECK(other.out.find("verdict: FAIL") != std::string::npos);
  // bad input
  const auto g =
      run_cli("check-finite dollars-euros --method global-q --steps 10 --tables '" + q + "'");
  CHECK(g.exit_code == 2);
  CHECK(g.err.find("your tables have 2 table(s) per run, the method has 1") != std::string::npos);
  const auto n =
      run_cli("check-finite dollars-euros --method local-q --steps 10 --tables /nonexistent.csv");
  CHECK(n.exit_code == 2);
  const auto a = run_cli(
      "check-finite dollars-euros --method local-q --steps 10 --alpha 0 --tables '" + q + "'");
  CHECK(a.exit_code == 2);
  CHECK(a.err.find("alpha") != std::string::npos);
  fs::remove(q);
  fs::remove(s);
}

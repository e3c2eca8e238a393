// `qdecomp check-trace` through the built CLI (docs/oracle.md): the CLI's own traces of all
// four learners replay without a mismatch (exact and double), a local Sarsa trace relabelled
// as local Q is caught at its first differing update with the reason, and hand-written traces
// on examples/illusion.qdm (gamma 1/2; s0 --stay--> s0 pays (1, 0), s0 --leave--> T pays
// (0, 3)) show the terminal-not-zeroed and swapped-components hints, values derived by hand.
#include <catch2/catch.hpp>

#include <filesystem>
#include <fstream>
#include <string>

#include "support/run_cli.hpp"

using qdecomp::testing::run_cli;
namespace fs = std::filesystem;

namespace {

const std::string kIllusion = std::string(QDECOMP_TEST_DATA_DIR) + "/../../examples/illusion.qdm";

fs::path temp(const std::string& name) {
  return fs::temp_directory_path() /
         ("qdecomp_checktrace_" + std::to_string(::getpid()) + "_" + name + ".txt");
}

std::string write(const std::string& name, const std::string& text) {
  const fs::path p = temp(name);
  std::ofstream(p) << text;
  return p.string();
}

/// A local-Q trace header for illusion.qdm, initial values 1, exploration 1/2 (so that a step
/// may be marked explored).
const std::string kHeader =
    "qdecomp-trace 1\tseed=1\trun=0\tmethod=local-q\tmodel=illusion.qdm\tarithmetic=exact\t"
    "states=2\tactions=2\tcomponents=2\ttables=2\tgamma=1/2\tstep_size=constant(1/2)\t"
    "exploration=constant(1/2)\tinitial_q=1\tmax_episode_steps=0\ttruncation_bootstraps=1\t"
    "start_states=default\tsteps=1\n# step episode s a r_0 r_1 s' a' q0_before q0_after "
    "q1_before q1_after alpha explored terminal truncated\n";

}  // namespace

TEST_CASE("CLI: check-trace replays the CLI's own traces of the four learners", "[cli][oracle]") {
  for (const char* m : {"local-q", "local-sarsa", "global-q", "global-sarsa"})
    for (const char* exact : {" --exact", ""}) {
      INFO(m << exact);
      const fs::path t = temp(std::string(m) + (exact[0] ? "x" : "d"));
      REQUIRE(run_cli(std::string("trace dollars-euros --method ") + m + " --steps 500 --seed 11" +
                      exact + " -o '" + t.string() + "'")
                  .exit_code == 0);
      const auto r = run_cli("check-trace dollars-euros '" + t.string() + "'");
      CHECK(r.exit_code == 0);
      CHECK(r.out.find("replayed 500 steps") != std::string::npos);
      fs::remove(t);
    }
}

TEST_CASE("CLI: check-trace names the first wrong update and why", "[cli][oracle]") {
  // a local Sarsa trace relabelled as local Q
  const fs::path t = temp("sarsa");
  REQUIRE(run_cli("trace dollars-euros --method local-sarsa --steps 200 --seed 3 --exact -o '" +
                  t.string() + "'")
              .exit_code == 0);
  std::ifstream in(t);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  text.replace(text.find("method=local-sarsa"), 18, "method=local-q");
  const auto r = run_cli("check-trace dollars-euros '" + write("relabelled", text) + "'");
  CHECK(r.exit_code == 1);
  CHECK(r.out.find("Sarsa's target") != std::string::npos);
  fs::remove(t);
  // leave into T from initial values 1 with alpha 1/2: q1 = 1 + 1/2 (3 + 0 - 1) = 2; with the
  // terminal's initial value bootstrapped, 1 + 1/2 (3 + 1/2 - 1) = 9/4 (leave ties with stay
  // at Q = 1, so the step is an exploration step)
  const auto term =
      run_cli("check-trace '" + kIllusion + "' '" +
              write("terminal", kHeader + "0 0 0 1 0 3 1 -1 1 1/2 1 9/4 1/2 1 1 0\n") + "'");
  // (q0_after is right: 1 + 1/2 (0 - 1) = 1/2; the first wrong field is q1_after)
  CHECK(term.exit_code == 1);
  CHECK(term.out.find("q1_after = 9/4") != std::string::npos);
  CHECK(term.out.find("terminal values must be 0") != std::string::npos);
  // stay: table 0 fed r_1 = 0: 1 + 1/2 (0 + 1/2 * 1 - 1) = 3/4 instead of 1 + 1/2 (1 + 1/2 - 1)
  // = 5/4
  const auto swap =
      run_cli("check-trace '" + kIllusion + "' '" +
              write("swap", kHeader + "0 0 0 0 1 0 0 0 1 3/4 1 5/4 1/2 0 0 0\n") + "'");
  CHECK(swap.exit_code == 1);
  CHECK(swap.out.find("q0_after = 3/4") != std::string::npos);
  CHECK(swap.out.find("component 1's reward in table 0") != std::string::npos);
  // alpha not the header's schedule constant(1/2): q values consistent with alpha 1/4
  // (stay: 1 + 1/4 (1 + 1/2 - 1) = 9/8; q1: 1 + 1/4 (0 + 1/2 - 1) = 7/8)
  const auto alpha =
      run_cli("check-trace '" + kIllusion + "' '" +
              write("alpha", kHeader + "0 0 0 0 1 0 0 0 1 9/8 1 7/8 1/4 0 0 0\n") + "'");
  CHECK(alpha.exit_code == 1);
  CHECK(alpha.out.find("alpha = 1/4") != std::string::npos);
  CHECK(alpha.out.find("the schedule constant(1/2)") != std::string::npos);
  // a transition the model does not have, and malformed input
  const auto bad = run_cli("check-trace '" + kIllusion + "' '" +
                           write("trans", kHeader + "0 0 0 0 1 0 1 -1 1 1 1 1 1/2 0 1 0\n") + "'");
  CHECK(bad.exit_code == 1);
  CHECK(bad.out.find("P(s'|s,a) = 0") != std::string::npos);
  const auto few =
      run_cli("check-trace '" + kIllusion + "' '" + write("few", kHeader + "0 0 0 0 1\n") + "'");
  CHECK(few.exit_code == 2);
  CHECK(few.err.find(":3: 5 fields, expected 16") != std::string::npos);
  const auto sizes = run_cli("check-trace dollars-euros '" + write("sizes", kHeader) + "'");
  CHECK(sizes.exit_code == 2);
  CHECK(sizes.err.find("differ from the model's") != std::string::npos);
  for (const char* n : {"relabelled", "terminal", "swap", "alpha", "trans", "few", "sizes"})
    fs::remove(temp(n));
}

TEST_CASE("CLI: diff-trace finds the first differing step and field", "[cli][oracle]") {
  const fs::path x = temp("dx"), d = temp("dd");
  REQUIRE(run_cli("trace dollars-euros --method local-q --steps 300 --seed 5 --exact -o '" +
                  x.string() + "'")
              .exit_code == 0);
  REQUIRE(
      run_cli("trace dollars-euros --method local-q --steps 300 --seed 5 -o '" + d.string() + "'")
          .exit_code == 0);
  // the exact and double runs of one seed agree within the tolerance (the same path here)
  const auto same = run_cli("diff-trace '" + x.string() + "' '" + d.string() + "'");
  CHECK(same.exit_code == 0);
  CHECK(same.out.find("agree (300 step lines)") != std::string::npos);
  // one value changed on the 5th step line (file line 7)
  std::ifstream in(x);
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::size_t at = 0;
  for (int l = 0; l < 6; ++l) at = text.find('\n', at) + 1;
  const std::size_t end = text.find('\n', at);
  std::string line = text.substr(at, end - at);
  line = line.substr(0, line.find_last_of(' ')) + " 1";  // `truncated` flipped to 1
  const std::string changed = write("changed", text.substr(0, at) + line + text.substr(end));
  const auto diff = run_cli("diff-trace '" + x.string() + "' '" + changed + "'");
  CHECK(diff.exit_code == 1);
  CHECK(diff.out.find("step 4 (line 7): truncated") != std::string::npos);
  CHECK(run_cli("diff-trace '" + x.string() + "' /nonexistent").exit_code == 2);
  for (const auto& p : {x, d, temp("changed")}) fs::remove(p);
}

TEST_CASE("conformance traces: each replays - and qdecomp trace still writes it", "[cli][oracle]") {
  const fs::path dir = fs::path(QDECOMP_TEST_DATA_DIR) / "conformance";
  const fs::path root = fs::path(QDECOMP_TEST_DATA_DIR).parent_path().parent_path();
  std::ifstream cases(dir / "CASES.tsv");
  std::string line;
  int n = 0;
  while (std::getline(cases, line)) {
    if (line.empty()) continue;
    const auto tab = line.find('\t');
    const std::string name = line.substr(0, tab), args = line.substr(tab + 1);
    INFO(name);
    const fs::path trace = dir / (name + ".trace");
    const std::string model = args.substr(0, args.find(' '));
    const std::string model_path =
        model == "dollars-euros" ? model : "'" + (root / model).string() + "'";
    const auto r = run_cli("check-trace " + model_path + " '" + trace.string() + "'");
    CHECK(r.exit_code == 0);
    // regenerated from the repository's root, byte for byte
    const fs::path fresh = temp("conf_" + name);
    const auto g =
        qdecomp::testing::run_shell("cd '" + root.string() + "' && '" + QDECOMP_CLI_PATH +
                                    "' trace " + args + " -o '" + fresh.string() + "'");
    REQUIRE(g.exit_code == 0);
    std::ifstream a(trace), b(fresh);
    const std::string ta((std::istreambuf_iterator<char>(a)), std::istreambuf_iterator<char>());
    const std::string tb((std::istreambuf_iterator<char>(b)), std::istreambuf_iterator<char>());
    CHECK(ta == tb);
    fs::remove(fresh);
    ++n;
  }
  CHECK(n == 7);
}

TEST_CASE("CLI: trace --snapshot-every writes full tables that check-trace verifies",
          "[cli][oracle]") {
  // the step lines are those of the trace without snapshots (the run in blocks is one run);
  // every snapshot is the replayed table; a changed snapshot value is found, named and diffed
  for (const char* m : {"local-q", "local-sarsa", "global-q", "global-sarsa"})
    for (const char* exact : {" --exact", ""}) {
      INFO(m << exact);
      const fs::path plain = temp(std::string("plain") + m + (exact[0] ? "x" : "d"));
      const fs::path snap = temp(std::string("snap") + m + (exact[0] ? "x" : "d"));
      const std::string base = std::string("trace dollars-euros --method ") + m +
                               " --steps 200 --seed 5" + exact + " -o '";
      REQUIRE(run_cli(base + plain.string() + "'").exit_code == 0);
      REQUIRE(run_cli(base + snap.string() + "' --snapshot-every 40").exit_code == 0);
      std::ifstream a(plain), b(snap);
      std::string la, lb, steps_a, steps_b;
      int snapshots = 0;
      std::getline(a, la);
      std::getline(b, lb);
      CHECK(lb == la + "\tsnapshot_every=40");
      while (std::getline(a, la)) steps_a += la + "\n";
      while (std::getline(b, lb)) {
        if (lb.rfind("snapshot ", 0) == 0)
          ++snapshots;
        else
          steps_b += lb + "\n";
      }
      CHECK(steps_a == steps_b);
      const int tables = std::string(m).rfind("local", 0) == 0 ? 2 : 1;
      CHECK(snapshots == 5 * tables);  // after 40, 80, ..., 200 steps
      const auto r = run_cli("check-trace dollars-euros '" + snap.string() + "'");
      CHECK(r.exit_code == 0);
      CHECK(r.out.find("and the " + std::to_string(5 * tables) + " full-table snapshots") !=
            std::string::npos);
      fs::remove(plain);
      fs::remove(snap);
    }
  // a hand-written trace of illusion.qdm (initial values 1, constant step 1/2) with a snapshot
  // after its one step, then the same with one snapshot value changed
  std::string h = kHeader;
  h.replace(h.find("steps=1\n"), 8, "steps=1\tsnapshot_every=1\n");
  // step 0: s0 stay, r = (1, 0), back to s0, a' = stay; q0: 1 -> 1 + 1/2 (1 + 1/2 max(1, 1) - 1)
  // = 5/4; q1: 1 -> 1 + 1/2 (0 + 1/2 - 1) = 3/4
  const std::string step = "0 0 0 0 1 0 0 0 1 5/4 1 3/4 1/2 0 0 0\n";
  const std::string good = h + step + "snapshot 1 0 5/4 1\nsnapshot 1 1 3/4 1\n";
  CHECK(run_cli("check-trace '" + kIllusion + "' '" + write("snapgood", good) + "'").exit_code ==
        0);
  const std::string bad = h + step + "snapshot 1 0 5/4 2\nsnapshot 1 1 3/4 1\n";
  const auto r = run_cli("check-trace '" + kIllusion + "' '" + write("snapbad", bad) + "'");
  CHECK(r.exit_code == 1);
  CHECK(r.out.find("snapshot q0(0, 1) = 2, expected 1") != std::string::npos);
  const auto d =
      run_cli("diff-trace '" + temp("snapgood").string() + "' '" + temp("snapbad").string() + "'");
  CHECK(d.exit_code == 1);
  CHECK(d.out.find("snapshot after 1 steps, table 0, entry 1 = 1 in the first, 2 in the second") !=
        std::string::npos);
  // a snapshot must say how many steps it follows
  const std::string miscounted = h + step + "snapshot 2 0 5/4 1\n";
  const auto e =
      run_cli("check-trace '" + kIllusion + "' '" + write("snapcount", miscounted) + "'");
  CHECK(e.exit_code == 1);
  CHECK(e.out.find("snapshot steps and table = 2 0, expected snapshot 1 0") != std::string::npos);
}

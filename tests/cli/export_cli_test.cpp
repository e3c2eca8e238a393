// `qdecomp export` through the built CLI (docs/cli.md): the file it writes reads back as
// exactly the model the library builds (compared through the canonical text, which is a
// function of the model alone), and bad options exit 2 before anything is written.
#include <catch2/catch.hpp>

#include <filesystem>
#include <sstream>
#include <string>

#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"
#include "qdecomp/worlds/racetrack.hpp"
#include "support/run_cli.hpp"

using qdecomp::testing::run_cli;
namespace fs = std::filesystem;
using namespace qdecomp;

namespace {

std::string canonical(const DecomposedMdp<Rational>& m) {
  std::ostringstream o;
  write_model(o, m);
  return o.str();
}

fs::path temp_file(const std::string& name) {
  return fs::temp_directory_path() /
         ("qdecomp_export_" + std::to_string(::getpid()) + "_" + name + ".qdm");
}

}  // namespace

TEST_CASE("CLI: export dollars-euros writes the library's model", "[cli][export]") {
  const fs::path p = temp_file("de");
  const auto r = run_cli("export dollars-euros --epsilon 1/4 --gamma 0.8 -o '" + p.string() + "'");
  REQUIRE(r.exit_code == 0);
  DollarsEurosOptions o;
  o.epsilon = Rational(1, 4);
  o.gamma = Rational(4, 5);
  CHECK(canonical(read_model_file(p.string())) == canonical(dollars_euros_mdp(o)));
  // and the CLI solves it (the paper's world was not a model file before)
  CHECK(run_cli("solve '" + p.string() + "' --exact").exit_code == 0);
  fs::remove(p);
}

TEST_CASE("CLI: export racetrack writes the library's model", "[cli][export]") {
  const fs::path p = temp_file("rt");
  const auto r = run_cli("export racetrack --track tiny -o '" + p.string() + "'");
  REQUIRE(r.exit_code == 0);
  CHECK(canonical(read_model_file(p.string())) ==
        canonical(racetrack_mdp(RacetrackOptions::preset("tiny", "--track"))));
  fs::remove(p);
}

TEST_CASE("CLI: export refuses bad options with exit 2 and writes nothing", "[cli][export]") {
  const fs::path p = temp_file("bad");
  const auto a = run_cli("export dollars-euros --gamma 1 -o '" + p.string() + "'");
  CHECK(a.exit_code == 2);
  CHECK(a.err.find("--gamma") != std::string::npos);
  const auto b = run_cli("export racetrack --track huge -o '" + p.string() + "'");
  CHECK(b.exit_code == 2);
  CHECK(b.err.find("--track") != std::string::npos);
  const auto c = run_cli("export racetrack --track tiny --noise 1,0,0 -o '" + p.string() + "'");
  CHECK(c.exit_code == 2);
  CHECK(c.err.find("--noise") != std::string::npos);
  CHECK(run_cli("export -o '" + p.string() + "'").exit_code == 2);
  CHECK_FALSE(fs::exists(p));
}

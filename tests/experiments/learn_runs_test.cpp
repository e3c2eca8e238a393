// Run files of the multi-seed commands (experiments/learn_runs.hpp, dollars_euros_map.hpp): a
// learner's run and a map row read back bitwise; a run file with another fingerprint, a changed
// byte or a missing line is not read; kept runs are run_seeds' runs, loaded or computed, for
// every shard split.
#include <catch2/catch.hpp>

#include <bit>
#include <filesystem>
#include <string>

#include "qdecomp/experiments/dollars_euros_map.hpp"
#include "qdecomp/experiments/learn_runs.hpp"
#include "qdecomp/learn/runner.hpp"
#include "qdecomp/worlds/random_mdp.hpp"

using namespace qdecomp;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::LearnResult;
using learn::run_seeds;
using learn::RunSeedsOptions;
using learn::Simulator;
using namespace qdecomp::experiments;
namespace fs = std::filesystem;

namespace {

bool same(const LearnResult<double>& a, const LearnResult<double>& b) {
  if (a.method != b.method || a.root_seed != b.root_seed || a.run != b.run || a.steps != b.steps ||
      a.episodes != b.episodes || a.num_states != b.num_states || a.num_actions != b.num_actions ||
      a.num_tables != b.num_tables || a.visits != b.visits || a.greedy != b.greedy ||
      a.q.size() != b.q.size())
    return false;
  for (std::size_t i = 0; i < a.q.size(); ++i)
    if (std::bit_cast<std::uint64_t>(a.q[i]) != std::bit_cast<std::uint64_t>(b.q[i])) return false;
  return true;
}

DecomposedMdp<double> small_model() {
  RandomMdpOptions ro;
  ro.states = 12;
  ro.actions = 3;
  ro.successors = 3;
  ro.components = 2;
  ro.seed = 4;
  ro.terminal_states = 2;
  ro.gamma = Rational(9, 10);
  return random_mdp_double(ro);
}

}  // namespace

TEST_CASE("learn run files: bitwise round trip - refused when altered", "[experiments]") {
  const auto mdp = small_model();
  Simulator<double> sim(mdp);
  for (LearnMethod m : {LearnMethod::local_q, LearnMethod::global_sarsa}) {
    LearnerOptions<double> lo;
    lo.method = m;
    RunSeedsOptions ro;
    ro.runs = 2;
    ro.steps = 5000;
    const auto runs = run_seeds(sim, lo, 77, ro);
    for (const auto& r : runs) {
      const std::string fp = "test run v1; run=" + std::to_string(r.run) + "; x=1";
      const std::string text = learn_run_text(r, fp);
      const auto back = parse_learn_run(text, fp);
      REQUIRE(back);
      CHECK(same(*back, r));
      CHECK_FALSE(parse_learn_run(text, fp + "2"));  // another fingerprint
      std::string altered = text;
      altered[text.find('\n', text.find("learn-run")) + 3] ^= 1;  // a byte of the first state
      CHECK_FALSE(parse_learn_run(altered, fp));
      CHECK_FALSE(parse_learn_run(text.substr(0, text.size() / 2), fp));  // cut short
    }
  }
}

TEST_CASE("run_seeds_kept: run_seeds' runs - computed or loaded - for every shard split",
          "[experiments]") {
  const auto mdp = small_model();
  Simulator<double> sim(mdp);
  LearnerOptions<double> lo;
  lo.method = LearnMethod::local_sarsa;
  RunSeedsOptions ro;
  ro.runs = 5;
  ro.steps = 3000;
  const auto want = run_seeds(sim, lo, 9, ro);
  const fs::path dir =
      fs::temp_directory_path() / ("qdecomp_kept_runs_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  RunFileOptions files;
  files.dir = dir;
  files.settings = "test";
  files.name = "local-sarsa";
  for (int shards : {1, 2, 3}) {
    int computed = 0, resumed = 0;
    for (int shard = 0; shard < shards; ++shard) {
      files.shard = shard;
      files.shards = shards;
      const KeptRuns k = run_seeds_kept(sim, lo, 9, 5, 3000, 2, nullptr, files);
      computed += k.computed;
      resumed += k.resumed;
      for (int i = 0; i < 5; ++i) {
        CHECK(k.runs[static_cast<std::size_t>(i)].has_value() == (i % shards == shard));
        if (k.runs[static_cast<std::size_t>(i)])
          CHECK(same(*k.runs[static_cast<std::size_t>(i)], want[static_cast<std::size_t>(i)]));
      }
    }
    // the first split computes every run, the later ones find them all: shards sharing one
    // folder keep each other's files
    CHECK(computed == (shards == 1 ? 5 : 0));
    CHECK(resumed == (shards == 1 ? 0 : 5));
  }
  fs::remove_all(dir);
}

TEST_CASE("map rows: round trip and assembly equal the whole map", "[experiments]") {
  DeMapOptions o;
  o.resolution = 15;
  const DeMap whole = dollars_euros_map(o);
  std::vector<DeMapRow> rows;
  for (int k = 1; k <= o.resolution; ++k) {
    const DeMapRow row = dollars_euros_map_row(o, k);
    const std::string fp = map_row_fingerprint(o, k);
    const auto back = parse_map_row(map_row_text(row, fp), fp, o, k);
    REQUIRE(back);
    REQUIRE(back->points.size() == row.points.size());
    for (std::size_t i = 0; i < row.points.size(); ++i) {
      CHECK(back->points[i].epsilon == row.points[i].epsilon);
      CHECK(back->points[i].gamma == row.points[i].gamma);
      CHECK(back->points[i].argmax == row.points[i].argmax);
      CHECK(back->points[i].pi_tilde == row.points[i].pi_tilde);
      CHECK(back->points[i].cls == row.points[i].cls);
      CHECK(back->points[i].solver_checked == row.points[i].solver_checked);
    }
    CHECK_FALSE(parse_map_row(map_row_text(row, fp), map_row_fingerprint(o, k + 1), o, k));
    rows.push_back(*back);
  }
  const DeMap assembled = assemble_map(o, std::move(rows));
  CHECK(map_csv(assembled) == map_csv(whole));
  CHECK(assembled.counts == whole.counts);
  CHECK(assembled.paper_wrong == whole.paper_wrong);
  CHECK(assembled.solver_checked == whole.solver_checked);
  CHECK(assembled.internal_errors == whole.internal_errors);
}

// Learned columns of the dollars-and-euros table: local Q beside Q~_j, local Sarsa beside Q*_j.
#include <fmt/format.h>

#include <filesystem>
#include <sstream>

#include "qdecomp/experiments/dollars_euros_table.hpp"
#include "qdecomp/experiments/learn_runs.hpp"
#include "qdecomp/experiments/learned_columns.hpp"
#include "qdecomp/learn/runner.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/model_io.hpp"

namespace qdecomp::experiments {

using learn::Exploration;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::LearnResult;
using learn::method_name;
using learn::Simulator;
using learn::StepSize;

void DeLearnOptions::validate() const {
  if (!(steps >= 0))
    throw InputError("--learn-steps: " + std::to_string(steps) + " must be >= 0 (0 = off)");
  if (!enabled()) return;
  if (!(seeds >= 2))
    throw InputError("--learn-seeds: " + std::to_string(seeds) +
                     " must be >= 2 (a confidence interval needs two runs)");
  if (!(threads >= 1)) throw InputError("--threads: " + std::to_string(threads) + " must be >= 1");
  if (!(shards >= 1 && shard >= 0 && shard < shards))
    throw InputError("--shard: " + std::to_string(shard + 1) + "/" + std::to_string(shards));
  if (shards > 1 && runs_dir.empty())
    throw InputError("--shard: needs --runs-dir DIR (the shard's runs are kept there)");
}

LearnerOptions<double> de_learn_options(LearnMethod method) {
  LearnerOptions<double> o;
  o.method = method;
  o.step_size = StepSize<double>::visit_count(1.0, 0.7);
  o.exploration = Exploration<double>::glie(100.0);
  return o;
}

namespace {

const char* kActionNames[] = {"Left", "Up", "Right", "NoOp"};

int action_index(const std::string& name) {
  for (int a = 0; a < 4; ++a)
    if (name == kActionNames[a]) return a;
  return -1;
}

}  // namespace

DeLearnRuns de_learned_runs(const DollarsEurosOptions& world, const DeLearnOptions& learn) {
  learn.validate();
  const auto exact = dollars_euros_mdp(world);
  const auto mdp = exact.convert<double>();
  Simulator<double> sim(mdp);
  DeLearnRuns out;
  const LearnMethod methods[] = {LearnMethod::local_q, LearnMethod::local_sarsa};
  RunFileOptions files_of[2];
  if (!learn.runs_dir.empty()) {
    std::ostringstream model;
    write_model(model, exact);
    const std::uint64_t model_hash = fnv1a64(model.str());
    std::vector<std::pair<std::string, std::string>> planned;  // both learners' files
    for (int k = 0; k < 2; ++k) {
      const LearnMethod m = methods[k];
      RunFileOptions& files = files_of[k];
      files.dir = std::filesystem::path(learn.runs_dir) / "runs";
      files.kind = "qdecomp table dollars-euros run";
      const LearnerOptions<double> lo = de_learn_options(m);
      files.settings = fmt::format(
          "model_fnv1a64={:016x}; method={} steps={} root_seed={}; step_size={} exploration={}",
          model_hash, method_name(m), learn.steps, learn.root_seed, lo.step_size.describe(),
          lo.exploration.describe());
      files.name = method_name(m);
      files.shard = learn.shard;
      files.shards = learn.shards;
      files.force = learn.force;
      files.prepared = true;  // below, over both learners' files
      for (auto& p : planned_run_files(files, learn.seeds)) planned.push_back(std::move(p));
    }
    prepare_run_files(files_of[0].dir, planned, learn.force, {}, "--runs-dir");
  }
  for (int k = 0; k < 2; ++k) {
    const LearnMethod m = methods[k];
    KeptRuns kept = run_seeds_kept(sim, de_learn_options(m), learn.root_seed, learn.seeds,
                                   learn.steps, learn.threads, nullptr, files_of[k]);
    out.computed += kept.computed;
    out.resumed += kept.resumed;
    (m == LearnMethod::local_q ? out.local_q : out.local_sarsa) = std::move(kept.runs);
  }
  return out;
}

void add_learned_columns(DeTable& t, const DeLearnOptions& learn) {
  learn.validate();
  if (!learn.enabled()) return;
  if (learn.shards > 1)
    throw InputError("add_learned_columns: a shard has no table (qdecomp merge makes it)");
  t.learn = learn;
  const int s0 = kDollarsEurosS0;
  DeLearnRuns runs = de_learned_runs(t.options, learn);
  t.learn_computed = runs.computed;
  t.learn_resumed = runs.resumed;
  for (LearnMethod m : {LearnMethod::local_q, LearnMethod::local_sarsa}) {
    std::vector<LearnResult<double>> res;
    for (auto& r : m == LearnMethod::local_q ? runs.local_q : runs.local_sarsa)
      res.push_back(std::move(*r));
    const std::string block = m == LearnMethod::local_q ? "selfish" : "optimal";
    const std::string q_prefix = m == LearnMethod::local_q ? "Q~" : "Q*";
    const std::string policy_row = m == LearnMethod::local_q ? "pi~(s0)" : "pi*(s0)";
    for (auto& r : t.rows) {
      if (r.block != block) continue;
      DeLearnedCell c;
      c.method = method_name(m);
      c.runs = learn.seeds;
      if (r.quantity == policy_row) {
        int count[4] = {0, 0, 0, 0};
        for (const auto& x : res) ++count[x.greedy[s0]];
        int best = 0;
        for (int a = 1; a < 4; ++a)
          if (count[a] > count[best]) best = a;
        c.present = true;
        c.text = fmt::format("{} ({}/{} seeds)", kActionNames[best], count[best], learn.seeds);
        r.learned = c;
        continue;
      }
      const int a = action_index(r.action);
      if (a < 0 || r.quantity.rfind(q_prefix, 0) != 0) continue;
      std::vector<double> v;
      for (const auto& x : res) {
        if (r.component == "sum")
          v.push_back(x.total_q(s0, a));
        else
          v.push_back(x.Q(r.component == "dollars" ? 0 : 1, s0, a));
      }
      const SeedSummary st = summarize(v);
      c.present = true;
      c.mean = st.mean;
      c.half_width = st.half_width;
      c.inside = st.covers(to_double_nearest(r.exact));
      r.learned = c;
    }
  }
}

}  // namespace qdecomp::experiments

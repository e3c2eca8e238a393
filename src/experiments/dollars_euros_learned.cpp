// Learned columns of the dollars-and-euros table: local Q beside Q~_j, local Sarsa beside Q*_j.
#include <fmt/format.h>

#include "experiments/dollars_euros_table.hpp"
#include "experiments/learned_columns.hpp"
#include "learn/runner.hpp"
#include "mdp/error.hpp"

namespace qdecomp::experiments {

void DeLearnOptions::validate() const {
  if (!(steps >= 0))
    throw InputError("--learn-steps: " + std::to_string(steps) + " must be >= 0 (0 = off)");
  if (!enabled()) return;
  if (!(seeds >= 2))
    throw InputError("--learn-seeds: " + std::to_string(seeds) +
                     " must be >= 2 (a confidence interval needs two runs)");
  if (!(threads >= 1)) throw InputError("--threads: " + std::to_string(threads) + " must be >= 1");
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

void add_learned_columns(DeTable& t, const DeLearnOptions& learn) {
  learn.validate();
  if (!learn.enabled()) return;
  t.learn = learn;
  const auto mdp = dollars_euros_mdp(t.options).convert<double>();
  Simulator<double> sim(mdp);
  const int s0 = kDollarsEurosS0;
  for (LearnMethod m : {LearnMethod::local_q, LearnMethod::local_sarsa}) {
    RunSeedsOptions ro;
    ro.runs = learn.seeds;
    ro.steps = learn.steps;
    ro.threads = learn.threads;
    const auto res = run_seeds(sim, de_learn_options(m), learn.root_seed, ro);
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

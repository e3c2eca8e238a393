// Benchmark driver for the tabular learners (docs/performance.md, "## Learners").
//
//   learner_bench [--steps N] [--repeats R] [--states S] [--seeds K] [--skip single|multi]
//
// Single thread, full loop (sample the transition, arbitrate epsilon-greedily over the sum of
// the tables, update every subagent's table), double arithmetic, for each of the four learners
// on two models:
//   dollars-euros   the paper's world at (1/10, 9/10): 4 states (one decision state), 4
//                   actions, 2 components; episodic (an episode lasts ~1.2 steps)
//   random          random_mdp_double(S = 10,000, A = 9, k = 3 successors, K = 2, seed 1,
//                   gamma 9/10), continuing (no terminal states, one endless episode)
// and two schedule sets:
//   fast            alpha = 0.1 constant, epsilon = 0.1 constant
//   convergence     alpha = n(s,a)^-0.7 (visit_count(1, 0.7): one std::pow per step),
//                   epsilon = 100/(100 + n(s)) (glie(100)); the defaults of `qdecomp learn`
// Each figure is steps / time for one run of --steps steps after a warm-up run, best of
// --repeats (wall clock and thread CPU time). Then multi-seed throughput: run_seeds with K
// seeds of local Q (fast schedules) on the random model with 1 and 2 threads (wall clock),
// and the speed-up.
#include <fmt/core.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "qdecomp/learn/runner.hpp"
#include "qdecomp/worlds/dollars_euros.hpp"
#include "qdecomp/worlds/random_mdp.hpp"

namespace {

using namespace qdecomp;
using learn::Exploration;
using learn::Learner;
using learn::LearnerOptions;
using learn::LearnMethod;
using learn::method_name;
using learn::run_seeds;
using learn::RunSeedsOptions;
using learn::Simulator;
using learn::StepSize;

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

LearnerOptions<double> schedules(LearnMethod m, bool fast) {
  LearnerOptions<double> o;
  o.method = m;
  if (fast) {
    o.step_size = StepSize<double>::constant(0.1);
    o.exploration = Exploration<double>::constant(0.1);
  } else {
    o.step_size = StepSize<double>::visit_count(1.0, 0.7);
    o.exploration = Exploration<double>::glie(100.0);
  }
  return o;
}

struct Rate {
  double wall = 0, cpu = 0;  // steps per second (best)
};

Rate measure(const Simulator<double>& sim, const LearnerOptions<double>& o, std::int64_t steps,
             int repeats) {
  Rate best;
  for (int r = -1; r < repeats; ++r) {  // r = -1: warm-up
    Learner<double> L(sim, o, 1, static_cast<std::uint64_t>(r + 1));
    const double w0 = wall_seconds(), c0 = thread_cpu_seconds();
    L.run(steps);
    const double w = wall_seconds() - w0, c = thread_cpu_seconds() - c0;
    if (r < 0) continue;
    best.wall = std::max(best.wall, static_cast<double>(steps) / w);
    best.cpu = std::max(best.cpu, static_cast<double>(steps) / c);
    volatile double sink = L.Q(0, 0, 0);
    (void)sink;
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  std::int64_t steps = 20000000;
  int repeats = 3, states = 10000, seeds = 4;
  bool single = true, multi = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        fmt::print(stderr, "learner_bench: {} needs a value\n", a);
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--steps")
      steps = std::atoll(next().c_str());
    else if (a == "--repeats")
      repeats = std::atoi(next().c_str());
    else if (a == "--states")
      states = std::atoi(next().c_str());
    else if (a == "--seeds")
      seeds = std::atoi(next().c_str());
    else if (a == "--skip") {
      const std::string p = next();
      single = single && p != "single";
      multi = multi && p != "multi";
    } else {
      fmt::print(stderr, "learner_bench: unknown option {}\n", a);
      return 2;
    }
  }
  if (steps < 1 || repeats < 1 || states < 3 || seeds < 1) {
    fmt::print(stderr, "learner_bench: bad sizes\n");
    return 2;
  }
  const auto de = dollars_euros_mdp().convert<double>();
  RandomMdpOptions ro;
  ro.states = states;
  ro.actions = 9;
  ro.successors = 3;
  ro.components = 2;
  ro.seed = 1;
  const double g0 = wall_seconds();
  const auto rnd = random_mdp_double(ro);
  fmt::print("generate random(S={}, A=9, k=3, K=2, seed=1): {:.2f} s\n", states,
             wall_seconds() - g0);
  Simulator<double> sim_de(de), sim_rnd(rnd);
  fmt::print("steps per run: {}, best of {} (after one warm-up run), single thread\n", steps,
             repeats);
  if (single) {
    fmt::print("{:<14} {:<13} {:<12} {:>14} {:>14}\n", "model", "method", "schedules",
               "Msteps/s wall", "Msteps/s cpu");
    for (const char* model : {"dollars-euros", "random"}) {
      const Simulator<double>& sim = std::strcmp(model, "random") == 0 ? sim_rnd : sim_de;
      for (bool fast : {true, false})
        for (LearnMethod m : {LearnMethod::local_q, LearnMethod::local_sarsa, LearnMethod::global_q,
                              LearnMethod::global_sarsa}) {
          const Rate r = measure(sim, schedules(m, fast), steps, repeats);
          fmt::print("{:<14} {:<13} {:<12} {:>14.2f} {:>14.2f}\n", model, method_name(m),
                     fast ? "fast" : "convergence", r.wall / 1e6, r.cpu / 1e6);
          std::fflush(stdout);
        }
    }
  }
  if (multi) {
    double rate1 = 0;
    for (int threads : {1, 2}) {
      RunSeedsOptions o;
      o.runs = seeds;
      o.steps = steps;
      o.threads = threads;
      double best = 0;
      for (int r = 0; r < repeats; ++r) {
        const double w0 = wall_seconds();
        const auto res = run_seeds(sim_rnd, schedules(LearnMethod::local_q, true), 1, o);
        const double w = wall_seconds() - w0;
        best = std::max(best, static_cast<double>(steps) * seeds / w);
      }
      if (threads == 1) rate1 = best;
      fmt::print(
          "multi-seed random local-q fast: {} seeds x {} steps, {} thread{}: {:.2f} "
          "Msteps/s wall (speed-up {:.2f})\n",
          seeds, steps, threads, threads == 1 ? "" : "s", best / 1e6, best / rate1);
    }
  }
  return 0;
}

#pragma once
/// \file
/// Writing golden traces (docs/trace-format.md, version 1): the header, the column comment, one
/// line per StepRecord and the snapshot lines. `qdecomp trace` and Python's qdecomp.TraceWriter
/// write through these, and `check-trace` (oracle/trace_check.hpp) reads what they write.
#include <fmt/format.h>

#include <cstdint>
#include <string>
#include <vector>

#include "qdecomp/learn/learner.hpp"
#include "qdecomp/mdp/decomposed_mdp.hpp"

namespace qdecomp::oracle {

/// What the header says, as text in the trace's number format.
struct TraceHeader {
  std::uint64_t seed = 0;
  std::int64_t run = 0;
  std::string method;      ///< local-q | local-sarsa | global-q | global-sarsa
  std::string model;       ///< a label: the file as given, or the built-in world
  std::string arithmetic;  ///< exact | double
  int states = 0, actions = 0, components = 0, tables = 0;
  std::string gamma, step_size, exploration, initial_q;  ///< numbers and describe() texts
  std::int64_t max_episode_steps = 0;
  bool truncation_bootstraps = true;
  std::vector<int> start_states;  ///< empty: `default`
  std::int64_t steps = 0;
  std::int64_t snapshot_every = 0;  ///< 0: no key
  std::string ties;                 ///< empty: no key (lowest-index); or `any`

  /// The header line and the column comment, each ending in LF.
  std::string text() const {
    std::string h = "qdecomp-trace 1";
    auto field = [&](const char* k, const std::string& v) {
      h += '\t';
      h += k;
      h += '=';
      h += v;
    };
    field("seed", std::to_string(seed));
    field("run", std::to_string(run));
    field("method", method);
    field("model", model);
    field("arithmetic", arithmetic);
    field("states", std::to_string(states));
    field("actions", std::to_string(actions));
    field("components", std::to_string(components));
    field("tables", std::to_string(tables));
    field("gamma", gamma);
    field("step_size", step_size);
    field("exploration", exploration);
    field("initial_q", initial_q);
    field("max_episode_steps", std::to_string(max_episode_steps));
    field("truncation_bootstraps", truncation_bootstraps ? "1" : "0");
    std::string starts;
    for (int s : start_states) starts += (starts.empty() ? "" : ",") + std::to_string(s);
    field("start_states", starts.empty() ? "default" : starts);
    field("steps", std::to_string(steps));
    if (snapshot_every > 0) field("snapshot_every", std::to_string(snapshot_every));
    if (!ties.empty()) field("ties", ties);
    h += "\n# step episode s a";
    for (int j = 0; j < components; ++j) h += " r_" + std::to_string(j);
    h += " s' a'";
    for (int t = 0; t < tables; ++t)
      h += " q" + std::to_string(t) + "_before q" + std::to_string(t) + "_after";
    h += " alpha explored terminal truncated\n";
    return h;
  }
};

/// The header of a qdecomp learner's run `run` of `seed` with options `o` on `mdp`.
template <class Scalar>
TraceHeader learner_trace_header(const learn::LearnerOptions<Scalar>& o,
                                 const DecomposedMdp<Scalar>& mdp, std::uint64_t seed,
                                 const std::string& model, std::int64_t steps,
                                 std::int64_t snapshot_every = 0) {
  TraceHeader h;
  h.seed = seed;
  h.method = learn::method_name(o.method);
  h.model = model;
  h.arithmetic = ScalarTraits<Scalar>::is_exact ? "exact" : "double";
  h.states = mdp.num_states();
  h.actions = mdp.num_actions();
  h.components = mdp.num_components();
  h.tables = learn::is_local(o.method) ? h.components : 1;
  h.gamma = ScalarTraits<Scalar>::format(mdp.gamma());
  h.step_size = o.step_size.describe();
  h.exploration = o.exploration.describe();
  h.initial_q = ScalarTraits<Scalar>::format(o.initial_q);
  h.max_episode_steps = o.max_episode_steps;
  h.truncation_bootstraps = o.truncation_bootstraps;
  h.start_states = o.start_states;
  h.steps = steps;
  h.snapshot_every = snapshot_every;
  return h;
}

/// One step line.
template <class Scalar>
void append_trace_line(std::string& out, const learn::StepRecord<Scalar>& r) {
  auto v = [](const Scalar& x) { return ScalarTraits<Scalar>::format(x); };
  out += fmt::format("{} {} {} {}", r.step, r.episode, r.state, r.action);
  for (const auto& x : r.rewards) {
    out += ' ';
    out += v(x);
  }
  out += fmt::format(" {} {}", r.next_state, r.next_action);
  for (std::size_t t = 0; t < r.q_before.size(); ++t) {
    out += ' ';
    out += v(r.q_before[t]);
    out += ' ';
    out += v(r.q_after[t]);
  }
  out += ' ';
  out += v(r.alpha);
  out += fmt::format(" {} {} {}\n", r.explored ? 1 : 0, r.terminal ? 1 : 0, r.truncated ? 1 : 0);
}

/// The snapshot lines after `done` steps: every table in full (docs/trace-format.md,
/// "Snapshots"); `value(t, s, a)` gives table t's entry.
template <class Scalar, class Value>
void append_trace_snapshot(std::string& out, const DecomposedMdp<Scalar>& mdp, int tables,
                           std::int64_t done, Value&& value) {
  for (int t = 0; t < tables; ++t) {
    out += fmt::format("snapshot {} {}", done, t);
    for (int s = 0; s < mdp.num_states(); ++s) {
      if (mdp.is_terminal(s)) continue;
      for (int a = 0; a < mdp.num_actions(); ++a)
        if (mdp.is_available(s, a)) {
          out += ' ';
          out += ScalarTraits<Scalar>::format(value(t, s, a));
        }
    }
    out += '\n';
  }
}

/// The trace of qdecomp's own learner: `steps` steps of run 0 of `seed` (snapshots every
/// `snapshot_every` steps when > 0), as `qdecomp trace` writes it.
template <class Scalar>
std::string learner_trace(const DecomposedMdp<Scalar>& mdp,
                          const learn::LearnerOptions<Scalar>& options, std::uint64_t seed,
                          const std::string& model, std::int64_t steps,
                          std::int64_t snapshot_every = 0) {
  learn::Simulator<Scalar> sim(mdp);
  learn::Learner<Scalar> learner(sim, options, seed, 0);
  std::string out = learner_trace_header(options, mdp, seed, model, steps, snapshot_every).text();
  const auto observe = [&](const learn::StepRecord<Scalar>& r) { append_trace_line(out, r); };
  const std::int64_t block = snapshot_every > 0 ? snapshot_every : steps;
  for (std::int64_t done = 0; done < steps;) {
    const std::int64_t n = std::min(block, steps - done);
    learner.run(n, observe);
    done += n;
    if (snapshot_every > 0 && n == block)
      append_trace_snapshot(out, mdp, learner.num_tables(), done,
                            [&](int t, int s, int a) { return learner.Q(t, s, a); });
  }
  return out;
}

}  // namespace qdecomp::oracle

#include "qdecomp/experiments/learn_runs.hpp"

#include <fmt/format.h>

#include <limits>
#include <sstream>

#include "qdecomp/experiments/learned_columns.hpp"
#include "qdecomp/experiments/resumable_runs.hpp"
#include "qdecomp/experiments/run_file.hpp"
#include "qdecomp/learn/runner.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/integer_text.hpp"

namespace qdecomp::experiments {

using learn::Learner;
using learn::LearnerOptions;
using learn::LearnResult;
using learn::method_name;
using learn::parse_method;
using learn::run_in_chunks;
using learn::run_jobs;
using learn::Simulator;

std::string learn_run_fingerprint(const RunFileOptions& files, int run) {
  return files.kind + " v1; run=" + std::to_string(run) + "; " + files.settings;
}

std::string learn_run_file_name(const RunFileOptions& files, int run) {
  return fmt::format("{}-seed{:03d}.csv", files.name, run);
}

std::string learn_run_text(const LearnResult<double>& r, const std::string& fingerprint) {
  std::string out = "# " + fingerprint + "\n";
  out += fmt::format("learn-run,{},{},{},{},{},{},{},{}\n", method_name(r.method), r.root_seed,
                     r.run, r.steps, r.episodes, r.num_states, r.num_actions, r.num_tables);
  const int S = r.num_states, A = r.num_actions, T = r.num_tables;
  for (int s = 0; s < S; ++s) {
    out += std::to_string(s);
    for (int t = 0; t < T; ++t)
      for (int a = 0; a < A; ++a) out += "," + g17(r.Q(t, s, a));
    for (int a = 0; a < A; ++a)
      out += "," + std::to_string(r.visits[static_cast<std::size_t>(s) * A + a]);
    out += "," + std::to_string(r.greedy[static_cast<std::size_t>(s)]) + "\n";
  }
  return with_checksum(std::move(out));
}

std::optional<LearnResult<double>> parse_learn_run(const std::string& text,
                                                   const std::string& fingerprint) {
  const auto body = checked_body(text);
  if (!body) return std::nullopt;
  std::istringstream in{std::string(*body)};
  std::string line;
  if (!std::getline(in, line) || line != "# " + fingerprint) return std::nullopt;
  if (!std::getline(in, line)) return std::nullopt;
  const std::vector<std::string> h = split_commas(line);
  LearnResult<double> r;
  std::int64_t run = 0;
  if (h.size() != 9 || h[0] != "learn-run" || !parse_int(h[3], run) || !parse_int(h[4], r.steps) ||
      !parse_int(h[5], r.episodes) || !parse_int(h[6], r.num_states) ||
      !parse_int(h[7], r.num_actions) || !parse_int(h[8], r.num_tables) || r.num_states < 1 ||
      r.num_actions < 1 || r.num_tables < 1 || run < 0)
    return std::nullopt;
  try {
    r.method = parse_method(h[1]);
  } catch (const InputError&) {
    return std::nullopt;
  }
  // the root seed is 0 .. 2^64 - 1: written as an unsigned number
  if (const auto seed = decimal_integer_value(h[2], 0, std::numeric_limits<std::uint64_t>::max()))
    r.root_seed = static_cast<std::uint64_t>(*seed);
  else
    return std::nullopt;
  r.run = static_cast<std::uint64_t>(run);
  const int S = r.num_states, A = r.num_actions, T = r.num_tables;
  r.q.assign(static_cast<std::size_t>(S) * T * A, 0.0);
  r.visits.assign(static_cast<std::size_t>(S) * A, 0);
  r.greedy.assign(static_cast<std::size_t>(S), -1);
  for (int s = 0; s < S; ++s) {
    if (!std::getline(in, line)) return std::nullopt;
    const std::vector<std::string> f = split_commas(line);
    int index = -1;
    if (static_cast<int>(f.size()) != 2 + T * A + A || !parse_int(f[0], index) || index != s)
      return std::nullopt;
    std::size_t k = 1;
    for (int t = 0; t < T; ++t)
      for (int a = 0; a < A; ++a)
        if (!parse_double(f[k++], r.q[(static_cast<std::size_t>(s) * T + t) * A + a]))
          return std::nullopt;
    for (int a = 0; a < A; ++a)
      if (!parse_int(f[k++], r.visits[static_cast<std::size_t>(s) * A + a])) return std::nullopt;
    if (!parse_int(f[k], r.greedy[static_cast<std::size_t>(s)])) return std::nullopt;
  }
  if (std::getline(in, line)) return std::nullopt;  // nothing after the last state
  return r;
}

std::vector<std::pair<std::string, std::string>> planned_run_files(const RunFileOptions& files,
                                                                   int runs) {
  std::vector<std::pair<std::string, std::string>> out;
  for (int i = 0; i < runs; ++i)
    out.emplace_back(learn_run_file_name(files, i), learn_run_fingerprint(files, i));
  return out;
}

KeptRuns run_seeds_kept(const Simulator<double>& sim, const LearnerOptions<double>& options,
                        std::uint64_t root_seed, int runs, std::int64_t steps, int threads,
                        std::atomic<std::int64_t>* progress, const RunFileOptions& files) {
  if (!(files.shards >= 1 && files.shard >= 0 && files.shard < files.shards))
    throw InputError("run files: shard " + std::to_string(files.shard) + " of " +
                     std::to_string(files.shards));
  options.validate(sim);
  const bool keep = !files.dir.empty();
  std::vector<int> planned;
  for (int i = 0; i < runs; ++i)
    if (i % files.shards == files.shard) planned.push_back(i);
  if (keep && !files.prepared)
    prepare_run_files(files.dir, planned_run_files(files, runs), files.force, files.say,
                      "--runs-dir");
  ResumableRunSpec<int, LearnResult<double>> spec;
  spec.path = [&](int i) {
    return keep ? files.dir / learn_run_file_name(files, i) : std::filesystem::path();
  };
  spec.fingerprint = [&](int i) { return learn_run_fingerprint(files, i); };
  spec.parse = [&](const std::string& text, const std::string& fp,
                   int i) -> std::optional<LearnResult<double>> {
    auto r = parse_learn_run(text, fp);
    // a checksummed file of these settings that does not parse is not one this version
    // wrote: recomputed (prepare_run_files refused the altered ones)
    if (!(r && r->run == static_cast<std::uint64_t>(i) && r->root_seed == root_seed &&
          r->steps == steps && r->method == options.method && r->num_states == sim.num_states() &&
          r->num_actions == sim.num_actions()))
      return std::nullopt;
    if (progress) progress->fetch_add(steps);
    return r;
  };
  spec.compute =
      [&](int i, const std::function<bool()>& should_stop) -> std::optional<LearnResult<double>> {
    learn::Learner<double> learner(sim, options, root_seed, static_cast<std::uint64_t>(i));
    // another run failed: this one is not finished, and not kept
    if (!learn::run_in_chunks(learner, steps, progress, should_stop)) return std::nullopt;
    return learner.result();
  };
  spec.text = [](const LearnResult<double>& r, const std::string& fp) {
    return learn_run_text(r, fp);
  };
  auto done = run_resumable(planned, threads, spec);
  KeptRuns out;
  out.runs.resize(static_cast<std::size_t>(runs));
  for (std::size_t k = 0; k < planned.size(); ++k)
    out.runs[static_cast<std::size_t>(planned[k])] = std::move(done.runs[k]);
  out.computed = done.computed;
  out.resumed = done.resumed;
  return out;
}

}  // namespace qdecomp::experiments

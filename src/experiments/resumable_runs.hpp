#pragma once
/// \file
/// The one resumable, sharded runner of the experiments (reproduce racetrack, reproduce fishery,
/// the rows of `map dollars-euros`, the runs of `learn --runs-dir`): every job has a run file;
/// a run file written with the same settings (its fingerprint and checksum, run_file.hpp) is
/// kept, not recomputed; the other jobs are computed on `threads` threads, each written
/// atomically as it finishes. An interruption stops handing out jobs and keeps what finished.
/// What a run holds does not depend on the thread count, on the order the jobs finish or on
/// which were kept (each job is computed from its own seed; tests/cli/shard_merge_test.cpp).
#include <fmt/format.h>

#include <atomic>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "qdecomp/experiments/run_file.hpp"
#include "qdecomp/learn/learner.hpp"
#include "qdecomp/learn/runner.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/error.hpp"

namespace qdecomp::experiments {

/// One run of an experiment: a learner and its seed.
struct MethodSeed {
  learn::LearnMethod method;
  int seed;
};

/// The jobs of shard `shard` (0-based) of `shards`: those whose index k in (method, seed) order
/// has k mod shards == shard. InputError "--shard: shard I of N" when out of range.
inline std::vector<MethodSeed> shard_jobs(const std::vector<learn::LearnMethod>& methods, int seeds,
                                          int shard, int shards) {
  if (shards < 1 || shard < 0 || shard >= shards)
    throw InputError("--shard: shard " + std::to_string(shard + 1) + " of " +
                     std::to_string(shards));
  std::vector<MethodSeed> jobs;
  std::size_t index = 0;
  for (learn::LearnMethod m : methods)
    for (int s = 0; s < seeds; ++s, ++index)
      if (static_cast<int>(index % static_cast<std::size_t>(shards)) == shard)
        jobs.push_back({m, s});
  return jobs;
}

/// How the runner reads, computes and writes the runs of one kind.
template <class Job, class Run>
struct ResumableRunSpec {
  /// The run file of a job; an empty path: no file (computed, never kept).
  std::function<std::filesystem::path(const Job&)> path;
  std::function<std::string(const Job&)> fingerprint;
  /// The run a file's text holds, or nullopt if it is not a run of these settings.
  std::function<std::optional<Run>(const std::string& text, const std::string& fingerprint,
                                   const Job&)>
      parse;
  /// The run, or nullopt when should_stop() turned true before it finished.
  std::function<std::optional<Run>(const Job&, const std::function<bool()>& should_stop)> compute;
  /// The text of a run's file (with the fingerprint's header and the checksum).
  std::function<std::string(const Run&, const std::string& fingerprint)> text;
  /// Progress lines (optional): the job's name ("local-q seed 3"), and what a computed run
  /// says after ": " ("1.2 s, 4000 training + 400 test steps, ...").
  std::function<std::string(const Job&)> name;
  std::function<std::string(const Run&)> describe;
};

template <class Run>
struct ResumableRuns {
  std::vector<std::optional<Run>> runs;  ///< per job; nullopt where interrupted
  int computed = 0, resumed = 0;
  bool interrupted = false;
};

/// Runs `jobs` as described above; `progress` (optional) gets "[k/N] NAME: kept from FILE" or
/// "[k/N] NAME: DESCRIBE" as each job ends; `interrupted` (optional) is polled between jobs and
/// by the running ones. Without an interruption every run is there on return.
template <class Job, class Run>
ResumableRuns<Run> run_resumable(const std::vector<Job>& jobs, int threads,
                                 const ResumableRunSpec<Job, Run>& spec,
                                 const std::function<void(const std::string&)>& progress = {},
                                 const std::function<bool()>& interrupted = {}) {
  ResumableRuns<Run> out;
  out.runs.resize(jobs.size());
  std::atomic<bool> stopped{false};
  std::mutex mutex;
  int finished = 0;
  auto say = [&](const std::string& m) {
    if (progress) progress(m);
  };
  learn::run_jobs(
      jobs.size(), threads,
      [&](std::size_t i, const std::function<bool()>& should_stop) {
        const Job& job = jobs[i];
        const std::filesystem::path path = spec.path ? spec.path(job) : std::filesystem::path();
        const std::string fp = path.empty() ? std::string() : spec.fingerprint(job);
        std::optional<Run> run;
        if (!path.empty())
          if (const auto text = read_run_file(path)) run = spec.parse(*text, fp, job);
        if (run) {
          std::lock_guard<std::mutex> lock(mutex);
          ++out.resumed;
          if (spec.name)
            say(fmt::format("[{}/{}] {}: kept from {}", ++finished, jobs.size(), spec.name(job),
                            path.string()));
          out.runs[i] = std::move(run);
          return;
        }
        run = spec.compute(job, should_stop);
        if (!run) return;  // interrupted: nothing written for this run
        if (!path.empty()) write_file_atomically(path.string(), spec.text(*run, fp));
        std::lock_guard<std::mutex> lock(mutex);
        ++out.computed;
        if (spec.name)
          say(fmt::format("[{}/{}] {}: {}", ++finished, jobs.size(), spec.name(job),
                          spec.describe ? spec.describe(*run) : std::string("computed")));
        out.runs[i] = std::move(run);
      },
      [&] {
        if (interrupted && interrupted()) {
          stopped.store(true);
          return true;
        }
        return false;
      });
  out.interrupted = stopped.load();
  if (!out.interrupted)
    for (const auto& r : out.runs)
      if (!r) throw std::logic_error("run_resumable: a run is missing without an interruption");
  return out;
}

}  // namespace qdecomp::experiments

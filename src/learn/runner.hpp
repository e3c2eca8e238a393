#pragma once
/// \file
/// Multi-seed runs: K independent runs of one learner, run r fully determined by
/// (root_seed, r) through its own derived streams (learn/learner.hpp), executed on T threads
/// (std::thread; runs handed out by an atomic counter) and returned in run order. The thread
/// count changes only the speed: the results are bitwise the same for every T.
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <vector>

#include "qdecomp/learn/learner.hpp"

namespace qdecomp::learn {

/// Calls job(i, should_stop) for i = 0..count-1 on min(threads, count) threads, handing out
/// indices in order. should_stop() is true once stop() returned true or some job threw (a
/// long job polls it to give up early); no further jobs are handed out then. The first
/// exception is rethrown after every thread has finished.
void run_jobs(std::size_t count, int threads,
              const std::function<void(std::size_t, const std::function<bool()>&)>& job,
              const std::function<bool()>& stop = {});

struct RunSeedsOptions {
  int runs = 1;            ///< K >= 1 independent runs, indices 0..K-1
  std::int64_t steps = 0;  ///< transitions per run, >= 1
  int threads = 1;         ///< T >= 1 (more threads than runs are not started)
  /// Runs are numbered first_run .. first_run + runs - 1 (to split a sweep into pieces).
  std::uint64_t first_run = 0;
  void validate() const {
    if (!(runs >= 1))
      throw InputError("RunSeedsOptions.runs: " + std::to_string(runs) + " must be >= 1");
    if (!(steps >= 1))
      throw InputError("RunSeedsOptions.steps: " + std::to_string(steps) + " must be >= 1");
    if (!(threads >= 1))
      throw InputError("RunSeedsOptions.threads: " + std::to_string(threads) + " must be >= 1");
  }
};

/// Runs the learner `o.runs` times from (root_seed, first_run + i). `on_done(i)` (optional) is
/// called after run i finishes, from the worker thread, serialised by a mutex (progress
/// reporting). The first exception thrown by a run is rethrown after all threads stop.
template <class Scalar>
std::vector<LearnResult<Scalar>> run_seeds(const Simulator<Scalar>& sim,
                                           const LearnerOptions<Scalar>& options,
                                           std::uint64_t root_seed, const RunSeedsOptions& o,
                                           const std::function<void(int)>& on_done = {}) {
  o.validate();
  options.validate(sim);
  std::vector<LearnResult<Scalar>> out(static_cast<std::size_t>(o.runs));
  std::mutex mutex;
  run_jobs(static_cast<std::size_t>(o.runs), o.threads,
           [&](std::size_t i, const std::function<bool()>&) {
             Learner<Scalar> learner(sim, options, root_seed, o.first_run + i);
             learner.run(o.steps);
             out[i] = learner.result();
             if (on_done) {
               std::lock_guard<std::mutex> lock(mutex);
               on_done(static_cast<int>(i));
             }
           });
  return out;
}

/// Runs `learner` for `steps` transitions in chunks of `chunk`, adding each chunk to *progress
/// (if given); stops early when should_stop() says so. Returns whether all steps were run.
template <class Scalar>
bool run_in_chunks(Learner<Scalar>& learner, std::int64_t steps,
                   std::atomic<std::int64_t>* progress, const std::function<bool()>& should_stop,
                   std::int64_t chunk = 1 << 16) {
  std::int64_t done = 0;
  while (done < steps && !should_stop()) {
    const std::int64_t n = std::min(chunk, steps - done);
    learner.run(n);
    done += n;
    if (progress) progress->fetch_add(n);
  }
  return done == steps;
}

/// run_seeds in chunks of `chunk` steps, adding the steps done to *progress (if given) after
/// each chunk, for a progress indicator. Learner::run continues where it stopped, so the
/// results are bitwise those of run_seeds for every thread count.
/// `cancel` (optional): when it becomes true the runs stop at their next chunk (the results
/// are then incomplete: the caller discards them).
template <class Scalar>
std::vector<LearnResult<Scalar>> run_seeds_with_progress(
    const Simulator<Scalar>& sim, const LearnerOptions<Scalar>& options, std::uint64_t root_seed,
    int runs, std::int64_t steps, int threads, std::atomic<std::int64_t>* progress,
    std::int64_t chunk = 1 << 16, const std::atomic<bool>* cancel = nullptr) {
  RunSeedsOptions ro;
  ro.runs = runs;
  ro.steps = steps;
  ro.threads = threads;
  ro.validate();
  options.validate(sim);
  std::vector<LearnResult<Scalar>> out(static_cast<std::size_t>(runs));
  run_jobs(
      static_cast<std::size_t>(runs), threads,
      [&](std::size_t i, const std::function<bool()>& should_stop) {
        Learner<Scalar> learner(sim, options, root_seed, static_cast<std::uint64_t>(i));
        run_in_chunks(learner, steps, progress, should_stop, chunk);
        out[i] = learner.result();
      },
      [cancel] { return cancel && cancel->load(); });
  return out;
}

}  // namespace qdecomp::learn

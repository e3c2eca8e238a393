#pragma once
/// \file
/// Multi-seed runs: K independent runs of one learner, run r fully determined by
/// (root_seed, r) through its own derived streams (learn/learner.hpp), executed on T threads
/// (std::thread; runs handed out by an atomic counter) and returned in run order. The thread
/// count changes only the speed: the results are bitwise the same for every T.
#include <atomic>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "learn/learner.hpp"

namespace qdecomp {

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
  std::atomic<int> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex mutex;
  auto worker = [&] {
    for (;;) {
      if (failed.load()) return;
      const int i = next.fetch_add(1);
      if (i >= o.runs) return;
      try {
        Learner<Scalar> learner(sim, options, root_seed,
                                o.first_run + static_cast<std::uint64_t>(i));
        learner.run(o.steps);
        out[static_cast<std::size_t>(i)] = learner.result();
        if (on_done) {
          std::lock_guard<std::mutex> lock(mutex);
          on_done(i);
        }
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!error) error = std::current_exception();
        failed.store(true);
        return;
      }
    }
  };
  const int T = std::min(o.threads, o.runs);
  if (T == 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    pool.reserve(static_cast<std::size_t>(T));
    for (int t = 0; t < T; ++t) pool.emplace_back(worker);
    for (auto& th : pool) th.join();
  }
  if (error) std::rethrow_exception(error);
  return out;
}

}  // namespace qdecomp

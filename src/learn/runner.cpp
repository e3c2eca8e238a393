// Multi-seed runs and the job pool (learn/runner.hpp).
#include "qdecomp/learn/runner.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>

namespace qdecomp::learn {

void run_jobs(std::size_t count, int threads,
              const std::function<void(std::size_t, const std::function<bool()>&)>& job,
              const std::function<bool()>& stop) {
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex mutex;
  const std::function<bool()> should_stop = [&] { return failed.load() || (stop && stop()); };
  auto worker = [&] {
    for (;;) {
      if (should_stop()) return;
      const std::size_t i = next.fetch_add(1);
      if (i >= count) return;
      try {
        job(i, should_stop);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex);
        if (!error) error = std::current_exception();
        failed.store(true);
        return;
      }
    }
  };
  const int T = static_cast<int>(
      std::min<std::size_t>(static_cast<std::size_t>(std::max(threads, 1)), count));
  if (T <= 1) {
    worker();
  } else {
    std::vector<std::thread> pool;
    for (int t = 0; t < T; ++t) pool.emplace_back(worker);
    for (auto& th : pool) th.join();
  }
  if (error) std::rethrow_exception(error);
}

}  // namespace qdecomp::learn

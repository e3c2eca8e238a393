#include "qdecomp/solvers/parallel.hpp"

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/option_names.hpp"

namespace qdecomp {
namespace {

std::atomic<int> g_threads{1};
thread_local bool t_serial_loops = false;

/// Worker threads that run one block each of the current loop, then wait for the next.
class Pool {
 public:
  ~Pool() {
    {
      std::lock_guard<std::mutex> lock(m_);
      stop_ = true;
      ++generation_;
    }
    wake_.notify_all();
    for (auto& t : workers_) t.join();
  }

  int run(std::int64_t n, int blocks,
          const std::function<void(std::int64_t, std::int64_t, int)>& f) {
    // One loop at a time: a loop started while another runs (solves side by side on threads
    // of their own, all_references) runs on its caller's thread alone, which gives the same
    // results (the blocks never change them).
    std::unique_lock<std::mutex> serial(run_mutex_, std::try_to_lock);
    if (!serial.owns_lock()) {
      f(0, n, 0);
      return 1;
    }
    while (static_cast<int>(workers_.size()) < blocks - 1) {
      const int index = static_cast<int>(workers_.size()) + 1;
      workers_.emplace_back([this, index] { work(index); });
    }
    failed_.assign(static_cast<std::size_t>(blocks), nullptr);
    {
      std::lock_guard<std::mutex> lock(m_);
      job_ = &f;
      n_ = n;
      blocks_ = blocks;
      pending_ = blocks - 1;
      ++generation_;
    }
    wake_.notify_all();
    block(0);
    std::unique_lock<std::mutex> lock(m_);
    done_.wait(lock, [this] { return pending_ == 0; });
    job_ = nullptr;
    for (const auto& e : failed_)
      if (e) std::rethrow_exception(e);
    return blocks;
  }

 private:
  void block(int b) {
    const std::int64_t begin = n_ * b / blocks_, end = n_ * (b + 1) / blocks_;
    try {
      (*job_)(begin, end, b);
    } catch (...) {
      failed_[static_cast<std::size_t>(b)] = std::current_exception();
    }
  }
  void work(int index) {
    std::uint64_t seen = 0;
    for (;;) {
      {
        std::unique_lock<std::mutex> lock(m_);
        wake_.wait(lock, [&] { return generation_ != seen; });
        seen = generation_;
        if (stop_) return;
        if (index >= blocks_) continue;  // this loop has fewer blocks
      }
      block(index);
      {
        std::lock_guard<std::mutex> lock(m_);
        if (--pending_ == 0) done_.notify_one();
      }
    }
  }

  std::mutex run_mutex_, m_;
  std::condition_variable wake_, done_;
  std::vector<std::thread> workers_;
  const std::function<void(std::int64_t, std::int64_t, int)>* job_ = nullptr;
  std::int64_t n_ = 0;
  int blocks_ = 0, pending_ = 0;
  std::uint64_t generation_ = 0;
  bool stop_ = false;
  std::vector<std::exception_ptr> failed_;
};

Pool& pool() {
  static Pool p;
  return p;
}

}  // namespace

void set_solver_threads(int threads) {
  if (threads < 1 || threads > 1024)
    throw InputError(option_names().threads + ": " + std::to_string(threads) +
                     " (must be in [1, 1024])");
  g_threads = threads;
}

int solver_threads() {
  return g_threads.load();
}

namespace detail {

SerialLoopsHere::SerialLoopsHere() : previous_(t_serial_loops) {
  t_serial_loops = true;
}
SerialLoopsHere::~SerialLoopsHere() {
  t_serial_loops = previous_;
}

int parallel_blocks(std::int64_t n, std::int64_t min_block,
                    const std::function<void(std::int64_t, std::int64_t, int)>& f) {
  const auto blocks = static_cast<int>(
      std::clamp<std::int64_t>(n / std::max<std::int64_t>(min_block, 1), 1, solver_threads()));
  if (blocks <= 1 || t_serial_loops) {
    f(0, n, 0);
    return 1;
  }
  return pool().run(n, blocks, f);
}

}  // namespace detail
}  // namespace qdecomp

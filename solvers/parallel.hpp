#pragma once
/// \file
/// Threads for the solvers' elementwise loops (the Jacobi Bellman sweep, Q from V, the Jacobi
/// policy-evaluation sweep, the certificates' per-state residual passes), set once by
/// the CLI's `--threads N` (1 by default). Results never depend on the thread count, bitwise:
/// a loop is split into contiguous blocks, each entry is computed by exactly one thread with
/// the same operations as in the serial loop, and the only reductions are min and max, which
/// are exact whatever the order (tested: tests/solvers/parallel_test.cpp and `solve --threads`
/// on the CLI, byte-identical outputs). The worker threads are started once and wait between
/// loops (starting threads for every sweep cost a third of a 4 ms sweep).
#include <cstdint>
#include <functional>

namespace qdecomp {

/// The number of threads of the solvers' loops, in [1, 1024] (InputError otherwise).
void set_solver_threads(int threads);
int solver_threads();

namespace detail {

/// Runs f(begin, end, block) over [0, n) in up to solver_threads() contiguous blocks of at least
/// min_block entries (block 0 on the calling thread; block b is [n b / B, n (b + 1) / B) for B
/// blocks), or f(0, n, 0) alone. Returns B. An exception of any block is rethrown after every
/// block has finished. Not reentrant: f must not call parallel_blocks.
int parallel_blocks(std::int64_t n, std::int64_t min_block,
                    const std::function<void(std::int64_t, std::int64_t, int)>& f);

/// While alive, parallel_blocks on this thread runs every loop on this thread alone (one
/// block): for threads that each run a whole solve side by side (all_references), where the
/// pool's workers would only oversubscribe the cores. Results are the same either way.
class SerialLoopsHere {
 public:
  SerialLoopsHere();
  ~SerialLoopsHere();
  SerialLoopsHere(const SerialLoopsHere&) = delete;
  SerialLoopsHere& operator=(const SerialLoopsHere&) = delete;

 private:
  bool previous_;
};

}  // namespace detail
}  // namespace qdecomp

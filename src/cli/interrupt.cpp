#include "qdecomp/cli/interrupt.hpp"

#include <atomic>
#include <csignal>

#include "qdecomp/mdp/atomic_file.hpp"

namespace qdecomp::cli {
namespace {

std::atomic<bool> g_interrupted{false};

extern "C" void on_interrupt(int) {
  g_interrupted.store(true);
  // a second Ctrl-C kills at once (removing the temporary files of unfinished writes)
  std::signal(SIGINT, remove_temporaries_and_die);
  std::signal(SIGTERM, remove_temporaries_and_die);
}

}  // namespace

void catch_interrupts() {
  g_interrupted.store(false);
  std::signal(SIGINT, on_interrupt);
  std::signal(SIGTERM, on_interrupt);
}

void release_interrupts() {
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
}

bool interrupt_requested() {
  return g_interrupted.load();
}

}  // namespace qdecomp::cli

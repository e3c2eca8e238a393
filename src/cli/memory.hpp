#pragma once
/// \file
/// Memory estimates checked before the work that would need the memory (docs/cli.md,
/// --memory-limit): a command whose estimate exceeds --memory-limit (default
/// kDefaultMemoryLimitGiB, for the 24 GB machines this project runs on) is refused with exit 2,
/// naming the estimate and its parts, instead of running for a minute and then failing (or
/// swapping). The estimates are deliberately generous upper bounds of the solvers' and learners'
/// largest allocations (bench/ measures the real peaks: docs/performance.md); they are a guard
/// against absurd inputs, not a forecast.
#include <CLI/CLI.hpp>

#include <cstdint>
#include <string>

#include "qdecomp/learn/learner.hpp"
#include "qdecomp/learn/simulator.hpp"
#include "qdecomp/mdp/decomposed_mdp.hpp"

namespace qdecomp::cli {

inline constexpr double kDefaultMemoryLimitGiB = 16;

/// One estimate: bytes and the sizes it was computed from (for the message).
struct MemoryEstimate {
  double bytes = 0;
  std::string detail;
};

/// `solve`: the exact model, its double conversion (unless exact), and the solvers' per-pair,
/// per-transition and per-component arrays for `what` (optimal, selfish, all, evaluate).
MemoryEstimate estimate_solve(const DecomposedMdp<Rational>& m, bool exact,
                              const std::string& what);
/// The same for a double model read without its exact one (read_model_file_double).
MemoryEstimate estimate_solve(const DecomposedMdp<double>& m, const std::string& what);
/// `learn` / `trace`: the model, `runs` learners' tables (T tables of states x actions) kept
/// until the summary, and the references.
MemoryEstimate estimate_learn(const DecomposedMdp<Rational>& m, int tables, std::int64_t runs);
/// `generate random`: the exact model being built and its text.
MemoryEstimate estimate_generate(std::int64_t states, std::int64_t actions, std::int64_t successors,
                                 std::int64_t components);

/// The time `runs` learners of `steps` steps each take on `threads` threads, from a probe: the
/// first min(steps, 2^16) steps of run 0 of `options` on `sim`, timed. When it is over 10
/// minutes, a note on stderr says so before the work starts (the command runs on: the counts
/// are within its documented range; Ctrl-C stops it). Returns the estimate in seconds.
double note_learning_time(const std::string& command, const learn::Simulator<double>& sim,
                          const learn::LearnerOptions<double>& options, std::int64_t steps,
                          std::int64_t runs, int threads);

/// Throws an InputError naming `command`, the estimate and the limit if bytes > limit.
void check_memory(const std::string& command, const MemoryEstimate& e, double limit_gib);

/// Adds --memory-limit GIB (a positive number, default kDefaultMemoryLimitGiB) to a command.
void add_memory_limit_option(CLI::App* cmd, double& limit_gib);

}  // namespace qdecomp::cli

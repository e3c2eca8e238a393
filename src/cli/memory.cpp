#include "qdecomp/cli/memory.hpp"

#include <algorithm>

#include <iostream>

#include <chrono>

#include <fmt/format.h>

#include <cmath>

#include "qdecomp/mdp/error.hpp"

namespace qdecomp::cli {

using learn::Learner;
using learn::LearnerOptions;
using learn::Simulator;

namespace {

// Bytes per number: a small GMP rational (two mpz_t with one limb each, plus malloc overhead)
// and a double.
constexpr double kRationalBytes = 96, kDoubleBytes = 8;

struct Sizes {
  double states, pairs, entries, components;
};

template <class Scalar>
Sizes sizes(const DecomposedMdp<Scalar>& m) {
  return {static_cast<double>(m.num_states()), static_cast<double>(m.num_pairs()),
          static_cast<double>(m.num_entries()), static_cast<double>(m.num_components())};
}

std::string describe(const Sizes& z) {
  return fmt::format(
      "{:.0f} states, {:.0f} state-action pairs, {:.0f} transitions, {:.0f} "
      "components",
      z.states, z.pairs, z.entries, z.components);
}

/// The model itself in one scalar type: numbers, next states, row offsets.
double model_bytes(const Sizes& z, double number) {
  return z.entries * (4 + number * (1 + z.components)) + z.pairs * 9 + z.states * 64;
}

}  // namespace

namespace {
/// The solvers' working memory, beyond the model(s).
double solve_work_bytes(const Sizes& z, bool exact, const std::string& what) {
  const double number = exact ? kRationalBytes : kDoubleBytes;
  double b = 0;
  // per reward column solved (total, and each component for selfish / Q*_j): Q, its error,
  // long-double Q, error, tied sets; per pair and column
  const double columns = what == "optimal"    ? 2 + z.components
                         : what == "evaluate" ? 1 + z.components
                                              : 3 + 2 * z.components;
  b += z.pairs * columns * (exact ? 3 * number : 48);
  b += z.entries * (exact ? 0 : 16);          // reward columns and the policy chain
  b += z.components * z.components * number;  // the component weight matrix
  b += z.states * columns * 64;
  return b;
}
}  // namespace

MemoryEstimate estimate_solve(const DecomposedMdp<Rational>& m, bool exact,
                              const std::string& what) {
  const Sizes z = sizes(m);
  double b = model_bytes(z, kRationalBytes);  // the exact model is always read
  if (!exact) b += model_bytes(z, kDoubleBytes);
  b += solve_work_bytes(z, exact, what);
  return {b, describe(z) + (exact ? ", exact arithmetic" : ", double")};
}

MemoryEstimate estimate_solve(const DecomposedMdp<double>& m, const std::string& what) {
  const Sizes z = sizes(m);
  const double b = model_bytes(z, kDoubleBytes) + solve_work_bytes(z, false, what);
  return {b, describe(z) + ", double"};
}

MemoryEstimate estimate_learn(const DecomposedMdp<Rational>& m, int tables, std::int64_t runs) {
  const Sizes z = sizes(m);
  double b = model_bytes(z, kRationalBytes) + model_bytes(z, kDoubleBytes);
  b += static_cast<double>(runs) * z.pairs * (8.0 * tables + 16);  // tables and visit counts
  b += z.pairs * (3 + 2 * z.components) * 48;                      // the references
  return {b, describe(z) + fmt::format(", {} table(s) x {} run(s)", tables, runs)};
}

MemoryEstimate estimate_generate(std::int64_t states, std::int64_t actions, std::int64_t successors,
                                 std::int64_t components) {
  const double pairs = static_cast<double>(states) * static_cast<double>(actions);
  const Sizes z{static_cast<double>(states), pairs, pairs * static_cast<double>(successors),
                static_cast<double>(components)};
  // the model, the builder's pending copy, and the text (about 8 bytes per number)
  const double b = 2 * model_bytes(z, kRationalBytes) + z.entries * (1 + z.components) * 8;
  return {b, describe(z)};
}

double note_learning_time(const std::string& command, const Simulator<double>& sim,
                          const LearnerOptions<double>& options, std::int64_t steps,
                          std::int64_t runs, int threads) {
  const std::int64_t probe = std::min<std::int64_t>(steps, 1 << 16);
  Learner<double> learner(sim, options, 0, 0);
  const auto start = std::chrono::steady_clock::now();
  learner.run(probe);
  const double secs = std::max(
      1e-6, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  const double rate = static_cast<double>(probe) / secs;  // steps per second, one thread
  const double parallel =
      static_cast<double>(std::max<std::int64_t>(1, std::min<std::int64_t>(threads, runs)));
  const double total = static_cast<double>(steps) * static_cast<double>(runs) / (rate * parallel);
  if (total > 600)
    std::cerr << fmt::format(
        "note: {}: about {:.3g} hours ({} steps x {} run(s) at about {:.3g} steps/s per thread, "
        "measured on the first {} steps, {} thread(s)); Ctrl-C stops it\n",
        command, total / 3600, steps, runs, rate, probe, static_cast<int>(parallel));
  return total;
}

void check_memory(const std::string& command, const MemoryEstimate& e, double limit_gib) {
  const double limit = limit_gib * 1073741824.0;
  if (!(e.bytes <= limit))
    throw InputError(fmt::format(
        "{}: needs an estimated {:.3g} GiB ({}), above --memory-limit {:.3g} GiB: use a smaller "
        "model, or raise --memory-limit if this machine has the memory",
        command, e.bytes / 1073741824.0, e.detail, limit_gib));
}

void add_memory_limit_option(CLI::App* cmd, double& limit_gib) {
  cmd->add_option("--memory-limit", limit_gib,
                  "refuse work estimated to need more than this many GiB (docs/cli.md)")
      ->check([](const std::string& t) -> std::string {
        try {
          std::size_t pos = 0;
          const double v = std::stod(t, &pos);
          if (pos != t.size() || !(v > 0) || !std::isfinite(v))
            return "must be a positive number of GiB, got '" + t + "'";
        } catch (...) {
          return "must be a positive number of GiB, got '" + t + "'";
        }
        return {};
      })
      ->capture_default_str();
}

}  // namespace qdecomp::cli

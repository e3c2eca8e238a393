// qdecomp trace (docs/trace-format.md): every step of one learner run, for other
// implementations to diff against; exact rationals with --exact.
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>

#include "qdecomp/cli/commands.hpp"
#include "qdecomp/cli/learn_common.hpp"
#include "qdecomp/cli/options.hpp"
#include "qdecomp/cli/output.hpp"
#include "qdecomp/cli/stream_sink.hpp"
#include "qdecomp/learn/learner.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/oracle/trace_write.hpp"

namespace qdecomp::cli {

using learn::kMaxSteps;
using learn::Learner;
using learn::learner_options;
using learn::LearnerOptions;
using learn::parse_method;
using learn::parse_seed;
using learn::set_start_states;
using learn::Simulator;
using learn::StepRecord;

namespace {

struct TraceArgs {
  LearnArgs common;
  std::string seed;
  bool exact = false;
  bool force = false;
  std::string output;
  std::int64_t snapshot_every = 0;  ///< full tables after every this many steps; 0: none
};

constexpr double kTraceLimitBytes = 10e9;  // 10 GB without --force

template <class Scalar>
int run_trace(const TraceArgs& args, const DecomposedMdp<Rational>& exact,
              const std::string& label) {
  LearnerOptions<Scalar> o;
  try {
    o = learner_options<Scalar>(args.common);
  } catch (const InputError& e) {
    if constexpr (ScalarTraits<Scalar>::is_exact)
      throw InputError(std::string(e.what()) +
                       " (--exact needs rational schedules: constant:V, linear:..., or "
                       "visit-count:C:1)");
    throw;
  }
  const DecomposedMdp<Scalar> mdp = [&] {
    if constexpr (ScalarTraits<Scalar>::is_exact)
      return exact;
    else
      return exact.template convert<double>();
  }();
  set_start_states(o, args.common, mdp);
  Simulator<Scalar> sim(mdp);
  o.validate(sim);
  const std::uint64_t seed = parse_seed(args.seed);
  const std::int64_t N = args.common.steps;

  // Size estimate: the mean length of the first min(N, 1000) lines, times N.
  {
    Learner<Scalar> probe(sim, o, seed, 0);
    std::string buf;
    const std::int64_t n = std::min<std::int64_t>(N, 1000);
    probe.run(n, [&](const StepRecord<Scalar>& r) { oracle::append_trace_line(buf, r); });
    const double per_line = static_cast<double>(buf.size()) / static_cast<double>(n);
    double estimate = per_line * static_cast<double>(N);
    if (args.snapshot_every > 0) {  // the probe's tables, formatted, times the snapshots
      std::string snap;
      oracle::append_trace_snapshot(snap, mdp, probe.num_tables(), N,
                                    [&](int t, int s, int a) { return probe.Q(t, s, a); });
      estimate += static_cast<double>(snap.size()) * static_cast<double>(N / args.snapshot_every);
    }
    if (!args.force) {
      const std::string what =
          fmt::format("{} lines x {:.0f} bytes (mean of the first {}) = {:.3g} bytes", N, per_line,
                      n, estimate);
      if (estimate > kTraceLimitBytes)
        throw InputError("trace: estimated size " + what +
                         " exceeds the 10 GB limit; use fewer --steps, or --force");
      if (!args.output.empty() && args.output != "-") {
        namespace fs = std::filesystem;
        const fs::path target(args.output);
        const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
        std::error_code ec;
        const auto sp = fs::space(dir, ec);
        if (ec)
          throw InputError("-o: cannot determine the free space of " + dir.string() + ": " +
                           ec.message());
        if (estimate > static_cast<double>(sp.available))
          throw InputError(fmt::format(
              "trace: estimated size {} exceeds the free space of {} ({} bytes); use fewer "
              "--steps, another -o directory, or --force",
              what, dir.string(), sp.available));
      }
    }
  }

  StreamSink out(args.output);
  out << oracle::learner_trace_header(o, mdp, seed, label, N, args.snapshot_every).text();

  Learner<Scalar> learner(sim, o, seed, 0);
  std::string buf;  // one line at a time; the sink buffers
  const auto observe = [&](const StepRecord<Scalar>& r) {
    buf.clear();
    oracle::append_trace_line(buf, r);
    out << buf;
  };
  // in blocks of snapshot_every steps (one run continued is the same run: learner.hpp), each
  // followed by the full tables (docs/trace-format.md, "Snapshots")
  const std::int64_t block = args.snapshot_every > 0 ? args.snapshot_every : N;
  for (std::int64_t done = 0; done < N;) {
    const std::int64_t n = std::min(block, N - done);
    learner.run(n, observe);
    done += n;
    if (args.snapshot_every > 0 && n == block) {
      buf.clear();
      oracle::append_trace_snapshot(buf, mdp, learner.num_tables(), done,
                                    [&](int t, int s, int a) { return learner.Q(t, s, a); });
      out << buf;
    }
  }
  out.commit();
  return 0;
}

int trace(const TraceArgs& a) {
  refuse_overlapping_files({{"MODEL", a.common.model}}, {{"-o", a.output}});
  if (!(a.common.steps >= 1))
    throw InputError("--steps: " + std::to_string(a.common.steps) + " must be >= 1");
  parse_method(a.common.method);
  std::string label;
  const auto exact = load_learn_model(a.common, &label);
  check_memory("trace", estimate_learn(exact, exact.num_components(), 1),
               a.common.memory_limit_gib);
  if (a.exact) return run_trace<Rational>(a, exact, label);
  return run_trace<double>(a, exact, label);
}

}  // namespace

void add_trace_command(CLI::App& app, Runner& run) {
  auto a = std::make_shared<TraceArgs>();
  auto* cmd = app.add_subcommand(
      "trace",
      "Write every step of one learner run (s, a, r_j, s', a', Q before/after per table, alpha, "
      "flags) in the golden-trace format of docs/trace-format.md; --exact in rationals");
  add_learn_args(cmd, a->common, "visit-count:1:1", "glie:100");
  cmd->add_option("--steps", a->common.steps, "number of steps (>= 1)")
      ->transform(decimal_integer(1, kMaxSteps))
      ->required();
  cmd->add_option("--seed", a->seed, "root seed, 0 .. 2^64-1 (run 0 of it)")->required();
  cmd->add_flag("--exact", a->exact,
                "exact rational learner (rational model and schedules: constant, linear, or "
                "visit-count with omega = 1)");
  cmd->add_flag("--force", a->force,
                "write even if the estimated size exceeds 10 GB or the free "
                "disk space");
  cmd->add_option("-o,--output", a->output, "write to FILE (atomically) instead of stdout");
  cmd->add_option("--snapshot-every", a->snapshot_every,
                  "after every N steps, also write each table in full (docs/trace-format.md, "
                  "\"Snapshots\"); 0: never")
      ->transform(decimal_integer(0, kMaxSteps))
      ->capture_default_str();
  cmd->callback([&run, a] { run = [a] { return trace(*a); }; });
}

}  // namespace qdecomp::cli

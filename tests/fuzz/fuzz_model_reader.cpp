// libFuzzer target for the model and policy readers (see README.md for the build command).
// Bytes go to read_model (or to read_policy, against a fixed model, when they start with
// "qdecomp-policy"). The only accepted failure is InputError; any other exception, crash,
// sanitizer report or hang is a bug. Accepted inputs are also checked for the canonical-form
// contract: writing, reading back and writing again gives the same bytes. Model inputs also go,
// through a file, to the double reader (read_model_file_double, any of its three paths), which
// must give the exact reader's error message or its model converted to double, bitwise.
#include <unistd.h>

#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include "qdecomp/mdp/model_io.hpp"

namespace {

const qdecomp::DecomposedMdp<qdecomp::Rational>& policy_model() {
  static const auto m = [] {
    std::istringstream in(
        "qdecomp-model 1\ngamma 1\nstates 3 start middle goal\nactions 2 step stay\n"
        "components 1 r\nterminal 2\nunavailable 1 1\n"
        "t 0 0 1 1 0\nt 0 1 0 1/2 0\nt 0 1 2 1/2 1\nt 1 0 2 1 1\n");
    return qdecomp::read_model(in, "policy_model");
  }();
  return m;
}

[[noreturn]] void bug(const char* what) {
  std::fprintf(stderr, "fuzz_model_reader: %s\n", what);
  std::abort();
}

/// Every field of the two double models, numbers bitwise.
bool identical(const qdecomp::DecomposedMdp<double>& a, const qdecomp::DecomposedMdp<double>& b) {
  auto same = [](double x, double y) {
    return std::bit_cast<std::uint64_t>(x) == std::bit_cast<std::uint64_t>(y);
  };
  if (a.num_states() != b.num_states() || a.num_actions() != b.num_actions() ||
      a.component_names() != b.component_names() || a.action_names() != b.action_names() ||
      a.state_names() != b.state_names() || a.name() != b.name() || !same(a.gamma(), b.gamma()) ||
      a.representation_error() != b.representation_error() || a.num_entries() != b.num_entries())
    return false;
  for (int s = 0; s < a.num_states(); ++s) {
    if (a.is_terminal(s) != b.is_terminal(s)) return false;
    for (int x = 0; x < a.num_actions(); ++x)
      if (a.declared_unavailable(s, x) != b.declared_unavailable(s, x)) return false;
  }
  for (std::int64_t p = 0; p <= a.num_pairs(); ++p)
    if (a.row_offsets()[p] != b.row_offsets()[p]) return false;
  for (std::int64_t e = 0; e < a.num_entries(); ++e) {
    if (a.next_state(e) != b.next_state(e) || !same(a.probability(e), b.probability(e)))
      return false;
    for (int j = 0; j < a.num_components(); ++j)
      if (!same(a.reward(e, j), b.reward(e, j))) return false;
  }
  return true;
}

/// The double reader against the exact reader on the same file.
void check_double_reader(const std::string& bytes) {
  static const std::string path = [] {  // removed at exit
    std::atexit([] {
      std::remove(("/tmp/fuzz_model_reader_" + std::to_string(::getpid()) + ".qdm").c_str());
    });
    return "/tmp/fuzz_model_reader_" + std::to_string(::getpid()) + ".qdm";
  }();
  std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
  std::optional<qdecomp::DecomposedMdp<double>> exact, quick;
  std::string exact_error, quick_error;
  try {
    exact = qdecomp::read_model_file(path).convert<double>();
  } catch (const qdecomp::InputError& e) {
    exact_error = e.what();
  }
  try {
    quick = qdecomp::read_model_file_double(path);
  } catch (const qdecomp::InputError& e) {
    quick_error = e.what();
  }
  if (exact_error != quick_error) bug("the double reader's error differs from the exact reader's");
  if (exact.has_value() != quick.has_value()) bug("the double reader accepts differently");
  if (exact && !identical(*exact, *quick)) bug("the double reader's model differs");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  const bool policy = bytes.rfind("qdecomp-policy", 0) == 0;
  try {
    std::istringstream in(bytes);
    if (policy) {
      const auto& m = policy_model();
      const auto p = qdecomp::read_policy(in, "fuzz", m);
      std::ostringstream once, twice;
      qdecomp::write_policy(once, m, p);
      std::istringstream back(once.str());
      qdecomp::write_policy(twice, m, qdecomp::read_policy(back, "fuzz-rewrite", m));
      if (once.str() != twice.str()) bug("policy rewrite is not canonical");
      return 0;
    }
    check_double_reader(bytes);
    const auto m = qdecomp::read_model(in, "fuzz");
    std::ostringstream once, twice;
    try {
      qdecomp::write_model(once, m);
    } catch (const qdecomp::InputError&) {
      bug("a model that was read cannot be written");
    }
    std::istringstream back(once.str());
    qdecomp::write_model(twice, qdecomp::read_model(back, "fuzz-rewrite"));
    if (once.str() != twice.str()) bug("model rewrite is not canonical");
  } catch (const qdecomp::InputError&) {
    // rejected input: the expected outcome for almost all inputs
  }
  return 0;
}

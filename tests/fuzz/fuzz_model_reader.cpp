// libFuzzer target for the model and policy readers (see README.md for the build command).
// Bytes go to read_model (or to read_policy, against a fixed model, when they start with
// "qdecomp-policy"). The only accepted failure is InputError; any other exception, crash,
// sanitizer report or hang is a bug. Accepted inputs are also checked for the canonical-form
// contract: writing, reading back and writing again gives the same bytes.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>

#include "mdp/model_io.hpp"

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

// libFuzzer target for the learned-tables readers of `qdecomp check` (src/oracle/check.hpp,
// src/oracle/npy.hpp, src/oracle/trace_check.hpp): bytes go to check_trace when they start
// with "qdecomp-trace", to read_npy when they start with the .npy magic, otherwise to
// read_tables_csv, against a fixed model (examples/illusion.qdm's), and accepted
// tables are judged by check_tables. The only accepted failure is InputError; any other
// exception, crash, sanitizer report or hang is a bug.
#include <cstdint>
#include <sstream>
#include <string>

#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/oracle/check.hpp"
#include "qdecomp/oracle/npy.hpp"
#include "qdecomp/oracle/trace_check.hpp"

namespace {

const qdecomp::DecomposedMdp<qdecomp::Rational>& exact_model() {
  static const auto m = [] {
    std::istringstream in(
        "qdecomp-model 1\ngamma 1/2\nstates 2 s0 T\nactions 2 stay leave\n"
        "components 2 first second\nterminal 1\nt 0 0 0 1 1 0\nt 0 1 1 1 0 3\n");
    return qdecomp::read_model(in, "illusion");
  }();
  return m;
}

const qdecomp::DecomposedMdp<double>& model() {
  static const auto m = exact_model().convert<double>();
  return m;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 1 << 16) return 0;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  try {
    if (bytes.rfind("qdecomp-trace", 0) == 0) {  // the trace replay of check-trace
      (void)qdecomp::oracle::check_trace(exact_model(), bytes, "fuzz.trace");
      return 0;
    }
    if (bytes.rfind("PK\x03\x04", 0) == 0) {  // .npz: every member through read_npy
      for (const auto& [name, member] : qdecomp::oracle::read_npz(bytes, "fuzz.npz"))
        (void)qdecomp::oracle::read_npy(member, name);
      return 0;
    }
    if (bytes.rfind("\x93NUMPY", 0) == 0) {  // the .npy reader, then the tables of its array
      auto a = qdecomp::oracle::read_npy(bytes, "fuzz.npy");
      const auto t = qdecomp::oracle::tables_from_arrays(a.shape, std::move(a.data), nullptr,
                                                         nullptr, model(), "fuzz.npy");
      if (t.runs <= 64) (void)qdecomp::oracle::check_tables(model(), t, {});
      return 0;
    }
    const auto t = qdecomp::oracle::read_tables_csv(bytes, "fuzz.csv", model());
    if (t.runs <= 64) (void)qdecomp::oracle::check_tables(model(), t, {});
  } catch (const qdecomp::InputError&) {
  }
  return 0;
}

// libFuzzer target for the readers of other tools' formats (src/mdp/interchange.hpp): the bytes
// are a DRN file, or, when they hold a line "=====", a PRISM model whose parts, separated by
// such lines, are its .tra, .trew, .lab and .srew (the last two optional; written to a
// per-process temporary folder, emptied first). A model
// that is accepted is written back as DRN and read again, which must succeed with the same
// sizes. The only accepted failure is InputError; any other exception, crash, sanitizer report
// or hang is a bug.
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "qdecomp/mdp/interchange.hpp"

namespace {

void round_trip(const qdecomp::DecomposedMdp<qdecomp::Rational>& m) {
  std::ostringstream out;
  try {
    qdecomp::write_drn(out, m);
  } catch (const qdecomp::InputError&) {
    return;  // a name DRN cannot hold (said so)
  }
  std::istringstream in(out.str());
  const auto back = qdecomp::read_drn(in, "round-trip.drn");
  if (back.num_states() != m.num_states() || back.num_components() != m.num_components())
    __builtin_trap();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 1 << 16) return 0;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  qdecomp::InterchangeReadOptions o;
  o.gamma = qdecomp::Rational(1, 2);  // when the file has none
  try {
    const auto cut = bytes.find("\n=====\n");
    if (cut == std::string::npos) {
      std::istringstream in(bytes);
      round_trip(qdecomp::read_drn(in, "fuzz.drn", o));
      return 0;
    }
    static const std::filesystem::path dir = std::filesystem::temp_directory_path() /
                                             ("qdecomp_fuzz_prism_" + std::to_string(::getpid()));
    std::filesystem::remove_all(dir);  // no file of an earlier input may be read with this one
    std::filesystem::create_directories(dir);
    const char* names[] = {"m.tra", "m.trew", "m.lab", "m.srew"};
    std::size_t from = 0;
    for (int k = 0; k < 4 && from <= bytes.size(); ++k) {
      const auto to = bytes.find("\n=====\n", from);
      std::ofstream(dir / names[k], std::ios::binary)
          << bytes.substr(from, to == std::string::npos ? std::string::npos : to - from);
      if (to == std::string::npos) break;
      from = to + 7;
    }
    round_trip(qdecomp::read_prism((dir / "m.tra").string(), o));
  } catch (const qdecomp::InputError&) {
  }
  return 0;
}

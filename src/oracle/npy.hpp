#pragma once
/// \file
/// numpy's `.npy` format, read (for `qdecomp check --tables FILE.npy`): magic "\x93NUMPY",
/// version 1.0, 2.0 or 3.0, a little-endian header length (2 bytes, or 4 from version 2.0), a
/// header that is a Python dict literal with 'descr', 'fortran_order' and 'shape', then the
/// data (https://numpy.org/doc/stable/reference/generated/numpy.lib.format.html). Read here:
/// C order, little-endian or native-endian ('<' or '|' or '=') float64, float32, int64 or
/// int32, any shape; converted to double. Anything else is refused with an InputError naming
/// the file and what is wrong (byte offset or header field).
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace qdecomp::oracle {

struct NpyArray {
  std::vector<std::int64_t> shape;
  std::vector<double> data;  ///< C order
};

NpyArray read_npy(const std::string& bytes, const std::string& source);

/// The members of an uncompressed `.npz` (a zip of `.npy` files, as `numpy.savez` writes it:
/// stored entries, sizes in the local headers or their zip64 extra field), by name ("a.npy").
/// Compressed members (`numpy.savez_compressed`), data descriptors, a member whose data does not
/// match its CRC-32 and a name given twice are refused, naming the member.
std::vector<std::pair<std::string, std::string>> read_npz(const std::string& bytes,
                                                          const std::string& source);

}  // namespace qdecomp::oracle

#pragma once
/// \file
/// Writing output files atomically: the content goes to a temporary file in the same directory
/// (so the rename cannot cross file systems), is flushed and fsync'ed, and is then renamed over
/// the target. A reader never sees a half-written file, and an interrupted run leaves either
/// the old file or none. Errors are InputError naming the path and the system error.
#include <string>
#include <string_view>

namespace qdecomp {

void write_file_atomically(const std::string& path, std::string_view content);

}  // namespace qdecomp

#pragma once
/// \file
/// The one reader of text lines of every input qdecomp reads (.qdm models, the PRISM and DRN
/// interchange files, learned tables, policies, traces): a line ends at '\n', and a '\r' just
/// before it belongs to the line end, so a file with CRLF line ends reads exactly as the same
/// file with LF ones (a '\r' anywhere else is a byte of the line, for the format to judge).
/// A line longer than `max_bytes` is refused, naming SOURCE:LINE; so is a read error.
///
/// The files qdecomp writes and later checks byte for byte (run files, shard manifests) are not
/// read through it: their checksums cover the bytes, so CRLF there says the file was altered
/// (experiments/run_file.hpp).
#include <climits>
#include <cstddef>
#include <istream>
#include <string>
#include <utility>

#include "qdecomp/mdp/error.hpp"

namespace qdecomp {

class LineReader {
 public:
  /// `source` names the input in messages ("model.qdm", "tables.csv", "<stdin>").
  LineReader(std::istream& in, std::string source, std::size_t max_bytes)
      : in_(in), source_(std::move(source)), max_bytes_(max_bytes) {}

  /// The next line, without its line end ("\n" or "\r\n"); false at the end of the input.
  bool next(std::string& line) {
    // std::getline reads the whole line before its length is checked: the callers read
    // regular files (or a stream they bounded), so an endless line never reaches here
    if (!std::getline(in_, line)) {
      if (in_.bad()) throw error(line_ + 1, "read error");
      return false;
    }
    if (line_ == INT_MAX) throw error(line_, "too many lines");
    ++line_;
    if (!line.empty() && line.back() == '\r') {
      line.pop_back();
      crlf_ = true;
    }
    if (line.size() > max_bytes_)
      throw error(line_, "line longer than " + std::to_string(max_bytes_) +
                             " bytes (the limit of the format)");
    return true;
  }

  /// The number of the line last returned by next (1 for the first; 0 before it).
  int line_number() const { return line_; }
  /// Some line returned so far ended in CRLF.
  bool crlf_seen() const { return crlf_; }
  const std::string& source() const { return source_; }
  /// An InputError "SOURCE:LINE: message".
  InputError error(int line, const std::string& message) const {
    return InputError(source_ + ":" + std::to_string(line < 1 ? 1 : line) + ": " + message);
  }

 private:
  std::istream& in_;
  std::string source_;
  std::size_t max_bytes_;
  int line_ = 0;
  bool crlf_ = false;
};

}  // namespace qdecomp

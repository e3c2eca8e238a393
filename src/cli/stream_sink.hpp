#pragma once
/// \file
/// A buffered output stream for large results (solve's CSV and JSON): text is appended to a
/// 1 MiB buffer that is flushed to an AtomicFile (published by commit()) or to stdout, so that
/// no copy of the whole output is ever held in memory. Numbers are formatted with
/// std::to_chars (shortest round-trip for doubles), without locale or allocation.
#include <charconv>
#include <memory>
#include <string>
#include <string_view>

#include "qdecomp/mdp/atomic_file.hpp"

namespace qdecomp::cli {

class StreamSink {
 public:
  /// Writes to `path` atomically, or to stdout when path is empty or "-".
  explicit StreamSink(const std::string& path);
  StreamSink(const StreamSink&) = delete;
  StreamSink& operator=(const StreamSink&) = delete;

  StreamSink& operator<<(std::string_view s) {
    buffer_.append(s);
    if (buffer_.size() >= kFlushAt) flush();
    return *this;
  }
  StreamSink& operator<<(char c) {
    buffer_.push_back(c);
    return *this;
  }
  /// The shortest decimal that reads back as x (std::to_chars); finite x only (JSON has no
  /// infinities: callers print null or a string for those).
  void put_double(double x) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, x);
    buffer_.append(buf, r.ptr);
  }
  void put_int(long long x) {
    char buf[24];
    const auto r = std::to_chars(buf, buf + sizeof buf, x);
    buffer_.append(buf, r.ptr);
  }
  /// Flushes the buffer and publishes the file (no-op for stdout beyond the flush).
  void commit();

 private:
  static constexpr std::size_t kFlushAt = std::size_t{1} << 20;
  void flush();
  std::unique_ptr<AtomicFile> file_;  ///< null: stdout
  std::string buffer_;
};

/// `s` as a JSON string literal (quotes and escapes, UTF-8 passed through).
std::string json_quote(std::string_view s);

}  // namespace qdecomp::cli

#include "qdecomp/cli/stream_sink.hpp"

#include <nlohmann/json.hpp>

namespace qdecomp::cli {

StreamSink::StreamSink(const std::string& path) {
  if (!path.empty() && path != "-") file_ = std::make_unique<AtomicFile>(path);
  buffer_.reserve(kFlushAt + 4096);
}

void StreamSink::flush() {
  if (buffer_.empty()) return;
  if (file_)
    file_->write(buffer_);
  else
    write_stdout(buffer_);
  buffer_.clear();
}

void StreamSink::commit() {
  flush();
  if (file_) file_->commit();
}

std::string json_quote(std::string_view s) {
  bool plain = true;
  for (unsigned char c : s) plain = plain && c >= 0x20 && c != '"' && c != '\\' && c < 0x80;
  if (plain) {
    std::string out;
    out.reserve(s.size() + 2);
    out += '"';
    out += s;
    out += '"';
    return out;
  }
  // nlohmann's dump escapes control characters and refuses invalid UTF-8; replace it instead
  // (a label is the user's text, never a reason to fail after the solve)
  return nlohmann::json(std::string(s))
      .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

}  // namespace qdecomp::cli

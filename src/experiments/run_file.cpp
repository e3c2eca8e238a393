#include "qdecomp/experiments/run_file.hpp"

#include "qdecomp/mdp/model_io.hpp"

#include <fmt/format.h>

#include <atomic>
#include <charconv>
#include <cmath>
#include <exception>
#include <fstream>
#include <limits>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/integer_text.hpp"

namespace qdecomp::experiments {
namespace {
constexpr std::string_view kChecksumPrefix = "# checksum fnv1a64=";

/// The one grammar of integers (mdp/integer_text.hpp), in the range of I.
template <class I>
bool parse_integer(const std::string& t, I& x) {
  const auto v =
      decimal_integer_value(t, std::numeric_limits<I>::min(), std::numeric_limits<I>::max());
  if (v) x = static_cast<I>(*v);
  return v.has_value();
}
}  // namespace

std::uint64_t fnv1a64(std::string_view data) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : data) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return h;
}

std::string with_checksum(std::string body) {
  body += fmt::format("{}{:016x}\n", kChecksumPrefix, fnv1a64(body));
  return body;
}

std::optional<std::string_view> checked_body(std::string_view text) {
  if (text.empty() || text.back() != '\n') return std::nullopt;
  const std::size_t last = text.rfind('\n', text.size() - 2);
  const std::size_t start = last == std::string_view::npos ? 0 : last + 1;
  const std::string_view line = text.substr(start, text.size() - 1 - start);
  if (line.substr(0, kChecksumPrefix.size()) != kChecksumPrefix) return std::nullopt;
  const std::string_view body = text.substr(0, start);
  if (fmt::format("{:016x}", fnv1a64(body)) != line.substr(kChecksumPrefix.size()))
    return std::nullopt;
  return body;
}

std::vector<std::pair<std::string, std::string>> fingerprint_fields(const std::string& fp) {
  std::vector<std::pair<std::string, std::string>> out;
  std::istringstream in(fp);
  std::string tok;
  while (in >> tok) {
    while (!tok.empty() && tok.back() == ';') tok.pop_back();
    const auto eq = tok.find('=');
    if (eq != std::string::npos && eq > 0) out.emplace_back(tok.substr(0, eq), tok.substr(eq + 1));
  }
  return out;
}

RunFileCheck check_run_file(const std::string& text, const std::string& fingerprint) {
  if (text.find("\r\n") != std::string::npos)
    return {RunFileCheck::altered,
            "altered: CRLF line ends (copied or edited as text on Windows?); run files end "
            "lines in LF only"};
  const std::size_t nl = text.find('\n');
  const std::string first = text.substr(0, nl);
  if (first != "# " + fingerprint) {
    const std::string kind = "# " + fingerprint.substr(0, fingerprint.find(';'));
    if (first.rfind(kind, 0) != 0) return {RunFileCheck::unverifiable, "not a run file"};
    const auto now = fingerprint_fields(fingerprint);
    const auto then = fingerprint_fields(first.substr(2));
    std::string diff;
    for (const auto& [k, v] : now) {
      std::string old = "(absent)";
      for (const auto& [k2, v2] : then)
        if (k2 == k) old = v2;
      if (old != v) diff += (diff.empty() ? "" : ", ") + k + "=" + old + " (now " + v + ")";
    }
    return {RunFileCheck::other_settings,
            "written with other settings: " + (diff.empty() ? std::string("format") : diff)};
  }
  if (checked_body(text)) return {RunFileCheck::ok, {}};
  if (text.find(std::string(kChecksumPrefix)) == std::string::npos)
    return {RunFileCheck::unverifiable,
            "no checksum (written by an earlier version, or cut short)"};
  return {RunFileCheck::altered, "altered: its checksum does not match (edited by hand?)"};
}

std::optional<std::string> read_run_file(const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec) && !std::filesystem::is_symlink(path, ec))
    return std::nullopt;
  // the one input check: a FIFO, a device or a link to one is refused, never read for ever
  return read_regular_file(path.string(), kMaxRunFileBytes);
}

void prepare_run_files(const std::filesystem::path& dir,
                       const std::vector<std::pair<std::string, std::string>>& planned, bool force,
                       const std::function<void(const std::string&)>& say,
                       const std::string& folder_option) {
  std::filesystem::create_directories(dir);
  auto tell = [&](const std::string& m) {
    if (say) say(m);
  };
  std::set<std::string> names;
  for (const auto& [name, fp] : planned) names.insert(name);
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (!e.is_regular_file() || e.is_symlink() || name.size() < 12 ||
        name.substr(name.size() - 4) != ".csv" || name.find("-seed") == std::string::npos ||
        names.count(name))
      continue;
    // only a run file qdecomp wrote (its checksum holds) is removed: never a file of the user's
    const auto text = read_run_file(e.path());
    if (!text || !checked_body(*text)) {
      tell("left " + e.path().string() + " (named like a run file, but not one qdecomp wrote)");
      continue;
    }
    std::filesystem::remove(e.path());
    tell("removed " + e.path().string() + " (not a run of these settings)");
  }
  if (force) return;
  for (const auto& [name, fp] : planned) {
    const auto path = dir / name;
    const auto text = read_run_file(path);
    if (!text) continue;
    const RunFileCheck c = check_run_file(*text, fp);
    if (c.kind == RunFileCheck::unverifiable)
      tell(path.string() + ": " + c.why + ": it will be recomputed");
    else if (c.kind != RunFileCheck::ok)
      throw InputError(path.string() + ": cannot be resumed: " + c.why +
                       "; delete it, use another " + folder_option + ", or --force to recompute");
  }
}

std::string g17(double x) {
  if (std::isnan(x)) return "nan";
  return fmt::format("{:.17g}", x);
}

bool parse_double(const std::string& t, double& x) {
  if (t == "nan") {
    x = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  const char* b = t.data();
  const auto r = std::from_chars(b, b + t.size(), x);
  return r.ec == std::errc() && r.ptr == b + t.size();
}

bool parse_int(const std::string& t, std::int64_t& x) {
  return parse_integer(t, x);
}
bool parse_int(const std::string& t, int& x) {
  return parse_integer(t, x);
}

std::vector<std::string> split_commas(const std::string& line) {
  std::vector<std::string> f;
  std::size_t pos = 0;
  for (;;) {
    const std::size_t k = line.find(',', pos);
    f.push_back(line.substr(pos, k == std::string::npos ? std::string::npos : k - pos));
    if (k == std::string::npos) break;
    pos = k + 1;
  }
  return f;
}

}  // namespace qdecomp::experiments

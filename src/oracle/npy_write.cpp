#include "qdecomp/oracle/npy_write.hpp"

#include <zlib.h>

#include <cstring>
#include <limits>
#include <stdexcept>

#include "qdecomp/mdp/error.hpp"

namespace qdecomp::oracle {
namespace {

std::int64_t count(const NpyShape& shape) {
  std::int64_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

std::string npy_header(const std::string& descr, const NpyShape& shape) {
  std::string dims;
  for (std::size_t i = 0; i < shape.size(); ++i)
    dims += std::to_string(shape[i]) + (shape.size() == 1 || i + 1 < shape.size() ? "," : "");
  std::string dict =
      "{'descr': '" + descr + "', 'fortran_order': False, 'shape': (" + dims + "), }";
  // magic (6) + version (2) + length (2 or 4) + dict + padding + '\n', a multiple of 64
  const bool v2 = dict.size() + 11 > 65535;
  const std::size_t prefix = v2 ? 12 : 10;
  std::size_t total = prefix + dict.size() + 1;
  dict.append((64 - total % 64) % 64, ' ');
  dict += '\n';
  std::string h = "\x93NUMPY";
  h += static_cast<char>(v2 ? 2 : 1);
  h += '\0';
  const std::uint32_t len = static_cast<std::uint32_t>(dict.size());
  for (std::size_t b = 0; b < (v2 ? 4u : 2u); ++b) h += static_cast<char>((len >> (8 * b)) & 0xff);
  return h + dict;
}

template <class T>
void append_le(std::string& out, T x) {
  static_assert(std::is_integral_v<T>);
  using U = std::make_unsigned_t<T>;
  const U u = static_cast<U>(x);
  for (std::size_t b = 0; b < sizeof(T); ++b) out += static_cast<char>((u >> (8 * b)) & 0xff);
}

std::vector<char32_t> code_points(const std::string& s) {
  std::vector<char32_t> out;
  const auto* p = reinterpret_cast<const unsigned char*>(s.data());
  const std::size_t n = s.size();
  for (std::size_t i = 0; i < n;) {
    const unsigned c = p[i];
    int len = c < 0x80 ? 1 : (c >> 5) == 6 ? 2 : (c >> 4) == 14 ? 3 : (c >> 3) == 30 ? 4 : 0;
    char32_t cp = len == 1 ? c : len == 2 ? (c & 0x1f) : len == 3 ? (c & 0x0f) : (c & 0x07);
    bool ok = len > 0 && i + len <= n;
    for (int k = 1; ok && k < len; ++k) {
      ok = (p[i + k] & 0xc0) == 0x80;
      cp = (cp << 6) | (p[i + k] & 0x3f);
    }
    // overlong forms, surrogates and values above U+10FFFF are invalid too
    static constexpr char32_t kMin[5] = {0, 0, 0x80, 0x800, 0x10000};
    if (ok && (cp < kMin[len] || cp > 0x10ffff || (cp >= 0xd800 && cp <= 0xdfff))) ok = false;
    out.push_back(ok ? cp : U'\uFFFD');
    i += ok ? len : 1;
  }
  return out;
}

}  // namespace

std::string npy_float64(const NpyShape& shape, const std::vector<double>& data) {
  if (count(shape) != static_cast<std::int64_t>(data.size()))
    throw std::logic_error("npy_float64: shape and data disagree");
  std::string out = npy_header("<f8", shape);
  const std::size_t at = out.size();
  out.resize(at + 8 * data.size());
  static_assert(std::numeric_limits<double>::is_iec559);
  for (std::size_t i = 0; i < data.size(); ++i) {
    std::uint64_t u;
    std::memcpy(&u, &data[i], 8);
    for (int b = 0; b < 8; ++b) out[at + 8 * i + b] = static_cast<char>((u >> (8 * b)) & 0xff);
  }
  return out;
}

std::string npy_int64(const NpyShape& shape, const std::vector<std::int64_t>& data) {
  if (count(shape) != static_cast<std::int64_t>(data.size()))
    throw std::logic_error("npy_int64: shape and data disagree");
  std::string out = npy_header("<i8", shape);
  out.reserve(out.size() + 8 * data.size());
  for (auto x : data) append_le(out, x);
  return out;
}

std::string npy_bool(const NpyShape& shape, const std::vector<bool>& data) {
  if (count(shape) != static_cast<std::int64_t>(data.size()))
    throw std::logic_error("npy_bool: shape and data disagree");
  std::string out = npy_header("|b1", shape);
  for (bool x : data) out += x ? '\1' : '\0';
  return out;
}

std::string npy_unicode(const NpyShape& shape, const std::vector<std::string>& data) {
  if (count(shape) != static_cast<std::int64_t>(data.size()))
    throw std::logic_error("npy_unicode: shape and data disagree");
  std::vector<std::vector<char32_t>> cps;
  std::size_t width = 1;
  for (const auto& s : data) {
    cps.push_back(code_points(s));
    width = std::max(width, cps.back().size());
  }
  std::string out = npy_header("<U" + std::to_string(width), shape);
  for (const auto& c : cps)
    for (std::size_t k = 0; k < width; ++k)
      append_le(out, static_cast<std::uint32_t>(k < c.size() ? c[k] : 0));
  return out;
}

void NpzArchive::add(const std::string& name, std::string npy) {
  members_.emplace_back(name + ".npy", std::move(npy));
}

std::string NpzArchive::bytes() const {
  std::uint64_t total = 22;
  for (const auto& [name, data] : members_) total += 30 + 46 + 2 * name.size() + data.size();
  if (total >= 0xffffffffull)
    throw OutputError("--format npz: the arrays take " + std::to_string(total) +
                      " bytes, beyond the 4 GiB of a zip without zip64; use --format csv or json");
  std::string out, central;
  out.reserve(total);
  const std::uint16_t kDate = (0 << 9) | (1 << 5) | 1;  // 1980-01-01
  for (const auto& [name, data] : members_) {
    const auto crc = static_cast<std::uint32_t>(
        crc32(0L, reinterpret_cast<const Bytef*>(data.data()), static_cast<uInt>(data.size())));
    const auto size = static_cast<std::uint32_t>(data.size());
    const auto offset = static_cast<std::uint32_t>(out.size());
    append_le<std::uint32_t>(out, 0x04034b50);
    append_le<std::uint16_t>(out, 20);  // version needed: 2.0
    append_le<std::uint16_t>(out, 0);   // flags
    append_le<std::uint16_t>(out, 0);   // stored
    append_le<std::uint16_t>(out, 0);   // time 00:00
    append_le<std::uint16_t>(out, kDate);
    append_le(out, crc);
    append_le(out, size);
    append_le(out, size);
    append_le<std::uint16_t>(out, static_cast<std::uint16_t>(name.size()));
    append_le<std::uint16_t>(out, 0);  // extra
    out += name;
    out += data;
    append_le<std::uint32_t>(central, 0x02014b50);
    append_le<std::uint16_t>(central, 20);  // made by: 2.0
    append_le<std::uint16_t>(central, 20);
    append_le<std::uint16_t>(central, 0);
    append_le<std::uint16_t>(central, 0);
    append_le<std::uint16_t>(central, 0);
    append_le<std::uint16_t>(central, kDate);
    append_le(central, crc);
    append_le(central, size);
    append_le(central, size);
    append_le<std::uint16_t>(central, static_cast<std::uint16_t>(name.size()));
    append_le<std::uint16_t>(central, 0);  // extra
    append_le<std::uint16_t>(central, 0);  // comment
    append_le<std::uint16_t>(central, 0);  // disk
    append_le<std::uint16_t>(central, 0);  // internal attributes
    append_le<std::uint32_t>(central, 0);  // external attributes
    append_le(central, offset);
    central += name;
  }
  const auto central_offset = static_cast<std::uint32_t>(out.size());
  out += central;
  append_le<std::uint32_t>(out, 0x06054b50);
  append_le<std::uint16_t>(out, 0);
  append_le<std::uint16_t>(out, 0);
  append_le<std::uint16_t>(out, static_cast<std::uint16_t>(members_.size()));
  append_le<std::uint16_t>(out, static_cast<std::uint16_t>(members_.size()));
  append_le(out, static_cast<std::uint32_t>(central.size()));
  append_le(out, central_offset);
  append_le<std::uint16_t>(out, 0);  // comment
  return out;
}

}  // namespace qdecomp::oracle

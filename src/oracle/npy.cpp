#include "qdecomp/oracle/npy.hpp"

#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <limits>

#include "qdecomp/mdp/error.hpp"

namespace qdecomp::oracle {
namespace {

/// The value of key `key` in the header dict, as its raw text (up to the next top-level ',' or
/// '}' outside parentheses and quotes).
std::string field(const std::string& header, const std::string& key, const std::string& where) {
  for (const char q : {'\'', '"'}) {
    const std::string k = std::string(1, q) + key + std::string(1, q);
    const auto at = header.find(k);
    if (at == std::string::npos) continue;
    auto i = header.find(':', at + k.size());
    if (i == std::string::npos) break;
    ++i;
    int depth = 0;
    char quote = 0;
    std::string out;
    for (; i < header.size(); ++i) {
      const char c = header[i];
      if (quote) {
        if (c == quote) quote = 0;
      } else if (c == '\'' || c == '"') {
        quote = c;
      } else if (c == '(') {
        ++depth;
      } else if (c == ')') {
        --depth;
      } else if ((c == ',' && depth == 0) || c == '}') {
        break;
      }
      out += c;
    }
    const auto b = out.find_first_not_of(" ");
    const auto e = out.find_last_not_of(" ");
    return b == std::string::npos ? std::string() : out.substr(b, e - b + 1);
  }
  throw InputError(where + ": header has no '" + key + "'");
}

}  // namespace

NpyArray read_npy(const std::string& bytes, const std::string& source) {
  const std::string where = source + " (.npy)";
  if (bytes.size() < 10 || std::memcmp(bytes.data(), "\x93NUMPY", 6) != 0)
    throw InputError(where + ": not a .npy file (no \\x93NUMPY magic at byte 0)");
  const auto major = static_cast<unsigned char>(bytes[6]);
  std::size_t header_len = 0, start = 0;
  if (major == 1) {
    header_len = static_cast<unsigned char>(bytes[8]) |
                 (static_cast<std::size_t>(static_cast<unsigned char>(bytes[9])) << 8);
    start = 10;
  } else if (major == 2 || major == 3) {
    if (bytes.size() < 12) throw InputError(where + ": truncated header length");
    for (int i = 0; i < 4; ++i)
      header_len |= static_cast<std::size_t>(static_cast<unsigned char>(bytes[8 + i])) << (8 * i);
    start = 12;
  } else {
    throw InputError(where + ": format version " + std::to_string(major) +
                     " (versions 1, 2 and 3 are read)");
  }
  if (header_len > bytes.size() - start)
    throw InputError(where + ": header of " + std::to_string(header_len) +
                     " bytes runs past the end of the file");
  const std::string header = bytes.substr(start, header_len);
  for (const char c : header)
    if (static_cast<unsigned char>(c) < 0x20 && c != '\n' && c != ' ')
      throw InputError(where + ": control character in the header");
  std::string descr = field(header, "descr", where);
  if (descr.size() >= 2 && (descr.front() == '\'' || descr.front() == '"'))
    descr = descr.substr(1, descr.size() - 2);
  const std::string fortran = field(header, "fortran_order", where);
  if (fortran != "False")
    throw InputError(where + ": fortran_order " + fortran + " (C order is read; save with " +
                     "numpy.ascontiguousarray)");
  std::string kind = descr;
  if (!kind.empty() && (kind[0] == '<' || kind[0] == '|' || kind[0] == '='))
    kind = kind.substr(1);
  else if (!kind.empty() && kind[0] == '>')
    throw InputError(where + ": big-endian dtype '" + descr + "' (little-endian is read)");
  std::size_t width = 0;
  if (kind == "f8" || kind == "i8")
    width = 8;
  else if (kind == "f4" || kind == "i4")
    width = 4;
  else
    throw InputError(where + ": dtype '" + descr + "' (float64, float32, int64 or int32 is read)");
  const std::string shape_text = field(header, "shape", where);
  if (shape_text.size() < 2 || shape_text.front() != '(' || shape_text.back() != ')')
    throw InputError(where + ": shape '" + shape_text + "' is not a tuple");
  NpyArray out;
  std::int64_t count = 1;
  std::string cur;
  const std::string inner = shape_text.substr(1, shape_text.size() - 2) + ",";
  for (const char c : inner) {
    if (c == ',') {
      const auto b = cur.find_first_not_of(" L");
      if (b != std::string::npos) {
        std::string t = cur.substr(b);
        while (!t.empty() && (t.back() == ' ' || t.back() == 'L')) t.pop_back();
        std::int64_t v = 0;
        for (const char d : t) {
          if (d < '0' || d > '9' || v > (std::int64_t{1} << 40))
            throw InputError(where + ": shape '" + shape_text + "' is not a tuple of sizes");
          v = v * 10 + (d - '0');
        }
        if (t.empty()) throw InputError(where + ": shape '" + shape_text + "': empty size");
        out.shape.push_back(v);
        if (v != 0 && count > (std::int64_t{1} << 34) / v)
          throw InputError(where + ": shape '" + shape_text + "' is too large");
        count *= v;
      }
      cur.clear();
    } else {
      cur += c;
    }
  }
  const std::size_t data_at = start + header_len;
  const std::size_t need = static_cast<std::size_t>(count) * width;
  if (bytes.size() - data_at != need)
    throw InputError(where + ": " + std::to_string(bytes.size() - data_at) +
                     " data bytes for shape " + shape_text + " of " + descr + " (" +
                     std::to_string(need) + " expected)");
  out.data.resize(static_cast<std::size_t>(count));
  const char* p = bytes.data() + data_at;
  for (std::size_t i = 0; i < out.data.size(); ++i, p += width) {
    if (kind == "f8") {
      double v;
      std::memcpy(&v, p, 8);
      out.data[i] = v;
    } else if (kind == "f4") {
      float v;
      std::memcpy(&v, p, 4);
      out.data[i] = v;
    } else if (kind == "i8") {
      std::int64_t v;
      std::memcpy(&v, p, 8);
      out.data[i] = static_cast<double>(v);
    } else {
      std::int32_t v;
      std::memcpy(&v, p, 4);
      out.data[i] = v;
    }
  }
  return out;
}

std::vector<std::pair<std::string, std::string>> read_npz(const std::string& bytes,
                                                          const std::string& source) {
  const std::string where = source + " (.npz)";
  auto u16 = [&](std::size_t at) {
    return static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at])) |
           (static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[at + 1])) << 8);
  };
  auto u32 = [&](std::size_t at) { return u16(at) | (u16(at + 2) << 16); };
  auto u64 = [&](std::size_t at) {
    return static_cast<std::uint64_t>(u32(at)) | (static_cast<std::uint64_t>(u32(at + 4)) << 32);
  };
  std::vector<std::pair<std::string, std::string>> out;
  std::size_t at = 0;
  while (at + 4 <= bytes.size() && u32(at) == 0x04034b50) {
    if (at + 30 > bytes.size())
      throw InputError(where + ": truncated member header at byte " + std::to_string(at));
    const std::uint32_t flags = u16(at + 6), method = u16(at + 8);
    std::uint64_t csize = u32(at + 18), usize = u32(at + 22);
    const std::size_t nlen = u16(at + 26), xlen = u16(at + 28);
    if (at + 30 + nlen + xlen > bytes.size())
      throw InputError(where + ": truncated member name at byte " + std::to_string(at));
    const std::string name = bytes.substr(at + 30, nlen);
    if (method != 0)
      throw InputError(where + ": member '" + name + "' is compressed (numpy.savez_compressed); " +
                       "write the file with numpy.savez");
    if (flags & 0x8)
      throw InputError(where + ": member '" + name +
                       "' has a data descriptor (sizes after the data)");
    if (csize == 0xFFFFFFFFu || usize == 0xFFFFFFFFu) {  // zip64 extra field
      std::size_t x = at + 30 + nlen;
      const std::size_t xend = x + xlen;
      bool found = false;
      while (x + 4 <= xend) {
        const std::uint32_t id = u16(x), len = u16(x + 2);
        if (id == 0x0001 && len >= 16 && x + 4 + 16 <= xend) {
          usize = u64(x + 4);
          csize = u64(x + 12);
          found = true;
          break;
        }
        x += 4 + len;
      }
      if (!found) throw InputError(where + ": member '" + name + "': zip64 sizes missing");
    }
    if (csize != usize) throw InputError(where + ": member '" + name + "': stored sizes differ");
    const std::size_t data = at + 30 + nlen + xlen;
    if (csize > bytes.size() - data)
      throw InputError(where + ": member '" + name + "' runs past the end of the file");
    std::string member = bytes.substr(data, static_cast<std::size_t>(csize));
    // the stored CRC-32 of the data (numpy's own reader refuses a mismatch: "Bad CRC-32")
    const std::uint32_t stored_crc = u32(at + 14);
    uLong crc = crc32(0L, Z_NULL, 0);
    for (std::size_t k = 0; k < member.size(); k += (1u << 30))
      crc = crc32(crc, reinterpret_cast<const Bytef*>(member.data() + k),
                  static_cast<uInt>(std::min<std::size_t>(member.size() - k, 1u << 30)));
    if (static_cast<std::uint32_t>(crc) != stored_crc)
      throw InputError(where + ": member '" + name + "': bad CRC-32 (the data is corrupt)");
    for (const auto& [n, bytes_of] : out)
      if (n == name) throw InputError(where + ": member '" + name + "' appears twice");
    out.emplace_back(name, std::move(member));
    at = data + static_cast<std::size_t>(csize);
  }
  if (out.empty())
    throw InputError(where + ": not a zip of .npy members (no local header at byte 0)");
  return out;
}

}  // namespace qdecomp::oracle

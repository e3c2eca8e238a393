// The .npy reader (src/oracle/npy.hpp) on files built byte by byte after numpy's format
// description (version 1.0: magic, version, 2-byte header length, the dict, data), and its
// refusals; and .npy tables through tables_from_arrays.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "qdecomp/mdp/error.hpp"
#include "qdecomp/oracle/npy.hpp"
#include "qdecomp/oracle/npy_write.hpp"

using namespace qdecomp;
using namespace qdecomp::oracle;

namespace {

std::string npy(const std::string& dict, const std::string& data, char major = 1) {
  std::string h = dict;
  while ((10 + h.size() + 1) % 64 != 0) h += ' ';
  h += '\n';
  std::string out = "\x93NUMPY";
  out += major;
  out += '\0';
  out += static_cast<char>(h.size() & 0xFF);
  out += static_cast<char>(h.size() >> 8);
  return out + h + data;
}

std::string doubles(std::vector<double> v) {
  std::string s(v.size() * 8, '\0');
  std::memcpy(s.data(), v.data(), s.size());
  return s;
}

}  // namespace

TEST_CASE("npy: float64 - float32 and int arrays in C order", "[oracle][npy]") {
  const auto a = read_npy(npy("{'descr': '<f8', 'fortran_order': False, 'shape': (2, 3), }",
                              doubles({1, 2.5, -3, std::nan(""), 0, 1e300})),
                          "a.npy");
  REQUIRE(a.shape == std::vector<std::int64_t>{2, 3});
  CHECK(a.data[1] == 2.5);
  CHECK(std::isnan(a.data[3]));
  CHECK(a.data[5] == 1e300);
  float f[2] = {0.5f, -1.25f};
  const auto b = read_npy(npy("{'descr': '<f4', 'fortran_order': False, 'shape': (2,), }",
                              std::string(reinterpret_cast<const char*>(f), 8)),
                          "b.npy");
  CHECK(b.data == std::vector<double>{0.5, -1.25});
  std::int64_t i[1] = {-7};
  const auto c = read_npy(npy("{'descr': '<i8', 'fortran_order': False, 'shape': (1, 1, 1), }",
                              std::string(reinterpret_cast<const char*>(i), 8)),
                          "c.npy");
  CHECK(c.data == std::vector<double>{-7});
  CHECK(c.shape.size() == 3);
}

TEST_CASE("npy: refusals name the file and the problem", "[oracle][npy]") {
  const std::string ok = "{'descr': '<f8', 'fortran_order': False, 'shape': (2,), }";
  CHECK_THROWS_WITH(read_npy("PK\x03\x04 not npy", "t.npy"),
                    Catch::Contains("t.npy (.npy)") && Catch::Contains("magic"));
  CHECK_THROWS_WITH(read_npy(npy(ok, doubles({1})), "t.npy"),
                    Catch::Contains("8 data bytes") && Catch::Contains("16 expected"));
  CHECK_THROWS_WITH(
      read_npy(npy("{'descr': '>f8', 'fortran_order': False, 'shape': (1,), }", doubles({1})),
               "t.npy"),
      Catch::Contains("big-endian"));
  CHECK_THROWS_WITH(
      read_npy(npy("{'descr': '<f8', 'fortran_order': True, 'shape': (1,), }", doubles({1})),
               "t.npy"),
      Catch::Contains("fortran_order True"));
  CHECK_THROWS_WITH(
      read_npy(npy("{'descr': '<c16', 'fortran_order': False, 'shape': (1,), }", doubles({1, 2})),
               "t.npy"),
      Catch::Contains("dtype '<c16'"));
  CHECK_THROWS_WITH(
      read_npy(npy("{'descr': '<f8', 'fortran_order': False}", doubles({1})), "t.npy"),
      Catch::Contains("no 'shape'"));
  CHECK_THROWS_WITH(read_npy(npy(ok, doubles({1, 2}), 7), "t.npy"), Catch::Contains("version 7"));
  std::string truncated = npy(ok, doubles({1, 2}));
  truncated[8] = static_cast<char>(0xFF);
  truncated[9] = static_cast<char>(0xFF);
  CHECK_THROWS_WITH(read_npy(truncated, "t.npy"), Catch::Contains("runs past the end"));
  CHECK_THROWS_WITH(
      read_npy(npy("{'descr': '<f8', 'fortran_order': False, 'shape': (99999999999999,), }", ""),
               "t.npy"),
      Catch::Contains("shape"));
}

TEST_CASE("npy/npz writer: read back by the reader - byte layout as numpy's", "[oracle][npy]") {
  const std::string a = npy_float64({2, 2}, {1.5, -0.0, 1e-310, 7});
  // the header is padded to a multiple of 64 bytes, as numpy's format asks
  CHECK((a.size() - 32) % 64 == 0);
  CHECK(a.substr(0, 8) == std::string("\x93NUMPY\x01\x00", 8));
  CHECK(a.find("'shape': (2,2), }") != std::string::npos);
  const auto back = read_npy(a, "a.npy");
  CHECK(back.shape == NpyShape{2, 2});
  CHECK(back.data[0] == 1.5);
  CHECK(std::signbit(back.data[1]));
  CHECK(back.data[2] == 1e-310);
  CHECK(read_npy(npy_int64({3}, {-1, 0, 1LL << 60}), "i.npy").data ==
        std::vector<double>{-1, 0, std::ldexp(1.0, 60)});
  CHECK(read_npy(npy_float64({}, {2.5}), "s.npy").shape.empty());
  // 'é' is one code point: '<U2' for "é" and "ab"; invalid UTF-8 becomes U+FFFD
  const std::string u = npy_unicode({3}, {"\xc3\xa9", "ab", "\xff"});
  CHECK(u.find("'descr': '<U2'") != std::string::npos);
  const std::string data = u.substr(u.size() - 24);
  CHECK(data.substr(0, 8) == std::string("\xe9\0\0\0\0\0\0\0", 8));
  CHECK(data.substr(16, 4) == std::string("\xfd\xff\0\0", 4));
  NpzArchive z;
  z.add("x", a);
  z.add("y", npy_int64({1}, {5}));
  const auto members = read_npz(z.bytes(), "z.npz");
  REQUIRE(members.size() == 2);
  CHECK(members[0].first == "x.npy");
  CHECK(members[0].second == a);
  CHECK(members[1].first == "y.npy");
}

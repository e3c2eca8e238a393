#include "qdecomp/mdp/model_io.hpp"
#include "support/tsv.hpp"

#include <rapidcheck.h>
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

using namespace qdecomp;
namespace fs = std::filesystem;

namespace {

const std::string kData = QDECOMP_TEST_DATA_DIR;

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  REQUIRE(f);
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

DecomposedMdp<Rational> read_text(const std::string& text, const std::string& source = "test.qdm") {
  std::istringstream in(text);
  return read_model(in, source);
}

std::string write_text(const DecomposedMdp<Rational>& m, const std::string& comment = "") {
  std::ostringstream out;
  write_model(out, m, comment);
  return out.str();
}

std::string write_text(const DecomposedMdp<double>& m) {
  std::ostringstream out;
  write_model(out, m);
  return out.str();
}

/// The message of the InputError thrown by f (fails the test if none or another type).
template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  FAIL("no InputError thrown");
  return "";
}

/// The comment block right after the version line ("# x" -> "x", "#" -> ""), as write_model
/// takes it.
std::string leading_comment(const std::string& text) {
  std::istringstream in(text);
  std::string line, out;
  std::getline(in, line);  // version
  while (std::getline(in, line) && !line.empty() && line[0] == '#')
    out += (line.size() > 2 ? line.substr(2) : std::string()) + "\n";
  return out;
}

bool same_bits(double x, double y) {
  return std::memcmp(&x, &y, sizeof x) == 0;
}

/// The first difference between two models ("" if every observable part is equal, bitwise for
/// doubles). Returns a string so that it works both in Catch tests and in rapidcheck properties.
template <class Scalar>
std::string model_difference(const DecomposedMdp<Scalar>& a, const DecomposedMdp<Scalar>& b) {
  auto eq = [](const Scalar& x, const Scalar& y) {
    if constexpr (std::is_same_v<Scalar, double>)
      return same_bits(x, y);
    else
      return x == y;
  };
  if (a.name() != b.name()) return "name";
  if (a.num_states() != b.num_states() || a.num_actions() != b.num_actions()) return "sizes";
  if (a.component_names() != b.component_names()) return "component names";
  if (a.action_names() != b.action_names()) return "action names";
  if (a.state_names() != b.state_names()) return "state names";
  if (!eq(a.gamma(), b.gamma())) return "gamma";
  if (a.num_entries() != b.num_entries()) return "number of entries";
  for (int s = 0; s < a.num_states(); ++s) {
    if (a.is_terminal(s) != b.is_terminal(s)) return "terminal " + std::to_string(s);
    for (int act = 0; act < a.num_actions(); ++act) {
      if (a.declared_unavailable(s, act) != b.declared_unavailable(s, act))
        return "unavailable mask";
      const auto p = a.pair(s, act);
      if (a.row_begin(p) != b.row_begin(p) || a.row_end(p) != b.row_end(p)) return "rows";
    }
  }
  for (DecomposedMdp<Rational>::Index e = 0; e < a.num_entries(); ++e) {
    if (a.next_state(e) != b.next_state(e)) return "next state of entry " + std::to_string(e);
    if (!eq(a.probability(e), b.probability(e))) return "probability of entry " + std::to_string(e);
    for (int j = 0; j < a.num_components(); ++j)
      if (!eq(a.reward(e, j), b.reward(e, j))) return "reward of entry " + std::to_string(e);
  }
  return "";
}

template <class Scalar>
void require_same_model(const DecomposedMdp<Scalar>& a, const DecomposedMdp<Scalar>& b) {
  REQUIRE(model_difference(a, b) == "");
}

std::vector<std::string> files_in(const std::string& dir, const std::string& ext) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ext) out.push_back(e.path().string());
  std::sort(out.begin(), out.end());
  return out;
}

}  // namespace

TEST_CASE("every example model reads and writes back byte-identical", "[io]") {
  const auto files = files_in(kData + "/models", ".qdm");
  REQUIRE(files.size() >= 3);
  for (const auto& path : files) {
    INFO(path);
    const std::string text = slurp(path);
    const auto m = read_model_file(path);
    const std::string comment = leading_comment(text);
    REQUIRE_FALSE(comment.empty());  // each example says how it was made
    REQUIRE(write_text(m, comment) == text);
    // as doubles: the shortest decimals read back to the same doubles when every row's double
    // probabilities still sum to exactly 1; otherwise (thirds, sevenths) the writer refuses
    const auto d = m.convert<double>();
    std::string written, why;
    try {
      written = write_text(d);
    } catch (const InputError& e) {
      why = e.what();
    }
    if (why.empty())
      require_same_model(read_text(written).convert<double>(), d);
    else
      CHECK(why.find("not exactly 1, so the file would not read back") != std::string::npos);
  }
}

TEST_CASE("example models: hand-checked values", "[io]") {
  const auto chain = read_model_file(kData + "/models/chain_terminal.qdm");
  CHECK(chain.name() == "chain_terminal");
  CHECK(chain.gamma() == 1);
  CHECK(chain.num_states() == 3);
  CHECK(chain.is_terminal(2));
  CHECK_FALSE(chain.is_terminal(0));
  CHECK(chain.state_names() == std::vector<std::string>{"start", "middle", "goal"});
  CHECK(chain.action_names() == std::vector<std::string>{"step", "stay"});
  CHECK(chain.component_names() == std::vector<std::string>{"progress", "cost"});
  // line "t 0 0 2 1/3 5 -1": the second entry of pair (0, step)
  const auto e = chain.row_begin(chain.pair(0, 0)) + 1;
  CHECK(chain.next_state(e) == 2);
  CHECK(chain.probability(e) == Rational(1, 3));
  CHECK(chain.reward(e, 0) == 5);
  CHECK(chain.reward(e, 1) == -1);
  CHECK(chain.row_end(chain.pair(2, 0)) == chain.row_begin(chain.pair(2, 0)));

  const auto un = read_model_file(kData + "/models/unavailable_action.qdm");
  CHECK(un.gamma() == Rational(9, 10));
  CHECK(un.declared_unavailable(1, 2));
  CHECK_FALSE(un.is_available(1, 2));
  CHECK(un.available_actions(1) == std::vector<int>{0, 1});
  CHECK(un.probability(un.row_begin(un.pair(0, 2))) == Rational(1, 10));

  const auto three = read_model_file(kData + "/models/three_components.qdm");
  CHECK(three.num_components() == 3);
  CHECK(three.name() == "three components, one loop");
  const auto e3 = three.row_begin(three.pair(2, 1));  // "t 2 1 0 1/7 0 123456789/1000 -1"
  CHECK(three.probability(e3) == Rational(1, 7));
  CHECK(three.reward(e3, 1) == Rational(123456789, 1000));
}

TEST_CASE("numbers are read exactly - double reading is rational then nearest", "[io]") {
  const auto m = read_text(
      "qdecomp-model 1\n"
      "gamma 0.95\n"
      "states 2\n"
      "actions 1\n"
      "components 2 x y\n"
      "t 0 0 0 0.1 1e-3 -2.5E+2\n"
      "t 0 0 1 0.9 +7 3/6\n"
      "t 1 0 1 1 0 0\n");
  CHECK(m.gamma() == Rational(19, 20));
  const auto b = m.row_begin(m.pair(0, 0));
  CHECK(m.probability(b) == Rational(1, 10));      // not the double nearest 0.1
  CHECK(m.probability(b + 1) == Rational(9, 10));  // so 1/10 + 9/10 == 1 exactly
  CHECK(m.reward(b, 0) == Rational(1, 1000));
  CHECK(m.reward(b, 1) == Rational(-250));
  CHECK(m.reward(b + 1, 0) == 7);
  CHECK(m.reward(b + 1, 1) == Rational(1, 2));
  const auto d = m.convert<double>();
  CHECK(same_bits(d.probability(b), 0.1));
  CHECK(same_bits(d.gamma(), 0.95));
  CHECK(same_bits(d.reward(b, 0), 0.001));
  // canonical rewrite: lowest terms, default action names, indices
  CHECK(write_text(m) ==
        "qdecomp-model 1\ngamma 19/20\nstates 2\nactions 1 a0\ncomponents 2 x y\n"
        "t 0 0 0 1/10 1/1000 -250\nt 0 0 1 9/10 7 1/2\nt 1 0 1 1 0 0\n");
}

TEST_CASE("names - comments - tabs - any header order and any record order", "[io]") {
  const std::string text =
      "qdecomp-model 1\n"
      "# a comment line\n"
      "\n"
      "components 1 r   # trailing comment\n"
      "actions 2 left right\n"
      "states 2 home away\n"
      "terminal away\n"
      "gamma\t1\n"
      "name  my model \n"
      "t\thome right away 1 10\n"
      "t home left home 1 0\n";
  const auto m = read_text(text);
  CHECK(m.name() == "my model");
  CHECK(m.is_terminal(1));
  CHECK(write_text(m) ==
        "qdecomp-model 1\nname my model\ngamma 1\nstates 2 home away\nactions 2 left right\n"
        "components 1 r\nterminal 1\nt 0 0 0 1 0\nt 0 1 1 1 10\n");
  // a file without a final newline is accepted
  CHECK(read_text("qdecomp-model 1\ngamma 1\nstates 1\nactions 1\ncomponents 1 r\nt 0 0 0 1 0")
            .num_entries() == 1);
}

TEST_CASE("malformed catalogue: each file fails with its named message and line", "[io]") {
  const std::string dir = kData + "/malformed";
  REQUIRE(fs::exists(dir + "/EXPECTED.tsv"));
  std::set<std::string> listed;
  int cases = 0;
  for (const auto& col : qdecomp::testing::read_tsv(dir + "/EXPECTED.tsv")) {
    REQUIRE(col.size() >= 3);
    const std::string path = dir + "/" + col[0];
    const std::string prefix = path + ":" + col[1] + ": ";
    INFO(col[0] << " expected: " << prefix << col[2]);
    REQUIRE(fs::exists(path));
    REQUIRE(listed.insert(col[0]).second);
    std::string msg;
    if (col[0].ends_with(".qdp")) {
      REQUIRE(col.size() >= 4);
      const auto mdp = read_model_file(kData + "/models/" + col[3]);
      msg = error_of([&] { read_policy_file(path, mdp); });
    } else {
      msg = error_of([&] { read_model_file(path); });
    }
    INFO("got: " << msg);
    REQUIRE(msg.rfind(prefix, 0) == 0);
    REQUIRE(msg.substr(prefix.size()).rfind(col[2], 0) == 0);
    ++cases;
  }
  CHECK(cases >= 40);
  // every file in the directory is listed
  for (const auto& e : fs::directory_iterator(dir)) {
    const auto name = e.path().filename().string();
    if (name == "EXPECTED.tsv" || name == "README.md" || name == ".gitattributes") continue;
    INFO(name);
    CHECK(listed.count(name) == 1);
  }
}

TEST_CASE("whole-file errors name the source and the last line", "[io]") {
  const std::string msg = error_of([] { read_text("qdecomp-model 1\ngamma 1\n", "inline"); });
  CHECK(msg == "inline:2: missing required key 'states'");
  CHECK(error_of([] {
          read_model_file("/nonexistent/dir/x.qdm");
        }).rfind("/nonexistent/dir/x.qdm: cannot open", 0) == 0);
}

namespace {

/// A random valid model: sizes, names, terminal states, declared-unavailable actions, sparse
/// rows with probabilities w_i / 10^d (so that their double decimals are exact when `decimal`),
/// otherwise w_i / sum(w), and rewards p/q.
DecomposedMdp<Rational> gen_model(bool decimal) {
  const int S = *rc::gen::inRange(1, 6);
  const int A = *rc::gen::inRange(1, 4);
  const int K = *rc::gen::inRange(1, 4);
  std::vector<std::string> comps;
  for (int j = 0; j < K; ++j) comps.push_back("c" + std::to_string(j));
  DecomposedMdpBuilder<Rational> b(S, A, comps);
  Rational gamma(*rc::gen::inRange(1, 101), 100);
  gamma.canonicalize();
  b.set_gamma(gamma);
  if (*rc::gen::arbitrary<bool>())
    b.set_name("model " + std::to_string(*rc::gen::inRange(0, 1000)));
  if (*rc::gen::arbitrary<bool>()) {
    std::vector<std::string> names;
    for (int s = 0; s < S; ++s) names.push_back("s_" + std::to_string(s));
    b.set_state_names(names);
  }
  for (int s = 0; s < S; ++s) {
    if (*rc::gen::inRange(0, 4) == 0) {
      b.set_terminal(s);
      continue;
    }
    const int keep = *rc::gen::inRange(0, A);  // always available
    for (int a = 0; a < A; ++a) {
      if (a != keep && *rc::gen::inRange(0, 3) == 0) {
        b.set_unavailable(s, a);
        continue;
      }
      std::vector<int> next;
      for (int n = 0; n < S; ++n)
        if (*rc::gen::arbitrary<bool>()) next.push_back(n);
      if (next.empty()) next.push_back(*rc::gen::inRange(0, S));
      std::vector<long> w;
      long total = 0;
      for (std::size_t i = 0; i < next.size(); ++i)
        w.push_back(*rc::gen::inRange(1, 20)), total += w.back();
      long den = total;
      if (decimal) {  // make the weights sum to 10^3
        den = 1000;
        long rest = den;
        for (std::size_t i = 0; i + 1 < w.size(); ++i) {
          w[i] = std::max(1L, w[i] * den / total / 2);
          rest -= w[i];
        }
        w.back() = rest;
      }
      for (std::size_t i = 0; i < next.size(); ++i) {
        std::vector<Rational> r;
        for (int j = 0; j < K; ++j)
          r.emplace_back(*rc::gen::inRange(-1000, 1000), *rc::gen::inRange(1, 50));
        for (auto& x : r) x.canonicalize();
        Rational p(w[i], den);
        p.canonicalize();
        b.add_transition(s, a, next[i], p, std::span<const Rational>(r));
      }
    }
  }
  return b.build();
}

}  // namespace

TEST_CASE("property: write/read round trip is exact and the written form is canonical", "[io]") {
  rc::prop("rational round trip", [] {
    const auto m = gen_model(false);
    const std::string text = write_text(m);
    const auto back = read_text(text);
    RC_ASSERT(model_difference(back, m) == "");
    RC_ASSERT(write_text(back) == text);
  });
  rc::prop("double round trip is bitwise", [] {
    const auto d = gen_model(true).convert<double>();
    const std::string text = write_text(d);
    const auto back = read_text(text).convert<double>();
    RC_ASSERT(model_difference(back, d) == "");
    RC_ASSERT(write_text(back) == text);
  });
}

TEST_CASE("double writer: refuses rows whose decimals do not sum to 1 - writes -0 as 0", "[io]") {
  DecomposedMdpBuilder<double> b(3, 1, {"r"});
  b.set_gamma(0.5);
  b.add_transition(0, 0, 0, 1.0 / 3, {-0.0});
  b.add_transition(0, 0, 1, 1.0 / 3, {0.0});
  b.add_transition(0, 0, 2, 1.0 / 3, {0.1});
  b.add_transition(1, 0, 1, 1.0, {0.0});
  b.add_transition(2, 0, 2, 1.0, {0.0});
  const auto thirds = b.build();  // sums to 1 within 1e-12 as doubles
  const std::string msg = error_of([&] { write_text(thirds); });
  CHECK(msg.find("write_model: transition (s=0, a=0): the probabilities, written as shortest "
                 "decimals, sum "
                 "to 9999999999999999/10000000000000000") == 0);

  DecomposedMdpBuilder<double> z(1, 1, {"r"});
  z.set_gamma(1.0);
  z.add_transition(0, 0, 0, 1.0, {-0.0});
  CHECK(write_text(z.build()) ==
        "qdecomp-model 1\ngamma 1\nstates 1\nactions 1 a0\ncomponents 1 r\nt 0 0 0 1 0\n");
}

TEST_CASE("writer refuses names the format cannot hold", "[io]") {
  DecomposedMdpBuilder<Rational> b(2, 1, {"r"});
  b.set_gamma(Rational(1)).set_state_names({"x y", "z"});
  b.add_transition(0, 0, 1, Rational(1), {Rational(0)});
  b.add_transition(1, 0, 1, Rational(1), {Rational(0)});
  const auto m = b.build();
  CHECK(error_of([&] { write_text(m); }).find("write_model: state name 'x y' cannot be written") ==
        0);
}

TEST_CASE("write_model_file is atomic and leaves no temporary files", "[io]") {
  const fs::path dir =
      fs::temp_directory_path() / ("qdecomp_io_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto m = read_model_file(kData + "/models/unavailable_action.qdm");
  const std::string path = (dir / "out.qdm").string();
  {
    std::ofstream old(path);
    old << "old contents\n";
  }
  write_model_file(path, m, "generated by the io test");
  CHECK(slurp(path) == write_text(m, "generated by the io test"));
  write_model_file(path, m.convert<double>());
  require_same_model(read_model_file(path), m);
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file();
  CHECK(n == 1);
  CHECK(error_of([&] {
          write_model_file((dir / "missing" / "x.qdm").string(), m);
        }).find("cannot create a temporary file") != std::string::npos);
  fs::remove_all(dir);
}

TEST_CASE("policies: read - shorthand - canonical write - round trip", "[io]") {
  const auto m = read_model_file(kData + "/models/chain_terminal.qdm");
  std::istringstream in(
      "qdecomp-policy 1\n"
      "actions 2\n"
      "states 3\n"
      "# state 2 is terminal: no line\n"
      "p middle stay 0.25\n"
      "d start step\n"
      "p 1 0 3/4\n");
  const auto pol = read_policy(in, "p.qdp", m);
  CHECK(pol.action_at(0) == 0);
  CHECK(pol.offset[2] - pol.offset[1] == 2);
  CHECK(pol.action[pol.offset[1]] == 0);  // sorted by action
  CHECK(pol.probability[pol.offset[1]] == Rational(3, 4));
  CHECK(pol.probability[pol.offset[1] + 1] == Rational(1, 4));
  CHECK(pol.offset[3] == pol.offset[2]);
  std::ostringstream out;
  write_policy(out, m, pol);
  const std::string canonical =
      "qdecomp-policy 1\nstates 3\nactions 2\nd 0 0\np 1 0 3/4\np 1 1 1/4\n";
  CHECK(out.str() == canonical);
  std::istringstream again(canonical);
  const auto back = read_policy(again, "again.qdp", m);
  CHECK(back.offset == pol.offset);
  CHECK(back.action == pol.action);
  CHECK(back.probability == pol.probability);
  // deterministic policies
  const auto det = Policy<Rational>::deterministic(m, {1, 0, -1});
  std::ostringstream dout;
  write_policy(dout, m, det);
  CHECK(dout.str() == "qdecomp-policy 1\nstates 3\nactions 2\nd 0 1\nd 1 0\n");
}

TEST_CASE("CRLF line ends: a .qdm file reads as its LF twin (LineReader)", "[io]") {
  // tests/data/crlf/model_crlf.qdm is byte-exact (.gitattributes): every line ends in CRLF
  std::ifstream f(kData + "/crlf/model_crlf.qdm", std::ios::binary);
  std::stringstream raw;
  raw << f.rdbuf();
  const std::string crlf = raw.str();
  REQUIRE(crlf.find("\r\n") != std::string::npos);
  std::string lf;
  for (char c : crlf)
    if (c != '\r') lf += c;
  const auto from_crlf = read_model_file(kData + "/crlf/model_crlf.qdm");
  std::istringstream in(lf);
  const auto from_lf = read_model(in, "lf.qdm");
  std::ostringstream a, b;
  write_model(a, from_crlf);
  write_model(b, from_lf);
  CHECK(a.str() == b.str());
  CHECK(from_crlf.num_states() == 2);
  // a '\r' inside a line is still a control character, named with its column
  std::istringstream inner("qdecomp-model 1\nname ba\rse\n");
  CHECK_THROWS_WITH(read_model(inner, "m.qdm"), Catch::Contains("m.qdm:2: control character 0x0D"));
}

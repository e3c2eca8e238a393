// The double reader (read_model_file_double, src/mdp/model_io.hpp): bitwise the exact reader's
// model converted to double, on every model and malformed file of tests/data, on decimal
// models with rounded and exact numbers, and on random decimal models (RapidCheck); and which
// path it took where that is known.
#include <rapidcheck.h>
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <algorithm>
#include <bit>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "qdecomp/mdp/model_io.hpp"

using namespace qdecomp;
namespace fs = std::filesystem;

namespace {

bool same_bits(double x, double y) {
  return std::bit_cast<std::uint64_t>(x) == std::bit_cast<std::uint64_t>(y);
}

/// Every observable field, numbers bitwise.
void require_identical(const DecomposedMdp<double>& a, const DecomposedMdp<double>& b) {
  REQUIRE(a.num_states() == b.num_states());
  REQUIRE(a.num_actions() == b.num_actions());
  REQUIRE(a.component_names() == b.component_names());
  REQUIRE(a.action_names() == b.action_names());
  REQUIRE(a.state_names() == b.state_names());
  REQUIRE(a.name() == b.name());
  REQUIRE(same_bits(a.gamma(), b.gamma()));
  REQUIRE(a.representation_error() == b.representation_error());
  REQUIRE(a.num_entries() == b.num_entries());
  for (int s = 0; s < a.num_states(); ++s) {
    REQUIRE(a.is_terminal(s) == b.is_terminal(s));
    for (int x = 0; x < a.num_actions(); ++x)
      REQUIRE(a.declared_unavailable(s, x) == b.declared_unavailable(s, x));
  }
  for (std::int64_t p = 0; p <= a.num_pairs(); ++p)
    REQUIRE(a.row_offsets()[p] == b.row_offsets()[p]);
  for (std::int64_t e = 0; e < a.num_entries(); ++e) {
    REQUIRE(a.next_state(e) == b.next_state(e));
    REQUIRE(same_bits(a.probability(e), b.probability(e)));
    for (int j = 0; j < a.num_components(); ++j) REQUIRE(same_bits(a.reward(e, j), b.reward(e, j)));
  }
}

/// The outcome of a reader: the model, or the error message.
struct Outcome {
  std::optional<DecomposedMdp<double>> model;
  std::string error;
};
template <class F>
Outcome outcome(F&& f) {
  try {
    return {f(), ""};
  } catch (const InputError& e) {
    return {std::nullopt, e.what()};
  }
}

void compare_readers(const std::string& path, DoubleReadPath* taken = nullptr) {
  INFO(path);
  const Outcome slow = outcome([&] { return read_model_file(path).convert<double>(); });
  const Outcome quick = outcome([&] { return read_model_file_double(path, taken); });
  REQUIRE(slow.error == quick.error);
  REQUIRE(slow.model.has_value() == quick.model.has_value());
  if (slow.model) require_identical(*slow.model, *quick.model);
}

fs::path write_temp(const std::string& name, const std::string& text) {
  const fs::path p = fs::temp_directory_path() /
                     ("qdecomp_fastread_" + std::to_string(::getpid()) + "_" + name + ".qdm");
  std::ofstream(p) << text;
  return p;
}

}  // namespace

TEST_CASE("double reader: identical to the exact reader on every test model and malformed file",
          "[mdp][io][double]") {
  int files = 0;
  for (const char* dir : {"models", "malformed", "hostile"})
    for (const auto& e : fs::directory_iterator(fs::path(QDECOMP_TEST_DATA_DIR) / dir))
      if (e.path().extension() == ".qdm") {
        compare_readers(e.path().string());
        ++files;
      }
  CHECK(files > 80);
}

TEST_CASE("double reader: the fast path on decimal models - rounded or exact",
          "[mdp][io][double]") {
  const std::string head =
      "qdecomp-model 1\ngamma 0.9\nstates 3 a b end\nactions 2 go stay\ncomponents 2 x y\n"
      "terminal 2\n";
  DoubleReadPath taken = DoubleReadPath::exact;
  // 0.9 + 0.03 + 0.07 = 1 exactly as decimals; rewards rounded, negative zero, exponents
  const auto p1 =
      write_temp("rounded", head +
                                "t 0 0 1 0.9 -0 1e-3\nt 0 0 2 0.03 +2.5 -7E2\nt 0 0 0 0.07 0.1 0\n"
                                "t 0 1 0 1 1 1\nt 1 0 2 1. .5 3\nt 1 1 2 10e-1 0.0 -0.0\n");
  compare_readers(p1.string(), &taken);
  CHECK(taken == DoubleReadPath::rows);  // rows in order, (0, go)'s successors sorted here
  CHECK(read_model_file_double(p1.string()).representation_error() == 0x1p-53);
  // every number dyadic: no rounding, representation error 0 (gamma 1/2 too)
  const auto p2 =
      write_temp("exact",
                 "qdecomp-model 1\ngamma 0.5\nstates 2\nactions 1\ncomponents 1 r\nterminal 1\n"
                 "t 0 0 0 0.25 1.5\nt 0 0 1 0.75 -0.125\n");
  compare_readers(p2.string(), &taken);
  CHECK(taken == DoubleReadPath::rows);
  CHECK(read_model_file_double(p2.string()).representation_error() == 0);
  // a fraction, a 20-digit number, a sum off by 1e-19: the exact reader decides
  const auto p3 = write_temp("fraction", head +
                                             "t 0 0 1 1/3 0 0\nt 0 0 2 2/3 0 0\n"
                                             "t 0 1 0 1 1 1\nt 1 0 2 1 0 0\nt 1 1 2 1 0 0\n");
  compare_readers(p3.string(), &taken);
  CHECK(taken == DoubleReadPath::exact);
  const auto p4 = write_temp("off", head +
                                        "t 0 0 1 0.5 0 0\nt 0 0 2 0.4999999999999999999 0 0\n"
                                        "t 0 1 0 1 1 1\nt 1 0 2 1 0 0\nt 1 1 2 1 0 0\n");
  compare_readers(p4.string(), &taken);  // refused by both, with the exact reader's message
  CHECK(taken == DoubleReadPath::exact);
  // the rows of p1 out of pair order: the record path, the same model
  const auto p5 =
      write_temp("unordered", head +
                                  "t 0 1 0 1 1 1\nt 0 0 1 0.9 -0 1e-3\nt 0 0 2 0.03 +2.5 -7E2\n"
                                  "t 1 0 2 1. .5 3\nt 0 0 0 0.07 0.1 0\nt 1 1 2 10e-1 0.0 -0.0\n");
  compare_readers(p5.string(), &taken);
  CHECK(taken == DoubleReadPath::records);
  require_identical(read_model_file_double(p1.string()), read_model_file_double(p5.string()));
  // a duplicate successor inside an ordered row, a row summing to 1.03, an unavailable pair
  // with transitions, a pair without any: the exact reader's verdicts and messages
  const std::string bad[] = {
      "t 0 0 1 0.5 0 0\nt 0 0 1 0.5 0 0\nt 0 1 0 1 1 1\nt 1 0 2 1 0 0\nt 1 1 2 1 0 0\n",
      "t 0 0 1 0.5 0 0\nt 0 0 2 0.53 0 0\nt 0 1 0 1 1 1\nt 1 0 2 1 0 0\nt 1 1 2 1 0 0\n",
      "unavailable 1 1\nt 0 0 1 1 0 0\nt 0 1 0 1 1 1\nt 1 0 2 1 0 0\nt 1 1 2 1 0 0\n",
      "t 0 0 1 1 0 0\nt 0 1 0 1 1 1\nt 1 0 2 1 0 0\n",
      "unavailable 1 1\nt 0 0 1 1 0 0\nt 0 1 0 1 1 1\nt 1 0 2 1 0 0\nunavailable 1 1\n"};
  for (const auto& text : bad) {
    const auto p = write_temp("bad", head + text);
    compare_readers(p.string(), &taken);
    CHECK(taken == DoubleReadPath::exact);
    fs::remove(p);
  }
  for (const auto& p : {p1, p2, p3, p4, p5}) fs::remove(p);
}

TEST_CASE("double reader: random decimal models", "[mdp][io][double]") {
  // decimals with up to 17 significant digits and random exponents, rows completed so that the
  // decimals sum to exactly 1; both readers must agree bitwise
  rc::prop("fast == exact reader", [] {
    const int S = *rc::gen::inRange(2, 6);
    const int A = *rc::gen::inRange(1, 4);
    std::ostringstream o;
    o << "qdecomp-model 1\ngamma 0." << *rc::gen::inRange(1, 999999) << "\nstates " << S
      << "\nactions " << A << "\ncomponents 1 r\nterminal " << S - 1 << "\n";
    for (int s = 0; s < S - 1; ++s)
      for (int a = 0; a < A; ++a) {
        // probabilities: k / 10^d for d in 1..19, remaining mass on the terminal state
        const int d = *rc::gen::inRange(1, 20);
        std::uint64_t scale = 1;
        for (int i = 0; i < d; ++i) scale *= 10;
        const std::uint64_t k = *rc::gen::inRange<std::uint64_t>(1, scale);
        auto dec = [&](std::uint64_t v) {
          std::string t = std::to_string(v);
          if (static_cast<int>(t.size()) <= d) t = std::string(d - t.size() + 1, '0') + t;
          return t.substr(0, t.size() - d) + "." + t.substr(t.size() - d);
        };
        const int mant = *rc::gen::inRange(-999999, 999999);
        const int ex = *rc::gen::inRange(-30, 30);
        o << "t " << s << " " << a << " " << s << " " << dec(k) << " " << mant << "e" << ex << "\n";
        o << "t " << s << " " << a << " " << S - 1 << " " << dec(scale - k) << " "
          << *rc::gen::inRange(-1000, 1000) << ".25\n";
      }
    // the transition lines in order, each row's two lines swapped, or all lines shuffled
    std::string text = o.str();
    const int order = *rc::gen::inRange(0, 3);
    std::vector<std::string> lines;
    {
      std::istringstream in(text);
      for (std::string l; std::getline(in, l);) lines.push_back(l);
    }
    const auto first_t = static_cast<std::size_t>(
        std::find_if(lines.begin(), lines.end(),
                     [](const std::string& l) { return l.rfind("t ", 0) == 0; }) -
        lines.begin());
    if (order == 1)
      for (std::size_t i = first_t; i + 1 < lines.size(); i += 2) std::swap(lines[i], lines[i + 1]);
    if (order == 2) {
      std::mt19937 shuffle(*rc::gen::arbitrary<std::uint32_t>());
      std::shuffle(lines.begin() + static_cast<std::ptrdiff_t>(first_t), lines.end(), shuffle);
    }
    text.clear();
    for (const auto& l : lines) text += l + "\n";
    // in pair order: every row's lines consecutive and the rows increasing
    bool in_order = true;
    std::int64_t last = -1;
    for (std::size_t i = first_t; i < lines.size(); ++i) {
      std::istringstream f(lines[i].substr(2));
      std::int64_t s = 0, a = 0;
      f >> s >> a;
      const std::int64_t pair = s * A + a;
      in_order = in_order && pair >= last;
      last = pair;
    }
    const auto p = write_temp("rc", text);
    const Outcome slow = outcome([&] { return read_model_file(p.string()).convert<double>(); });
    DoubleReadPath taken = DoubleReadPath::exact;
    const Outcome quick = outcome([&] { return read_model_file_double(p.string(), &taken); });
    fs::remove(p);
    RC_ASSERT(slow.error == quick.error);
    RC_ASSERT(slow.model.has_value());
    RC_LOG() << text << " taken " << static_cast<int>(taken) << " in_order " << in_order;
    RC_ASSERT(taken == (in_order ? DoubleReadPath::rows : DoubleReadPath::records));
    require_identical(*slow.model, *quick.model);
  });
}

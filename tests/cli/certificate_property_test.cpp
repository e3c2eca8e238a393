// Issue 9, the general invariant as a property: on every generated model, every double value
// that `qdecomp solve` prints with a certified bound is within that bound of the --exact value,
// in CSV, JSON and table (tests/support/certificate_invariant.hpp), and the exit code is 0
// only when every certificate meets the request. The generator aims at the hard cases: exact
// ties between actions that differ in their components, near ties of 1e-17 to 1e-12, rewards
// spanning 30 orders of magnitude, gamma within 1e-6 of 1, gamma = 1 with zero-reward loops.
#include <rapidcheck/catch.h>
#include <catch2/catch.hpp>

#include <unistd.h>
#include <filesystem>
#include <string>

#include "qdecomp/mdp/model_io.hpp"
#include "support/certificate_invariant.hpp"

using namespace qdecomp;

namespace {

Rational power_of_ten(int e) {
  mpz_class p = 1;
  for (int i = 0; i < std::abs(e); ++i) p *= 10;
  return e >= 0 ? Rational(p) : Rational(mpz_class(1), p);
}

rc::Gen<DecomposedMdp<Rational>> gen_hard_model() {
  return rc::gen::exec([] {
    const int S = *rc::gen::inRange(1, 4), T = *rc::gen::inRange(1, 3);
    const int A = *rc::gen::inRange(1, 4), K = *rc::gen::inRange(1, 3);
    Rational gamma;
    switch (*rc::gen::inRange(0, 4)) {
      case 0:  // a small rational
        gamma = Rational(*rc::gen::inRange(1, 10), 10);
        break;
      case 1:  // within 1e-3 .. 1e-6 of 1
        gamma = 1 - power_of_ten(-*rc::gen::inRange(3, 7));
        break;
      default:  // gamma = 1: action 0 always reaches a terminal state (a proper policy exists)
        gamma = 1;
    }
    gamma.canonicalize();
    // per component a scale 10^e, e in [-15, 15]: huge and tiny rewards together
    std::vector<Rational> scale;
    for (int j = 0; j < K; ++j) scale.push_back(power_of_ten(*rc::gen::inRange(-15, 16)));
    const bool scaled = *rc::gen::arbitrary<bool>();
    std::vector<std::string> names;
    for (int j = 0; j < K; ++j) names.push_back("c" + std::to_string(j));
    DecomposedMdpBuilder<Rational> b(S + T, A, names);
    b.set_gamma(gamma);
    for (int t = 0; t < T; ++t) b.set_terminal(S + t);
    struct Row {
      std::vector<int> next;
      std::vector<Rational> p;
      std::vector<std::vector<Rational>> r;
    };
    for (int s = 0; s < S; ++s) {
      std::vector<Row> rows;
      for (int a = 0; a < A; ++a) {
        Row row;
        const int kind = a == 0 ? 0 : *rc::gen::inRange(0, 5);
        if (kind >= 3 && !rows.empty()) {
          // a copy of action 0's row: an exact tie with the components shifted (kind 3), or a
          // near tie of 1e-17 .. 1e-12 on one component (kind 4)
          row = rows[0];
          for (auto& r : row.r) {
            if (kind == 3 && K > 1) {
              const Rational d = Rational(*rc::gen::inRange(1, 4));
              r[0] += d;
              r[1] -= d;
            } else {
              r[0] +=
                  (*rc::gen::arbitrary<bool>() ? 1 : -1) * power_of_ten(-*rc::gen::inRange(12, 18));
            }
          }
        } else if (gamma == 1 && kind == 2) {
          row.next = {s};  // a zero-reward self-loop
          row.p = {Rational(1)};
          row.r = {std::vector<Rational>(K, Rational(0))};
        } else {
          const int n_total = S + T;
          const int support = *rc::gen::inRange(1, std::min(3, n_total) + 1);
          row.next = *rc::gen::unique<std::vector<int>>(support, rc::gen::inRange(0, n_total));
          if (gamma == 1 && a == 0) row.next = {S};  // a direct route to a terminal state
          std::vector<int> w;
          int total = 0;
          for (std::size_t i = 0; i < row.next.size(); ++i)
            total += w.emplace_back(*rc::gen::inRange(1, 6));
          for (std::size_t i = 0; i < row.next.size(); ++i) {
            Rational p(w[i], total);
            p.canonicalize();
            row.p.push_back(p);
            std::vector<Rational> r;
            for (int j = 0; j < K; ++j) {
              Rational x(*rc::gen::inRange(-6, 7), *rc::gen::inRange(1, 4));
              x.canonicalize();
              r.push_back(scaled ? x * scale[j] : x);
            }
            row.r.push_back(r);
          }
        }
        rows.push_back(row);
      }
      for (int a = 0; a < A; ++a)
        for (std::size_t i = 0; i < rows[a].next.size(); ++i) {
          std::vector<Rational> r = rows[a].r[i];
          for (auto& x : r) x.canonicalize();
          b.add_transition(s, a, rows[a].next[i], rows[a].p[i], std::span<const Rational>(r));
        }
    }
    return b.build();
  });
}

}  // namespace

TEST_CASE("every certified double value is within its printed bound of the exact value",
          "[certificate][cli][property]") {
  namespace fs = std::filesystem;
  const fs::path dir =
      fs::temp_directory_path() / ("qdecomp_invariant_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "model.qdm").string();
  int checked = 0, models = 0;
  rc::prop("double within its bound of --exact, in every format", [&] {
    const auto m = *gen_hard_model();
    write_model_file(path, m, "generated by certificate_property_test");
    const char* extra[] = {"", "--method vi", "--tolerance 1e-6", "--method gs",
                           "--method tvi --tolerance 1e-7"};
    const auto st =
        qdecomp::testing::check_certificate_invariant(path, extra[*rc::gen::inRange(0, 5)]);
    for (const auto& v : st.violations) RC_LOG() << v << "\n";
    RC_ASSERT(st.violations.empty());
    checked += st.checked;
    ++models;
  });
  fs::remove_all(dir);
  // the property must actually compare numbers (not only decline to certify)
  CHECK(checked >= 20 * models);
}

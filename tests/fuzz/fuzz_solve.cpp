// libFuzzer target for the double conversion and the solvers (docs/testing.md, "Fuzzing"; see
// README.md). Bytes go to read_model; a model it accepts that is small (<= 6 states, <= 3 actions,
// <= 3 components, <= 40 transitions) must either be refused by the double conversion with an
// InputError, or solved in double and in exact arithmetic, optimal and selfish, without any
// other exception, crash or sanitizer report. And the promise of every certificate must hold:
// every double value certified (accuracy certified-bound) is within its bound of the exact
// value whenever the exact solve is exact.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <string>

#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/solvers/components.hpp"

namespace {

using qdecomp::Accuracy;
using qdecomp::Rational;

[[noreturn]] void bug(const std::string& what) {
  std::fprintf(stderr, "fuzz_solve: %s\n", what.c_str());
  std::abort();
}

/// |x - exact| <= bound, decided in rationals; an infinite bound claims nothing.
bool within(double x, const Rational& exact, double bound) {
  if (bound == std::numeric_limits<double>::infinity()) return true;
  if (!std::isfinite(x) || !(bound >= 0)) return false;
  return abs(qdecomp::from_double_exact(x) - exact) <= qdecomp::from_double_exact(bound);
}

void check_components(const qdecomp::DecomposedMdp<Rational>& m,
                      const qdecomp::DecomposedMdp<double>& d, const qdecomp::OptimalOptions& o) {
  const auto xo = qdecomp::optimal_components(m);
  const auto dop = qdecomp::optimal_components(d, o);
  const int S = m.num_states(), A = m.num_actions(), K = m.num_components();
  if (xo.total.certificate.accuracy == Accuracy::exact &&
      dop.total.certificate.accuracy == Accuracy::certified_bound)
    for (int s = 0; s < S; ++s) {
      if (!within(dop.total.v[s], xo.total.v[s], dop.total.certificate.bound))
        bug("V* outside its certified bound");
      for (int a = 0; a < A; ++a)
        if (m.is_available(s, a) &&
            !within(dop.total.Q(s, a), xo.total.Q(s, a), dop.total.certificate.bound))
          bug("Q* outside its certified bound");
    }
  if (xo.components.certificate.accuracy == Accuracy::exact &&
      dop.components.certificate.accuracy == Accuracy::certified_bound)
    for (int j = 0; j < K; ++j)
      for (int s = 0; s < S; ++s)
        if (!within(dop.components.V(j, s), xo.components.V(j, s),
                    dop.components.component_bound[j]))
          bug("Q*_j outside its certified bound");
  const auto xs = qdecomp::selfish_components(m);
  const auto ds = qdecomp::selfish_components(d, o);
  if (xs.selfish.size() == ds.selfish.size())
    for (std::size_t j = 0; j < xs.selfish.size(); ++j)
      if (xs.selfish[j].certificate.accuracy == Accuracy::exact &&
          ds.selfish[j].certificate.accuracy == Accuracy::certified_bound)
        for (int s = 0; s < S; ++s)
          if (!within(ds.selfish[j].v[s], xs.selfish[j].v[s], ds.selfish[j].certificate.bound))
            bug("Q~_j outside its certified bound");
  if (xs.policy_values.certificate.accuracy == Accuracy::exact &&
      ds.policy_values.certificate.accuracy == Accuracy::certified_bound)
    for (int j = 0; j < K; ++j)
      for (int s = 0; s < S; ++s)
        if (!within(ds.policy_values.V(j, s), xs.policy_values.V(j, s),
                    ds.policy_values.component_bound[j]))
          bug("V^pi~_j outside its certified bound");
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > 4096) return 0;
  const std::string bytes(reinterpret_cast<const char*>(data), size);
  qdecomp::DecomposedMdp<Rational> m;
  try {
    std::istringstream in(bytes);
    m = qdecomp::read_model(in, "fuzz");
  } catch (const qdecomp::InputError&) {
    return 0;  // the reader's own fuzzer covers rejections
  }
  if (m.num_states() > 6 || m.num_actions() > 3 || m.num_components() > 3 || m.num_entries() > 40)
    return 0;
  qdecomp::DecomposedMdp<double> d;
  try {
    d = m.convert<double>();
  } catch (const qdecomp::InputError&) {
    return 0;  // a number that does not survive conversion: refused, as documented
  }
  // the double solver's method and scheme from the input's length: policy iteration and each
  // value-iteration scheme (optimal.hpp), every one held to the same invariant
  qdecomp::OptimalOptions o;
  switch (size % 4) {
    case 0:
      break;
    case 1:
      o.method = qdecomp::OptimalMethod::value_iteration;
      break;
    case 2:
      o.method = qdecomp::OptimalMethod::value_iteration;
      o.scheme = qdecomp::ValueIterationScheme::gauss_seidel;
      break;
    default:
      o.method = qdecomp::OptimalMethod::value_iteration;
      o.scheme = qdecomp::ValueIterationScheme::topological;
  }
  try {
    check_components(m, d, o);
  } catch (const qdecomp::InputError& e) {
    bug(std::string("a model accepted by the reader and the conversion made a solver throw: ") +
        e.what());
  }
  return 0;
}

#include "qdecomp/learn/learner.hpp"

#include <cstring>

namespace qdecomp::learn {

const char* method_name(LearnMethod m) {
  switch (m) {
    case LearnMethod::local_q:
      return "local-q";
    case LearnMethod::local_sarsa:
      return "local-sarsa";
    case LearnMethod::global_q:
      return "global-q";
    case LearnMethod::global_sarsa:
      return "global-sarsa";
  }
  return "?";
}

LearnMethod parse_method(std::string_view name) {
  for (LearnMethod m : {LearnMethod::local_q, LearnMethod::local_sarsa, LearnMethod::global_q,
                        LearnMethod::global_sarsa})
    if (name == method_name(m)) return m;
  throw InputError("method: unknown method '" + std::string(name) +
                   "' (expected local-q, local-sarsa, global-q or global-sarsa)");
}

namespace {
struct Fnv {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  void bytes(const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) {
      h ^= c[i];
      h *= 0x100000001b3ULL;
    }
  }
  template <class T>
  void value(const T& x) {
    bytes(&x, sizeof x);
  }
};

template <class Scalar, class F>
std::uint64_t hash_common(const LearnResult<Scalar>& r, F&& scalar) {
  Fnv f;
  f.value(static_cast<int>(r.method));
  f.value(r.steps);
  f.value(r.episodes);
  f.value(r.num_states);
  f.value(r.num_actions);
  f.value(r.num_tables);
  for (const auto& x : r.q) scalar(f, x);
  for (auto n : r.visits) f.value(n);
  for (int a : r.greedy) f.value(a);
  return f.h;
}
}  // namespace

std::uint64_t hash_result(const LearnResult<double>& r) {
  return hash_common(r, [](Fnv& f, double x) {
    std::uint64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    f.value(bits);
  });
}

std::uint64_t hash_result(const LearnResult<Rational>& r) {
  return hash_common(r, [](Fnv& f, const Rational& x) {
    const std::string s = format_rational(x);
    f.bytes(s.data(), s.size());
    f.value('|');
  });
}

}  // namespace qdecomp::learn

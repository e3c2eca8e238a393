#pragma once
// Implementation of decomposed_mdp.hpp (templates), included at its end. Including this file
// alone includes decomposed_mdp.hpp first (its #pragma once stops the cycle), so that the
// file compiles by itself.
#include <cfloat>
#include <sstream>

#include "qdecomp/mdp/decomposed_mdp.hpp"

namespace qdecomp {
namespace detail {

template <class Scalar>
std::string show(const Scalar& x) {
  return ScalarTraits<Scalar>::format(x);
}

/// "probability 0.3" style, plus the decimal value for exact fractions.
inline std::string show_with_decimal(const Rational& x) {
  std::string s = abbreviated(format_rational(x));
  if (x.get_den() != 1) {
    std::ostringstream os;
    os.precision(17);
    os << to_double_nearest(x);
    s += " (~" + os.str() + ")";
  }
  return s;
}
inline std::string show_with_decimal(double x) {
  return ScalarTraits<double>::format(x);
}

}  // namespace detail

template <class Scalar>
DecomposedMdpBuilder<Scalar>::DecomposedMdpBuilder(int num_states, int num_actions,
                                                   std::vector<std::string> component_names) {
  if (num_states <= 0)
    throw InputError("DecomposedMdpBuilder: states must be >= 1, got " +
                     std::to_string(num_states));
  if (num_actions <= 0)
    throw InputError("DecomposedMdpBuilder: actions must be >= 1, got " +
                     std::to_string(num_actions));
  if (component_names.empty())
    throw InputError("DecomposedMdpBuilder: at least one reward component is required");
  if (static_cast<std::int64_t>(num_states) * num_actions > (std::int64_t{1} << 40))
    throw InputError("DecomposedMdpBuilder: states*actions too large");
  for (std::size_t j = 0; j < component_names.size(); ++j) {
    if (component_names[j].empty())
      throw InputError("DecomposedMdpBuilder: component " + std::to_string(j) +
                       " has an empty name");
    for (std::size_t i = 0; i < j; ++i)
      if (component_names[i] == component_names[j])
        throw InputError("DecomposedMdpBuilder: duplicate component name '" + component_names[j] +
                         "'");
  }
  model_.num_states_ = num_states;
  model_.num_actions_ = num_actions;
  model_.component_names_ = std::move(component_names);
  model_.action_names_.resize(num_actions);
  for (int a = 0; a < num_actions; ++a) model_.action_names_[a] = "a" + std::to_string(a);
  model_.terminal_.assign(num_states, 0);
}

template <class Scalar>
DecomposedMdpBuilder<Scalar>& DecomposedMdpBuilder<Scalar>::set_name(std::string name) {
  model_.name_ = std::move(name);
  return *this;
}

template <class Scalar>
DecomposedMdpBuilder<Scalar>& DecomposedMdpBuilder<Scalar>::set_gamma(const Scalar& gamma) {
  // written so that NaN fails: !(0 < gamma && gamma <= 1)
  if (!(gamma > 0 && gamma <= 1))
    throw InputError("gamma: must be in (0, 1], got " + detail::show(gamma));
  model_.gamma_ = gamma;
  if constexpr (ScalarTraits<Scalar>::is_exact) model_.gamma_.canonicalize();
  gamma_set_ = true;
  return *this;
}

template <class Scalar>
DecomposedMdpBuilder<Scalar>& DecomposedMdpBuilder<Scalar>::set_action_names(
    std::vector<std::string> names) {
  if (static_cast<int>(names.size()) != model_.num_actions_)
    throw InputError("action names: " + std::to_string(names.size()) + " given for " +
                     std::to_string(model_.num_actions_) + " actions");
  for (std::size_t a = 0; a < names.size(); ++a) {
    if (names[a].empty())
      throw InputError("action names: action " + std::to_string(a) + " has an empty name");
    for (std::size_t b = 0; b < a; ++b)
      if (names[a] == names[b]) throw InputError("action names: duplicate name '" + names[a] + "'");
  }
  model_.action_names_ = std::move(names);
  return *this;
}

template <class Scalar>
DecomposedMdpBuilder<Scalar>& DecomposedMdpBuilder<Scalar>::set_state_names(
    std::vector<std::string> names) {
  if (!names.empty() && static_cast<int>(names.size()) != model_.num_states_)
    throw InputError("state names: " + std::to_string(names.size()) + " given for " +
                     std::to_string(model_.num_states_) + " states");
  model_.state_names_ = std::move(names);
  return *this;
}

template <class Scalar>
DecomposedMdpBuilder<Scalar>& DecomposedMdpBuilder<Scalar>::set_terminal(int s, bool terminal) {
  if (s < 0 || s >= model_.num_states_)
    throw InputError("terminal: state s=" + std::to_string(s) + " out of range [0, " +
                     std::to_string(model_.num_states_) + ")");
  model_.terminal_[s] = terminal ? 1 : 0;
  return *this;
}

template <class Scalar>
DecomposedMdpBuilder<Scalar>& DecomposedMdpBuilder<Scalar>::set_unavailable(int s, int a) {
  if (s < 0 || s >= model_.num_states_ || a < 0 || a >= model_.num_actions_)
    throw InputError("unavailable: (s=" + std::to_string(s) + ", a=" + std::to_string(a) +
                     ") out of range");
  if (model_.declared_unavailable_.empty())
    model_.declared_unavailable_.assign(model_.num_pairs(), 0);
  model_.declared_unavailable_[model_.pair(s, a)] = 1;
  return *this;
}

template <class Scalar>
void DecomposedMdpBuilder<Scalar>::reserve(std::size_t entries) {
  pending_.reserve(entries);
  pending_probability_.reserve(entries);
  pending_reward_.reserve(entries * model_.component_names_.size());
}

template <class Scalar>
std::string DecomposedMdpBuilder<Scalar>::where(int s, int a, int line) const {
  std::string w = "transition (s=" + std::to_string(s) + ", a=" + std::to_string(a) + ")";
  if (line > 0) w = "line " + std::to_string(line) + ": " + w;
  return w;
}

template <class Scalar>
void DecomposedMdpBuilder<Scalar>::check_transition(int s, int a, int next,
                                                    const Scalar& probability,
                                                    std::span<const Scalar> rewards,
                                                    int line) const {
  const int S = model_.num_states_, A = model_.num_actions_, K = num_components();
  std::string prefix = line > 0 ? "line " + std::to_string(line) + ": " : std::string();
  if (s < 0 || s >= S)
    throw InputError(prefix + "transition: state s=" + std::to_string(s) + " out of range [0, " +
                     std::to_string(S) + ")");
  if (a < 0 || a >= A)
    throw InputError(prefix + "transition (s=" + std::to_string(s) + "): action a=" +
                     std::to_string(a) + " out of range [0, " + std::to_string(A) + ")");
  if (next < 0 || next >= S)
    throw InputError(where(s, a, line) + ": next state " + std::to_string(next) +
                     " out of range [0, " + std::to_string(S) + ")");
  if (!(probability > 0))
    throw InputError(where(s, a, line) + " -> " + std::to_string(next) + ": probability " +
                     detail::show(probability) +
                     " must be positive (omit zero-probability entries)");
  if (!(probability <= 1))
    throw InputError(where(s, a, line) + " -> " + std::to_string(next) + ": probability " +
                     detail::show(probability) + " exceeds 1");
  if (static_cast<int>(rewards.size()) != K)
    throw InputError(where(s, a, line) + " -> " + std::to_string(next) + ": " +
                     std::to_string(rewards.size()) + " rewards given for " + std::to_string(K) +
                     " components");
  for (int j = 0; j < K; ++j)
    if (!ScalarTraits<Scalar>::is_finite(rewards[j]))
      throw InputError(where(s, a, line) + " -> " + std::to_string(next) +
                       ": reward of component '" + model_.component_names_[j] +
                       "' is not finite (" + detail::show(rewards[j]) + ")");
}

template <class Scalar>
void DecomposedMdpBuilder<Scalar>::push_pending(int s, int a, int next, int line) {
  if (rows_set_) throw InputError("DecomposedMdpBuilder: add_transition after set_rows");
  pending_.push_back(
      {model_.pair(s, a), next, line, static_cast<std::int64_t>(pending_probability_.size()) - 1});
  if constexpr (ScalarTraits<Scalar>::is_exact) {
    // mpq_class(n, d) is not reduced; GMP arithmetic needs canonical operands.
    pending_probability_.back().canonicalize();
    for (std::size_t i = pending_reward_.size() - num_components(); i < pending_reward_.size(); ++i)
      pending_reward_[i].canonicalize();
  }
}

template <class Scalar>
DecomposedMdpBuilder<Scalar>& DecomposedMdpBuilder<Scalar>::add_transition(
    int s, int a, int next, Scalar probability, std::span<const Scalar> rewards, int line) {
  check_transition(s, a, next, probability, rewards, line);
  pending_probability_.push_back(std::move(probability));
  pending_reward_.insert(pending_reward_.end(), rewards.begin(), rewards.end());
  push_pending(s, a, next, line);
  return *this;
}

template <class Scalar>
DecomposedMdpBuilder<Scalar>& DecomposedMdpBuilder<Scalar>::add_transition(
    int s, int a, int next, Scalar probability, std::vector<Scalar>&& rewards, int line) {
  check_transition(s, a, next, probability, std::span<const Scalar>(rewards), line);
  pending_probability_.push_back(std::move(probability));
  pending_reward_.insert(pending_reward_.end(), std::make_move_iterator(rewards.begin()),
                         std::make_move_iterator(rewards.end()));
  push_pending(s, a, next, line);
  return *this;
}

template <class Scalar>
DecomposedMdpBuilder<Scalar>& DecomposedMdpBuilder<Scalar>::set_rows(
    std::vector<std::int64_t> row_offset, std::vector<int> next, std::vector<Scalar> probability,
    std::vector<Scalar> reward) {
  if (rows_set_ || !pending_.empty())
    throw InputError("DecomposedMdpBuilder: set_rows after add_transition or set_rows");
  model_.row_offset_ = std::move(row_offset);
  model_.next_ = std::move(next);
  model_.probability_ = std::move(probability);
  model_.reward_ = std::move(reward);
  if constexpr (ScalarTraits<Scalar>::is_exact) {
    for (auto& x : model_.probability_) x.canonicalize();
    for (auto& x : model_.reward_) x.canonicalize();
  }
  rows_set_ = true;
  return *this;
}

template <class Scalar>
void DecomposedMdpBuilder<Scalar>::check_rows() const {
  const DecomposedMdp<Scalar>& m = model_;
  const std::int64_t P = m.num_pairs(), n = static_cast<std::int64_t>(m.next_.size());
  const int A = m.num_actions_, K = num_components();
  if (static_cast<std::int64_t>(m.row_offset_.size()) != P + 1 || m.row_offset_[0] != 0 ||
      m.row_offset_[P] != n || static_cast<std::int64_t>(m.probability_.size()) != n ||
      static_cast<std::int64_t>(m.reward_.size()) != n * K)
    throw InputError("DecomposedMdpBuilder: set_rows: array sizes do not match (" +
                     std::to_string(m.row_offset_.size()) + " row offsets for " +
                     std::to_string(P) + " pairs, " + std::to_string(n) + " entries)");
  for (std::int64_t p = 0; p < P; ++p)
    if (m.row_offset_[p + 1] < m.row_offset_[p])
      throw InputError("DecomposedMdpBuilder: set_rows: row offsets decrease at pair " +
                       std::to_string(p));
  for (std::int64_t p = 0; p < P; ++p) {
    const std::int64_t b = m.row_offset_[p], e = m.row_offset_[p + 1];
    const int s = static_cast<int>(p / A), a = static_cast<int>(p % A);
    if (b == e) continue;
    if (m.terminal_[s])
      throw InputError(where(s, a, 0) + ": state " + std::to_string(s) +
                       " is terminal and must have no transitions");
    if (!m.declared_unavailable_.empty() && m.declared_unavailable_[p])
      throw InputError(where(s, a, 0) + ": action is declared unavailable but has transitions");
    for (std::int64_t i = b; i < e; ++i) {
      check_transition(s, a, m.next_[i], m.probability_[i],
                       std::span<const Scalar>(m.reward_.data() + i * K, K), 0);
      if (i > b && m.next_[i] == m.next_[i - 1])
        throw InputError(where(s, a, 0) + ": duplicate entry for next state " +
                         std::to_string(m.next_[i]));
      if (i > b && m.next_[i] < m.next_[i - 1])
        throw InputError(where(s, a, 0) + ": set_rows: entries not sorted by next state");
    }
  }
}

template <class Scalar>
DecomposedMdpBuilder<Scalar>& DecomposedMdpBuilder<Scalar>::set_representation_error(
    double relative_error) {
  if (!(relative_error >= 0 && relative_error <= 0x1p-20))
    throw InputError("representation error: must be in [0, 2^-20], got " +
                     detail::show(relative_error));
  model_.representation_error_ = relative_error;
  return *this;
}

template <class Scalar>
DecomposedMdp<Scalar> DecomposedMdpBuilder<Scalar>::build() {
  if (!gamma_set_) throw InputError("gamma: not set");
  DecomposedMdp<Scalar>& m = model_;
  const int A = m.num_actions_;
  if (rows_set_) {
    check_rows();
  } else {
    const int K = num_components();
    const auto before = [](const Pending& x, const Pending& y) {
      return x.pair != y.pair ? x.pair < y.pair : x.next < y.next;
    };
    // Readers and generators usually add rows in order: then no sort and no permutation.
    if (!std::is_sorted(pending_.begin(), pending_.end(), before))
      std::sort(pending_.begin(), pending_.end(), before);
    const std::size_t n = pending_.size();
    m.row_offset_.assign(m.num_pairs() + 1, 0);
    m.next_.resize(n);
    bool identity = true;
    for (std::size_t e = 0; e < n; ++e) {
      const Pending& t = pending_[e];
      const int s = static_cast<int>(t.pair / A), a = static_cast<int>(t.pair % A);
      if (e > 0 && pending_[e - 1].pair == t.pair && pending_[e - 1].next == t.next) {
        std::string lines;
        if (t.line > 0 && pending_[e - 1].line > 0)
          lines = " (lines " + std::to_string(std::min(t.line, pending_[e - 1].line)) + " and " +
                  std::to_string(std::max(t.line, pending_[e - 1].line)) + ")";
        throw InputError(where(s, a, 0) + ": duplicate entry for next state " +
                         std::to_string(t.next) + lines);
      }
      if (m.terminal_[s])
        throw InputError(where(s, a, t.line) + ": state " + std::to_string(s) +
                         " is terminal and must have no transitions");
      if (!m.declared_unavailable_.empty() && m.declared_unavailable_[t.pair])
        throw InputError(where(s, a, t.line) +
                         ": action is declared unavailable but has transitions");
      m.row_offset_[t.pair + 1]++;
      m.next_[e] = t.next;
      identity = identity && t.index == static_cast<std::int64_t>(e);
    }
    // Move the numbers into their final arrays, each constructed once.
    if (identity) {
      m.probability_ = std::move(pending_probability_);
      m.reward_ = std::move(pending_reward_);
    } else {
      m.probability_.clear();
      m.probability_.reserve(n);
      m.reward_.clear();
      m.reward_.reserve(n * K);
      for (std::size_t e = 0; e < n; ++e) {
        const std::int64_t i = pending_[e].index;
        m.probability_.push_back(std::move(pending_probability_[i]));
        for (int j = 0; j < K; ++j) m.reward_.push_back(std::move(pending_reward_[i * K + j]));
      }
    }
    for (std::int64_t p = 0; p < m.num_pairs(); ++p) m.row_offset_[p + 1] += m.row_offset_[p];
  }
  // first source line of each pair, for messages
  auto first_line = [&](std::int64_t p) {
    std::int64_t b = m.row_offset_[p];
    return b < static_cast<std::int64_t>(pending_.size()) ? pending_[b].line : 0;
  };
  for (int s = 0; s < m.num_states_; ++s) {
    if (m.terminal_[s]) continue;
    int available = 0;
    for (int a = 0; a < A; ++a) {
      const std::int64_t p = m.pair(s, a);
      const std::int64_t b = m.row_offset_[p], e = m.row_offset_[p + 1];
      if (b == e) {
        if (m.declared_unavailable_.empty() || !m.declared_unavailable_[p])
          throw InputError("transition (s=" + std::to_string(s) + ", a=" + std::to_string(a) +
                           "): no transitions; add them or declare the action unavailable");
        continue;
      }
      ++available;
      Scalar sum(0);
      for (std::int64_t i = b; i < e; ++i) sum += m.probability_[i];
      bool ok;
      if constexpr (ScalarTraits<Scalar>::is_exact) {
        ok = sum == 1;
      } else {
        ok = std::abs(sum - 1.0) <= kProbabilitySumTolerance;
      }
      if (!ok) {
        std::string must =
            ScalarTraits<Scalar>::is_exact ? "must be exactly 1" : "must be 1 within 1e-12";
        throw InputError(where(s, a, first_line(p)) + ": probabilities sum to " +
                         detail::show_with_decimal(sum) + " (" + must + ")");
      }
    }
    if (available == 0)
      throw InputError("state s=" + std::to_string(s) +
                       ": no action available in a non-terminal state");
  }
  pending_ = {};
  pending_probability_ = {};
  pending_reward_ = {};
  return std::move(m);
}

template <class Scalar>
template <class To>
DecomposedMdp<To> DecomposedMdp<Scalar>::convert() const {
  if constexpr (std::is_same_v<To, double> && !std::is_same_v<Scalar, double>)
    if (!double_conversion_issue_.empty()) throw InputError(double_conversion_issue_);
  DecomposedMdp<To> out;
  out.num_states_ = num_states_;
  out.num_actions_ = num_actions_;
  out.name_ = name_;
  out.component_names_ = component_names_;
  out.action_names_ = action_names_;
  out.state_names_ = state_names_;
  out.terminal_ = terminal_;
  out.declared_unavailable_ = declared_unavailable_;
  out.row_offset_ = row_offset_;
  out.next_ = next_;
  auto cv = [](const Scalar& x) -> To {
    if constexpr (std::is_same_v<Scalar, To>) {
      return x;
    } else if constexpr (std::is_same_v<To, double>) {
      return ScalarTraits<Scalar>::to_double(x);
    } else {
      return from_double_exact(x);
    }
  };
  out.gamma_ = cv(gamma_);
  if constexpr (std::is_same_v<To, double> && !std::is_same_v<Scalar, double>) {
    // gamma must stay what it is: in (0, 1) stays in (0, 1), a normal double (models built
    // without the reader; the reader names the line, double_conversion_issue)
    if (!(out.gamma_ >= DBL_MIN) || (out.gamma_ == 1 && gamma_ != 1))
      throw InputError("convert to double: gamma " + abbreviated(format_rational(gamma_)) +
                       " does not survive conversion to double (it would become " +
                       detail::show(out.gamma_) + "): solve it exactly with --exact");
  }
  out.probability_.resize(probability_.size());
  out.reward_.resize(reward_.size());
  bool rounded = false;
  for (std::size_t e = 0; e < probability_.size(); ++e) {
    out.probability_[e] = cv(probability_[e]);
    if constexpr (std::is_same_v<To, double> && !std::is_same_v<Scalar, double>) {
      if (!(out.probability_[e] >= DBL_MIN))
        throw InputError("convert to double: probability " +
                         abbreviated(format_rational(probability_[e])) +
                         " underflows (not a normal double): solve it exactly with --exact");
      rounded = rounded || Rational(out.probability_[e]) != probability_[e];
    }
  }
  for (std::size_t e = 0; e < reward_.size(); ++e) {
    out.reward_[e] = cv(reward_[e]);
    if constexpr (std::is_same_v<To, double> && !std::is_same_v<Scalar, double>) {
      if (!std::isfinite(out.reward_[e]))
        throw InputError("convert to double: reward " + abbreviated(format_rational(reward_[e])) +
                         " overflows: solve it exactly with --exact, or rescale");
      if (reward_[e] != 0 && !(std::abs(out.reward_[e]) >= DBL_MIN))
        throw InputError("convert to double: reward " + abbreviated(format_rational(reward_[e])) +
                         " underflows (not a normal double, or 0): solve it exactly with --exact, "
                         "or rescale");
      rounded = rounded || Rational(out.reward_[e]) != reward_[e];
    }
  }
  if constexpr (std::is_same_v<To, double> && !std::is_same_v<Scalar, double>) {
    rounded = rounded || Rational(out.gamma_) != gamma_;
    out.representation_error_ = rounded ? ScalarTraits<double>::conversion_error : 0.0;
  } else {
    out.representation_error_ = representation_error_;
  }
  return out;
}

extern template class DecomposedMdp<double>;
extern template class DecomposedMdp<Rational>;
extern template class DecomposedMdpBuilder<double>;
extern template class DecomposedMdpBuilder<Rational>;

}  // namespace qdecomp

#include "qdecomp/mdp/interchange.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <istream>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <ostream>
#include <set>
#include <sstream>
#include <tuple>

#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/integer_text.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/mdp/option_names.hpp"
#include "qdecomp/mdp/transform.hpp"

namespace qdecomp {
namespace {

/// The expected reward of each component over the row of pair p.
std::vector<Rational> expected_rewards(const DecomposedMdp<Rational>& m,
                                       DecomposedMdp<Rational>::Index p) {
  std::vector<Rational> r(m.num_components(), Rational(0));
  for (auto e = m.row_begin(p); e < m.row_end(p); ++e)
    for (int j = 0; j < m.num_components(); ++j) r[j] += m.probability(e) * m.reward(e, j);
  return r;
}

/// Whether some row has rewards that differ between its successors.
bool has_transition_rewards(const DecomposedMdp<Rational>& m) {
  for (DecomposedMdp<Rational>::Index p = 0; p < m.num_pairs(); ++p)
    for (auto e = m.row_begin(p); e + 1 < m.row_end(p); ++e)
      for (int j = 0; j < m.num_components(); ++j)
        if (m.reward(e, j) != m.reward(e + 1, j)) return true;
  return false;
}

/// The discount of a model read from a format that has none: the option, else the file's
/// qdecomp comment, else an InputError asking for it.
Rational discount_of(const InterchangeReadOptions& options, const std::optional<Rational>& file,
                     const std::string& source, const std::string& format_holds,
                     const std::string& comment) {
  if (options.gamma) return *options.gamma;
  if (file) return *file;
  throw InputError(source + ": " + format_holds + " no discount and the file has no '" + comment +
                   "' comment: give it (" + option_names().gamma + ")");
}

/// Whether `x` can stand as one whitespace-separated token of DRN or PRISM: not empty, no
/// space, tab, other control byte or DEL (bytes >= 0x80 of UTF-8 are kept).
bool is_token(const std::string& x) {
  return !x.empty() && std::none_of(x.begin(), x.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u <= 0x20 || u == 0x7f;
  });
}

/// Refuses, naming it, a model whose names the text formats could not read back as written:
/// components, actions and states must be tokens, the model name free of control bytes and
/// of surrounding spaces.
void check_names(const DecomposedMdp<Rational>& m, const std::string& format) {
  for (const auto& c : m.component_names())
    if (!is_token(c))
      throw InputError(format + ": component name '" + c +
                       "' is not a token (a space or control character in it)");
  for (const auto& a : m.action_names())
    if (!is_token(a) || a == "__NOLABEL__")
      throw InputError(format + ": action name '" + a + "' cannot be a choice label");
  for (const auto& s : m.state_names())
    if (!is_token(s)) throw InputError(format + ": state name '" + s + "' is not a token");
  const std::string& n = m.name();
  if (std::any_of(n.begin(), n.end(),
                  [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; }) ||
      (!n.empty() && (n.front() == ' ' || n.back() == ' ')))
    throw InputError(format + ": the model name '" + n +
                     "' has a control character or surrounding spaces");
}

/// What replacing per-transition rewards by their expectations does to the references.
std::string expected_reward_consequence(const DecomposedMdp<Rational>& m) {
  if (m.gamma() != 1)
    return "every reference value is unchanged; a learner sampling rewards from the file sees "
           "less noise";
  return "with gamma = 1 the value of every proper policy is unchanged, but the analysis of "
         "improper policies can differ: a cycle whose rewards cancel only in expectation becomes "
         "a zero-reward cycle; keep the .qdm for such models";
}

/// The name of the extra reward model that holds the sum of the components: "total", or with
/// underscores appended until no component has it.
std::string total_reward_name(const DecomposedMdp<Rational>& m) {
  std::string t = "total";
  const auto& c = m.component_names();
  while (std::find(c.begin(), c.end(), t) != c.end()) t += "_";
  return t;
}

/// Drops the reward model `total` (the writers' sum of the components) from `names` and from
/// each reward vector, after checking that it is their sum; `fail` reports a mismatch.
template <class Fail>
void drop_total_reward(std::vector<std::string>& names, const std::string& total,
                       std::vector<std::vector<Rational>*> rewards, Fail fail) {
  const auto it = std::find(names.begin(), names.end(), total);
  if (it == names.end()) fail("the total reward model '" + total + "' is not declared");
  const auto t = static_cast<std::size_t>(it - names.begin());
  for (auto* r : rewards) {
    r->resize(names.size(), Rational(0));
    Rational sum(0);
    for (std::size_t j = 0; j < r->size(); ++j)
      if (j != t) sum += (*r)[j];
    if (sum != (*r)[t])
      fail("reward model '" + total + "' is " + format_rational((*r)[t]) +
           ", not the sum of the others (" + format_rational(sum) + ")");
    r->erase(r->begin() + static_cast<std::ptrdiff_t>(t));
  }
  names.erase(it);
}

bool default_state_names(const DecomposedMdp<Rational>& m) {
  if (m.state_names().empty()) return true;
  for (int s = 0; s < m.num_states(); ++s)
    if (m.state_names()[s] != std::to_string(s)) return false;
  return true;
}

std::vector<std::string> split_ws(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream is(line);
  for (std::string t; is >> t;) out.push_back(t);
  return out;
}

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

/// FNV-1a 64 of a file's bytes, as 16 hex digits: the PRISM set's fingerprint of each file.
std::string file_fingerprint(std::string_view bytes) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  static const char* hex = "0123456789abcdef";
  std::string out(16, '0');
  for (int i = 15; i >= 0; --i, h >>= 4) out[i] = hex[h & 15];
  return out;
}

/// A decimal integer >= 0 that fits in a long long (the whole text: digits only, the one integer
/// grammar of mdp/integer_text.hpp without the sign), or nothing.
std::optional<long long> parse_nonnegative(const std::string& text) {
  if (text.empty() ||
      !std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; }))
    return std::nullopt;
  try {
    return static_cast<long long>(
        parse_decimal_integer("", text, 0, std::numeric_limits<long long>::max()));
  } catch (const InputError&) {
    return std::nullopt;
  }
}

/// Action indices of choice labels. With the qdecomp-action-names comment (`names`, the model's
/// actions in index order) a label is one of the names, or, when the writer labelled choices by
/// index (`by_index`: the comment '# qdecomp-action-labels index', written when some name is not
/// an identifier of the format), exactly "a<index>" with the index in canonical decimal (no
/// leading zero) and nothing else, so that an action named "a1" is never taken for index 1.
/// Without the comment, actions are the labels in order of first appearance (unlabelled
/// choices: "c<k>", k the position).
class ActionNames {
 public:
  ActionNames(std::vector<std::string> declared, bool by_index)
      : names_(std::move(declared)), by_index_(by_index) {
    fixed_ = !names_.empty();
    for (std::size_t a = 0; a < names_.size(); ++a) index_[names_[a]] = static_cast<int>(a);
  }
  /// The index of `label` (already defaulted to "c<k>" when empty), or -1 when it is not a
  /// declared action.
  int of(const std::string& label) {
    if (by_index_) {
      const std::string digits = label.size() > 1 && label[0] == 'a' ? label.substr(1) : "";
      const auto a = parse_nonnegative(digits);
      if (!a || (digits.size() > 1 && digits[0] == '0') ||
          *a >= static_cast<long long>(names_.size()))
        return -1;
      return static_cast<int>(*a);
    }
    if (const auto it = index_.find(label); it != index_.end()) return it->second;
    if (fixed_) return -1;
    index_[label] = static_cast<int>(names_.size());
    names_.push_back(label);
    return index_[label];
  }
  const std::vector<std::string>& names() const { return names_; }
  bool by_index() const { return by_index_; }

 private:
  std::vector<std::string> names_;
  std::map<std::string, int> index_;
  bool fixed_ = false, by_index_ = false;
};

/// A model file opened for reading: a regular file (require_regular_input), else InputError.
std::ifstream open_input(const std::string& path) {
  require_regular_input(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open for reading");
  return in;
}

/// The next line (without a trailing CR) and its number; false at the end. A line longer than
/// the .qdm reader's limit (ModelFileLimits::max_line_bytes, 16 MiB) is refused, as there.
bool next_line(std::istream& in, std::string& line, int& line_no, const std::string& source) {
  if (!std::getline(in, line)) return false;
  ++line_no;
  if (line.size() > ModelFileLimits::max_line_bytes)
    throw InputError(source + ":" + std::to_string(line_no) + ": longer than " +
                     std::to_string(ModelFileLimits::max_line_bytes) + " bytes");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  return true;
}

/// The exact number of a field (surrounding spaces ignored); fail(message) when it is not one.
template <class Fail>
Rational exact_field(const std::string& text, const std::string& field, Fail fail) {
  std::string why;
  const std::string t = trim(text);
  const auto q = parse_rational(t, &why);
  if (!q) fail(field + ": '" + abbreviated(t) + "' is not an exact number (" + why + ")");
  return *q;
}
}  // namespace

std::string exact_number_text(const Rational& x) {
  mpz_class den = x.get_den();
  int twos = 0, fives = 0;
  while (mpz_divisible_ui_p(den.get_mpz_t(), 2)) {
    den /= 2;
    ++twos;
  }
  while (mpz_divisible_ui_p(den.get_mpz_t(), 5)) {
    den /= 5;
    ++fives;
  }
  if (den != 1 || std::max(twos, fives) > 400) return format_rational(x);
  const int places = std::max(twos, fives);
  if (places == 0) return x.get_num().get_str();
  // x = n / 10^places exactly
  mpz_class scale;
  mpz_ui_pow_ui(scale.get_mpz_t(), 10, static_cast<unsigned long>(places));
  const mpz_class n = x.get_num() * scale / x.get_den();
  std::string digits = mpz_class(abs(n)).get_str();
  if (static_cast<int>(digits.size()) <= places)
    digits.insert(0, static_cast<std::size_t>(places) + 1 - digits.size(), '0');
  digits.insert(digits.size() - places, ".");
  while (digits.back() == '0') digits.pop_back();
  if (digits.back() == '.') digits.pop_back();
  return (n < 0 ? "-" : "") + digits;
}

Rational parse_discount(const std::string& text, const std::string& option) {
  std::string why;
  const auto g = parse_rational(text, &why);
  if (!g || *g <= 0 || *g > 1)
    throw InputError(option + ": '" + abbreviated(text) + "' is not an exact number in (0, 1]" +
                     (why.empty() ? "" : " (" + why + ")"));
  return *g;
}

DecomposedMdp<Rational> discount_as_sink(const DecomposedMdp<Rational>& m,
                                         std::vector<std::string>* notes) {
  if (m.gamma() == 1) return m;
  if (notes)
    notes->push_back("discount_as_sink: gamma " + exact_number_text(m.gamma()) +
                     " written as probability 1 - gamma to a new terminal state (the last); the "
                     "model is undiscounted (gamma 1) with the same values");
  const int S = m.num_states(), A = m.num_actions();
  DecomposedMdpBuilder<Rational> b(S + 1, A, m.component_names());
  b.set_name(m.name()).set_gamma(Rational(1)).set_action_names(m.action_names());
  if (!m.state_names().empty()) {
    // named states: the sink gets a name of its own; unnamed ones stay unnamed (their labels
    // "0", "1", ... are not names a .qdm file can hold)
    std::vector<std::string> names = m.state_names();
    std::string sink = "discount_sink";
    while (std::find(names.begin(), names.end(), sink) != names.end()) sink += "_";
    names.push_back(sink);
    b.set_state_names(names);
  }
  b.set_terminal(S);
  const Rational& g = m.gamma();
  for (int s = 0; s < S; ++s) {
    if (m.is_terminal(s)) {
      b.set_terminal(s);
      continue;
    }
    for (int a = 0; a < A; ++a) {
      const auto p = m.pair(s, a);
      if (!m.is_available(s, a)) {
        if (m.declared_unavailable(s, a)) b.set_unavailable(s, a);
        continue;
      }
      const std::vector<Rational> r = expected_rewards(m, p);
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e)
        b.add_transition(s, a, m.next_state(e), g * m.probability(e), std::span<const Rational>(r));
      b.add_transition(s, a, S, 1 - g, std::span<const Rational>(r));
    }
  }
  return b.build();
}

DecomposedMdp<Rational> induced_by_policy(const DecomposedMdp<Rational>& m,
                                          const Policy<Rational>& policy) {
  const int S = m.num_states(), K = m.num_components();
  if (policy.num_states() != S)
    throw InputError("policy: " + std::to_string(policy.num_states()) + " states, the model has " +
                     std::to_string(S));
  DecomposedMdpBuilder<Rational> b(S, 1, m.component_names());
  b.set_name(m.name()).set_gamma(m.gamma()).set_action_names({"pi"});
  if (!m.state_names().empty()) b.set_state_names(m.state_names());
  for (int s = 0; s < S; ++s) {
    if (m.is_terminal(s)) {
      b.set_terminal(s);
      continue;
    }
    // next -> (probability, probability-weighted rewards)
    std::map<int, std::pair<Rational, std::vector<Rational>>> row;
    for (auto i = policy.offset[s]; i < policy.offset[s + 1]; ++i) {
      const int a = policy.action[i];
      const Rational& w = policy.probability[i];
      const auto p = m.pair(s, a);
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
        auto& [prob, r] = row[m.next_state(e)];
        if (r.empty()) r.assign(K, Rational(0));
        const Rational q = w * m.probability(e);
        prob += q;
        for (int j = 0; j < K; ++j) r[j] += q * m.reward(e, j);
      }
    }
    for (auto& [next, pr] : row) {
      auto& [prob, r] = pr;
      for (auto& x : r) {
        x /= prob;
        x.canonicalize();
      }
      b.add_transition(s, 0, next, prob, std::move(r));
    }
  }
  return b.build();
}

void write_drn(std::ostream& out, const DecomposedMdp<Rational>& m,
               std::vector<std::string>* notes) {
  const int S = m.num_states(), A = m.num_actions(), K = m.num_components();
  auto note = [&](const std::string& n) {
    if (notes) notes->push_back(n);
  };
  check_names(m, "DRN");
  out << "// Exported by qdecomp convert (docs/formats.md)\n";
  if (!m.name().empty()) out << "// qdecomp-name " << m.name() << "\n";
  out << "// qdecomp-gamma " << exact_number_text(m.gamma()) << "\n";
  out << "// qdecomp-action-names";
  for (const auto& a : m.action_names()) out << " " << a;
  out << "\n";
  if (m.gamma() != 1)
    note("DRN has no discount: gamma = " + exact_number_text(m.gamma()) +
         " is kept in a '// qdecomp-gamma' comment that qdecomp reads back and Storm ignores "
         "(its total rewards on this file are undiscounted; convert with " +
         option_names().discount_as_sink + " to check the same values in Storm)");
  if (!default_state_names(m)) {
    out << "// qdecomp-state-names";
    for (int s = 0; s < S; ++s) out << " " << m.state_label(s);
    out << "\n";
  }
  if (has_transition_rewards(m))
    note(
        "DRN rewards belong to choices, not transitions: each choice carries its expected "
        "reward sum_s' P(s'|s,a) r_j(s,a,s') (" +
        expected_reward_consequence(m) + ")");
  bool any_terminal = false;
  for (int s = 0; s < S; ++s) any_terminal = any_terminal || m.is_terminal(s);
  if (any_terminal)
    note(
        "DRN has no terminal states: they are absorbing states (a zero-reward self-loop) "
        "labelled 'terminal', read back as terminal");
  std::int64_t choices = 0;
  for (int s = 0; s < S; ++s)
    if (m.is_terminal(s))
      ++choices;
    else
      for (int a = 0; a < A; ++a) choices += m.is_available(s, a);
  // with several components, a last reward model holds their sum, for Storm's V* (the
  // comment names it, and qdecomp's reader checks and drops it)
  const std::string total = total_reward_name(m);
  if (K > 1) out << "// qdecomp-total-reward-model " << total << "\n";
  out << "@type: MDP\n@parameters\n\n@reward_models\n";
  for (int j = 0; j < K; ++j) out << (j ? " " : "") << m.component_names()[j];
  if (K > 1) out << " " << total;
  out << "\n@nr_states\n" << S << "\n@nr_choices\n" << choices << "\n@model\n";
  const auto rewards = [&](const std::vector<Rational>& r) {
    std::string t = "[";
    Rational sum(0);
    for (int j = 0; j < K; ++j) {
      t += (j ? ", " : "") + exact_number_text(r[j]);
      sum += r[j];
    }
    if (K > 1) t += ", " + exact_number_text(sum);
    return t + "]";
  };
  const std::vector<Rational> zero(K, Rational(0));
  for (int s = 0; s < S; ++s) {
    out << "state " << s;
    if (s == 0) out << " init";
    if (m.is_terminal(s)) {
      out << " terminal\n\taction __NOLABEL__ " << rewards(zero) << "\n\t\t" << s << " : 1\n";
      continue;
    }
    out << "\n";
    for (int a = 0; a < A; ++a) {
      if (!m.is_available(s, a)) continue;
      const auto p = m.pair(s, a);
      out << "\taction " << m.action_label(a) << " " << rewards(expected_rewards(m, p)) << "\n";
      std::vector<std::pair<int, Rational>> row;
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e)
        row.emplace_back(m.next_state(e), m.probability(e));
      std::sort(row.begin(), row.end(),
                [](const auto& x, const auto& y) { return x.first < y.first; });
      for (const auto& [next, prob] : row)
        out << "\t\t" << next << " : " << exact_number_text(prob) << "\n";
    }
  }
}

DecomposedMdp<Rational> read_drn(std::istream& in, const std::string& source,
                                 const InterchangeReadOptions& options, ArrayModelReport* report) {
  int line_no = 0;
  auto fail = [&](const std::string& what) -> void {
    throw InputError(source + ":" + std::to_string(line_no) + ": " + what);
  };
  auto number = [&](const std::string& text, const std::string& field) {
    return exact_field(text, field, fail);
  };
  auto count = [&](const std::string& text, const std::string& field) {
    const std::string t = trim(text);
    const auto v = parse_nonnegative(t);
    if (!v || *v > 2000000000)
      fail(field + ": '" + abbreviated(t) + "' is not a count in [0, 2e9]");
    return *v;
  };
  std::optional<Rational> file_gamma;
  std::string name;
  std::vector<std::string> state_names, reward_names, action_names;
  std::string total_model;  ///< the writer's sum of the components, dropped
  long long nr_states = -1, nr_choices = -1;
  bool saw_type = false, in_model = false;
  std::set<std::string> headers_seen;  ///< @-headers and qdecomp- comments, each once
  std::string line;
  // the model
  struct Choice {
    std::string label;
    std::vector<Rational> reward;
    std::vector<std::pair<int, Rational>> next;
    int line = 0;
  };
  std::vector<std::vector<Choice>> choices;
  std::vector<std::vector<Rational>> state_reward;
  std::vector<char> terminal_label;
  std::set<std::string> labels_of_state;  ///< the current state's choice labels (duplicates)
  int state = -1;
  // the current state's unlabelled choices (__NOLABEL__, none, or a DTMC's missing action line)
  // are c<k>, k their position, or c<k>~ (more tildes as needed) when the state has a choice
  // labelled c<k> itself: an unlabelled choice never collides with a labelled one
  auto name_unlabelled = [&] {
    if (state < 0) return;
    for (std::size_t k = 0; k < choices[state].size(); ++k) {
      auto& c = choices[state][k];
      if (!c.label.empty()) continue;
      std::string name = "c" + std::to_string(k);
      while (labels_of_state.count(name)) name += "~";
      labels_of_state.insert(name);
      c.label = name;
    }
  };
  auto bracket = [&](std::string& rest, const std::string& field) {
    std::vector<Rational> r;
    rest = trim(rest);
    if (rest.empty() || rest[0] != '[') return r;
    const auto close = rest.find(']');
    if (close == std::string::npos) fail(field + ": ']' missing");
    std::string body = rest.substr(1, close - 1);
    rest = rest.substr(close + 1);
    std::size_t at = 0;
    while (true) {
      const auto comma = body.find(',', at);
      r.push_back(number(body.substr(at, comma - at), field));
      if (comma == std::string::npos) break;
      at = comma + 1;
    }
    return r;
  };
  while (next_line(in, line, line_no, source)) {
    if (line.rfind("//", 0) == 0) {
      const auto words = split_ws(line.substr(2));
      if (!words.empty() && words[0].rfind("qdecomp-", 0) == 0 &&
          !headers_seen.insert(words[0]).second)
        fail(words[0] + " is given twice");
      if (!words.empty() && words[0] == "qdecomp-gamma") {
        if (words.size() != 2) fail("qdecomp-gamma: one number expected");
        file_gamma = number(words[1], "qdecomp-gamma");
      } else if (!words.empty() && words[0] == "qdecomp-name") {
        name = trim(trim(line.substr(2)).substr(std::string("qdecomp-name").size()));
      } else if (!words.empty() && words[0] == "qdecomp-state-names") {
        state_names.assign(words.begin() + 1, words.end());
      } else if (!words.empty() && words[0] == "qdecomp-action-names") {
        action_names.assign(words.begin() + 1, words.end());
      } else if (words.size() == 2 && words[0] == "qdecomp-total-reward-model") {
        total_model = words[1];
      }
      continue;
    }
    const std::string t = trim(line);
    if (t.empty()) continue;
    if (!in_model) {
      if (t[0] == '@') {
        const std::string key = t.substr(0, t.find(':'));
        if (!headers_seen.insert(key).second) fail(key + " is given twice");
      }
      if (t.rfind("@type:", 0) == 0) {
        const std::string type = trim(t.substr(6));
        if (type != "MDP" && type != "DTMC")
          fail("@type: '" + abbreviated(type) + "' is not read (MDP or DTMC only)");
        saw_type = true;
      } else if (t == "@value_type:" || t.rfind("@value_type:", 0) == 0) {
        const std::string v = trim(t.substr(12));
        if (v != "double" && v != "rational" && v != "exact")
          fail("@value_type: '" + abbreviated(v) + "' is not read (double or rational)");
      } else if (t == "@parameters") {
        std::string p;
        next_line(in, p, line_no, source);
        if (!trim(p).empty()) fail("@parameters: parametric models are not read");
      } else if (t == "@placeholders") {
        fail("@placeholders: not read (write the numbers in place)");
      } else if (t == "@reward_models") {
        std::string p;
        next_line(in, p, line_no, source);
        reward_names = split_ws(p);
      } else if (t == "@nr_states") {
        std::string p;
        next_line(in, p, line_no, source);
        nr_states = count(p, "@nr_states");
        if (nr_states == 0) fail("@nr_states: a model needs at least one state");
      } else if (t == "@nr_choices") {
        std::string p;
        next_line(in, p, line_no, source);
        nr_choices = count(p, "@nr_choices");
      } else if (t == "@model") {
        if (!saw_type) fail("@model before @type");
        if (nr_states < 0) fail("@model before @nr_states");
        in_model = true;  // the per-state arrays grow with the state lines: @nr_states is
                          // only a claim, and a short file must not reserve 2e9 states
      } else {
        fail("unknown header line '" + abbreviated(t) + "'");
      }
      continue;
    }
    if (t.rfind("state ", 0) == 0) {
      name_unlabelled();
      std::string rest = t.substr(6);
      const auto sp = rest.find_first_of(" \t");
      const long long id = count(rest.substr(0, sp), "state id");
      if (id != state + 1)
        fail("state " + std::to_string(id) + ": expected state " + std::to_string(state + 1) +
             " (ids in order, without gaps)");
      if (id >= nr_states) fail("state " + std::to_string(id) + ": beyond @nr_states");
      state = static_cast<int>(id);
      choices.emplace_back();
      labels_of_state.clear();
      terminal_label.push_back(0);
      rest = sp == std::string::npos ? "" : rest.substr(sp);
      state_reward.push_back(bracket(rest, "state reward"));
      for (const auto& label : split_ws(rest)) {
        const std::string l = label.size() >= 2 && label.front() == '"' && label.back() == '"'
                                  ? label.substr(1, label.size() - 2)
                                  : label;
        if (l == "terminal") terminal_label[state] = 1;
      }
      continue;
    }
    if (state < 0) fail("'" + abbreviated(t) + "' before the first state");
    if (t.rfind("action ", 0) == 0 || t == "action") {
      std::string rest = t.size() > 7 ? t.substr(7) : "";
      rest = trim(rest);
      const auto sp = rest.find_first_of(" \t");
      Choice c;
      c.line = line_no;
      c.label = rest.substr(0, sp);
      rest = sp == std::string::npos ? "" : rest.substr(sp);
      if (c.label.empty() || c.label == "__NOLABEL__")
        c.label.clear();  // named when the state's choices are complete (name_unlabelled)
      else if (!labels_of_state.insert(c.label).second)
        fail("state " + std::to_string(state) + ": choice '" + abbreviated(c.label) +
             "' appears twice");
      c.reward = bracket(rest, "action reward");
      if (!trim(rest).empty()) fail("action: unexpected '" + abbreviated(trim(rest)) + "'");
      choices[state].push_back(std::move(c));
      continue;
    }
    // a transition "target : value"
    const auto colon = t.find(':');
    if (colon == std::string::npos) fail("'" + abbreviated(t) + "' is not 'target : probability'");
    if (choices[state].empty()) {
      Choice c;  // DTMC files may omit the action line: an unlabelled choice
      c.line = line_no;
      choices[state].push_back(std::move(c));
    }
    const long long target = count(t.substr(0, colon), "target state");
    if (target >= nr_states) fail("target state " + std::to_string(target) + ": beyond @nr_states");
    const std::string v = trim(t.substr(colon + 1));
    if (!v.empty() && v[0] == '[') fail("probability: intervals are not read");
    auto& next = choices[state].back().next;
    for (const auto& [j, p] : next)
      if (j == target)
        fail("target state " + std::to_string(target) + " appears twice in choice " +
             (choices[state].back().label.empty()
                  ? std::to_string(choices[state].size() - 1) + " (unlabelled)"
                  : "'" + abbreviated(choices[state].back().label) + "'") +
             " of state " + std::to_string(state));
    next.emplace_back(static_cast<int>(target), number(v, "probability"));
  }
  name_unlabelled();
  if (!in_model) {
    line_no = std::max(line_no, 1);
    fail("no @model section");
  }
  if (state + 1 != nr_states)
    fail("@nr_states is " + std::to_string(nr_states) + " but " + std::to_string(state + 1) +
         " states were given");
  if (nr_choices >= 0) {
    long long given = 0;
    for (const auto& cs : choices) given += static_cast<long long>(cs.size());
    if (given != nr_choices)
      fail("@nr_choices is " + std::to_string(nr_choices) + " but " + std::to_string(given) +
           " choices were given");
  }
  // components: the declared reward models, and any further bracket entries
  std::size_t K = reward_names.size();
  for (int s = 0; s < nr_states; ++s) {
    K = std::max(K, state_reward[s].size());
    for (const auto& c : choices[s]) K = std::max(K, c.reward.size());
  }
  if (K == 0) {
    line_no = 0;
    throw InputError(source + ": no reward models: a decomposed model needs at least one");
  }
  for (std::size_t j = reward_names.size(); j < K; ++j)
    reward_names.push_back("rew" + std::to_string(j));
  if (!total_model.empty()) {
    // the sum is of state plus choice rewards: fold the state rewards into the choices first
    std::vector<std::vector<Rational>*> all;
    for (int s = 0; s < nr_states; ++s)
      for (auto& c : choices[s]) {
        c.reward.resize(K, Rational(0));
        state_reward[s].resize(K, Rational(0));
        for (std::size_t j = 0; j < K; ++j) c.reward[j] += state_reward[s][j];
        all.push_back(&c.reward);
      }
    for (int s = 0; s < nr_states; ++s) state_reward[s].assign(K - 1, Rational(0));
    line_no = 0;
    drop_total_reward(reward_names, total_model, all,
                      [&](const std::string& w) { throw InputError(source + ": " + w); });
    K = reward_names.size();
  }
  ArrayTransitions at;
  at.num_states = static_cast<int>(nr_states);
  at.components = reward_names;
  at.name = name;
  at.gamma = discount_of(options, file_gamma, source, "DRN holds", "// qdecomp-gamma");
  if (!state_names.empty()) {
    if (static_cast<long long>(state_names.size()) != nr_states)
      throw InputError(source + ": qdecomp-state-names: " + std::to_string(state_names.size()) +
                       " names for " + std::to_string(nr_states) + " states");
    at.state_names = state_names;
  }
  ActionNames actions(action_names, false);
  std::vector<std::vector<int>> action_of(nr_states);
  for (int s = 0; s < nr_states; ++s)
    for (const auto& c : choices[s]) {
      if (terminal_label[s]) continue;
      // Storm labels choices by number ("action 0", "action 1"): without qdecomp's action
      // names such a label is the action "a0", "a1", ..., since a name that reads as a number
      // would be mistaken for an action index (in check's tables) and no .qdm holds it
      const bool numeric =
          !c.label.empty() &&
          std::all_of(c.label.begin(), c.label.end(), [](char x) { return x >= '0' && x <= '9'; });
      const int a = actions.of(numeric && action_names.empty() ? "a" + c.label : c.label);
      line_no = c.line;
      if (a < 0)
        fail("choice '" + abbreviated(c.label) + "' is not one of the qdecomp-action-names");
      if (std::find(action_of[s].begin(), action_of[s].end(), a) != action_of[s].end())
        fail("state " + std::to_string(s) + ": two choices are action '" + actions.names()[a] +
             "'");
      action_of[s].push_back(a);
    }
  at.action_names = actions.names();
  at.num_actions = static_cast<int>(at.action_names.size());
  at.terminal.assign(nr_states, 0);
  for (int s = 0; s < nr_states; ++s) {
    line_no = choices[s].empty() ? 0 : choices[s][0].line;
    if (choices[s].empty())
      throw InputError(source + ": state " + std::to_string(s) + " has no choices");
    std::vector<Rational> sr = state_reward[s];
    sr.resize(K, Rational(0));
    if (terminal_label[s]) {
      const auto& c = choices[s][0];
      bool zero = true;
      for (const auto& r : c.reward) zero = zero && r == 0;
      for (const auto& r : sr) zero = zero && r == 0;
      if (choices[s].size() != 1 || c.next.size() != 1 || c.next[0].first != s ||
          c.next[0].second != 1 || !zero)
        fail("state " + std::to_string(s) +
             " is labelled 'terminal' but is not absorbing with zero reward");
      at.terminal[s] = 1;
      continue;
    }
    for (std::size_t k = 0; k < choices[s].size(); ++k) {
      const auto& c = choices[s][k];
      line_no = c.line;
      if (c.next.empty()) fail("choice '" + abbreviated(c.label) + "' has no transitions");
      if (std::all_of(c.next.begin(), c.next.end(), [](const auto& x) { return x.second == 0; }))
        fail("choice '" + c.label + "' of state " + std::to_string(s) +
             ": its probabilities are all 0 (they must sum to 1)");
      std::vector<Rational> r = c.reward;
      r.resize(K, Rational(0));
      for (std::size_t j = 0; j < K; ++j) r[j] += sr[j];
      for (const auto& [next, prob] : c.next) {
        at.s.push_back(s);
        at.a.push_back(action_of[s][k]);
        at.next.push_back(next);
        at.probability.push_back(prob);
        for (const auto& x : r) at.reward.push_back(x);
      }
    }
  }
  try {
    return build_array_model(at, options.rows, report);
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
}

}  // namespace qdecomp

namespace qdecomp {

ModelFormat parse_model_format(const std::string& name, const std::string& option) {
  if (name == "qdm") return ModelFormat::qdm;
  if (name == "drn") return ModelFormat::drn;
  if (name == "prism") return ModelFormat::prism;
  throw InputError(option + ": unknown model format '" + abbreviated(name) +
                   "' (qdm, drn or prism)");
}

ModelFormat model_format_of(const std::string& path, const std::string& option) {
  const auto dot = path.find_last_of('.');
  const std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  if (ext == "qdm") return ModelFormat::qdm;
  if (ext == "drn") return ModelFormat::drn;
  if (ext == "tra") return ModelFormat::prism;
  throw InputError(option + ": cannot tell the format of '" + path +
                   "' from its extension (.qdm, .drn, or a PRISM .tra); name it with " +
                   option_names().formats);
}

const char* to_string(ModelFormat f) {
  switch (f) {
    case ModelFormat::qdm:
      return "qdm";
    case ModelFormat::drn:
      return "drn";
    case ModelFormat::prism:
      return "prism";
  }
  return "?";
}

DecomposedMdp<Rational> read_model_as(const std::string& path, ModelFormat format,
                                      const InterchangeReadOptions& options,
                                      ArrayModelReport* report) {
  switch (format) {
    case ModelFormat::qdm: {
      auto m = read_model_file(path);
      if (options.gamma) return with_gamma(m, *options.gamma);  // over the file's own
      return m;
    }
    case ModelFormat::drn: {
      std::ifstream in = open_input(path);
      return read_drn(in, path, options, report);
    }
    case ModelFormat::prism:
      return read_prism(path, options, report);
  }
  throw InputError("unknown model format");
}

std::string model_text_as(const DecomposedMdp<Rational>& mdp, ModelFormat format,
                          const std::string& comment, std::vector<std::string>* notes) {
  std::ostringstream o;
  switch (format) {
    case ModelFormat::qdm:
      write_model(o, mdp, comment);
      break;
    case ModelFormat::drn:
      if (!comment.empty()) o << "// " << comment << "\n";
      write_drn(o, mdp, notes);
      break;
    case ModelFormat::prism:
      throw InputError(
          "PRISM's explicit format is several files (.tra, .lab, .trew): it cannot be written "
          "to a stream; name a .tra file");
  }
  return o.str();
}

void write_model_as(const std::string& path, const DecomposedMdp<Rational>& mdp, ModelFormat format,
                    const std::string& comment, std::vector<std::string>* notes) {
  switch (format) {
    case ModelFormat::qdm:
      write_model_file(path, mdp, comment);
      return;
    case ModelFormat::drn:
      write_file_atomically(path, model_text_as(mdp, format, comment, notes));
      return;
    case ModelFormat::prism:
      write_prism(path, mdp, notes);
      return;
  }
}

}  // namespace qdecomp

namespace qdecomp {
namespace {

/// A legal PRISM identifier: [_a-zA-Z][_a-zA-Z0-9]*.
bool prism_identifier(const std::string& x) {
  if (x.empty() || std::isdigit(static_cast<unsigned char>(x[0]))) return false;
  return std::all_of(x.begin(), x.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_';
  });
}

/// The stem of a .tra path ("dir/m.tra" -> "dir/m").
std::string prism_stem(const std::string& tra_path) {
  if (tra_path.size() < 4 || tra_path.substr(tra_path.size() - 4) != ".tra")
    throw InputError(tra_path + ": a PRISM model is named by its .tra file");
  return tra_path.substr(0, tra_path.size() - 4);
}

/// The size of the file at `p`, 0 when there is none (or it cannot be read).
std::uintmax_t file_bytes(const std::string& p) {
  std::error_code ec;
  const auto size = std::filesystem::file_size(p, ec);
  return ec ? 0 : size;
}

/// Whether something is at `p` (without opening it: a FIFO would block).
bool file_exists(const std::string& p) {
  std::error_code ec;
  return std::filesystem::exists(p, ec);
}

}  // namespace

void write_prism(const std::string& tra_path, const DecomposedMdp<Rational>& m,
                 std::vector<std::string>* notes) {
  const std::string stem = prism_stem(tra_path);
  const int S = m.num_states(), A = m.num_actions(), K = m.num_components();
  auto note = [&](const std::string& n) {
    if (notes) notes->push_back(n);
  };
  check_names(m, "PRISM");
  // PRISM reads decimals only
  std::string non_decimal;
  auto text = [&](const Rational& x) {
    std::string t = exact_number_text(x);
    if (t.find('/') != std::string::npos && non_decimal.empty()) non_decimal = t;
    return t;
  };
  bool labels = true;
  for (const auto& a : m.action_names()) labels = labels && prism_identifier(a);
  std::ostringstream tra, lab;
  tra << "# qdecomp convert (docs/formats.md)\n";
  if (!m.name().empty()) tra << "# qdecomp-name " << m.name() << "\n";
  tra << "# qdecomp-gamma " << text(m.gamma()) << "\n";
  if (!default_state_names(m)) {
    tra << "# qdecomp-state-names";
    for (int s = 0; s < S; ++s) tra << " " << m.state_label(s);
    tra << "\n";
  }
  tra << "# qdecomp-action-names";
  for (const auto& a : m.action_names()) tra << " " << a;
  if (!labels) tra << "\n# qdecomp-action-labels index";
  tra << "\n# qdecomp-component-names";
  for (const auto& c : m.component_names()) tra << " " << c;
  tra << "\n";
  if (!labels)
    note(
        "PRISM action labels must be identifiers: the choices are labelled a0, a1, ... (the "
        "action's index) and the names kept in a '# qdecomp-action-names' comment");
  if (m.gamma() != 1)
    note("PRISM files hold no discount: gamma = " + exact_number_text(m.gamma()) +
         " is kept in a '# qdecomp-gamma' comment that qdecomp reads back and PRISM ignores "
         "(convert with " +
         option_names().discount_as_sink + " to check the same values in PRISM)");
  if (has_transition_rewards(m))
    note(
        "PRISM's MDP transition rewards belong to choices: each choice carries its expected "
        "reward sum_s' P(s'|s,a) r_j(s,a,s') on every successor line (" +
        expected_reward_consequence(m) + ")");
  // choices and transitions
  std::int64_t choices = 0, transitions = 0;
  for (int s = 0; s < S; ++s) {
    if (m.is_terminal(s)) {
      ++choices;
      ++transitions;
      continue;
    }
    for (int a = 0; a < A; ++a)
      if (m.is_available(s, a)) {
        ++choices;
        transitions += m.row_end(m.pair(s, a)) - m.row_begin(m.pair(s, a));
      }
  }
  tra << S << " " << choices << " " << transitions << "\n";
  // with several components, a last reward structure holds their sum, for PRISM's V* (named in
  // a comment; qdecomp's reader checks and drops it)
  const std::string total = total_reward_name(m);
  const int files = K > 1 ? K + 1 : K;
  if (K > 1) tra << "# qdecomp-total-reward-structure " << total << "\n";
  std::vector<std::int64_t> nonzero(files, 0);
  std::vector<std::ostringstream> body(files);
  bool any_terminal = false;
  for (int s = 0; s < S; ++s) {
    if (m.is_terminal(s)) {
      any_terminal = true;
      tra << s << " 0 " << s << " 1\n";
      continue;
    }
    int k = 0;
    for (int a = 0; a < A; ++a) {
      if (!m.is_available(s, a)) continue;
      const auto p = m.pair(s, a);
      const std::vector<Rational> r = expected_rewards(m, p);
      std::vector<std::pair<int, Rational>> row;
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e)
        row.emplace_back(m.next_state(e), m.probability(e));
      std::sort(row.begin(), row.end(),
                [](const auto& x, const auto& y) { return x.first < y.first; });
      for (const auto& [next, prob] : row) {
        tra << s << " " << k << " " << next << " " << text(prob);
        tra << " " << (labels ? m.action_label(a) : "a" + std::to_string(a));
        tra << "\n";
        Rational sum(0);
        for (int j = 0; j < files; ++j) {
          const Rational& x = j < K ? r[j] : sum;
          if (x != 0) {
            body[j] << s << " " << k << " " << next << " " << text(x) << "\n";
            ++nonzero[j];
          }
          if (j < K) sum += r[j];
        }
      }
      ++k;
    }
  }
  if (!non_decimal.empty())
    throw InputError("PRISM reads decimal numbers only, and this model has others (e.g. " +
                     non_decimal + "): convert it to DRN, which holds fractions exactly");
  lab << "0=\"init\"" << (any_terminal ? " 1=\"terminal\"" : "") << "\n0: 0";
  if (any_terminal && m.is_terminal(0)) lab << " 1";
  lab << "\n";
  for (int s = 1; s < S; ++s)
    if (m.is_terminal(s)) lab << s << ": 1\n";
  if (any_terminal)
    note(
        "PRISM has no terminal states: they are absorbing (a zero-reward self-loop) and "
        "labelled 'terminal', read back as terminal");
  // read_prism takes every reward file beside the .tra: refuse to leave a stale one there
  std::vector<std::string> stale;
  const auto base = [&](int r) { return r == 0 ? stem : stem + std::to_string(r); };
  for (int r = 0; r <= files + 1; ++r) {
    if (file_exists(base(r) + ".srew")) stale.push_back(base(r) + ".srew");  // none written
    const bool written = files == 1 ? r == 0 : r >= 1 && r <= files;
    if (!written && file_exists(base(r) + ".trew")) stale.push_back(base(r) + ".trew");
  }
  if (!stale.empty())
    throw InputError(tra_path + ": " + stale[0] +
                     " exists and would be read as a reward structure of this model: remove it "
                     "or write elsewhere");
  // The files are one set: the .tra names every other file's fingerprint, and is published
  // last, so that a write that fails part way (a full disk) leaves a folder the reader refuses
  // (new .lab and .trew with an old .tra, or the reverse) instead of a third model. Every
  // temporary is written before the first rename.
  std::vector<std::pair<std::string, std::string>> others;  // (path, content)
  others.emplace_back(stem + ".lab", lab.str());
  for (int j = 0; j < files; ++j) {
    std::ostringstream o;
    const std::string& c = j < K ? m.component_names()[j] : total;
    if (prism_identifier(c))
      o << "# Reward structure \"" << c << "\"\n";
    else
      note("reward structure " + std::to_string(j + 1) + " ('" + c +
           "') is written without its name, which is not a PRISM identifier");
    o << "# Transition rewards\n"
      << S << " " << choices << " " << nonzero[j] << "\n"
      << body[j].str();
    others.emplace_back(stem + (files == 1 ? "" : std::to_string(j + 1)) + ".trew", o.str());
  }
  std::string set_line = "# qdecomp-files";
  for (const auto& [path, content] : others) set_line += " " + file_fingerprint(content);
  const std::string tra_text = tra.str();
  const auto header_end = tra_text.find('\n') + 1;  // after the first comment line
  std::vector<std::unique_ptr<AtomicFile>> pending;
  for (const auto& [path, content] : others) {
    pending.push_back(std::make_unique<AtomicFile>(path));
    pending.back()->write(content);
  }
  pending.push_back(std::make_unique<AtomicFile>(stem + ".tra"));
  pending.back()->write(tra_text.substr(0, header_end) + set_line + "\n" +
                        tra_text.substr(header_end));
  for (auto& f : pending) f->commit();
}

DecomposedMdp<Rational> read_prism(const std::string& tra_path,
                                   const InterchangeReadOptions& options,
                                   ArrayModelReport* report) {
  const std::string stem = prism_stem(tra_path);
  std::string source = tra_path;
  int line_no = 0;
  auto fail = [&](const std::string& what) -> void {
    throw InputError(source + ":" + std::to_string(line_no) + ": " + what);
  };
  auto number = [&](const std::string& t, const std::string& field) {
    return exact_field(t, field, fail);
  };
  auto index = [&](const std::string& t, long long limit, const std::string& field) {
    const auto v = parse_nonnegative(t);
    if (!v || *v >= limit)
      fail(field + ": '" + abbreviated(t) + "' is not an index in [0, " + std::to_string(limit) +
           ")");
    return *v;
  };
  std::ifstream in = open_input(tra_path);
  ArrayTransitions at;
  std::optional<Rational> file_gamma;
  std::vector<std::string> action_names_comment, component_names_comment;
  bool labels_by_index = false;  ///< '# qdecomp-action-labels index': choices labelled a<k>
  /// '# qdecomp-files': the fingerprints of the .lab and reward files written with this .tra
  std::optional<std::vector<std::string>> set_fingerprints;
  std::string total_structure;  ///< the writer's sum of the components, dropped
  std::string line;
  long long n = -1, c = -1;
  bool mdp = true;
  // choices: (s, k) -> label, position in at.action_names
  std::vector<std::vector<std::string>> labels;
  struct Entry {
    int s, k, next;
    Rational p;
  };
  std::vector<Entry> entries;
  std::set<std::tuple<int, int, int>> targets;  ///< (s, k, next) seen
  long long declared_transitions = -1;
  while (next_line(in, line, line_no, source)) {
    const auto w = split_ws(line);
    if (w.empty()) continue;
    if (w[0][0] == '#') {
      if (w[0] == "#" && w.size() >= 2) {
        if (w[1] == "qdecomp-gamma" && w.size() == 3) file_gamma = number(w[2], "qdecomp-gamma");
        if (w[1] == "qdecomp-name")
          at.name = trim(trim(line.substr(1)).substr(std::string("qdecomp-name").size()));
        if (w[1] == "qdecomp-state-names") at.state_names.assign(w.begin() + 2, w.end());
        if (w[1] == "qdecomp-action-names") action_names_comment.assign(w.begin() + 2, w.end());
        if (w[1] == "qdecomp-action-labels" && w.size() == 3 && w[2] == "index")
          labels_by_index = true;
        if (w[1] == "qdecomp-component-names")
          component_names_comment.assign(w.begin() + 2, w.end());
        if (w[1] == "qdecomp-total-reward-structure" && w.size() == 3) total_structure = w[2];
        if (w[1] == "qdecomp-files") {
          if (set_fingerprints) fail("qdecomp-files is given twice");
          set_fingerprints.emplace(w.begin() + 2, w.end());
        }
      }
      continue;
    }
    if (n < 0) {
      if (w.size() == 4) fail("a POMDP (4 numbers on the first line) is not read");
      if (w.size() != 3 && w.size() != 2)
        fail("the first line must be 'states choices transitions' (MDP) or 'states transitions'");
      mdp = w.size() == 3;
      n = index(w[0], 2000000001, "number of states");
      if (n == 0) fail("a model needs at least one state");
      // Every state needs a line of its own, of at least 2 bytes: a choice's transition in
      // the .tra, or a 'terminal' label in the .lab. So a claim beyond half the files' bytes
      // is refused before anything of n entries is allocated (memory stays O(file size)).
      const std::uintmax_t bytes = file_bytes(tra_path) + file_bytes(stem + ".lab");
      if (static_cast<std::uintmax_t>(n) > bytes / 2)
        fail("number of states: " + std::to_string(n) +
             ", but each state needs a line of its own (a choice in the .tra or a 'terminal' "
             "label in the .lab) and these files hold " +
             std::to_string(bytes) + " bytes");
      if (mdp) c = index(w[1], 4000000001LL, "number of choices");
      declared_transitions =
          index(w[mdp ? 2 : 1], std::numeric_limits<long long>::max(), "number of transitions");
      labels.resize(n);
      continue;
    }
    Entry e{};
    std::string label;
    if (mdp) {
      if (w.size() != 4 && w.size() != 5) fail("an MDP line is 'i k j x [action]'");
      e.s = static_cast<int>(index(w[0], n, "source state"));
      e.k = static_cast<int>(index(w[1], 1000000, "choice"));
      e.next = static_cast<int>(index(w[2], n, "target state"));
      e.p = number(w[3], "probability");
      if (w.size() == 5) label = w[4];
    } else {
      if (w.size() != 3) fail("a DTMC line is 'i j x'");
      e.s = static_cast<int>(index(w[0], n, "source state"));
      e.k = 0;
      e.next = static_cast<int>(index(w[1], n, "target state"));
      e.p = number(w[2], "probability");
    }
    auto& ls = labels[e.s];
    if (e.k > static_cast<int>(ls.size()))
      fail("choice " + std::to_string(e.k) + " of state " + std::to_string(e.s) +
           " before choice " + std::to_string(ls.size()) + " (choices are numbered from 0)");
    if (e.k == static_cast<int>(ls.size())) ls.push_back(label);
    if (ls[e.k] != label)
      fail("choice " + std::to_string(e.k) + " of state " + std::to_string(e.s) +
           " has two action labels ('" + abbreviated(ls[e.k]) + "' and '" + abbreviated(label) +
           "')");
    if (!targets.emplace(e.s, e.k, e.next).second)
      fail("target " + std::to_string(e.next) + " appears twice in choice " + std::to_string(e.k) +
           " of state " + std::to_string(e.s));
    entries.push_back(std::move(e));
  }
  if (n < 0) {
    line_no = std::max(line_no, 1);
    fail("no 'states choices transitions' line");
  }
  // a choice whose probabilities are all 0 would be dropped as unavailable: refuse it
  {
    std::map<std::pair<int, int>, bool> nonzero;
    for (const auto& e : entries) nonzero[{e.s, e.k}] = nonzero[{e.s, e.k}] || e.p != 0;
    for (const auto& [key, any] : nonzero)
      if (!any)
        throw InputError(tra_path + ": choice " + std::to_string(key.second) + " of state " +
                         std::to_string(key.first) +
                         ": its probabilities are all 0 (they must sum to 1)");
  }
  // the header's counts are those of the lines
  {
    long long choices = 0;
    for (const auto& ls : labels) choices += static_cast<long long>(ls.size());
    const std::string header = mdp ? "'states choices transitions'" : "'states transitions'";
    if (static_cast<long long>(entries.size()) != declared_transitions)
      throw InputError(tra_path + ": the first line " + header + " says " +
                       std::to_string(declared_transitions) + " transitions, the file has " +
                       std::to_string(entries.size()));
    if (mdp && choices != c)
      throw InputError(tra_path + ": the first line " + header + " says " + std::to_string(c) +
                       " choices, the file has " + std::to_string(choices));
  }
  // labels: init ignored, terminal kept; each index defined once, every index used defined
  std::vector<char> terminal(n, 0);
  if (file_exists(stem + ".lab")) {
    source = stem + ".lab";
    line_no = 0;
    std::ifstream lf = open_input(source);
    int terminal_index = -1;
    std::set<long long> defined;
    bool first = true;
    while (next_line(lf, line, line_no, source)) {
      const auto w = split_ws(line);
      if (w.empty() || w[0][0] == '#') continue;
      if (first) {
        first = false;
        for (const auto& def : w) {
          const auto eq = def.find('=');
          if (eq == std::string::npos || def.size() < eq + 3 || def[eq + 1] != '"' ||
              def.back() != '"')
            fail("label definition '" + abbreviated(def) + "' is not INDEX=\"NAME\"");
          const long long i = index(def.substr(0, eq), 1000000, "label index");
          if (!defined.insert(i).second)
            fail("label index " + std::to_string(i) + " is defined twice");
          if (def.substr(eq + 2, def.size() - eq - 3) == "terminal")
            terminal_index = static_cast<int>(i);
        }
        continue;
      }
      if (w[0].back() != ':') fail("a state line is 'STATE: LABEL...'");
      const long long s = index(w[0].substr(0, w[0].size() - 1), n, "state");
      for (std::size_t i = 1; i < w.size(); ++i) {
        const long long l = index(w[i], 1000000, "label");
        if (!defined.count(l))
          fail("label " + std::to_string(l) + " is not defined on the first line");
        if (l == terminal_index) terminal[s] = 1;
      }
    }
  }
  // a state labelled 'terminal' must be absorbing: each of its choices a self-loop of
  // probability 1 (its rewards are checked to be 0 below), else its transitions would be lost
  for (const auto& e : entries)
    if (terminal[e.s] && (e.next != e.s || e.p != 1))
      throw InputError(stem + ".lab: state " + std::to_string(e.s) +
                       " is labelled 'terminal' but is not absorbing with zero reward (choice " +
                       std::to_string(e.k) + " of the .tra goes to state " +
                       std::to_string(e.next) + " with probability " + format_rational(e.p) + ")");
  // rewards: STEM.trew / STEM.srew, or STEM1.trew, STEM2.trew, ... (and .srew) by index, never
  // both forms, without gaps
  std::vector<std::pair<std::string, std::string>> files;  // (srew, trew), either may be ""
  auto pick = [&](const std::string& base) {
    return std::make_pair(file_exists(base + ".srew") ? base + ".srew" : "",
                          file_exists(base + ".trew") ? base + ".trew" : "");
  };
  if (auto one = pick(stem); !one.first.empty() || !one.second.empty()) files.push_back(one);
  const bool unnumbered = !files.empty();
  std::size_t numbered = 0;
  for (int r = 1;; ++r) {
    auto f = pick(stem + std::to_string(r));
    if (f.first.empty() && f.second.empty()) break;
    files.push_back(f);
    ++numbered;
  }
  if (unnumbered && numbered > 0)
    throw InputError(tra_path + ": both " + stem + ".trew/.srew and " + stem +
                     "1.trew/.srew exist: give one reward structure unnumbered, or several "
                     "numbered 1, 2, ...");
  {
    // a numbered reward file beyond the first gap would be lost silently
    namespace fs = std::filesystem;
    const fs::path sp(stem);
    const fs::path dir = sp.has_parent_path() ? sp.parent_path() : fs::path(".");
    const std::string base = sp.filename().string();
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
      const std::string f = it->path().filename().string();
      for (const char* ext : {".trew", ".srew"}) {
        const std::string e(ext);
        if (f.size() <= base.size() + e.size() || f.rfind(base, 0) != 0 ||
            f.compare(f.size() - e.size(), e.size(), e) != 0)
          continue;
        const std::string digits = f.substr(base.size(), f.size() - base.size() - e.size());
        const auto r = parse_nonnegative(digits);
        if (r && digits[0] != '0' && *r > static_cast<long long>(numbered))
          throw InputError(tra_path + ": " + (dir / f).string() + " exists but " + stem +
                           std::to_string(numbered + 1) +
                           ".trew/.srew does not: reward structures are numbered 1, 2, ... "
                           "without gaps");
      }
    }
  }
  if (files.empty())
    throw InputError(tra_path + ": no reward files beside it (" + stem + ".trew, or " + stem +
                     "1.trew, " + stem + "2.trew, ...; or .srew): a decomposed model needs them");
  if (set_fingerprints) {
    // written by qdecomp as one set: the .lab and every .trew must be the ones of this .tra
    std::vector<std::string> paths{stem + ".lab"};
    for (const auto& f : files) {
      if (!f.first.empty())
        throw InputError(f.first + ": a state reward file beside a .tra that qdecomp wrote " +
                         "without one (left from another model?)");
      paths.push_back(f.second);
    }
    const auto& want = *set_fingerprints;
    if (want.size() != paths.size())
      throw InputError(tra_path + ": written with " + std::to_string(want.size() - 1) +
                       " reward file(s), " + std::to_string(paths.size() - 1) +
                       " are beside it: the files are not one set (a partial write, or files "
                       "of another model)");
    for (std::size_t i = 0; i < paths.size(); ++i)
      if (!file_exists(paths[i]) || file_fingerprint(read_regular_file(paths[i])) != want[i])
        throw InputError(paths[i] + ": not the file written with " + tra_path +
                         " (its fingerprint differs: a partial write, or a file of another "
                         "model); convert again");
  }
  const std::size_t K = files.size();
  // one reward per (state, choice) and structure: PRISM's MDP transition rewards belong to the
  // choice, given on its successor lines; every line of a choice must give the same value
  // (a 0 included), on a successor of that choice
  std::map<std::pair<int, int>, std::vector<std::optional<Rational>>> choice_reward;
  // state rewards by state, only for the states a line names (memory O(lines), not O(n K))
  std::map<long long, std::vector<Rational>> state_reward;
  for (std::size_t j = 0; j < K; ++j) {
    std::string name;
    for (int kind = 0; kind < 2; ++kind) {
      const std::string& path = kind == 0 ? files[j].first : files[j].second;
      if (path.empty()) continue;
      source = path;
      line_no = 0;
      std::ifstream rf = open_input(path);
      bool header_seen = false;
      long long declared = -1, lines = 0;
      while (next_line(rf, line, line_no, source)) {
        const auto w = split_ws(line);
        if (w.empty()) continue;
        if (w[0][0] == '#') {
          const std::string t = trim(line);
          const std::string tag = "# Reward structure \"";
          if (t.rfind(tag, 0) == 0 && t.size() > tag.size() && t.back() == '"') {
            const std::string nm = t.substr(tag.size(), t.size() - tag.size() - 1);
            if (!name.empty() && nm != name)
              fail("reward structure '" + nm + "' but its other file names it '" + name + "'");
            name = nm;
          }
          continue;
        }
        if (!header_seen) {
          // .srew "n m"; .trew "n c m" (MDP) or "n m" (DTMC): the state (and choice) counts of
          // the .tra and the number of lines that follow
          header_seen = true;
          const std::size_t want = kind == 0 || !mdp ? 2 : 3;
          if (w.size() != want)
            fail(std::string("the first line must be ") +
                 (want == 2 ? "'states entries'" : "'states choices entries'"));
          if (index(w[0], std::numeric_limits<long long>::max(), "number of states") != n)
            fail("number of states " + w[0] + ", the .tra has " + std::to_string(n));
          if (want == 3 &&
              index(w[1], std::numeric_limits<long long>::max(), "number of choices") != c)
            fail("number of choices " + w[1] + ", the .tra has " + std::to_string(c));
          declared = index(w[want - 1], std::numeric_limits<long long>::max(), "number of entries");
          continue;
        }
        ++lines;
        if (kind == 0) {
          if (w.size() != 2) fail("a state reward line is 'i r'");
          const long long s = index(w[0], n, "state");
          auto& v = state_reward[s];
          if (v.empty()) v.assign(K, Rational(0));
          v[j] += number(w[1], "reward");
        } else {
          if (w.size() != (mdp ? 4u : 3u))
            fail(mdp ? "an MDP transition reward line is 'i k j r'"
                     : "a DTMC transition reward line is 'i j r'");
          const int s = static_cast<int>(index(w[0], n, "source state"));
          const int k = mdp ? static_cast<int>(index(w[1], 1000000, "choice")) : 0;
          const int next = static_cast<int>(index(w[mdp ? 2 : 1], n, "target state"));
          const Rational r = number(w[mdp ? 3 : 2], "reward");
          if (k >= static_cast<int>(labels[s].size()))
            fail("state " + std::to_string(s) + " has no choice " + std::to_string(k) +
                 " in the .tra");
          if (!targets.count({s, k, next}))
            fail("state " + std::to_string(next) + " is not a successor of choice " +
                 std::to_string(k) + " of state " + std::to_string(s) + " in the .tra");
          auto& v = choice_reward[{s, k}];
          if (v.empty()) v.assign(K, std::nullopt);
          if (v[j] && *v[j] != r)
            fail("choice " + std::to_string(k) + " of state " + std::to_string(s) +
                 " has two rewards (" + format_rational(*v[j]) + " and " + format_rational(r) +
                 "): PRISM's MDP transition rewards belong to the choice, the same on every "
                 "successor line");
          v[j] = r;
        }
      }
      if (!header_seen) fail("no first line ('states ... entries')");
      if (lines != declared)
        fail("the first line says " + std::to_string(declared) + " entries, the file has " +
             std::to_string(lines));
    }
    at.components.push_back(name.empty() ? "r" + std::to_string(j + 1) : name);
  }
  auto state_r = [&](long long s, std::size_t j) {
    const auto it = state_reward.find(s);
    return it == state_reward.end() ? Rational(0) : it->second[j];
  };
  // qdecomp's own files name every structure in a comment (headers hold identifiers only)
  if (!component_names_comment.empty()) {
    const std::size_t named = component_names_comment.size() + (total_structure.empty() ? 0 : 1);
    if (named != at.components.size())
      throw InputError(tra_path + ": qdecomp-component-names: " +
                       std::to_string(component_names_comment.size()) + " names for " +
                       std::to_string(at.components.size()) + " reward structures");
    for (std::size_t j = 0; j < component_names_comment.size(); ++j)
      at.components[j] = component_names_comment[j];
  }
  source = tra_path;
  line_no = 0;
  at.num_states = static_cast<int>(n);
  at.gamma = discount_of(options, file_gamma, tra_path, "PRISM files hold", "# qdecomp-gamma");
  if (!at.state_names.empty() && static_cast<long long>(at.state_names.size()) != n)
    throw InputError(tra_path + ": qdecomp-state-names: " + std::to_string(at.state_names.size()) +
                     " names for " + std::to_string(n) + " states");
  // actions: see ActionNames
  if (labels_by_index && action_names_comment.empty())
    throw InputError(tra_path +
                     ": '# qdecomp-action-labels index' without '# qdecomp-action-names'");
  ActionNames actions(action_names_comment, labels_by_index);
  std::vector<std::vector<int>> action_of(n);
  for (long long s = 0; s < n; ++s) {
    if (terminal[s]) continue;
    for (std::size_t k = 0; k < labels[s].size(); ++k) {
      const std::string l = labels[s][k].empty() ? "c" + std::to_string(k) : labels[s][k];
      int a = actions.of(l);
      // PRISM allows one label on several choices of a state: without qdecomp's action names,
      // the second is action 'l~2', the third 'l~3', ... ('~' is in no PRISM identifier, so
      // these names meet no label; the writer labels such a model's choices by index, so the
      // round trip keeps them)
      if (action_names_comment.empty())
        for (int copy = 2;
             a >= 0 && std::find(action_of[s].begin(), action_of[s].end(), a) != action_of[s].end();
             ++copy)
          a = actions.of(l + "~" + std::to_string(copy));
      if (a < 0)
        throw InputError(tra_path + ": state " + std::to_string(s) + ": choice label '" +
                         abbreviated(l) + "' is not " +
                         (labels_by_index ? "a<index> of one of the qdecomp-action-names"
                                          : "one of the qdecomp-action-names"));
      if (std::find(action_of[s].begin(), action_of[s].end(), a) != action_of[s].end())
        throw InputError(tra_path + ": state " + std::to_string(s) + " has two choices '" +
                         actions.names()[a] + "'");
      action_of[s].push_back(a);
    }
  }
  at.action_names = actions.names();
  at.num_actions = static_cast<int>(at.action_names.size());
  at.terminal = terminal;
  for (const auto& e : entries) {
    if (terminal[e.s]) continue;  // a terminal state's self-loop
    at.s.push_back(e.s);
    at.a.push_back(action_of[e.s][e.k]);
    at.next.push_back(e.next);
    at.probability.push_back(e.p);
    const auto it = choice_reward.find({e.s, e.k});
    for (std::size_t j = 0; j < K; ++j)
      at.reward.push_back(state_r(e.s, j) + (it == choice_reward.end() || !it->second[j]
                                                 ? Rational(0)
                                                 : *it->second[j]));
  }
  if (!total_structure.empty()) {
    std::vector<std::vector<Rational>> rows(at.s.size());
    std::vector<std::vector<Rational>*> all;
    for (std::size_t i = 0; i < rows.size(); ++i) {
      rows[i].assign(at.reward.begin() + static_cast<std::ptrdiff_t>(i * K),
                     at.reward.begin() + static_cast<std::ptrdiff_t>((i + 1) * K));
      all.push_back(&rows[i]);
    }
    drop_total_reward(at.components, total_structure, all,
                      [&](const std::string& w) { throw InputError(tra_path + ": " + w); });
    at.reward.clear();
    for (const auto& r : rows) at.reward.insert(at.reward.end(), r.begin(), r.end());
  }
  // a terminal state has no reward: its state rewards, then its choices' (one pass over each)
  auto rewarded_terminal = [&](long long s) {
    throw InputError(tra_path + ": state " + std::to_string(s) +
                     " is labelled 'terminal' but has a reward");
  };
  for (const auto& [st, v] : state_reward)
    if (terminal[st])
      for (const auto& r : v)
        if (r != 0) rewarded_terminal(st);
  for (const auto& [key, v] : choice_reward)
    if (terminal[key.first])
      for (const auto& r : v)
        if (r && *r != 0) rewarded_terminal(key.first);
  try {
    return build_array_model(at, options.rows, report);
  } catch (const InputError& e) {
    throw InputError(tra_path + ": " + e.what());
  }
}

}  // namespace qdecomp

#include "qdecomp/mdp/model_io.hpp"

#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/decimal.hpp"
#include "qdecomp/mdp/integer_text.hpp"
#include "qdecomp/mdp/line_reader.hpp"
#include "qdecomp/mdp/option_names.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cfloat>
#include <charconv>
#include <climits>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <istream>
#include <limits>
#include <optional>
#include <ostream>
#include <sstream>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace qdecomp {
namespace {

constexpr const char* kModelMagic = "qdecomp-model";
constexpr const char* kPolicyMagic = "qdecomp-policy";
constexpr const char* kModelVersionLine = "qdecomp-model 1";
constexpr const char* kPolicyVersionLine = "qdecomp-policy 1";

/// A token as shown in messages: quoted, cut after 40 characters.
std::string quote(std::string_view t) {
  std::string s = "'";
  s += t.substr(0, std::min<std::size_t>(t.size(), 40));
  if (t.size() > 40)
    s += "...' (" + std::to_string(t.size()) + " characters)";
  else
    s += "'";
  return s;
}

bool is_digits(std::string_view t) {
  if (t.empty()) return false;
  for (char c : t)
    if (c < '0' || c > '9') return false;
  return true;
}

/// Name tokens: printable ASCII without '#', not starting with a digit, '+', '-' or '.', so
/// that a name never looks like an index or a number.
bool is_valid_name(std::string_view t) {
  if (t.empty()) return false;
  for (char c : t) {
    const auto u = static_cast<unsigned char>(c);
    if (u < 0x21 || u > 0x7E || c == '#') return false;
  }
  const char f = t.front();
  return !((f >= '0' && f <= '9') || f == '+' || f == '-' || f == '.');
}

constexpr const char* kNameRule =
    "names are printable ASCII without spaces or '#', not starting with a digit, '+', '-' or '.'";

std::string hex_byte(unsigned char c) {
  static const char* d = "0123456789ABCDEF";
  return std::string("0x") + d[c >> 4] + d[c & 15];
}

/// Reads lines (LineReader: CRLF line ends read as LF), checks their bytes, strips comments and
/// splits them into tokens. Every error it raises starts with SOURCE:LINE.
class QdmLines {
 public:
  QdmLines(std::istream& in, std::string source)
      : lines_(in, std::move(source), ModelFileLimits::max_line_bytes) {}

  [[noreturn]] void fail(int line, const std::string& message) const {
    throw lines_.error(line, message);
  }
  [[noreturn]] void fail(const std::string& message) const { fail(lines_.line_number(), message); }

  /// The next raw line (without its line end), byte-checked; false at end of input.
  bool next_raw(std::string& raw) {
    // std::getline, then the format's line limit (LineReader). Reading the line first costs at
    // most the file's size in memory: files are regular files (require_regular_input), so an
    // endless line (/dev/zero) never reaches here; a bounded character-by-character read
    // would make every file 4x slower to split into lines.
    if (!lines_.next(raw)) return false;
    check_bytes(raw);
    return true;
  }

  /// The next line that has tokens; fills `content` (comment stripped) and `tokens`.
  bool next(std::string& content, std::vector<std::string_view>& tokens) {
    for (;;) {
      if (!next_raw(raw_)) return false;
      content = raw_.substr(0, raw_.find('#'));
      tokens.clear();
      std::size_t i = 0;
      while (i < content.size()) {
        while (i < content.size() && (content[i] == ' ' || content[i] == '\t')) ++i;
        std::size_t j = i;
        while (j < content.size() && content[j] != ' ' && content[j] != '\t') ++j;
        if (j > i) tokens.emplace_back(content.data() + i, j - i);
        i = j;
      }
      if (!tokens.empty()) return true;
    }
  }

  int line() const { return lines_.line_number(); }
  /// Line for errors about the whole file (reported at its last line).
  int last_line() const { return std::max(lines_.line_number(), 1); }
  const std::string& source() const { return lines_.source(); }

 private:
  void check_bytes(const std::string& raw) const {
    bool in_comment = false;
    for (std::size_t i = 0; i < raw.size(); ++i) {
      const auto c = static_cast<unsigned char>(raw[i]);
      if (c == '#') in_comment = true;
      if ((c < 0x20 && c != '\t') || c == 0x7F)
        fail(line(), "control character " + hex_byte(c) + " at column " + std::to_string(i + 1) +
                         " (binary data? the format is ASCII text)");
      if (c >= 0x80 && !in_comment)
        fail(line(), "non-ASCII byte " + hex_byte(c) + " at column " + std::to_string(i + 1) +
                         " (only comments may contain non-ASCII text)");
    }
  }

  LineReader lines_;
  std::string raw_;
};

/// A non-negative integer token in [lo, hi], or an error naming `field`.
long long parse_count(const QdmLines& r, std::string_view tok, const std::string& field,
                      long long lo, long long hi) {
  // the one grammar of integers (integer_text.hpp), without a sign: counts are never negative
  if (!is_digits(tok)) r.fail(field + ": expected a non-negative integer, got " + quote(tok));
  const auto value = decimal_integer_value(tok, 0, std::numeric_limits<long long>::max());
  if (!value) r.fail(field + ": " + quote(tok) + " exceeds the limit " + std::to_string(hi));
  const long long v = static_cast<long long>(*value);
  if (v < lo)
    r.fail(field + ": must be at least " + std::to_string(lo) + ", got " + std::to_string(v));
  if (v > hi) r.fail(field + ": " + std::to_string(v) + " exceeds the limit " + std::to_string(hi));
  return v;
}

Rational parse_number(const QdmLines& r, std::string_view tok, const std::string& field) {
  std::string why;
  auto q = parse_rational(tok, &why);
  if (!q) {
    if (tok.size() > 64) why = "malformed number " + quote(tok);
    r.fail(field + ": " + why);
  }
  return *q;
}

/// Names of states or actions, for looking tokens up.
struct NameTable {
  std::string kind;  // "state", "action"
  long long count = 0;
  std::unordered_map<std::string, int> index;
};

/// A state or action token: an index (digits) or a declared name.
/// Errors are reported at `line` (default: the current line).
int resolve(const QdmLines& r, std::string_view tok, const NameTable& names,
            const std::string& field, int line = 0) {
  auto fail = [&](const std::string& m) {
    if (line > 0) r.fail(line, m);
    r.fail(m);
  };
  if (is_digits(tok)) {
    std::size_t first = tok.find_first_not_of('0');
    std::string_view sig =
        first == std::string_view::npos ? std::string_view("0") : tok.substr(first);
    long long v = 0;
    bool big = sig.size() > 18;
    if (!big)
      for (char c : sig) v = v * 10 + (c - '0');
    if (big || v >= names.count)
      fail(field + ": " + names.kind + " index " + quote(tok) + " out of range [0, " +
           std::to_string(names.count) + ")");
    return static_cast<int>(v);
  }
  if (!is_valid_name(tok))
    fail(field + ": " + quote(tok) + " is neither a " + names.kind + " index nor a valid name");
  auto it = names.index.find(std::string(tok));
  if (it == names.index.end()) fail(field + ": unknown " + names.kind + " name " + quote(tok));
  return it->second;
}

/// Rethrows a builder error with SOURCE:LINE (the builder writes "line N: " when it knows it).
[[noreturn]] void rethrow_builder_error(const QdmLines& r, const InputError& e) {
  std::string_view m = e.what();
  if (m.substr(0, 5) == "line ") {
    std::size_t colon = m.find(": ");
    if (colon != std::string_view::npos && is_digits(m.substr(5, colon - 5)) && colon - 5 < 10) {
      int line = std::stoi(std::string(m.substr(5, colon - 5)));
      r.fail(line, std::string(m.substr(colon + 2)));
    }
  }
  r.fail(r.last_line(), std::string(m));
}

std::string pair_name(long long s, long long a) {
  return "(s=" + std::to_string(s) + ", a=" + std::to_string(a) + ")";
}

// ---------------------------------------------------------------------------------------------
// Model reader

struct TransitionRecord {
  std::int64_t pair;
  int next;
  int line;
  std::int64_t index;  // into probability / rewards
};
struct UnavailableRecord {
  std::int64_t pair;
  int line;
};

enum class Key { kName, kGamma, kStates, kActions, kComponents, kTerminal };

/// Thrown by the double reader when the file needs the exact reader (a number it does not
/// read fast, a row whose sum it cannot check in fixed point, any error): the caller reads the
/// file again exactly, so the result and every message are those of the exact reader.
struct NeedsExactReader {};
/// Thrown by the double reader's row path at a transition whose pair comes before the pair of
/// the row being read (the file's rows are not in pair order): the caller reads the file again
/// on the record path.
struct RowsOutOfOrder {};

template <class Scalar>
class ModelReader {
 public:
  ModelReader(std::istream& in, const std::string& source) : r_(in, source) {}
  /// The double reader. `rows`: read the transitions straight into the model's CSR arrays
  /// (throws RowsOutOfOrder when the file's rows are not in pair order), reserving room for
  /// `max_entries` (the file's line count) and at most what `file_bytes` can hold; else keep a
  /// record per transition and sort them at the end.
  ModelReader(std::istream& in, const std::string& source, bool rows, std::size_t max_entries,
              std::size_t file_bytes) requires std::is_same_v<Scalar, double>
      : r_(in, source), rows_mode_(rows), max_entries_(max_entries), file_bytes_(file_bytes) {}

  DecomposedMdp<Scalar> read() {
    read_version();
    std::string content;
    std::vector<std::string_view> tok;
    while (r_.next(content, tok)) {
      const std::string_view key = tok[0];
      if (key == "t" || key == "unavailable") {
        if (!header_done_) finish_header(false);
        if (key == "t")
          read_transition(tok);
        else
          read_unavailable(tok);
        continue;
      }
      read_header_key(key, content, tok);
    }
    if (!header_done_) finish_header(true);
    check_model();
    return build();
  }

 private:
  void read_version() {
    std::string raw;
    if (!r_.next_raw(raw))
      r_.fail(1, std::string("empty file (expected first line '") + kModelVersionLine + "')");
    if (raw == kModelVersionLine) return;
    if (raw.rfind(std::string(kModelMagic) + " ", 0) == 0)
      r_.fail(1, "unsupported format version " + quote(raw.substr(std::strlen(kModelMagic) + 1)) +
                     " (this reader reads version 1; the first line must be exactly '" +
                     kModelVersionLine + "')");
    if (raw.rfind(kPolicyMagic, 0) == 0)
      r_.fail(1, std::string("this is a policy file, not a model file (first line '") +
                     kModelVersionLine + "' expected)");
    r_.fail(1, std::string("first line must be exactly '") + kModelVersionLine + "', got " +
                   quote(raw));
  }

  void read_header_key(std::string_view key, const std::string& content,
                       const std::vector<std::string_view>& tok) {
    static const std::pair<const char*, Key> keys[] = {
        {"name", Key::kName},       {"gamma", Key::kGamma},           {"states", Key::kStates},
        {"actions", Key::kActions}, {"components", Key::kComponents}, {"terminal", Key::kTerminal}};
    const Key* k = nullptr;
    for (const auto& [n, v] : keys)
      if (key == n) k = &v;
    if (!k)
      r_.fail(
          "unknown key " + quote(key) +
          " (expected one of name, gamma, states, actions, components, terminal, unavailable, t)");
    const std::string skey(key);
    if (header_done_)
      r_.fail("header key '" + skey +
              "' after the first 't' or 'unavailable' line (header keys come first)");
    int& seen = key_line_[static_cast<int>(*k)];
    if (seen)
      r_.fail("duplicate key '" + skey + "' (first given on line " + std::to_string(seen) + ")");
    seen = r_.line();
    switch (*k) {
      case Key::kName: {
        std::size_t b = static_cast<std::size_t>(tok[0].data() - content.data()) + key.size();
        std::size_t e = content.find_last_not_of(" \t");
        b = content.find_first_not_of(" \t", b);
        if (b == std::string::npos || e == std::string::npos || e < b)
          r_.fail("name: empty value (omit the key for an unnamed model)");
        name_ = content.substr(b, e - b + 1);
        break;
      }
      case Key::kGamma: {
        if (tok.size() < 2) r_.fail("gamma: missing value");
        if (tok.size() > 2) r_.fail("gamma: unexpected " + quote(tok[2]) + " after the value");
        Rational g = parse_number(r_, tok[1], "gamma");
        if (!(g > 0 && g <= 1))
          r_.fail("gamma: must be in (0, 1], got " + abbreviated(format_rational(g)));
        {
          const double d = to_double_nearest(g);
          if (!(d >= DBL_MIN))
            note_double_issue("gamma: " + quote(tok[1]) +
                              " underflows double (it would become 0 or subnormal)");
          else if (d == 1 && g != 1)
            note_double_issue("gamma: " + quote(tok[1]) +
                              " rounds to 1 in double (a discounted model would become "
                              "undiscounted)");
        }
        gamma_ = g;
        break;
      }
      case Key::kStates:
      case Key::kActions:
      case Key::kComponents: {
        const bool is_states = *k == Key::kStates, is_actions = *k == Key::kActions;
        const long long limit = is_states    ? ModelFileLimits::max_states
                                : is_actions ? ModelFileLimits::max_actions
                                             : ModelFileLimits::max_components;
        if (tok.size() < 2) r_.fail(skey + ": missing count");
        const long long n = parse_count(r_, tok[1], skey, 1, limit);
        const std::size_t given = tok.size() - 2;
        const char* unit = is_states ? "states" : is_actions ? "actions" : "components";
        if (given != 0 || *k == Key::kComponents) {
          if (static_cast<long long>(given) != n)
            r_.fail(skey + ": " + std::to_string(given) + " names given for " + std::to_string(n) +
                    " " + unit +
                    (*k == Key::kComponents ? " (every component needs a name)"
                                            : " (give all names or none)"));
        }
        std::vector<std::string> names;
        std::unordered_map<std::string, int> index;
        const char* letter = is_states ? "s" : is_actions ? "a" : "j";
        for (std::size_t i = 0; i < given; ++i) {
          const std::string nm(tok[2 + i]);
          if (!is_valid_name(nm))
            r_.fail(skey + ": name " + quote(nm) + " (" + letter + "=" + std::to_string(i) +
                    ") is not valid (" + kNameRule + ")");
          auto [it, fresh] = index.emplace(nm, static_cast<int>(i));
          if (!fresh)
            r_.fail(skey + ": duplicate name " + quote(nm) + " (" + letter + "=" +
                    std::to_string(it->second) + " and " + letter + "=" + std::to_string(i) + ")");
          names.push_back(nm);
        }
        if (is_actions && given == 0) {
          for (long long a = 0; a < n; ++a) {
            names.push_back("a" + std::to_string(a));
            index.emplace(names.back(), static_cast<int>(a));
          }
        }
        NameTable* table = is_states ? &states_ : is_actions ? &actions_ : nullptr;
        if (table) {
          table->count = n;
          table->index = std::move(index);
        }
        if (is_states)
          state_names_ = std::move(names);
        else if (is_actions)
          action_names_ = std::move(names);
        else
          component_names_ = std::move(names);
        if (states_.count > 0 && actions_.count > 0 &&
            states_.count * actions_.count > ModelFileLimits::max_pairs)
          r_.fail(skey + ": states * actions = " + std::to_string(states_.count) + " * " +
                  std::to_string(actions_.count) + " exceeds the limit " +
                  std::to_string(ModelFileLimits::max_pairs));
        break;
      }
      case Key::kTerminal:
        if (tok.size() < 2)
          r_.fail("terminal: expected at least one state (omit the key if there are none)");
        terminal_tokens_.assign(tok.begin() + 1, tok.end());
        break;
    }
  }

  /// At the first record (at_eof false) or at end of file: required keys, terminal states.
  void finish_header(bool at_eof) {
    header_done_ = true;
    static const std::pair<const char*, Key> required[] = {{"gamma", Key::kGamma},
                                                           {"states", Key::kStates},
                                                           {"actions", Key::kActions},
                                                           {"components", Key::kComponents}};
    for (const auto& [n, k] : required)
      if (!key_line_[static_cast<int>(k)])
        r_.fail(
            r_.last_line(),
            std::string("missing required key '") + n + "'" +
                (at_eof ? std::string()
                        : " (header keys must come before the first 't' or 'unavailable' line)"));
    states_.kind = "state";
    actions_.kind = "action";
    const int tline = key_line_[static_cast<int>(Key::kTerminal)];
    for (const auto& t : terminal_tokens_)
      terminal_.push_back(resolve(r_, t, states_, "terminal", tline));
    std::vector<int> sorted = terminal_;
    std::sort(sorted.begin(), sorted.end());
    for (std::size_t i = 1; i < sorted.size(); ++i)
      if (sorted[i] == sorted[i - 1])
        r_.fail(tline, "terminal: state " + std::to_string(sorted[i]) + " listed twice");
    terminal_ = std::move(sorted);
    if (rows_mode_) {
      // A transition line has 5 + K fields, each of at least one byte and a separator: at
      // most bytes / (2 (5 + K)) of them, so the reservation is at most 7 times the file size,
      // and untouched pages cost no memory.
      const std::size_t K = component_names_.size();
      const std::size_t entries = std::min(max_entries_, file_bytes_ / (2 * (5 + K)) + 1);
      try {
        row_offset_.reserve(static_cast<std::size_t>(states_.count * actions_.count) + 1);
        next_.reserve(entries);
        probability_.reserve(entries);
        reward_.reserve(entries * K);
      } catch (const std::bad_alloc&) {
        // no reservation: the arrays grow as the lines come
      }
    }
  }

  bool is_terminal(int s) const {
    return std::binary_search(terminal_.begin(), terminal_.end(), s);
  }

  void read_transition(const std::vector<std::string_view>& tok) {
    const long long K = static_cast<long long>(component_names_.size());
    if (tok.size() < 5)
      r_.fail("transition: expected 't S A S2 P' followed by " + std::to_string(K) +
              " rewards, got only " + std::to_string(tok.size()) + " fields");
    const int s = resolve(r_, tok[1], states_, "transition");
    const int a = resolve(r_, tok[2], actions_, "transition (s=" + std::to_string(s) + ")");
    const std::string where = "transition " + pair_name(s, a);
    const int n = resolve(r_, tok[3], states_, where + ": next state");
    if (is_terminal(s))
      r_.fail(where + ": state " + std::to_string(s) + " is terminal and must have no transitions");
    if constexpr (std::is_same_v<Scalar, double>) {
      // the fast path: no message strings, any doubt goes to the exact reader
      if (static_cast<long long>(tok.size()) - 5 != K) throw NeedsExactReader{};
      // fixed point at scale 10^19: p = fixed / 10^19 exactly, and 0 < p <= 1
      DecimalParts d;
      std::uint64_t fixed = 0;
      if (!split_decimal(tok[4], d) || !fixed_probability(d, fixed)) throw NeedsExactReader{};
      const std::int64_t pair = static_cast<std::int64_t>(s) * actions_.count + a;
      if (rows_mode_) {
        if (pair != row_pair_) start_row(pair);
        row_sum_ += fixed;
        next_.push_back(n);
      } else {
        transitions_.push_back(
            {pair, n, r_.line(), static_cast<std::int64_t>(probability_.size())});
        fixed_.push_back(fixed);
      }
      probability_.push_back(fast_double(tok[4], d));
      for (long long j = 0; j < K; ++j) {
        DecimalParts rd;
        if (!split_decimal(tok[5 + j], rd)) throw NeedsExactReader{};
        reward_.push_back(fast_double(tok[5 + j], rd));
      }
      return;
    } else {
      const std::string to = where + " -> " + std::to_string(n);
      Rational p = parse_number(r_, tok[4], to + ": probability");
      if (!(p > 0))
        r_.fail(to + ": probability " + abbreviated(format_rational(p)) +
                " must be positive (omit zero-probability entries)");
      if (!(p <= 1))
        r_.fail(to + ": probability " + abbreviated(format_rational(p)) + " exceeds 1");
      check_double(p, tok[4], to + ": probability");
      const long long given = static_cast<long long>(tok.size()) - 5;
      if (given != K)
        r_.fail(to + ": " + std::to_string(given) + " rewards given for " + std::to_string(K) +
                " components");
      transitions_.push_back({static_cast<std::int64_t>(s) * actions_.count + a, n, r_.line(),
                              static_cast<std::int64_t>(probability_.size())});
      probability_.push_back(std::move(p));
      for (long long j = 0; j < K; ++j) {
        const std::string field = to + ": reward of component '" + component_names_[j] + "'";
        reward_.push_back(parse_number(r_, tok[5 + j], field));
        check_double(reward_.back(), tok[5 + j], field);
      }
    }
  }

  /// The row path: closes the row being read and starts the row of `pair`, which must come
  /// after it; the pairs in between have no entries.
  void start_row(std::int64_t pair) {
    if (pair < row_pair_) throw RowsOutOfOrder{};
    close_row();
    row_offset_.resize(static_cast<std::size_t>(pair) + 1, next_.size());
    row_pair_ = pair;
    row_sum_ = 0;
  }
  /// The row being read: its probabilities sum to exactly 1 (in fixed point at scale 10^19),
  /// and its entries are sorted by next state (sorted here if the file did not) and distinct.
  /// A row that fails is noted, not refused at once: the file may yet turn out to be out of
  /// order (the row continued later), which the record path reads.
  void close_row() {
    if (row_pair_ < 0) return;
    if (row_sum_ != kFixedOne) row_failed_ = true;
    const std::size_t b = static_cast<std::size_t>(row_offset_[row_pair_]), e = next_.size();
    bool increasing = true;
    for (std::size_t i = b + 1; i < e && increasing; ++i) increasing = next_[i] > next_[i - 1];
    if (increasing) return;
    const std::size_t K = component_names_.size();
    std::vector<std::size_t> order(e - b);
    std::iota(order.begin(), order.end(), b);
    std::sort(order.begin(), order.end(),
              [&](std::size_t x, std::size_t y) { return next_[x] < next_[y]; });
    for (std::size_t i = 1; i < order.size(); ++i)
      if (next_[order[i]] == next_[order[i - 1]]) {
        row_failed_ = true;  // a duplicate
        return;
      }
    std::vector<int> next;
    std::vector<Scalar> probability, reward;
    for (std::size_t i : order) {
      next.push_back(next_[i]);
      probability.push_back(probability_[i]);
      reward.insert(reward.end(), reward_.begin() + static_cast<std::ptrdiff_t>(i * K),
                    reward_.begin() + static_cast<std::ptrdiff_t>((i + 1) * K));
    }
    std::copy(next.begin(), next.end(), next_.begin() + static_cast<std::ptrdiff_t>(b));
    std::copy(probability.begin(), probability.end(),
              probability_.begin() + static_cast<std::ptrdiff_t>(b));
    std::copy(reward.begin(), reward.end(), reward_.begin() + static_cast<std::ptrdiff_t>(b * K));
  }

  /// The double nearest the decimal token (from_chars rounds correctly), a normal double or
  /// 0 (else the exact reader, which names the problem); notes whether it was rounded.
  double fast_double(std::string_view tok, const DecimalParts& d) {
    if (!tok.empty() && tok[0] == '+') tok.remove_prefix(1);
    double v = 0;
    const auto r = std::from_chars(tok.data(), tok.data() + tok.size(), v);
    if (r.ec != std::errc() || r.ptr != tok.data() + tok.size() || !std::isfinite(v))
      throw NeedsExactReader{};
    if (d.mant == 0) return 0.0;  // also "-0": the exact value is 0, whose double is +0
    if (!(std::abs(v) >= DBL_MIN)) throw NeedsExactReader{};
    if (!rounded_) {
      const Exactness e = decimal_exactness(d);
      rounded_ = e == Exactness::inexact ||
                 (e == Exactness::unknown && from_double_exact(v) != *parse_rational(tok));
    }
    return v;
  }

  /// The first number that would not survive conversion to double (DecomposedMdp::
  /// double_conversion_issue): the file, line and field, the number abbreviated.
  void note_double_issue(const std::string& what) {
    if (double_issue_.empty())
      double_issue_ = r_.source() + ":" + std::to_string(r_.line()) + ": " + what +
                      ": the model cannot be solved in double without changing it; solve it "
                      "exactly with " +
                      option_names().exact + " (small models) or rescale";
  }
  void check_double(const Rational& x, std::string_view tok, const std::string& field) {
    if (!double_issue_.empty()) return;
    const std::string why = double_conversion_problem(x);
    if (!why.empty()) note_double_issue(field + ": " + quote(tok) + " " + why);
  }

  void read_unavailable(const std::vector<std::string_view>& tok) {
    if (tok.size() != 3)
      r_.fail("unavailable: expected 'unavailable S A', got " + std::to_string(tok.size()) +
              " fields");
    const int s = resolve(r_, tok[1], states_, "unavailable");
    const int a = resolve(r_, tok[2], actions_, "unavailable (s=" + std::to_string(s) + ")");
    unavailable_.push_back({static_cast<std::int64_t>(s) * actions_.count + a, r_.line()});
  }

  int state_of(std::int64_t p) const { return static_cast<int>(p / actions_.count); }
  int action_of(std::int64_t p) const { return static_cast<int>(p % actions_.count); }

  /// Unavailable pairs declared twice; returns the declarations sorted by pair.
  std::vector<UnavailableRecord> check_unavailable_declarations() const {
    std::vector<UnavailableRecord> un = unavailable_;
    std::sort(un.begin(), un.end(), [](const UnavailableRecord& x, const UnavailableRecord& y) {
      return x.pair != y.pair ? x.pair < y.pair : x.line < y.line;
    });
    const UnavailableRecord* udup = nullptr;
    int udup_first = 0;
    for (std::size_t i = 1; i < un.size(); ++i)
      if (un[i].pair == un[i - 1].pair && (!udup || un[i].line < udup->line)) {
        udup = &un[i];
        udup_first = un[i - 1].line;
      }
    if (udup)
      r_.fail(udup->line, "unavailable " + pair_name(state_of(udup->pair), action_of(udup->pair)) +
                              ": declared twice (first on line " + std::to_string(udup_first) +
                              ")");
    return un;
  }

  /// Whole-model rules, each reported at the line that breaks it. On the double reader's row
  /// path the rows were checked as they closed, and the builder checks the rest (unavailable
  /// pairs with entries, coverage): any error sends the file to the exact reader, which names
  /// it.
  void check_model() {
    if (rows_mode_) {
      close_row();
      if (row_failed_) throw NeedsExactReader{};
      row_offset_.resize(static_cast<std::size_t>(states_.count * actions_.count) + 1,
                         next_.size());
      check_unavailable_declarations();
      return;
    }
    // duplicate transitions: report the one whose second occurrence comes first
    std::vector<TransitionRecord> sorted = transitions_;
    std::sort(sorted.begin(), sorted.end(),
              [](const TransitionRecord& x, const TransitionRecord& y) {
                return x.pair != y.pair   ? x.pair < y.pair
                       : x.next != y.next ? x.next < y.next
                                          : x.line < y.line;
              });
    const TransitionRecord* dup = nullptr;
    int dup_first = 0;
    for (std::size_t i = 1; i < sorted.size(); ++i)
      if (sorted[i].pair == sorted[i - 1].pair && sorted[i].next == sorted[i - 1].next &&
          (!dup || sorted[i].line < dup->line)) {
        dup = &sorted[i];
        dup_first = sorted[i - 1].line;
      }
    if constexpr (std::is_same_v<Scalar, double>) {
      if (dup) throw NeedsExactReader{};
      // every row's probabilities sum to exactly 1: in fixed point at scale 10^19
      for (std::size_t i = 0; i < sorted.size();) {
        Uint128 sum = 0;
        std::size_t j = i;
        for (; j < sorted.size() && sorted[j].pair == sorted[i].pair; ++j)
          sum += fixed_[static_cast<std::size_t>(sorted[j].index)];
        if (sum != kFixedOne) throw NeedsExactReader{};
        i = j;
      }
    }
    if (dup)
      r_.fail(dup->line, "transition " + pair_name(state_of(dup->pair), action_of(dup->pair)) +
                             " -> " + std::to_string(dup->next) +
                             ": duplicate entry (first given on line " + std::to_string(dup_first) +
                             ")");
    const std::vector<UnavailableRecord> un = check_unavailable_declarations();
    // transitions of a pair declared unavailable
    const TransitionRecord* clash = nullptr;
    int clash_line = 0;
    for (const auto& t : sorted) {
      auto it =
          std::lower_bound(un.begin(), un.end(), t.pair,
                           [](const UnavailableRecord& u, std::int64_t p) { return u.pair < p; });
      if (it != un.end() && it->pair == t.pair && (!clash || t.line < clash->line)) {
        clash = &t;
        clash_line = it->line;
      }
    }
    if (clash)
      r_.fail(clash->line, "transition " +
                               pair_name(state_of(clash->pair), action_of(clash->pair)) +
                               ": action is declared unavailable (line " +
                               std::to_string(clash_line) + ") but has transitions");
    // coverage: every (s,a) of a non-terminal state has transitions or is declared unavailable,
    // and every non-terminal state has an available action. Walks the listed pairs only, so the
    // time does not depend on the declared sizes.
    struct Cover {
      std::int64_t pair;
      bool available;
      int line;
    };
    std::vector<Cover> cover;
    cover.reserve(sorted.size() + un.size());
    for (std::size_t i = 0; i < sorted.size(); ++i)
      if (i == 0 || sorted[i].pair != sorted[i - 1].pair)
        cover.push_back({sorted[i].pair, true, sorted[i].line});
    for (const auto& u : un) cover.push_back({u.pair, false, u.line});
    std::sort(cover.begin(), cover.end(),
              [](const Cover& x, const Cover& y) { return x.pair < y.pair; });
    const long long S = states_.count, A = actions_.count;
    std::size_t i = 0;
    auto missing = [&](long long s, long long a) {
      r_.fail(r_.last_line(), "transition " + pair_name(s, a) +
                                  ": no transitions; add them or declare the action unavailable");
    };
    long long s = 0;
    while (s < S) {
      if (is_terminal(static_cast<int>(s))) {
        while (i < cover.size() && state_of(cover[i].pair) == s)
          ++i;  // declared unavailable at a terminal state
        ++s;
        continue;
      }
      if (i == cover.size() || state_of(cover[i].pair) != s) missing(s, 0);
      bool any = false;
      int last = 0;
      for (long long a = 0; a < A; ++a, ++i) {
        if (i == cover.size() || cover[i].pair != s * A + a) missing(s, a);
        any = any || cover[i].available;
        last = std::max(last, cover[i].line);
      }
      if (!any)
        r_.fail(last, "state s=" + std::to_string(s) +
                          ": every action is declared unavailable, but a non-terminal state needs "
                          "at least one");
      // next state that has a listed pair, or the next state if that one is not terminal
      ++s;
      if (i < cover.size()) {
        const long long nexts = state_of(cover[i].pair);
        // states strictly between s and nexts must all be terminal
        auto it = std::upper_bound(terminal_.begin(), terminal_.end(), static_cast<int>(s) - 1);
        for (long long q = s; q < nexts; ++q, ++it)
          if (it == terminal_.end() || *it != q) missing(q, 0);
        s = nexts;
      } else {
        auto it = std::upper_bound(terminal_.begin(), terminal_.end(), static_cast<int>(s) - 1);
        for (long long q = s; q < S; ++q, ++it)
          if (it == terminal_.end() || *it != q) missing(q, 0);
        s = S;
      }
    }
  }

  DecomposedMdp<Scalar> build() {
    try {
      DecomposedMdpBuilder<Scalar> b(static_cast<int>(states_.count),
                                     static_cast<int>(actions_.count), component_names_);
      b.set_name(name_);
      if constexpr (std::is_same_v<Scalar, double>) {
        if (!double_issue_.empty()) throw NeedsExactReader{};
        const double g = to_double_nearest(*gamma_);
        rounded_ = rounded_ || from_double_exact(g) != *gamma_;
        b.set_gamma(g);
        // as DecomposedMdp::convert<double>() of the exact model
        b.set_representation_error(rounded_ ? ScalarTraits<double>::conversion_error : 0.0);
      } else {
        b.set_gamma(*gamma_);
        b.set_double_conversion_issue(double_issue_);
      }
      b.set_action_names(action_names_);
      if (!state_names_.empty()) b.set_state_names(state_names_);
      for (int s : terminal_) b.set_terminal(s);
      for (const auto& u : unavailable_) b.set_unavailable(state_of(u.pair), action_of(u.pair));
      if (rows_mode_) {
        b.set_rows(std::move(row_offset_), std::move(next_), std::move(probability_),
                   std::move(reward_));
        return b.build();
      }
      b.reserve(transitions_.size());
      const std::size_t K = component_names_.size();
      for (const auto& t : transitions_)
        b.add_transition(state_of(t.pair), action_of(t.pair), t.next, probability_[t.index],
                         std::span<const Scalar>(reward_.data() + t.index * K, K), t.line);
      return b.build();
    } catch (const InputError& e) {
      rethrow_builder_error(r_, e);
    }
  }

  QdmLines r_;
  bool header_done_ = false;
  int key_line_[6] = {0, 0, 0, 0, 0, 0};
  std::string name_;
  std::optional<Rational> gamma_;
  NameTable states_{"state", 0, {}}, actions_{"action", 0, {}};
  std::vector<std::string> state_names_, action_names_, component_names_;
  std::vector<std::string> terminal_tokens_;
  std::vector<int> terminal_;
  std::vector<TransitionRecord> transitions_;
  std::vector<UnavailableRecord> unavailable_;
  std::vector<Scalar> probability_, reward_;
  std::string double_issue_;
  // the double reader: probabilities in fixed point at scale 10^19, and whether any number was
  // rounded (DecomposedMdp::representation_error)
  std::vector<std::uint64_t> fixed_;
  bool rounded_ = false;
  // the double reader's row path: the model's CSR arrays (probability_ and reward_ above),
  // the pair of the row being read and its probability sum in fixed point
  bool rows_mode_ = false;
  std::size_t max_entries_ = 0, file_bytes_ = 0;
  std::vector<std::int64_t> row_offset_;
  std::vector<int> next_;
  std::int64_t row_pair_ = -1;
  Uint128 row_sum_ = 0;
  bool row_failed_ = false;  // a row whose sum is not 1 or with a duplicate successor
};

// ---------------------------------------------------------------------------------------------
// Writers

std::string format_number(const Rational& x) {
  return format_rational(x);
}
std::string format_number(double x) {
  if (x == 0) return "0";  // also -0.0: the format has no signed zero
  return ScalarTraits<double>::format(x);
}

void check_name(const std::string& n, const std::string& what) {
  if (!is_valid_name(n))
    throw InputError("write_model: " + what + " name " + quote(n) + " cannot be written (" +
                     kNameRule + ")");
}

void write_comment(std::string& out, const std::string& comment) {
  if (comment.empty()) return;
  std::string_view c = comment;
  if (c.back() == '\n') c.remove_suffix(1);
  std::size_t b = 0;
  for (;;) {
    std::size_t e = c.find('\n', b);
    std::string_view l = c.substr(b, e == std::string_view::npos ? std::string_view::npos : e - b);
    for (char ch : l) {
      const auto u = static_cast<unsigned char>(ch);
      if ((u < 0x20 && ch != '\t') || u == 0x7F)
        throw InputError("write: comment contains control character " + hex_byte(u));
    }
    out += l.empty() ? "#\n" : "# " + std::string(l) + "\n";
    if (e == std::string_view::npos) break;
    b = e + 1;
  }
}

template <class Scalar>
std::string model_text(const DecomposedMdp<Scalar>& m, const std::string& comment) {
  std::string o = std::string(kModelVersionLine) + "\n";
  write_comment(o, comment);
  const std::string& nm = m.name();
  if (!nm.empty()) {
    for (char c : nm) {
      const auto u = static_cast<unsigned char>(c);
      if (((u < 0x20 && c != '\t') || u > 0x7E) || c == '#')
        throw InputError("write_model: model name " + quote(nm) +
                         " cannot be written (printable ASCII and tabs only, no '#')");
    }
    if (nm.front() == ' ' || nm.front() == '\t' || nm.back() == ' ' || nm.back() == '\t')
      throw InputError("write_model: model name " + quote(nm) +
                       " cannot be written (leading or trailing blank)");
    o += "name " + nm + "\n";
  }
  o += "gamma " + format_number(m.gamma()) + "\n";
  auto names_line = [&](const char* key, long long n, const std::vector<std::string>& names,
                        const char* what) {
    o += std::string(key) + " " + std::to_string(n);
    std::unordered_map<std::string, int> seen;
    for (const auto& x : names) {
      check_name(x, what);
      if (!seen.emplace(x, 0).second)
        throw InputError("write_model: duplicate " + std::string(what) + " name " + quote(x) +
                         " cannot be written");
      o += " " + x;
    }
    o += "\n";
  };
  if (m.num_states() > ModelFileLimits::max_states ||
      m.num_actions() > ModelFileLimits::max_actions ||
      m.num_components() > ModelFileLimits::max_components ||
      m.num_pairs() > ModelFileLimits::max_pairs)
    throw InputError(
        "write_model: model exceeds the file format's size limits (docs/model-format.md)");
  names_line("states", m.num_states(), m.state_names(), "state");
  names_line("actions", m.num_actions(), m.action_names(), "action");
  names_line("components", m.num_components(), m.component_names(), "component");
  std::string term;
  for (int s = 0; s < m.num_states(); ++s)
    if (m.is_terminal(s)) term += " " + std::to_string(s);
  if (!term.empty()) o += "terminal" + term + "\n";
  for (int s = 0; s < m.num_states(); ++s)
    for (int a = 0; a < m.num_actions(); ++a)
      if (m.declared_unavailable(s, a))
        o += "unavailable " + std::to_string(s) + " " + std::to_string(a) + "\n";
  const int K = m.num_components();
  for (int s = 0; s < m.num_states(); ++s)
    for (int a = 0; a < m.num_actions(); ++a) {
      const auto p = m.pair(s, a);
      if (m.row_end(p) == m.row_begin(p)) continue;  // no Rational per empty pair: S*A can be large
      Rational sum(0);
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
        const std::string pt = format_number(m.probability(e));
        if constexpr (std::is_same_v<Scalar, double>) {
          if (!(m.probability(e) >= DBL_MIN))
            throw InputError("write_model: transition " + pair_name(s, a) + ": probability " + pt +
                             " is not a normal double and would not read back");
          sum += *parse_rational(pt);
        }
        o += "t " + std::to_string(s) + " " + std::to_string(a) + " " +
             std::to_string(m.next_state(e)) + " " + pt;
        for (int j = 0; j < K; ++j) {
          const std::string rt = format_number(m.reward(e, j));
          if constexpr (std::is_same_v<Scalar, double>) {
            if (m.reward(e, j) != 0 && !(std::abs(m.reward(e, j)) >= DBL_MIN))
              throw InputError("write_model: transition " + pair_name(s, a) + ": reward " + rt +
                               " is subnormal and would not read back as a double");
          }
          o += " " + rt;
        }
        o += "\n";
      }
      if constexpr (std::is_same_v<Scalar, double>) {
        if (sum != 1)
          throw InputError(
              "write_model: transition " + pair_name(s, a) +
              ": the probabilities, written as shortest decimals, sum to " +
              detail::show_with_decimal(sum) +
              ", not exactly 1, so the file would not read back (build the model with exact "
              "probabilities, e.g. as Rational)");
      }
    }
  return o;
}

// ---------------------------------------------------------------------------------------------
// Policies

struct PolicyRecord {
  int s, a, line;
  Rational p;
};

Policy<Rational> read_policy_impl(std::istream& in, const std::string& source,
                                  const DecomposedMdp<Rational>& mdp) {
  QdmLines r(in, source);
  std::string raw;
  if (!r.next_raw(raw))
    r.fail(1, std::string("empty file (expected first line '") + kPolicyVersionLine + "')");
  if (raw != kPolicyVersionLine) {
    if (raw.rfind(std::string(kPolicyMagic) + " ", 0) == 0)
      r.fail(1, "unsupported format version " + quote(raw.substr(std::strlen(kPolicyMagic) + 1)) +
                    " (this reader reads version 1; the first line must be exactly '" +
                    kPolicyVersionLine + "')");
    if (raw.rfind(kModelMagic, 0) == 0)
      r.fail(1, std::string("this is a model file, not a policy file (first line '") +
                    kPolicyVersionLine + "' expected)");
    r.fail(1, std::string("first line must be exactly '") + kPolicyVersionLine + "', got " +
                  quote(raw));
  }
  NameTable states{"state", mdp.num_states(), {}}, actions{"action", mdp.num_actions(), {}};
  for (int s = 0; s < static_cast<int>(mdp.state_names().size()); ++s)
    states.index.emplace(mdp.state_names()[s], s);
  for (int a = 0; a < mdp.num_actions(); ++a) actions.index.emplace(mdp.action_names()[a], a);
  int states_line = 0, actions_line = 0;
  bool records = false;
  std::vector<PolicyRecord> recs;
  std::string double_issue;  // Policy::double_conversion_issue
  std::string content;
  std::vector<std::string_view> tok;
  while (r.next(content, tok)) {
    const std::string_view key = tok[0];
    if (key == "states" || key == "actions") {
      const bool is_states = key == "states";
      const std::string skey(key);
      if (records)
        r.fail("header key '" + skey +
               "' after the first 'p' or 'd' line (header keys come first)");
      int& seen = is_states ? states_line : actions_line;
      if (seen)
        r.fail("duplicate key '" + skey + "' (first given on line " + std::to_string(seen) + ")");
      seen = r.line();
      if (tok.size() < 2) r.fail(skey + ": missing count");
      if (tok.size() > 2) r.fail(skey + ": unexpected " + quote(tok[2]) + " after the count");
      const long long n =
          parse_count(r, tok[1], skey, 1,
                      is_states ? ModelFileLimits::max_states : ModelFileLimits::max_actions);
      const long long want = is_states ? mdp.num_states() : mdp.num_actions();
      if (n != want)
        r.fail(skey + ": the policy is for " + std::to_string(n) + " " + skey + ", the model has " +
               std::to_string(want));
      continue;
    }
    if (key != "p" && key != "d")
      r.fail("unknown key " + quote(key) + " (expected one of states, actions, p, d)");
    if (!records) {
      records = true;
      if (!states_line)
        r.fail(
            "missing required key 'states' (header keys must come before the first 'p' or 'd' "
            "line)");
      if (!actions_line)
        r.fail(
            "missing required key 'actions' (header keys must come before the first 'p' or 'd' "
            "line)");
    }
    const bool det = key == "d";
    const std::size_t want = det ? 3 : 4;
    if (tok.size() != want)
      r.fail(std::string("policy: expected '") + (det ? "d S A" : "p S A PROB") + "', got " +
             std::to_string(tok.size()) + " fields");
    const int s = resolve(r, tok[1], states, "policy");
    const int a = resolve(r, tok[2], actions, "policy (s=" + std::to_string(s) + ")");
    const std::string where = "policy " + pair_name(s, a);
    if (mdp.is_terminal(s))
      r.fail(where + ": state " + std::to_string(s) + " is terminal and must have no action");
    if (!mdp.is_available(s, a))
      r.fail(where + ": action " + quote(mdp.action_label(a)) + " is not available at state " +
             std::to_string(s));
    Rational p(1);
    if (!det) {
      p = parse_number(r, tok[3], where + ": probability");
      if (!(p > 0 && p <= 1))
        r.fail(where + ": probability " + abbreviated(format_rational(p)) + " not in (0, 1]");
      const std::string why = double_conversion_problem(p);
      if (!why.empty() && double_issue.empty())
        double_issue = r.source() + ":" + std::to_string(r.line()) + ": " + where +
                       ": probability " + quote(tok[3]) + " " + why +
                       ": the policy cannot be evaluated in double without changing it; "
                       "evaluate it exactly with " +
                       option_names().exact;
    }
    recs.push_back({s, a, r.line(), std::move(p)});
  }
  if (!records) {
    if (!states_line) r.fail(r.last_line(), "missing required key 'states'");
    if (!actions_line) r.fail(r.last_line(), "missing required key 'actions'");
  }
  std::sort(recs.begin(), recs.end(), [](const PolicyRecord& x, const PolicyRecord& y) {
    return x.s != y.s ? x.s < y.s : x.a != y.a ? x.a < y.a : x.line < y.line;
  });
  const PolicyRecord* dup = nullptr;
  int dup_first = 0;
  for (std::size_t i = 1; i < recs.size(); ++i)
    if (recs[i].s == recs[i - 1].s && recs[i].a == recs[i - 1].a &&
        (!dup || recs[i].line < dup->line)) {
      dup = &recs[i];
      dup_first = recs[i - 1].line;
    }
  if (dup)
    r.fail(dup->line, "policy " + pair_name(dup->s, dup->a) + ": listed twice (first on line " +
                          std::to_string(dup_first) + ")");
  Policy<Rational> pol;
  pol.double_conversion_issue = std::move(double_issue);
  pol.offset.assign(mdp.num_states() + 1, 0);
  std::size_t i = 0;
  for (int s = 0; s < mdp.num_states(); ++s) {
    Rational sum(0);
    int first = INT_MAX;
    for (; i < recs.size() && recs[i].s == s; ++i) {
      sum += recs[i].p;
      first = std::min(first, recs[i].line);
      pol.action.push_back(recs[i].a);
      pol.probability.push_back(recs[i].p);
    }
    pol.offset[s + 1] = static_cast<std::int64_t>(pol.action.size());
    if (mdp.is_terminal(s)) continue;
    if (first == INT_MAX)
      r.fail(r.last_line(),
             "policy (s=" + std::to_string(s) + "): no action for a non-terminal state");
    if (sum != 1)
      r.fail(first, "policy (s=" + std::to_string(s) + "): probabilities sum to " +
                        detail::show_with_decimal(sum) + " (must be exactly 1)");
  }
  try {
    validate_policy(mdp, pol, "policy");
  } catch (const InputError& e) {
    r.fail(r.last_line(), e.what());
  }
  return pol;
}

template <class Scalar>
std::string policy_text(const DecomposedMdp<Scalar>& mdp, const Policy<Scalar>& pol) {
  validate_policy(mdp, pol, "write_policy");
  std::string o = std::string(kPolicyVersionLine) + "\n";
  o += "states " + std::to_string(mdp.num_states()) + "\n";
  o += "actions " + std::to_string(mdp.num_actions()) + "\n";
  for (int s = 0; s < mdp.num_states(); ++s) {
    std::vector<std::pair<int, Scalar>> row;
    for (auto i = pol.offset[s]; i < pol.offset[s + 1]; ++i)
      row.emplace_back(pol.action[i], pol.probability[i]);
    std::sort(row.begin(), row.end(),
              [](const auto& x, const auto& y) { return x.first < y.first; });
    if (row.size() == 1 && row[0].second == 1) {
      o += "d " + std::to_string(s) + " " + std::to_string(row[0].first) + "\n";
      continue;
    }
    Rational sum(0);
    for (const auto& [a, p] : row) {
      const std::string pt = format_number(p);
      if constexpr (std::is_same_v<Scalar, double>) sum += *parse_rational(pt);
      o += "p " + std::to_string(s) + " " + std::to_string(a) + " " + pt + "\n";
    }
    if constexpr (std::is_same_v<Scalar, double>) {
      if (!row.empty() && sum != 1)
        throw InputError("write_policy (s=" + std::to_string(s) +
                         "): the probabilities, written as shortest decimals, sum to " +
                         detail::show_with_decimal(sum) +
                         ", not exactly 1, so the file would not read back");
    }
  }
  return o;
}

}  // namespace

DecomposedMdp<Rational> read_model(std::istream& in, const std::string& source_name) {
  return ModelReader<Rational>(in, source_name).read();
}

namespace {
/// What a file that is not a regular one is, for the message ("is a FIFO").
const char* file_kind(mode_t mode) {
  return S_ISDIR(mode)    ? "is a directory"
         : S_ISCHR(mode)  ? "is a character device"
         : S_ISFIFO(mode) ? "is a FIFO"
                          : "is not a regular file";
}
}  // namespace

void require_regular_input(const std::string& path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0)
    throw InputError(path + ": cannot open for reading: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    throw InputError(path + ": " + file_kind(st.st_mode) +
                     ", not a regular file: give the path of a model file");
}

std::string read_regular_file(const std::string& path, std::uintmax_t max_bytes) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw InputError(path + ": cannot open for reading: " + std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat st;
  if (::fstat(fd, &st) != 0)
    throw InputError(path + ": cannot open for reading: " + std::strerror(errno));
  if (!S_ISREG(st.st_mode))
    throw InputError(path + ": " + file_kind(st.st_mode) + ", not a regular file");
  if (static_cast<std::uintmax_t>(st.st_size) > max_bytes)
    throw InputError(path + ": " + std::to_string(st.st_size) + " bytes, beyond the " +
                     std::to_string(max_bytes) + " this input may hold");
  std::string out;
  out.reserve(static_cast<std::size_t>(st.st_size));
  char buf[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw InputError(path + ": cannot read: " + std::strerror(errno));
    }
    if (n == 0) break;
    out.append(buf, static_cast<std::size_t>(n));
    if (out.size() > max_bytes)  // it grew while being read
      throw InputError(path + ": more than the " + std::to_string(max_bytes) +
                       " bytes this input may hold");
  }
  return out;
}

DecomposedMdp<Rational> read_model_file(const std::string& path) {
  require_regular_input(path);
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot open for reading: " + std::strerror(errno));
  return read_model(f, path);
}

namespace {

/// The file's line count and size: bounds of its transition lines, for the row path's
/// reservation (so that its arrays are allocated once, at the size they reach).
std::pair<std::size_t, std::size_t> count_lines(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::vector<char> buffer(std::size_t{1} << 20);
  std::size_t lines = 1, bytes = 0;
  while (f) {
    f.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const auto n = static_cast<std::size_t>(f.gcount());
    lines += static_cast<std::size_t>(std::count(buffer.data(), buffer.data() + n, '\n'));
    bytes += n;
  }
  return {lines, bytes};
}

}  // namespace

DecomposedMdp<double> read_model_file_double(const std::string& path, DoubleReadPath* taken) {
  require_regular_input(path);
  const auto [lines, bytes] = count_lines(path);
  for (const bool rows : {true, false}) {
    std::ifstream f(path, std::ios::binary);
    if (!f) throw InputError(path + ": cannot open for reading: " + std::strerror(errno));
    try {
      auto m = ModelReader<double>(f, path, rows, lines, bytes).read();
      if (taken) *taken = rows ? DoubleReadPath::rows : DoubleReadPath::records;
      return m;
    } catch (const RowsOutOfOrder&) {
      continue;  // the record path
    } catch (const NeedsExactReader&) {
    } catch (const InputError&) {
      // the exact reader gives the message (and decides: it may accept what the fast one
      // doubted)
    }
    break;
  }
  if (taken) *taken = DoubleReadPath::exact;
  return read_model_file(path).convert<double>();
}

void write_model(std::ostream& out, const DecomposedMdp<Rational>& mdp,
                 const std::string& comment) {
  out << model_text(mdp, comment);
  if (!out) throw InputError("write_model: stream write failed");
}

void write_model(std::ostream& out, const DecomposedMdp<double>& mdp, const std::string& comment) {
  out << model_text(mdp, comment);
  if (!out) throw InputError("write_model: stream write failed");
}

void write_model_file(const std::string& path, const DecomposedMdp<Rational>& mdp,
                      const std::string& comment) {
  write_file_atomically(path, model_text(mdp, comment));
}

void write_model_file(const std::string& path, const DecomposedMdp<double>& mdp,
                      const std::string& comment) {
  write_file_atomically(path, model_text(mdp, comment));
}

Policy<Rational> read_policy(std::istream& in, const std::string& source_name,
                             const DecomposedMdp<Rational>& mdp) {
  return read_policy_impl(in, source_name, mdp);
}

Policy<Rational> read_policy_file(const std::string& path, const DecomposedMdp<Rational>& mdp) {
  require_regular_input(path);
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot open for reading: " + std::strerror(errno));
  return read_policy_impl(f, path, mdp);
}

void write_policy(std::ostream& out, const DecomposedMdp<Rational>& mdp,
                  const Policy<Rational>& policy) {
  out << policy_text(mdp, policy);
  if (!out) throw InputError("write_policy: stream write failed");
}

void write_policy(std::ostream& out, const DecomposedMdp<double>& mdp,
                  const Policy<double>& policy) {
  out << policy_text(mdp, policy);
  if (!out) throw InputError("write_policy: stream write failed");
}

void write_policy_file(const std::string& path, const DecomposedMdp<Rational>& mdp,
                       const Policy<Rational>& policy) {
  write_file_atomically(path, policy_text(mdp, policy));
}

}  // namespace qdecomp

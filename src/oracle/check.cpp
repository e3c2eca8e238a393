#include "qdecomp/oracle/check.hpp"

#include <exception>
#include <thread>

#include <sys/stat.h>

#include <fmt/format.h>
#include <boost/math/distributions/students_t.hpp>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <sstream>
#include <unordered_map>

#include "qdecomp/mdp/integer_text.hpp"
#include "qdecomp/mdp/line_reader.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/oracle/npy.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/policy_evaluation.hpp"
#include "qdecomp/solvers/references.hpp"

namespace qdecomp::oracle {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string fmt_double(double x) {
  return ScalarTraits<double>::format(x);
}

/// Splits one CSV line (RFC 4180: quoted fields with "" for a quote).
std::vector<std::string> split_csv(const std::string& line, const std::string& where) {
  std::vector<std::string> out;
  std::string cur;
  bool quoted = false, was_quoted = false;
  for (std::size_t i = 0; i < line.size(); ++i) {
    const char c = line[i];
    if (quoted) {
      if (c == '"') {
        if (i + 1 < line.size() && line[i + 1] == '"') {
          cur += '"';
          ++i;
        } else {
          quoted = false;
        }
      } else {
        cur += c;
      }
    } else if (c == ',') {
      out.push_back(cur);
      cur.clear();
      was_quoted = false;
    } else if (c == '"' && cur.empty() && !was_quoted) {
      quoted = was_quoted = true;
    } else {
      cur += c;
    }
  }
  if (quoted) throw InputError(where + ": unterminated quoted field");
  out.push_back(cur);
  return out;
}

/// A name of `names` or an index in [0, n).
class NameIndex {
 public:
  NameIndex(const std::vector<std::string>& names, int n) : n_(n) {
    for (int i = 0; i < static_cast<int>(names.size()); ++i) index_.emplace(names[i], i);
  }
  int find(const std::string& text, const std::string& where, const char* what) const {
    if (auto it = index_.find(text); it != index_.end()) return it->second;
    if (const auto v = decimal_integer_value(text, 0, n_ - 1)) return static_cast<int>(*v);
    throw InputError(where + ": " + what + " '" + text +
                     "' is neither a name of the model nor an " + "index in [0, " +
                     std::to_string(n_) + ")");
  }

 private:
  std::unordered_map<std::string, int> index_;
  int n_;
};

double parse_number(const std::string& text, const std::string& where, const char* what) {
  double v = 0;
  const char* b = text.data();
  const char* e = b + text.size();
  while (b < e && *b == ' ') ++b;
  while (e > b && e[-1] == ' ') --e;
  const auto r = std::from_chars(b, e, v);
  if (b != e && r.ec == std::errc::result_out_of_range && r.ptr == e)
    throw InputError(where + ": " + what + " '" + abbreviated(text) +
                     "' is beyond the range of double (its magnitude under- or overflows)");
  if (b == e || r.ec != std::errc() || r.ptr != e)
    throw InputError(where + ": " + what + " '" + abbreviated(text) + "' is not a number");
  return v;
}

void require_certified(const Certificate& c, const std::string& what) {
  if (!c.has_values() || c.accuracy == Accuracy::none)
    throw InputError("check: the reference " + what + " could not be computed: " +
                     to_string(c.status) + (c.message.empty() ? "" : " (" + c.message + ")"));
}

}  // namespace

CheckReferences check_references(const DecomposedMdp<double>& mdp, const CheckOptions& o,
                                 const Policy<double>* policy) {
  o.validate();
  // the two references are independent: solved side by side; the check needs Q~_j and pi~
  // only (no evaluation of pi~), and Q_j^pi for --against policy
  ReferenceRequest request;
  request.method =
      o.value_iteration ? ReferenceMethod::value_iteration : ReferenceMethod::policy_iteration;
  request.tolerance = o.solver_tolerance;
  request.optimal = request.selfish = true;
  request.selfish_policy_values = false;
  request.side_by_side = true;
  References<double> refs =
      solve_references(mdp, request, o.against == CheckTarget::policy ? policy : nullptr);
  const OptimalComponents<double>& star = *refs.optimal;
  const SelfishComponents<double>& selfish = *refs.selfish;
  require_certified(star.certificate, "Q*_j");
  CheckReferences r;
  r.against = o.against;
  r.solver_tolerance = o.solver_tolerance;
  r.value_iteration = o.value_iteration;
  r.pi_star = star.total.policy;
  r.pi_tilde = selfish.policy;
  const int K = mdp.num_components();
  const std::size_t SA = static_cast<std::size_t>(mdp.num_pairs());
  std::vector<double> tilde(SA * K);
  double tilde_bound = 0;
  for (int j = 0; j < K; ++j) {
    require_certified(selfish.selfish[j].certificate, "Q~_" + mdp.component_names()[j]);
    std::copy(selfish.selfish[j].q.begin(), selfish.selfish[j].q.end(), tilde.begin() + j * SA);
    tilde_bound = std::max(tilde_bound, selfish.selfish[j].certificate.bound);
  }
  const std::vector<double>& qstar = star.components.q;  // [(j S + s) A + a]
  const double star_bound = star.certificate.bound;
  if (o.against == CheckTarget::selfish) {
    r.target = tilde;
    r.other = qstar;
    r.target_bound = tilde_bound;
    r.other_bound = star_bound;
    r.target_name = "Q~_j";
    r.other_name = "Q*_j";
  } else if (o.against == CheckTarget::optimal) {
    r.target = qstar;
    r.other = tilde;
    r.target_bound = star_bound;
    r.other_bound = tilde_bound;
    r.target_name = "Q*_j";
    r.other_name = "Q~_j";
  } else {
    if (!policy) throw InputError("check: --against policy needs a policy");
    const auto& pv = *refs.evaluated;
    require_certified(pv.certificate, "Q_j^pi");
    r.target = pv.q;
    r.target_bound = pv.certificate.bound;
    r.target_name = "Q_j^pi";
    r.other = qstar;
    r.other_bound = star_bound;
    r.other_name = "Q*_j";
  }
  return r;
}

const char* to_string(CheckTarget t) {
  switch (t) {
    case CheckTarget::selfish:
      return "selfish";
    case CheckTarget::optimal:
      return "optimal";
    case CheckTarget::policy:
      return "policy";
  }
  return "?";
}

Verdict verdict_of(int passed, int failed, int unjudged, bool partial) {
  if (failed > 0) return Verdict::fail;
  if (passed == 0) return Verdict::nothing_judged;
  if (unjudged > 0 && !partial) return Verdict::incomplete;
  return Verdict::pass;
}

std::string to_string(Verdict v, int unjudged, bool partial) {
  switch (v) {
    case Verdict::pass:
      return partial && unjudged > 0 ? "PASS (partial)" : "PASS";
    case Verdict::fail:
      return "FAIL";
    case Verdict::incomplete:
      return "INCOMPLETE";
    case Verdict::nothing_judged:
    default:
      return "NOTHING JUDGED";
  }
}

std::string unjudged_line(int passed, int failed, int unjudged, bool partial,
                          const std::string& why) {
  const int total = passed + failed + unjudged;
  if (passed + failed == 0)
    return fmt::format(
        "not judged: all {} entries ({}); no verdict is a pass without a judged "
        "entry",
        total, why);
  if (unjudged == 0) return "";
  return fmt::format(
      "not judged: {} of {} entries ({}); {}", unjudged, total, why,
      partial ? "a partial check: the verdict covers the other " + std::to_string(passed + failed)
              : std::string("the verdict is INCOMPLETE unless a partial check is "
                            "asked for (check --partial, Python partial=True)"));
}

const char* to_string(EntryStatus s) {
  switch (s) {
    case EntryStatus::pass:
      return "pass";
    case EntryStatus::fail:
      return "fail";
    case EntryStatus::unvisited:
      return "unvisited";
  }
  return "?";
}

void CheckOptions::validate() const {
  if (!(alpha > 0 && alpha < 1))
    throw InputError("alpha: " + fmt_double(alpha) + " must be in (0, 1)");
  if (!(allowance >= 0) || !std::isfinite(allowance))
    throw InputError("allowance: " + fmt_double(allowance) + " must be finite and >= 0");
  if (!(tolerance >= 0 || tolerance == -1) || !std::isfinite(tolerance))
    throw InputError("tolerance: " + fmt_double(tolerance) + " must be >= 0 (or -1: automatic)");
  if (!(min_visits >= 0) || !std::isfinite(min_visits))
    throw InputError("min-visits: " + fmt_double(min_visits) + " must be finite and >= 0");
  if (min_runs < 2) throw InputError("min-runs: " + std::to_string(min_runs) + " must be >= 2");
  if (!(solver_tolerance > 0) || !std::isfinite(solver_tolerance))
    throw InputError("solver tolerance: must be finite and > 0");
}

LearnedTables read_tables_csv(const std::string& text, const std::string& source,
                              const DecomposedMdp<double>& mdp) {
  const int K = mdp.num_components(), S = mdp.num_states(), A = mdp.num_actions();
  std::vector<std::string> state_names;
  for (int s = 0; s < S; ++s) state_names.push_back(mdp.state_label(s));
  const NameIndex comp(mdp.component_names(), K), state(state_names, S),
      action(mdp.action_names(), A);
  std::istringstream in(text);
  std::string line;
  int lineno = 0;
  int col[6] = {-1, -1, -1, -1, -1, -1};  // run, component, state, action, value, visits
  const char* names[6] = {"run", "component", "state", "action", "value", "visits"};
  bool header = false;
  struct Row {
    long long run;
    int j, s, a;
    double value, visits;
    int line;
  };
  std::vector<Row> rows;
  std::size_t width = 0;
  // a table of one component named 'total' (when no component has that name): a global
  // learner's table, T = 1
  const bool total_free = std::find(mdp.component_names().begin(), mdp.component_names().end(),
                                    "total") == mdp.component_names().end();
  int total_rows = 0, component_rows = 0;
  LineReader lines(in, source, ModelFileLimits::max_line_bytes);  // CRLF reads as LF
  while (lines.next(line)) {
    lineno = lines.line_number();
    if (lineno == 1 && line.rfind("\xEF\xBB\xBF", 0) == 0) line.erase(0, 3);  // UTF-8 BOM
    if (line.empty() || line[0] == '#') continue;
    const std::string where = source + ":" + std::to_string(lineno);
    for (std::size_t i = 0; i < line.size(); ++i) {
      const auto c = static_cast<unsigned char>(line[i]);
      if ((c < 0x20 && c != '\t') || c == 0x7F) {
        char hex[8];
        std::snprintf(hex, sizeof hex, "0x%02X", c);
        throw InputError(where + ": control character " + hex + " at column " +
                         std::to_string(i + 1) + " (binary data? the tables are CSV text)");
      }
    }
    auto f = split_csv(line, where);
    if (!header) {
      for (std::size_t i = 0; i < f.size(); ++i)
        for (int c = 0; c < 6; ++c)
          if (f[i] == names[c]) {
            if (col[c] >= 0) throw InputError(where + ": header: column '" + f[i] + "' twice");
            col[c] = static_cast<int>(i);
          }
      for (int c = 0; c < 5; ++c)
        if (col[c] < 0)
          throw InputError(where + ": header: no column '" + names[c] +
                           "' (need run, component, state, action, value; optional visits)");
      width = f.size();
      header = true;
      continue;
    }
    if (f.size() != width)
      throw InputError(where + ": " + std::to_string(f.size()) + " fields, the header has " +
                       std::to_string(width));
    long long run = 0;
    {
      const std::string& t = f[col[0]];
      const auto v = decimal_integer_value(t, std::numeric_limits<long long>::min(),
                                           std::numeric_limits<long long>::max());
      if (!v) throw InputError(where + ": run '" + abbreviated(t) + "' is not an integer");
      run = static_cast<long long>(*v);
    }
    const bool total = total_free && f[col[1]] == "total";
    (total ? total_rows : component_rows) += 1;
    if (total_rows > 0 && component_rows > 0)
      throw InputError(where + ": component '" + abbreviated(f[col[1]]) + "': the table mixes " +
                       "'total' (a global learner's one table) with the model's components");
    Row row{run,
            total ? 0 : comp.find(f[col[1]], where, "component"),
            state.find(f[col[2]], where, "state"),
            action.find(f[col[3]], where, "action"),
            parse_number(f[col[4]], where, "value"),
            col[5] >= 0 ? parse_number(f[col[5]], where, "visits") : kNaN,
            lineno};
    if (!std::isfinite(row.value))
      throw InputError(where + ": value '" + abbreviated(f[col[4]]) +
                       "' is not finite (leave the entry out if the run has no value)");
    if (col[5] >= 0 && !(row.visits >= 0))
      throw InputError(where + ": visits '" + abbreviated(f[col[5]]) + "' must be >= 0");
    rows.push_back(row);
  }
  if (!header) throw InputError(source + ": empty (expected a header line)");
  if (rows.empty()) throw InputError(source + ": no entries after the header");
  std::map<long long, int> run_index;
  for (const auto& r : rows) run_index.emplace(r.run, 0);
  int n = 0;
  for (auto& [k, v] : run_index) v = n++;
  LearnedTables t;
  t.runs = n;
  t.components = total_rows > 0 ? 1 : K;
  t.states = S;
  t.actions = A;
  const std::size_t size = static_cast<std::size_t>(n) * t.components * S * A;
  if (size > kMaxTableEntries)
    throw InputError(source + ": " + std::to_string(n) + " runs x " + std::to_string(t.components) +
                     " tables x " + std::to_string(S) + " states x " + std::to_string(A) +
                     " actions = " + std::to_string(size) + " entries, beyond the " +
                     std::to_string(kMaxTableEntries) + " that check holds (about " +
                     std::to_string(size * 20 / (1u << 30)) + " GiB): judge fewer runs at once");
  t.value.assign(size, kNaN);
  if (col[5] >= 0) t.visits.assign(size, kNaN);
  std::vector<int> first_line(size, 0);
  for (const auto& r : rows) {
    const std::size_t i =
        ((static_cast<std::size_t>(run_index[r.run]) * t.components + r.j) * S + r.s) * A + r.a;
    if (first_line[i] != 0)
      throw InputError(source + ":" + std::to_string(r.line) + ": entry (run " +
                       std::to_string(r.run) + ", component " +
                       (t.components == K ? mdp.component_names()[r.j] : std::string("total")) +
                       ", state " + mdp.state_label(r.s) + ", action " + mdp.action_label(r.a) +
                       ") repeats line " + std::to_string(first_line[i]));
    first_line[i] = r.line;
    t.value[i] = r.value;
    if (!t.visits.empty()) t.visits[i] = r.visits;
  }
  return t;
}

LearnedTables tables_from_arrays(const std::vector<std::int64_t>& shape, std::vector<double> values,
                                 const std::vector<double>* visits,
                                 const std::vector<std::int64_t>* visits_shape,
                                 const DecomposedMdp<double>& mdp, const std::string& source) {
  const std::int64_t K = mdp.num_components(), S = mdp.num_states(), A = mdp.num_actions();
  auto text = [](const std::vector<std::int64_t>& sh) {
    std::string t = "(";
    for (std::size_t i = 0; i < sh.size(); ++i) t += (i ? ", " : "") + std::to_string(sh[i]);
    return t + (sh.size() == 1 ? ",)" : ")");
  };
  const bool one = shape.size() == 3;
  const std::int64_t T = shape.size() >= 3 ? shape[shape.size() - 3] : -1;
  if (!(shape.size() == 3 || shape.size() == 4) || (T != K && T != 1) ||
      shape[shape.size() - 2] != S || shape[shape.size() - 1] != A)
    throw InputError(source + ": shape " + text(shape) + "; expected (runs, " + std::to_string(K) +
                     ", " + std::to_string(S) + ", " + std::to_string(A) + ") or (" +
                     std::to_string(K) + ", " + std::to_string(S) + ", " + std::to_string(A) +
                     ") for the model's components, states and actions (or 1 in place of " +
                     std::to_string(K) + ": a global learner's one table)");
  for (std::size_t i = 0; i < values.size(); ++i)
    if (std::isinf(values[i]))
      throw InputError(source + ": value at flat index " + std::to_string(i) +
                       " is infinite (NaN marks an entry without a value)");
  LearnedTables t;
  t.runs = one ? 1 : static_cast<int>(shape[0]);
  if (t.runs < 1) throw InputError(source + ": no runs (shape " + text(shape) + ")");
  t.components = static_cast<int>(T);
  t.states = static_cast<int>(S);
  t.actions = static_cast<int>(A);
  t.value = std::move(values);
  if (visits) {
    if (!visits_shape || *visits_shape != shape)
      throw InputError(source + ": the visits' shape " +
                       (visits_shape ? text(*visits_shape) : std::string("?")) +
                       " differs from the tables' " + text(shape));
    for (std::size_t i = 0; i < visits->size(); ++i) {
      const double n = (*visits)[i];
      if (!(n >= 0) || !std::isfinite(n) || n != std::floor(n))
        throw InputError(source + ": visit count at flat index " + std::to_string(i) + " is " +
                         fmt_double(n) + " (counts are finite integers >= 0)");
    }
    t.visits = *visits;
  }
  return t;
}

std::string read_text_file(const std::string& path) {
  return read_regular_file(path);
}

LearnedTables read_tables_file(const std::string& path, const std::string& visits_path,
                               const DecomposedMdp<double>& mdp) {
  const bool npz = path.size() > 4 && path.compare(path.size() - 4, 4, ".npz") == 0;
  if (npz) {  // numpy.savez(path, tables=Q[, visits=N])
    if (!visits_path.empty())
      throw InputError("--visits: not with a .npz file (save the counts in it as 'visits')");
    std::optional<NpyArray> v, n;
    for (auto& [name, member] : read_npz(read_text_file(path), path)) {
      if (name == "tables.npy")
        v = read_npy(member, path + ":tables.npy");
      else if (name == "visits.npy")
        n = read_npy(member, path + ":visits.npy");
      else
        throw InputError(path + ": member '" + abbreviated(name) +
                         "' (the members are tables and, optionally, visits)");
    }
    if (!v) throw InputError(path + ": no array 'tables' (write numpy.savez(path, tables=Q))");
    return tables_from_arrays(v->shape, std::move(v->data), n ? &n->data : nullptr,
                              n ? &n->shape : nullptr, mdp, path);
  }
  const bool npy = path.size() > 4 && path.compare(path.size() - 4, 4, ".npy") == 0;
  if (!visits_path.empty() && !npy)
    throw InputError("--visits: only with --tables FILE.npy (a CSV file has a visits column)");
  if (!npy) return read_tables_csv(read_text_file(path), path, mdp);
  NpyArray v = read_npy(read_text_file(path), path);
  std::optional<NpyArray> n;
  if (!visits_path.empty()) n = read_npy(read_text_file(visits_path), visits_path);
  return tables_from_arrays(v.shape, std::move(v.data), n ? &n->data : nullptr,
                            n ? &n->shape : nullptr, mdp, path);
}

CheckResult check_tables(const DecomposedMdp<double>& mdp, const LearnedTables& tables,
                         const CheckOptions& o, const Policy<double>* policy) {
  return check_tables(mdp, tables, o, check_references(mdp, o, policy));
}

CheckResult check_tables(const DecomposedMdp<double>& mdp, const LearnedTables& tables,
                         const CheckOptions& o, const CheckReferences& ref) {
  o.validate();
  if (ref.against != o.against || ref.solver_tolerance != o.solver_tolerance ||
      ref.value_iteration != o.value_iteration)
    throw InputError("check: the references were computed for other options");
  const int MK = mdp.num_components(), S = mdp.num_states(), A = mdp.num_actions();
  if ((tables.components != MK && tables.components != 1) || tables.states != S ||
      tables.actions != A)
    throw InputError("check: tables of " + std::to_string(tables.components) + " components x " +
                     std::to_string(tables.states) + " states x " + std::to_string(tables.actions) +
                     " actions for a model of " + std::to_string(MK) + " x " + std::to_string(S) +
                     " x " + std::to_string(A));
  if (tables.runs < 1) throw InputError("check: no runs");
  // a global learner's one table: judged against the references summed over the components
  const bool global = tables.components == 1 && MK > 1;
  if (global && o.against == CheckTarget::selfish)
    throw InputError(
        "check: one table of the total (a global learner) converges to Q* = sum_j Q*_j, for "
        "global Q-learning and global Sarsa alike: judge it against optimal (the selfish Q~_j "
        "are the limits of local Q-learners' component tables)");
  const int K = tables.components;
  const std::size_t size = static_cast<std::size_t>(tables.runs) * K * S * A;
  if (tables.value.size() != size || (!tables.visits.empty() && tables.visits.size() != size))
    throw InputError("check: table arrays of the wrong length");
  CheckResult res;
  res.partial = o.partial;
  res.against = o.against;
  res.global = global;
  res.reference_name = ref.target_name;
  res.other_name = ref.other_name;
  res.runs = tables.runs;
  res.many_runs = tables.runs >= 2;
  res.reference_bound = ref.target_bound;
  res.other_bound = ref.other_bound;
  res.pi_star = ref.pi_star;
  res.pi_tilde = ref.pi_tilde;
  const std::size_t SA = static_cast<std::size_t>(S) * A;
  if (ref.target.size() != SA * MK || ref.other.size() != SA * MK)
    throw InputError("check: the references are of another model");
  // the references of the tables: per component, or (global) summed, with the bounds summed
  std::vector<double> target = ref.target, other = ref.other;
  double target_bound = ref.target_bound, other_bound = ref.other_bound;
  if (global) {
    target.assign(SA, 0.0);
    other.assign(SA, 0.0);
    for (int j = 0; j < MK; ++j)
      for (std::size_t i = 0; i < SA; ++i) {
        target[i] += ref.target[j * SA + i];
        other[i] += ref.other[j * SA + i];
      }
    target_bound *= MK;
    other_bound *= MK;
    auto summed = [](const std::string& name) {
      if (name == "Q*_j") return std::string("Q*");
      if (name == "Q_j^pi") return std::string("Q^pi");
      return "sum_j " + name;
    };
    res.reference_name = summed(ref.target_name);
    res.other_name = summed(ref.other_name);
    res.reference_bound = target_bound;
    res.other_bound = other_bound;
  }
  auto usable = [&](int r, int j, int s, int a) {
    const std::size_t i = ((static_cast<std::size_t>(r) * K + j) * S + s) * A + a;
    if (!std::isfinite(tables.value[i])) return false;
    return tables.visits.empty() || tables.visits[i] >= o.min_visits;
  };
  // the entries and their samples
  double max_ref = 0;
  for (int j = 0; j < K; ++j)
    for (int s = 0; s < S; ++s) {
      if (mdp.is_terminal(s)) continue;
      for (int a = 0; a < A; ++a) {
        if (!mdp.is_available(s, a)) continue;
        CheckEntry e;
        e.component = j;
        e.state = s;
        e.action = a;
        e.reference = target[j * SA + s * A + a];
        e.other = other[j * SA + s * A + a];
        max_ref = std::max(max_ref, std::abs(e.reference));
        double sum = 0;
        for (int r = 0; r < tables.runs; ++r)
          if (usable(r, j, s, a)) {
            sum += tables.get(r, j, s, a);
            ++e.runs;
          }
        if (e.runs > 0) {
          e.mean = sum / e.runs;
          double ss = 0;
          for (int r = 0; r < tables.runs; ++r)
            if (usable(r, j, s, a)) ss += std::pow(tables.get(r, j, s, a) - e.mean, 2);
          e.sd = e.runs >= 2 ? std::sqrt(ss / (e.runs - 1)) : 0.0;
        }
        res.entries.push_back(e);
      }
    }
  const int needed = res.many_runs ? o.min_runs : 1;
  int judged = 0, smallest_n = std::numeric_limits<int>::max();
  for (const auto& e : res.entries)
    if (e.runs >= needed) {
      ++judged;
      smallest_n = std::min(smallest_n, e.runs);
    }
  res.tolerance = o.tolerance >= 0 ? o.tolerance : 1e-2 * std::max(1.0, max_ref);
  if (res.many_runs && judged > 0) {
    res.level = 1 - o.alpha / judged;
    res.t_quantile = boost::math::quantile(boost::math::complement(
        boost::math::students_t(smallest_n - 1.0), o.alpha / (2.0 * judged)));
    res.statement =
        "each entry's interval: mean +- t_{n-1}(1 - alpha/(2M)) sd/sqrt(n) + allowance " +
        fmt_double(o.allowance) +
        " + the reference's certified bound; M = " + std::to_string(judged) +
        " entries judged, alpha = " + fmt_double(o.alpha) +
        ": if the runs were independent and each entry normal with mean " + res.reference_name +
        ", the probability that any entry fails is at most " + fmt_double(o.alpha) +
        " (Bonferroni)";
  } else if (!res.many_runs) {
    res.statement = "one run: an entry passes when |value - " + res.reference_name +
                    "| <= " + fmt_double(res.tolerance) +
                    (o.tolerance >= 0 ? "" : " (automatic: 1e-2 max(1, max |reference|))") +
                    " + the reference's certified bound; no statistical statement";
  }
  double ss_ref = 0, ss_other = 0;
  int with_mean = 0;
  std::map<int, double> t_by_runs;  // the quantile depends on the entry only through n
  for (auto& e : res.entries) {
    // only entries where the two limits differ beyond their bounds tell them apart
    if (e.runs > 0 && std::abs(e.reference - e.other) > target_bound + other_bound) {
      ss_ref += std::pow(e.mean - e.reference, 2);
      ss_other += std::pow(e.mean - e.other, 2);
      ++with_mean;
    }
    if (e.runs < needed) {
      e.status = EntryStatus::unvisited;
      ++res.unvisited;
      continue;
    }
    if (res.many_runs) {
      auto [it, fresh] = t_by_runs.try_emplace(e.runs, 0.0);
      if (fresh)
        it->second = boost::math::quantile(boost::math::complement(
            boost::math::students_t(e.runs - 1.0), o.alpha / (2.0 * judged)));
      const double t = it->second;
      e.half_width = t * e.sd / std::sqrt(static_cast<double>(e.runs));
    } else {
      e.half_width = res.tolerance;
    }
    const double allow = e.half_width + (res.many_runs ? o.allowance : 0.0);
    const double dev = std::abs(e.mean - e.reference);
    res.max_deviation = std::max(res.max_deviation, dev);
    e.status = dev <= allow + target_bound ? EntryStatus::pass : EntryStatus::fail;
    e.inside_other = std::abs(e.mean - e.other) <= allow + other_bound;
    (e.status == EntryStatus::pass ? res.passed : res.failed) += 1;
    res.inside_other += e.inside_other;
  }
  if (with_mean > 0) {
    res.rms_reference = std::sqrt(ss_ref / with_mean);
    res.rms_other = std::sqrt(ss_other / with_mean);
  }
  res.distinguishing = with_mean;
  res.closer_to = with_mean == 0                      ? "either (the two limits agree here)"
                  : res.rms_reference < res.rms_other ? res.reference_name
                  : res.rms_other < res.rms_reference ? res.other_name
                                                      : "equally close";
  // an initial value that exposes terminal and unavailable-action bugs on this model
  {
    bool hides = false;
    for (int s = 0; s < S && !hides; ++s)
      for (int a = 0; a < A && !hides; ++a) hides = mdp.is_terminal(s) || !mdp.is_available(s, a);
    double top = 0;
    for (const auto& e : res.entries)
      top = std::max({top, std::abs(e.reference), std::abs(e.other)});
    if (hides)
      res.suggested_initial_q =
          std::floor((top + std::max(target_bound, other_bound)) / (global ? MK : 1)) + 1;
  }
  // swapped components: the permutation of the references' components that the means fit best
  if (!global && K >= 2 && K <= 6 && res.failed > 0) {
    std::vector<int> perm(static_cast<std::size_t>(K));
    for (int j = 0; j < K; ++j) perm[j] = j;
    auto rms_of = [&](const std::vector<int>& p) {
      double ss = 0;
      int n = 0;
      for (const auto& e : res.entries)
        if (e.runs > 0) {
          ss += std::pow(e.mean - target[p[e.component] * SA + e.state * A + e.action], 2);
          ++n;
        }
      return n > 0 ? std::sqrt(ss / n) : 0.0;
    };
    const double identity = rms_of(perm);
    double best = identity;
    std::vector<int> best_perm = perm;
    while (std::next_permutation(perm.begin(), perm.end())) {
      const double r = rms_of(perm);
      if (r < best) {
        best = r;
        best_perm = perm;
      }
    }
    if (best < identity / 2) {
      res.permutation = best_perm;
      res.rms_permuted = best;
    }
  }
  // greedy policies
  res.greedy.assign(S, -1);
  res.greedy_agreeing.assign(S, 0);
  for (int s = 0; s < S; ++s) {
    if (mdp.is_terminal(s)) continue;
    std::vector<int> votes(A, 0);
    for (int r = 0; r < tables.runs; ++r) {
      int best = -1;
      double best_v = -std::numeric_limits<double>::infinity();
      for (int a = 0; a < A; ++a) {
        if (!mdp.is_available(s, a)) continue;
        double v = 0;
        bool ok = true;
        for (int j = 0; j < K && ok; ++j) {
          const double x = tables.get(r, j, s, a);
          ok = std::isfinite(x);
          v += x;
        }
        if (ok && v > best_v) {
          best_v = v;
          best = a;
        }
      }
      if (best >= 0) ++votes[best];
    }
    const auto it = std::max_element(votes.begin(), votes.end());
    if (*it == 0) continue;
    res.greedy[s] = static_cast<int>(it - votes.begin());
    res.greedy_agreeing[s] = *it;
    ++res.policy_states;
    res.greedy_equals_pi_star += res.greedy[s] == res.pi_star[s];
    res.greedy_equals_pi_tilde += res.greedy[s] == res.pi_tilde[s];
  }
  return res;
}

}  // namespace qdecomp::oracle

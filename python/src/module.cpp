// The compiled part of the Python module `qdecomp` (docs/python.md): models (exact, with their
// double conversion cached), the reference solvers, and the conversion of results to numpy
// arrays (double) or arrays of fractions.Fraction (exact). The array-shape logic (dense P,
// CSR triples, the Gymnasium dictionary) is in python/qdecomp/__init__.py, which hands this
// module flat transition lists.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "qdecomp/learn/learner_spec.hpp"
#include "qdecomp/learn/limits.hpp"
#include "qdecomp/learn/schedule_text.hpp"
#include "qdecomp/mdp/array_model.hpp"
#include "qdecomp/mdp/interchange.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/mdp/option_names.hpp"
#include "qdecomp/oracle/check.hpp"
#include "qdecomp/oracle/compare.hpp"
#include "qdecomp/oracle/features_io.hpp"
#include "qdecomp/oracle/trace_check.hpp"
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/optimal.hpp"
#include "qdecomp/solvers/policy_evaluation.hpp"
#include "qdecomp/solvers/references.hpp"
#include "qdecomp/solvers/td_fixed_point.hpp"

namespace py = pybind11;
using namespace qdecomp;
using learn::describe_options;
using learn::is_local;
using learn::kMaxSeeds;
using learn::kMaxSteps;
using learn::kMaxThreads;
using learn::learner_options;
using learn::LearnerOptions;
using learn::LearnerSpec;
using learn::parse_exploration;
using learn::parse_seed;
using learn::parse_step_size;
using learn::set_start_states;
using learn::SettingNames;
using learn::Simulator;

namespace {

/// A model: the exact model is the model; the double one is its nearest rounding (relative
/// error 2^-53 per number, which every certificate covers). Either is made from the other when
/// first needed: from a file or exact input the exact model comes first; from float arrays
/// that need no rationals (array_model.hpp, build_array_model_fast) the double model does, and
/// the exact one is then its numbers' shortest decimals (read back from its canonical text).
struct Model {
  mutable std::shared_ptr<const DecomposedMdp<Rational>> exact;
  mutable std::shared_ptr<const DecomposedMdp<double>> dbl;
  Rational gamma;      ///< exact
  std::string report;  ///< how the arrays were converted (empty for files)
  mutable std::mutex made;
  /// References of `check`, by target and policy (solving them is most of a check's time).
  mutable std::mutex references_mutex;
  mutable std::map<std::tuple<int, double, std::vector<int>>,
                   std::shared_ptr<const oracle::CheckReferences>>
      references;

  const DecomposedMdp<double>& as_double() const {
    std::lock_guard<std::mutex> lock(made);
    if (!dbl) {
      if (!exact->double_conversion_issue().empty())
        throw InputError(exact->double_conversion_issue());
      dbl = std::make_shared<DecomposedMdp<double>>(exact->convert<double>());
    }
    return *dbl;
  }
  const DecomposedMdp<Rational>& exact_model() const {
    std::lock_guard<std::mutex> lock(made);
    if (!exact) {
      std::stringstream text;
      write_model(text, *dbl);
      exact = std::make_shared<DecomposedMdp<Rational>>(read_model(text, "model"));
    }
    return *exact;
  }
  /// f(the model that exists), for its structure (sizes, names: the same in both).
  template <class F>
  auto structure(F&& f) const {
    if (exact) return f(*exact);
    return f(*dbl);
  }
};

py::object fraction(const Rational& q) {
  static py::object Fraction = py::module_::import("fractions").attr("Fraction");
  return Fraction(py::int_(py::str(q.get_num().get_str())),
                  py::int_(py::str(q.get_den().get_str())));
}

/// Values q[(j S + s) A + a] (or without j) as an array of `shape`; entries for which
/// `present` is false are NaN (double) or None (exact).
template <class Scalar>
py::object to_array(const std::vector<Scalar>& values, std::vector<py::ssize_t> shape,
                    const std::vector<char>* present = nullptr) {
  if constexpr (std::is_same_v<Scalar, double>) {
    py::array_t<double> out(shape);
    double* d = out.mutable_data();
    for (std::size_t i = 0; i < values.size(); ++i)
      d[i] = (present && !(*present)[i % present->size()])
                 ? std::numeric_limits<double>::quiet_NaN()
                 : values[i];
    return out;
  } else {
    py::list flat;
    for (std::size_t i = 0; i < values.size(); ++i)
      flat.append((present && !(*present)[i % present->size()]) ? py::none() : fraction(values[i]));
    py::module_ np = py::module_::import("numpy");
    py::object arr = np.attr("empty")(py::cast(shape), py::arg("dtype") = "object");
    arr.attr("reshape")(-1).attr("__setitem__")(py::slice(0, values.size(), 1), flat);
    return arr;
  }
}

py::array_t<int> int_array(const std::vector<int>& v) {
  py::array_t<int> out(static_cast<py::ssize_t>(v.size()));
  std::copy(v.begin(), v.end(), out.mutable_data());
  return out;
}

/// One action per state from Python, checked (InputError naming the policy).
template <class Scalar>
Policy<Scalar> deterministic_policy(const DecomposedMdp<Scalar>& m, const std::vector<int>& a) {
  if (a.size() != static_cast<std::size_t>(m.num_states()))
    throw InputError("policy: " + std::to_string(a.size()) + " actions for " +
                     std::to_string(m.num_states()) + " states");
  auto p = Policy<Scalar>::deterministic(m, a);
  validate_policy(m, p, "policy");
  return p;
}

/// The certificate's fields (solvers/certificate.hpp, visit_fields: the schema of the CLI's
/// JSON too); a bound not proven is inf, a number not computed is nan.
py::dict certificate_dict(const Certificate& c) {
  struct Visit {
    py::dict& d;
    void operator()(const char* name, const std::string& v) const { d[name] = v; }
    void operator()(const char* name, long v) const { d[name] = v; }
    void operator()(const char* name, bool v) const { d[name] = v; }
    void operator()(const char* name, BoundField v) const { d[name] = v.value; }
    void operator()(const char* name, NumberField v) const { d[name] = v.value; }
    void operator()(const char* name, const std::vector<int>& v) const { d[name] = v; }
  };
  py::dict d;
  visit_fields(c, Visit{d});
  return d;
}

template <class Scalar>
std::vector<char> available_mask(const DecomposedMdp<Scalar>& m) {
  std::vector<char> out(static_cast<std::size_t>(m.num_pairs()));
  for (int s = 0; s < m.num_states(); ++s)
    for (int a = 0; a < m.num_actions(); ++a) out[m.pair(s, a)] = m.is_available(s, a);
  return out;
}

template <class Scalar>
py::dict solve_in(const DecomposedMdp<Scalar>& m, const std::string& what, ReferenceRequest request,
                  const std::optional<std::vector<int>>& policy,
                  const std::optional<std::vector<std::vector<double>>>& policy_matrix) {
  const auto S = static_cast<py::ssize_t>(m.num_states());
  const auto A = static_cast<py::ssize_t>(m.num_actions());
  const auto K = static_cast<py::ssize_t>(m.num_components());
  const std::vector<char> avail = available_mask(m);
  py::dict out;
  const bool all = what == "all";
  std::optional<OptimalComponents<Scalar>> star;
  std::optional<SelfishComponents<Scalar>> selfish;
  std::optional<ComponentValues<Scalar>> evaluated;
  std::optional<Policy<Scalar>> pol;
  if (policy) {
    pol = deterministic_policy(m, *policy);
  } else if (policy_matrix) {
    // pi(a|s) as an S x A matrix of floats, each read as its shortest decimal (as the model's
    // numbers); every non-terminal row must sum to exactly 1; terminal rows are ignored
    if (policy_matrix->size() != static_cast<std::size_t>(S))
      throw InputError("policy: " + std::to_string(policy_matrix->size()) + " rows for " +
                       std::to_string(S) + " states");
    Policy<Scalar> p;
    p.offset.assign(static_cast<std::size_t>(S) + 1, 0);
    for (int s = 0; s < S; ++s) {
      const auto& row = (*policy_matrix)[static_cast<std::size_t>(s)];
      if (row.size() != static_cast<std::size_t>(A))
        throw InputError("policy[" + std::to_string(s) + "]: " + std::to_string(row.size()) +
                         " probabilities for " + std::to_string(A) + " actions");
      if (!m.is_terminal(s)) {
        Rational sum(0);
        for (int a = 0; a < A; ++a) {
          const std::string where = "policy[" + std::to_string(s) + "][" + std::to_string(a) + "]";
          const Rational q = shortest_decimal(row[static_cast<std::size_t>(a)], where);
          if (q < 0) throw InputError(where + ": negative probability");
          if (q == 0) continue;
          sum += q;
          p.action.push_back(a);
          if constexpr (ScalarTraits<Scalar>::is_exact) {
            p.probability.push_back(q);
          } else {
            p.probability.push_back(row[static_cast<std::size_t>(a)]);
            if (from_double_exact(row[static_cast<std::size_t>(a)]) != q)
              p.representation_error = ScalarTraits<double>::conversion_error;
          }
        }
        if (sum != 1)
          throw InputError("policy[" + std::to_string(s) +
                           "]: the probabilities, each read as "
                           "its shortest decimal, sum to " +
                           format_rational(sum) + ", not exactly 1");
      }
      p.offset[static_cast<std::size_t>(s) + 1] = static_cast<std::int64_t>(p.action.size());
    }
    validate_policy(m, p, "policy");
    pol = std::move(p);
  } else if (what == "evaluate") {
    throw InputError("solve: what='evaluate' needs a policy (one action per state)");
  }
  // the one entry point (solvers/references.hpp); selfish asks for the optimal part too, for
  // V* and the loss
  request.optimal = all || what == "optimal" || what == "selfish";
  request.selfish = all || what == "selfish";
  const Policy<Scalar>* evaluate = pol && (all || what == "evaluate") ? &*pol : nullptr;
  References<Scalar> refs;
  {
    py::gil_scoped_release release;
    refs = solve_references(m, request, evaluate);
  }
  star = std::move(refs.optimal);
  selfish = std::move(refs.selfish);
  evaluated = std::move(refs.evaluated);
  {
    // the method asked for and, per part, the method whose values are reported
    py::dict d;
    d["requested"] = to_string(refs.method_requested);
    if (star) d["optimal"] = to_string(refs.optimal_method_used);
    if (selfish) d["selfish"] = to_string(refs.selfish_method_used);
    if (refs.optimal_fallback_from)
      d["optimal_fallback_from"] = certificate_dict(*refs.optimal_fallback_from);
    if (refs.selfish_fallback_from)
      d["selfish_fallback_from"] = certificate_dict(*refs.selfish_fallback_from);
    out["method"] = d;
  }
  if (star && (all || what == "optimal")) {
    py::dict d;
    d["q"] = to_array(star->total.q, {S, A}, &avail);
    d["v"] = to_array(star->total.v, {S});
    d["policy"] = int_array(star->total.policy);
    d["policy_certified_optimal"] = star->total.policy_certified_optimal;
    d["certificate"] = certificate_dict(star->total.certificate);
    out["optimal"] = d;
    py::dict c;
    c["q"] = to_array(star->components.q, {K, S, A}, &avail);
    c["v"] = to_array(star->components.v, {K, S});
    c["bound"] = star->components.component_bound;
    c["certificate"] = certificate_dict(star->certificate);
    out["optimal_components"] = c;
  }
  if (selfish) {
    std::vector<Scalar> q, v;
    std::vector<double> bound;
    Certificate cert;
    bool first = true;
    for (const auto& c : selfish->selfish) {
      q.insert(q.end(), c.q.begin(), c.q.end());
      v.insert(v.end(), c.v.begin(), c.v.end());
      bound.push_back(c.certificate.bound);
      cert = first ? c.certificate : combine(cert, c.certificate);
      first = false;
    }
    py::dict d;
    d["q"] = to_array(q, {K, S, A}, &avail);
    d["v"] = to_array(v, {K, S});
    d["bound"] = bound;
    d["certificate"] = certificate_dict(cert);
    d["policy"] = int_array(selfish->policy);
    d["tie_rule"] = selfish->tie_rule;
    const auto& pv = selfish->policy_values;
    if (pv.certificate.has_values()) {
      d["policy_q"] = to_array(pv.q, {K, S, A}, &avail);
      d["policy_v"] = to_array(pv.v, {K, S});
      d["policy_bound"] = pv.component_bound;
      d["loss"] = to_array(selfish->loss, {S});
    }
    d["policy_certificate"] = certificate_dict(pv.certificate);
    out["selfish"] = d;
  }
  if (evaluated) {
    py::dict d;
    if (evaluated->certificate.has_values()) {
      d["q"] = to_array(evaluated->q, {K, S, A}, &avail);
      d["v"] = to_array(evaluated->v, {K, S});
      d["bound"] = evaluated->component_bound;
    }
    d["certificate"] = certificate_dict(evaluated->certificate);
    out["evaluate"] = d;
  }
  return out;
}

std::vector<Rational> rationals(const py::handle& values, const std::string& what) {
  std::vector<Rational> out;
  if (py::isinstance<py::array>(values)) {
    const auto arr = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(values);
    if (!arr) throw InputError(what + ": expected an array of float64");
    const double* d = arr.data();
    out.reserve(static_cast<std::size_t>(arr.size()));
    for (py::ssize_t i = 0; i < arr.size(); ++i)
      out.push_back(shortest_decimal(d[i], what + "[" + std::to_string(i) + "]"));
    return out;
  }
  // a list of exact texts ("1/3", "0.25", "7")
  std::size_t i = 0;
  for (const auto& item : values) {
    const std::string text = py::str(item);
    std::string why;
    auto q = parse_rational(text, &why);
    if (!q) throw InputError(what + "[" + std::to_string(i) + "]: '" + text + "': " + why);
    out.push_back(std::move(*q));
    ++i;
  }
  return out;
}

template <class T>
std::vector<T> ints(const py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>& a,
                    const std::string& what, std::int64_t limit) {
  std::vector<T> out(static_cast<std::size_t>(a.size()));
  const std::int64_t* d = a.data();
  for (py::ssize_t i = 0; i < a.size(); ++i) {
    if (d[i] < 0 || d[i] > limit)
      throw InputError(what + "[" + std::to_string(i) + "] = " + std::to_string(d[i]) +
                       " out of range");
    out[static_cast<std::size_t>(i)] = static_cast<T>(d[i]);
  }
  return out;
}

std::shared_ptr<Model> build(int num_states, int num_actions, std::vector<std::string> components,
                             const std::string& gamma, const py::array_t<std::int64_t>& s,
                             const py::array_t<std::int64_t>& a,
                             const py::array_t<std::int64_t>& next, const py::object& probability,
                             const py::object& reward,
                             const std::optional<std::vector<bool>>& terminal, std::string name,
                             std::vector<std::string> state_names,
                             std::vector<std::string> action_names, bool snap,
                             double snap_tolerance) {
  std::string why;
  auto g = parse_rational(gamma, &why);
  if (!g) throw InputError("gamma: '" + gamma + "': " + why);
  if (py::isinstance<py::array>(probability) && py::isinstance<py::array>(reward)) {
    // float arrays: without rationals when nothing needs them (bitwise the exact path's result)
    DoubleTransitions d;
    d.num_states = num_states;
    d.num_actions = num_actions;
    d.components = components;
    d.gamma = *g;
    const std::int64_t big = std::numeric_limits<int>::max();
    d.s = ints<int>(s, "s", big);
    d.a = ints<int>(a, "a", big);
    d.next = ints<int>(next, "next", big);
    const auto p =
        py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(probability);
    const auto r = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(reward);
    if (p && r) {
      d.probability.assign(p.data(), p.data() + p.size());
      d.reward.assign(r.data(), r.data() + r.size());
      if (terminal) d.terminal.assign(terminal->begin(), terminal->end());
      d.name = name;
      d.state_names = state_names;
      d.action_names = action_names;
      ArrayModelReport rep;
      std::optional<DecomposedMdp<double>> fast;
      {
        py::gil_scoped_release release;
        fast = build_array_model_fast(d, &rep);
      }
      if (fast) {
        auto m = std::make_shared<Model>();
        m->dbl = std::make_shared<DecomposedMdp<double>>(std::move(*fast));
        m->gamma = *g;
        m->report = rep.text();
        return m;
      }
    }
  }
  ArrayTransitions t;
  t.num_states = num_states;
  t.num_actions = num_actions;
  t.components = std::move(components);
  t.gamma = *g;
  const std::int64_t big = std::numeric_limits<int>::max();
  t.s = ints<int>(s, "s", big);
  t.a = ints<int>(a, "a", big);
  t.next = ints<int>(next, "next", big);
  t.probability = rationals(probability, "probability");
  t.reward = rationals(reward, "reward");
  if (terminal) t.terminal.assign(terminal->begin(), terminal->end());
  t.name = std::move(name);
  t.state_names = std::move(state_names);
  t.action_names = std::move(action_names);
  ArrayModelOptions o;
  o.snap = snap;
  o.snap_tolerance = snap_tolerance;
  ArrayModelReport rep;
  auto m = std::make_shared<Model>();
  m->exact = std::make_shared<DecomposedMdp<Rational>>(build_array_model(t, o, &rep));
  m->gamma = m->exact->gamma();
  m->report = rep.text();
  return m;
}

/// The tables (and visit counts) of check and check_finite, checked by tables_from_arrays.
oracle::LearnedTables learned_tables(
    const py::array_t<double, py::array::c_style | py::array::forcecast>& tables,
    const std::optional<py::array_t<double, py::array::c_style | py::array::forcecast>>& visits,
    const DecomposedMdp<double>& m) {
  auto dims = [](const py::array& a) {
    return std::vector<std::int64_t>(a.shape(), a.shape() + a.ndim());
  };
  std::vector<double> counts;
  std::vector<std::int64_t> counts_shape;
  if (visits) {
    counts.assign(visits->data(), visits->data() + visits->size());
    counts_shape = dims(*visits);
  }
  return oracle::tables_from_arrays(
      dims(tables), std::vector<double>(tables.data(), tables.data() + tables.size()),
      visits ? &counts : nullptr, visits ? &counts_shape : nullptr, m, "tables");
}

/// The verdict keys of check's and check_finite's dicts: verdict and not_judged.
void set_verdict(py::dict& d, int passed, int failed, int unjudged, bool partial, oracle::Verdict v,
                 const std::string& why) {
  d["verdict"] = oracle::to_string(v, unjudged, partial);
  const std::string u = oracle::unjudged_line(passed, failed, unjudged, partial, why);
  d["not_judged"] = u.empty() ? py::object(py::none()) : py::object(py::str(u));
}

py::dict check(
    const Model& model,
    const py::array_t<double, py::array::c_style | py::array::forcecast>& tables,
    const std::optional<py::array_t<double, py::array::c_style | py::array::forcecast>>& visits,
    const std::string& against, double alpha, double allowance, double tolerance, double min_visits,
    int min_runs, const std::optional<std::vector<int>>& policy, const std::string& method,
    double solver_tolerance, bool partial) {
  const auto& m = model.as_double();
  const int K = m.num_components(), S = m.num_states(), A = m.num_actions();
  const oracle::LearnedTables t = learned_tables(tables, visits, m);
  oracle::CheckOptions o;
  if (against == "selfish")
    o.against = oracle::CheckTarget::selfish;
  else if (against == "optimal")
    o.against = oracle::CheckTarget::optimal;
  else if (against == "policy")
    o.against = oracle::CheckTarget::policy;
  else
    throw InputError("check: against = '" + against +
                     "' (must be 'selfish', 'optimal' or 'policy')");
  o.alpha = alpha;
  o.allowance = allowance;
  o.tolerance = tolerance;
  o.min_visits = min_visits;
  o.min_runs = min_runs;
  o.partial = partial;
  if (method != "pi" && method != "vi")
    throw InputError("check: method = '" + method + "' (must be 'pi' or 'vi')");
  o.value_iteration = method == "vi";
  o.solver_tolerance = solver_tolerance;
  std::optional<Policy<double>> pol;
  if (o.against == oracle::CheckTarget::policy) {
    if (!policy)
      throw InputError("check: against = 'policy' needs a policy (one action per state)");
    pol = deterministic_policy(m, *policy);
  }
  oracle::CheckResult r;
  {
    py::gil_scoped_release release;
    o.validate();
    // the target, the solver and its tolerance, and the policy identify the references
    std::vector<int> id{o.value_iteration ? 1 : 0};
    if (pol) id.insert(id.end(), policy->begin(), policy->end());
    const auto key = std::make_tuple(static_cast<int>(o.against), o.solver_tolerance, id);
    std::shared_ptr<const oracle::CheckReferences> refs;
    {
      std::lock_guard<std::mutex> lock(model.references_mutex);
      if (auto it = model.references.find(key); it != model.references.end()) refs = it->second;
    }
    if (!refs) {
      refs = std::make_shared<oracle::CheckReferences>(
          oracle::check_references(m, o, pol ? &*pol : nullptr));
      std::lock_guard<std::mutex> lock(model.references_mutex);
      model.references.emplace(key, refs);
    }
    r = oracle::check_tables(m, t, o, *refs);
  }
  py::dict d;
  d["passed"] = r.pass();
  set_verdict(d, r.passed, r.failed, r.unvisited, r.partial, r.verdict(),
              "unvisited: too few usable runs or visits");
  d["reference"] = r.reference_name;
  d["other"] = r.other_name;
  d["runs"] = r.runs;
  d["counts"] = py::dict(py::arg("pass") = r.passed, py::arg("fail") = r.failed,
                         py::arg("unvisited") = r.unvisited);
  d["statement"] = r.statement;
  d["closer_to"] = r.closer_to;
  d["rms_to_reference"] = r.rms_reference;
  d["rms_to_other"] = r.rms_other;
  d["distinguishing_entries"] = r.distinguishing;
  d["inside_other"] = r.inside_other;
  d["reference_bound"] = r.reference_bound;
  d["tolerance"] = r.tolerance;
  d["global"] = r.global;
  d["permutation"] = r.permutation;
  d["suggested_initial_q"] = r.suggested_initial_q;
  // per entry arrays of shape (T, S, A), T = K (or 1 for a global learner's table): status
  // ("pass", "fail", "unvisited", "" if not judged)
  const int T = r.global ? 1 : K;
  const auto n = static_cast<std::size_t>(T) * S * A;
  std::vector<double> mean(n, std::numeric_limits<double>::quiet_NaN()),
      allowed = mean, reference = mean, other = mean;
  py::list status;
  std::vector<std::string> st(n, "");
  for (const auto& e : r.entries) {
    const std::size_t i = (static_cast<std::size_t>(e.component) * S + e.state) * A + e.action;
    if (e.runs > 0) mean[i] = e.mean;
    allowed[i] = e.half_width;
    reference[i] = e.reference;
    other[i] = e.other;
    st[i] = oracle::to_string(e.status);
  }
  const std::vector<py::ssize_t> shape{T, S, A};
  d["mean"] = to_array(mean, shape);
  d["allowed"] = to_array(allowed, shape);
  d["reference_values"] = to_array(reference, shape);
  d["other_values"] = to_array(other, shape);
  py::module_ np = py::module_::import("numpy");
  d["status"] = np.attr("array")(py::cast(st)).attr("reshape")(py::cast(shape));
  d["greedy"] = int_array(r.greedy);
  d["pi_star"] = int_array(r.pi_star);
  d["pi_tilde"] = int_array(r.pi_tilde);
  d["greedy_equals_pi_star"] = r.greedy_equals_pi_star;
  d["greedy_equals_pi_tilde"] = r.greedy_equals_pi_tilde;
  std::vector<std::string> worst;
  for (const auto& e : r.entries)
    if (e.status == oracle::EntryStatus::fail)
      worst.push_back("(" + m.component_names()[e.component] + ", " + m.state_label(e.state) +
                      ", " + m.action_label(e.action) + "): mean " +
                      ScalarTraits<double>::format(e.mean) + ", " + r.reference_name + " " +
                      ScalarTraits<double>::format(e.reference) + ", interval half-width " +
                      ScalarTraits<double>::format(e.half_width) +
                      (r.many_runs ? " + allowance " + ScalarTraits<double>::format(allowance)
                                   : std::string()));
  d["failures"] = worst;
  return d;
}

/// A TraceChecker with the model it replays on (kept alive while the checker lives).
struct TraceCheckerHandle {
  std::shared_ptr<Model> model;
  oracle::TraceChecker checker;
};

/// check-trace's verdict as a dict: passed, steps, the first mismatch (step, line, field, got,
/// expected, why), message, report, mismatches, kinds, causes, examples and what was checked.
py::dict trace_result(const oracle::TraceCheckResult& r) {
  py::dict d;
  d["passed"] = r.pass;
  d["steps"] = r.steps;
  d["snapshots"] = r.snapshots;
  d["step"] = r.step;
  d["line"] = r.line;
  d["field"] = r.field;
  d["got"] = r.got;
  d["expected"] = r.expected;
  d["why"] = r.why;
  d["message"] = r.message();
  d["report"] = r.report();
  d["mismatches"] = r.mismatches;
  py::dict kinds, causes;
  for (const auto& [k, n] : r.kinds) kinds[py::str(k)] = n;
  for (const auto& [c, n] : r.causes) causes[py::str(c)] = n;
  d["kinds"] = kinds;
  d["causes"] = causes;
  py::list examples;
  for (const auto& e : r.examples) {
    py::dict x;
    x["step"] = e.step;
    x["line"] = e.line;
    x["kind"] = e.kind;
    x["field"] = e.field;
    x["got"] = e.got;
    x["expected"] = e.expected;
    x["why"] = e.why;
    x["cause"] = e.cause;
    x["message"] = e.message();
    examples.append(x);
  }
  d["examples"] = examples;
  d["greedy_checked"] = r.greedy_checked;
  d["decisions"] = r.decisions;
  d["explored"] = r.explored;
  d["exploration_expected"] = r.exploration_expected;
  d["exploration_allowed"] = r.exploration_allowed;
  return d;
}

}  // namespace

/// check_finite (docs/oracle.md): the user's runs' tables after `steps` steps against qdecomp's
/// own runs of the same learner and settings, entry by entry (src/oracle/compare.hpp).
py::dict check_finite(
    const Model& model,
    const py::array_t<double, py::array::c_style | py::array::forcecast>& tables,
    const std::string& method, std::int64_t steps, const std::string& step_size,
    const std::string& exploration, const std::string& initial_q, std::int64_t max_episode_steps,
    bool truncation_terminal, const std::vector<std::string>& start_states,
    const std::optional<py::array_t<double, py::array::c_style | py::array::forcecast>>& visits,
    std::int64_t seeds, const std::string& seed, std::int64_t threads, double alpha,
    double min_visits, bool partial) {
  const auto& m = model.as_double();
  // the CLI's ranges (cli/options.hpp: counts that can finish)
  if (steps < 1 || steps > kMaxSteps)
    throw InputError("check_finite: steps = " + std::to_string(steps) + " (in [1, " +
                     std::to_string(kMaxSteps) + "])");
  if (seeds < 2 || seeds > kMaxSeeds)
    throw InputError("check_finite: seeds = " + std::to_string(seeds) + " (in [2, " +
                     std::to_string(kMaxSeeds) + "])");
  if (threads < 1 || threads > kMaxThreads)
    throw InputError("check_finite: threads = " + std::to_string(threads) + " (in [1, " +
                     std::to_string(kMaxThreads) + "])");
  LearnerSpec args;
  args.names = SettingNames::python;
  args.method = method;
  args.step_size = step_size;
  args.exploration = exploration;
  args.initial_q = initial_q;
  args.max_episode_steps = max_episode_steps;
  args.truncation_terminal = truncation_terminal;
  args.start_states = start_states;
  LearnerOptions<double> lo = learner_options<double>(args);
  set_start_states(lo, args, m);
  Simulator<double> sim(m);
  lo.validate(sim);
  oracle::CompareOptions co;
  co.alpha = alpha;
  co.min_visits = min_visits;
  co.partial = partial;
  co.validate();
  const oracle::LearnedTables theirs = learned_tables(tables, visits, m);
  const std::uint64_t root = parse_seed(seed, "seed");
  // qdecomp's runs on a worker thread, the GIL released; this thread polls for Ctrl-C (Python
  // handles signals on the main thread only) and cancels the runs when one arrives
  oracle::CompareResult r;
  {
    std::atomic<bool> cancel{false}, finished{false};
    std::exception_ptr error;
    std::thread worker([&] {
      try {
        const auto ours = oracle::own_runs(sim, lo, root, static_cast<int>(seeds), steps,
                                           static_cast<int>(threads), &cancel);
        r = oracle::compare_tables(m, theirs, ours, co);
      } catch (...) {
        error = std::current_exception();
      }
      finished = true;
    });
    for (;;) {
      {
        py::gil_scoped_release release;
        for (int i = 0; i < 20 && !finished; ++i)
          std::this_thread::sleep_for(std::chrono::milliseconds(10));
      }
      if (finished) break;
      if (PyErr_CheckSignals() != 0) {
        cancel = true;
        {
          py::gil_scoped_release release;
          worker.join();
        }
        throw py::error_already_set();
      }
    }
    worker.join();
    if (error) std::rethrow_exception(error);
  }
  const int K = is_local(lo.method) ? m.num_components() : 1;  // tables per run
  const int S = m.num_states(), A = m.num_actions();
  const auto n = static_cast<std::size_t>(K) * S * A;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> p(n, nan), mean_yours(n, nan), mean_ours(n, nan);
  std::vector<std::string> st(n, "");
  for (const auto& e : r.entries) {
    const std::size_t i = (static_cast<std::size_t>(e.component) * S + e.state) * A + e.action;
    st[i] = !e.tested ? "untested" : e.pass ? "pass" : "fail";
    if (e.tested) p[i] = e.p_value;
    if (e.n_theirs > 0) mean_yours[i] = e.mean_theirs;
    if (e.n_ours > 0) mean_ours[i] = e.mean_ours;
  }
  auto array = [&](const std::vector<double>& v) {
    py::array_t<double> out({K, S, A});
    std::copy(v.begin(), v.end(), out.mutable_data());
    return out;
  };
  py::dict d;
  d["passed"] = r.pass();
  set_verdict(d, r.passed, r.failed, r.untested, r.partial, r.verdict(),
              "untested: fewer than 2 usable values on a side");
  d["counts"] = py::dict(py::arg("pass") = r.passed, py::arg("fail") = r.failed,
                         py::arg("untested") = r.untested);
  d["statement"] = r.statement;
  d["threshold"] = r.threshold;
  d["your_runs"] = theirs.runs;
  d["qdecomp_runs"] = seeds;
  d["settings"] = describe_options(lo);
  d["p"] = array(p);
  d["mean_yours"] = array(mean_yours);
  d["mean_qdecomp"] = array(mean_ours);
  py::list status;
  for (const auto& x : st) status.append(x);
  d["status"] = py::module_::import("numpy").attr("array")(status).attr("reshape")(K, S, A);
  return d;
}

PYBIND11_MODULE(_qdecomp, mod) {
  mod.doc() = "qdecomp: exact and certified reference values of decomposed-reward MDPs";
  {
    // library messages name this module's keyword arguments (mdp/option_names.hpp)
    OptionNames n;
    n.exact = "exact=True";
    n.tolerance = "tolerance";
    n.threads = "threads";
    n.gamma = "gamma=G";
    n.discount_as_sink = "discount_as_sink=True";
    n.formats = "format=";
    set_option_names(n);
  }
  static py::exception<InputError> input_error(mod, "InputError", PyExc_ValueError);
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const InputError& e) {
      PyErr_SetString(input_error.ptr(), e.what());
    }
  });

  py::class_<Model, std::shared_ptr<Model>>(mod, "Model")
      .def_property_readonly(
          "num_states",
          [](const Model& m) { return m.structure([](auto& x) { return x.num_states(); }); })
      .def_property_readonly(
          "num_actions",
          [](const Model& m) { return m.structure([](auto& x) { return x.num_actions(); }); })
      .def_property_readonly(
          "num_components",
          [](const Model& m) { return m.structure([](auto& x) { return x.num_components(); }); })
      .def_property_readonly(
          "num_transitions",
          [](const Model& m) { return m.structure([](auto& x) { return x.num_entries(); }); })
      .def_property_readonly("gamma", [](const Model& m) { return fraction(m.gamma); })
      .def_property_readonly(
          "name", [](const Model& m) { return m.structure([](auto& x) { return x.name(); }); })
      .def_property_readonly(
          "components",
          [](const Model& m) { return m.structure([](auto& x) { return x.component_names(); }); })
      .def_property_readonly(
          "actions",
          [](const Model& m) { return m.structure([](auto& x) { return x.action_names(); }); })
      .def_property_readonly("states",
                             [](const Model& m) {
                               return m.structure([](auto& x) {
                                 std::vector<std::string> out;
                                 for (int s = 0; s < x.num_states(); ++s)
                                   out.push_back(x.state_label(s));
                                 return out;
                               });
                             })
      .def_property_readonly("terminal",
                             [](const Model& m) {
                               return m.structure([](auto& x) {
                                 py::array_t<bool> out(x.num_states());
                                 for (int s = 0; s < x.num_states(); ++s)
                                   out.mutable_data()[s] = x.is_terminal(s);
                                 return out;
                               });
                             })
      .def_property_readonly("available",
                             [](const Model& m) {
                               return m.structure([](auto& x) {
                                 const auto S = x.num_states(), A = x.num_actions();
                                 py::array_t<bool> out({S, A});
                                 for (int s = 0; s < S; ++s)
                                   for (int a = 0; a < A; ++a)
                                     out.mutable_data()[s * A + a] = x.is_available(s, a);
                                 return out;
                               });
                             })
      .def_property_readonly("conversion_report", [](const Model& m) { return m.report; })
      .def(
          "_transitions",
          [](const Model& m, bool exact) {
            // every entry: s, a, next, probability, rewards (K), in CSR order; exact: the
            // numbers as exact texts ("p/q"), else float64 (the double model)
            py::dict out;
            auto fill = [&](const auto& x) {
              const auto n = static_cast<py::ssize_t>(x.num_entries());
              const int K = x.num_components();
              py::array_t<std::int64_t> s(n), a(n), next(n);
              std::int64_t e = 0;
              for (int st = 0; st < x.num_states(); ++st)
                for (int ac = 0; ac < x.num_actions(); ++ac)
                  for (auto i = x.row_begin(x.pair(st, ac)); i < x.row_end(x.pair(st, ac));
                       ++i, ++e) {
                    s.mutable_data()[e] = st;
                    a.mutable_data()[e] = ac;
                    next.mutable_data()[e] = x.next_state(i);
                  }
              out["s"] = s;
              out["a"] = a;
              out["next"] = next;
              using S = std::decay_t<decltype(x.probability(0))>;
              if constexpr (std::is_same_v<S, double>) {
                py::array_t<double> p(n), r({n, static_cast<py::ssize_t>(K)});
                for (py::ssize_t i = 0; i < n; ++i) {
                  p.mutable_data()[i] = x.probability(i);
                  for (int j = 0; j < K; ++j) r.mutable_data()[i * K + j] = x.reward(i, j);
                }
                out["p"] = p;
                out["r"] = r;
              } else {
                py::list p, r;
                for (py::ssize_t i = 0; i < n; ++i) {
                  p.append(format_rational(x.probability(i)));
                  py::list row;
                  for (int j = 0; j < K; ++j) row.append(format_rational(x.reward(i, j)));
                  r.append(row);
                }
                out["p"] = p;
                out["r"] = r;
              }
            };
            if (exact)
              fill(m.exact_model());
            else
              fill(m.as_double());
            return out;
          },
          py::arg("exact") = false)
      .def(
          "write",
          [](const Model& m, const std::string& path, const std::string& comment,
             const std::optional<std::string>& format, bool sink) {
            const ModelFormat f =
                format ? parse_model_format(*format, "format") : model_format_of(path, "path");
            std::vector<std::string> notes;
            if (f == ModelFormat::qdm && !sink) {
              // the exact model, or the double one's shortest decimals: the same model
              if (m.exact)
                write_model_file(path, *m.exact, comment);
              else
                write_model_file(path, *m.dbl, comment);
              return notes;
            }
            const auto& exact = m.exact_model();
            if (sink) {
              write_model_as(path, discount_as_sink(exact, &notes), f, comment, &notes);
            } else {
              write_model_as(path, exact, f, comment, &notes);
            }
            return notes;
          },
          py::arg("path"), py::arg("comment") = "", py::arg("format") = py::none(),
          py::arg("discount_as_sink") = false,
          "Writes the model atomically: .qdm (canonical form), Storm's .drn or PRISM's .tra "
          "(with .lab and .trew beside it), by the extension or `format`; returns the notes on "
          "what the format could not hold (docs/formats.md).")
      .def(
          "_discount_as_sink",
          [](const Model& m) {
            // the undiscounted model with the same values (interchange.hpp)
            auto out = std::make_shared<Model>();
            std::vector<std::string> notes;
            out->exact = std::make_shared<DecomposedMdp<Rational>>(
                discount_as_sink(m.exact_model(), &notes));
            out->gamma = out->exact->gamma();
            return py::make_tuple(out, notes);
          },
          "(the undiscounted model with the same values, the notes); docs/formats.md.")
      .def("__repr__", [](const Model& m) {
        return m.structure([](auto& x) {
          return "<qdecomp.Model " + std::to_string(x.num_states()) + " states, " +
                 std::to_string(x.num_actions()) + " actions, " +
                 std::to_string(x.num_components()) + " components>";
        });
      });

  mod.def(
      "read_model",
      [](const std::string& path, const std::optional<std::string>& format,
         const std::optional<std::string>& gamma, bool snap, double snap_tolerance) {
        const ModelFormat f =
            format ? parse_model_format(*format, "format") : model_format_of(path, "path");
        InterchangeReadOptions o;
        o.rows.snap = snap;
        o.rows.snap_tolerance = snap_tolerance;
        o.rows.validate();
        if (gamma) o.gamma = parse_discount(*gamma, "gamma");
        auto m = std::make_shared<Model>();
        ArrayModelReport report;
        m->exact = std::make_shared<DecomposedMdp<Rational>>(read_model_as(path, f, o, &report));
        m->gamma = m->exact->gamma();
        if (f != ModelFormat::qdm) m->report = report.text();
        return m;
      },
      py::arg("path"), py::arg("format") = py::none(), py::arg("gamma") = py::none(),
      py::arg("snap") = false, py::arg("snap_tolerance") = 1e-9,
      "Reads a model exactly: .qdm, Storm's .drn or PRISM's .tra (by the extension or "
      "`format`); `gamma` (exact text) is required for DRN and PRISM files without qdecomp's "
      "gamma comment.");

  mod.def("_build", &build,
          "Builds a model from flat transition arrays (used by qdecomp.from_arrays and from_gym).");

  mod.def(
      "check_trace",
      [](const Model& m, const std::string& text, double tolerance, bool keep_going, bool bitwise) {
        oracle::TraceCheckOptions o;
        o.tolerance = tolerance;
        o.keep_going = keep_going;
        o.bitwise = bitwise;
        const auto& exact = m.exact_model();
        oracle::TraceCheckResult r;
        {
          py::gil_scoped_release release;
          r = oracle::check_trace(exact, text, "trace", o);
        }
        return trace_result(r);
      },
      py::arg("model"), py::arg("trace"), py::arg("tolerance") = 1e-9,
      py::arg("keep_going") = false, py::arg("bitwise") = false,
      "Replays a trace (its text, docs/trace-format.md) exactly; see `qdecomp check-trace`.");

  py::class_<TraceCheckerHandle>(mod, "_TraceChecker")
      .def(py::init([](std::shared_ptr<Model> m, const std::string& header, double tolerance,
                       bool keep_going, bool bitwise) {
             oracle::TraceCheckOptions o;
             o.tolerance = tolerance;
             o.keep_going = keep_going;
             o.bitwise = bitwise;
             const auto& exact = m->exact_model();
             return std::make_unique<TraceCheckerHandle>(
                 TraceCheckerHandle{m, oracle::TraceChecker(exact, header, "trace", o)});
           }),
           py::arg("model"), py::arg("header"), py::arg("tolerance") = 1e-9,
           py::arg("keep_going") = false, py::arg("bitwise") = false)
      .def(
          "feed",
          [](TraceCheckerHandle& h, const std::string& line) { return h.checker.feed(line); },
          "One line after the header; False once the replay has stopped at a mismatch.")
      .def(
          "result", [](const TraceCheckerHandle& h) { return trace_result(h.checker.result()); },
          "The verdict so far (without the end checks).")
      .def(
          "finish",
          [](TraceCheckerHandle& h, std::int64_t declared_steps) {
            return trace_result(h.checker.finish(declared_steps));
          },
          py::arg("declared_steps") = -1, "The end checks and the verdict.");

  mod.def(
      "_describe_schedule",
      [](const std::string& kind, const std::string& text, bool exact) {
        if (kind == "step_size")
          return exact ? parse_step_size<Rational>(text, "step_size").describe()
                       : parse_step_size<double>(text, "step_size").describe();
        if (kind == "exploration")
          return exact ? parse_exploration<Rational>(text, "exploration").describe()
                       : parse_exploration<double>(text, "exploration").describe();
        throw InputError("schedule kind '" + kind + "' (step_size or exploration)");
      },
      py::arg("kind"), py::arg("text"), py::arg("exact"),
      "The trace-header spelling of a schedule (docs/learners.md, \"Schedule grammar\").");

  mod.def("check_finite", &check_finite, py::arg("model"), py::arg("tables"), py::arg("method"),
          py::arg("steps"), py::arg("step_size") = "visit-count:1:0.7",
          py::arg("exploration") = "glie:100", py::arg("initial_q") = "0",
          py::arg("max_episode_steps") = 0, py::arg("truncation_terminal") = false,
          py::arg("start_states") = std::vector<std::string>{}, py::arg("visits") = py::none(),
          py::arg("seeds") = 30, py::arg("seed") = "1", py::arg("threads") = 1,
          py::arg("alpha") = 1e-3, py::arg("min_visits") = 1.0, py::arg("partial") = false,
          "A learner after `steps` steps: your runs' tables (runs, K, S, A) against qdecomp's own "
          "runs of the same learner and settings (Welch per entry, Bonferroni); docs/oracle.md.");
  mod.def("check", &check, py::arg("model"), py::arg("tables"), py::arg("visits") = py::none(),
          py::arg("against") = "selfish", py::arg("alpha") = 1e-3, py::arg("allowance") = 0.0,
          py::arg("tolerance") = -1.0, py::arg("min_visits") = 1.0, py::arg("min_runs") = 2,
          py::arg("policy") = py::none(), py::arg("method") = "pi",
          py::arg("solver_tolerance") = 1e-9, py::arg("partial") = false,
          "Verdicts on learned tables; see docs/oracle.md.");

  mod.def(
      "_td_fixed_point",
      [](const Model& m, const std::optional<std::string>& features_path,
         const std::optional<std::vector<double>>& features_flat, int num_features,
         const std::optional<std::string>& policy_name,
         const std::optional<std::vector<int>>& policy_actions, const std::string& epsilon,
         const std::string& weighting, const std::vector<int>& start_states) {
        const auto& mdp = m.exact_model();
        const int S = mdp.num_states(), A = mdp.num_actions(), K = mdp.num_components();
        FeatureMatrix<Rational> phi;
        if (features_path) {
          phi = oracle::read_features_file(*features_path, mdp);
        } else {
          phi.num_features = num_features;
          if (num_features < 1 || !features_flat ||
              static_cast<std::int64_t>(features_flat->size()) !=
                  static_cast<std::int64_t>(S) * A * num_features)
            throw InputError("features: expected an array of shape (S, A, F) = (" +
                             std::to_string(S) + ", " + std::to_string(A) + ", F >= 1)");
          phi.values.assign(features_flat->size(), Rational(0));
          for (int s = 0; s < S; ++s) {
            if (mdp.is_terminal(s)) continue;
            for (int a : mdp.available_actions(s))
              for (int f = 0; f < num_features; ++f) {
                const std::size_t i = (static_cast<std::size_t>(s) * A + a) * num_features + f;
                const double v = (*features_flat)[i];
                if (!std::isfinite(v))
                  throw InputError("features[" + std::to_string(s) + ", " + std::to_string(a) +
                                   ", " + std::to_string(f) + "]: " + std::to_string(v) +
                                   " is not finite");
                phi.values[i] = from_double_exact(v);  // the double itself, exactly
              }
          }
        }
        TdFixedPointOptions o;
        if (weighting == "visits")
          o.weighting = TdWeighting::visits;
        else if (weighting == "discounted")
          o.weighting = TdWeighting::discounted;
        else
          throw InputError("weighting: '" + weighting + "' (visits or discounted)");
        o.start_states = start_states;
        std::string why;
        const auto eps = parse_rational(epsilon, &why);
        if (!eps || *eps < 0 || *eps > 1)
          throw InputError("epsilon: '" + epsilon + "' is not an exact number in [0, 1]");
        Policy<Rational> base;
        if (policy_actions) {
          if (static_cast<int>(policy_actions->size()) != S)
            throw InputError("policy: " + std::to_string(policy_actions->size()) + " actions for " +
                             std::to_string(S) + " states");
          for (int s = 0; s < S; ++s)
            if (!mdp.is_terminal(s) && ((*policy_actions)[s] < 0 || (*policy_actions)[s] >= A ||
                                        !mdp.is_available(s, (*policy_actions)[s])))
              throw InputError("policy[" + std::to_string(s) + "]: action " +
                               std::to_string((*policy_actions)[s]) + " is not available");
          base = Policy<Rational>::deterministic(mdp, *policy_actions);
        } else {
          const std::string name = policy_name.value_or("pi*");
          if (name != "pi*" && name != "pi~")
            throw InputError("policy: '" + name + "' (pi*, pi~ or one action per state)");
          base = reference_policy(mdp, name == "pi*");
        }
        const Policy<Rational> pi = *eps == 0 ? base : epsilon_soft(mdp, base, *eps);
        TdFixedPoint<Rational> td;
        ReferenceFloors floors;
        {
          py::gil_scoped_release release;
          td = td_fixed_point(mdp, pi, phi, o);
          if (td.certificate.status == SolveStatus::converged)
            floors = reference_floors(mdp, phi, td.pair_weight);
        }
        py::dict d;
        d["status"] = to_string(td.certificate.status);
        d["accuracy"] = to_string(td.certificate.accuracy);
        d["message"] = td.certificate.message;
        d["weighting"] = td.weighting;
        if (td.certificate.status != SolveStatus::converged) return d;
        const int F = phi.num_features;
        const auto P = mdp.num_pairs();
        std::vector<double> theta, w;
        py::list theta_text;
        for (int j = 0; j < K; ++j) {
          py::list row;
          for (int f = 0; f < F; ++f) {
            const auto i = static_cast<std::size_t>(j) * F + f;
            theta.push_back(to_double_nearest(td.theta[i]));
            w.push_back(to_double_nearest(td.projection_weights[i]));
            row.append(format_rational(td.theta[i]));
          }
          theta_text.append(row);
        }
        auto matrix = [&](const std::vector<double>& v) {
          py::array_t<double> out({K, F});
          std::copy(v.begin(), v.end(), out.mutable_data());
          return out;
        };
        d["theta"] = matrix(theta);
        d["theta_text"] = theta_text;
        d["projection_weights"] = matrix(w);
        auto distances = [&](const std::vector<WeightedDistance>& x) -> py::object {
          if (x.empty()) return py::none();
          py::array_t<double> rms(K), mx(K);
          for (int j = 0; j < K; ++j)
            rms.mutable_data()[j] = x[j].rms, mx.mutable_data()[j] = x[j].max;
          return py::dict(py::arg("rms") = rms, py::arg("max") = mx);
        };
        d["td_bias"] = distances(td.td_bias);
        d["floor_q_pi"] = distances(td.floor);
        d["floor_q_star"] = distances(floors.optimal);
        d["floor_q_tilde"] = distances(floors.selfish);
        const double nan = std::numeric_limits<double>::quiet_NaN();
        py::array_t<double> weight({S, A}), q_pi({K, S, A}), q_td({K, S, A});
        for (int s = 0; s < S; ++s)
          for (int a = 0; a < A; ++a) {
            const bool on = !mdp.is_terminal(s) && mdp.is_available(s, a);
            const auto p = mdp.pair(s, a);
            weight.mutable_data()[p] = on ? to_double_nearest(td.pair_weight[p]) : nan;
            for (int j = 0; j < K; ++j) {
              q_pi.mutable_data()[j * P + p] =
                  on ? to_double_nearest(td.policy_values.Q(j, s, a)) : nan;
              q_td.mutable_data()[j * P + p] = on ? to_double_nearest(td.q_td[j * P + p]) : nan;
            }
          }
        d["pair_weight"] = weight;
        d["q_pi"] = q_pi;
        d["q_td"] = q_td;
        return d;
      },
      py::arg("model"), py::arg("features_path"), py::arg("features_flat"), py::arg("num_features"),
      py::arg("policy_name"), py::arg("policy_actions"), py::arg("epsilon"), py::arg("weighting"),
      py::arg("start_states"), "The projected TD fixed point; see qdecomp.td_fixed_point.");

  mod.def(
      "solve",
      [](const Model& m, const std::string& what, bool exact, double tolerance,
         const std::string& method, const std::optional<std::vector<int>>& policy,
         const std::optional<std::vector<std::vector<double>>>& policy_matrix) {
        if (what != "all" && what != "optimal" && what != "selfish" && what != "evaluate")
          throw InputError("solve: what = '" + what +
                           "' (must be 'all', 'optimal', 'selfish' or 'evaluate')");
        ReferenceRequest request;
        request.method = parse_reference_method(method, "solve: method");
        request.tolerance = tolerance;
        request.validate();
        if (exact) return solve_in(m.exact_model(), what, request, policy, policy_matrix);
        return solve_in(m.as_double(), what, request, policy, policy_matrix);
      },
      py::arg("model"), py::arg("what") = "all", py::arg("exact") = false,
      py::arg("tolerance") = 1e-9, py::arg("method") = "pi", py::arg("policy") = py::none(),
      py::arg("policy_matrix") = py::none(), "Reference values; see docs/python.md.");
}

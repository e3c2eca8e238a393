#include "qdecomp/experiments/dollars_euros_table.hpp"

#include <fmt/format.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "qdecomp/analytic/dollars_euros.hpp"
#include "qdecomp/analytic/dollars_euros_paper.hpp"
#include "qdecomp/experiments/format.hpp"
#include "qdecomp/mdp/scalar.hpp"
#include "qdecomp/solvers/components.hpp"

namespace qdecomp::experiments {

using learn::LearnMethod;

namespace {

namespace de = analytic::dollars_euros;
namespace paper = analytic::dollars_euros::paper;
using de::Action;
using de::Component;

de::DollarsEurosParams<Rational> params(const DollarsEurosOptions& o) {
  de::DollarsEurosParams<Rational> p{o.epsilon, o.gamma};
  p.left_dollars = o.left_dollars;
  p.up_dollars = o.up_dollars;
  p.up_euros = o.up_euros;
  p.right_euros = o.right_euros;
  return p;
}

const char* short_name(Component j) {
  return j == Component::Dollars ? "d" : "e";
}

de::ActionSet to_set(const std::vector<int>& actions) {
  de::ActionSet s;
  for (int a : actions) s.insert(static_cast<Action>(a));
  return s;
}

std::string policy_text(Action chosen, const de::ActionSet& set) {
  std::string t = de::action_name(chosen);
  if (set.size() > 1) t += " (tie " + set.str() + ")";
  return t;
}

/// Sound bound for a double sum/difference of certified terms: the sum of the term bounds plus
/// the rounding of the final operations (at most 2 roundings of relative 2^-53 each here).
double combined_bound(std::initializer_list<double> term_bounds, double result, int operations) {
  double b = 0;
  for (double x : term_bounds) b += x;
  b += std::fabs(result) * operations * 0x1p-52;
  return std::nextafter(b, INFINITY);
}

}  // namespace

std::string exact_text(const Rational& x) {
  Rational c = x;
  c.canonicalize();
  return format_rational(c);
}

int DeTable::paper_differences() const {
  int n = 0;
  for (const auto& r : rows) n += r.paper_differs;
  return n;
}

DeTable dollars_euros_table(const DollarsEurosOptions& options) {
  DeTable t;
  t.options = options;
  for (Rational* q : {&t.options.epsilon, &t.options.gamma, &t.options.left_dollars,
                      &t.options.up_dollars, &t.options.up_euros, &t.options.right_euros})
    q->canonicalize();
  const DollarsEurosOptions& o = t.options;
  const DollarsEurosOptions defaults;
  t.paper_rewards = o.left_dollars == defaults.left_dollars &&
                    o.up_dollars == defaults.up_dollars && o.up_euros == defaults.up_euros &&
                    o.right_euros == defaults.right_euros;

  const auto exact_mdp = dollars_euros_mdp(o);  // validates
  const auto double_mdp = exact_mdp.convert<double>();
  const auto p = params(o);
  const Rational& eps = o.epsilon;
  const Rational& gam = o.gamma;
  const int s0 = kDollarsEurosS0;

  const auto es = selfish_components(exact_mdp);
  const auto ds = selfish_components(double_mdp);
  const auto eo = optimal_components(exact_mdp);
  const auto dop = optimal_components(double_mdp);
  t.certificates = {{"exact selfish (Q~_j, pi~, V^pi~, loss)", es.certificate},
                    {"double selfish (Q~_j, pi~, V^pi~, loss)", ds.certificate},
                    {"exact optimal (Q*, pi*, Q*_j)", eo.certificate},
                    {"double optimal (Q*, pi*, Q*_j)", dop.certificate}};
  for (int j = 0; j < 2; ++j) {
    t.certificates.push_back({"double Q~_" + std::string(short_name(static_cast<Component>(j))),
                              ds.selfish[j].certificate});
  }
  if (ds.policy_values.certificate.accuracy != Accuracy::none)
    t.certificates.push_back({"double V^pi~_j (evaluation of pi~)", ds.policy_values.certificate});
  t.certificates.push_back({"double Q* (total)", dop.total.certificate});
  if (dop.components.certificate.accuracy != Accuracy::none)
    t.certificates.push_back({"double Q*_j (evaluation of pi*)", dop.components.certificate});
  for (const auto& [name, c] : t.certificates)
    t.all_converged = t.all_converged && c.status == SolveStatus::converged &&
                      c.accuracy != Accuracy::none && c.has_values();
  if (!t.all_converged) return t;  // no numbers to tabulate without values
  if (es.loss.empty() || ds.loss.empty()) {
    t.all_converged = false;
    return t;
  }

  auto add = [&](DeTableRow r) {
    if (r.paper) r.paper_differs = *r.paper != r.exact;
    if (r.closed != r.exact)
      t.internal_errors.push_back(fmt::format("{} {} {}: closed form {} != exact solver {}",
                                              r.quantity, r.component, r.action,
                                              exact_text(r.closed), exact_text(r.exact)));
    if (r.double_comparable && std::isfinite(r.bound)) {
      Rational diff = from_double_exact(r.value_double) - r.exact;
      if (diff < 0) diff = -diff;
      if (diff > from_double_exact(r.bound))
        t.internal_errors.push_back(fmt::format(
            "{} {} {}: double solver {} is not within its certified bound {} of the exact {}",
            r.quantity, r.component, r.action, ScalarTraits<double>::format(r.value_double),
            r.bound, exact_text(r.exact)));
    }
    t.rows.push_back(std::move(r));
  };
  auto add_policy = [&](DeTableRow r, Action closed, const de::ActionSet& closed_set,
                        int exact_choice, const std::vector<int>& exact_tied, int double_choice,
                        const std::vector<int>& double_tied) {
    r.is_policy = true;
    const de::ActionSet eset = to_set(exact_tied), dset = to_set(double_tied);
    r.closed_text = policy_text(closed, closed_set);
    r.exact_text = policy_text(static_cast<Action>(exact_choice), eset);
    r.double_text = policy_text(static_cast<Action>(double_choice), dset);
    if (closed_set != eset || static_cast<int>(closed) != exact_choice)
      t.internal_errors.push_back(r.quantity + ": closed form " + r.closed_text +
                                  " != exact solver " + r.exact_text);
    for (int a : exact_tied)
      if (!dset.contains(static_cast<Action>(a)))
        t.internal_errors.push_back(r.quantity + ": exact optimal action " +
                                    de::action_name(static_cast<Action>(a)) +
                                    " is outside the double solver's tie set " + dset.str());
    t.rows.push_back(std::move(r));
  };

  // ---------------------------------------------------------------- selfish (Q~)
  for (Component j : de::kComponents)
    for (Action a : de::kActions) {
      DeTableRow r;
      r.block = "selfish";
      r.quantity = std::string("Q~_") + short_name(j);
      r.component = de::component_name(j);
      r.action = de::action_name(a);
      if (t.paper_rewards) {
        r.paper = paper::selfish_q<Rational>(j, a, eps, gam);
        r.paper_formula = paper::selfish_q_text(j, a);
      }
      r.closed = de::selfish_q(p, j, a);
      const int jj = static_cast<int>(j), aa = static_cast<int>(a);
      r.exact = es.selfish[jj].Q(s0, aa);
      r.value_double = ds.selfish[jj].Q(s0, aa);
      r.bound = ds.selfish[jj].certificate.bound;
      add(std::move(r));
    }
  for (Action a : de::kActions) {
    DeTableRow r;
    r.block = "selfish";
    r.quantity = "Q~";
    r.component = "sum";
    r.action = de::action_name(a);
    if (t.paper_rewards) {
      r.paper = paper::selfish_sum<Rational>(a, eps, gam);
      r.paper_formula = paper::selfish_sum_text(a);
    }
    r.closed = de::selfish_sum(p, a);
    const int aa = static_cast<int>(a);
    r.exact = es.selfish_sum(s0, aa);
    r.value_double = ds.selfish_sum(s0, aa);
    r.bound = combined_bound({ds.selfish[0].certificate.bound, ds.selfish[1].certificate.bound},
                             r.value_double, 1);
    add(std::move(r));
  }
  {
    DeTableRow r;
    r.block = "selfish";
    r.quantity = "pi~(s0)";
    if (t.paper_rewards && paper::states_selfish_noop(gam)) {
      r.paper_text = "NoOp";
      r.paper_formula = "\"gamma > 0.5\": better off doing nothing (NoOp)";
      de::ActionSet only_noop;
      only_noop.insert(Action::NoOp);
      r.paper_differs = to_set(es.tied[s0]) != only_noop;
    }
    add_policy(std::move(r), de::pi_tilde(p), de::selfish_action_set(p), es.policy[s0], es.tied[s0],
               ds.policy[s0], ds.tied[s0]);
  }
  const bool same_pi_tilde = ds.policy[s0] == es.policy[s0];
  for (Component j : de::kComponents) {
    DeTableRow r;
    r.block = "selfish";
    r.quantity = std::string("V^pi~_") + short_name(j);
    r.component = de::component_name(j);
    r.closed = de::selfish_policy_value(p, j);
    const int jj = static_cast<int>(j);
    r.exact = es.policy_values.V(jj, s0);
    r.value_double = ds.policy_values.V(jj, s0);
    r.bound = ds.policy_values.component_bound[jj];
    r.double_comparable = same_pi_tilde;
    add(std::move(r));
  }
  {
    DeTableRow r;
    r.block = "selfish";
    r.quantity = "V^pi~";
    r.component = "sum";
    r.closed = de::policy_total_value(p, de::pi_tilde(p));
    r.exact = es.policy_values.total_v(s0);
    r.value_double = ds.policy_values.total_v(s0);
    r.bound =
        combined_bound({ds.policy_values.component_bound[0], ds.policy_values.component_bound[1]},
                       r.value_double, 1);
    r.double_comparable = same_pi_tilde;
    add(std::move(r));
  }
  {
    DeTableRow r;
    r.block = "selfish";
    r.quantity = "loss V* - V^pi~";
    r.component = "sum";
    r.closed = de::selfish_loss(p);
    r.exact = es.loss[s0];
    r.value_double = ds.loss[s0];
    // loss = V* - (V^pi~_d + V^pi~_e): two roundings
    r.bound =
        combined_bound({ds.optimal_total.certificate.bound, ds.policy_values.component_bound[0],
                        ds.policy_values.component_bound[1]},
                       std::fabs(ds.optimal_total.v[s0]) + std::fabs(ds.loss[s0]), 2);
    r.double_comparable = same_pi_tilde;
    add(std::move(r));
  }

  // ---------------------------------------------------------------- optimal (Q*)
  const bool same_pi_star = dop.total.policy[s0] == eo.total.policy[s0];
  for (Component j : de::kComponents)
    for (Action a : de::kActions) {
      DeTableRow r;
      r.block = "optimal";
      r.quantity = std::string("Q*_") + short_name(j);
      r.component = de::component_name(j);
      r.action = de::action_name(a);
      if (t.paper_rewards) {
        r.paper = paper::optimal_q<Rational>(j, a, eps, gam);
        r.paper_formula = paper::optimal_q_text(j, a);
      }
      r.closed = de::component_optimal_q(p, j, a);
      const int jj = static_cast<int>(j), aa = static_cast<int>(a);
      r.exact = eo.components.Q(jj, s0, aa);
      r.value_double = dop.components.Q(jj, s0, aa);
      r.bound = dop.components.component_bound[jj];
      r.double_comparable = same_pi_star;
      add(std::move(r));
    }
  for (Action a : de::kActions) {
    DeTableRow r;
    r.block = "optimal";
    r.quantity = "Q*";
    r.component = "sum";
    r.action = de::action_name(a);
    r.closed = de::optimal_q(p, a);
    const int aa = static_cast<int>(a);
    r.exact = eo.total.Q(s0, aa);
    r.value_double = dop.total.Q(s0, aa);
    r.bound = dop.total.certificate.bound;
    add(std::move(r));
  }
  {
    DeTableRow r;
    r.block = "optimal";
    r.quantity = "pi*(s0)";
    if (t.paper_rewards) {
      r.paper_text = de::action_name(paper::kStatedOptimalAction);
      r.paper_formula = "\"The optimal policy is to choose Up from s0\"";
      r.paper_differs = !to_set(eo.total.tied[s0]).contains(paper::kStatedOptimalAction);
    }
    add_policy(std::move(r), de::pi_star(p), de::optimal_action_set(p), eo.total.policy[s0],
               eo.total.tied[s0], dop.total.policy[s0], dop.total.tied[s0]);
  }
  for (Component j : de::kComponents) {
    DeTableRow r;
    r.block = "optimal";
    r.quantity = std::string("V*_") + short_name(j);
    r.component = de::component_name(j);
    r.closed = de::policy_value(p, j, de::pi_star(p));
    const int jj = static_cast<int>(j);
    r.exact = eo.components.V(jj, s0);
    r.value_double = dop.components.V(jj, s0);
    r.bound = dop.components.component_bound[jj];
    r.double_comparable = same_pi_star;
    add(std::move(r));
  }
  {
    DeTableRow r;
    r.block = "optimal";
    r.quantity = "V*";
    r.component = "sum";
    r.closed = de::optimal_value(p);
    r.exact = eo.total.v[s0];
    r.value_double = dop.total.v[s0];
    r.bound = dop.total.certificate.bound;
    add(std::move(r));
  }
  return t;
}

std::string dollars_euros_table_command(const DollarsEurosOptions& o, const std::string& format,
                                        const std::string& output, const DeLearnOptions& learn) {
  std::string c = "build/qdecomp table dollars-euros --epsilon " + exact_text(o.epsilon) +
                  " --gamma " + exact_text(o.gamma);
  const DollarsEurosOptions d;
  if (o.left_dollars != d.left_dollars) c += " --left-dollars " + exact_text(o.left_dollars);
  if (o.up_dollars != d.up_dollars) c += " --up-dollars " + exact_text(o.up_dollars);
  if (o.up_euros != d.up_euros) c += " --up-euros " + exact_text(o.up_euros);
  if (o.right_euros != d.right_euros) c += " --right-euros " + exact_text(o.right_euros);
  if (learn.enabled())
    c += " --learn-steps " + std::to_string(learn.steps) + " --learn-seeds " +
         std::to_string(learn.seeds) + " --learn-seed " + std::to_string(learn.root_seed);
  if (!format.empty()) c += " --format " + format;
  if (!output.empty()) c += " -o " + output;
  return c;
}

namespace {

std::string paper_cell(const DeTableRow& r) {
  if (r.is_policy) return r.paper_text;
  return r.paper ? exact_text(*r.paper) : "";
}
std::string closed_cell(const DeTableRow& r) {
  return r.is_policy ? r.closed_text : exact_text(r.closed);
}
std::string exact_cell(const DeTableRow& r) {
  return r.is_policy ? r.exact_text : exact_text(r.exact);
}
std::string double_cell(const DeTableRow& r) {
  return r.is_policy ? r.double_text : ScalarTraits<double>::format(r.value_double);
}
/// "0.84312 ± 0.0021 (local-q)", "NoOp (10/10 seeds)" or "".
std::string learned_cell(const DeTableRow& r) {
  if (!r.learned.present) return "";
  if (r.is_policy) return r.learned.text + " (" + r.learned.method + ")";
  return fmt::format("{:.5f} ± {}{} ({})", r.learned.mean, format_bound(r.learned.half_width),
                     r.learned.inside ? "" : " (exact outside)", r.learned.method);
}
std::string flag_cell(const DeTableRow& r, bool paper_applies) {
  const bool printed = r.is_policy ? !r.paper_text.empty() : r.paper.has_value();
  if (!paper_applies || !printed) return "";
  return r.paper_differs ? "DIFFERS" : "same";
}

}  // namespace

std::string render_markdown(const DeTable& t, int h) {
  const std::string H(static_cast<std::size_t>(h), '#');
  const auto& o = t.options;
  std::ostringstream os;
  os << H << " Dollars and euros at epsilon = " << exact_text(o.epsilon)
     << ", gamma = " << exact_text(o.gamma) << "\n\n";
  os << "Regenerate: `"
     << dollars_euros_table_command(o, "", "", t.learn.value_or(DeLearnOptions{})) << "`\n\n";
  os << "Rewards on success (dollars, euros): Left (" << exact_text(o.left_dollars) << ", 0), Up ("
     << exact_text(o.up_dollars) << ", " << exact_text(o.up_euros) << "), Right (0, "
     << exact_text(o.right_euros) << "); NoOp pays nothing. "
     << (t.paper_rewards ? "These are the paper's rewards (0.6 read as 3/5)."
                         : "These are NOT the paper's rewards: the paper's printed formulas do "
                           "not apply and the paper column is blank.")
     << "\n\n";
  if (!t.all_converged) {
    os << "Some solver result did not converge; see the certificates below.\n\n";
  }
  os << "Columns: **paper** = the paper's printed formula at this point "
        "(analytic/dollars_euros_paper.hpp; blank where the paper prints nothing); **closed "
        "form** = analytic/dollars_euros.hpp in exact rationals; **exact** = exact rational "
        "solver on the model; **double ± bound** = double solver on the same model with its "
        "certified bound on |double - exact|; **paper vs exact** = DIFFERS where the printed "
        "value or statement is wrong here.\n\n";
  const bool learned = t.learn.has_value();
  if (learned)
    os << "**learned** = mean ± 95% confidence half-width (Student t, " << t.learn->seeds - 1
       << " degrees of freedom) over runs 0.." << t.learn->seeds - 1 << " of root seed "
       << t.learn->root_seed << ", " << t.learn->steps
       << " steps each: local Q beside Q~, local Sarsa beside Q* (alpha = n(s,a)^-0.7, epsilon = "
          "100/(100 + n(s))); \"exact outside\" marks an exact value outside the interval "
          "(finite-time bias). Policy rows: the majority greedy action and how many seeds "
          "agree.\n\n";
  auto block = [&](const std::string& name, const std::string& title) {
    os << H << "# " << title << "\n\n";
    os << "| quantity | action | paper | closed form | exact | double ± bound |"
       << (learned ? " learned |" : "") << " paper vs exact | printed formula |\n";
    os << "|---|---|---|---|---|---|" << (learned ? "---|" : "") << "---|---|\n";
    for (const auto& r : t.rows) {
      if (r.block != name) continue;
      std::string dbl = double_cell(r);
      if (!r.is_policy) {
        dbl += " ± " + format_bound(r.bound);
        if (!r.double_comparable) dbl += " (for the double solver's own tie-broken policy)";
      }
      std::string flag = flag_cell(r, t.paper_rewards);
      if (flag == "DIFFERS") flag = "**DIFFERS**";
      os << "| " << escape_markdown(r.quantity) << " | " << r.action << " | " << paper_cell(r)
         << " | " << closed_cell(r) << " | " << exact_cell(r) << " | " << dbl << " | "
         << (learned ? learned_cell(r) + " | " : "") << flag << " | "
         << escape_markdown(r.paper_formula) << " |\n";
    }
    os << "\n";
  };
  if (!t.rows.empty()) {
    block("selfish",
          "Q~: selfish values (eq. 3, the limit of local Q-learning; paper Section 3.1.2)");
    block("optimal",
          "Q*: optimal values and Q*_j = Q_j^{pi*} (eq. 1 and 4, the limit of local Sarsa; "
          "paper Section 3.2.2)");
    os << "Paper values or statements that differ from the exact ones at this point: "
       << t.paper_differences() << ".\n\n";
  }
  os << H << "# Certificates\n\n";
  for (const auto& [name, c] : t.certificates)
    os << "- " << name << ": " << brief_report(c) << "\n";
  os << "\n";
  if (!t.internal_errors.empty()) {
    os << "INTERNAL ERRORS (closed form, exact and double solvers disagree):\n\n";
    for (const auto& e : t.internal_errors) os << "- " << e << "\n";
    os << "\n";
  }
  return os.str();
}

std::string render_csv(const DeTable& t) {
  std::ostringstream os;
  std::vector<std::string> header{
      "block",          "quantity",     "component",     "action", "paper", "paper_decimal",
      "closed",         "exact",        "exact_decimal", "double", "bound", "double_comparable",
      "paper_vs_exact", "paper_formula"};
  const bool learned = t.learn.has_value();
  if (learned)
    for (const char* h : {"learned_method", "learned_runs", "learned_mean", "learned_ci_half_width",
                          "learned_exact_inside", "learned_greedy"})
      header.push_back(h);
  os << csv_row(header);
  for (const auto& r : t.rows) {
    std::string paper_dec, exact_dec;
    if (!r.is_policy) {
      if (r.paper) paper_dec = ScalarTraits<double>::format(to_double_nearest(*r.paper));
      exact_dec = ScalarTraits<double>::format(to_double_nearest(r.exact));
    }
    std::vector<std::string> row{r.block,
                                 r.quantity,
                                 r.component,
                                 r.action,
                                 paper_cell(r),
                                 paper_dec,
                                 closed_cell(r),
                                 exact_cell(r),
                                 exact_dec,
                                 double_cell(r),
                                 r.is_policy ? "" : format_bound(r.bound),
                                 r.is_policy ? "" : (r.double_comparable ? "1" : "0"),
                                 flag_cell(r, t.paper_rewards),
                                 r.paper_formula};
    if (learned) {
      const auto& c = r.learned;
      const bool num = c.present && !r.is_policy;
      row.push_back(c.present ? c.method : "");
      row.push_back(c.present ? std::to_string(c.runs) : "");
      row.push_back(num ? ScalarTraits<double>::format(c.mean) : "");
      row.push_back(num ? ScalarTraits<double>::format(c.half_width) : "");
      row.push_back(num ? (c.inside ? "1" : "0") : "");
      row.push_back(c.present && r.is_policy ? c.text : "");
    }
    os << csv_row(row);
  }
  return os.str();
}

std::string render_json(const DeTable& t) {
  using nlohmann::json;
  auto num = [](const Rational& x) {
    return json{{"exact", exact_text(x)}, {"decimal", to_double_nearest(x)}};
  };
  const auto& o = t.options;
  json j;
  j["world"] = "dollars-euros";
  j["epsilon"] = num(o.epsilon);
  j["gamma"] = num(o.gamma);
  j["rewards"] = {{"left_dollars", num(o.left_dollars)},
                  {"up_dollars", num(o.up_dollars)},
                  {"up_euros", num(o.up_euros)},
                  {"right_euros", num(o.right_euros)}};
  j["paper_rewards"] = t.paper_rewards;
  j["command"] = dollars_euros_table_command(o, "json", "", t.learn.value_or(DeLearnOptions{}));
  if (t.learn)
    j["learn"] = {{"steps", t.learn->steps},
                  {"seeds", t.learn->seeds},
                  {"root_seed", std::to_string(t.learn->root_seed)},
                  {"runs", "0.." + std::to_string(t.learn->seeds - 1)},
                  {"step_size", de_learn_options(LearnMethod::local_q).step_size.describe()},
                  {"exploration", de_learn_options(LearnMethod::local_q).exploration.describe()}};
  json rows = json::array();
  for (const auto& r : t.rows) {
    json x{{"block", r.block},
           {"quantity", r.quantity},
           {"component", r.component},
           {"action", r.action},
           {"paper_formula", r.paper_formula}};
    const std::string flag = flag_cell(r, t.paper_rewards);
    x["paper_vs_exact"] = flag.empty() ? json(nullptr) : json(flag);
    if (r.is_policy) {
      x["paper"] = r.paper_text.empty() ? json(nullptr) : json(r.paper_text);
      x["closed"] = r.closed_text;
      x["exact"] = r.exact_text;
      x["double"] = r.double_text;
    } else {
      x["paper"] = r.paper ? num(*r.paper) : json(nullptr);
      x["closed"] = num(r.closed);
      x["exact"] = num(r.exact);
      x["double"] = r.value_double;
      x["bound"] = std::isfinite(r.bound) ? json(r.bound) : json("inf");
      x["double_comparable"] = r.double_comparable;
    }
    if (r.learned.present) {
      const auto& c = r.learned;
      if (r.is_policy)
        x["learned"] = {{"method", c.method}, {"runs", c.runs}, {"greedy", c.text}};
      else
        x["learned"] = {{"method", c.method},
                        {"runs", c.runs},
                        {"mean", c.mean},
                        {"ci_half_width", c.half_width},
                        {"exact_inside", c.inside}};
    }
    rows.push_back(x);
  }
  j["rows"] = rows;
  json certs = json::array();
  for (const auto& [name, c] : t.certificates) {
    json cj = to_json(c);
    cj["what"] = name;
    certs.push_back(cj);
  }
  j["certificates"] = certs;
  j["all_converged"] = t.all_converged;
  j["paper_differences"] = t.paper_differences();
  j["internal_errors"] = t.internal_errors;
  return j.dump(2) + "\n";
}

}  // namespace qdecomp::experiments

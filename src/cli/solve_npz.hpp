#pragma once
/// \file
/// `qdecomp solve --format npz -o FILE`: the results as numpy arrays (numpy.load(FILE) reads
/// them; the keys are documented in docs/cli.md, "npz"). Every state and action is present:
/// entries that do not exist (terminal states, unavailable actions) hold NaN, policies -1.
/// Bounds are per component, as in the CSV and JSON (a value's bound is its component's), and
/// +inf where none is proven. In exact arithmetic the arrays hold the nearest doubles of the
/// exact values and each bound is the largest rounding error of its array's entries (of its
/// component's), computed exactly and rounded up: the only error of those doubles (the exact
/// values themselves are in the CSV and JSON).
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "qdecomp/cli/output.hpp"
#include "qdecomp/cli/solve_writer.hpp"
#include "qdecomp/mdp/atomic_file.hpp"
#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/rational.hpp"
#include "qdecomp/oracle/npy_write.hpp"
#include "qdecomp/solvers/components.hpp"

namespace qdecomp::cli {

/// The version of the array layout of `solve --format npz` (the member "schema").
inline constexpr int kSolveNpzSchemaVersion = 1;

template <class Scalar>
class SolveNpz final : public SolveWriter<Scalar> {
 public:
  /// Writes to the file `path` (finish).
  SolveNpz(const DecomposedMdp<Scalar>& mdp, std::string path)
      : mdp_(mdp),
        path_(std::move(path)),
        S_(mdp.num_states()),
        A_(mdp.num_actions()),
        K_(mdp.num_components()) {}

  void header(const std::string& model_path) override {
    npz_.add("schema", oracle::npy_unicode(
                           {}, {"qdecomp-solve-npz " + std::to_string(kSolveNpzSchemaVersion)}));
    npz_.add("model_file", oracle::npy_unicode({}, {model_path}));
    npz_.add("arithmetic",
             oracle::npy_unicode({}, {ScalarTraits<Scalar>::is_exact ? "exact" : "double"}));
    npz_.add("gamma", oracle::npy_float64({}, {approx(mdp_.gamma())}));
    std::vector<std::string> names;
    for (int s = 0; s < S_; ++s) names.push_back(mdp_.state_label(s));
    npz_.add("state_names", oracle::npy_unicode({S_}, names));
    names.clear();
    for (int a = 0; a < A_; ++a) names.push_back(mdp_.action_label(a));
    npz_.add("action_names", oracle::npy_unicode({A_}, names));
    npz_.add("component_names", oracle::npy_unicode({K_}, mdp_.component_names()));
    std::vector<bool> terminal(S_), available(static_cast<std::size_t>(S_) * A_);
    for (int s = 0; s < S_; ++s) {
      terminal[s] = mdp_.is_terminal(s);
      for (int a = 0; a < A_; ++a) available[index(s, a)] = exists(s, a);
    }
    npz_.add("terminal", oracle::npy_bool({S_}, terminal));
    npz_.add("available", oracle::npy_bool({S_, A_}, available));
  }

  void optimal(const OptimalComponents<Scalar>& r) override {
    certificates_["optimal"] = {{"certificate", to_json(r.certificate)},
                                {"certificate_total", to_json(r.total.certificate)}};
    if (!r.total.certificate.has_values()) return;
    certificates_["optimal"]["certificate_components"] = to_json(r.components.certificate);
    std::vector<double> rounding;
    npz_.add("Q_star", q_array([&](int, int s, int a) { return r.total.Q(s, a); }, 0, &rounding));
    npz_.add("Q_star_bound",
             oracle::npy_float64(
                 {}, {bound(r.total.certificate, r.total.certificate.bound, rounding[0])}));
    npz_.add("pi_star", policy(r.total.policy));
    npz_.add("pi_star_tied", tied(r.total.tied));
    if (!r.components.certificate.has_values()) return;
    npz_.add("Q_star_j",
             q_array([&](int c, int s, int a) { return r.components.Q(c, s, a); }, K_, &rounding));
    npz_.add("Q_star_j_bound", component_bounds(r.components, rounding));
  }

  void selfish(const SelfishComponents<Scalar>& r) override {
    nlohmann::json c = {{"certificate", to_json(r.certificate)},
                        {"certificates_selfish", nlohmann::json::array()}};
    for (const auto& x : r.selfish) c["certificates_selfish"].push_back(to_json(x.certificate));
    const bool complete = static_cast<int>(r.selfish.size()) == K_ && !r.policy.empty();
    if (complete) c["policy_value_certificate"] = to_json(r.policy_values.certificate);
    certificates_["selfish"] = c;
    if (!complete) return;
    std::vector<double> rounding;
    npz_.add("Q_tilde_j",
             q_array([&](int j, int s, int a) { return r.selfish[j].Q(s, a); }, K_, &rounding));
    std::vector<double> b(K_);
    for (int j = 0; j < K_; ++j)
      b[j] = bound(r.selfish[j].certificate, r.selfish[j].certificate.bound, rounding[j]);
    npz_.add("Q_tilde_j_bound", oracle::npy_float64({K_}, b));
    npz_.add("pi_tilde", policy(r.policy));
    npz_.add("pi_tilde_tied", tied(r.tied));
    if (!r.policy_values.certificate.has_values()) return;
    npz_.add("V_pi_tilde_j",
             v_array([&](int j, int s) { return r.policy_values.V(j, s); }, K_, &rounding));
    npz_.add("V_pi_tilde_j_bound", component_bounds(r.policy_values, rounding));
    if (r.loss.empty()) return;
    npz_.add("V_star", v_array([&](int, int s) { return r.optimal_total.v[s]; }, 0, &rounding));
    npz_.add("V_star_bound",
             oracle::npy_float64({}, {bound(r.optimal_total.certificate,
                                            r.optimal_total.certificate.bound, rounding[0])}));
    npz_.add("loss", v_array([&](int, int s) { return r.loss[s]; }, 0, &rounding));
  }

  void evaluation(const ComponentValues<Scalar>& r, const std::string& policy_path) override {
    certificates_["evaluate"] = {{"certificate", to_json(r.certificate)},
                                 {"policy_file", policy_path}};
    if (!r.certificate.has_values()) return;
    // one bound per component for both arrays: the larger rounding error of the two
    std::vector<double> rounding_q, rounding_v;
    npz_.add("Q_pi_j", q_array([&](int c, int s, int a) { return r.Q(c, s, a); }, K_, &rounding_q));
    npz_.add("V_pi_j", v_array([&](int c, int s) { return r.V(c, s); }, K_, &rounding_v));
    for (int c = 0; c < K_; ++c) rounding_q[c] = std::max(rounding_q[c], rounding_v[c]);
    npz_.add("Q_pi_j_bound", component_bounds(r, rounding_q));
  }

  /// Writes the archive atomically to the file.
  void finish() override {
    npz_.add("certificates", oracle::npy_unicode({}, {certificates_.dump()}));
    write_file_atomically(path_, npz_.bytes());
  }

 private:
  std::size_t index(int s, int a) const { return static_cast<std::size_t>(s) * A_ + a; }
  bool exists(int s, int a) const { return !mdp_.is_terminal(s) && mdp_.is_available(s, a); }

  /// (K, S, A) for components (k = K), (S, A) for a total (k = 0: value(0, s, a))
  /// `rounding` receives, per component (one for a total), the largest rounding error of the
  /// doubles written (rounding_error; 0 in double)
  template <class F>
  std::string q_array(F value, std::int64_t k, std::vector<double>* rounding) const {
    const bool total = k == 0;
    if (total) k = 1;
    rounding->assign(static_cast<std::size_t>(k), 0.0);
    std::vector<double> out(static_cast<std::size_t>(k) * S_ * A_,
                            std::numeric_limits<double>::quiet_NaN());
    for (int c = 0; c < k; ++c)
      for (int s = 0; s < S_; ++s)
        for (int a = 0; a < A_; ++a)
          if (exists(s, a)) {
            const Scalar& x = value(c, s, a);
            out[static_cast<std::size_t>(c) * S_ * A_ + index(s, a)] = approx(x);
            (*rounding)[c] = std::max((*rounding)[c], rounding_error(x));
          }
    return total ? oracle::npy_float64({S_, A_}, out) : oracle::npy_float64({k, S_, A_}, out);
  }
  /// (K, S) for components (k = K), (S) for a total (k = 0); terminal states hold their value
  /// (0), as in the CSV
  template <class F>
  std::string v_array(F value, std::int64_t k, std::vector<double>* rounding) const {
    const bool total = k == 0;
    if (total) k = 1;
    rounding->assign(static_cast<std::size_t>(k), 0.0);
    std::vector<double> out(static_cast<std::size_t>(k) * S_);
    for (int c = 0; c < k; ++c)
      for (int s = 0; s < S_; ++s) {
        const Scalar& x = value(c, s);
        out[static_cast<std::size_t>(c) * S_ + s] = approx(x);
        (*rounding)[c] = std::max((*rounding)[c], rounding_error(x));
      }
    return total ? oracle::npy_float64({S_}, out) : oracle::npy_float64({k, S_}, out);
  }
  /// |nearest double of x - x| rounded up to a double (exact arithmetic; +inf beyond the
  /// double range); 0 for a double
  static double rounding_error(const Scalar& x) {
    if constexpr (!ScalarTraits<Scalar>::is_exact) {
      return 0;
    } else {
      const double nearest = to_double_nearest(x);
      if (!std::isfinite(nearest)) return std::numeric_limits<double>::infinity();
      const Rational e = abs(from_double_exact(nearest) - x);
      double d = to_double_nearest(e);
      if (from_double_exact(d) < e) d = std::nextafter(d, std::numeric_limits<double>::infinity());
      return d;
    }
  }
  std::string policy(const std::vector<int>& p) const {
    std::vector<std::int64_t> out(p.begin(), p.end());
    return oracle::npy_int64({S_}, out);
  }
  std::string tied(const std::vector<std::vector<int>>& t) const {
    std::vector<bool> out(static_cast<std::size_t>(S_) * A_, false);
    for (int s = 0; s < S_; ++s)
      if (t[s].size() > 1)
        for (int a : t[s]) out[index(s, a)] = true;
    return oracle::npy_bool({S_, A_}, out);
  }
  /// exact: the rounding error of the doubles written; certified: the certificate's bound
  static double bound(const Certificate& c, double b, double rounding) {
    if (c.accuracy == Accuracy::exact) return rounding;
    if (c.accuracy == Accuracy::certified_bound) return b;
    return std::numeric_limits<double>::infinity();
  }
  std::string component_bounds(const ComponentValues<Scalar>& r,
                               const std::vector<double>& rounding) const {
    std::vector<double> out(K_);
    for (int c = 0; c < K_; ++c)
      out[c] = bound(r.certificate,
                     static_cast<std::size_t>(c) < r.component_bound.size()
                         ? r.component_bound[c]
                         : std::numeric_limits<double>::infinity(),
                     rounding[c]);
    return oracle::npy_float64({K_}, out);
  }

  const DecomposedMdp<Scalar>& mdp_;
  std::string path_;
  std::int64_t S_, A_, K_;
  oracle::NpzArchive npz_;
  nlohmann::json certificates_ = nlohmann::json::object();
};

}  // namespace qdecomp::cli

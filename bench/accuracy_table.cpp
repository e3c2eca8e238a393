// Accuracy of the double solvers against the exact rational solver on random models:
// for each configuration, the certified bound the solver reports and the true error
// max |double - exact| over every V and Q value (decided exactly in rationals). Prints a
// Markdown table (docs/solvers.md, "Accuracy").
//
//   build/bench/accuracy_table [seeds=5]
#include <fmt/format.h>

#include <cstdlib>
#include <string>
#include <vector>

#include "qdecomp/solvers/components.hpp"
#include "qdecomp/worlds/random_mdp.hpp"

using namespace qdecomp;

namespace {

double true_error(const std::vector<double>& x, const std::vector<Rational>& exact) {
  Rational worst = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    Rational d = abs(Rational(x[i]) - exact[i]);
    if (d > worst) worst = d;
  }
  return worst.get_d();
}

/// The same model with `shift` added to every reward of every component.
DecomposedMdp<Rational> shifted(const DecomposedMdp<Rational>& m, const Rational& shift) {
  DecomposedMdpBuilder<Rational> b(m.num_states(), m.num_actions(), m.component_names());
  b.set_gamma(m.gamma()).set_name(m.name() + " shifted");
  for (int s = 0; s < m.num_states(); ++s) {
    if (m.is_terminal(s)) b.set_terminal(s);
    for (int a = 0; a < m.num_actions(); ++a) {
      const auto p = m.pair(s, a);
      for (auto e = m.row_begin(p); e < m.row_end(p); ++e) {
        std::vector<Rational> r;
        for (int j = 0; j < m.num_components(); ++j) r.push_back(m.reward(e, j) + shift);
        b.add_transition(s, a, m.next_state(e), m.probability(e), std::span<const Rational>(r));
      }
    }
  }
  return b.build();
}

}  // namespace

int main(int argc, char** argv) {
  const int seeds = argc > 1 ? std::atoi(argv[1]) : 5;
  struct Config {
    int states, actions, successors, terminals;
    Rational gamma;
  };
  const std::vector<Config> configs = {
      {5, 2, 2, 0, Rational(9, 10)},    {20, 3, 3, 0, Rational(9, 10)},
      {50, 4, 3, 0, Rational(99, 100)}, {100, 4, 4, 0, Rational(999, 1000)},
      {50, 4, 3, 5, Rational(1)},       {100, 3, 3, 10, Rational(1)}};
  fmt::print(
      "| S | A | k | terminals | gamma | method | accuracy | max certified bound | max true error "
      "| "
      "bound / error |\n|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& c : configs) {
    for (auto method : {OptimalMethod::policy_iteration, OptimalMethod::value_iteration}) {
      double worst_bound = 0, worst_error = 0;
      std::string accuracy = "certified-bound";
      for (int seed = 1; seed <= seeds; ++seed) {
        RandomMdpOptions o;
        o.states = c.states;
        o.actions = c.actions;
        o.successors = c.successors;
        o.components = 2;
        o.terminal_states = c.terminals;
        o.gamma = c.gamma;
        o.seed = static_cast<std::uint64_t>(seed);
        // gamma = 1: shift every reward down by 101/100 so that all are negative and the
        // stochastic-shortest-path assumption holds (improper policies cost infinity).
        const auto exact_mdp =
            c.gamma == 1 ? shifted(random_mdp(o), Rational(-101, 100)) : random_mdp(o);
        const auto mdp = exact_mdp.convert<double>();
        OptimalOptions opt;
        opt.method = method;
        const auto exact = solve_optimal_total(exact_mdp);
        const auto r = solve_optimal_total(mdp, opt);
        if (!exact.certificate.has_values() || !r.certificate.has_values()) {
          accuracy = "no values (" + std::string(to_string(r.certificate.status)) + ")";
          continue;
        }
        if (r.certificate.accuracy != Accuracy::certified_bound)
          accuracy = to_string(r.certificate.accuracy);
        worst_bound = std::max(worst_bound, r.certificate.bound);
        std::vector<double> qd;
        std::vector<Rational> qe;
        for (int s = 0; s < mdp.num_states(); ++s)
          for (int a = 0; a < mdp.num_actions(); ++a)
            if (mdp.is_available(s, a)) {
              qd.push_back(r.Q(s, a));
              qe.push_back(exact.Q(s, a));
            }
        const double error = std::max(true_error(r.v, exact.v), true_error(qd, qe));
        worst_error = std::max(worst_error, error);
        if (error > r.certificate.bound && r.certificate.accuracy == Accuracy::certified_bound) {
          fmt::print(stderr, "CERTIFICATE VIOLATED: S={} seed={}\n", c.states, seed);
          return 1;
        }
      }
      fmt::print("| {} | {} | {} | {} | {} | {} | {} | {:.2e} | {:.2e} | {:.0f} |\n", c.states,
                 c.actions, c.successors, c.terminals, format_rational(c.gamma),
                 method == OptimalMethod::policy_iteration ? "policy iteration"
                                                           : "value iteration (Jacobi)",
                 accuracy, worst_bound, worst_error,
                 worst_error > 0 ? worst_bound / worst_error : 0.0);
    }
  }
  return 0;
}

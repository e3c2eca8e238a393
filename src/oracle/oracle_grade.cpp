#include "qdecomp/oracle/oracle_grade.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <deque>

#include "qdecomp/solvers/components.hpp"

namespace qdecomp::oracle {

void OracleGradeOptions::validate() const {
  if (min_differing_states < 0)
    throw InputError("--min-differing-states: " + std::to_string(min_differing_states) +
                     " must be >= 0");
  if (!(min_gap_fraction >= 0) || !std::isfinite(min_gap_fraction))
    throw InputError("--min-gap: must be finite and >= 0");
  if (max_attempts < 1 || max_attempts > 100000)
    throw InputError("--attempts: " + std::to_string(max_attempts) + " must be in [1, 100000]");
}

std::string OracleGrade::summary() const {
  return fmt::format(
      "oracle grade: seed {} (attempt {}); pi~ != pi* at {} states (proven); max |Q~_j - Q*_j| "
      ">= {:.6g} (needed {:.6g}); every state reachable; suggested initial Q {:.6g}",
      seed, attempts, differing_states, gap, gap_needed, suggested_initial_q);
}

namespace {

/// Every non-terminal state reachable from 0, and (without terminal states) 0 from every state.
bool connected(const DecomposedMdp<double>& m) {
  const int S = m.num_states();
  auto search = [&](bool forward) {
    std::vector<std::vector<int>> edges(static_cast<std::size_t>(S));
    for (int s = 0; s < S; ++s)
      for (int a = 0; a < m.num_actions(); ++a)
        for (auto e = m.row_begin(m.pair(s, a)); e < m.row_end(m.pair(s, a)); ++e) {
          const int t = m.next_state(e);
          if (forward)
            edges[static_cast<std::size_t>(s)].push_back(t);
          else
            edges[static_cast<std::size_t>(t)].push_back(s);
        }
    std::vector<char> seen(static_cast<std::size_t>(S), 0);
    std::deque<int> q{0};
    seen[0] = 1;
    while (!q.empty()) {
      const int s = q.front();
      q.pop_front();
      for (int t : edges[static_cast<std::size_t>(s)])
        if (!seen[static_cast<std::size_t>(t)]) {
          seen[static_cast<std::size_t>(t)] = 1;
          q.push_back(t);
        }
    }
    for (int s = 0; s < S; ++s)
      if (!m.is_terminal(s) && !seen[static_cast<std::size_t>(s)]) return false;
    return true;
  };
  bool any_terminal = false;
  for (int s = 0; s < S; ++s) any_terminal = any_terminal || m.is_terminal(s);
  return search(true) && (any_terminal || search(false));
}

}  // namespace

DecomposedMdp<Rational> oracle_grade_random_mdp(RandomMdpOptions model, const OracleGradeOptions& o,
                                                OracleGrade* grade) {
  o.validate();
  model.validate();
  if (!(model.gamma < 1))
    throw InputError(
        "--oracle-grade: needs gamma < 1 (the gap is measured against "
        "r_max / (1 - gamma))");
  const double gamma = to_double_nearest(model.gamma);
  const double r_max = static_cast<double>(model.reward_max) / model.reward_denominator;
  OracleGrade best;
  best.gap_needed = o.min_gap_fraction * r_max / (1 - gamma);
  best.suggested_initial_q = r_max / (2 * (1 - gamma));
  const std::uint64_t first = model.seed;
  for (int attempt = 1; attempt <= o.max_attempts; ++attempt) {
    model.seed = first + static_cast<std::uint64_t>(attempt - 1);
    const DecomposedMdp<double> m = random_mdp_double(model);
    if (!connected(m)) continue;
    OptimalOptions opt;
    opt.tolerance = 1e-9 * std::max(1.0, r_max / (1 - gamma));
    opt.evaluation.tolerance = opt.tolerance;
    const auto star = optimal_components(m, opt);
    const auto selfish = selfish_components(m, opt, &star.total);
    if (!star.certificate.meets_request() || !selfish.certificate.meets_request()) continue;
    int differing = 0;
    for (int s = 0; s < m.num_states(); ++s)
      if (!m.is_terminal(s) && star.total.tied[static_cast<std::size_t>(s)].size() == 1 &&
          selfish.tied[static_cast<std::size_t>(s)].size() == 1 &&
          star.total.policy[static_cast<std::size_t>(s)] !=
              selfish.policy[static_cast<std::size_t>(s)])
        ++differing;
    double gap = 0;
    for (int j = 0; j < m.num_components(); ++j) {
      const double bounds = selfish.selfish[static_cast<std::size_t>(j)].certificate.bound +
                            star.components.component_bound[static_cast<std::size_t>(j)];
      for (int s = 0; s < m.num_states(); ++s)
        for (int a = 0; a < m.num_actions(); ++a)
          if (m.is_available(s, a))
            gap = std::max(gap, std::abs(selfish.selfish[static_cast<std::size_t>(j)].Q(s, a) -
                                         star.components.Q(j, s, a)) -
                                    bounds);
    }
    if (differing > best.differing_states ||
        (differing == best.differing_states && gap > best.gap)) {
      best.differing_states = differing;
      best.gap = gap;
      best.seed = model.seed;
      best.attempts = attempt;
    }
    if (differing >= o.min_differing_states && gap >= best.gap_needed) {
      if (grade) {
        *grade = best;
        grade->seed = model.seed;
        grade->attempts = attempt;
        grade->differing_states = differing;
        grade->gap = gap;
      }
      return random_mdp(model);
    }
  }
  throw InputError(fmt::format(
      "--oracle-grade: none of the {} seeds from {} meets the criteria (best: seed {}, pi~ != "
      "pi* at {} states, gap {:.6g} of {:.6g} needed); try more --attempts, other sizes or a "
      "smaller --min-gap",
      o.max_attempts, first, best.seed, best.differing_states, best.gap, best.gap_needed));
}

}  // namespace qdecomp::oracle

#pragma once
/// \file
/// Random models on which a check of a decomposed learner has power (`qdecomp generate random
/// --oracle-grade`, docs/oracle.md): the seeds seed, seed + 1, ... of random_mdp are tried
/// until a model meets every criterion, each certified by the double solvers' bounds:
///   - the arbitrated selfish policy differs from the optimal one, pi~(s) != pi*(s), at
///     min_differing_states states at least (proven: at each of them pi~(s) has no tie and
///     pi*(s) is certified unique), so that a local Q and a local Sarsa learner are told
///     apart by their greedy policies;
///   - Q~_j and Q*_j are far apart: max_{j,s,a} |Q~_j(s,a) - Q*_j(s,a)| minus both
///     certified bounds is at least min_gap_fraction r_max / (1 - gamma) (r_max the largest
///     |reward| the generator can draw; gamma < 1), far above a learner's noise after a
///     moderate number of steps;
///   - every non-terminal state is reachable from state 0 through the model's transitions
///     (any action), so that a learner started at 0 visits every entry, and, without
///     terminal states, state 0 is reachable from every state (the chain of a policy that
///     tries every action mixes over all states).
/// The result names the seed that met them and the values reached. A nonzero initial value
/// is recommended for the learners under test (with Q initialised to 0 a learner that forgets
/// to zero terminal values passes every check): r_max / (2 (1 - gamma)) is suggested.
#include <cstdint>
#include <string>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/worlds/random_mdp.hpp"

namespace qdecomp::oracle {

struct OracleGradeOptions {
  int min_differing_states = 1;
  double min_gap_fraction = 0.1;
  int max_attempts = 200;  ///< seeds tried
  void validate() const;
};

struct OracleGrade {
  std::uint64_t seed = 0;  ///< of the model returned
  int attempts = 0;
  int differing_states = 0;  ///< proven pi~ != pi*
  double gap = 0;            ///< certified lower bound of max |Q~_j - Q*_j|
  double gap_needed = 0;
  double suggested_initial_q = 0;
  std::string summary() const;  ///< one line, for the file's comment
};

/// The first model of the seeds that meets the criteria; InputError if none of max_attempts
/// does (the message says what was reached) or if gamma = 1 (the gap criterion needs gamma < 1).
DecomposedMdp<Rational> oracle_grade_random_mdp(RandomMdpOptions model,
                                                const OracleGradeOptions& options,
                                                OracleGrade* grade = nullptr);

}  // namespace qdecomp::oracle

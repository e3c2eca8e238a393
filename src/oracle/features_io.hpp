#pragma once
/// \file
/// Feature files (docs/formats.md, "Features"): phi(s, a) in R^F for a model's pairs, the input
/// of the projected TD fixed point (solvers/td_fixed_point.hpp, `qdecomp td-fixed-point`).
///
///   qdecomp-features 1
///   features F [NAME_1 .. NAME_F]
///   phi STATE ACTION V_1 .. V_F        one line per available pair of a non-terminal state
///
/// Blank lines and lines starting with '#' are ignored; fields are separated by spaces or
/// tabs; STATE and ACTION are labels or indices; each V is an exact decimal or p/q (read
/// exactly). Every available pair of every non-terminal state has exactly one line; a line for
/// a terminal state, an unavailable pair or a pair already given is refused, naming the file
/// and line, and so is a missing pair (naming the first).
#include <istream>
#include <string>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/solvers/td_fixed_point.hpp"

namespace qdecomp::oracle {

FeatureMatrix<Rational> read_features(std::istream& in, const std::string& source,
                                      const DecomposedMdp<Rational>& mdp);
FeatureMatrix<Rational> read_features_file(const std::string& path,
                                           const DecomposedMdp<Rational>& mdp);

}  // namespace qdecomp::oracle

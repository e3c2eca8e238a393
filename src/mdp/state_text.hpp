#pragma once
/// \file
/// A state named by the user: its label, or else its index in decimal digits only (the one
/// integer grammar of mdp/integer_text.hpp: '+0', ' 0' and '0x1' are no indices). The first
/// state whose label matches wins, so a label that reads as a number shadows that index.
#include <algorithm>
#include <string>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/integer_text.hpp"

namespace qdecomp {

/// The state called `name`; InputError "<what>: no state '<name>' in the model" otherwise.
template <class Scalar>
int find_state(const DecomposedMdp<Scalar>& mdp, const std::string& what, const std::string& name) {
  for (int s = 0; s < mdp.num_states(); ++s)
    if (mdp.state_label(s) == name) return s;
  const bool digits = !name.empty() && std::all_of(name.begin(), name.end(),
                                                   [](char c) { return c >= '0' && c <= '9'; });
  long long index = -1;
  if (digits) {
    try {
      index = static_cast<long long>(parse_decimal_integer(what, name, 0, mdp.num_states() - 1));
    } catch (const InputError&) {
      index = -1;
    }
  }
  if (index < 0) throw InputError(what + ": no state '" + name + "' in the model");
  return static_cast<int>(index);
}

}  // namespace qdecomp

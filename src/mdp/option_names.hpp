#pragma once
/// \file
/// How library messages name the options they advise ("solve it in exact arithmetic", "a
/// larger tolerance"). By default in the library's own words; a front end installs its
/// spellings once, before any work: the CLI its flags (src/cli/main.cpp: "--exact",
/// "--tolerance", ...), the Python module its keyword arguments (python/src/module.cpp:
/// "exact=True", ...). So a Python user never reads a command-line flag, and the CLI's messages
/// name the flag to type.
#include <string>

namespace qdecomp {

struct OptionNames {
  std::string exact = "exact arithmetic";   ///< solve in rationals (small models)
  std::string tolerance = "tolerance";      ///< the certified bound asked of every value
  std::string threads = "threads";          ///< the solvers' thread count
  std::string gamma = "a discount factor";  ///< a model file's gamma, given by the user
  std::string discount_as_sink = "a discount-as-sink conversion";  ///< interchange export
  std::string formats = "an explicit format";   ///< a file's format, not its extension
  std::string stock_step = "stock step";        ///< the fishery model's stock grid
  std::string effort_levels = "effort levels";  ///< the fishery model's effort grid
};

/// The names in use (the defaults until a front end sets its own).
inline OptionNames& option_names_storage() {
  static OptionNames names;
  return names;
}
inline const OptionNames& option_names() {
  return option_names_storage();
}
/// Installs a front end's spellings; call once at start-up, before any thread runs.
inline void set_option_names(const OptionNames& names) {
  option_names_storage() = names;
}

}  // namespace qdecomp

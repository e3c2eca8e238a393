#pragma once
/// \file
/// The one exception type for bad input at a boundary (model construction, file reading,
/// option validation). Its message names where (function or file:line, field, index) and what.
/// Solvers never throw for non-convergence: they report it in their Certificate.
#include <stdexcept>
#include <string>

namespace qdecomp {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Output that could not be written (stdout full, closed or broken): exit code 3.
class OutputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace qdecomp

#pragma once
/// \file
/// The interface of the writers of `qdecomp solve`'s outputs (solve_report.hpp: table, CSV and
/// JSON; solve_npz.hpp: npz), made by make_solve_writer (solve_report.hpp).
#include <string>

#include "qdecomp/solvers/components.hpp"
#include "qdecomp/solvers/policy_evaluation.hpp"

namespace qdecomp::cli {

/// What every writer of `solve` implements. The command calls header, note, then optimal,
/// selfish and evaluation for the parts it computed (in that order), then finish.
template <class Scalar>
class SolveWriter {
 public:
  virtual ~SolveWriter() = default;
  virtual void header(const std::string& model_path) = 0;
  /// A line for the reader (which states are shown); the table alone prints it.
  virtual void note(const std::string& text) { (void)text; }
  virtual void optimal(const OptimalComponents<Scalar>& r) = 0;
  virtual void selfish(const SelfishComponents<Scalar>& r) = 0;
  virtual void evaluation(const ComponentValues<Scalar>& r, const std::string& policy_path) = 0;
  /// Ends the output: written atomically to the file (or to stdout).
  virtual void finish() = 0;
};

}  // namespace qdecomp::cli

#include "solvers/certificate.hpp"

namespace qdecomp {

const char* to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::converged:
      return "converged";
    case SolveStatus::max_iterations:
      return "max-iterations";
    case SolveStatus::singular:
      return "singular";
    case SolveStatus::improper_policy:
      return "improper-policy";
    case SolveStatus::too_large:
      return "too-large";
  }
  return "?";
}

const char* to_string(Accuracy a) {
  switch (a) {
    case Accuracy::exact:
      return "exact";
    case Accuracy::certified_bound:
      return "certified-bound";
    case Accuracy::estimated:
      return "estimated";
    case Accuracy::none:
      return "none";
  }
  return "?";
}

}  // namespace qdecomp

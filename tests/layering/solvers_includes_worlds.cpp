// Layering probe (scripts/test-layering.sh): a file of the solvers layer that includes a
// header of a layer above it (worlds). It must NOT compile: solvers links only mdp, so the
// worlds include root is not on its path.
#include "qdecomp/solvers/components.hpp"
#include "qdecomp/worlds/racetrack.hpp"

int qdecomp_layering_probe_violation() {
  return 0;
}

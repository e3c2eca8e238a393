// Layering probe (scripts/test-layering.sh): a file of the solvers layer that includes only
// what that layer may include (itself and mdp). It must compile.
#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/solvers/components.hpp"

int qdecomp_layering_probe_allowed() {
  return 0;
}

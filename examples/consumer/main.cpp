// Solves a model through qdecomp's installed public headers: exact Q*, Q~_j and the loss of
// the arbitrated selfish policy. Usage: consumer MODEL.qdm (examples/illusion.qdm prints
// "V*(s0) = 3, V^pi~(s0) = 2, loss 1").
#include <iostream>

#include "qdecomp/mdp/error.hpp"
#include "qdecomp/mdp/model_io.hpp"
#include "qdecomp/solvers/components.hpp"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: consumer MODEL.qdm\n";
    return 2;
  }
  try {
    const auto m = qdecomp::read_model_file(argv[1]);
    const auto star = qdecomp::optimal_components(m);
    const auto selfish = qdecomp::selfish_components(m, {}, &star.total);
    const int s0 = 0;
    std::cout << "V*(" << m.state_label(s0) << ") = " << star.total.v[s0] << ", V^pi~("
              << m.state_label(s0) << ") = " << selfish.policy_values.total_v(s0) << ", loss "
              << selfish.loss[s0] << "\n";
    return 0;
  } catch (const qdecomp::InputError& e) {
    std::cerr << "consumer: " << e.what() << "\n";
    return 2;
  }
}

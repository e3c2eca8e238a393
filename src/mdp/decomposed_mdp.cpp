#include "qdecomp/mdp/decomposed_mdp.hpp"

namespace qdecomp {
template class DecomposedMdp<double>;
template class DecomposedMdp<Rational>;
template class DecomposedMdpBuilder<double>;
template class DecomposedMdpBuilder<Rational>;
template DecomposedMdp<double> DecomposedMdp<Rational>::convert<double>() const;
template DecomposedMdp<Rational> DecomposedMdp<double>::convert<Rational>() const;
template DecomposedMdp<Rational> DecomposedMdp<Rational>::convert<Rational>() const;
template DecomposedMdp<double> DecomposedMdp<double>::convert<double>() const;
}  // namespace qdecomp

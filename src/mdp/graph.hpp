#pragma once
/// \file
/// Graph analysis of termination (needed when gamma = 1), exact on the support of P.
///
/// A policy is *proper* when termination is reached with probability 1 from every state.
/// In a finite chain this holds at s iff every state reachable from s can reach a terminal
/// state, so the improper states are those that can reach a state that cannot terminate.
#include <vector>

#include "mdp/decomposed_mdp.hpp"
#include "mdp/policy.hpp"

namespace qdecomp {

/// States from which termination under `policy` has probability < 1 (sorted; empty: proper).
template <class Scalar>
std::vector<int> improper_states(const DecomposedMdp<Scalar>& mdp, const Policy<Scalar>& policy);

/// States from which *some* deterministic policy avoids termination with positive
/// probability forever: the greatest set C of non-terminal states in which every state has an
/// action whose successors all lie in C. Empty iff every policy is proper.
template <class Scalar>
std::vector<int> states_with_improper_policy(const DecomposedMdp<Scalar>& mdp);

/// gamma = 1 with rewards r_w = sum_j w_j r_j <= 0 everywhere (a "negative" model): the
/// greatest set Z of non-terminal states in which every state has an action that earns exactly
/// 0 on every outcome and whose successors all lie in Z or are terminal. Staying in Z (or
/// terminating) earns 0, the most any policy can, so V*(s) = 0 exactly on Z.
template <class Scalar>
std::vector<int> zero_reward_closed_states(const DecomposedMdp<Scalar>& mdp,
                                           const std::vector<Scalar>& w);

/// A proper deterministic policy on the states from which one exists (almost-sure
/// reachability of the terminal set). `no_proper` receives the states from which every
/// policy is improper; at those the returned policy picks the first available action.
template <class Scalar>
std::vector<int> proper_policy(const DecomposedMdp<Scalar>& mdp, std::vector<int>* no_proper);

}  // namespace qdecomp

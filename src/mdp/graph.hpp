#pragma once
/// \file
/// Graph analysis of termination (needed when gamma = 1), exact on the support of P.
///
/// A policy is *proper* when termination is reached with probability 1 from every state.
/// In a finite chain this holds at s iff every state reachable from s can reach a terminal
/// state, so the improper states are those that can reach a state that cannot terminate.
#include <cstdint>
#include <vector>

#include "qdecomp/mdp/decomposed_mdp.hpp"
#include "qdecomp/mdp/policy.hpp"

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

/// An end component: a set of non-terminal states and, for each, a non-empty set of actions
/// whose every outcome stays in the set, strongly connected under those actions. A policy
/// choosing only these actions never leaves the set and (randomising over them) visits every
/// state and action of it infinitely often.
struct EndComponent {
  std::vector<int> states;                ///< sorted
  std::vector<std::vector<int>> actions;  ///< actions[i]: the internal actions of states[i], sorted
};

/// The maximal end components of the whole model (every available pair allowed): every
/// recurrent class of every stationary policy lies in one, using its internal actions.
template <class Scalar>
std::vector<EndComponent> maximal_end_components(const DecomposedMdp<Scalar>& mdp);

/// The strongly connected components of the graph s -> s' (P(s'|s,a) > 0 for some available
/// a), non-terminal states only, listed in reverse topological order: every successor of a
/// state of components[i] lies in components[i] itself, in an earlier component or in the
/// terminal set. So value iteration may solve them one by one in this order, each from the
/// final values of those before it (topological value iteration). Each component's states
/// are sorted.
template <class Scalar>
std::vector<std::vector<int>> topological_components(const DecomposedMdp<Scalar>& mdp);

/// gamma = 1: whether every outcome of pair p earns exactly 0 in every component j with
/// w_j != 0 (so r_w = 0 whatever the other components' signs: components that cancel are not
/// treated as zero, which is the safe side: such a cycle stays a cycle).
template <class Scalar>
bool zero_reward_pair(const DecomposedMdp<Scalar>& mdp, std::int64_t p,
                      const std::vector<Scalar>& w);

/// The zero-reward end components of column w: the maximal end components of the sub-MDP of
/// the pairs with zero_reward_pair (classic refinement: strongly connected components of the
/// allowed graph, drop every allowed action with a successor outside its state's component,
/// repeat until nothing changes; pairs with a terminal successor never belong to one). Sorted
/// by first state. Inside one, every policy can stay forever earning 0, or walk to any of its
/// states at zero reward with probability 1.
template <class Scalar>
std::vector<EndComponent> zero_reward_end_components(const DecomposedMdp<Scalar>& mdp,
                                                     const std::vector<Scalar>& w);

/// gamma = 1: the states where the optimal total reward of column w is +infinity because some
/// policy reaches, with positive probability, an end component of pairs whose every outcome
/// earns r_w >= 0 with at least one outcome earning r_w > 0 (staying there, visiting that
/// outcome infinitely often, earns +infinity). Sorted; empty if there is none. (Only this
/// sufficient condition is decided: a cycle of mixed signs with a positive mean is not found.)
template <class Scalar>
std::vector<int> positive_cycle_states(const DecomposedMdp<Scalar>& mdp,
                                       const std::vector<Scalar>& w);

/// A proper deterministic policy on the states from which one exists (almost-sure
/// reachability of the terminal set). `no_proper` receives the states from which every
/// policy is improper; at those the returned policy picks the first available action.
/// With `allowed` (per state, sorted available actions), only those actions are used: the
/// result chooses from allowed[s] everywhere (allowed[s].front() where no proper choice exists).
/// At the states where a proper choice exists it takes, in the layers of distance to
/// termination, the lowest-index allowed action whose support stays inside those states and
/// that reaches a lower layer with positive probability.
template <class Scalar>
std::vector<int> proper_policy(const DecomposedMdp<Scalar>& mdp, std::vector<int>* no_proper,
                               const std::vector<std::vector<int>>* allowed = nullptr);

}  // namespace qdecomp

#pragma once
/// \file
/// The racetrack world's raw outcomes as a learners' Simulator (worlds/racetrack.hpp gives
/// the world, learn/simulator.hpp the sampling rule).
#include "qdecomp/learn/simulator.hpp"
#include "qdecomp/worlds/racetrack.hpp"

namespace qdecomp::learn {

/// The learners' simulator of a world (src/learn/simulator.hpp), built from THE enumeration
/// without merging: every raw outcome of every (s, a) is its own entry, in RacetrackNoise
/// order, with the thresholds of RacetrackSimulator (so one draw picks the same raw outcome
/// in both) and the raw rewards: progress the nearest double of the exact value, collision
/// exactly 0 or the nearest double of collision_reward. A sampled episode's collision count is
/// therefore an integer, as in the paper; the law of next states and every expected reward
/// are those of racetrack_mdp_double (which merges the same outcomes). For the default track
/// about 24M entries (~1 GB).
Simulator<double> racetrack_learning_simulator(const RacetrackWorld& world);

}  // namespace qdecomp::learn

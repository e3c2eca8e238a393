// The racetrack's learning simulator (learn/racetrack_simulator.hpp).
#include "qdecomp/learn/racetrack_simulator.hpp"

#include <array>
#include <cstdint>
#include <unordered_map>

#include "qdecomp/mdp/rational.hpp"

namespace qdecomp::learn {

Simulator<double> racetrack_learning_simulator(const RacetrackWorld& world) {
  const int S = world.num_states(), N = world.num_nonterminal_states();
  const RacetrackSimulator sampler(world);  // its thresholds: one definition
  SimulatorRows<double> rows;
  rows.num_states = S;
  rows.num_actions = kRacetrackActions;
  rows.num_components = 2;
  rows.gamma = 1.0;
  rows.terminal.assign(S, 0);
  rows.terminal[world.finish_state()] = 1;
  rows.terminal[world.finish_collision_state()] = 1;
  rows.row_offset.assign(static_cast<std::size_t>(S) * kRacetrackActions + 1, 0);
  const std::size_t reserve = static_cast<std::size_t>(N) * (8 * 6 + 1);
  rows.threshold.reserve(reserve);
  rows.next.reserve(reserve);
  rows.reward.reserve(2 * reserve);
  std::unordered_map<std::int64_t, double> progress_cache;
  const double collision = to_double_nearest(world.options().collision_reward);
  std::array<RacetrackRawOutcome, kRacetrackNoiseClasses> raw;
  std::int64_t count = 0;
  for (int s = 0; s < N; ++s) {
    const RacetrackState st = world.decode(s);
    for (int a = 0; a < kRacetrackActions; ++a) {
      const int n = world.raw_outcomes(st, a, raw);
      for (int i = 0; i < n; ++i) {
        const RacetrackStep& step = raw[i].step;
        const std::int64_t key = step.shaping_quanta * 2 + (step.lap_completed ? 1 : 0);
        auto it = progress_cache.find(key);
        if (it == progress_cache.end())
          it = progress_cache.emplace(key, sampler.progress_double(step)).first;
        rows.threshold.push_back(sampler.thresholds(a)[raw[i].noise_entry]);
        rows.next.push_back(raw[i].next_state);
        rows.reward.push_back(it->second);
        rows.reward.push_back(step.collision ? collision : 0.0);
        ++count;
      }
      rows.row_offset[static_cast<std::size_t>(s) * kRacetrackActions + a + 1] = count;
    }
  }
  for (std::size_t p = static_cast<std::size_t>(N) * kRacetrackActions + 1;
       p < rows.row_offset.size(); ++p)
    rows.row_offset[p] = count;  // terminal states: empty rows
  return Simulator<double>(rows);
}

}  // namespace qdecomp::learn

// What strategy an agent follows, measured on recorded evaluation meta-episodes: the numbers
// that tell the paper's strategies apart beyond the return (logged at every evaluation).
//
//   Treasure Mountain: does it climb to the top (where the treasure is revealed) before it
//     finds the treasure, and how many steps until it first finds it;
//   Multi-Stage GridWorld: which of the goals G1, G2, G3 it reaches;
//   Sparse 2D Navigation: does it find the goal in the first episode (and in each later one).
#pragma once

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "hyperx/env/multi_stage_gridworld.hpp"
#include "hyperx/env/point_robot.hpp"
#include "hyperx/env/treasure_mountain.hpp"
#include "hyperx/train/report.hpp"

namespace hyperx::train {

/// A record holds the first observation and one per step (one more than its rewards), and an
/// episode number per step; anything else is an error naming the record.
inline void check_record(const EpisodeRecord& r, std::size_t index) {
  detail::require(
      r.observations.cols() == Index(r.rewards.size()) + 1 && r.episode.size() == r.rewards.size(),
      "strategy metrics: record ", index, " has ", r.observations.cols(), " observations and ",
      r.episode.size(), " episode numbers for ", r.rewards.size(),
      " rewards; expected one observation more than rewards and "
      "one episode number per reward");
}

/// climbed_first: share of meta-episodes that stand on the top (within hint_radius of the
/// origin, where the observation reveals the treasure) before first finding the treasure (or
/// without finding it); climbed: share that reach the top at all; found: share that find the
/// treasure; steps_to_treasure: mean steps until the treasure is first found, over those that
/// find it (NaN if none does).
inline StrategyMetrics strategy_metrics(const env::TreasureMountain& e, const EvalReport& rep) {
  double climbed_first = 0, climbed = 0, found = 0, steps = 0;
  for (std::size_t i = 0; i < rep.records.size(); ++i) {
    const EpisodeRecord& r = rep.records[i];
    check_record(r, i);
    Index top = -1, treasure = -1;
    for (std::size_t t = 0; t < r.rewards.size(); ++t) {
      const auto pos = r.observations.col(Index(t) + 1).head(2);
      if (top < 0 && pos.norm() < env::TreasureMountain::hint_radius) top = Index(t);
      if (treasure < 0 && r.rewards[t] >= e.options().treasure_reward) treasure = Index(t);
    }
    climbed += top >= 0;
    climbed_first += top >= 0 && (treasure < 0 || top < treasure);
    if (treasure >= 0) {
      found += 1;
      steps += double(treasure + 1);
    }
  }
  const double n = double(rep.records.size());
  if (n == 0) return {};
  return {{"climbed_first", climbed_first / n},
          {"climbed", climbed / n},
          {"found", found / n},
          {"steps_to_treasure", found > 0 ? steps / found : std::nan("")}};
}

/// reached_g1, reached_g2, reached_g3: share of meta-episodes whose agent reaches each goal
/// (in order: a goal pays, and so counts, only after the previous one).
inline StrategyMetrics strategy_metrics(const env::MultiStageGridWorld&, const EvalReport& rep) {
  double g[3] = {0, 0, 0};
  for (const EpisodeRecord& r : rep.records) {
    bool hit[3] = {false, false, false};
    for (double x : r.rewards) {
      hit[0] = hit[0] || x == 1.0;
      hit[1] = hit[1] || x == 10.0;
      hit[2] = hit[2] || x == 100.0;
    }
    for (int k = 0; k < 3; ++k) g[k] += hit[k];
  }
  const double n = double(rep.records.size());
  if (n == 0) return {};
  return {{"reached_g1", g[0] / n}, {"reached_g2", g[1] / n}, {"reached_g3", g[2] / n}};
}

/// found_ep<k>: share of meta-episodes whose agent enters the goal circle in episode k.
inline StrategyMetrics strategy_metrics(const env::PointRobot& e, const EvalReport& rep) {
  Index episodes = 0;
  for (const EpisodeRecord& r : rep.records)
    for (Index k : r.episode) episodes = std::max(episodes, k + 1);
  std::vector<double> found(static_cast<std::size_t>(episodes), 0.0);
  for (std::size_t i = 0; i < rep.records.size(); ++i) {
    const EpisodeRecord& r = rep.records[i];
    check_record(r, i);
    std::vector<bool> hit(static_cast<std::size_t>(episodes), false);
    for (std::size_t t = 0; t < r.rewards.size(); ++t) {
      const auto pos = r.observations.col(Index(t) + 1).head(2);
      if ((pos - r.task).norm() <= e.options().goal_radius) hit[std::size_t(r.episode[t])] = true;
    }
    for (std::size_t k = 0; k < hit.size(); ++k) found[k] += hit[k];
  }
  StrategyMetrics out;
  for (std::size_t k = 0; k < found.size(); ++k)
    out.emplace_back("found_ep" + std::to_string(k + 1), found[k] / double(rep.records.size()));
  return out;
}

/// The strategy metrics of `env` if it defines any (an overload of strategy_metrics), else none.
template <class Env>
StrategyMetrics strategy_of(const Env& env, const EvalReport& rep) {
  if constexpr (requires { strategy_metrics(env, rep); })
    return strategy_metrics(env, rep);
  else
    return {};
}

}  // namespace hyperx::train

// Strategy metrics of Sparse HalfCheetahDir (logged at every evaluation; see train/strategy.hpp):
// does the agent leave the zone |x| < 5 on the side of its task, and does it first try the
// other side (the systematic exploration of the paper's Fig. 9, or the suboptimal return into
// the zone of Fig. 9C).
#pragma once

#include <cmath>

#include "hyperx/env/half_cheetah_dir.hpp"
#include "hyperx/train/report.hpp"

namespace hyperx::train {

/// Over the recorded meta-episodes, with d the task's direction and x the torso's position:
/// reached_goal_side, the share that reach d x >= sparse_dist (where the velocity pays);
/// wrong_side_first, the share that reach x d <= -sparse_dist before that (or without it);
/// final_dx, the mean of d x at the last step.
inline StrategyMetrics strategy_metrics(const env::HalfCheetahDir& e, const EvalReport& rep) {
  const double zone = e.options().sparse_dist;
  double goal_side = 0, wrong_first = 0, final_dx = 0;
  for (const EpisodeRecord& r : rep.records) {
    const double d = r.task(0);
    Index right = -1, wrong = -1;
    for (Index t = 1; t < r.observations.cols(); ++t) {
      const double dx = d * r.observations(0, t);
      if (right < 0 && dx >= zone) right = t;
      if (wrong < 0 && dx <= -zone) wrong = t;
    }
    goal_side += right >= 0;
    wrong_first += wrong >= 0 && (right < 0 || wrong < right);
    final_dx += d * r.observations(0, r.observations.cols() - 1);
  }
  const double n = double(rep.records.size());
  if (n == 0) return {};
  return {{"reached_goal_side", goal_side / n},
          {"wrong_side_first", wrong_first / n},
          {"final_dx", final_dx / n}};
}

}  // namespace hyperx::train

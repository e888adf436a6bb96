// What a bonus sees of one rollout: T steps of N environments, time-major (column t N + i).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "hyperx/core/types.hpp"
#include "hyperx/vae/belief.hpp"

namespace hyperx::bonus {

/// One rollout batch. Step t is the transition (s_t, a_t, r_{t+1}, s_{t+1}); `beliefs` are the
/// beliefs b_{t+1} = (mean; logvar) after it, so the hyper-state of the step is
/// s+_{t+1} = (s_{t+1}, b_{t+1}); `done(t N + i)` marks where environment i's meta-episode ended.
template <class Scalar>
struct BonusBatch {
  Index num_envs = 0;
  Matrix<Scalar> prev_states;   ///< s_t
  Matrix<Scalar> actions;       ///< a_t
  Matrix<Scalar> rewards;       ///< r_{t+1}, 1 x TN
  Matrix<Scalar> next_states;   ///< s_{t+1}
  vae::Belief<Scalar> beliefs;  ///< b_{t+1}
  RowVector<double> done;       ///< 1 where the meta-episode ended with step t

  [[nodiscard]] Index size() const { return next_states.cols(); }
  /// The belief as one vector per column: [mean; logvar].
  [[nodiscard]] Matrix<Scalar> belief_vectors() const {
    Matrix<Scalar> b(beliefs.mean.rows() + beliefs.logvar.rows(), beliefs.mean.cols());
    b << beliefs.mean, beliefs.logvar;
    return b;
  }
};

/// A bonus per column, and its parts by name for logging.
template <class Scalar>
struct BonusValue {
  RowVector<Scalar> total;
  std::vector<std::pair<std::string, RowVector<Scalar>>> parts;
};

}  // namespace hyperx::bonus

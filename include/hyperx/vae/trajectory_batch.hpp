// A batch of zero-padded trajectories, the unit the encoder and the ELBO work on.
#pragma once

#include <vector>

#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::vae {

/// B trajectories of up to T transitions, time-major (column t * B + b holds step t of
/// trajectory b). Transition t of trajectory b is (s_t, a_t, r_{t+1}, s_{t+1}) =
/// (prev_obs, actions, rewards, next_obs) at that column; columns at t >= lengths[b] are
/// padding (zeros) and contribute nothing.
template <class Scalar>
struct TrajectoryBatch {
  Matrix<Scalar> prev_obs;      ///< S x TB
  Matrix<Scalar> next_obs;      ///< S x TB
  Matrix<Scalar> actions;       ///< A x TB
  Matrix<Scalar> rewards;       ///< 1 x TB
  Matrix<Scalar> tasks;         ///< task_dim x B (may be empty when no task decoder is used)
  std::vector<Index> task_ids;  ///< B ids (used by the Id task decoder)
  std::vector<Index> lengths;   ///< B lengths, each in [0, T]
  std::vector<Index> slots;     ///< where a buffer took the B trajectories from (else empty)

  [[nodiscard]] Index batch() const { return static_cast<Index>(lengths.size()); }
  [[nodiscard]] Index steps() const { return batch() > 0 ? rewards.cols() / batch() : 0; }
  [[nodiscard]] Index max_length() const {
    Index m = 0;
    for (Index l : lengths) m = std::max(m, l);
    return m;
  }
  /// Column of step t of trajectory b.
  [[nodiscard]] Index col(Index t, Index b) const { return t * batch() + b; }

  /// Throws hyperx::Error unless the shapes agree with each other and with the sizes given.
  void validate(Index state_dim, Index action_dim) const {
    const Index B = batch();
    detail::require(B > 0, "TrajectoryBatch: expected at least one trajectory (lengths is empty)");
    detail::require(rewards.rows() == 1 && rewards.cols() % B == 0,
                    "TrajectoryBatch: rewards: expected 1 x (T * ", B, "), got ", rewards.rows(),
                    "x", rewards.cols());
    const Index T = steps();
    detail::require_shape("TrajectoryBatch: prev_obs", prev_obs, state_dim, T * B);
    detail::require_shape("TrajectoryBatch: next_obs", next_obs, state_dim, T * B);
    detail::require_shape("TrajectoryBatch: actions", actions, action_dim, T * B);
    for (Index b = 0; b < B; ++b)
      detail::require(lengths[std::size_t(b)] >= 0 && lengths[std::size_t(b)] <= T,
                      "TrajectoryBatch: lengths[", b, "] = ", lengths[std::size_t(b)],
                      " is outside [0, ", T, "]");
  }
};

}  // namespace hyperx::vae

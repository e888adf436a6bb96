// What a bonus sees of one rollout: T steps of N environments, time-major (column t N + i).
#pragma once

#include <string>
#include <string_view>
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
    Matrix<Scalar> b;
    belief_vectors(b);
    return b;
  }
  /// The same into `b`, reusing its storage.
  void belief_vectors(Matrix<Scalar>& b) const {
    b.resize(beliefs.mean.rows() + beliefs.logvar.rows(), beliefs.mean.cols());
    b << beliefs.mean, beliefs.logvar;
  }
};

/// A bonus per column, and its parts by name for logging.
template <class Scalar>
struct BonusValue {
  RowVector<Scalar> total;
  std::vector<std::pair<std::string, RowVector<Scalar>>> parts;

  // -- filling a value in place (bonus::reward_into), reusing the storage of the last one ----
  std::size_t used = 0;                   ///< parts written so far
  std::vector<RowVector<Scalar>> sums{};  ///< running totals of nested bonus::Sum's
  std::size_t depth = 0;                  ///< sums in use

  /// Starts writing a new value: no part written yet.
  void restart() {
    used = 0;
    depth = 0;
  }
  /// Writes the next part.
  template <class X>
  void push_part(std::string_view name, const X& x) {
    if (used == parts.size()) parts.emplace_back();
    auto& p = parts[used++];
    if (p.first != name) p.first.assign(name);
    p.second = x;
  }
  /// Drops parts left over from a value with more of them.
  void finish() { parts.resize(used); }
};

}  // namespace hyperx::bonus

// 2D navigation to a goal on the upper unit semicircle (the reference "SparsePointEnv-v0";
// HyperX appendix B.2), with the dense reward -distance and the sparse reward inside a radius.
#pragma once

#include <cmath>
#include <numbers>

#include "hyperx/core/error.hpp"
#include "hyperx/env/environment.hpp"

namespace hyperx::env {

/// Dense point robot: reward = -||position - goal||.
class PointRobot {
 public:
  using Action = Vector<double>;
  /// Registered with max_episode_steps, so gym's TimeLimit marks the horizon end.
  static constexpr bool truncates_at_horizon = true;

  struct Options {
    Index max_episode_steps = 100;
    double goal_radius = 0.2;  ///< the sparse reward's radius (and the success radius)
  };
  static constexpr double step_size = 0.1;

  PointRobot() : PointRobot(Options{}) {}
  explicit PointRobot(Options options) : options_(options) {
    detail::require_positive("PointRobot: max_episode_steps", options.max_episode_steps);
    detail::require(options.goal_radius > 0, "PointRobot: goal_radius must be positive, got ",
                    options.goal_radius);
    set_task(Vector<double>::Unit(2, 0));
    reset();
  }

  [[nodiscard]] Box observation_space() const {
    return Box::cube(2, -std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::infinity());
  }
  [[nodiscard]] Box action_space() const { return Box::cube(2, -1.0, 1.0); }
  [[nodiscard]] Index max_episode_steps() const { return options_.max_episode_steps; }
  [[nodiscard]] Index task_dim() const { return 2; }
  [[nodiscard]] const Options& options() const { return options_; }

  /// A goal uniform on the upper half of the unit circle (angle in [0, pi)).
  Vector<double> sample_task(Rng& rng) const {
    const double angle = rng.uniform(0.0, std::numbers::pi);
    return Vector<double>{{std::cos(angle), std::sin(angle)}};
  }
  void set_task(const Vector<double>& task) {
    detail::require(task.size() == 2 && task.allFinite(),
                    "PointRobot::set_task: expected 2 finite numbers (the goal), got ", task.size(),
                    " values");
    goal_ = task;
  }
  [[nodiscard]] Vector<double> task() const { return goal_; }

  Vector<double> reset() {
    steps_ = 0;
    position_ = Vector<double>::Zero(2);
    return position_;
  }

  /// position += 0.1 * clip(action, -1, 1) (no walls). Reports both rewards in the info;
  /// returns the dense one. Success: within goal_radius of the goal.
  StepResult step(const Action& action) {
    detail::require(action.size() == 2, "PointRobot::step: expected a 2-d action, got ",
                    action.size());
    detail::require(action.allFinite(), "PointRobot::step: the action is not finite (",
                    action.transpose(), ")");
    position_ += step_size * action_space().clip(action);
    const double dense = -(position_ - goal_).norm();
    const double sparse = sparse_reward(dense);
    ++steps_;
    return {position_,
            dense,
            steps_ >= options_.max_episode_steps,
            {goal_, dense >= -options_.goal_radius, dense, sparse}};
  }

  [[nodiscard]] const Vector<double>& position() const { return position_; }

  /// Saves or restores the goal and the episode state; the options are the constructor's (see
  /// core/archive.hpp). SparsePointRobot has no state of its own and uses this one.
  template <class Archive>
  void serialize(Archive& ar) {
    ar("goal", goal_);
    ar("position", position_);
    ar("steps", steps_);
  }

 protected:
  /// 0 outside the goal radius; inside it 1 - distance (the reference's sparsify + 1).
  [[nodiscard]] double sparse_reward(double dense) const {
    return dense >= -options_.goal_radius ? 1.0 + dense : 0.0;
  }

 private:
  Options options_;
  Vector<double> goal_;
  Vector<double> position_;
  Index steps_ = 0;
};

/// Sparse point robot: the reward is 1 - distance within the goal radius and 0 elsewhere.
class SparsePointRobot : public PointRobot {
 public:
  using PointRobot::PointRobot;

  StepResult step(const Action& action) {
    StepResult result = PointRobot::step(action);
    result.reward = *result.info.sparse_reward;
    return result;
  }
};

}  // namespace hyperx::env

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
  /// A step is a few arithmetic operations: VecEnv steps the copies on one thread.
  static constexpr bool parallel_steps = false;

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
  void sample_task(Rng& rng, Vector<double>& task) const {
    const double angle = rng.uniform(0.0, std::numbers::pi);
    task.resize(2);
    task << std::cos(angle), std::sin(angle);
  }
  Vector<double> sample_task(Rng& rng) const { return sampled_task(*this, rng); }
  void set_task(const Vector<double>& task) {
    detail::require(task.size() == 2 && task.allFinite(),
                    "PointRobot::set_task: expected 2 finite numbers (the goal), got ", task.size(),
                    " values");
    goal_ = task;
  }
  [[nodiscard]] const Vector<double>& task() const { return goal_; }

  void reset(Vector<double>& observation) {
    steps_ = 0;
    position_.setZero(2);
    observation = position_;
  }
  Vector<double> reset() { return first_observation(*this); }

  /// position += 0.1 * clip(action, -1, 1) (no walls). Reports both rewards in the info;
  /// returns the dense one. Success: within goal_radius of the goal.
  void step(const Action& action, StepResult& out) {
    detail::require(action.size() == 2, "PointRobot::step: expected a 2-d action, got ",
                    action.size());
    detail::require(action.allFinite(), "PointRobot::step: the action is not finite (",
                    action.transpose(), ")");
    // clip(action, -1, 1), the action space's clip written out so that nothing allocates.
    position_ += step_size * action.cwiseMax(-1.0).cwiseMin(1.0);
    const double dense = -(position_ - goal_).norm();
    ++steps_;
    out.observation = position_;
    out.reward = dense;
    out.done = steps_ >= options_.max_episode_steps;
    out.info.task = goal_;
    out.info.success = dense >= -options_.goal_radius;
    out.info.dense_reward = dense;
    out.info.sparse_reward = sparse_reward(dense);
  }
  StepResult step(const Action& action) { return step_result(*this, action); }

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

  void step(const Action& action, StepResult& out) {
    PointRobot::step(action, out);
    out.reward = *out.info.sparse_reward;
  }
  StepResult step(const Action& action) { return step_result(*this, action); }
};

}  // namespace hyperx::env

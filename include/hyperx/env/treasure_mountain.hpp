// Treasure Mountain (HyperX paper, Sec. 5.1 and appendix C.1.1; the reference "TreasureHunt-v0").
//
// A treasure lies somewhere on the unit circle; a mountain of radius 0.5 stands at the origin.
// Walking the circle finds the treasure eventually (the inferior strategy); climbing the
// mountain costs reward but reveals the treasure's position from the top (the superior one).
#pragma once

#include <cmath>
#include <numbers>

#include "hyperx/core/error.hpp"
#include "hyperx/env/environment.hpp"

namespace hyperx::env {

class TreasureMountain {
 public:
  using Action = Vector<double>;
  /// The registration uses its own step counter, not gym's TimeLimit: no bad transitions.
  static constexpr bool truncates_at_horizon = false;
  /// A step is a few arithmetic operations: VecEnv steps the copies on one thread.
  static constexpr bool parallel_steps = false;

  struct Options {
    Index max_episode_steps = 100;
    double mountain_height = 1.0;  ///< slope of the mountain penalty
    double treasure_reward = 10.0;
    double timestep_penalty = -5.0;
  };

  static constexpr double mountain_radius = 0.5;
  static constexpr double goal_radius = 1.0;      ///< treasures lie on this circle
  static constexpr double treasure_radius = 0.1;  ///< the treasure is found within this distance
  static constexpr double hint_radius = 0.1;      ///< the top, where the treasure is revealed
  static constexpr double step_size = 0.1;
  static constexpr double arena = 1.5;  ///< positions are clipped to [-1.5, 1.5]^2

  TreasureMountain() : TreasureMountain(Options{}) {}
  explicit TreasureMountain(Options options) : options_(options) {
    detail::require_positive("TreasureMountain: max_episode_steps", options.max_episode_steps);
    set_task(Vector<double>::Unit(2, 0));
    reset();
  }

  [[nodiscard]] Box observation_space() const {
    return Box::cube(4, -std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::infinity());
  }
  [[nodiscard]] Box action_space() const { return Box::cube(2, -1.0, 1.0); }
  [[nodiscard]] Index max_episode_steps() const { return options_.max_episode_steps; }
  [[nodiscard]] Index task_dim() const { return 2; }
  [[nodiscard]] const Options& options() const { return options_; }

  /// A treasure position uniform on the unit circle.
  void sample_task(Rng& rng, Vector<double>& task) const {
    const double angle = rng.uniform(0.0, 2 * std::numbers::pi);
    task.resize(2);
    task << goal_radius * std::cos(angle), goal_radius * std::sin(angle);
  }
  Vector<double> sample_task(Rng& rng) const { return sampled_task(*this, rng); }
  void set_task(const Vector<double>& task) {
    detail::require(task.size() == 2 && task.allFinite(),
                    "TreasureMountain::set_task: expected 2 finite numbers (the treasure "
                    "position), got ",
                    task.size(), " values");
    treasure_ = task;
  }
  [[nodiscard]] const Vector<double>& task() const { return treasure_; }

  /// Start at (0, -1), below the mountain, on the treasure circle.
  void reset(Vector<double>& observation) {
    steps_ = 0;
    position_.resize(2);
    position_ << 0.0, -1.0;
    observe(observation);
  }
  Vector<double> reset() { return first_observation(*this); }

  /// Moves by 0.1 * clip(action, -1, 1), clipped to [-1.5, 1.5]^2. Reward, with d the
  /// distance to the origin: on the mountain (d <= 0.5) height * (d - 0.5) + penalty
  /// (-5.5 + d by default); else at the treasure (within 0.1) +10; else penalty * max(1, d).
  void step(const Action& action, StepResult& out) {
    detail::require(action.size() == 2, "TreasureMountain::step: expected a 2-d action, got ",
                    action.size());
    detail::require(action.allFinite(), "TreasureMountain::step: the action is not finite (",
                    action.transpose(), ")");
    // clip(action, -1, 1) is the action space's clip, written out so that nothing allocates.
    position_ = (position_ + step_size * action.cwiseMax(-1.0).cwiseMin(1.0))
                    .cwiseMax(-arena)
                    .cwiseMin(arena);
    const double d = position_.norm();
    const double to_treasure = (treasure_ - position_).norm();
    double reward;
    bool found = false;
    if (d <= mountain_radius) {
      reward = options_.mountain_height * (d - mountain_radius) + options_.timestep_penalty;
    } else if (to_treasure <= treasure_radius) {
      reward = options_.treasure_reward;
      found = true;
    } else {
      reward = options_.timestep_penalty * std::max(1.0, d);
    }
    ++steps_;
    observe(out.observation);
    out.reward = reward;
    out.done = steps_ >= options_.max_episode_steps;
    out.info.task = treasure_;
    out.info.success = found;
    out.info.dense_reward.reset();
    out.info.sparse_reward.reset();
  }
  StepResult step(const Action& action) { return step_result(*this, action); }

  [[nodiscard]] const Vector<double>& position() const { return position_; }

  /// Saves or restores the task and the episode state; the options are the constructor's (see
  /// core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("treasure", treasure_);
    ar("position", position_);
    ar("steps", steps_);
  }

 private:
  /// (x, y, hx, hy): the hint (hx, hy) is the treasure position while the agent stands within
  /// 0.1 of the mountain top (strictly), and zeros elsewhere.
  void observe(Vector<double>& obs) const {
    obs.setZero(4);
    obs.head(2) = position_;
    if (position_.norm() < hint_radius) obs.tail(2) = treasure_;
  }

  Options options_;
  Vector<double> treasure_;
  Vector<double> position_;
  Index steps_ = 0;
};

}  // namespace hyperx::env

// What the MuJoCo tasks share (gym's MujocoEnv): the simulation, the episode's step count and
// horizon, the reset noise and its own random stream, and the checks on every action.
#pragma once

#include <cstdint>
#include <limits>
#include <string>

#include "hyperx/env/environment.hpp"
#include "hyperx/env/mujoco/simulation.hpp"

namespace hyperx::env::mujoco {

/// The options every MuJoCo task has (gym's defaults for HalfCheetah and Ant).
struct EpisodeOptions {
  Index max_episode_steps = 200;   ///< H, gym's TimeLimit of the registration
  int frame_skip = 5;              ///< physics steps per environment step (dt = 5 x 0.01 s)
  double reset_noise_scale = 0.1;  ///< qpos0 + U(-s, s), qvel = s N(0, 1)

  void validate(const char* who) const {
    detail::require_positive((std::string(who) + ": max_episode_steps").c_str(), max_episode_steps);
    detail::require(frame_skip > 0, who, ": frame_skip must be positive, got ", frame_skip);
    detail::require(reset_noise_scale >= 0 && std::isfinite(reset_noise_scale), who,
                    ": reset_noise_scale must be finite and >= 0, got ", reset_noise_scale);
  }
};

/// The base of a MuJoCo task, named in its errors.
class MujocoEnv {
 public:
  using Action = Vector<double>;
  /// gym's TimeLimit ends every episode at H: a truncation, not a terminal state.
  static constexpr bool truncates_at_horizon = true;

  [[nodiscard]] Index max_episode_steps() const { return options_.max_episode_steps; }
  [[nodiscard]] Box action_space() const { return Box::cube(sim_.nu(), -1.0, 1.0); }
  /// The duration of one environment step, frame_skip x timestep (0.05 s for both tasks).
  [[nodiscard]] double dt() const { return sim_.dt(options_.frame_skip); }
  [[nodiscard]] const Simulation& simulation() const { return sim_; }
  [[nodiscard]] Index steps() const { return steps_; }

  /// Seeds the reset noise. VecEnv gives every copy its own seed (one stream per environment);
  /// without it all copies of a prototype would start from the same perturbed state.
  void seed(std::uint64_t s) { noise_ = Rng(s); }

  /// Overrides the state (gym's set_state), e.g. to script a test; the episode goes on.
  void set_state(const Vector<double>& qpos, const Vector<double>& qvel) {
    sim_.set_state(qpos, qvel);
  }

 protected:
  MujocoEnv(const char* xml, const std::string& name, EpisodeOptions options)
      : name_(name), options_(options), sim_(Model(xml, name)) {
    options.validate(name.c_str());
  }

  /// A new episode from a perturbed initial state.
  void reset_simulation() {
    steps_ = 0;
    sim_.reset_with_noise(noise_, options_.reset_noise_scale);
  }

  /// Checks the action (size, finite), writes it to the controls and runs frame_skip physics
  /// steps; returns whether the episode reached its horizon. Out-of-range entries are clamped
  /// to [-1, 1] by the simulator; the control cost is the caller's, on the action as given.
  bool simulate(const Action& action) {
    detail::require(action.size() == sim_.nu(), name_, "::step: expected an action of ", sim_.nu(),
                    " values, got ", action.size());
    detail::require(action.allFinite(), name_, "::step: the action is not finite (",
                    action.transpose(), ")");
    sim_.step(action, options_.frame_skip, name_, steps_ + 1);
    ++steps_;
    return steps_ >= options_.max_episode_steps;
  }

  /// The control cost c * sum(a^2) on the unclipped action, as the reference computes it; an
  /// action so large that the cost is not finite is refused.
  [[nodiscard]] double control_cost(const Action& action, double c) const {
    const double cost = c * action.squaredNorm();
    detail::require(std::isfinite(cost), name_, "::step: the control cost of the action (",
                    action.transpose(), ") is not finite");
    return cost;
  }

  template <class Archive>
  void serialize_episode(Archive& ar) {
    ar("simulation", sim_);
    ar("steps", steps_);
    ar("noise", noise_);
  }

  [[nodiscard]] static Box unbounded(Index n) {
    return Box::cube(n, -std::numeric_limits<double>::infinity(),
                     std::numeric_limits<double>::infinity());
  }

  std::string name_;
  EpisodeOptions options_;
  Simulation sim_;
  Rng noise_{0};
  Index steps_ = 0;
};

}  // namespace hyperx::env::mujoco

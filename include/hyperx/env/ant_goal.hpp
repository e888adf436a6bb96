// AntGoal (Rakelly et al. 2019) and its sparse form (HyperX appendix C.3; the authors'
// "AntGoal-v0" and "AntGoalSparse-v0"): walk the ant's torso to a goal drawn uniformly from
// the disc of radius 3. In the sparse form the goal pays only within goal_radius of it.
#pragma once

#include <cmath>
#include <numbers>

#include "hyperx/env/mujoco/models.hpp"
#include "hyperx/env/mujoco/mujoco_env.hpp"

namespace hyperx::env {

/// The dense task: reward -||torso_xy - goal||_1 - 0.1 sum(a^2) - contact cost, the contact
/// cost 0.5e-3 * sum(clip(cfrc_ext, -1, 1)^2). Observation (116): torso position (3), qpos
/// (15: free joint position and quaternion, 8 hinges), qvel (14), clip(cfrc_ext, -1, 1) of
/// the 14 bodies (84, world first, rotational part first). The external forces are computed
/// after every step (mj_rnePostConstraint): MuJoCo >= 2.0 otherwise leaves them zero, and with
/// them 84 of the 116 entries and the contact cost. Action (8): hip_4, ankle_4, hip_1,
/// ankle_1, hip_2, ankle_2, hip_3, ankle_3 torques in [-1, 1].
class AntGoal : public mujoco::MujocoEnv {
 public:
  struct Options {
    mujoco::EpisodeOptions episode{};
    double task_radius = 3.0;   ///< goals are uniform on the disc of this radius
    double goal_radius = 0.75;  ///< the sparse form pays within this distance (seed text: 1)
  };
  static constexpr Index observation_size = 116;
  static constexpr double contact_cost_weight = 0.5e-3;

  AntGoal() : AntGoal(Options{}) {}
  explicit AntGoal(Options options) : AntGoal(options, "AntGoal") {}

  [[nodiscard]] Box observation_space() const { return unbounded(observation_size); }
  [[nodiscard]] Index task_dim() const { return 2; }
  [[nodiscard]] const Options& options() const { return options_; }

  /// Uniform on the disc: angle 2 pi U, radius R sqrt(U).
  void sample_task(Rng& rng, Vector<double>& task) const {
    const double angle = 2 * std::numbers::pi * rng.uniform();
    const double radius = options_.task_radius * std::sqrt(rng.uniform());
    task.resize(2);
    task << radius * std::cos(angle), radius * std::sin(angle);
  }
  Vector<double> sample_task(Rng& rng) const { return sampled_task(*this, rng); }
  void set_task(const Vector<double>& task) {
    detail::require(task.size() == 2 && task.allFinite(),
                    "AntGoal::set_task: expected 2 finite numbers (the goal), got ",
                    task.transpose());
    goal_ = task;
  }
  [[nodiscard]] const Vector<double>& task() const { return goal_; }

  void reset(Vector<double>& observation) {
    reset_simulation();
    sim_.compute_contact_forces();
    observe(observation);
  }
  Vector<double> reset() { return first_observation(*this); }

  /// Both rewards are in the info, and success (within goal_radius); the dense one is
  /// returned.
  void step(const Action& action, StepResult& out) {
    const bool done = simulate(action);
    sim_.compute_contact_forces();
    // The observation holds the clipped forces (its last 84 entries): the contact cost reads
    // them there.
    observe(out.observation);
    const double contact =
        contact_cost_weight * out.observation.tail(sim_.external_forces().size()).squaredNorm();
    const auto xy = sim_.body_position(torso_).head(2);
    const double dense = -(xy - goal_).lpNorm<1>() - control_cost(action, 0.1) - contact;
    const double distance = (xy - goal_).norm();
    const bool success = distance <= options_.goal_radius;
    // Outside the goal's radius the reference pays the lowest goal reward, -goal_radius.
    out.reward = dense;
    out.done = done;
    out.info.task = goal_;
    out.info.success = success;
    out.info.dense_reward = dense;
    out.info.sparse_reward =
        (success ? 1.0 - distance : -options_.goal_radius) - control_cost(action, 0.01) - contact;
  }
  StepResult step(const Action& action) { return step_result(*this, action); }

  /// The torso's (x, y) position (observation entries 0, 1).
  [[nodiscard]] Vector<double> torso_xy() const { return sim_.body_position(torso_).head(2); }
  /// sum(cfrc_ext^2) of the last step, before clipping (zero unless forces were computed).
  [[nodiscard]] double external_force_norm2() const { return sim_.external_forces().squaredNorm(); }

  /// Saves or restores the goal and the episode (see core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("goal", goal_);
    serialize_episode(ar);
    if constexpr (!Archive::saving) sim_.compute_contact_forces();
  }

 protected:
  /// `name` names the task in its errors.
  AntGoal(Options options, const char* name)
      : MujocoEnv(mujoco_models::ant_xml, name, options.episode),
        options_(options),
        torso_(sim_.model().body("torso")) {
    detail::require(options.task_radius > 0 && std::isfinite(options.task_radius), name,
                    ": task_radius must be positive and finite, got ", options.task_radius);
    detail::require(options.goal_radius > 0 && std::isfinite(options.goal_radius), name,
                    ": goal_radius must be positive and finite, got ", options.goal_radius);
    set_task(Vector<double>::Zero(2));
    reset();
  }

 private:
  void observe(Vector<double>& o) const {
    o.resize(observation_size);
    o << sim_.body_position(torso_), sim_.qpos(), sim_.qvel(),
        sim_.external_forces().cwiseMax(-1.0).cwiseMin(1.0);
  }

  Options options_;
  int torso_;
  Vector<double> goal_;
};

/// The sparse task of the paper: the goal reward is 1 - distance within goal_radius (0.75,
/// the authors' code) and -goal_radius elsewhere; control cost 0.01 sum(a^2), the same
/// contact cost. Success (in the info): within goal_radius.
class SparseAntGoal : public AntGoal {
 public:
  SparseAntGoal() : SparseAntGoal(Options{}) {}
  explicit SparseAntGoal(Options options) : AntGoal(options, "SparseAntGoal") {}

  void step(const Action& action, StepResult& out) {
    AntGoal::step(action, out);
    out.reward = *out.info.sparse_reward;
  }
  StepResult step(const Action& action) { return step_result(*this, action); }
};

}  // namespace hyperx::env

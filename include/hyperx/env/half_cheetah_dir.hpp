// HalfCheetahDir (Finn et al. 2017) and its sparse form (HyperX appendix C.2; the authors'
// "HalfCheetahDir-v0" and "HalfCheetahDirSparse-v0"): run in the direction d in {-1, +1} of
// the task. In the sparse form, no velocity reward is paid while the torso is within 5 of
// the origin, and the exact belief over the two tasks is known (belief()).
#pragma once

#include <cmath>

#include "hyperx/env/mujoco/models.hpp"
#include "hyperx/env/mujoco/mujoco_env.hpp"

namespace hyperx::env {

/// The dense task: reward d * v_x - 0.05 * sum(a^2), v_x the velocity of the root's x slide
/// over one step. Observation (21): torso position (3), qpos (9: rootx, rootz, rooty, bthigh,
/// bshin, bfoot, fthigh, fshin, ffoot), qvel (9); the x position is in it twice (entries 0
/// and 3), as in the reference. Action (6): bthigh, bshin, bfoot, fthigh, fshin, ffoot
/// torques in [-1, 1].
class HalfCheetahDir : public mujoco::MujocoEnv {
 public:
  struct Options {
    mujoco::EpisodeOptions episode{};
    double sparse_dist = 5.0;  ///< the sparse form pays velocity only where |x| >= this
  };
  static constexpr Index observation_size = 21;
  static constexpr double ctrl_cost_weight = 0.05;  ///< 0.5 * 1e-1 in the reference

  HalfCheetahDir() : HalfCheetahDir(Options{}) {}
  explicit HalfCheetahDir(Options options) : HalfCheetahDir(options, "HalfCheetahDir") {}

  [[nodiscard]] Box observation_space() const { return unbounded(observation_size); }
  [[nodiscard]] Index task_dim() const { return 1; }
  [[nodiscard]] const Options& options() const { return options_; }

  /// d = -1 (run backwards) or +1 (forwards), each with probability 1/2.
  Vector<double> sample_task(Rng& rng) const {
    return Vector<double>::Constant(1, rng.uniform() < 0.5 ? -1.0 : 1.0);
  }
  void set_task(const Vector<double>& task) {
    detail::require(task.size() == 1 && (task(0) == -1.0 || task(0) == 1.0),
                    "HalfCheetahDir::set_task: expected one direction, -1 or +1, got ",
                    task.transpose());
    direction_ = task(0);
  }
  [[nodiscard]] Vector<double> task() const { return Vector<double>::Constant(1, direction_); }

  Vector<double> reset() {
    reset_simulation();
    return observation();
  }

  /// Both rewards are in the info; the dense one is returned.
  StepResult step(const Action& action) {
    const double x_before = sim_.d().qpos[0];
    const bool done = simulate(action);
    const double velocity = (sim_.d().qpos[0] - x_before) / dt();
    const double ctrl = control_cost(action, ctrl_cost_weight);
    const double dense = direction_ * velocity - ctrl;
    // The zone test reads the torso position the physics step left (the reference's
    // get_body_com after do_simulation), the velocity the root slide.
    const double sparse = std::abs(torso_x()) < options_.sparse_dist ? -ctrl : dense;
    return {observation(), dense, done, {task(), std::nullopt, dense, sparse}};
  }

  /// The torso's x position (observation entry 0).
  [[nodiscard]] double torso_x() const { return sim_.d().xpos[3 * torso_]; }

  /// Saves or restores the direction and the episode (see core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("direction", direction_);
    serialize_episode(ar);
  }

 protected:
  /// `name` names the task in its errors.
  HalfCheetahDir(Options options, const char* name)
      : MujocoEnv(mujoco_models::half_cheetah_xml, name, options.episode),
        options_(options),
        torso_(sim_.model().body("torso")) {
    detail::require(options.sparse_dist > 0 && std::isfinite(options.sparse_dist), name,
                    ": sparse_dist must be positive and finite, got ", options.sparse_dist);
    set_task(Vector<double>::Constant(1, 1.0));
    reset();
  }

 private:
  [[nodiscard]] Vector<double> observation() const {
    Vector<double> o(observation_size);
    o << sim_.body_position(torso_), sim_.qpos(), sim_.qvel();
    return o;
  }

  Options options_;
  int torso_;
  double direction_ = 1.0;
};

/// The sparse task of the paper: within |x| < sparse_dist only the control cost is paid.
/// belief() is the exact posterior [P(d = -1), P(d = +1)]: the prior [1/2, 1/2] until the
/// torso first reaches |x| >= sparse_dist (on either side), where the paid velocity reveals
/// d; one-hot on the true direction from then on, also across MDP episodes of the task.
class SparseHalfCheetahDir : public HalfCheetahDir {
 public:
  SparseHalfCheetahDir() : SparseHalfCheetahDir(Options{}) {}
  explicit SparseHalfCheetahDir(Options options)
      : HalfCheetahDir(options, "SparseHalfCheetahDir") {}

  void set_task(const Vector<double>& task) {
    HalfCheetahDir::set_task(task);
    revealed_ = false;
  }

  StepResult step(const Action& action) {
    StepResult r = HalfCheetahDir::step(action);
    r.reward = *r.info.sparse_reward;
    if (std::abs(torso_x()) >= options().sparse_dist) revealed_ = true;
    return r;
  }

  [[nodiscard]] Vector<double> belief() const {
    if (!revealed_) return Vector<double>::Constant(2, 0.5);
    return task()(0) < 0 ? Vector<double>{{1.0, 0.0}} : Vector<double>{{0.0, 1.0}};
  }
  [[nodiscard]] static constexpr Index belief_dim() { return 2; }

  template <class Archive>
  void serialize(Archive& ar) {
    HalfCheetahDir::serialize(ar);
    ar("revealed", revealed_);
  }

 private:
  bool revealed_ = false;
};

}  // namespace hyperx::env

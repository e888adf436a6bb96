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
  void sample_task(Rng& rng, Vector<double>& task) const {
    task.setConstant(1, rng.uniform() < 0.5 ? -1.0 : 1.0);
  }
  Vector<double> sample_task(Rng& rng) const { return sampled_task(*this, rng); }
  void set_task(const Vector<double>& task) {
    detail::require(task.size() == 1 && (task(0) == -1.0 || task(0) == 1.0),
                    "HalfCheetahDir::set_task: expected one direction, -1 or +1, got ",
                    task.transpose());
    task_ = task;
  }
  [[nodiscard]] const Vector<double>& task() const { return task_; }

  void reset(Vector<double>& observation) {
    reset_simulation();
    observe(observation);
  }
  Vector<double> reset() { return first_observation(*this); }

  /// Both rewards are in the info; the dense one is returned.
  void step(const Action& action, StepResult& out) {
    const double x_before = sim_.d().qpos[0];
    const bool done = simulate(action);
    const double velocity = (sim_.d().qpos[0] - x_before) / dt();
    const double ctrl = control_cost(action, ctrl_cost_weight);
    const double dense = task_(0) * velocity - ctrl;
    // The zone test reads the torso position the physics step left (the reference's
    // get_body_com after do_simulation), the velocity the root slide.
    observe(out.observation);
    out.reward = dense;
    out.done = done;
    out.info.task = task_;
    out.info.success.reset();
    out.info.dense_reward = dense;
    out.info.sparse_reward = std::abs(torso_x()) < options_.sparse_dist ? -ctrl : dense;
  }
  StepResult step(const Action& action) { return step_result(*this, action); }

  /// The torso's x position (observation entry 0).
  [[nodiscard]] double torso_x() const { return sim_.d().xpos[3 * torso_]; }

  /// Saves or restores the direction and the episode (see core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    double direction = task_(0);
    ar("direction", direction);
    if constexpr (!Archive::saving) set_task(Vector<double>::Constant(1, direction));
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
  void observe(Vector<double>& o) const {
    o.resize(observation_size);
    o << sim_.body_position(torso_), sim_.qpos(), sim_.qvel();
  }

  Options options_;
  int torso_;
  Vector<double> task_ = Vector<double>::Constant(1, 1.0);  ///< (d)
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
    reveal(false);
  }

  void step(const Action& action, StepResult& out) {
    HalfCheetahDir::step(action, out);
    out.reward = *out.info.sparse_reward;
    if (!revealed_ && std::abs(torso_x()) >= options().sparse_dist) reveal(true);
  }
  StepResult step(const Action& action) { return step_result(*this, action); }

  [[nodiscard]] const Vector<double>& belief() const { return belief_; }
  [[nodiscard]] static constexpr Index belief_dim() { return 2; }

  template <class Archive>
  void serialize(Archive& ar) {
    HalfCheetahDir::serialize(ar);
    bool revealed = revealed_;
    ar("revealed", revealed);
    if constexpr (!Archive::saving) reveal(revealed);
  }

 private:
  /// The belief follows whether d has been revealed: [1/2, 1/2] before, one-hot after.
  void reveal(bool revealed) {
    revealed_ = revealed;
    if (!revealed_)
      belief_ << 0.5, 0.5;
    else if (task()(0) < 0)
      belief_ << 1.0, 0.0;
    else
      belief_ << 0.0, 1.0;
  }

  bool revealed_ = false;
  Vector<double> belief_ = Vector<double>::Constant(2, 0.5);
};

}  // namespace hyperx::env

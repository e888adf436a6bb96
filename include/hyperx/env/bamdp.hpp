// The BAMDP wrapper: several MDP episodes in one task, the meta-episode VariBAD and HyperX
// optimise the return of.
#pragma once

#include <utility>

#include "hyperx/core/error.hpp"
#include "hyperx/env/environment.hpp"

namespace hyperx::env {

/// One step of the BAMDP.
struct BamdpStep {
  Vector<double> observation;  ///< what the step produced (with the done flag, if appended)
  double reward = 0;
  bool done = false;        ///< the meta-episode ended (after the k-th MDP episode)
  bool done_mdp = false;    ///< an MDP episode ended (the MDP was reset if !done)
  bool time_limit = false;  ///< the MDP episode was truncated by its time limit ("bad transition")
  StepInfo info;
  /// Whether an MDP episode ended inside the meta-episode (done_mdp && !done), and then the
  /// first observation of the next one.
  bool restarted = false;
  Vector<double> start_observation;
};

/// k = `episodes_per_task` MDP episodes of horizon H in the same task. The MDP is reset between
/// them (inside `step`, as the reference wrapper does) with the task kept; `done` is set only
/// after the k-th. With `add_done_flag` (the reference's choice whenever k > 1) the
/// observation gets one more entry: 1 on the step that ended an MDP episode, else 0, so the
/// agent can tell the episodes apart.
template <class E>
class Bamdp {
  static_assert(check_environment<E>());

 public:
  using Env = E;
  using Action = typename E::Action;

  explicit Bamdp(E env, Index episodes_per_task = 1)
      : Bamdp(std::move(env), episodes_per_task, episodes_per_task > 1) {}
  Bamdp(E env, Index episodes_per_task, bool add_done_flag)
      : env_(std::move(env)), episodes_per_task_(episodes_per_task), add_done_flag_(add_done_flag) {
    detail::require_positive("Bamdp: episodes_per_task", episodes_per_task);
    // Read once: a space is built (and allocated) on every call of observation_space().
    observation_dim_ = env_.observation_space().dim() + (add_done_flag_ ? 1 : 0);
  }

  [[nodiscard]] Index observation_dim() const { return observation_dim_; }
  [[nodiscard]] Index episodes_per_task() const { return episodes_per_task_; }
  [[nodiscard]] bool adds_done_flag() const { return add_done_flag_; }
  /// H+ = k * H steps per meta-episode.
  [[nodiscard]] Index horizon() const { return episodes_per_task_ * env_.max_episode_steps(); }
  [[nodiscard]] Index episode() const { return episode_; }
  [[nodiscard]] E& env() { return env_; }
  [[nodiscard]] const E& env() const { return env_; }

  /// Starts a meta-episode in a task drawn from the environment's task distribution and
  /// writes its first observation (reusing the storage of `observation` and of the task).
  void reset(Rng& rng, Vector<double>& observation) {
    sample_task_into(env_, rng, task_);
    reset(task_, observation);
  }
  Vector<double> reset(Rng& rng) {
    Vector<double> obs;
    reset(rng, obs);
    return obs;
  }

  /// Starts a meta-episode in the given task.
  void reset(const Vector<double>& task, Vector<double>& observation) {
    env_.set_task(task);
    episode_ = 0;
    reset_into(env_, raw_);
    with_flag(raw_, false, observation);
  }
  Vector<double> reset(const Vector<double>& task) {
    Vector<double> obs;
    reset(task, obs);
    return obs;
  }

  /// One step; `out` is overwritten (its storage reused).
  void step(const Action& action, BamdpStep& out) {
    step_into(env_, action, inner_);
    out.done_mdp = inner_.done;
    out.time_limit = inner_.done && E::truncates_at_horizon;
    out.reward = inner_.reward;
    out.info = inner_.info;
    with_flag(inner_.observation, inner_.done, out.observation);
    out.done = false;
    out.restarted = false;
    if (inner_.done) {
      ++episode_;
      out.done = episode_ == episodes_per_task_;
      if (!out.done) {
        out.restarted = true;
        reset_into(env_, raw_);
        with_flag(raw_, false, out.start_observation);
      }
    }
  }
  BamdpStep step(const Action& action) {
    BamdpStep out;
    step(action, out);
    return out;
  }

  /// Saves or restores the environment and the index of the current MDP episode (see
  /// core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("env", env_);
    ar("episode", episode_);
  }

 private:
  /// out = obs, with the done flag appended if the BAMDP adds one.
  void with_flag(const Vector<double>& obs, bool done_mdp, Vector<double>& out) const {
    out.resize(obs.size() + (add_done_flag_ ? 1 : 0));
    out.head(obs.size()) = obs;
    if (add_done_flag_) out(obs.size()) = done_mdp ? 1.0 : 0.0;
  }

  E env_;
  Index episodes_per_task_;
  bool add_done_flag_;
  Index observation_dim_ = 0;
  Index episode_ = 0;
  // Storage reused from step to step (not state: a copy or a checkpoint needs none of it).
  StepResult inner_;
  Vector<double> raw_, task_;
};

}  // namespace hyperx::env

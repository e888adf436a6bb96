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
  /// When an MDP episode ended inside the meta-episode: the first observation of the next one.
  std::optional<Vector<double>> start_observation;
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
  }

  [[nodiscard]] Index observation_dim() const {
    return env_.observation_space().dim() + (add_done_flag_ ? 1 : 0);
  }
  [[nodiscard]] Index episodes_per_task() const { return episodes_per_task_; }
  [[nodiscard]] bool adds_done_flag() const { return add_done_flag_; }
  /// H+ = k * H steps per meta-episode.
  [[nodiscard]] Index horizon() const { return episodes_per_task_ * env_.max_episode_steps(); }
  [[nodiscard]] Index episode() const { return episode_; }
  [[nodiscard]] E& env() { return env_; }
  [[nodiscard]] const E& env() const { return env_; }

  /// Starts a meta-episode in a task drawn from the environment's task distribution.
  Vector<double> reset(Rng& rng) { return reset(env_.sample_task(rng)); }

  /// Starts a meta-episode in the given task.
  Vector<double> reset(const Vector<double>& task) {
    env_.set_task(task);
    episode_ = 0;
    return with_flag(env_.reset(), false);
  }

  BamdpStep step(const Action& action) {
    StepResult r = env_.step(action);
    BamdpStep out;
    out.done_mdp = r.done;
    out.time_limit = r.done && E::truncates_at_horizon;
    out.reward = r.reward;
    out.info = std::move(r.info);
    out.observation = with_flag(std::move(r.observation), r.done);
    if (r.done) {
      ++episode_;
      out.done = episode_ == episodes_per_task_;
      if (!out.done) out.start_observation = with_flag(env_.reset(), false);
    }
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
  [[nodiscard]] Vector<double> with_flag(Vector<double> obs, bool done_mdp) const {
    if (!add_done_flag_) return obs;
    Vector<double> out(obs.size() + 1);
    out << obs, done_mdp ? 1.0 : 0.0;
    return out;
  }

  E env_;
  Index episodes_per_task_;
  bool add_done_flag_;
  Index episode_ = 0;
};

}  // namespace hyperx::env

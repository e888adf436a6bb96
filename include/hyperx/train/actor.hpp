// The trained policy, step by step, with its belief: what a program that deploys an agent
// drives its environment with. The belief is updated online exactly as in the agent's
// evaluation (b_{t+1} = q(m | tau_{:t+1}) from (a_t, s_{t+1}, r_{t+1})), so an Actor takes
// the actions Agent::evaluate takes in an evaluation of that one task, bit for bit.
//
//   hyperx::Actor actor(*agent);                 // deterministic actions
//   auto action = actor.reset(observation);      // a new task: the belief is the prior
//   while (...) {
//     env.step(action, step);                    // any environment of the agent's type
//     action = actor.act(step.observation, step.reward);
//   }
#pragma once

#include <cmath>
#include <cstdint>
#include <utility>

#include "hyperx/core/error.hpp"
#include "hyperx/core/rng.hpp"
#include "hyperx/env/bamdp.hpp"
#include "hyperx/rl/actor_critic.hpp"
#include "hyperx/train/concepts.hpp"
#include "hyperx/vae/belief.hpp"

namespace hyperx {

/// How an Actor chooses: the policy's most likely action (the default, as evaluations do) or a
/// sample from it, with its own seed.
struct ActorOptions {
  bool deterministic = true;
  std::uint64_t seed = 1;  ///< of the samples when !deterministic
};

/// The policy pi(a | s, b) of an agent (of type A, a hyperx::Agent) with the belief b of one
/// meta-episode. Observations are those of the agent's BAMDP: the environment's observation,
/// followed by the done flag of the last MDP episode when the agent's meta-episodes hold more
/// than one (max_rollouts_per_task > 1; env::Bamdp appends it). The agent must outlive the
/// Actor and is never changed by it; acting allocates nothing once the first step has sized
/// its storage.
template <class A>
class Actor {
 public:
  using Scalar = typename A::Scalar;
  using Action = typename A::env_type::Action;
  using Model = typename A::encoder_type;
  static_assert(!A::reads_environment_belief,
                "hyperx::Actor: the belief oracle's belief is the environment's true posterior, "
                "which a deployed policy has no access to; deploy an agent with a learned belief");

  explicit Actor(const A& agent, ActorOptions options = {})
      : agent_(agent), options_(options), rng_(options.seed) {
    const rl::PolicyConfig& pc = agent_.policy().config();
    observation_dim_ = env::Bamdp<typename A::env_type>(agent_.prototype(),
                                                        agent_.config().run.max_rollouts_per_task)
                           .observation_dim();
    task_dim_ = pc.task.dim;
  }

  /// The length of the observations act() and reset() take.
  [[nodiscard]] Index observation_dim() const { return observation_dim_; }
  /// The belief after the last step (the prior after reset): mean and log-variance of the
  /// latent task variable (the RL2 core's hidden state for an RL2 agent).
  [[nodiscard]] const vae::Belief<Scalar>& belief() const { return belief_; }
  /// Steps since the last reset.
  [[nodiscard]] Index steps() const { return steps_; }

  /// Starts a meta-episode in a new task: the belief returns to the prior b_0, and the first
  /// action is chosen from `observation`. `task` only for a policy that reads the true task
  /// (pass_task_to_policy, an upper bound that cannot be deployed without it).
  Action reset(const Vector<double>& observation, const Vector<double>& task = {}) {
    if (task_dim_ > 0) {
      detail::require(task.size() == task_dim_, "Actor::reset: this policy reads the true task ",
                      "(pass_task_to_policy): expected a task of ", task_dim_, " entries, got ",
                      task.size());
      task_ = task;
    }
    check_observation("Actor::reset", observation);
    const auto& model = agent_.belief_model();
    hidden_ = Matrix<Scalar>::Zero(model.hidden_size(), 1);
    if constexpr (train::HasStepWorkspace<Model>)
      model.prior(1, belief_, workspace_);
    else
      belief_ = model.prior(1);
    steps_ = 0;
    return choose(observation);
  }

  /// After the environment answered the last action with `observation` and `reward`: the belief
  /// takes in (a_t, s_{t+1}, r_{t+1}), and the next action is chosen from it and `observation`.
  /// At the end of the agent's meta-episode (its horizon), reset() with a new task.
  Action act(const Vector<double>& observation, double reward) {
    detail::require(started_, "Actor::act: call reset(observation) first, to start a meta-episode");
    detail::require(std::isfinite(reward), "Actor::act: the reward ", reward, " is not finite");
    check_observation("Actor::act", observation);
    next_.resize(observation_dim_, 1);
    next_.col(0) = observation.template cast<Scalar>();
    reward_(0, 0) = Scalar(reward);
    if constexpr (train::HasStepWorkspace<Model>)
      agent_.belief_model().step(act_.actions, next_, reward_, hidden_, posterior_, workspace_);
    else
      agent_.belief_model().step(act_.actions, next_, reward_, hidden_, posterior_);
    std::swap(belief_, posterior_);
    ++steps_;
    return choose(observation);
  }
  /// The same from one step of an env::Bamdp.
  Action act(const env::BamdpStep& step) { return act(step.observation, step.reward); }

 private:
  void check_observation(const char* who, const Vector<double>& observation) const {
    detail::require(observation.size() == observation_dim_, who, ": expected an observation of ",
                    observation_dim_, " entries",
                    agent_.config().run.max_rollouts_per_task > 1
                        ? " (the environment's, then the done flag of its last MDP episode)"
                        : "",
                    ", got ", observation.size());
    detail::require(observation.allFinite(), who, ": the observation is not finite");
  }

  /// The action for a checked observation and the current belief.
  Action choose(const Vector<double>& observation) {
    state_ = observation;
    agent_.fill_inputs(in_, state_, belief_, task_);
    agent_.policy().act(in_, rng_, act_, cache_, options_.deterministic);
    started_ = true;
    if constexpr (env::DiscreteActions<typename A::env_type>)
      return Index(act_.env_actions(0, 0));
    else
      return act_.env_actions.col(0).template cast<double>();
  }

  const A& agent_;
  ActorOptions options_;
  Rng rng_;
  Index observation_dim_ = 0, task_dim_ = 0, steps_ = 0;
  bool started_ = false;
  vae::Belief<Scalar> belief_, posterior_;
  Matrix<Scalar> hidden_, next_;
  Matrix<Scalar> reward_ = Matrix<Scalar>::Zero(1, 1);
  Matrix<double> state_, task_;
  rl::PolicyInput<Scalar> in_;
  typename rl::ActorCritic<Scalar>::Action act_;
  rl::ActorCriticCache<Scalar> cache_;
  train::step_workspace_t<Model> workspace_;
};

}  // namespace hyperx

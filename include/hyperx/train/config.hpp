// Everything a meta-training run is configured by: the loop, the policy and PPO, the belief
// model and the bonuses. Field names follow the reference's arguments (see train/fields.hpp for
// the flat names `--set` takes and their documentation).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "hyperx/bonus/config.hpp"
#include "hyperx/core/error.hpp"
#include "hyperx/rl/ppo.hpp"
#include "hyperx/vae/config.hpp"

namespace hyperx::train {

/// The meta-training loop (the reference's metalearner arguments).
struct RunOptions {
  double num_frames = 1e8;          ///< environment steps over all processes
  Index num_processes = 16;         ///< environments stepped in lock-step
  Index policy_num_steps = 150;     ///< steps per environment per iteration
  Index max_rollouts_per_task = 1;  ///< k MDP episodes per meta-episode (the BAMDP)
  Index precollect_len = 100;       ///< frames collected before the first update
  Index num_vae_updates = 1;        ///< VAE updates per iteration
  Index eval_interval = 50;         ///< iterations between evaluations
  Index save_interval = 500;        ///< iterations between checkpoints
  Index eval_tasks = 16;            ///< fresh tasks (meta-episodes) per evaluation
};

/// The policy's inputs, network and rewards (pass_*/norm_*/policy_* in the reference).
struct PolicyOptions {
  bool pass_state_to_policy = true;
  bool pass_latent_to_policy = true;  ///< the belief (mean, logvar) from the encoder
  bool pass_task_to_policy = false;   ///< the true task (an oracle, for upper bounds)
  bool norm_state_for_policy = true;
  bool norm_latent_for_policy = false;
  bool norm_task_for_policy = false;
  std::optional<Index> policy_state_embedding_dim{};
  std::optional<Index> policy_latent_embedding_dim{};
  std::optional<Index> policy_task_embedding_dim{};
  std::vector<Index> policy_layers{128, 128, 128};
  double policy_init_std = 1.0;
  bool norm_actions_pre_sampling = false;   ///< tanh on the Gaussian mean
  bool norm_actions_post_sampling = false;  ///< tanh on the sampled action
  double policy_gamma = 0.97;
  double policy_tau = 0.9;  ///< GAE lambda
  bool use_proper_time_limits = true;
  bool norm_rew_for_policy = true;   ///< divide rewards by the running std of the return
  double norm_rew_clip_param = 100;  ///< clip of the normalised reward
};

/// A whole run. Sizes that come from the environment (state, action and task dimensions) are
/// filled in by the agent.
struct AgentConfig {
  std::string env_name;  ///< the preset this came from (informational)
  RunOptions run;
  PolicyOptions policy;
  rl::PpoConfig ppo;
  vae::VaeConfig vae;
  bonus::BonusConfig bonus;

  /// Throws hyperx::Error naming the first invalid field (by its flat name).
  void validate() const {
    const auto positive = [](const char* field, auto v) {
      detail::require(v > 0, field, ": expected a positive value, got ", v);
    };
    positive("num_frames", run.num_frames);
    positive("num_processes", run.num_processes);
    positive("policy_num_steps", run.policy_num_steps);
    positive("max_rollouts_per_task", run.max_rollouts_per_task);
    detail::require(run.precollect_len >= 0, "precollect_len: expected >= 0, got ",
                    run.precollect_len);
    detail::require(run.num_vae_updates >= 0, "num_vae_updates: expected >= 0, got ",
                    run.num_vae_updates);
    positive("eval_interval", run.eval_interval);
    positive("save_interval", run.save_interval);
    positive("eval_tasks", run.eval_tasks);
    detail::require(
        policy.pass_state_to_policy || policy.pass_latent_to_policy || policy.pass_task_to_policy,
        "pass_state_to_policy, pass_latent_to_policy, pass_task_to_policy: the policy "
        "needs at least one input (all are false)");
    for (const auto* e : {&policy.policy_state_embedding_dim, &policy.policy_latent_embedding_dim,
                          &policy.policy_task_embedding_dim})
      if (*e)
        detail::require(**e > 0, "policy_*_embedding_dim: expected a positive width, got ", **e);
    detail::require(!policy.policy_layers.empty(),
                    "policy_layers: expected at least one hidden layer");
    for (std::size_t i = 0; i < policy.policy_layers.size(); ++i)
      detail::require(policy.policy_layers[i] > 0, "policy_layers[", i,
                      "]: expected a positive width, got ", policy.policy_layers[i]);
    positive("policy_init_std", policy.policy_init_std);
    detail::require(policy.policy_gamma >= 0 && policy.policy_gamma <= 1,
                    "policy_gamma: expected a value in [0, 1], got ", policy.policy_gamma);
    detail::require(policy.policy_tau >= 0 && policy.policy_tau <= 1,
                    "policy_tau: expected a value in [0, 1], got ", policy.policy_tau);
    positive("norm_rew_clip_param", policy.norm_rew_clip_param);
    const Index batch = run.num_processes * run.policy_num_steps;
    detail::require(ppo.num_minibatch <= batch, "ppo_num_minibatch: ", ppo.num_minibatch,
                    " minibatches do not fit into a rollout of ", batch,
                    " steps (num_processes x policy_num_steps)");
    ppo.validate();
    // The sizes of the environment are not known here; check the rest with stand-ins.
    vae::VaeConfig v = vae;
    v.state_dim = std::max<Index>(v.state_dim, 1);
    v.action_dim = std::max<Index>(v.action_dim, 1);
    v.task_dim = std::max<Index>(v.task_dim, 1);
    v.num_tasks = std::max<Index>(v.num_tasks, 1);
    v.validate();
    bonus.validate();
  }
};

}  // namespace hyperx::train

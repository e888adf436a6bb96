// The paper's hyperparameters per environment: the seed's table (HyperX appendix C.6) first,
// the authors' configuration files where the seed is silent. Where the two disagree the seed's
// value is used and the code's is named in a comment (docs/training.md lists them).
#pragma once

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "hyperx/train/config.hpp"

namespace hyperx::presets {

/// Treasure Mountain (seed B.3; the authors' args_treasure_hyperx.py). The defaults of the
/// config structs are this preset; it is spelled out here so it reads as the table.
inline train::AgentConfig treasure_mountain() {
  train::AgentConfig c;
  c.env_name = "treasure_mountain";
  auto& r = c.run;
  r.num_frames = 8e7;  // seed C.5 (the code: 1e8)
  r.num_processes = 16;
  r.policy_num_steps = 150;
  r.max_rollouts_per_task = 1;
  r.precollect_len = 100;
  r.num_vae_updates = 1;
  r.eval_interval = 50;
  r.save_interval = 500;
  auto& p = c.policy;
  p.policy_layers = {128, 128, 128};
  p.norm_state_for_policy = true;
  p.norm_latent_for_policy = false;
  p.policy_gamma = 0.97;
  p.policy_tau = 0.9;
  p.norm_rew_clip_param = 100;
  p.use_proper_time_limits = true;
  c.ppo.lr = 7e-4;
  c.ppo.clip_param = 0.05;
  c.ppo.num_epochs = 2;
  c.ppo.num_minibatch = 8;
  c.ppo.entropy_coef = 0.001;
  auto& v = c.vae;
  v.action_embedding_size = 16;
  v.state_embedding_size = 32;
  v.reward_embedding_size = 16;
  v.latent_dim = 25;
  v.decode_state = true;
  v.normalise_rew_targets = true;
  v.rew_loss_coeff = 1.0;  // seed (the code: 0.01)
  v.kl_weight = 1.0;
  v.vae_avg_elbo_terms = true;
  v.vae_batch_num_trajs = 15;
  v.size_vae_buffer = 10000;
  auto& b = c.bonus;
  b.weight_exploration_bonus_hyperstate = 1.0;
  b.weight_exploration_bonus_vae_error = 1.0;
  b.intrinsic_rew_clip_rewards.reset();
  b.size_rpf_buffer = 10000;
  return c;
}

/// Multi-Stage GridWorld (seed C.1.2; the authors' args_room_hyperx.py).
inline train::AgentConfig gridworld() {
  train::AgentConfig c;
  c.env_name = "gridworld";
  auto& r = c.run;
  r.num_frames = 1e8;
  r.policy_num_steps = 100;
  r.precollect_len = 5000;
  r.eval_interval = 250;
  auto& p = c.policy;
  p.policy_layers = {64};
  p.policy_state_embedding_dim = 32;
  p.policy_latent_embedding_dim = 32;
  p.norm_latent_for_policy = true;
  p.norm_task_for_policy = true;
  p.policy_gamma = 0.98;
  p.policy_tau = 0.95;
  p.norm_rew_clip_param = 10;
  p.use_proper_time_limits = false;
  c.ppo.clip_param = 0.05;
  c.ppo.num_epochs = 8;
  c.ppo.num_minibatch = 4;
  c.ppo.entropy_coef = 0.1;
  auto& v = c.vae;
  v.action_embedding_size = 0;
  v.reward_embedding_size = 8;
  v.latent_dim = 10;
  v.kl_weight = 0.1;
  v.decode_state = false;
  v.input_prev_state = false;
  v.input_action = false;
  v.reward_decoder_layers = {64, 64};
  v.state_decoder_layers = {32, 32};
  v.task_decoder_layers = {32, 32};
  v.normalise_rew_targets = false;  // not set for this environment in seed or code
  v.vae_avg_elbo_terms = false;
  v.vae_batch_num_trajs = 25;
  v.size_vae_buffer = 100000;
  auto& b = c.bonus;
  b.intrinsic_rew_clip_rewards = 10.0;
  b.weight_exploration_bonus_hyperstate = 10.0;
  b.weight_exploration_bonus_state = 10.0;
  b.weight_exploration_bonus_belief = 10.0;
  b.weight_exploration_bonus_vae_error = 1.0;
  b.size_rpf_buffer = 10000000;
  return c;
}

/// Sparse 2D Navigation, the sparse point robot (seed B.2; args_pointrobot_sparse_hyperx.py).
inline train::AgentConfig point_robot() {
  train::AgentConfig c;
  c.env_name = "point_robot";
  auto& r = c.run;
  r.num_frames = 5e7;  // seed C.5 (the code: 2e7)
  r.policy_num_steps = 600;
  r.max_rollouts_per_task = 3;
  r.precollect_len = 5000;
  r.num_vae_updates = 3;
  r.eval_interval = 25;
  auto& p = c.policy;
  p.policy_layers = {128, 128, 128};
  p.policy_state_embedding_dim = 64;
  p.policy_latent_embedding_dim = 64;
  p.norm_latent_for_policy = true;
  p.norm_task_for_policy = true;
  p.norm_actions_pre_sampling = true;
  p.policy_gamma = 0.99;
  p.policy_tau = 0.9;
  p.norm_rew_clip_param = 100000;
  c.ppo.clip_param = 0.1;
  c.ppo.num_epochs = 2;
  c.ppo.num_minibatch = 8;
  c.ppo.entropy_coef = 0.001;
  auto& v = c.vae;
  v.latent_dim = 5;
  v.decode_state = false;
  v.normalise_rew_targets = false;
  v.vae_avg_elbo_terms = false;
  v.vae_subsample_elbos = 50;
  v.vae_subsample_decodes = 50;
  v.vae_batch_num_trajs = 10;
  v.size_vae_buffer = 10000;
  auto& b = c.bonus;
  b.weight_exploration_bonus_hyperstate = 0.1;  // seed (the code: 0.01)
  b.weight_exploration_bonus_vae_error = 1.0;   // seed (the code: 0.1)
  b.intrinsic_rew_clip_rewards.reset();
  b.size_rpf_buffer = 10000;
  return c;
}

/// Sparse HalfCheetahDir (seed C.2; the authors' config/sparse_cheetah_dir/cds_hyperx.py). The
/// hyper-state bonus sees the torso's x only: state_expl_idx [0] in this 21-entry observation
/// (the seed's table writes [17], the x position in a 20-entry layout that puts the torso
/// position last; its text says "the x-axis").
inline train::AgentConfig sparse_cheetah_dir() {
  train::AgentConfig c;
  c.env_name = "sparse_cheetah_dir";
  auto& r = c.run;
  r.num_frames = 3e7;  // seed C.5 (the code: 5e7)
  r.num_processes = 16;
  r.policy_num_steps = 200;
  r.max_rollouts_per_task = 1;
  r.precollect_len = 500;
  r.num_vae_updates = 1;
  r.eval_interval = 25;
  r.save_interval = 500;
  auto& p = c.policy;
  p.policy_layers = {128, 128};
  p.policy_state_embedding_dim = 32;
  p.policy_latent_embedding_dim = 32;
  p.norm_state_for_policy = true;
  p.norm_latent_for_policy = false;
  p.policy_gamma = 0.97;
  p.policy_tau = 0.9;
  p.norm_rew_clip_param = 10;
  p.use_proper_time_limits = true;
  c.ppo.lr = 7e-4;
  c.ppo.clip_param = 0.1;
  c.ppo.num_epochs = 2;
  c.ppo.num_minibatch = 4;
  c.ppo.entropy_coef = 1e-4;
  c.ppo.anneal_lr = true;
  auto& v = c.vae;
  v.action_embedding_size = 16;
  v.state_embedding_size = 32;
  v.reward_embedding_size = 16;
  v.latent_dim = 5;
  v.decode_state = false;
  v.normalise_rew_targets = false;  // not set in seed or code (the code's default: off)
  v.rew_loss_coeff = 1.0;
  v.kl_weight = 1.0;
  v.vae_avg_elbo_terms = true;
  v.vae_batch_num_trajs = 10;
  v.size_vae_buffer = 10000;
  auto& b = c.bonus;
  b.weight_exploration_bonus_hyperstate = 1.0;  // seed (the code: 0.1)
  b.weight_exploration_bonus_vae_error = 1.0;
  b.intrinsic_rew_clip_rewards.reset();
  b.size_rpf_buffer = 10000;
  b.state_expl_idx = std::vector<Index>{0};  // seed [17] = x in its layout (see above)
  return c;
}

/// Sparse AntGoal (seed C.3; args_sparse_ant_goal_hyperx.py): 6 episodes per task, the done
/// flag appended (117 observation entries); the hyper-state bonus on the torso's (x, y).
inline train::AgentConfig sparse_ant_goal() {
  train::AgentConfig c;
  c.env_name = "sparse_ant_goal";
  auto& r = c.run;
  r.num_frames = 4e8;
  r.num_processes = 16;
  r.policy_num_steps = 800;
  r.max_rollouts_per_task = 6;
  r.precollect_len = 50000;
  r.num_vae_updates = 10;
  r.eval_interval = 25;
  r.save_interval = 500;
  auto& p = c.policy;
  p.policy_layers = {128, 128, 128};
  p.policy_state_embedding_dim = 64;
  p.policy_latent_embedding_dim = 64;
  p.norm_state_for_policy = true;
  p.norm_latent_for_policy = true;
  p.norm_task_for_policy = true;
  p.norm_actions_pre_sampling = true;
  p.policy_gamma = 0.99;
  p.policy_tau = 0.9;
  p.norm_rew_clip_param = 10;
  p.use_proper_time_limits = true;
  c.ppo.lr = 3e-4;
  c.ppo.clip_param = 0.1;
  c.ppo.num_epochs = 2;
  c.ppo.num_minibatch = 8;
  c.ppo.entropy_coef = 1e-3;
  c.ppo.anneal_lr = true;
  auto& v = c.vae;
  v.action_embedding_size = 16;  // seed (the code: 32, 64, 32)
  v.state_embedding_size = 32;
  v.reward_embedding_size = 16;
  v.latent_dim = 5;  // seed (the code: 10)
  v.decode_state = false;
  v.normalise_rew_targets = false;
  v.tbptt_stepsize = 200;
  v.vae_subsample_elbos = 50;
  v.vae_subsample_decodes = 50;
  v.vae_avg_elbo_terms = true;
  v.vae_batch_num_trajs = 10;
  v.size_vae_buffer = 10000;
  auto& b = c.bonus;
  b.weight_exploration_bonus_hyperstate = 5.0;  // seed (the code: 0.01)
  b.weight_exploration_bonus_vae_error = 1.0;   // seed (the code: 0.01)
  b.rpf_update_frequency = 3;                   // seed (the code: 1)
  b.intrinsic_rew_clip_rewards = 10.0;
  b.size_rpf_buffer = 10000000;
  b.state_expl_idx = std::vector<Index>{0, 1};
  return c;
}

/// RL2 (Duan et al. 2016; Wang et al. 2016) on an environment preset: the recurrent core is
/// the policy's only input (pass_state_to_policy false), its heads ReLU'd, no decoder, no
/// ELBO, no precollection (the authors' disable_decoder, rlloss_through_encoder,
/// add_nonlinearity_to_latent). On Treasure Mountain the authors' args_treasure_rl2.py sizes
/// and rates; elsewhere the environment's own.
inline train::AgentConfig rl2(train::AgentConfig c) {
  c.policy.pass_state_to_policy = false;
  c.policy.pass_latent_to_policy = true;
  c.policy.norm_latent_for_policy = false;
  c.run.precollect_len = 0;
  auto& v = c.vae;
  v.add_nonlinearity_to_latent = true;
  v.decode_reward = false;
  v.decode_state = false;
  v.decode_task = false;
  if (c.env_name == "treasure_mountain") {
    v.encoder_gru_hidden_size = 64;
    v.latent_dim = 64;
    v.lr_vae = 7e-4;
    c.policy.policy_layers = {128};
  } else if (c.env_name == "sparse_cheetah_dir") {  // cds_rl2.py
    v.latent_dim = 128;
    v.lr_vae = 3e-4;
    c.ppo.lr = 3e-4;
    c.policy.policy_latent_embedding_dim = 32;
  } else if (c.env_name == "sparse_ant_goal") {  // args_sparse_ant_goal_rl2.py
    v.latent_dim = 128;
    v.lr_vae = 3e-4;
    c.ppo.lr = 3e-4;
    c.ppo.num_epochs = 1;
    c.ppo.num_minibatch = 2;
    c.ppo.anneal_lr = false;
    c.run.policy_num_steps = 2400;
    c.run.precollect_len = 5000;
    c.policy.policy_layers = {128};
    c.policy.policy_latent_embedding_dim.reset();
    c.policy.norm_task_for_policy = false;
    c.policy.norm_rew_clip_param = 100000;
  }
  return c;
}

/// Humplik et al. (2019), as the authors configure it ("varibad oracle"): the VariBAD encoder
/// trained to predict the true task description (a task decoder on one latent sample per
/// ELBO term, MSE; the KL terms kept), no reward or state decoder; privileged information
/// during meta-training only, the policy on state and belief. On Treasure Mountain the
/// authors' args_treasure_humplik.py task decoder [32, 32].
inline train::AgentConfig humplik(train::AgentConfig c) {
  auto& v = c.vae;
  v.decode_reward = false;
  v.decode_state = false;
  v.decode_task = true;
  v.task_pred_type = vae::TaskPrediction::Description;
  if (c.env_name == "treasure_mountain") v.task_decoder_layers = {32, 32};
  return c;
}

/// The belief oracle (appendix B.4; cds_belief_oracle.py, whose values are used: the seed's
/// table has no column for it): no VAE, the policy on the state and the environment's exact
/// belief (each embedded to 32), the hyper-state bonus on (x, belief) with weight 5, prior
/// scale 5, clip 10 and a ring of 10^7 hyper-states. Only for environments with an exact
/// belief (sparse_cheetah_dir); throws hyperx::Error naming the environment otherwise.
inline train::AgentConfig belief_oracle(train::AgentConfig c) {
  detail::require(c.env_name == "sparse_cheetah_dir",
                  "belief_oracle: needs an environment with an exact belief (sparse_cheetah_dir), "
                  "got '",
                  c.env_name, "'");
  c.run.precollect_len = 0;  // no meta-learner, nothing to precollect for
  c.run.num_vae_updates = 0;
  c.policy.pass_latent_to_policy = true;  // the belief, in the latent slot
  c.policy.norm_latent_for_policy = false;
  c.policy.policy_latent_embedding_dim = 32;
  c.vae.decode_reward = false;
  c.vae.decode_state = false;
  c.vae.decode_task = false;
  auto& b = c.bonus;
  b.weight_exploration_bonus_hyperstate = 5.0;
  b.rpf_init_weight_scale = 5.0;
  b.intrinsic_rew_clip_rewards = 10.0;
  b.size_rpf_buffer = 10000000;
  return c;
}

/// A preset by name.
struct Preset {
  std::string name, description;
  std::function<train::AgentConfig()> make;
};

inline const std::vector<Preset>& all() {
  static const std::vector<Preset> presets{
      {"treasure_mountain", "Treasure Mountain (seed B.3): climb to see the treasure, or circle",
       treasure_mountain},
      {"gridworld", "Multi-Stage GridWorld (seed C.1.2): goals G1, G2, G3 in order", gridworld},
      {"point_robot", "Sparse 2D Navigation (seed B.2): goal on a semicircle, 3 episodes",
       point_robot},
      {"sparse_cheetah_dir",
       "Sparse HalfCheetahDir (seed C.2; cds_hyperx.py; MuJoCo): run left or right, no "
       "velocity reward within |x| < 5",
       sparse_cheetah_dir},
      {"sparse_ant_goal",
       "Sparse AntGoal (seed C.3; args_sparse_ant_goal_hyperx.py; MuJoCo): reach a goal in a "
       "disc of radius 3, paid within 0.75, 6 episodes",
       sparse_ant_goal},
  };
  return presets;
}

/// The preset `name`; throws hyperx::Error listing the valid names otherwise.
inline train::AgentConfig by_name(const std::string& name) {
  std::string names;
  for (const Preset& p : all()) {
    if (p.name == name) return p.make();
    names += (names.empty() ? "" : ", ") + p.name;
  }
  throw Error("unknown preset '" + name + "'; expected one of: " + names);
}

/// The preset of environment `env` for `method`: rl2, humplik and the belief oracle change it
/// (above), the VariBAD-based methods use it as it is. Throws hyperx::Error for an unknown
/// environment.
inline train::AgentConfig by_name(const std::string& env, const std::string& method) {
  train::AgentConfig c = by_name(env);
  if (method == "rl2") return rl2(std::move(c));
  if (method == "humplik") return humplik(std::move(c));
  if (method == "belief_oracle" || method == "belief_oracle_no_bonus")
    return belief_oracle(std::move(c));
  return c;
}

}  // namespace hyperx::presets

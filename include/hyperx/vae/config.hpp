// Every option of the VariBAD belief model (names as the reference's arguments).
#pragma once

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::vae {

/// What the task decoder predicts: the task vector (MSE) or the task id (cross-entropy).
enum class TaskPrediction { Description, Id };

/// How the KL terms of the trajectories in a batch are combined. The reference sums them
/// (while it averages the reconstruction terms over trajectories); Mean is the alternative.
enum class Reduction { Sum, Mean };

/// Defaults are the seed's Treasure Mountain column (HyperX appendix C.6); environment sizes
/// (state_dim, action_dim, task_dim, num_tasks) must be set by the caller.
struct VaeConfig {
  // -- sizes of the environment -----------------------------------------------------------
  Index state_dim = 0;   ///< observation size fed to the encoder and decoders
  Index action_dim = 0;  ///< Box dimension, or 1 for a discrete action given as its index
  Index task_dim = 0;    ///< needed by the task decoder (Description)
  Index num_tasks = 0;   ///< needed by the task decoder (Id)

  // -- encoder q(m | tau_:t) ------------------------------------------------------------------
  Index action_embedding_size = 16;  ///< 0 drops the action input (the grid-world preset)
  Index state_embedding_size = 32;
  Index reward_embedding_size = 16;
  std::vector<Index> encoder_layers_before_gru{};
  Index encoder_gru_hidden_size = 128;
  std::vector<Index> encoder_layers_after_gru{};
  Index latent_dim = 25;
  /// Truncated BPTT window for the VAE update (the reference's tbptt_stepsize); none = full.
  std::optional<Index> tbptt_stepsize{};
  /// tanh on actions before they are embedded (the reference's norm_actions_post_sampling).
  bool squash_actions = false;
  /// ReLU on the mean and log-variance heads (the reference's add_nonlinearity_to_latent; its
  /// RL2 configurations set it, the latent then being "just a layer in the policy"). Only the
  /// RL2 core (rl2::Rl2) supports it: a VAE's log-variance must be free to go negative.
  bool add_nonlinearity_to_latent = false;
  /// Gradient-norm clip of an encoder trained through the RL loss (RL2): the reference clips
  /// it separately from the policy, at the policy's max_grad_norm (the agent ties the two).
  double encoder_max_grad_norm = 0.5;

  // -- decoders p(r | s, a, s', m), p(s' | s, a, m), p(task | m) ------------------------------
  bool decode_reward = true;
  bool decode_state = true;
  bool decode_task = false;
  std::vector<Index> reward_decoder_layers{64, 32};
  std::vector<Index> state_decoder_layers{64, 32};
  std::vector<Index> task_decoder_layers{64, 32};
  bool input_prev_state = true;  ///< the reward decoder sees s_t besides s_{t+1}
  bool input_action = true;      ///< the reward decoder sees a_t
  TaskPrediction task_pred_type = TaskPrediction::Id;

  // -- ELBO ---------------------------------------------------------------------------------
  double rew_loss_coeff = 1.0;
  double state_loss_coeff = 1.0;
  double task_loss_coeff = 1.0;
  double kl_weight = 1.0;
  /// Divide reward targets by the largest absolute reward seen so far (at least 1).
  bool normalise_rew_targets = true;
  bool vae_avg_elbo_terms = true;                ///< average (else sum) over ELBO terms t
  bool vae_avg_reconstruction_terms = false;     ///< average (else sum) over decoded transitions
  std::optional<Index> vae_subsample_elbos{};    ///< ELBO terms drawn per trajectory
  std::optional<Index> vae_subsample_decodes{};  ///< transitions drawn per ELBO term
  Reduction kl_over_trajectories = Reduction::Sum;
  Reduction task_loss_over_trajectories = Reduction::Sum;

  // -- training -----------------------------------------------------------------------------
  double lr_vae = 1e-3;
  Index vae_batch_num_trajs = 15;
  Index size_vae_buffer = 10000;  ///< meta-episodes kept for training

  /// Throws hyperx::Error naming the first invalid field.
  void validate() const {
    const auto positive = [](const char* field, Index v) {
      detail::require(v > 0, "VaeConfig.", field, ": expected a positive value, got ", v);
    };
    const auto non_negative = [](const char* field, Index v) {
      detail::require(v >= 0, "VaeConfig.", field, ": expected >= 0, got ", v);
    };
    const auto layers = [](const char* field, const std::vector<Index>& widths) {
      for (std::size_t i = 0; i < widths.size(); ++i)
        detail::require(widths[i] > 0, "VaeConfig.", field, "[", i,
                        "]: expected a positive width, got ", widths[i]);
    };
    const auto coeff = [](const char* field, double v) {
      detail::require(v >= 0 && std::isfinite(v), "VaeConfig.", field,
                      ": expected a finite value >= 0, got ", v);
    };
    positive("state_dim", state_dim);
    positive("action_dim", action_dim);
    non_negative("action_embedding_size", action_embedding_size);
    non_negative("state_embedding_size", state_embedding_size);
    non_negative("reward_embedding_size", reward_embedding_size);
    detail::require(action_embedding_size + state_embedding_size + reward_embedding_size > 0,
                    "VaeConfig: the encoder needs at least one input (all embedding sizes are 0)");
    layers("encoder_layers_before_gru", encoder_layers_before_gru);
    layers("encoder_layers_after_gru", encoder_layers_after_gru);
    positive("encoder_gru_hidden_size", encoder_gru_hidden_size);
    positive("latent_dim", latent_dim);
    if (tbptt_stepsize) positive("tbptt_stepsize", *tbptt_stepsize);
    layers("reward_decoder_layers", reward_decoder_layers);
    layers("state_decoder_layers", state_decoder_layers);
    layers("task_decoder_layers", task_decoder_layers);
    if (decode_reward || decode_state)
      positive("state_embedding_size (the decoders embed states)", state_embedding_size);
    if (decode_reward && input_action)
      positive("action_embedding_size (the reward decoder has input_action)",
               action_embedding_size);
    if (decode_state)
      positive("action_embedding_size (the state decoder embeds actions)", action_embedding_size);
    if (decode_task && task_pred_type == TaskPrediction::Description)
      positive("task_dim", task_dim);
    if (decode_task && task_pred_type == TaskPrediction::Id) positive("num_tasks", num_tasks);
    coeff("rew_loss_coeff", rew_loss_coeff);
    coeff("state_loss_coeff", state_loss_coeff);
    coeff("task_loss_coeff", task_loss_coeff);
    coeff("kl_weight", kl_weight);
    if (vae_subsample_elbos) positive("vae_subsample_elbos", *vae_subsample_elbos);
    if (vae_subsample_decodes) positive("vae_subsample_decodes", *vae_subsample_decodes);
    detail::require(encoder_max_grad_norm > 0 && std::isfinite(encoder_max_grad_norm),
                    "VaeConfig.encoder_max_grad_norm: expected a positive value, got ",
                    encoder_max_grad_norm);
    detail::require(lr_vae > 0 && std::isfinite(lr_vae),
                    "VaeConfig.lr_vae: expected a positive value, got ", lr_vae);
    positive("vae_batch_num_trajs", vae_batch_num_trajs);
    positive("size_vae_buffer", size_vae_buffer);
  }
};

}  // namespace hyperx::vae

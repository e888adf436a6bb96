// Options of the HyperX exploration bonuses (names as the reference's arguments and the seed's
// hyperparameter table) and the sizes they are built for.
#pragma once

#include <cmath>
#include <optional>
#include <vector>

#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::bonus {

/// Defaults: the seed's Treasure Mountain column (HyperX appendix C.6).
struct BonusConfig {
  // -- random prior functions (RND) ----------------------------------------------------------
  std::vector<Index> layers_rpf_prior{256, 256};
  std::vector<Index> layers_rpf_predictor{256, 256};
  Index rpf_output_dim = 128;
  double rpf_init_weight_scale = 10.0;   ///< every prior parameter is multiplied by this
  Index rpf_embedding_dim = 64;          ///< the prior embeds each input part to this width
  bool rpf_norm_inputs = false;          ///< divide inputs by their running std (no centring)
  bool rpf_use_orthogonal_init = false;  ///< orthogonal weights, zero biases for both networks
  Index rpf_ensemble_size = 1;           ///< B prior/predictor pairs (eq. 7-8)
  double rpf_beta = 0.0;                 ///< weight of the ensemble variance (eq. 8)
  double rpf_aleatoric_noise = 0.0;      ///< sigma_A^2 (eq. 8)
  double lr_rpf = 1e-4;
  Index rpf_batch_size = 128;
  Index rpf_update_frequency = 1;  ///< iterations between predictor updates
  Index size_rpf_buffer = 10000;   ///< hyper-states kept when beliefs are not re-encoded
  std::optional<std::vector<Index>> state_expl_idx{};  ///< state dims the novelty bonus sees

  // -- normalisation, weights, annealing -------------------------------------------------------
  double gamma = 0.97;  ///< discount of the bonus's own return (the preset's policy_gamma)
  std::optional<double> intrinsic_rew_clip_rewards{};
  double weight_exploration_bonus_hyperstate = 1.0;  ///< rpf_weight_hyperstate in the seed
  double weight_exploration_bonus_state = 1.0;
  double weight_exploration_bonus_belief = 1.0;
  double weight_exploration_bonus_vae_error = 1.0;
  bool anneal_exploration_bonus_weights = true;
  double num_frames = 1e8;  ///< the annealing horizon: weight 1 - frames / num_frames

  void validate() const {
    const auto layers = [](const char* field, const std::vector<Index>& w) {
      for (std::size_t i = 0; i < w.size(); ++i)
        detail::require(w[i] > 0, "BonusConfig.", field, "[", i,
                        "]: expected a positive width, got ", w[i]);
    };
    layers("layers_rpf_prior", layers_rpf_prior);
    layers("layers_rpf_predictor", layers_rpf_predictor);
    detail::require(rpf_output_dim > 0, "BonusConfig.rpf_output_dim: expected > 0, got ",
                    rpf_output_dim);
    detail::require(rpf_embedding_dim > 0, "BonusConfig.rpf_embedding_dim: expected > 0, got ",
                    rpf_embedding_dim);
    detail::require(std::isfinite(rpf_init_weight_scale),
                    "BonusConfig.rpf_init_weight_scale: not finite");
    detail::require(rpf_ensemble_size > 0, "BonusConfig.rpf_ensemble_size: expected > 0, got ",
                    rpf_ensemble_size);
    detail::require(rpf_beta >= 0, "BonusConfig.rpf_beta: expected >= 0, got ", rpf_beta);
    detail::require(rpf_aleatoric_noise >= 0,
                    "BonusConfig.rpf_aleatoric_noise: expected >= 0, got ", rpf_aleatoric_noise);
    detail::require(lr_rpf > 0, "BonusConfig.lr_rpf: expected > 0, got ", lr_rpf);
    detail::require(rpf_batch_size > 0, "BonusConfig.rpf_batch_size: expected > 0, got ",
                    rpf_batch_size);
    detail::require(size_rpf_buffer > 0, "BonusConfig.size_rpf_buffer: expected > 0, got ",
                    size_rpf_buffer);
    detail::require(rpf_update_frequency > 0,
                    "BonusConfig.rpf_update_frequency: expected > 0, got ", rpf_update_frequency);
    detail::require(gamma >= 0 && gamma <= 1, "BonusConfig.gamma: expected a value in [0, 1], got ",
                    gamma);
    if (intrinsic_rew_clip_rewards)
      detail::require(*intrinsic_rew_clip_rewards > 0,
                      "BonusConfig.intrinsic_rew_clip_rewards: expected > 0, got ",
                      *intrinsic_rew_clip_rewards);
    detail::require(num_frames > 0, "BonusConfig.num_frames: expected > 0, got ", num_frames);
  }
};

/// The sizes a bonus is built for.
struct BonusDims {
  Index state_dim = 0;   ///< environment observation size
  Index belief_dim = 0;  ///< (mean, logvar): 2 x latent_dim
  Index num_envs = 1;
};

}  // namespace hyperx::bonus

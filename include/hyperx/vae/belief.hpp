// The belief b = (mean, logvar): the Gaussian posterior over the task that a belief model
// infers from the trajectory so far. Light on purpose: bonuses and policies see beliefs without
// knowing which model made them.
#pragma once

#include "hyperx/core/types.hpp"

namespace hyperx::vae {

/// A belief b = (mean, logvar) of the Gaussian posterior, one column per environment/step.
template <class Scalar>
struct Belief {
  Matrix<Scalar> mean;    ///< latent_dim x n
  Matrix<Scalar> logvar;  ///< latent_dim x n
};

/// The terms of one ELBO evaluation (each before its coefficient) and the weighted total
///   total = rew_loss_coeff * reward + state_loss_coeff * state + task_loss_coeff * task
///           + kl_weight * kl.
/// A belief model without an ELBO (RL2) reports zeros.
struct ElboLosses {
  double reward = 0, state = 0, task = 0, kl = 0, total = 0;
};

}  // namespace hyperx::vae

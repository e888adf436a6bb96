// Diagonal Gaussians given by mean and log-variance: KL divergence and the reparameterised
// sample, with their gradients. One Gaussian per column (latent_dim x B).
#pragma once

#include "hyperx/core/error.hpp"
#include "hyperx/core/rng.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::nn {

/// Per-column KL(q || p) for q = N(mu_q, exp(logvar_q)), p = N(mu_p, exp(logvar_p)):
///   KL = 1/2 sum_d [ logvar_p - logvar_q + (exp(logvar_q) + (mu_q - mu_p)^2) / exp(logvar_p) - 1
///   ].
template <class Scalar>
void gaussian_kl(const MatrixRef<Scalar>& mu_q, const MatrixRef<Scalar>& logvar_q,
                 const MatrixRef<Scalar>& mu_p, const MatrixRef<Scalar>& logvar_p,
                 RowVector<Scalar>& out) {
  detail::require_shape("gaussian_kl: logvar_q", logvar_q, mu_q.rows(), mu_q.cols());
  detail::require_shape("gaussian_kl: mu_p", mu_p, mu_q.rows(), mu_q.cols());
  detail::require_shape("gaussian_kl: logvar_p", logvar_p, mu_q.rows(), mu_q.cols());
  const auto var_q = logvar_q.array().exp();
  const auto inv_var_p = (-logvar_p.array()).exp();
  const auto diff = (mu_q - mu_p).array();
  out = (Scalar(0.5) *
         (logvar_p.array() - logvar_q.array() + (var_q + diff.square()) * inv_var_p - Scalar(1)))
            .colwise()
            .sum();
}
template <class Scalar>
RowVector<Scalar> gaussian_kl(const MatrixRef<Scalar>& mu_q, const MatrixRef<Scalar>& logvar_q,
                              const MatrixRef<Scalar>& mu_p, const MatrixRef<Scalar>& logvar_p) {
  RowVector<Scalar> out;
  gaussian_kl<Scalar>(mu_q, logvar_q, mu_p, logvar_p, out);
  return out;
}

/// Gradients of sum_b w_b KL_b(q || p) with respect to all four arguments, where w = dkl
/// (1 x B) is the upstream gradient per column. With v = exp(logvar), delta = mu_q - mu_p:
///   dmu_q = delta / v_p,   dmu_p = -delta / v_p,
///   dlogvar_q = (v_q / v_p - 1) / 2,   dlogvar_p = (1 - (v_q + delta^2) / v_p) / 2.
/// Any output pointer may be null.
template <class Scalar>
void gaussian_kl_backward(const MatrixRef<Scalar>& mu_q, const MatrixRef<Scalar>& logvar_q,
                          const MatrixRef<Scalar>& mu_p, const MatrixRef<Scalar>& logvar_p,
                          const Eigen::Ref<const RowVector<Scalar>>& dkl, Matrix<Scalar>* dmu_q,
                          Matrix<Scalar>* dlogvar_q, Matrix<Scalar>* dmu_p,
                          Matrix<Scalar>* dlogvar_p) {
  detail::require_shape("gaussian_kl_backward: logvar_q", logvar_q, mu_q.rows(), mu_q.cols());
  detail::require_shape("gaussian_kl_backward: mu_p", mu_p, mu_q.rows(), mu_q.cols());
  detail::require_shape("gaussian_kl_backward: logvar_p", logvar_p, mu_q.rows(), mu_q.cols());
  detail::require_shape("gaussian_kl_backward: dkl", dkl, 1, mu_q.cols());
  const auto w = dkl.replicate(mu_q.rows(), 1);  // upstream weight of each entry
  const auto inv_var_p = (-logvar_p.array()).exp();
  const auto var_q = logvar_q.array().exp();
  const auto diff = (mu_q - mu_p).array();
  if (dmu_q) *dmu_q = (w.array() * diff * inv_var_p).matrix();
  if (dmu_p) *dmu_p = (-w.array() * diff * inv_var_p).matrix();
  if (dlogvar_q) *dlogvar_q = (Scalar(0.5) * w.array() * (var_q * inv_var_p - Scalar(1))).matrix();
  if (dlogvar_p)
    *dlogvar_p =
        (Scalar(0.5) * w.array() * (Scalar(1) - (var_q + diff.square()) * inv_var_p)).matrix();
}

/// Reparameterised sample z = mu + exp(logvar / 2) * eps with eps ~ N(0, I) drawn from `rng`
/// column by column; eps is returned through `eps` for the backward pass.
template <class Scalar>
Matrix<Scalar> gaussian_sample(const MatrixRef<Scalar>& mu, const MatrixRef<Scalar>& logvar,
                               Rng& rng, Matrix<Scalar>& eps) {
  detail::require_shape("gaussian_sample: logvar", logvar, mu.rows(), mu.cols());
  eps.resize(mu.rows(), mu.cols());
  for (Index c = 0; c < eps.cols(); ++c)
    for (Index r = 0; r < eps.rows(); ++r) eps(r, c) = static_cast<Scalar>(rng.normal());
  return (mu.array() + (Scalar(0.5) * logvar.array()).exp() * eps.array()).matrix();
}

/// The same into `z`, reusing its storage.
template <class Scalar>
void gaussian_sample(const MatrixRef<Scalar>& mu, const MatrixRef<Scalar>& logvar, Rng& rng,
                     Matrix<Scalar>& eps, Matrix<Scalar>& z) {
  detail::require_shape("gaussian_sample: logvar", logvar, mu.rows(), mu.cols());
  eps.resize(mu.rows(), mu.cols());
  for (Index c = 0; c < eps.cols(); ++c)
    for (Index r = 0; r < eps.rows(); ++r) eps(r, c) = static_cast<Scalar>(rng.normal());
  z = (mu.array() + (Scalar(0.5) * logvar.array()).exp() * eps.array()).matrix();
}

/// Backward of `gaussian_sample`: dmu = dz, dlogvar = dz * eps * exp(logvar / 2) / 2.
template <class Scalar>
void gaussian_sample_backward(const MatrixRef<Scalar>& logvar, const MatrixRef<Scalar>& eps,
                              const MatrixRef<Scalar>& dz, Matrix<Scalar>* dmu,
                              Matrix<Scalar>* dlogvar) {
  detail::require_shape("gaussian_sample_backward: eps", eps, logvar.rows(), logvar.cols());
  detail::require_shape("gaussian_sample_backward: dz", dz, logvar.rows(), logvar.cols());
  if (dmu) *dmu = dz;
  if (dlogvar)
    *dlogvar =
        (Scalar(0.5) * dz.array() * eps.array() * (Scalar(0.5) * logvar.array()).exp()).matrix();
}

}  // namespace hyperx::nn

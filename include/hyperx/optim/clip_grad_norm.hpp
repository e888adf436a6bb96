// Global gradient-norm clipping as torch.nn.utils.clip_grad_norm_.
#pragma once

#include <cmath>

#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::optim {

/// Scales `grads` by max_norm / (||grads||_2 + 1e-6) when that factor is below 1 and returns
/// the norm before clipping (PPO clips at 0.5). A non-finite norm throws Diverged, and the
/// gradients are left as they are.
template <class Derived>
typename Derived::Scalar clip_grad_norm(Eigen::MatrixBase<Derived>& grads, double max_norm) {
  using S = typename Derived::Scalar;
  detail::require(max_norm > 0 && std::isfinite(max_norm),
                  "clip_grad_norm: max_norm must be positive and finite, got ", max_norm);
  const S norm = grads.norm();
  if (!std::isfinite(static_cast<double>(norm)))
    throw Diverged(detail::concat("clip_grad_norm: the gradient norm is not finite (", norm, ")"));
  const S coef = static_cast<S>(max_norm) / (norm + S(1e-6));
  if (coef < S(1)) grads *= coef;
  return norm;
}

template <class Derived>
typename Derived::Scalar clip_grad_norm(Eigen::MatrixBase<Derived>&& grads, double max_norm) {
  return clip_grad_norm(grads, max_norm);
}

}  // namespace hyperx::optim

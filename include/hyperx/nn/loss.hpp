// Regression losses, mean-reduced over every element as torch's defaults, with gradients.
#pragma once

#include <cmath>

#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::nn {

/// L = mean((pred - target)^2); when `grad` is not null it receives dL/dpred = 2 (pred - target) /
/// N.
template <class Scalar>
Scalar mse_loss(const MatrixRef<Scalar>& pred, const MatrixRef<Scalar>& target,
                Matrix<Scalar>* grad = nullptr) {
  detail::require_shape("mse_loss: target", target, pred.rows(), pred.cols());
  detail::require(pred.size() > 0, "mse_loss: expected a non-empty prediction");
  const Scalar n = static_cast<Scalar>(pred.size());
  const Matrix<Scalar> d = pred - target;
  if (grad) *grad = d * (Scalar(2) / n);
  return d.squaredNorm() / n;
}

/// Smooth-L1 (Huber with beta = 1, torch's F.smooth_l1_loss): per element
///   l(d) = 0.5 d^2 if |d| < 1, |d| - 0.5 otherwise;  L = mean(l).
/// When `grad` is not null it receives dL/dpred = clamp(d, -1, 1) / N.
template <class Scalar>
Scalar smooth_l1_loss(const MatrixRef<Scalar>& pred, const MatrixRef<Scalar>& target,
                      Matrix<Scalar>* grad = nullptr) {
  detail::require_shape("smooth_l1_loss: target", target, pred.rows(), pred.cols());
  detail::require(pred.size() > 0, "smooth_l1_loss: expected a non-empty prediction");
  const Scalar n = static_cast<Scalar>(pred.size());
  const auto d = (pred - target).array();
  const auto a = d.abs();
  const Scalar total = (a < Scalar(1)).select(Scalar(0.5) * d.square(), a - Scalar(0.5)).sum();
  if (grad) *grad = (d.max(Scalar(-1)).min(Scalar(1)) / n).matrix();
  return total / n;
}

}  // namespace hyperx::nn

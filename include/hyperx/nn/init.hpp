// Parameter initialisers with PyTorch's semantics (the reference code relies on them).
// Draws are made in double and rounded, so float and double models start from the same
// numbers up to rounding.
#pragma once

#include <cmath>
#include <type_traits>

#include <Eigen/QR>

#include "hyperx/core/error.hpp"
#include "hyperx/core/rng.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::nn::init {

/// Every entry uniform in [-bound, bound).
template <class M>
void uniform(M&& w, double bound, Rng& rng) {
  using S = typename std::remove_cvref_t<M>::Scalar;
  for (Index c = 0; c < w.cols(); ++c)
    for (Index r = 0; r < w.rows(); ++r) w(r, c) = static_cast<S>(rng.uniform(-bound, bound));
}

/// Every entry normal(0, stddev).
template <class M>
void normal(M&& w, double stddev, Rng& rng) {
  using S = typename std::remove_cvref_t<M>::Scalar;
  for (Index c = 0; c < w.cols(); ++c)
    for (Index r = 0; r < w.rows(); ++r) w(r, c) = static_cast<S>(stddev * rng.normal());
}

/// PyTorch's default `nn.Linear` weight init: kaiming_uniform with a = sqrt(5), i.e.
/// U(-b, b) with b = gain * sqrt(3 / fan_in), gain = sqrt(2 / (1 + a^2)), so b = 1/sqrt(fan_in).
/// The weight is out x in, so fan_in is its number of columns.
template <class M>
void kaiming_uniform_linear(M&& w, Rng& rng) {
  uniform(w, 1.0 / std::sqrt(static_cast<double>(w.cols())), rng);
}

/// PyTorch's default `nn.Linear` bias init: U(-1/sqrt(fan_in), 1/sqrt(fan_in)).
template <class M>
void linear_bias(M&& b, Index fan_in, Rng& rng) {
  uniform(b, 1.0 / std::sqrt(static_cast<double>(fan_in)), rng);
}

/// Orthogonal init as `torch.nn.init.orthogonal_`: the Q of the QR decomposition of a
/// standard normal matrix (transposed when it has more columns than rows), with the signs of
/// R's diagonal folded into Q so the result is uniformly distributed, times `gain`.
template <class M>
void orthogonal(M&& w, double gain, Rng& rng) {
  using S = typename std::remove_cvref_t<M>::Scalar;
  const Index rows = w.rows(), cols = w.cols();
  const bool wide = rows < cols;
  const Index m = wide ? cols : rows, n = wide ? rows : cols;  // m >= n
  Matrix<double> a(m, n);
  // Fill in the row-major order of the (rows x cols) tensor, as torch's normal_ does.
  for (Index r = 0; r < rows; ++r)
    for (Index c = 0; c < cols; ++c) (wide ? a(c, r) : a(r, c)) = rng.normal();
  Eigen::HouseholderQR<Matrix<double>> qr(a);
  Matrix<double> q = qr.householderQ() * Matrix<double>::Identity(m, n);
  const Matrix<double> r = qr.matrixQR().topRows(n).template triangularView<Eigen::Upper>();
  for (Index j = 0; j < n; ++j)
    if (r(j, j) < 0) q.col(j) = -q.col(j);
  if (wide)
    w = (gain * q.transpose()).template cast<S>();
  else
    w = (gain * q).template cast<S>();
}

/// The reference policy's `init_normc_`: normal(0, 1) entries, then each row (one output
/// unit's incoming weights) rescaled to norm `gain`: w_ij <- gain * w_ij / ||w_i||.
template <class M>
void normc(M&& w, double gain, Rng& rng) {
  using S = typename std::remove_cvref_t<M>::Scalar;
  normal(w, 1.0, rng);
  for (Index r = 0; r < w.rows(); ++r) {
    const S norm = w.row(r).norm();
    detail::require(norm > S(0), "init::normc: a row drew all zeros");
    w.row(r) *= static_cast<S>(gain) / norm;
  }
}

/// Every entry `value`.
template <class M>
void constant(M&& w, double value) {
  w.setConstant(static_cast<typename std::remove_cvref_t<M>::Scalar>(value));
}

/// Multiply every entry by `scale` (the RND prior network scales all its parameters by 10).
template <class M>
void scale(M&& w, double scale) {
  w *= static_cast<typename std::remove_cvref_t<M>::Scalar>(scale);
}

}  // namespace hyperx::nn::init

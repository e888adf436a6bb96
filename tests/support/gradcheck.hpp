// Finite-difference gradient checks in double precision.
#pragma once

#include <algorithm>
#include <functional>

#include <gtest/gtest.h>

#include <hyperx/core/rng.hpp>
#include <hyperx/core/types.hpp>
#include <hyperx/nn/parameter_arena.hpp>

namespace hyperx::test {

using Mat = Matrix<double>;

/// Central differences of `loss` with respect to every entry of `x` (modified and restored):
///   dL/dx_i ~ (L(x + h e_i) - L(x - h e_i)) / (2 h).
/// In double with h = 1e-6 the truncation error is O(h^2) and rounding O(eps / h): ~1e-10.
template <class X>
Mat numeric_gradient(X& x, const std::function<double()>& loss, double h = 1e-6) {
  Mat g(x.rows(), x.cols());
  for (Index c = 0; c < x.cols(); ++c)
    for (Index r = 0; r < x.rows(); ++r) {
      const double saved = x(r, c);
      x(r, c) = saved + h;
      const double up = loss();
      x(r, c) = saved - h;
      const double down = loss();
      x(r, c) = saved;
      g(r, c) = (up - down) / (2 * h);
    }
  return g;
}

/// ||a - n|| / max(||a||, ||n||): the relative error of one analytic gradient tensor.
inline double relative_error(const Mat& analytic, const Mat& numeric) {
  const double scale = std::max({analytic.norm(), numeric.norm(), 1e-12});
  return (analytic - numeric).norm() / scale;
}

/// A random matrix with entries uniform in [-scale, scale), from a seeded stream.
inline Mat random_matrix(Index rows, Index cols, Rng& rng, double scale = 1.0) {
  Mat m(rows, cols);
  for (Index c = 0; c < cols; ++c)
    for (Index r = 0; r < rows; ++r) m(r, c) = rng.uniform(-scale, scale);
  return m;
}

/// The relative error bound every hand-written backward pass must meet in double.
inline constexpr double kGradTolerance = 1e-6;

/// Checks the accumulated gradient of every tensor in `arena` against central differences
/// of `loss`, naming the tensor on failure. The caller has run backward once after zero_grad.
inline void expect_arena_gradients(nn::ParameterArena<double>& arena,
                                   const std::function<double()>& loss, double h = 1e-6) {
  for (const auto& entry : arena.entries()) {
    auto value = arena.value(entry.param);
    const Mat numeric = numeric_gradient(value, loss, h);
    EXPECT_LT(relative_error(arena.grad(entry.param), numeric), kGradTolerance)
        << "parameter " << entry.name;
  }
}

/// Checks one analytic input gradient against central differences of `loss` in `x`.
template <class X>
void expect_input_gradient(const char* what, X& x, const Mat& analytic,
                           const std::function<double()>& loss) {
  EXPECT_LT(relative_error(analytic, numeric_gradient(x, loss)), kGradTolerance) << what;
}

/// sum(y .* g): a scalar loss whose gradient with respect to y is the given g.
inline double weighted_sum(const Mat& y, const Mat& g) { return (y.array() * g.array()).sum(); }

}  // namespace hyperx::test

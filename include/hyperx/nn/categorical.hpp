// Categorical policy head over logits (n x B), one distribution per column.
#pragma once

#include <span>
#include <vector>

#include "hyperx/core/error.hpp"
#include "hyperx/core/rng.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::nn {

template <class Scalar>
struct Categorical {
  /// log p = logits - logsumexp(logits), per column, computed stably.
  [[nodiscard]] static Matrix<Scalar> log_softmax(const MatrixRef<Scalar>& logits) {
    detail::require(logits.rows() > 0, "Categorical: expected at least one category");
    const RowVector<Scalar> max = logits.colwise().maxCoeff();
    Matrix<Scalar> shifted = logits - max.replicate(logits.rows(), 1);
    const RowVector<Scalar> lse = shifted.array().exp().colwise().sum().log().matrix();
    shifted -= lse.replicate(logits.rows(), 1);
    return shifted;
  }

  /// log p(a_b) for each column b.
  [[nodiscard]] static RowVector<Scalar> log_prob(const MatrixRef<Scalar>& logits,
                                                  std::span<const Index> actions) {
    check_actions(logits, actions);
    const Matrix<Scalar> lp = log_softmax(logits);
    RowVector<Scalar> out(logits.cols());
    for (Index b = 0; b < logits.cols(); ++b) out(b) = lp(actions[static_cast<std::size_t>(b)], b);
    return out;
  }

  /// H = -sum_i p_i log p_i per column.
  [[nodiscard]] static RowVector<Scalar> entropy(const MatrixRef<Scalar>& logits) {
    const Matrix<Scalar> lp = log_softmax(logits);
    return -(lp.array().exp() * lp.array()).colwise().sum().matrix();
  }

  /// One draw per column by inverting the CDF with a uniform from `rng`.
  [[nodiscard]] static std::vector<Index> sample(const MatrixRef<Scalar>& logits, Rng& rng) {
    const Matrix<Scalar> p = log_softmax(logits).array().exp().matrix();
    std::vector<Index> out(static_cast<std::size_t>(logits.cols()));
    for (Index b = 0; b < logits.cols(); ++b) {
      const double u = rng.uniform();
      double cdf = 0;
      Index a = logits.rows() - 1;  // guards against rounding leaving cdf < u at the end
      for (Index i = 0; i < logits.rows(); ++i) {
        cdf += static_cast<double>(p(i, b));
        if (u < cdf) {
          a = i;
          break;
        }
      }
      out[static_cast<std::size_t>(b)] = a;
    }
    return out;
  }

  /// The most likely category per column (the first on ties).
  [[nodiscard]] static std::vector<Index> mode(const MatrixRef<Scalar>& logits) {
    std::vector<Index> out(static_cast<std::size_t>(logits.cols()));
    for (Index b = 0; b < logits.cols(); ++b)
      logits.col(b).maxCoeff(&out[static_cast<std::size_t>(b)]);
    return out;
  }

  /// Gradient with respect to the logits of  sum_b dlogp_b log p(a_b) + dentropy_b H_b:
  ///   d log p(a) / d l_j = [j = a] - p_j,    d H / d l_j = -p_j (log p_j + H).
  [[nodiscard]] static Matrix<Scalar> backward(
      const MatrixRef<Scalar>& logits, std::span<const Index> actions,
      const Eigen::Ref<const RowVector<Scalar>>& dlogp,
      const Eigen::Ref<const RowVector<Scalar>>& dentropy) {
    check_actions(logits, actions);
    detail::require_shape("Categorical::backward: dlogp", dlogp, 1, logits.cols());
    detail::require_shape("Categorical::backward: dentropy", dentropy, 1, logits.cols());
    const Matrix<Scalar> lp = log_softmax(logits);
    const Matrix<Scalar> p = lp.array().exp().matrix();
    const RowVector<Scalar> h = -(p.array() * lp.array()).colwise().sum().matrix();
    Matrix<Scalar> g(logits.rows(), logits.cols());
    for (Index b = 0; b < logits.cols(); ++b) {
      g.col(b) = -dlogp(b) * p.col(b) -
                 dentropy(b) * (p.col(b).array() * (lp.col(b).array() + h(b))).matrix();
      g(actions[static_cast<std::size_t>(b)], b) += dlogp(b);
    }
    return g;
  }

 private:
  static void check_actions(const MatrixRef<Scalar>& logits, std::span<const Index> actions) {
    detail::require(static_cast<Index>(actions.size()) == logits.cols(),
                    "Categorical: expected one action per column (", logits.cols(), "), got ",
                    actions.size());
    for (std::size_t b = 0; b < actions.size(); ++b)
      detail::require(actions[b] >= 0 && actions[b] < logits.rows(), "Categorical: actions[", b,
                      "] = ", actions[b], " is outside [0, ", logits.rows(), ")");
  }
};

}  // namespace hyperx::nn

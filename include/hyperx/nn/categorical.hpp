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
    Workspace w;
    log_softmax(logits, w);
    return w.lp;
  }

  /// What the in-place forms compute on the way (caller-owned, reused across calls).
  struct Workspace {
    Matrix<Scalar> lp;  ///< log_softmax of the logits
    RowVector<Scalar> max, lse;
    Matrix<Scalar> p;     ///< backward: the probabilities
    RowVector<Scalar> h;  ///< backward: the entropies
  };
  /// w.lp = log_softmax(logits).
  static void log_softmax(const MatrixRef<Scalar>& logits, Workspace& w) {
    detail::require(logits.rows() > 0, "Categorical: expected at least one category");
    w.max = logits.colwise().maxCoeff();
    w.lp = logits - w.max.replicate(logits.rows(), 1);
    w.lse = w.lp.array().exp().colwise().sum().log().matrix();
    w.lp -= w.lse.replicate(logits.rows(), 1);
  }

  /// log p(a_b) for each column b.
  [[nodiscard]] static RowVector<Scalar> log_prob(const MatrixRef<Scalar>& logits,
                                                  std::span<const Index> actions) {
    Workspace w;
    RowVector<Scalar> out;
    log_prob(logits, actions, out, w);
    return out;
  }
  static void log_prob(const MatrixRef<Scalar>& logits, std::span<const Index> actions,
                       RowVector<Scalar>& out, Workspace& w) {
    check_actions(logits, actions);
    log_softmax(logits, w);
    out.resize(logits.cols());
    for (Index b = 0; b < logits.cols(); ++b)
      out(b) = w.lp(actions[static_cast<std::size_t>(b)], b);
  }

  /// H = -sum_i p_i log p_i per column.
  [[nodiscard]] static RowVector<Scalar> entropy(const MatrixRef<Scalar>& logits) {
    Workspace w;
    RowVector<Scalar> out;
    entropy(logits, out, w);
    return out;
  }
  static void entropy(const MatrixRef<Scalar>& logits, RowVector<Scalar>& out, Workspace& w) {
    log_softmax(logits, w);
    out = -(w.lp.array().exp() * w.lp.array()).colwise().sum().matrix();
  }

  /// One draw per column by inverting the CDF with a uniform from `rng`.
  [[nodiscard]] static std::vector<Index> sample(const MatrixRef<Scalar>& logits, Rng& rng) {
    Workspace w;
    std::vector<Index> out;
    sample(logits, rng, out, w);
    return out;
  }
  static void sample(const MatrixRef<Scalar>& logits, Rng& rng, std::vector<Index>& out,
                     Workspace& w) {
    log_softmax(logits, w);
    w.lp = w.lp.array().exp().matrix();  // now the probabilities
    const Matrix<Scalar>& p = w.lp;
    out.resize(static_cast<std::size_t>(logits.cols()));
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
  }

  /// The most likely category per column (the first on ties).
  [[nodiscard]] static std::vector<Index> mode(const MatrixRef<Scalar>& logits) {
    std::vector<Index> out;
    mode(logits, out);
    return out;
  }
  static void mode(const MatrixRef<Scalar>& logits, std::vector<Index>& out) {
    out.resize(static_cast<std::size_t>(logits.cols()));
    for (Index b = 0; b < logits.cols(); ++b)
      logits.col(b).maxCoeff(&out[static_cast<std::size_t>(b)]);
  }

  /// Gradient with respect to the logits of  sum_b dlogp_b log p(a_b) + dentropy_b H_b:
  ///   d log p(a) / d l_j = [j = a] - p_j,    d H / d l_j = -p_j (log p_j + H).
  [[nodiscard]] static Matrix<Scalar> backward(
      const MatrixRef<Scalar>& logits, std::span<const Index> actions,
      const Eigen::Ref<const RowVector<Scalar>>& dlogp,
      const Eigen::Ref<const RowVector<Scalar>>& dentropy) {
    Workspace w;
    Matrix<Scalar> g;
    backward(logits, actions, dlogp, dentropy, g, w);
    return g;
  }
  /// The same into `g` (its storage reused).
  static void backward(const MatrixRef<Scalar>& logits, std::span<const Index> actions,
                       const Eigen::Ref<const RowVector<Scalar>>& dlogp,
                       const Eigen::Ref<const RowVector<Scalar>>& dentropy, Matrix<Scalar>& g,
                       Workspace& w) {
    check_actions(logits, actions);
    detail::require_shape("Categorical::backward: dlogp", dlogp, 1, logits.cols());
    detail::require_shape("Categorical::backward: dentropy", dentropy, 1, logits.cols());
    log_softmax(logits, w);
    const Matrix<Scalar>& lp = w.lp;
    w.p = lp.array().exp().matrix();
    const Matrix<Scalar>& p = w.p;
    w.h = -(p.array() * lp.array()).colwise().sum().matrix();
    const RowVector<Scalar>& h = w.h;
    g.resize(logits.rows(), logits.cols());
    for (Index b = 0; b < logits.cols(); ++b) {
      g.col(b) = -dlogp(b) * p.col(b) -
                 dentropy(b) * (p.col(b).array() * (lp.col(b).array() + h(b))).matrix();
      g(actions[static_cast<std::size_t>(b)], b) += dlogp(b);
    }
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

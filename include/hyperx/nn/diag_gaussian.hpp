// Diagonal Gaussian policy head with a learned, state-independent log standard deviation.
#pragma once

#include <cmath>
#include <numbers>
#include <string>

#include "hyperx/core/error.hpp"
#include "hyperx/core/rng.hpp"
#include "hyperx/core/types.hpp"
#include "hyperx/nn/init.hpp"
#include "hyperx/nn/parameter_arena.hpp"

namespace hyperx::nn {

/// pi(a | s) = N(mean(s), diag(sigma^2)) with sigma = max(min_std, exp(log_std)).
///
/// The mean comes from the network (A x B); log_std (A) is a parameter of this head,
/// initialised to log(init_std). Where sigma is clamped at min_std its gradient is zero.
template <class Scalar>
class DiagGaussian {
 public:
  DiagGaussian(ParameterArena<Scalar>& arena, const std::string& name, Index action_dim,
               double init_std = 1.0, double min_std = 1e-6)
      : arena_(&arena), min_std_(static_cast<Scalar>(min_std)) {
    detail::require_positive("DiagGaussian: action_dim", action_dim);
    detail::require(init_std > 0 && std::isfinite(init_std),
                    "DiagGaussian: init_std must be positive and finite, got ", init_std);
    detail::require(min_std >= 0, "DiagGaussian: min_std must be >= 0, got ", min_std);
    typename ParameterArena<Scalar>::GroupScope scope(arena, name);
    log_std_ = arena.add("log_std", action_dim, 1);
    init::constant(arena.value(log_std_), std::log(init_std));
  }

  [[nodiscard]] Index action_dim() const { return log_std_.rows; }
  [[nodiscard]] MatrixMap<Scalar> log_std() { return arena_->value(log_std_); }

  /// What the in-place forms compute on the way (caller-owned, reused across calls).
  struct Workspace {
    Vector<Scalar> sigma;
    Eigen::Array<Scalar, Eigen::Dynamic, 1> inv;
    Matrix<Scalar> u;
    Vector<Scalar> dls;  ///< backward: dL/dlog_std before the clamp mask
  };

  /// sigma per action dimension, after the min_std clamp.
  [[nodiscard]] Vector<Scalar> stddev() const {
    Vector<Scalar> sigma;
    stddev(sigma);
    return sigma;
  }
  void stddev(Vector<Scalar>& sigma) const {
    sigma = carena().value(log_std_).col(0).array().exp().max(min_std_).matrix();
  }

  /// log pi(a | s) per column: sum_i [ -((a_i - mu_i) / sigma_i)^2 / 2 - log sigma_i - log(2 pi) /
  /// 2 ].
  [[nodiscard]] RowVector<Scalar> log_prob(const MatrixRef<Scalar>& mean,
                                           const MatrixRef<Scalar>& actions) const {
    Workspace w;
    RowVector<Scalar> out;
    log_prob(mean, actions, out, w);
    return out;
  }
  void log_prob(const MatrixRef<Scalar>& mean, const MatrixRef<Scalar>& actions,
                RowVector<Scalar>& out, Workspace& w) const {
    check(mean, "log_prob: mean");
    detail::require_shape("DiagGaussian::log_prob: actions", actions, mean.rows(), mean.cols());
    stddev(w.sigma);
    w.inv = w.sigma.array().inverse();
    const Scalar log_norm =
        w.sigma.array().log().sum() + Scalar(0.5) * log2pi() * Scalar(action_dim());
    w.u = ((actions - mean).array().colwise() * w.inv).matrix();
    out = (Scalar(-0.5) * w.u.array().square().colwise().sum()).matrix().array() - log_norm;
  }

  /// Entropy per sample (the same for every state): sum_i [ 1/2 + log(2 pi)/2 + log sigma_i ].
  [[nodiscard]] Scalar entropy() const {
    Workspace w;
    return entropy(w);
  }
  [[nodiscard]] Scalar entropy(Workspace& w) const {
    stddev(w.sigma);
    return (Scalar(0.5) + Scalar(0.5) * log2pi()) * Scalar(action_dim()) +
           w.sigma.array().log().sum();
  }

  /// a = mean + sigma * eps, eps ~ N(0, I).
  [[nodiscard]] Matrix<Scalar> sample(const MatrixRef<Scalar>& mean, Rng& rng) const {
    Workspace w;
    Matrix<Scalar> a;
    sample(mean, rng, a, w);
    return a;
  }
  void sample(const MatrixRef<Scalar>& mean, Rng& rng, Matrix<Scalar>& a, Workspace& w) const {
    check(mean, "sample: mean");
    stddev(w.sigma);
    a.resize(mean.rows(), mean.cols());
    for (Index c = 0; c < a.cols(); ++c)
      for (Index r = 0; r < a.rows(); ++r)
        a(r, c) = mean(r, c) + w.sigma(r) * static_cast<Scalar>(rng.normal());
  }

  /// The deterministic action: the mean.
  [[nodiscard]] Matrix<Scalar> mode(const MatrixRef<Scalar>& mean) const { return mean; }

  /// Backward of  L = sum_b dlogp_b log pi(a_b | s_b) + dentropy * B * entropy:
  ///   dL/dmu = dlogp * (a - mu) / sigma^2   (into `dmean`, when not null),
  ///   dL/dlog_std_i += sum_b dlogp_b (((a - mu)/sigma)^2 - 1) + B dentropy  (accumulated; zero
  ///   where sigma is clamped).
  /// `dentropy` is the upstream gradient of each sample's entropy, so a loss with the mean
  /// entropy over the batch passes its coefficient divided by B.
  void backward(const MatrixRef<Scalar>& mean, const MatrixRef<Scalar>& actions,
                const Eigen::Ref<const RowVector<Scalar>>& dlogp, Scalar dentropy,
                Matrix<Scalar>* dmean) {
    Workspace w;
    backward(mean, actions, dlogp, dentropy, dmean, w);
  }
  /// The same with its intermediate values in `w`.
  void backward(const MatrixRef<Scalar>& mean, const MatrixRef<Scalar>& actions,
                const Eigen::Ref<const RowVector<Scalar>>& dlogp, Scalar dentropy,
                Matrix<Scalar>* dmean, Workspace& w) {
    backward(mean, actions, dlogp, dentropy, dmean, w, arena_->gradient_target());
  }
  /// The same, accumulating the log_std gradient into `grads` (see GradientTarget).
  void backward(const MatrixRef<Scalar>& mean, const MatrixRef<Scalar>& actions,
                const Eigen::Ref<const RowVector<Scalar>>& dlogp, Scalar dentropy,
                Matrix<Scalar>* dmean, Workspace& w, const GradientTarget<Scalar>& grads) {
    check(mean, "backward: mean");
    detail::require_shape("DiagGaussian::backward: actions", actions, mean.rows(), mean.cols());
    detail::require_shape("DiagGaussian::backward: dlogp", dlogp, 1, mean.cols());
    stddev(w.sigma);
    w.inv = w.sigma.array().inverse();
    w.u = ((actions - mean).array().colwise() * w.inv).matrix();
    if (dmean) *dmean = ((w.u.array().colwise() * w.inv).matrix() * dlogp.asDiagonal());
    w.dls.noalias() = (w.u.array().square() - Scalar(1)).matrix() * dlogp.transpose();
    w.dls.array() += dentropy * Scalar(mean.cols());
    const auto ls = arena_->value(log_std_).col(0).array();
    grads(log_std_).col(0).array() += (ls.exp() >= min_std_).select(w.dls.array(), Scalar(0));
  }

 private:
  using Array = Eigen::Array<Scalar, Eigen::Dynamic, 1>;
  static constexpr Scalar log2pi() {
    return static_cast<Scalar>(1.8378770664093454835606594728112);  // log(2 pi)
  }
  void check(const MatrixRef<Scalar>& mean, const char* what) const {
    if (mean.rows() != action_dim())  // the message is built only for the error
      detail::require_rows((std::string("DiagGaussian::") + what).c_str(), mean, action_dim());
  }
  [[nodiscard]] const ParameterArena<Scalar>& carena() const { return *arena_; }

  ParameterArena<Scalar>* arena_;
  Param log_std_;
  Scalar min_std_;
};

}  // namespace hyperx::nn

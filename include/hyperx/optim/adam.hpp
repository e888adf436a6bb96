// Adam (Kingma and Ba, 2015) with PyTorch's semantics, so a run matches torch.optim.Adam.
#pragma once

#include <cmath>

#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx::optim {

/// Hyper-parameters of Adam; defaults as torch.optim.Adam except eps = 1e-8 written out.
struct AdamOptions {
  double lr = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;

  void validate() const {
    detail::require(lr >= 0 && std::isfinite(lr), "Adam: lr must be finite and >= 0, got ", lr);
    detail::require(beta1 >= 0 && beta1 < 1, "Adam: beta1 must be in [0, 1), got ", beta1);
    detail::require(beta2 >= 0 && beta2 < 1, "Adam: beta2 must be in [0, 1), got ", beta2);
    detail::require(eps > 0 && std::isfinite(eps), "Adam: eps must be finite and > 0, got ", eps);
  }
};

/// Adam over one flat parameter vector (a model's arena). With g the gradient at step t:
///   m <- beta1 m + (1 - beta1) g,    v <- beta2 v + (1 - beta2) g^2,
///   theta <- theta - (lr / (1 - beta1^t)) m / (sqrt(v) / sqrt(1 - beta2^t) + eps),
/// evaluated in the same order as torch, so float results agree with it to rounding.
template <class Scalar>
class Adam {
 public:
  using Options = AdamOptions;

  explicit Adam(Index size, Options options = {})
      : options_(options), m_(Vector<Scalar>::Zero(size)), v_(Vector<Scalar>::Zero(size)) {
    detail::require(size >= 0, "Adam: size must be >= 0, got ", size);
    options_.validate();
  }

  /// One update of `values` from `grads` (both of the size given at construction).
  template <class Values, class Grads>
  void step(Eigen::MatrixBase<Values>& values, const Eigen::MatrixBase<Grads>& grads) {
    detail::require_shape("Adam::step: values", values, m_.size(), 1);
    detail::require_shape("Adam::step: grads", grads, m_.size(), 1);
    ++t_;
    const Scalar b1 = static_cast<Scalar>(options_.beta1), b2 = static_cast<Scalar>(options_.beta2);
    const double bias1 = 1.0 - std::pow(options_.beta1, static_cast<double>(t_));
    const double bias2 = 1.0 - std::pow(options_.beta2, static_cast<double>(t_));
    const Scalar step_size = static_cast<Scalar>(options_.lr / bias1);
    const Scalar bias2_sqrt = static_cast<Scalar>(std::sqrt(bias2));
    const Scalar eps = static_cast<Scalar>(options_.eps);
    m_ = b1 * m_ + (Scalar(1) - b1) * grads;
    v_.array() = b2 * v_.array() + (Scalar(1) - b2) * grads.array().square();
    values.array() -= step_size * m_.array() / (v_.array().sqrt() / bias2_sqrt + eps);
  }

  /// Overload for temporaries such as Eigen::Map views.
  template <class Values, class Grads>
  void step(Eigen::MatrixBase<Values>&& values, const Eigen::MatrixBase<Grads>& grads) {
    step(values, grads);
  }

  [[nodiscard]] double learning_rate() const { return options_.lr; }
  void set_learning_rate(double lr) {
    detail::require(lr >= 0 && std::isfinite(lr), "Adam: lr must be finite and >= 0, got ", lr);
    options_.lr = lr;
  }
  [[nodiscard]] const Options& options() const { return options_; }

  /// The optimizer state, for checkpoints: steps taken and both moment estimates.
  [[nodiscard]] long long steps() const { return t_; }
  [[nodiscard]] const Vector<Scalar>& first_moment() const { return m_; }
  [[nodiscard]] const Vector<Scalar>& second_moment() const { return v_; }
  void set_state(long long steps, const Vector<Scalar>& m, const Vector<Scalar>& v) {
    detail::require(steps >= 0, "Adam::set_state: steps must be >= 0, got ", steps);
    detail::require_shape("Adam::set_state: first moment", m, m_.size(), 1);
    detail::require_shape("Adam::set_state: second moment", v, v_.size(), 1);
    t_ = steps;
    m_ = m;
    v_ = v;
  }

  /// Saves or restores the steps taken, both moments and the (possibly annealed) learning rate;
  /// the other options are the constructor's (see core/archive.hpp).
  /// More steps than any run takes (10^12): a larger count in a checkpoint is corrupt.
  static constexpr long long max_steps = 1'000'000'000'000;

  template <class Archive>
  void serialize(Archive& ar) {
    ar("lr", options_.lr);
    ar("t", t_);
    ar("m", m_);
    ar("v", v_);
    if constexpr (!Archive::saving) {
      options_.validate();
      detail::require(t_ >= 0 && t_ <= max_steps, "Adam: the checkpoint holds a step count of ", t_,
                      ", expected one in [0, ", max_steps, "]");
      detail::require(m_.allFinite() && v_.allFinite() && (v_.array() >= 0).all(),
                      "Adam: the checkpoint holds non-finite moments or a negative second moment");
    }
  }

 private:
  Options options_;
  Vector<Scalar> m_;
  Vector<Scalar> v_;
  long long t_ = 0;
};

}  // namespace hyperx::optim

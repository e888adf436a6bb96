// Fully connected layer y = W x + b, one sample per column.
#pragma once

#include <string>

#include "hyperx/core/error.hpp"
#include "hyperx/core/rng.hpp"
#include "hyperx/core/types.hpp"
#include "hyperx/nn/gemm.hpp"
#include "hyperx/nn/init.hpp"
#include "hyperx/nn/parameter_arena.hpp"

namespace hyperx::nn {

template <class Scalar>
class Linear {
 public:
  /// Registers "<name>.weight" (out x in) and "<name>.bias" (out) in `arena` and initialises
  /// them as PyTorch's nn.Linear does (see `reset_parameters`).
  Linear(ParameterArena<Scalar>& arena, const std::string& name, Index in_features,
         Index out_features, Rng& rng)
      : arena_(&arena) {
    detail::require_positive("Linear: in_features", in_features);
    detail::require_positive("Linear: out_features", out_features);
    typename ParameterArena<Scalar>::GroupScope scope(arena, name);
    weight_ = arena.add("weight", out_features, in_features);
    bias_ = arena.add("bias", out_features, 1);
    reset_parameters(rng);
  }

  /// W ~ U(-1/sqrt(in), 1/sqrt(in)) (kaiming-uniform, a = sqrt(5)); b ~ U(-1/sqrt(in), 1/sqrt(in)).
  void reset_parameters(Rng& rng) {
    init::kaiming_uniform_linear(weight(), rng);
    init::linear_bias(bias(), in_features(), rng);
  }

  [[nodiscard]] Index in_features() const { return weight_.cols; }
  [[nodiscard]] Index out_features() const { return weight_.rows; }

  [[nodiscard]] MatrixMap<Scalar> weight() { return arena_->value(weight_); }
  [[nodiscard]] ConstMatrixMap<Scalar> weight() const { return cthis().value(weight_); }
  [[nodiscard]] MatrixMap<Scalar> bias() { return arena_->value(bias_); }
  [[nodiscard]] ConstMatrixMap<Scalar> bias() const { return cthis().value(bias_); }
  [[nodiscard]] MatrixMap<Scalar> weight_grad() { return arena_->grad(weight_); }
  [[nodiscard]] MatrixMap<Scalar> bias_grad() { return arena_->grad(bias_); }
  /// The arena's gradients as a backward target.
  [[nodiscard]] GradientTarget<Scalar> arena_gradient_target() { return arena_->gradient_target(); }

  /// y = W x + b for a batch x (in x B); y (a matrix, or a row vector for one output) is
  /// resized to out x B, which reuses its storage when the size is unchanged.
  template <class Out>
  void forward(const MatrixRef<Scalar>& x, Eigen::PlainObjectBase<Out>& y) const {
    detail::require_rows("Linear::forward: input", x, in_features());
    y.resize(out_features(), x.cols());
    gemm(y.derived(), weight(), x);
    y.colwise() += bias().col(0);
  }

  [[nodiscard]] Matrix<Scalar> forward(const MatrixRef<Scalar>& x) const {
    Matrix<Scalar> y;
    forward(x, y);
    return y;
  }

  /// Given the forward input x and dL/dy, accumulates dL/dW += dy x^T and dL/db += sum_cols dy,
  /// and, when `dx` is not null, sets dL/dx = W^T dy.
  void backward(const MatrixRef<Scalar>& x, const MatrixRef<Scalar>& dy, Matrix<Scalar>* dx) {
    backward(x, dy, dx, arena_->gradient_target());
  }
  /// The same, accumulating the parameter gradients into `grads` (see GradientTarget).
  void backward(const MatrixRef<Scalar>& x, const MatrixRef<Scalar>& dy, Matrix<Scalar>* dx,
                const GradientTarget<Scalar>& grads) {
    detail::require_rows("Linear::backward: input", x, in_features());
    detail::require_shape("Linear::backward: output gradient", dy, out_features(), x.cols());
    gemm_add(grads(weight_), dy, x.transpose());
    grads(bias_) += dy.rowwise().sum();
    if (dx) gemm(*dx, weight().transpose(), dy);
  }

  /// The layer's parameters occupy [parameters_begin(), parameters_end()) of its arena.
  [[nodiscard]] Index parameters_begin() const { return weight_.offset; }
  [[nodiscard]] Index parameters_end() const { return bias_.offset + bias_.size(); }

 private:
  [[nodiscard]] const ParameterArena<Scalar>& cthis() const { return *arena_; }

  ParameterArena<Scalar>* arena_;
  Param weight_;
  Param bias_;
};

}  // namespace hyperx::nn

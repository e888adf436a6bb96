// One-layer ReLU feature extractor for an input of the belief model (action, state, reward).
#pragma once

#include <optional>
#include <string>

#include "hyperx/nn/activation.hpp"
#include "hyperx/nn/linear.hpp"

namespace hyperx::vae {

/// e = relu(W x + b). An output size of 0 drops the input: no parameters, 0-row output (the
/// grid-world preset embeds no actions).
template <class Scalar>
class FeatureExtractor {
 public:
  FeatureExtractor(nn::ParameterArena<Scalar>& arena, const std::string& name, Index in_features,
                   Index out_features, Rng& rng) {
    detail::require(out_features >= 0, "FeatureExtractor(\"", name,
                    "\"): expected a size >= 0, got ", out_features);
    if (out_features > 0) fc_.emplace(arena, name, in_features, out_features, rng);
  }

  [[nodiscard]] Index out_features() const { return fc_ ? fc_->out_features() : 0; }

  void forward(const MatrixRef<Scalar>& x, Matrix<Scalar>& e) const {
    if (!fc_) {
      e.resize(0, x.cols());
      return;
    }
    fc_->forward(x, e);
    nn::activate(nn::Activation::ReLU, e);
  }

  /// Accumulates the parameter gradients from dL/de (overwritten by the ReLU mask).
  void backward(const MatrixRef<Scalar>& x, const Matrix<Scalar>& e, Matrix<Scalar>& de) {
    if (!fc_) return;
    nn::activation_backward(nn::Activation::ReLU, e, de);
    fc_->backward(x, de, nullptr);
  }

  /// Also returns dL/dx.
  void backward(const MatrixRef<Scalar>& x, const Matrix<Scalar>& e, Matrix<Scalar>& de,
                Matrix<Scalar>& dx) {
    if (!fc_) {
      dx = Matrix<Scalar>::Zero(x.rows(), x.cols());
      return;
    }
    nn::activation_backward(nn::Activation::ReLU, e, de);
    fc_->backward(x, de, &dx);
  }

 private:
  std::optional<nn::Linear<Scalar>> fc_;
};

}  // namespace hyperx::vae

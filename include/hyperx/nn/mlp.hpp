// Multi-layer perceptron: Linear layers with an activation between them.
#pragma once

#include <string>
#include <vector>

#include "hyperx/core/error.hpp"
#include "hyperx/nn/activation.hpp"
#include "hyperx/nn/linear.hpp"

namespace hyperx::nn {

/// The activations of one forward pass, kept for the backward pass; owned by the caller.
template <class Scalar>
struct MlpCache {
  std::vector<Matrix<Scalar>> a;  ///< a[0] = input, a[l] = output of layer l (after activation)
  std::vector<Matrix<Scalar>> d;  ///< backward: d[l] = dL/d(output of layer l), one per layer
  /// a[0], for the caller to fill before forward_cached; the other entries keep their storage.
  Matrix<Scalar>& input() {
    if (a.empty()) a.resize(1);
    return a[0];
  }
};

/// widths = {in, h_1, ..., h_k, out}: k + 1 Linear layers, `hidden` after each but the last,
/// `output` after the last (Identity by default; the reference policy uses tanh throughout).
template <class Scalar>
class Mlp {
 public:
  Mlp(ParameterArena<Scalar>& arena, const std::string& name, const std::vector<Index>& widths,
      Activation hidden, Rng& rng, Activation output = Activation::Identity)
      : hidden_(hidden), output_(output) {
    detail::require(widths.size() >= 2, "Mlp(\"", name,
                    "\"): widths must hold at least the input and output sizes, got ",
                    widths.size(), " entries");
    for (std::size_t i = 0; i < widths.size(); ++i)
      detail::require(widths[i] > 0, "Mlp(\"", name, "\"): widths[", i, "] must be positive, got ",
                      widths[i]);
    typename ParameterArena<Scalar>::GroupScope scope(arena, name);
    layers_.reserve(widths.size() - 1);
    for (std::size_t l = 0; l + 1 < widths.size(); ++l)
      layers_.emplace_back(arena, "fc" + std::to_string(l), widths[l], widths[l + 1], rng);
  }

  [[nodiscard]] Index in_features() const { return layers_.front().in_features(); }
  [[nodiscard]] Index out_features() const { return layers_.back().out_features(); }
  [[nodiscard]] std::size_t num_layers() const { return layers_.size(); }
  [[nodiscard]] Linear<Scalar>& layer(std::size_t l) { return layers_.at(l); }
  [[nodiscard]] const Linear<Scalar>& layer(std::size_t l) const { return layers_.at(l); }
  /// The parameters of all layers occupy [parameters_begin(), parameters_end()) of the arena.
  [[nodiscard]] Index parameters_begin() const { return layers_.front().parameters_begin(); }
  [[nodiscard]] Index parameters_end() const { return layers_.back().parameters_end(); }
  [[nodiscard]] Activation activation_of(std::size_t l) const {
    return l + 1 == layers_.size() ? output_ : hidden_;
  }

  /// Forward pass keeping what backward needs; returns the output (cache.a.back()).
  const Matrix<Scalar>& forward(const MatrixRef<Scalar>& x, MlpCache<Scalar>& cache) const {
    detail::require_rows("Mlp::forward: input", x, in_features());
    cache.a.resize(layers_.size() + 1);
    cache.a[0] = x;
    return forward_cached(cache);
  }

  /// Forward pass from cache.a[0], which the caller has filled (saves copying a large input
  /// that was built in place); returns the output.
  const Matrix<Scalar>& forward_cached(MlpCache<Scalar>& cache) const {
    detail::require(!cache.a.empty() && cache.a[0].rows() == in_features(),
                    "Mlp::forward_cached: cache.a[0] must hold the input (", in_features(),
                    " rows)");
    cache.a.resize(layers_.size() + 1);
    for (std::size_t l = 0; l < layers_.size(); ++l) {
      layers_[l].forward(cache.a[l], cache.a[l + 1]);
      activate(activation_of(l), cache.a[l + 1]);
    }
    return cache.a.back();
  }

  /// Forward pass for inference only.
  [[nodiscard]] Matrix<Scalar> forward(const MatrixRef<Scalar>& x) const {
    detail::require_rows("Mlp::forward: input", x, in_features());
    Matrix<Scalar> in = x, out;
    for (std::size_t l = 0; l < layers_.size(); ++l) {
      layers_[l].forward(in, out);
      activate(activation_of(l), out);
      in.swap(out);
    }
    return in;
  }

  /// Backward pass from dL/d(output): accumulates every layer's parameter gradients and,
  /// when `dx` is not null, sets dL/d(input).
  void backward(const MatrixRef<Scalar>& dy, MlpCache<Scalar>& cache, Matrix<Scalar>* dx) {
    backward(dy, cache, dx, layers_.front().arena_gradient_target());
  }
  /// The same, accumulating the parameter gradients into `grads` (see GradientTarget).
  void backward(const MatrixRef<Scalar>& dy, MlpCache<Scalar>& cache, Matrix<Scalar>* dx,
                const GradientTarget<Scalar>& grads) {
    detail::require(cache.a.size() == layers_.size() + 1,
                    "Mlp::backward: the cache does not come from this Mlp's forward pass");
    detail::require_shape("Mlp::backward: output gradient", dy, out_features(),
                          cache.a.back().cols());
    cache.d.resize(layers_.size());  // one matrix per layer: each keeps its shape
    cache.d.back() = dy;
    for (std::size_t l = layers_.size(); l-- > 0;) {
      activation_backward(activation_of(l), cache.a[l + 1], cache.d[l]);
      Matrix<Scalar>* down = l > 0 ? &cache.d[l - 1] : dx;
      layers_[l].backward(cache.a[l], cache.d[l], down, grads);
    }
  }

 private:
  std::vector<Linear<Scalar>> layers_;
  Activation hidden_;
  Activation output_;
};

}  // namespace hyperx::nn

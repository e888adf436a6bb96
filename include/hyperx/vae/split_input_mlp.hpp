// A decoder MLP on [z; e] evaluated over many (latent, transition) pairs at once, with the
// first layer factorised so that no pair's input is ever materialised.
#pragma once

#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include "hyperx/nn/mlp.hpp"

namespace hyperx::vae {

/// The (latent column, transition column, weight) pairs a decoder is evaluated on: for the
/// ELBO, every ELBO term t of a trajectory against every transition k of it.
template <class Scalar>
struct DecodePairs {
  std::vector<Index> z;        ///< column of the latent sample
  std::vector<Index> e;        ///< column of the embedded transition (and of its target)
  std::vector<Scalar> weight;  ///< weight of the pair's loss in the total
  [[nodiscard]] Index size() const { return static_cast<Index>(z.size()); }
  void push(Index zc, Index ec, Scalar w) {
    z.push_back(zc);
    e.push_back(ec);
    weight.push_back(w);
  }
};

/// y = MLP([z; e]) with ReLU hidden layers and a linear output, where the first layer
/// W [z; e] + b = W_z z + (W_e e + b).
///
/// Evaluated on pairs (z_j, e_j): with A = W_z Z (one column per latent) and C = W_e E + b (one
/// column per transition), the first pre-activation of pair j is A(:, z_j) + C(:, e_j), so the
/// first layer costs one small GEMM per side instead of one GEMM over all pairs. The pairs are
/// processed in chunks (forward, loss and backward fused per chunk) so the working set stays
/// in cache; the backward scatters the chunk's first-layer gradient into dA and dC, and
/// dW_z = dA Z^T, dW_e = dC E^T are again small GEMMs.
template <class Scalar>
class SplitInputMlp {
 public:
  static constexpr Index chunk = 8192;  ///< pairs per fused block

  SplitInputMlp(nn::ParameterArena<Scalar>& arena, const std::string& name, Index latent_dim,
                Index embed_dim, const std::vector<Index>& hidden, Index out_dim, Rng& rng)
      : latent_dim_(latent_dim), embed_dim_(embed_dim), out_dim_(out_dim) {
    detail::require_positive("SplitInputMlp: latent_dim", latent_dim);
    detail::require(embed_dim >= 0, "SplitInputMlp: embed_dim must be >= 0, got ", embed_dim);
    detail::require_positive("SplitInputMlp: out_dim", out_dim);
    typename nn::ParameterArena<Scalar>::GroupScope scope(arena, name);
    first_.emplace(arena, "fc0", latent_dim + embed_dim, hidden.empty() ? out_dim : hidden.front(),
                   rng);
    if (!hidden.empty()) {
      std::vector<Index> widths(hidden.begin(), hidden.end());
      widths.push_back(out_dim);
      rest_.emplace(arena, "rest", widths, nn::Activation::ReLU, rng);
    }
  }

  [[nodiscard]] Index latent_dim() const { return latent_dim_; }
  [[nodiscard]] Index embed_dim() const { return embed_dim_; }
  [[nodiscard]] Index out_dim() const { return out_dim_; }
  [[nodiscard]] nn::Linear<Scalar>& first() { return *first_; }

  /// Weighted squared error  L = sum_j w_j mean_d (y_j - target(:, e_j))_d^2  over the pairs.
  /// Accumulates `scale` times the gradients: into the parameters, and into dZ and dE (when not
  /// null; sized like Z and E). Z: latent_dim x NZ, E: embed_dim x NE, target: out x NE.
  Scalar weighted_mse(const MatrixRef<Scalar>& Z, const MatrixRef<Scalar>& E,
                      const MatrixRef<Scalar>& target, const DecodePairs<Scalar>& pairs,
                      Matrix<Scalar>* dZ, Matrix<Scalar>* dE, Scalar scale = 1) {
    check(Z, E, target, pairs);
    const Index h1 = first_->out_features();
    const auto W = first_->weight();
    Matrix<Scalar> A = W.leftCols(latent_dim_) * Z;  // W_z Z
    Matrix<Scalar> C = W.rightCols(embed_dim_) * E;  // W_e E + b
    C.colwise() += first_->bias().col(0);
    Matrix<Scalar> dA = Matrix<Scalar>::Zero(h1, Z.cols()), dC = Matrix<Scalar>::Zero(h1, E.cols());
    double loss = 0;  // accumulated in double: up to ~1e5 terms
    nn::MlpCache<Scalar> cache;
    cache.a.resize(1);
    Matrix<Scalar> dy, dh;
    for (Index g0 = 0; g0 < pairs.size(); g0 += chunk) {
      const Index n = std::min(chunk, pairs.size() - g0);
      Matrix<Scalar>& p = cache.a[0];
      p.resize(h1, n);
      for (Index j = 0; j < n; ++j) p.col(j) = A.col(pairs.z[g0 + j]) + C.col(pairs.e[g0 + j]);
      if (rest_) nn::activate(nn::Activation::ReLU, p);
      const Matrix<Scalar>& y = rest_ ? rest_->forward_cached(cache) : p;
      dy.resize(out_dim_, n);
      for (Index j = 0; j < n; ++j) {
        const Scalar w = pairs.weight[std::size_t(g0 + j)] / Scalar(out_dim_);
        dy.col(j) = y.col(j) - target.col(pairs.e[g0 + j]);
        loss += double(w * dy.col(j).squaredNorm());
        dy.col(j) *= Scalar(2) * w * scale;
      }
      if (rest_) {
        rest_->backward(dy, cache, &dh);
        nn::activation_backward(nn::Activation::ReLU, cache.a[0], dh);
      } else {
        dh.swap(dy);
      }
      for (Index j = 0; j < n; ++j) {
        dA.col(pairs.z[g0 + j]) += dh.col(j);
        dC.col(pairs.e[g0 + j]) += dh.col(j);
      }
    }
    nn::gemm_add(first_->weight_grad().leftCols(latent_dim_), dA, Z.transpose());
    nn::gemm_add(first_->weight_grad().rightCols(embed_dim_), dC, E.transpose());
    first_->bias_grad() += dC.rowwise().sum();
    if (dZ) nn::gemm_add(*dZ, W.leftCols(latent_dim_).transpose(), dA);
    if (dE) nn::gemm_add(*dE, W.rightCols(embed_dim_).transpose(), dC);
    return static_cast<Scalar>(loss);
  }

  /// The same loss computed the plain way: every pair's input [z_j; e_j] materialised and the
  /// whole MLP run over all pairs. For tests and benchmarks of the factorised path.
  Scalar weighted_mse_naive(const MatrixRef<Scalar>& Z, const MatrixRef<Scalar>& E,
                            const MatrixRef<Scalar>& target, const DecodePairs<Scalar>& pairs,
                            Matrix<Scalar>* dZ, Matrix<Scalar>* dE, Scalar scale = 1) {
    check(Z, E, target, pairs);
    const Index G = pairs.size();
    Matrix<Scalar> x(latent_dim_ + embed_dim_, G), t(out_dim_, G);
    for (Index j = 0; j < G; ++j) {
      x.col(j) << Z.col(pairs.z[j]), E.col(pairs.e[j]);
      t.col(j) = target.col(pairs.e[j]);
    }
    Matrix<Scalar> h;
    first_->forward(x, h);
    nn::MlpCache<Scalar> cache;
    if (rest_) nn::activate(nn::Activation::ReLU, h);
    const Matrix<Scalar> y = rest_ ? rest_->forward(h, cache) : h;
    const Eigen::Map<const RowVector<Scalar>> w(pairs.weight.data(), G);
    const Matrix<Scalar> diff = y - t;
    const Scalar loss =
        (diff.array().square().colwise().sum() * w.array()).sum() / Scalar(out_dim_);
    Matrix<Scalar> dy = diff * (Scalar(2) * scale / Scalar(out_dim_)) * w.asDiagonal(), dh, dx;
    if (rest_) {
      rest_->backward(dy, cache, &dh);
      nn::activation_backward(nn::Activation::ReLU, h, dh);
    } else {
      dh.swap(dy);
    }
    first_->backward(x, dh, &dx);
    for (Index j = 0; j < G; ++j) {
      if (dZ) dZ->col(pairs.z[j]) += dx.col(j).head(latent_dim_);
      if (dE) dE->col(pairs.e[j]) += dx.col(j).tail(embed_dim_);
    }
    return loss;
  }

  /// Squared error per pair, mean over output dimensions (no gradients): the HyperX error bonus.
  [[nodiscard]] RowVector<Scalar> mse_per_pair(const MatrixRef<Scalar>& Z,
                                               const MatrixRef<Scalar>& E,
                                               const MatrixRef<Scalar>& target,
                                               const DecodePairs<Scalar>& pairs) const {
    check(Z, E, target, pairs);
    const auto W = first_->weight();
    Matrix<Scalar> A = W.leftCols(latent_dim_) * Z;
    Matrix<Scalar> C = W.rightCols(embed_dim_) * E;
    C.colwise() += first_->bias().col(0);
    Matrix<Scalar> p(A.rows(), pairs.size());
    for (Index j = 0; j < pairs.size(); ++j) p.col(j) = A.col(pairs.z[j]) + C.col(pairs.e[j]);
    Matrix<Scalar> y;
    if (rest_) {
      nn::activate(nn::Activation::ReLU, p);
      y = rest_->forward(p);
    } else {
      y.swap(p);
    }
    RowVector<Scalar> out(pairs.size());
    for (Index j = 0; j < pairs.size(); ++j)
      out(j) = (y.col(j) - target.col(pairs.e[j])).squaredNorm() / Scalar(out_dim_);
    return out;
  }

 private:
  void check(const MatrixRef<Scalar>& Z, const MatrixRef<Scalar>& E,
             const MatrixRef<Scalar>& target, const DecodePairs<Scalar>& pairs) const {
    detail::require_rows("SplitInputMlp: latents", Z, latent_dim_);
    detail::require_rows("SplitInputMlp: embeddings", E, embed_dim_);
    detail::require_shape("SplitInputMlp: targets", target, out_dim_, E.cols());
    detail::require(pairs.e.size() == pairs.z.size() && pairs.weight.size() == pairs.z.size(),
                    "SplitInputMlp: pairs: z, e and weight must have the same length");
    for (Index j = 0; j < pairs.size(); ++j)
      detail::require(
          pairs.z[j] >= 0 && pairs.z[j] < Z.cols() && pairs.e[j] >= 0 && pairs.e[j] < E.cols(),
          "SplitInputMlp: pair ", j, " = (", pairs.z[j], ", ", pairs.e[j], ") is outside ",
          Z.cols(), " latents x ", E.cols(), " transitions");
  }

  Index latent_dim_, embed_dim_, out_dim_;
  std::optional<nn::Linear<Scalar>> first_;
  std::optional<nn::Mlp<Scalar>> rest_;
};

}  // namespace hyperx::vae

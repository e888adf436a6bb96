// A decoder MLP on [z; e] evaluated over many (latent, transition) pairs at once, with the
// first layer factorised so that no pair's input is ever materialised.
#pragma once

#include <algorithm>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "hyperx/core/thread_pool.hpp"
#include "hyperx/nn/mlp.hpp"

namespace hyperx::vae {

/// The (latent column, transition column, weight) pairs a decoder is evaluated on: for the
/// ELBO, every ELBO term t of a trajectory against every transition k of it.
///
/// The pairs may be cut into shards (`begin_shard`) that touch disjoint latent and transition
/// columns, such as one trajectory each: the shards are then computed in parallel and their
/// results added in shard order, so the sum is the same for any number of threads.
template <class Scalar>
struct DecodePairs {
  std::vector<Index> z;            ///< column of the latent sample
  std::vector<Index> e;            ///< column of the embedded transition (and of its target)
  std::vector<Scalar> weight;      ///< weight of the pair's loss in the total
  std::vector<Index> shard_begin;  ///< first pair of each shard (empty: one shard of all pairs)

  [[nodiscard]] Index size() const { return static_cast<Index>(z.size()); }
  void push(Index zc, Index ec, Scalar w) {
    z.push_back(zc);
    e.push_back(ec);
    weight.push_back(w);
  }
  /// The pairs pushed from now on belong to a new shard.
  void begin_shard() { shard_begin.push_back(size()); }
  /// Empties the pairs, keeping their storage.
  void clear() {
    z.clear();
    e.clear();
    weight.clear();
    shard_begin.clear();
  }
  [[nodiscard]] Index shards() const {
    return shard_begin.empty() ? 1 : static_cast<Index>(shard_begin.size());
  }
  /// Pairs [first, second) of shard s.
  [[nodiscard]] std::pair<Index, Index> shard(Index s) const {
    if (shard_begin.empty()) return {0, size()};
    const auto i = std::size_t(s);
    return {shard_begin[i], i + 1 < shard_begin.size() ? shard_begin[i + 1] : size()};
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
  /// null; sized like Z and E). Z: latent_dim x NZ, E: embed_dim x NE, target: out x NE. The
  /// shards of `pairs` run on `pool` when one is given; the result is the same without it.
  Scalar weighted_mse(const MatrixRef<Scalar>& Z, const MatrixRef<Scalar>& E,
                      const MatrixRef<Scalar>& target, const DecodePairs<Scalar>& pairs,
                      Matrix<Scalar>* dZ, Matrix<Scalar>* dE, Scalar scale = 1,
                      ThreadPool* pool = nullptr) {
    begin_grid(Z, E, target, pairs, scale, pool ? pool->threads() : 1);
    parallel_for(pool, grid_shards(), [&](Index s, unsigned worker) { run_grid_shard(s, worker); });
    return end_grid(dZ, dE);
  }

  /// weighted_mse in its three parts, so that one parallel loop can run the shards of several
  /// grids (the VAE's reward and state decoders): begin_grid (checks and the first layer's two
  /// halves), run_grid_shard for every shard in [0, grid_shards()) on any of `threads`
  /// threads, in any order, and end_grid (the shards' sums in shard order, and the first
  /// layer's gradients). Z, E, target and pairs must outlive end_grid.
  void begin_grid(const MatrixRef<Scalar>& Z, const MatrixRef<Scalar>& E,
                  const MatrixRef<Scalar>& target, const DecodePairs<Scalar>& pairs, Scalar scale,
                  unsigned threads) {
    check(Z, E, target, pairs);
    first_layer(Z, E, A_, C_);
    const Index h1 = first_->out_features();
    dA_.setZero(h1, Z.cols());
    dC_.setZero(h1, E.cols());
    if (scratch_.size() < threads) scratch_.resize(threads);
    if (Index(shards_.size()) < pairs.shards()) shards_.resize(std::size_t(pairs.shards()));
    grid_.Z.emplace(Z);
    grid_.E.emplace(E);
    grid_.target.emplace(target);
    grid_.pairs = &pairs;
    grid_.scale = scale;
    grid_.g_begin = rest_ ? rest_->parameters_begin() : 0;
    grid_.g_size = rest_ ? rest_->parameters_end() - grid_.g_begin : 0;
  }
  [[nodiscard]] Index grid_shards() const {
    detail::require(grid_.pairs != nullptr, "SplitInputMlp: no grid begun (call begin_grid)");
    return grid_.pairs->shards();
  }
  /// One shard: its pairs in chunks, forward, loss and backward fused per chunk so that the
  /// working set stays in cache. The chunk's first-layer gradient is scattered into dA and dC
  /// (columns no other shard touches); the later layers' gradients go to the shard's buffer.
  /// `worker` < the begin_grid's `threads` picks the scratch storage.
  void run_grid_shard(Index s, unsigned worker) {
    const DecodePairs<Scalar>& pairs = *grid_.pairs;
    const MatrixRef<Scalar>& target = *grid_.target;
    Shard& out = shards_[std::size_t(s)];
    Scratch& w = scratch_[worker];
    out.loss = 0;  // accumulated in double: up to ~1e5 terms
    out.grads.setZero(grid_.g_size);
    const nn::GradientTarget<Scalar> grads{out.grads.data(), grid_.g_begin};
    const auto [begin, end] = pairs.shard(s);
    // Chunks of equal width (the last one padded with columns of zero gradient), so that the
    // matrices keep their size from chunk to chunk and shard to shard.
    const Index chunks = (end - begin + chunk - 1) / chunk;
    const Index width = chunks > 0 ? (end - begin + chunks - 1) / chunks : 0;
    for (Index g0 = begin; g0 < end; g0 += width) {
      const Index n = std::min(width, end - g0);
      Matrix<Scalar>& p = w.cache.input();
      gather_first_layer(A_, C_, pairs, g0, n, p, width);
      if (rest_) nn::activate(nn::Activation::ReLU, p);
      const Matrix<Scalar>& y = rest_ ? rest_->forward_cached(w.cache) : p;
      w.dy.resize(out_dim_, width);
      for (Index j = 0; j < n; ++j) {
        const Scalar wj = pairs.weight[std::size_t(g0 + j)] / Scalar(out_dim_);
        w.dy.col(j) = y.col(j) - target.col(pairs.e[g0 + j]);
        out.loss += double(wj * w.dy.col(j).squaredNorm());
        w.dy.col(j) *= Scalar(2) * wj * grid_.scale;
      }
      w.dy.rightCols(width - n).setZero();
      if (rest_) {
        rest_->backward(w.dy, w.cache, &w.dh, grads);
        nn::activation_backward(nn::Activation::ReLU, w.cache.a[0], w.dh);
      } else {
        w.dh.swap(w.dy);
      }
      for (Index j = 0; j < n; ++j) {
        dA_.col(pairs.z[g0 + j]) += w.dh.col(j);
        dC_.col(pairs.e[g0 + j]) += w.dh.col(j);
      }
    }
  }
  /// The loss of the grid; its gradients added (see weighted_mse).
  Scalar end_grid(Matrix<Scalar>* dZ, Matrix<Scalar>* dE) {
    const Index S = grid_shards();
    const Index g_begin = grid_.g_begin, g_size = grid_.g_size;
    // The shards' results, added in shard order.
    double loss = 0;
    const nn::GradientTarget<Scalar> arena = first_->arena_gradient_target();
    for (Index s = 0; s < S; ++s) {
      const Shard& sh = shards_[std::size_t(s)];
      loss += sh.loss;
      if (g_size > 0) Eigen::Map<Vector<Scalar>>(arena.data + g_begin, g_size) += sh.grads;
    }
    const MatrixRef<Scalar>& Z = *grid_.Z;
    const MatrixRef<Scalar>& E = *grid_.E;
    const auto W = first_->weight();
    nn::gemm_add(first_->weight_grad().leftCols(latent_dim_), dA_, Z.transpose());
    nn::gemm_add(first_->weight_grad().rightCols(embed_dim_), dC_, E.transpose());
    first_->bias_grad() += dC_.rowwise().sum();
    if (dZ) nn::gemm_add(*dZ, W.leftCols(latent_dim_).transpose(), dA_);
    if (dE) nn::gemm_add(*dE, W.rightCols(embed_dim_).transpose(), dC_);
    grid_.Z.reset();
    grid_.E.reset();
    grid_.target.reset();
    grid_.pairs = nullptr;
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

  /// Squared error per pair, mean over output dimensions (no gradients): the HyperX error
  /// bonus. `out` is resized to the number of pairs.
  void mse_per_pair(const MatrixRef<Scalar>& Z, const MatrixRef<Scalar>& E,
                    const MatrixRef<Scalar>& target, const DecodePairs<Scalar>& pairs,
                    RowVector<Scalar>& out) {
    check(Z, E, target, pairs);
    Scoring& w = scoring_;  // apart from the grid's storage: other sizes
    first_layer(Z, E, w.A, w.C);
    Matrix<Scalar>& p = w.cache.input();
    gather_first_layer(w.A, w.C, pairs, 0, pairs.size(), p, pairs.size());
    if (rest_) nn::activate(nn::Activation::ReLU, p);
    const Matrix<Scalar>& y = rest_ ? rest_->forward_cached(w.cache) : p;
    out.resize(pairs.size());
    for (Index j = 0; j < pairs.size(); ++j)
      out(j) = (y.col(j) - target.col(pairs.e[j])).squaredNorm() / Scalar(out_dim_);
  }
  [[nodiscard]] RowVector<Scalar> mse_per_pair(const MatrixRef<Scalar>& Z,
                                               const MatrixRef<Scalar>& E,
                                               const MatrixRef<Scalar>& target,
                                               const DecodePairs<Scalar>& pairs) {
    RowVector<Scalar> out;
    mse_per_pair(Z, E, target, pairs, out);
    return out;
  }

 private:
  void check(const MatrixRef<Scalar>& Z, const MatrixRef<Scalar>& E,
             const MatrixRef<Scalar>& target, const DecodePairs<Scalar>& pairs) {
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
    if (pairs.shard_begin.empty()) return;
    // Shards run in parallel: each latent and transition column may belong to one only.
    detail::require(pairs.shard_begin.front() == 0 &&
                        std::is_sorted(pairs.shard_begin.begin(), pairs.shard_begin.end()) &&
                        pairs.shard_begin.back() <= pairs.size(),
                    "SplitInputMlp: pairs: shard_begin must rise from 0 to at most the ",
                    pairs.size(), " pairs");
    owner_.assign(std::size_t(Z.cols() + E.cols()), -1);
    for (Index s = 0; s < pairs.shards(); ++s) {
      const auto [begin, end] = pairs.shard(s);
      for (Index j = begin; j < end; ++j)
        for (const Index col : {pairs.z[j], Z.cols() + pairs.e[j]}) {
          Index& o = owner_[std::size_t(col)];
          detail::require(o < 0 || o == s, "SplitInputMlp: pairs: shards ", o, " and ", s,
                          " share ", col < Z.cols() ? "latent " : "transition ",
                          col < Z.cols() ? col : col - Z.cols(),
                          "; shards must touch disjoint columns");
          o = s;
        }
    }
  }

  /// A = W_z Z and C = W_e E + b, the two halves of the first layer.
  void first_layer(const MatrixRef<Scalar>& Z, const MatrixRef<Scalar>& E, Matrix<Scalar>& A,
                   Matrix<Scalar>& C) const {
    const auto W = first_->weight();
    nn::gemm(A, W.leftCols(latent_dim_), Z);
    nn::gemm(C, W.rightCols(embed_dim_), E);
    C.colwise() += first_->bias().col(0);
  }
  /// p(:, j) = A(:, z_{g0+j}) + C(:, e_{g0+j}) for j < n: the first pre-activation of the pairs;
  /// columns n..width-1 repeat pair g0 (padding: their gradient is set to zero).
  static void gather_first_layer(const Matrix<Scalar>& A, const Matrix<Scalar>& C,
                                 const DecodePairs<Scalar>& pairs, Index g0, Index n,
                                 Matrix<Scalar>& p, Index width) {
    p.resize(A.rows(), width);
    for (Index j = 0; j < width; ++j) {
      const Index g = j < n ? g0 + j : g0;
      p.col(j) = A.col(pairs.z[g]) + C.col(pairs.e[g]);
    }
  }

  /// What one thread needs for one chunk of pairs (never part of a result).
  struct Scratch {
    nn::MlpCache<Scalar> cache;
    Matrix<Scalar> dy, dh;
  };
  /// What mse_per_pair keeps between calls.
  struct Scoring {
    Matrix<Scalar> A, C;
    nn::MlpCache<Scalar> cache;
  };
  /// The grid begun by begin_grid: views of its inputs until end_grid.
  struct Grid {
    std::optional<MatrixRef<Scalar>> Z, E, target;
    const DecodePairs<Scalar>* pairs = nullptr;
    Scalar scale = 1;
    /// Where the later layers' parameters lie in the arena (their gradients go per shard).
    Index g_begin = 0, g_size = 0;
  };
  /// What one shard adds to the result.
  struct Shard {
    Vector<Scalar> grads;  ///< gradients of the layers after the first
    double loss = 0;
  };

  Index latent_dim_, embed_dim_, out_dim_;
  std::optional<nn::Linear<Scalar>> first_;
  std::optional<nn::Mlp<Scalar>> rest_;
  // Kept between calls, so that a steady-state update allocates nothing.
  Matrix<Scalar> A_, C_, dA_, dC_;
  std::vector<Scratch> scratch_;
  Scoring scoring_;
  std::vector<Shard> shards_;
  std::vector<Index> owner_;
  Grid grid_;
};

}  // namespace hyperx::vae

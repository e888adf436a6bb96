// One GRU layer with PyTorch's gate order (r, z, n) and equations:
//   r_t = sigmoid(W_ir x_t + b_ir + W_hr h_{t-1} + b_hr)
//   z_t = sigmoid(W_iz x_t + b_iz + W_hz h_{t-1} + b_hz)
//   n_t = tanh(W_in x_t + b_in + r_t * (W_hn h_{t-1} + b_hn))
//   h_t = (1 - z_t) * n_t + z_t * h_{t-1}
// W_ih = [W_ir; W_iz; W_in] is 3H x I and W_hh = [W_hr; W_hz; W_hn] is 3H x H, as in torch.
#pragma once

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "hyperx/core/error.hpp"
#include "hyperx/core/rng.hpp"
#include "hyperx/core/thread_pool.hpp"
#include "hyperx/core/types.hpp"
#include "hyperx/nn/gemm.hpp"
#include "hyperx/nn/init.hpp"
#include "hyperx/nn/parameter_arena.hpp"

namespace hyperx::nn {

/// What a sequence forward pass keeps for backpropagation through time (caller-owned).
/// All H x (T B) blocks are time-major like the input: column t * B + b.
template <class Scalar>
struct GruCache {
  Index steps = 0;
  Index batch = 0;
  Matrix<Scalar> x;         ///< I x TB, the input sequence
  RowVector<Scalar> masks;  ///< 1 x TB reset masks, or empty
  Matrix<Scalar> h_prev;    ///< H x TB, the state each step started from (after its reset mask)
  Matrix<Scalar> r, z, n;   ///< H x TB, gate values
  Matrix<Scalar> hn;        ///< H x TB, W_hn h_{t-1} + b_hn, the term the reset gate scales
  Matrix<Scalar> dgi;       ///< 3H x TB scratch: gradient of the input-side pre-activations
  Matrix<Scalar> dgh;       ///< 3H x TB scratch: gradient of the hidden-side pre-activations
  Matrix<Scalar> whh_t;     ///< H x 3H scratch: W_hh^T, stored once for every step's product
  /// What one block of batch columns needs while its steps run (scratch, never a result).
  struct Block {
    Matrix<Scalar> gh;          ///< 3H x Bs: one step's hidden-side projection
    Matrix<Scalar> dh, dcarry;  ///< H x Bs, backward
  };
  Index blocks = 1;          ///< blocks of batch columns the steps ran in (set by forward)
  std::vector<Block> block;  ///< one per block, kept between calls
};

template <class Scalar>
class Gru {
 public:
  /// Reset masks: empty, or one multiplier per column of the sequence (1 x TB).
  using MaskRef = Eigen::Ref<const RowVector<Scalar>>;

  /// Registers weight_ih (3H x I), weight_hh (3H x H), bias_ih, bias_hh (3H) under `name`,
  /// initialised as torch.nn.GRU: every entry U(-1/sqrt(H), 1/sqrt(H)).
  Gru(ParameterArena<Scalar>& arena, const std::string& name, Index input_size, Index hidden_size,
      Rng& rng)
      : arena_(&arena) {
    detail::require_positive("Gru: input_size", input_size);
    detail::require_positive("Gru: hidden_size", hidden_size);
    typename ParameterArena<Scalar>::GroupScope scope(arena, name);
    w_ih_ = arena.add("weight_ih", 3 * hidden_size, input_size);
    w_hh_ = arena.add("weight_hh", 3 * hidden_size, hidden_size);
    b_ih_ = arena.add("bias_ih", 3 * hidden_size, 1);
    b_hh_ = arena.add("bias_hh", 3 * hidden_size, 1);
    const double bound = 1.0 / std::sqrt(static_cast<double>(hidden_size));
    for (const Param* p : {&w_ih_, &w_hh_, &b_ih_, &b_hh_})
      init::uniform(arena.value(*p), bound, rng);
  }

  [[nodiscard]] Index input_size() const { return w_ih_.cols; }
  [[nodiscard]] Index hidden_size() const { return w_hh_.cols; }

  [[nodiscard]] MatrixMap<Scalar> weight_ih() { return arena_->value(w_ih_); }
  [[nodiscard]] MatrixMap<Scalar> weight_hh() { return arena_->value(w_hh_); }
  [[nodiscard]] MatrixMap<Scalar> bias_ih() { return arena_->value(b_ih_); }
  [[nodiscard]] MatrixMap<Scalar> bias_hh() { return arena_->value(b_hh_); }
  [[nodiscard]] ConstMatrixMap<Scalar> weight_ih() const { return carena().value(w_ih_); }
  [[nodiscard]] ConstMatrixMap<Scalar> weight_hh() const { return carena().value(w_hh_); }
  [[nodiscard]] ConstMatrixMap<Scalar> bias_ih() const { return carena().value(b_ih_); }
  [[nodiscard]] ConstMatrixMap<Scalar> bias_hh() const { return carena().value(b_hh_); }

  /// Runs T = x.cols() / B steps over a time-major batch x (I x TB) from h0 (H x B).
  ///
  /// `masks` is empty or 1 x TB: before step t the state of sequence b is multiplied by
  /// masks(t * B + b), so a 0 marks the first step of a new task (state reset to zero).
  /// Writes h_1..h_T to `hs` (H x TB) and fills `cache` for `backward`. The input projection
  /// W_ih x + b_ih of all steps is computed up front; each step then needs only the 3H x H by
  /// H x B product with W_hh. The sequences are independent, so the steps run in blocks of
  /// sequences on `pool` when one is given (see blocks_for); the result does not depend on it.
  void forward(const MatrixRef<Scalar>& x, const MatrixRef<Scalar>& h0, const MaskRef& masks,
               Matrix<Scalar>& hs, GruCache<Scalar>& cache, ThreadPool* pool = nullptr) const {
    const Index H = hidden_size(), B = h0.cols();
    check_sequence("Gru::forward", x, h0, masks);
    const Index T = x.cols() / B;
    cache.steps = T;
    cache.batch = B;
    cache.x = x;
    cache.masks = masks;
    // gi = W_ih x + b_ih for every step at once (kept in dgi's storage until backward), in
    // two halves of the columns, which need no sum across them.
    Matrix<Scalar>& gi = cache.dgi;
    gi.resize(3 * H, T * B);
    const Index half = (T * B) / 2;
    parallel_for(pool, 2, [&](Index i) {
      const Index c0 = i == 0 ? 0 : half, nc = i == 0 ? half : T * B - half;
      if (nc == 0) return;
      auto out = gi.middleCols(c0, nc);
      gemm(out, weight_ih(), x.middleCols(c0, nc));
      out.colwise() += bias_ih().col(0);
    });
    cache.h_prev.resize(H, T * B);
    cache.r.resize(H, T * B);
    cache.z.resize(H, T * B);
    cache.n.resize(H, T * B);
    cache.hn.resize(H, T * B);
    hs.resize(H, T * B);
    // The batch's sequences are independent: their steps run in blocks of columns.
    start_blocks(cache, B, pool ? pool->threads() : 1);
    parallel_for(pool, cache.blocks, [&](Index s) {
      const auto [b0, nb] = block_columns(cache, s);
      Matrix<Scalar>& gh = cache.block[std::size_t(s)].gh;
      gh.resize(3 * H, nb);
      for (Index t = 0; t < T; ++t) {
        const Index c = t * B + b0;
        auto hp = cache.h_prev.middleCols(c, nb);
        if (t == 0)
          hp = h0.middleCols(b0, nb);
        else
          hp = hs.middleCols(c - B, nb);
        if (masks.size() > 0) hp = hp * masks.segment(c, nb).asDiagonal();
        gemm(gh, weight_hh(), hp);
        gh.colwise() += bias_hh().col(0);
        cell(gi.middleCols(c, nb), gh, hp, cache.r.middleCols(c, nb), cache.z.middleCols(c, nb),
             cache.n.middleCols(c, nb), cache.hn.middleCols(c, nb), hs.middleCols(c, nb));
      }
    });
  }

  /// The steps of a batch of B sequences run in blocks_for(B, threads) blocks of at least
  /// `min_block_width` sequences, one per thread at most. Each block's products give its
  /// columns the bits one product over the whole batch gives them (Eigen's kernel blocks a
  /// product's depth by the depth alone, and every column is its own dot products), so the
  /// result is the same for any number of blocks: tested on 1, 2 and 3 threads.
  static constexpr Index min_block_width = 4;
  [[nodiscard]] static Index blocks_for(Index B, unsigned threads) {
    return std::clamp<Index>(B / min_block_width, 1, Index(threads));
  }

  /// Forward without reset masks.
  void forward(const MatrixRef<Scalar>& x, const MatrixRef<Scalar>& h0, Matrix<Scalar>& hs,
               GruCache<Scalar>& cache, ThreadPool* pool = nullptr) const {
    forward(x, h0, RowVector<Scalar>(), hs, cache, pool);
  }

  /// Backpropagation through time from dL/dh_t for every step (dhs, H x TB), through the
  /// same reset masks as the forward pass that filled `cache`.
  ///
  /// Accumulates the parameter gradients; sets dL/dx (I x TB) and dL/dh0 (H x B) when those
  /// pointers are not null. With `truncate` = k > 0 the gradient is not carried from step t
  /// back into h_{t-1} when t is a multiple of k: truncated BPTT over windows of k steps, as
  /// if the state were detached every k steps. The steps run in the forward pass's blocks, on
  /// `pool` when one is given; the result does not depend on it.
  void backward(const MatrixRef<Scalar>& dhs, GruCache<Scalar>& cache, Matrix<Scalar>* dx,
                Matrix<Scalar>* dh0, Index truncate = 0, ThreadPool* pool = nullptr) {
    const Index H = hidden_size(), B = cache.batch, T = cache.steps;
    detail::require(T > 0, "Gru::backward: the cache is empty (run forward first)");
    detail::require_shape("Gru::backward: dhs", dhs, H, T * B);
    const RowVector<Scalar>& masks = cache.masks;
    detail::require(truncate >= 0, "Gru::backward: truncate must be >= 0, got ", truncate);
    cache.dgi.resize(3 * H, T * B);
    cache.dgh.resize(3 * H, T * B);
    if (dh0) dh0->resize(H, B);
    // W_hh^T column-major, once: each step's product reads it as it lies.
    cache.whh_t = weight_hh().transpose();
    const Matrix<Scalar>& Whh_t = cache.whh_t;
    // Back through the steps, in the forward pass's blocks of columns.
    parallel_for(pool, cache.blocks, [&](Index s) {
      const auto [b0, nb] = block_columns(cache, s);
      Matrix<Scalar>& dh = cache.block[std::size_t(s)].dh;
      Matrix<Scalar>& dcarry = cache.block[std::size_t(s)].dcarry;
      dh.resize(H, nb);
      dcarry.setZero(H, nb);
      for (Index t = T; t-- > 0;) {
        const Index c = t * B + b0;
        dh = dhs.middleCols(c, nb) + dcarry;
        const auto r = cache.r.middleCols(c, nb).array();
        const auto z = cache.z.middleCols(c, nb).array();
        const auto n = cache.n.middleCols(c, nb).array();
        const auto hn = cache.hn.middleCols(c, nb).array();
        const auto hp = cache.h_prev.middleCols(c, nb).array();
        // dL/d(pre-activation) of each gate:
        //   n: dh (1 - z)(1 - n^2);  z: dh (h_{t-1} - n) z (1 - z);  r: dn_pre * hn * r (1 - r).
        auto dan = cache.dgi.block(2 * H, c, H, nb).array();
        dan = dh.array() * (Scalar(1) - z) * (Scalar(1) - n.square());
        cache.dgi.block(0, c, H, nb).array() = dan * hn * r * (Scalar(1) - r);
        cache.dgi.block(H, c, H, nb).array() = dh.array() * (hp - n) * z * (Scalar(1) - z);
        cache.dgh.block(0, c, 2 * H, nb) = cache.dgi.block(0, c, 2 * H, nb);
        cache.dgh.block(2 * H, c, H, nb).array() = dan * r;
        // dL/dh_{t-1} = dh * z + W_hh^T dgh, then through the reset mask.
        dcarry.array() = dh.array() * z;
        gemm_add(dcarry, Whh_t, cache.dgh.middleCols(c, nb));
        if (masks.size() > 0) dcarry = dcarry * masks.segment(c, nb).asDiagonal();
        if (t == 0 && dh0) dh0->middleCols(b0, nb) = dcarry;
        if (truncate > 0 && t % truncate == 0) dcarry.setZero();
      }
    });
    // The parameter gradients sum over all steps: two tasks of about equal work (the 3H x H
    // product with h_{t-1}, against the 3H x I product with x and dL/dx), each one product as
    // on one thread, so the sums never depend on the thread count.
    parallel_for(pool, 2, [&](Index i) {
      if (i == 0) {
        gemm_add(arena_->grad(w_hh_), cache.dgh, cache.h_prev.transpose());
        arena_->grad(b_hh_) += cache.dgh.rowwise().sum();
      } else {
        gemm_add(arena_->grad(w_ih_), cache.dgi, cache.x.transpose());
        arena_->grad(b_ih_) += cache.dgi.rowwise().sum();
        if (dx) gemm(*dx, weight_ih().transpose(), cache.dgi);
      }
    });
  }

  /// The projections and gates of one acting step (caller-owned, reused across steps).
  struct StepWorkspace {
    Matrix<Scalar> gi, gh, r, z, n, hn, out;
  };

  /// One step for acting: h <- GRU(x, h) for a batch (x: I x B, h: H x B), no cache.
  void step(const MatrixRef<Scalar>& x, Matrix<Scalar>& h) const {
    StepWorkspace w;
    step(x, h, w);
  }
  /// The same with its intermediate values in `w` (no allocation once `w` is sized for B).
  void step(const MatrixRef<Scalar>& x, Matrix<Scalar>& h, StepWorkspace& w) const {
    const Index H = hidden_size(), B = h.cols();
    detail::require_shape("Gru::step: input", x, input_size(), B);
    detail::require_rows("Gru::step: hidden state", h, H);
    gemm(w.gi, weight_ih(), x);
    w.gi.colwise() += bias_ih().col(0);
    gemm(w.gh, weight_hh(), h);
    w.gh.colwise() += bias_hh().col(0);
    for (auto* m : {&w.r, &w.z, &w.n, &w.hn, &w.out}) m->resize(H, B);
    cell(w.gi, w.gh, h, w.r, w.z, w.n, w.hn, w.out);
    h.swap(w.out);
  }

 private:
  [[nodiscard]] const ParameterArena<Scalar>& carena() const { return *arena_; }

  static void start_blocks(GruCache<Scalar>& cache, Index B, unsigned threads) {
    cache.blocks = blocks_for(B, threads);
    if (Index(cache.block.size()) < cache.blocks) cache.block.resize(std::size_t(cache.blocks));
  }
  /// First column and width of block s of the batch.
  [[nodiscard]] static std::pair<Index, Index> block_columns(const GruCache<Scalar>& cache,
                                                             Index s) {
    const Index B = cache.batch, S = cache.blocks;
    const Index b0 = s * B / S, b1 = (s + 1) * B / S;
    return {b0, b1 - b0};
  }

  void check_sequence(const char* where, const MatrixRef<Scalar>& x, const MatrixRef<Scalar>& h0,
                      const MaskRef& masks) const {
    detail::require(x.rows() == input_size(), where, ": input: expected ", input_size(),
                    " rows (features), got ", x.rows(), " (shape ", x.rows(), "x", x.cols(), ")");
    detail::require(h0.rows() == hidden_size(), where, ": h0: expected ", hidden_size(),
                    " rows (features), got ", h0.rows(), " (shape ", h0.rows(), "x", h0.cols(),
                    ")");
    detail::require(h0.cols() > 0, where, ": h0 must have at least one column (the batch)");
    detail::require(x.cols() > 0 && x.cols() % h0.cols() == 0, where, ": input has ", x.cols(),
                    " columns; expected a positive multiple of the batch size ", h0.cols(),
                    " (time-major T x B)");
    detail::require(masks.size() == 0 || masks.size() == x.cols(), where, ": masks: expected 1x",
                    x.cols(), " or empty, got 1x", masks.size());
  }

  /// sigmoid(a) = 1 / (1 + exp(-a)), element-wise and vectorised.
  template <class Derived>
  static auto sigmoid(const Eigen::MatrixBase<Derived>& a) {
    return (Scalar(1) + (-a.array()).exp()).inverse().matrix();
  }

  /// The gate equations for one step from the two projections gi = W_ih x + b_ih and
  /// gh = W_hh h + b_hh; writes the gates (for backward) and the new state.
  template <class Gi, class Gh, class Hp, class R, class Z, class N, class Hn, class Out>
  void cell(const Gi& gi, const Gh& gh, const Hp& hp, R&& r, Z&& z, N&& n, Hn&& hn,
            Out&& out) const {
    const Index H = hidden_size(), B = hp.cols();
    r = sigmoid(gi.topRows(H) + gh.topRows(H));
    z = sigmoid(gi.middleRows(H, H) + gh.middleRows(H, H));
    hn = gh.bottomRows(H);
    n = (gi.bottomRows(H).array() + r.array() * hn.array()).tanh().matrix();
    out = ((Scalar(1) - z.array()) * n.array() + z.array() * hp.array()).matrix();
    (void)B;
  }

  ParameterArena<Scalar>* arena_;
  Param w_ih_, w_hh_, b_ih_, b_hh_;
};

}  // namespace hyperx::nn

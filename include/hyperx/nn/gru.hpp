// One GRU layer with PyTorch's gate order (r, z, n) and equations:
//   r_t = sigmoid(W_ir x_t + b_ir + W_hr h_{t-1} + b_hr)
//   z_t = sigmoid(W_iz x_t + b_iz + W_hz h_{t-1} + b_hz)
//   n_t = tanh(W_in x_t + b_in + r_t * (W_hn h_{t-1} + b_hn))
//   h_t = (1 - z_t) * n_t + z_t * h_{t-1}
// W_ih = [W_ir; W_iz; W_in] is 3H x I and W_hh = [W_hr; W_hz; W_hn] is 3H x H, as in torch.
#pragma once

#include <cmath>
#include <string>

#include "hyperx/core/error.hpp"
#include "hyperx/core/rng.hpp"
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
  Matrix<Scalar> x;           ///< I x TB, the input sequence
  RowVector<Scalar> masks;    ///< 1 x TB reset masks, or empty
  Matrix<Scalar> h_prev;      ///< H x TB, the state each step started from (after its reset mask)
  Matrix<Scalar> r, z, n;     ///< H x TB, gate values
  Matrix<Scalar> hn;          ///< H x TB, W_hn h_{t-1} + b_hn, the term the reset gate scales
  Matrix<Scalar> dgi;         ///< 3H x TB scratch: gradient of the input-side pre-activations
  Matrix<Scalar> dgh;         ///< 3H x TB scratch: gradient of the hidden-side pre-activations
  Matrix<Scalar> gh;          ///< 3H x B scratch: one step's hidden-side projection
  Matrix<Scalar> dh, dcarry;  ///< H x B scratch of backward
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
  /// W_ih x + b_ih of all steps is computed up front as one GEMM; each step then needs only
  /// the 3H x H by H x B product with W_hh.
  void forward(const MatrixRef<Scalar>& x, const MatrixRef<Scalar>& h0, const MaskRef& masks,
               Matrix<Scalar>& hs, GruCache<Scalar>& cache) const {
    const Index H = hidden_size(), B = h0.cols();
    check_sequence("Gru::forward", x, h0, masks);
    const Index T = x.cols() / B;
    cache.steps = T;
    cache.batch = B;
    cache.x = x;
    cache.masks = masks;
    // gi = W_ih x + b_ih for every step at once (kept in dgi's storage until backward).
    Matrix<Scalar>& gi = cache.dgi;
    gemm(gi, weight_ih(), x);
    gi.colwise() += bias_ih().col(0);
    cache.h_prev.resize(H, T * B);
    cache.r.resize(H, T * B);
    cache.z.resize(H, T * B);
    cache.n.resize(H, T * B);
    cache.hn.resize(H, T * B);
    hs.resize(H, T * B);
    Matrix<Scalar>& gh = cache.gh;
    gh.resize(3 * H, B);
    for (Index t = 0; t < T; ++t) {
      auto hp = cache.h_prev.middleCols(t * B, B);
      if (t == 0)
        hp = h0;
      else
        hp = hs.middleCols((t - 1) * B, B);
      if (masks.size() > 0) hp = hp * masks.segment(t * B, B).asDiagonal();
      gemm(gh, weight_hh(), hp);
      gh.colwise() += bias_hh().col(0);
      cell(gi.middleCols(t * B, B), gh, hp, cache.r.middleCols(t * B, B),
           cache.z.middleCols(t * B, B), cache.n.middleCols(t * B, B),
           cache.hn.middleCols(t * B, B), hs.middleCols(t * B, B));
    }
  }

  /// Forward without reset masks.
  void forward(const MatrixRef<Scalar>& x, const MatrixRef<Scalar>& h0, Matrix<Scalar>& hs,
               GruCache<Scalar>& cache) const {
    forward(x, h0, RowVector<Scalar>(), hs, cache);
  }

  /// Backpropagation through time from dL/dh_t for every step (dhs, H x TB), through the
  /// same reset masks as the forward pass that filled `cache`.
  ///
  /// Accumulates the parameter gradients; sets dL/dx (I x TB) and dL/dh0 (H x B) when those
  /// pointers are not null. With `truncate` = k > 0 the gradient is not carried from step t
  /// back into h_{t-1} when t is a multiple of k: truncated BPTT over windows of k steps, as
  /// if the state were detached every k steps.
  void backward(const MatrixRef<Scalar>& dhs, GruCache<Scalar>& cache, Matrix<Scalar>* dx,
                Matrix<Scalar>* dh0, Index truncate = 0) {
    const Index H = hidden_size(), B = cache.batch, T = cache.steps;
    detail::require(T > 0, "Gru::backward: the cache is empty (run forward first)");
    detail::require_shape("Gru::backward: dhs", dhs, H, T * B);
    const RowVector<Scalar>& masks = cache.masks;
    detail::require(truncate >= 0, "Gru::backward: truncate must be >= 0, got ", truncate);
    cache.dgi.resize(3 * H, T * B);
    cache.dgh.resize(3 * H, T * B);
    Matrix<Scalar>& dh = cache.dh;
    Matrix<Scalar>& dcarry = cache.dcarry;
    dh.resize(H, B);
    dcarry.setZero(H, B);
    const auto Whh = weight_hh();
    for (Index t = T; t-- > 0;) {
      const Index c = t * B;
      dh = dhs.middleCols(c, B) + dcarry;
      const auto r = cache.r.middleCols(c, B).array();
      const auto z = cache.z.middleCols(c, B).array();
      const auto n = cache.n.middleCols(c, B).array();
      const auto hn = cache.hn.middleCols(c, B).array();
      const auto hp = cache.h_prev.middleCols(c, B).array();
      // dL/d(pre-activation) of each gate:
      //   n: dh (1 - z)(1 - n^2);  z: dh (h_{t-1} - n) z (1 - z);  r: dn_pre * hn * r (1 - r).
      auto dan = cache.dgi.block(2 * H, c, H, B).array();
      dan = dh.array() * (Scalar(1) - z) * (Scalar(1) - n.square());
      cache.dgi.block(0, c, H, B).array() = dan * hn * r * (Scalar(1) - r);
      cache.dgi.block(H, c, H, B).array() = dh.array() * (hp - n) * z * (Scalar(1) - z);
      cache.dgh.block(0, c, 2 * H, B) = cache.dgi.block(0, c, 2 * H, B);
      cache.dgh.block(2 * H, c, H, B).array() = dan * r;
      // dL/dh_{t-1} = dh * z + W_hh^T dgh, then through the reset mask.
      dcarry.array() = dh.array() * z;
      gemm_add(dcarry, Whh.transpose(), cache.dgh.middleCols(c, B));
      if (masks.size() > 0) dcarry = dcarry * masks.segment(c, B).asDiagonal();
      if (t == 0 && dh0) *dh0 = dcarry;
      if (truncate > 0 && t % truncate == 0) dcarry.setZero();
    }
    gemm_add(arena_->grad(w_ih_), cache.dgi, cache.x.transpose());
    arena_->grad(b_ih_) += cache.dgi.rowwise().sum();
    gemm_add(arena_->grad(w_hh_), cache.dgh, cache.h_prev.transpose());
    arena_->grad(b_hh_) += cache.dgh.rowwise().sum();
    if (dx) gemm(*dx, weight_ih().transpose(), cache.dgi);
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

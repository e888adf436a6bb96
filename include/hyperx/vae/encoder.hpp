// The VariBAD encoder q(m | tau_:t): embeddings -> (layers) -> GRU -> (layers) -> mean and
// log-variance of the belief over the task. The prior (t = 0) is the heads on a zero state.
#pragma once

#include <memory>
#include <optional>
#include <vector>

#include "hyperx/nn/gru.hpp"
#include "hyperx/nn/mlp.hpp"
#include "hyperx/vae/belief.hpp"
#include "hyperx/vae/config.hpp"
#include "hyperx/vae/feature_extractor.hpp"

namespace hyperx::vae {

/// What a sequence encoding keeps for its backward pass (caller-owned).
template <class Scalar>
struct EncoderCache {
  Index steps = 0, batch = 0;
  Matrix<Scalar> actions, states, rewards;  ///< inputs (actions after the optional tanh)
  Matrix<Scalar> ea, es, er;                ///< embeddings
  Matrix<Scalar> x;  ///< concatenated embeddings (the GRU input, if no layers before)
  nn::MlpCache<Scalar> before;
  Matrix<Scalar> gru_in;  ///< GRU input
  nn::GruCache<Scalar> gru;
  Matrix<Scalar> h;  ///< H x (T+1)B: zero state for the prior, then h_1..h_T
  nn::MlpCache<Scalar> after;
  Matrix<Scalar> head_in;                            ///< heads' input ((T+1)B columns)
  RowVector<Scalar> keep;                            ///< encode_rollout: 1 - done per column
  typename nn::Gru<Scalar>::StepWorkspace gru_step;  ///< step: the GRU's acting step
  Matrix<Scalar> zeros;                              ///< prior: the zero hidden state
  // Scratch of encode and backward, kept so that a steady-state update allocates nothing.
  Matrix<Scalar> h0, hs, dhs, dhead, dtmp, dh, dx, demb, da, ds, dr;
  RowVector<Scalar> masks;  ///< encode_rollout: the GRU's reset masks
  Belief<Scalar> all;       ///< encode_running: the beliefs of every step
};

template <class Scalar>
class RnnEncoder {
 public:
  RnnEncoder(nn::ParameterArena<Scalar>& arena, const VaeConfig& c, Rng& rng)
      : state_dim_(c.state_dim),
        action_dim_(c.action_dim),
        squash_(c.squash_actions),
        tbptt_(c.tbptt_stepsize.value_or(0)),
        scope_(std::make_unique<typename nn::ParameterArena<Scalar>::GroupScope>(arena, "encoder")),
        embed_action_(arena, "action_embed", c.action_dim, c.action_embedding_size, rng),
        embed_state_(arena, "state_embed", c.state_dim, c.state_embedding_size, rng),
        embed_reward_(arena, "reward_embed", 1, c.reward_embedding_size, rng),
        before_(make_stack(arena, "before_gru", input_width(c), c.encoder_layers_before_gru, rng)),
        gru_(arena, "gru",
             c.encoder_layers_before_gru.empty() ? input_width(c)
                                                 : c.encoder_layers_before_gru.back(),
             c.encoder_gru_hidden_size, rng),
        after_(make_stack(arena, "after_gru", c.encoder_gru_hidden_size, c.encoder_layers_after_gru,
                          rng)),
        mu_(arena, "mu", head_width(c), c.latent_dim, rng),
        logvar_(arena, "logvar", head_width(c), c.latent_dim, rng) {
    scope_.reset();  // every encoder tensor was registered inside the "encoder" group
    // The reference: orthogonal GRU weights, zero GRU biases.
    nn::init::orthogonal(gru_.weight_ih(), 1.0, rng);
    nn::init::orthogonal(gru_.weight_hh(), 1.0, rng);
    nn::init::constant(gru_.bias_ih(), 0.0);
    nn::init::constant(gru_.bias_hh(), 0.0);
  }

  [[nodiscard]] Index latent_dim() const { return mu_.out_features(); }
  [[nodiscard]] Index hidden_size() const { return gru_.hidden_size(); }
  [[nodiscard]] nn::Gru<Scalar>& gru() { return gru_; }

  /// The GRU's sequence passes run their blocks of sequences on `pool` (null: on the calling
  /// thread); the result is the same either way. The pool must outlive its use here.
  void set_thread_pool(ThreadPool* pool) { pool_ = pool; }

  /// The prior b_0 for n environments (the heads applied to a zero hidden state).
  [[nodiscard]] Belief<Scalar> prior(Index n) const {
    EncoderCache<Scalar> c;
    Belief<Scalar> b;
    prior(n, b, c);
    return b;
  }
  /// The same into `out`, with what it computes on the way in `c`.
  void prior(Index n, Belief<Scalar>& out, EncoderCache<Scalar>& c) const {
    c.zeros.setZero(hidden_size(), n);
    heads(c.zeros, out, c);
  }

  /// One step for acting: b_t from (a_{t-1}, s_t, r_t) and the hidden state (H x n, updated).
  void step(const MatrixRef<Scalar>& actions, const MatrixRef<Scalar>& states,
            const MatrixRef<Scalar>& rewards, Matrix<Scalar>& hidden, Belief<Scalar>& out) const {
    EncoderCache<Scalar> c;
    step(actions, states, rewards, hidden, out, c);
  }
  /// The same with what it computes on the way in `c` (no allocation once `c` is sized).
  void step(const MatrixRef<Scalar>& actions, const MatrixRef<Scalar>& states,
            const MatrixRef<Scalar>& rewards, Matrix<Scalar>& hidden, Belief<Scalar>& out,
            EncoderCache<Scalar>& c) const {
    embed(actions, states, rewards, c);
    gru_.step(c.gru_in, hidden, c.gru_step);
    heads(hidden, out, c);
  }

  /// Zeroes the hidden state of the environments whose task changed (done(i) != 0).
  static void reset_where(Matrix<Scalar>& hidden, const Eigen::Ref<const RowVector<double>>& done) {
    detail::require(done.size() == hidden.cols(), "RnnEncoder::reset_where: expected ",
                    hidden.cols(), " done flags, got ", done.size());
    for (Index i = 0; i < hidden.cols(); ++i)
      if (done(i) != 0) hidden.col(i).setZero();
  }

  /// Encodes B whole trajectories (time-major, T steps each; step t holds (a_t, s_{t+1},
  /// r_{t+1})) from the prior: `out` gets the beliefs b_0..b_T, (T+1)B columns, b_0 the prior;
  /// `c.h` holds the hidden states of the same columns.
  void encode(const MatrixRef<Scalar>& actions, const MatrixRef<Scalar>& states,
              const MatrixRef<Scalar>& rewards, Index B, EncoderCache<Scalar>& c,
              Belief<Scalar>& out) const {
    detail::require(B > 0 && rewards.cols() % B == 0 && rewards.cols() > 0,
                    "RnnEncoder::encode: expected T * ", B, " > 0 columns, got ", rewards.cols());
    const Index T = rewards.cols() / B;
    c.steps = T;
    c.batch = B;
    embed(actions, states, rewards, c);
    c.h.resize(hidden_size(), (T + 1) * B);
    c.h.leftCols(B).setZero();
    c.h0.setZero(hidden_size(), B);
    gru_.forward(c.gru_in, c.h0, c.hs, c.gru, pool_);
    c.h.rightCols(T * B) = c.hs;
    heads(c.h, out, c);
  }

  /// The belief and hidden state of each of B running trajectories after its `lengths[b]`
  /// steps so far (a zero-padded time-major batch of them, as TrajectoryBuffer::running gives):
  /// where an online encoding of the same steps would be now.
  void encode_running(const MatrixRef<Scalar>& actions, const MatrixRef<Scalar>& states,
                      const MatrixRef<Scalar>& rewards, const std::vector<Index>& lengths,
                      Belief<Scalar>& belief, Matrix<Scalar>& hidden) const {
    EncoderCache<Scalar> enc;
    encode_running(actions, states, rewards, lengths, belief, hidden, enc);
  }
  /// The same with what it computes on the way in `enc`.
  void encode_running(const MatrixRef<Scalar>& actions, const MatrixRef<Scalar>& states,
                      const MatrixRef<Scalar>& rewards, const std::vector<Index>& lengths,
                      Belief<Scalar>& belief, Matrix<Scalar>& hidden,
                      EncoderCache<Scalar>& enc) const {
    const Index B = Index(lengths.size());
    Belief<Scalar>& all = enc.all;
    encode(actions, states, rewards, B, enc, all);
    belief.mean.resize(latent_dim(), B);
    belief.logvar.resize(latent_dim(), B);
    hidden.resize(hidden_size(), B);
    for (Index b = 0; b < B; ++b) {
      const Index col = lengths[std::size_t(b)] * B + b;
      belief.mean.col(b) = all.mean.col(col);
      belief.logvar.col(b) = all.logvar.col(col);
      hidden.col(b) = enc.h.col(col);
    }
  }

  /// Backward from dL/dmean and dL/dlogvar at every column of the last `encode` (zeros where a
  /// step has no loss); accumulates every encoder parameter's gradient.
  void backward(const Matrix<Scalar>& dmean, const Matrix<Scalar>& dlogvar,
                EncoderCache<Scalar>& c) {
    const Index T = c.steps, B = c.batch;
    detail::require(T > 0, "RnnEncoder::backward: no encoding to differentiate (run encode first)");
    const Matrix<Scalar>& dh = backward_heads(dmean, dlogvar, c);
    // The prior's columns start from a constant zero state: nothing flows further from them.
    gru_.backward(dh.rightCols(T * B), c.gru, &c.dx, nullptr, tbptt_, pool_);
    backward_inputs(c.dx, c);
  }

  /// Encodes one rollout of T steps of B environments (time-major; step t holds (a_t, s_{t+1},
  /// r_{t+1})) that starts mid-meta-episode from the hidden states h0 (H x B, held constant)
  /// and restarts from the zero state after every step whose done flag is set. `out` gets the
  /// T B beliefs the policy acted on:
  ///   b_0 = heads(h0),  b_{t+1} = heads(done_t ? 0 : h_{t+1}),  h_{t+1} = GRU(x_t, h_t),
  /// where h_t is already zero after a done step. RL2 trains its recurrent core through these.
  void encode_rollout(const MatrixRef<Scalar>& actions, const MatrixRef<Scalar>& states,
                      const MatrixRef<Scalar>& rewards, const Matrix<Scalar>& h0,
                      const Eigen::Ref<const RowVector<double>>& done, EncoderCache<Scalar>& c,
                      Belief<Scalar>& out) const {
    const Index B = h0.cols();
    detail::require_rows("RnnEncoder::encode_rollout: h0", h0, hidden_size());
    detail::require(B > 0 && rewards.cols() % B == 0 && rewards.cols() > 0,
                    "RnnEncoder::encode_rollout: expected T * ", B, " > 0 columns, got ",
                    rewards.cols());
    detail::require(done.size() == rewards.cols(), "RnnEncoder::encode_rollout: expected ",
                    rewards.cols(), " done flags, got ", done.size());
    const Index T = rewards.cols() / B;
    c.steps = T;
    c.batch = B;
    embed(actions, states, rewards, c);
    // keep(t B + b) = 1 - done: whether the state after step t carries into step t + 1.
    c.keep = (1.0 - done.array()).matrix().template cast<Scalar>();
    RowVector<Scalar>& masks = c.masks;
    masks.setOnes(T * B);
    masks.tail((T - 1) * B) = c.keep.head((T - 1) * B);
    Matrix<Scalar>& hs = c.hs;
    gru_.forward(c.gru_in, h0, masks, hs, c.gru, pool_);
    c.h.resize(hidden_size(), T * B);
    c.h.leftCols(B) = h0;
    c.h.rightCols((T - 1) * B) = hs.leftCols((T - 1) * B) * masks.tail((T - 1) * B).asDiagonal();
    heads(c.h, out, c);
  }

  /// Backward from dL/dmean and dL/dlogvar at every column of the last `encode_rollout`,
  /// through time over the whole rollout (h0 is a constant); accumulates every encoder
  /// parameter's gradient.
  void backward_rollout(const Matrix<Scalar>& dmean, const Matrix<Scalar>& dlogvar,
                        EncoderCache<Scalar>& c) {
    const Index T = c.steps, B = c.batch;
    detail::require(T > 0 && c.keep.size() == T * B,
                    "RnnEncoder::backward_rollout: no rollout to differentiate (run "
                    "encode_rollout first)");
    const Matrix<Scalar>& dh = backward_heads(dmean, dlogvar, c);
    // b_{t+1} read h_{t+1} only where step t did not end the meta-episode; b_T is not a column.
    Matrix<Scalar>& dhs = c.dhs;
    dhs.setZero(hidden_size(), T * B);
    dhs.leftCols((T - 1) * B) = dh.rightCols((T - 1) * B) * c.keep.head((T - 1) * B).asDiagonal();
    gru_.backward(dhs, c.gru, &c.dx, nullptr, 0, pool_);
    backward_inputs(c.dx, c);
  }

 private:
  /// dL/d(heads' input) -> dL/dh through the layers after the GRU (kept in c).
  const Matrix<Scalar>& backward_heads(const Matrix<Scalar>& dmean, const Matrix<Scalar>& dlogvar,
                                       EncoderCache<Scalar>& c) {
    detail::require_shape("RnnEncoder::backward: dmean", dmean, latent_dim(), c.head_in.cols());
    detail::require_shape("RnnEncoder::backward: dlogvar", dlogvar, latent_dim(), c.head_in.cols());
    mu_.backward(c.head_in, dmean, &c.dhead);
    logvar_.backward(c.head_in, dlogvar, &c.dtmp);
    c.dhead += c.dtmp;
    if (!after_) return c.dhead;
    after_->backward(c.dhead, c.after, &c.dh);
    return c.dh;
  }

  /// dL/d(GRU input) -> the layers before the GRU and the three embeddings.
  void backward_inputs(Matrix<Scalar>& dx, EncoderCache<Scalar>& c) {
    Matrix<Scalar>& demb = c.demb;
    if (before_) {
      before_->backward(dx, c.before, &demb);
    } else {
      demb.swap(dx);
    }
    const Index na = c.ea.rows(), ns = c.es.rows(), nr = c.er.rows();
    c.da = demb.topRows(na);
    c.ds = demb.middleRows(na, ns);
    c.dr = demb.bottomRows(nr);
    embed_action_.backward(c.actions, c.ea, c.da);
    embed_state_.backward(c.states, c.es, c.ds);
    embed_reward_.backward(c.rewards, c.er, c.dr);
  }

  static Index input_width(const VaeConfig& c) {
    return c.action_embedding_size + c.state_embedding_size + c.reward_embedding_size;
  }
  static Index head_width(const VaeConfig& c) {
    return c.encoder_layers_after_gru.empty() ? c.encoder_gru_hidden_size
                                              : c.encoder_layers_after_gru.back();
  }
  /// Linear + ReLU layers of the given widths, or none.
  static std::optional<nn::Mlp<Scalar>> make_stack(nn::ParameterArena<Scalar>& arena,
                                                   const std::string& name, Index in,
                                                   const std::vector<Index>& widths, Rng& rng) {
    if (widths.empty()) return std::nullopt;
    std::vector<Index> all{in};
    all.insert(all.end(), widths.begin(), widths.end());
    return nn::Mlp<Scalar>(arena, name, all, nn::Activation::ReLU, rng, nn::Activation::ReLU);
  }

  /// Embeds (a, s, r), concatenates [e_a; e_s; e_r] and runs the layers before the GRU.
  void embed(const MatrixRef<Scalar>& actions, const MatrixRef<Scalar>& states,
             const MatrixRef<Scalar>& rewards, EncoderCache<Scalar>& c) const {
    const Index n = rewards.cols();
    detail::require_shape("RnnEncoder: rewards", rewards, 1, n);
    detail::require_shape("RnnEncoder: states", states, state_dim_, n);
    detail::require_shape("RnnEncoder: actions", actions, action_dim_, n);
    if (squash_)
      c.actions = actions.array().tanh().matrix();
    else
      c.actions = actions;
    c.states = states;
    c.rewards = rewards;
    embed_action_.forward(c.actions, c.ea);
    embed_state_.forward(c.states, c.es);
    embed_reward_.forward(c.rewards, c.er);
    c.x.resize(c.ea.rows() + c.es.rows() + c.er.rows(), n);
    c.x << c.ea, c.es, c.er;
    if (before_)
      c.gru_in = before_->forward(c.x, c.before);
    else
      c.gru_in = c.x;
  }

  /// The belief heads on the hidden states h; their input is kept in c.head_in.
  void heads(const MatrixRef<Scalar>& h, Belief<Scalar>& out, EncoderCache<Scalar>& c) const {
    if (after_)
      c.head_in = after_->forward(h, c.after);
    else
      c.head_in = h;
    mu_.forward(c.head_in, out.mean);
    logvar_.forward(c.head_in, out.logvar);
  }

  Index state_dim_, action_dim_;
  bool squash_;
  Index tbptt_;
  /// Open only while the members below are constructed, so they all land in one group.
  std::unique_ptr<typename nn::ParameterArena<Scalar>::GroupScope> scope_;
  FeatureExtractor<Scalar> embed_action_, embed_state_, embed_reward_;
  std::optional<nn::Mlp<Scalar>> before_;
  nn::Gru<Scalar> gru_;
  std::optional<nn::Mlp<Scalar>> after_;
  nn::Linear<Scalar> mu_, logvar_;
  ThreadPool* pool_ = nullptr;
};

}  // namespace hyperx::vae

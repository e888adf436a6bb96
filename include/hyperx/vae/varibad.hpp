// VariBAD's belief model: the encoder q(m | tau_:t), the decoders, the ELBO, the trajectory
// buffer and the Adam update, in one parameter arena.
#pragma once

#include <memory>
#include <optional>
#include <span>

#include "hyperx/core/communicator.hpp"
#include "hyperx/nn/gaussian.hpp"
#include "hyperx/optim/adam.hpp"
#include "hyperx/vae/decoders.hpp"
#include "hyperx/vae/elbo_plan.hpp"
#include "hyperx/vae/encoder.hpp"
#include "hyperx/vae/trajectory_buffer.hpp"

namespace hyperx::vae {

/// How the decoders are evaluated over the ELBO grid: factorised first layer (the default) or
/// every decoder input materialised (the plain computation, for tests and benchmarks).
enum class GridMode { Factorised, Naive };

/// VariBad<Scalar, Optimizer>: the belief model of VariBAD and HyperX. It satisfies the
/// agent's BeliefEncoder concept (train/concepts.hpp) and both narrow interfaces the bonuses
/// use (bonus/belief_model.hpp): the reconstruction error of a transition under a belief, and
/// hyper-states replayed from its trajectory buffer. `Optimizer` trains the encoder and the
/// decoders (Adam, as the reference).
template <class Scalar, class Optimizer = optim::Adam<Scalar>>
class VariBad {
 public:
  using scalar_type = Scalar;
  using optimizer_type = Optimizer;
  using Belief = vae::Belief<Scalar>;

  /// A belief model for `num_envs` environments whose meta-episodes last at most `horizon`
  /// steps; parameters are initialised from `seed`, and sampling (latents, batches, ELBO
  /// terms) draws from its own stream of the same seed.
  VariBad(const VaeConfig& config, Index num_envs, Index horizon, std::uint64_t seed)
      : config_((config.validate(), config)),
        arena_(std::make_unique<nn::ParameterArena<Scalar>>()),
        init_rng_(Rng(seed).stream(0)),
        rng_(Rng(seed).stream(1)),
        encoder_(*arena_, config_, init_rng_),
        buffer_(config_.size_vae_buffer, num_envs, horizon, config_.state_dim, config_.action_dim,
                config_.task_dim) {
    if (config_.decode_reward) reward_.emplace(*arena_, config_, init_rng_);
    if (config_.decode_state) state_.emplace(*arena_, config_, init_rng_);
    if (config_.decode_task) task_.emplace(*arena_, config_, init_rng_);
    detail::require(!config_.add_nonlinearity_to_latent,
                    "VaeConfig.add_nonlinearity_to_latent: VariBAD's belief needs a free "
                    "log-variance; only the RL2 core (method rl2) takes it");
    typename Optimizer::Options o{};
    o.lr = config_.lr_vae;
    adam_.emplace(arena_->size(), o);
  }

  [[nodiscard]] const VaeConfig& config() const { return config_; }
  [[nodiscard]] nn::ParameterArena<Scalar>& parameters() { return *arena_; }
  [[nodiscard]] RnnEncoder<Scalar>& encoder() { return encoder_; }
  [[nodiscard]] const RnnEncoder<Scalar>& encoder() const { return encoder_; }
  [[nodiscard]] TrajectoryBuffer<Scalar>& buffer() { return buffer_; }
  [[nodiscard]] Optimizer& optimizer() { return *adam_; }
  [[nodiscard]] Rng& rng() { return rng_; }
  [[nodiscard]] double max_reward_seen() const { return max_rew_; }
  /// The decoders, or null where the configuration has none.
  [[nodiscard]] RewardDecoder<Scalar>* reward_decoder() { return reward_ ? &*reward_ : nullptr; }
  [[nodiscard]] StateDecoder<Scalar>* state_decoder() { return state_ ? &*state_ : nullptr; }
  [[nodiscard]] TaskDecoder<Scalar>* task_decoder() { return task_ ? &*task_ : nullptr; }

  // -- the belief model as the agent uses it (train::BeliefEncoder) ------------------------

  /// The prior b_0 for n environments.
  [[nodiscard]] Belief prior(Index n) const { return encoder_.prior(n); }
  [[nodiscard]] Index hidden_size() const { return encoder_.hidden_size(); }
  /// One online step: b_t from (a_{t-1}, s_t, r_t) and the hidden state (H x n, updated).
  void step(const MatrixRef<Scalar>& actions, const MatrixRef<Scalar>& states,
            const MatrixRef<Scalar>& rewards, Matrix<Scalar>& hidden, Belief& out) const {
    encoder_.step(actions, states, rewards, hidden, out);
  }

  /// What step and prior compute on the way, kept by the caller so that acting allocates
  /// nothing once it is sized (train::HasStepWorkspace; one per batch size in use).
  using StepWorkspace = EncoderCache<Scalar>;
  void step(const MatrixRef<Scalar>& actions, const MatrixRef<Scalar>& states,
            const MatrixRef<Scalar>& rewards, Matrix<Scalar>& hidden, Belief& out,
            StepWorkspace& w) const {
    encoder_.step(actions, states, rewards, hidden, out, w);
  }
  void prior(Index n, Belief& out, StepWorkspace& w) const { encoder_.prior(n, out, w); }
  /// The hidden state of the environments whose meta-episode ended restarts at zero.
  void reset_hidden(Matrix<Scalar>& hidden, const Eigen::Ref<const RowVector<double>>& done) const {
    RnnEncoder<Scalar>::reset_where(hidden, done);
  }
  /// Stores one step of every environment in the trajectory buffer (see TrajectoryBuffer).
  void observe(const MatrixRef<Scalar>& prev_obs, const MatrixRef<Scalar>& actions,
               const MatrixRef<Scalar>& rewards, const MatrixRef<Scalar>& next_obs,
               const Eigen::Ref<const RowVector<double>>& done, const MatrixRef<Scalar>& tasks,
               const std::vector<Index>& task_ids) {
    buffer_.insert(prev_obs, actions, rewards, next_obs, done, tasks, task_ids);
  }
  /// Whether `update` has data: at least one finished meta-episode in the buffer.
  [[nodiscard]] bool ready() const { return buffer_.size() > 0; }

  /// Hyper-states from the buffer for the novelty bonus's predictor, their beliefs recomputed
  /// by the current encoder: `per_traj` steps drawn from each of `trajs` trajectories; states
  /// s_{t+1} and beliefs [mean; logvar] of b_{t+1}, one column each.
  void replay_hyper_states(Index trajs, Index per_traj, Rng& rng, Matrix<Scalar>& states,
                           Matrix<Scalar>& beliefs) {
    Replay& r = replay_;
    buffer_.sample(trajs, rng, r.batch);
    const TrajectoryBatch<Scalar>& batch = r.batch;
    const Index B = batch.batch();
    encoder_.encode(batch.actions, batch.next_obs, batch.rewards, B, r.enc, r.q);
    const Belief& q = r.q;
    const Index L = q.mean.rows();
    std::vector<Index>& steps = r.steps;  // (t, b) column of s_{t+1}; its belief is b_{t+1}
    steps.clear();
    for (Index b = 0; b < B; ++b) {
      const Index len = batch.lengths[std::size_t(b)];
      if (len == 0) continue;
      for (Index k = 0; k < per_traj; ++k)
        steps.push_back(Index(rng.below(std::uint64_t(len))) * B + b);
    }
    states.resize(batch.next_obs.rows(), Index(steps.size()));
    beliefs.resize(2 * L, Index(steps.size()));
    for (std::size_t j = 0; j < steps.size(); ++j) {
      states.col(Index(j)) = batch.next_obs.col(steps[j]);
      beliefs.col(Index(j)) << q.mean.col(steps[j] + B), q.logvar.col(steps[j] + B);
    }
  }

  /// The ELBO loss of `batch` (to be minimised: reconstruction errors plus KL terms). With
  /// `backward`, accumulates its gradient with respect to every encoder and decoder parameter.
  ElboLosses elbo(const TrajectoryBatch<Scalar>& batch, bool backward = true,
                  GridMode mode = GridMode::Factorised) {
    batch.validate(config_.state_dim, config_.action_dim);
    Matrix<Scalar>& eps = work_.eps;
    eps.resize(config_.latent_dim, (batch.steps() + 1) * batch.batch());
    for (Index i = 0; i < eps.size(); ++i) eps(i) = static_cast<Scalar>(rng_.normal());
    work_.plan.assign(batch.lengths, batch.steps(), config_, rng_);
    return elbo(batch, eps, work_.plan, backward, mode);
  }

  /// The same with given noise eps (latent_dim x (T+1)B, one column per belief) and plan.
  ElboLosses elbo(const TrajectoryBatch<Scalar>& batch, const Matrix<Scalar>& eps,
                  const ElboPlan<Scalar>& plan, bool backward = true,
                  GridMode mode = GridMode::Factorised) {
    const VaeConfig& c = config_;
    batch.validate(c.state_dim, c.action_dim);
    const Index B = batch.batch(), T = batch.steps(), L = c.latent_dim;
    detail::require_shape("VariBad::elbo: eps", eps, L, (T + 1) * B);
    Workspace& w = work_;
    // Beliefs b_0..b_T and one reparameterised sample per ELBO term: m_t = mu_t + sigma_t eps_t.
    encoder_.encode(batch.actions, batch.next_obs, batch.rewards, B, w.enc, w.q);
    const Belief& q = w.q;
    w.z = (q.mean.array() + (Scalar(0.5) * q.logvar.array()).exp() * eps.array()).matrix();
    w.dz.setZero(L, (T + 1) * B);
    Matrix<Scalar>* dz_ptr = backward ? &w.dz : nullptr;
    ElboLosses out;

    // With gradients, the factorised grids of both decoders run their shards in one parallel
    // loop (begin_grid ... end_grid), so that the threads share the 2 x 15 shards evenly.
    const bool one_loop = backward && mode == GridMode::Factorised && plan.decodes.size() > 0;
    const unsigned threads = pool_ ? pool_->threads() : 1;
    // One decoder's part: its transitions embedded, then its grid decoded, or with `one_loop`
    // begun (the shards of both decoders then run in the loop below, and `finish` ends each).
    const auto start = [&](auto& decoder, TransitionEmbedding<Scalar>& emb,
                           const Matrix<Scalar>& target, double coeff, double& loss) {
      decoder.embed(batch.prev_obs, batch.actions, batch.next_obs, emb);
      emb.de.setZero(emb.e.rows(), emb.e.cols());
      if (one_loop) {
        decoder.mlp().begin_grid(w.z, emb.e, target, plan.decodes, Scalar(coeff), threads);
      } else {
        loss = decode(decoder.mlp(), w.z, emb.e, target, plan.decodes, dz_ptr,
                      backward ? &emb.de : nullptr, Scalar(coeff), mode);
        if (backward) decoder.backward_embedding(emb, emb.de);
      }
    };
    const auto finish = [&](auto& decoder, TransitionEmbedding<Scalar>& emb, double& loss) {
      loss = decoder.mlp().end_grid(dz_ptr, &emb.de);
      decoder.backward_embedding(emb, emb.de);
    };
    if (reward_) {
      max_rew_ = std::max(max_rew_, double(batch.rewards.cwiseAbs().maxCoeff()));
      reward_targets(batch.rewards, w.target);
      start(*reward_, w.reward, w.target, c.rew_loss_coeff, out.reward);
    }
    if (state_) start(*state_, w.state, batch.next_obs, c.state_loss_coeff, out.state);
    if (one_loop) {
      SplitInputMlp<Scalar>* rew = reward_ ? &reward_->mlp() : nullptr;
      SplitInputMlp<Scalar>* st = state_ ? &state_->mlp() : nullptr;
      const Index nr = rew ? rew->grid_shards() : 0, ns = st ? st->grid_shards() : 0;
      parallel_for(pool_, nr + ns, [&](Index i, unsigned worker) {
        if (i < nr)
          rew->run_grid_shard(i, worker);
        else
          st->run_grid_shard(i - nr, worker);
      });
      if (reward_) finish(*reward_, w.reward, out.reward);
      if (state_) finish(*state_, w.state, out.state);
    }
    if (task_) {
      if (backward) {
        out.task =
            task_->weighted_loss(w.z, plan.elbo_col, plan.elbo_traj, plan.task_weight, batch.tasks,
                                 batch.task_ids, dz_ptr, Scalar(c.task_loss_coeff));
      } else {
        Matrix<Scalar> zs(L, Index(plan.elbo_col.size()));
        Matrix<Scalar> ts(batch.tasks.rows(), zs.cols());
        std::vector<Index> ids;
        for (Index j = 0; j < zs.cols(); ++j) {
          const Index b = plan.elbo_traj[std::size_t(j)];
          zs.col(j) = w.z.col(plan.elbo_col[std::size_t(j)]);
          if (ts.rows() > 0) ts.col(j) = batch.tasks.col(b);
          ids.push_back(batch.task_ids.empty() ? 0 : batch.task_ids[std::size_t(b)]);
        }
        const RowVector<Scalar> per = task_->loss_per_column(zs, ts, ids);
        for (Index j = 0; j < zs.cols(); ++j)
          out.task += double(per(j)) * double(plan.task_weight[std::size_t(j)]);
      }
    }

    // KL(q_t || q_{t-1}) for each selected term, q_{-1} = N(0, I).
    const Index n = Index(plan.elbo_col.size());
    w.mu.resize(L, n);
    w.lv.resize(L, n);
    w.mu_prev.setZero(L, n);
    w.lv_prev.setZero(L, n);
    for (Index j = 0; j < n; ++j) {
      const Index col = plan.elbo_col[std::size_t(j)];
      w.mu.col(j) = q.mean.col(col);
      w.lv.col(j) = q.logvar.col(col);
      if (plan.elbo_t[std::size_t(j)] > 0) {
        w.mu_prev.col(j) = q.mean.col(col - B);
        w.lv_prev.col(j) = q.logvar.col(col - B);
      }
    }
    const Eigen::Map<const RowVector<Scalar>> kl_w(plan.kl_weight.data(), n);
    nn::gaussian_kl<Scalar>(w.mu, w.lv, w.mu_prev, w.lv_prev, w.kl);
    out.kl = (w.kl.array().template cast<double>() * kl_w.array().template cast<double>()).sum();
    out.total = c.rew_loss_coeff * out.reward + c.state_loss_coeff * out.state +
                c.task_loss_coeff * out.task + c.kl_weight * out.kl;
    if (!backward) return out;

    // Through the sample: dL/dmu += dL/dm, dL/dlogvar += dL/dm * eps * sigma / 2.
    nn::gaussian_sample_backward<Scalar>(q.logvar, eps, w.dz, &w.dmu, &w.dlv);
    w.dkl = kl_w * Scalar(c.kl_weight);
    nn::gaussian_kl_backward<Scalar>(w.mu, w.lv, w.mu_prev, w.lv_prev, w.dkl, &w.d_mu, &w.d_lv,
                                     &w.d_mu_prev, &w.d_lv_prev);
    for (Index j = 0; j < n; ++j) {
      const Index col = plan.elbo_col[std::size_t(j)];
      w.dmu.col(col) += w.d_mu.col(j);
      w.dlv.col(col) += w.d_lv.col(j);
      if (plan.elbo_t[std::size_t(j)] > 0) {
        w.dmu.col(col - B) += w.d_mu_prev.col(j);
        w.dlv.col(col - B) += w.d_lv_prev.col(j);
      }
    }
    encoder_.backward(w.dmu, w.dlv, w.enc);
    return out;
  }

  /// One Adam step of encoder and decoders on `vae_batch_num_trajs` trajectories drawn from
  /// the buffer; returns the loss terms of that batch.
  ElboLosses update() {
    buffer_.sample(config_.vae_batch_num_trajs, rng_, work_.batch);
    if (comm_ && config_.normalise_rew_targets) {  // the same reward targets on every process
      double m = std::max(max_rew_, double(work_.batch.rewards.cwiseAbs().maxCoeff()));
      comm_->max(std::span<double>(&m, 1));
      max_rew_ = m;
    }
    arena_->zero_grad();
    const ElboLosses losses = elbo(work_.batch, true);
    if (!std::isfinite(losses.total))
      throw Diverged(detail::concat("VariBad::update: the ELBO loss is not finite (", losses.total,
                                    "; reward ", losses.reward, ", state ", losses.state, ", task ",
                                    losses.task, ", kl ", losses.kl, ")"));
    if (comm_)
      comm_->average(std::span<Scalar>(arena_->grads().data(), std::size_t(arena_->size())));
    adam_->step(arena_->values(), arena_->grads());
    return losses;
  }

  /// The decoder grid of `update` and `elbo` runs its shards (one trajectory each) on `pool`,
  /// and the encoder its blocks of sequences (null: on the calling thread); the result is the
  /// same either way. The pool must outlive its use here.
  void set_thread_pool(ThreadPool* pool) {
    pool_ = pool;
    encoder_.set_thread_pool(pool);
  }
  /// Data-parallel training: each update's gradient is averaged over `comm`'s processes (each
  /// samples its batch from its own buffer), and the reward targets' scale is the largest
  /// reward any process has seen. Null: this process alone.
  void set_communicator(Communicator* comm) { comm_ = comm; }

  /// The HyperX error bonus: for each column j, the reconstruction loss of transition j
  /// (s_j, a_j, r_j', s_j') under a sample of the posterior that has just seen it (belief j),
  ///   rew_loss_coeff * (r' - r_hat)^2 + state_loss_coeff * mean (s' - s_hat)^2
  /// (+ task_loss_coeff * the task loss when the task decoder is used and tasks are given).
  [[nodiscard]] RowVector<Scalar> reconstruction_error(
      const Belief& posterior, const MatrixRef<Scalar>& prev_obs, const MatrixRef<Scalar>& actions,
      const MatrixRef<Scalar>& rewards, const MatrixRef<Scalar>& next_obs,
      const Matrix<Scalar>& tasks = {}, const std::vector<Index>& task_ids = {}) {
    RowVector<Scalar> err;
    reconstruction_error(posterior, prev_obs, actions, rewards, next_obs, err, tasks, task_ids);
    return err;
  }
  /// The same into `err`, reusing the model's storage.
  void reconstruction_error(const Belief& posterior, const MatrixRef<Scalar>& prev_obs,
                            const MatrixRef<Scalar>& actions, const MatrixRef<Scalar>& rewards,
                            const MatrixRef<Scalar>& next_obs, RowVector<Scalar>& err,
                            const Matrix<Scalar>& tasks = {},
                            const std::vector<Index>& task_ids = {}) {
    const Index n = rewards.cols();
    detail::require_shape("VariBad::reconstruction_error: posterior mean", posterior.mean,
                          config_.latent_dim, n);
    Scoring& w = scoring_;
    nn::gaussian_sample<Scalar>(posterior.mean, posterior.logvar, rng_, w.eps, w.z);
    if (w.same.size() != n) {
      w.same.clear();
      for (Index j = 0; j < n; ++j) w.same.push(j, j, Scalar(1));
    }
    err.setZero(n);
    if (reward_) {
      max_rew_ = std::max(max_rew_, double(rewards.cwiseAbs().maxCoeff()));
      reward_->embed(prev_obs, actions, next_obs, w.reward);
      reward_targets(rewards, w.target);
      reward_->mlp().mse_per_pair(w.z, w.reward.e, w.target, w.same, w.part);
      err += Scalar(config_.rew_loss_coeff) * w.part;
    }
    if (state_) {
      state_->embed(prev_obs, actions, next_obs, w.state);
      state_->mlp().mse_per_pair(w.z, w.state.e, next_obs, w.same, w.part);
      err += Scalar(config_.state_loss_coeff) * w.part;
    }
    if (task_ && (tasks.size() > 0 || !task_ids.empty()))
      err += Scalar(config_.task_loss_coeff) * task_->loss_per_column(w.z, tasks, task_ids);
  }

  /// Re-encodes the running trajectories of the buffer with the current encoder: the belief and
  /// hidden state of every environment after the steps of its current meta-episode so far.
  void encode_running(Belief& belief, Matrix<Scalar>& hidden) {
    TrajectoryBatch<Scalar>& run = running_.batch;
    buffer_.running(run);
    encoder_.encode_running(run.actions, run.next_obs, run.rewards, run.lengths, belief, hidden,
                            running_.enc);
  }

  /// Saves or restores the encoder and decoder parameters, the Adam state, the sampling stream,
  /// the largest reward seen and the trajectory buffer (see core/archive.hpp). The encoder and
  /// decoders hold only views into the arena; the initialisation stream is used only by the
  /// constructor.
  template <class Archive>
  void serialize(Archive& ar) {
    ar("parameters", *arena_);
    ar("adam", *adam_);
    ar("rng", rng_);
    ar("max_rew", max_rew_);
    ar("buffer", buffer_);
  }

 private:
  void reward_targets(const MatrixRef<Scalar>& rewards, Matrix<Scalar>& out) const {
    if (config_.normalise_rew_targets)
      out = rewards / Scalar(max_rew_);
    else
      out = rewards;
  }

  /// The weighted decoder loss over `pairs`; with gradients only when dz is given.
  double decode(SplitInputMlp<Scalar>& mlp, const Matrix<Scalar>& z, const Matrix<Scalar>& e,
                const MatrixRef<Scalar>& target, const DecodePairs<Scalar>& pairs,
                Matrix<Scalar>* dz, Matrix<Scalar>* de, Scalar scale, GridMode mode) {
    if (pairs.size() == 0) return 0;
    if (!dz) {
      const Eigen::Map<const RowVector<Scalar>> w(pairs.weight.data(), pairs.size());
      return (mlp.mse_per_pair(z, e, target, pairs).array().template cast<double>() *
              w.array().template cast<double>())
          .sum();
    }
    return mode == GridMode::Factorised
               ? mlp.weighted_mse(z, e, target, pairs, dz, de, scale, pool_)
               : mlp.weighted_mse_naive(z, e, target, pairs, dz, de, scale);
  }

  /// What one update computes on the way, kept so that a steady-state update allocates
  /// nothing (the buffers take their size in the first updates and keep it).
  struct Workspace {
    TrajectoryBatch<Scalar> batch;
    Matrix<Scalar> eps;
    ElboPlan<Scalar> plan;
    EncoderCache<Scalar> enc;
    Belief q;
    Matrix<Scalar> z, dz, target;
    TransitionEmbedding<Scalar> reward, state;
    Matrix<Scalar> mu, lv, mu_prev, lv_prev, dmu, dlv, d_mu, d_lv, d_mu_prev, d_lv_prev;
    RowVector<Scalar> kl, dkl;
  };
  /// The same for replaying hyper-states, and for re-encoding the running trajectories.
  struct Replay {
    TrajectoryBatch<Scalar> batch;
    EncoderCache<Scalar> enc;
    Belief q;
    std::vector<Index> steps;
  };
  /// The same for the error bonus's reconstruction errors.
  struct Scoring {
    Matrix<Scalar> eps, z, target;
    DecodePairs<Scalar> same;  ///< (j, j) for every transition
    TransitionEmbedding<Scalar> reward, state;
    RowVector<Scalar> part;
  };

  VaeConfig config_;
  std::unique_ptr<nn::ParameterArena<Scalar>> arena_;
  Rng init_rng_, rng_;
  RnnEncoder<Scalar> encoder_;
  std::optional<RewardDecoder<Scalar>> reward_;
  std::optional<StateDecoder<Scalar>> state_;
  std::optional<TaskDecoder<Scalar>> task_;
  std::optional<Optimizer> adam_;
  TrajectoryBuffer<Scalar> buffer_;
  double max_rew_ = 1.0;  ///< largest |reward| seen, for normalise_rew_targets
  ThreadPool* pool_ = nullptr;
  Communicator* comm_ = nullptr;
  Workspace work_;
  Replay replay_, running_;
  Scoring scoring_;
};

}  // namespace hyperx::vae

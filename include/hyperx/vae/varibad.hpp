// VariBAD's belief model: the encoder q(m | tau_:t), the decoders, the ELBO, the trajectory
// buffer and the Adam update, in one parameter arena.
#pragma once

#include <memory>
#include <optional>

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
                           Matrix<Scalar>& beliefs) const {
    const TrajectoryBatch<Scalar> batch = buffer_.sample(trajs, rng);
    const Index B = batch.batch();
    EncoderCache<Scalar> cache;
    Belief q;
    encoder_.encode(batch.actions, batch.next_obs, batch.rewards, B, cache, q);
    const Index L = q.mean.rows();
    std::vector<Index> steps;  // (t, b) column of s_{t+1}; its belief is b_{t+1}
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
    Matrix<Scalar> eps(config_.latent_dim, (batch.steps() + 1) * batch.batch());
    for (Index i = 0; i < eps.size(); ++i) eps(i) = static_cast<Scalar>(rng_.normal());
    return elbo(batch, eps, ElboPlan<Scalar>::build(batch.lengths, batch.steps(), config_, rng_),
                backward, mode);
  }

  /// The same with given noise eps (latent_dim x (T+1)B, one column per belief) and plan.
  ElboLosses elbo(const TrajectoryBatch<Scalar>& batch, const Matrix<Scalar>& eps,
                  const ElboPlan<Scalar>& plan, bool backward = true,
                  GridMode mode = GridMode::Factorised) {
    const VaeConfig& c = config_;
    batch.validate(c.state_dim, c.action_dim);
    const Index B = batch.batch(), T = batch.steps(), L = c.latent_dim;
    detail::require_shape("VariBad::elbo: eps", eps, L, (T + 1) * B);
    // Beliefs b_0..b_T and one reparameterised sample per ELBO term: m_t = mu_t + sigma_t eps_t.
    EncoderCache<Scalar> enc;
    Belief q;
    encoder_.encode(batch.actions, batch.next_obs, batch.rewards, B, enc, q);
    const Matrix<Scalar> z =
        (q.mean.array() + (Scalar(0.5) * q.logvar.array()).exp() * eps.array()).matrix();
    Matrix<Scalar> dz = Matrix<Scalar>::Zero(L, (T + 1) * B);
    Matrix<Scalar>* dz_ptr = backward ? &dz : nullptr;
    ElboLosses out;

    if (reward_) {
      max_rew_ = std::max(max_rew_, double(batch.rewards.cwiseAbs().maxCoeff()));
      const Matrix<Scalar> target = reward_targets(batch.rewards);
      TransitionEmbedding<Scalar> emb;
      reward_->embed(batch.prev_obs, batch.actions, batch.next_obs, emb);
      Matrix<Scalar> de = Matrix<Scalar>::Zero(emb.e.rows(), emb.e.cols());
      out.reward = decode(reward_->mlp(), z, emb.e, target, plan.decodes, dz_ptr,
                          backward ? &de : nullptr, Scalar(c.rew_loss_coeff), mode);
      if (backward) reward_->backward_embedding(emb, de);
    }
    if (state_) {
      TransitionEmbedding<Scalar> emb;
      state_->embed(batch.prev_obs, batch.actions, batch.next_obs, emb);
      Matrix<Scalar> de = Matrix<Scalar>::Zero(emb.e.rows(), emb.e.cols());
      out.state = decode(state_->mlp(), z, emb.e, batch.next_obs, plan.decodes, dz_ptr,
                         backward ? &de : nullptr, Scalar(c.state_loss_coeff), mode);
      if (backward) state_->backward_embedding(emb, de);
    }
    if (task_) {
      if (backward) {
        out.task =
            task_->weighted_loss(z, plan.elbo_col, plan.elbo_traj, plan.task_weight, batch.tasks,
                                 batch.task_ids, dz_ptr, Scalar(c.task_loss_coeff));
      } else {
        Matrix<Scalar> zs(L, Index(plan.elbo_col.size()));
        Matrix<Scalar> ts(batch.tasks.rows(), zs.cols());
        std::vector<Index> ids;
        for (Index j = 0; j < zs.cols(); ++j) {
          const Index b = plan.elbo_traj[std::size_t(j)];
          zs.col(j) = z.col(plan.elbo_col[std::size_t(j)]);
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
    Matrix<Scalar> mu(L, n), lv(L, n), mu_prev = Matrix<Scalar>::Zero(L, n),
                                       lv_prev = Matrix<Scalar>::Zero(L, n);
    for (Index j = 0; j < n; ++j) {
      const Index col = plan.elbo_col[std::size_t(j)];
      mu.col(j) = q.mean.col(col);
      lv.col(j) = q.logvar.col(col);
      if (plan.elbo_t[std::size_t(j)] > 0) {
        mu_prev.col(j) = q.mean.col(col - B);
        lv_prev.col(j) = q.logvar.col(col - B);
      }
    }
    const Eigen::Map<const RowVector<Scalar>> w(plan.kl_weight.data(), n);
    const RowVector<Scalar> kl = nn::gaussian_kl<Scalar>(mu, lv, mu_prev, lv_prev);
    out.kl = (kl.array().template cast<double>() * w.array().template cast<double>()).sum();
    out.total = c.rew_loss_coeff * out.reward + c.state_loss_coeff * out.state +
                c.task_loss_coeff * out.task + c.kl_weight * out.kl;
    if (!backward) return out;

    // Through the sample: dL/dmu += dL/dm, dL/dlogvar += dL/dm * eps * sigma / 2.
    Matrix<Scalar> dmu, dlv;
    nn::gaussian_sample_backward<Scalar>(q.logvar, eps, dz, &dmu, &dlv);
    Matrix<Scalar> d_mu, d_lv, d_mu_prev, d_lv_prev;
    const RowVector<Scalar> dkl = w * Scalar(c.kl_weight);
    nn::gaussian_kl_backward<Scalar>(mu, lv, mu_prev, lv_prev, dkl, &d_mu, &d_lv, &d_mu_prev,
                                     &d_lv_prev);
    for (Index j = 0; j < n; ++j) {
      const Index col = plan.elbo_col[std::size_t(j)];
      dmu.col(col) += d_mu.col(j);
      dlv.col(col) += d_lv.col(j);
      if (plan.elbo_t[std::size_t(j)] > 0) {
        dmu.col(col - B) += d_mu_prev.col(j);
        dlv.col(col - B) += d_lv_prev.col(j);
      }
    }
    encoder_.backward(dmu, dlv, enc);
    return out;
  }

  /// One Adam step of encoder and decoders on `vae_batch_num_trajs` trajectories drawn from
  /// the buffer; returns the loss terms of that batch.
  ElboLosses update() {
    const TrajectoryBatch<Scalar> batch = buffer_.sample(config_.vae_batch_num_trajs, rng_);
    arena_->zero_grad();
    const ElboLosses losses = elbo(batch, true);
    detail::require(std::isfinite(losses.total), "VariBad::update: the ELBO loss is not finite (",
                    losses.total, "; reward ", losses.reward, ", state ", losses.state, ", task ",
                    losses.task, ", kl ", losses.kl, ")");
    adam_->step(arena_->values(), arena_->grads());
    return losses;
  }

  /// The HyperX error bonus: for each column j, the reconstruction loss of transition j
  /// (s_j, a_j, r_j', s_j') under a sample of the posterior that has just seen it (belief j),
  ///   rew_loss_coeff * (r' - r_hat)^2 + state_loss_coeff * mean (s' - s_hat)^2
  /// (+ task_loss_coeff * the task loss when the task decoder is used and tasks are given).
  [[nodiscard]] RowVector<Scalar> reconstruction_error(
      const Belief& posterior, const MatrixRef<Scalar>& prev_obs, const MatrixRef<Scalar>& actions,
      const MatrixRef<Scalar>& rewards, const MatrixRef<Scalar>& next_obs,
      const Matrix<Scalar>& tasks = {}, const std::vector<Index>& task_ids = {}) {
    const Index n = rewards.cols();
    detail::require_shape("VariBad::reconstruction_error: posterior mean", posterior.mean,
                          config_.latent_dim, n);
    Matrix<Scalar> eps;
    const Matrix<Scalar> z =
        nn::gaussian_sample<Scalar>(posterior.mean, posterior.logvar, rng_, eps);
    DecodePairs<Scalar> same;
    for (Index j = 0; j < n; ++j) same.push(j, j, Scalar(1));
    RowVector<Scalar> err = RowVector<Scalar>::Zero(n);
    if (reward_) {
      max_rew_ = std::max(max_rew_, double(rewards.cwiseAbs().maxCoeff()));
      TransitionEmbedding<Scalar> emb;
      reward_->embed(prev_obs, actions, next_obs, emb);
      err += Scalar(config_.rew_loss_coeff) *
             reward_->mlp().mse_per_pair(z, emb.e, reward_targets(rewards), same);
    }
    if (state_) {
      TransitionEmbedding<Scalar> emb;
      state_->embed(prev_obs, actions, next_obs, emb);
      err +=
          Scalar(config_.state_loss_coeff) * state_->mlp().mse_per_pair(z, emb.e, next_obs, same);
    }
    if (task_ && (tasks.size() > 0 || !task_ids.empty()))
      err += Scalar(config_.task_loss_coeff) * task_->loss_per_column(z, tasks, task_ids);
    return err;
  }

  /// Re-encodes the running trajectories of the buffer with the current encoder: the belief and
  /// hidden state of every environment after the steps of its current meta-episode so far.
  void encode_running(Belief& belief, Matrix<Scalar>& hidden) const {
    const TrajectoryBatch<Scalar> run = buffer_.running();
    encoder_.encode_running(run.actions, run.next_obs, run.rewards, run.lengths, belief, hidden);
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
  [[nodiscard]] Matrix<Scalar> reward_targets(const MatrixRef<Scalar>& rewards) const {
    if (!config_.normalise_rew_targets) return rewards;
    return rewards / Scalar(max_rew_);
  }

  /// The weighted decoder loss over `pairs`; with gradients only when dz is given.
  static double decode(SplitInputMlp<Scalar>& mlp, const Matrix<Scalar>& z, const Matrix<Scalar>& e,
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
               ? mlp.weighted_mse(z, e, target, pairs, dz, de, scale)
               : mlp.weighted_mse_naive(z, e, target, pairs, dz, de, scale);
  }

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
};

}  // namespace hyperx::vae

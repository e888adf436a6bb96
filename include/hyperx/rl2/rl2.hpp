// RL2 (Duan et al. 2016; Wang et al. 2016) as a belief model: a recurrent core that reads
// (a, s', r) and whose output is the policy's input, trained only by the PPO loss,
// back-propagated through time over the whole rollout. No decoder, no ELBO.
//
// As the authors' HyperX code configures it (rlloss_through_encoder, disable_decoder): the
// VariBAD encoder is the core (ReLU embeddings of a, s', r; a GRU; two linear heads, ReLU'd
// with add_nonlinearity_to_latent); during the rollout it runs without gradients; at every PPO
// minibatch the latents of the whole rollout are recomputed with the current core, the loss
// is back-propagated into it, its gradient norm is clipped on its own and its optimizer steps.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "hyperx/core/communicator.hpp"
#include "hyperx/nn/parameter_arena.hpp"
#include "hyperx/optim/adam.hpp"
#include "hyperx/optim/clip_grad_norm.hpp"
#include "hyperx/vae/belief.hpp"
#include "hyperx/vae/config.hpp"
#include "hyperx/vae/encoder.hpp"
#include "hyperx/vae/trajectory_buffer.hpp"

namespace hyperx::rl2 {

/// Rl2<Scalar, Optimizer>: the RL2 recurrent core as a belief model (train::BeliefEncoder) that
/// is trained through the policy loss (rl::LatentEncoder). Its "belief" is the latent the
/// policy reads, (mu(h), logvar(h)), with a ReLU on each when add_nonlinearity_to_latent is
/// set; it is no posterior, so the error bonus (which needs decoders) does not apply to it.
/// From VaeConfig it reads the encoder's sizes, latent_dim, add_nonlinearity_to_latent,
/// squash_actions, lr_vae (its optimizer's learning rate) and encoder_max_grad_norm.
template <class Scalar, class Optimizer = optim::Adam<Scalar>>
class Rl2 {
 public:
  using scalar_type = Scalar;
  using optimizer_type = Optimizer;
  using Belief = vae::Belief<Scalar>;

  /// A core for `num_envs` environments whose meta-episodes last at most `horizon` steps;
  /// parameters are initialised from `seed`.
  Rl2(const vae::VaeConfig& config, Index num_envs, Index horizon, std::uint64_t seed)
      : config_(checked(config)),
        arena_(std::make_unique<nn::ParameterArena<Scalar>>()),
        init_rng_(Rng(seed).stream(0)),
        encoder_(*arena_, config_, init_rng_),
        running_(1, num_envs, horizon, config_.state_dim, config_.action_dim, config_.task_dim) {
    typename Optimizer::Options o{};
    o.lr = config_.lr_vae;
    optimizer_.emplace(arena_->size(), o);
  }

  [[nodiscard]] const vae::VaeConfig& config() const { return config_; }
  [[nodiscard]] nn::ParameterArena<Scalar>& parameters() { return *arena_; }
  [[nodiscard]] vae::RnnEncoder<Scalar>& encoder() { return encoder_; }
  [[nodiscard]] Optimizer& optimizer() { return *optimizer_; }

  // -- the belief model as the agent uses it (train::BeliefEncoder) ------------------------

  [[nodiscard]] Belief prior(Index n) const {
    Belief b = encoder_.prior(n);
    latent(b);
    return b;
  }
  [[nodiscard]] Index hidden_size() const { return encoder_.hidden_size(); }
  void step(const MatrixRef<Scalar>& actions, const MatrixRef<Scalar>& states,
            const MatrixRef<Scalar>& rewards, Matrix<Scalar>& hidden, Belief& out) const {
    StepWorkspace w;
    step(actions, states, rewards, hidden, out, w);
  }

  /// What step and prior compute on the way, kept by the caller (train::HasStepWorkspace).
  using StepWorkspace = vae::EncoderCache<Scalar>;
  void step(const MatrixRef<Scalar>& actions, const MatrixRef<Scalar>& states,
            const MatrixRef<Scalar>& rewards, Matrix<Scalar>& hidden, Belief& out,
            StepWorkspace& w) const {
    encoder_.step(actions, states, rewards, hidden, out, w);
    latent(out);
  }
  void prior(Index n, Belief& out, StepWorkspace& w) const {
    encoder_.prior(n, out, w);
    latent(out);
  }
  void reset_hidden(Matrix<Scalar>& hidden, const Eigen::Ref<const RowVector<double>>& done) const {
    vae::RnnEncoder<Scalar>::reset_where(hidden, done);
  }

  /// Re-encodes each environment's running meta-episode with the current core (its latent and
  /// hidden state after the steps so far), and starts a new rollout from those hidden states.
  void encode_running(Belief& belief, Matrix<Scalar>& hidden) {
    vae::TrajectoryBatch<Scalar>& run = run_;
    running_.running(run);
    encoder_.encode_running(run.actions, run.next_obs, run.rewards, run.lengths, belief, hidden,
                            run_cache_);
    latent(belief);
    h0_ = hidden;
    steps_ = 0;
  }

  /// Records one step of every environment: into the running meta-episodes (for
  /// encode_running) and into the rollout the PPO update back-propagates through.
  void observe(const MatrixRef<Scalar>& prev_obs, const MatrixRef<Scalar>& actions,
               const MatrixRef<Scalar>& rewards, const MatrixRef<Scalar>& next_obs,
               const Eigen::Ref<const RowVector<double>>& done, const MatrixRef<Scalar>& tasks,
               const std::vector<Index>& task_ids) {
    running_.insert(prev_obs, actions, rewards, next_obs, done, tasks, task_ids);
    const Index N = h0_.cols();
    detail::require(N == rewards.cols(), "Rl2::observe: expected ", N,
                    " environments (call encode_running to start a rollout), got ", rewards.cols());
    if ((steps_ + 1) * N > roll_rewards_.cols()) {
      const Index cols = std::max<Index>(2 * steps_, 1) * N;
      roll_actions_.conservativeResize(actions.rows(), cols);
      roll_states_.conservativeResize(next_obs.rows(), cols);
      roll_rewards_.conservativeResize(1, cols);
      roll_done_.conservativeResize(cols);
    }
    roll_actions_.middleCols(steps_ * N, N) = actions;
    roll_states_.middleCols(steps_ * N, N) = next_obs;
    roll_rewards_.middleCols(steps_ * N, N) = rewards;
    roll_done_.segment(steps_ * N, N) = done;
    ++steps_;
  }

  /// Always ready: the core learns from the policy loss, not from stored data.
  [[nodiscard]] bool ready() const { return true; }
  /// No ELBO: the core is trained inside the PPO update (encode_rollout / backward_rollout).
  vae::ElboLosses update() { return {}; }

  // -- trained through the policy loss (rl::LatentEncoder) ---------------------------------

  /// The policy's latent input [mu; logvar] (2 latent_dim x T N) for every step of the rollout
  /// recorded since encode_running, recomputed by the current core; keeps what
  /// backward_rollout needs.
  void encode_rollout(Matrix<Scalar>& latent_input) {
    detail::require(steps_ > 0, "Rl2::encode_rollout: no rollout recorded since encode_running");
    const Index n = steps_ * h0_.cols();
    encoder_.encode_rollout(roll_actions_.leftCols(n), roll_states_.leftCols(n),
                            roll_rewards_.leftCols(n), h0_, roll_done_.head(n), cache_, lat_);
    latent(lat_);
    latent_input.resize(2 * config_.latent_dim, n);
    latent_input << lat_.mean, lat_.logvar;
  }

  /// Takes dL/d(latent input) of the rollout columns `cols` (2 latent_dim x |cols|) back through
  /// the last encode_rollout into the core, clips the core's gradient norm at
  /// encoder_max_grad_norm and steps its optimizer.
  void backward_rollout(const std::vector<Index>& cols, const Matrix<Scalar>& dlatent) {
    rollout_gradient(cols, dlatent);
    if (comm_)
      comm_->average(std::span<Scalar>(arena_->grads().data(), std::size_t(arena_->size())));
    last_grad_norm_ = double(optim::clip_grad_norm(arena_->grads(), config_.encoder_max_grad_norm));
    optimizer_->step(arena_->values(), arena_->grads());
  }

  /// The gradient part of backward_rollout alone: parameters().grads() = dL/dtheta of the
  /// core, from dL/d(latent input) of the rollout columns `cols`.
  void rollout_gradient(const std::vector<Index>& cols, const Matrix<Scalar>& dlatent) {
    const Index L = config_.latent_dim, n = lat_.mean.cols();
    detail::require(n > 0, "Rl2::backward_rollout: run encode_rollout first");
    detail::require_shape("Rl2::backward_rollout: dlatent", dlatent, 2 * L, Index(cols.size()));
    Matrix<Scalar>&dmean = dmean_, &dlogvar = dlogvar_;
    dmean.setZero(L, n);
    dlogvar.setZero(L, n);
    for (std::size_t j = 0; j < cols.size(); ++j) {
      detail::require(cols[j] >= 0 && cols[j] < n, "Rl2::backward_rollout: column ", cols[j],
                      " is outside the rollout's ", n);
      dmean.col(cols[j]) += dlatent.col(Index(j)).head(L);
      dlogvar.col(cols[j]) += dlatent.col(Index(j)).tail(L);
    }
    if (config_.add_nonlinearity_to_latent) {  // d relu(x) / dx = [x > 0]
      dmean = (lat_.mean.array() > Scalar(0)).select(dmean, Scalar(0));
      dlogvar = (lat_.logvar.array() > Scalar(0)).select(dlogvar, Scalar(0));
    }
    arena_->zero_grad();
    encoder_.backward_rollout(dmean, dlogvar, cache_);
  }

  /// Data-parallel training: the core's gradient is averaged over `comm`'s processes before
  /// its clip (null: this process alone).
  void set_communicator(Communicator* comm) { comm_ = comm; }

  /// The core's gradient norm before clipping, at the last backward_rollout.
  [[nodiscard]] double last_grad_norm() const { return last_grad_norm_; }

  /// Saves or restores the parameters, the optimizer and the running meta-episodes (see
  /// core/archive.hpp). A rollout is not saved: each iteration starts one (encode_running).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("parameters", *arena_);
    ar("optimizer", *optimizer_);
    ar("running", running_);
  }

 private:
  static vae::VaeConfig checked(vae::VaeConfig c) {
    c.validate();
    return c;
  }

  /// The policy's view of the heads (in place): ReLU'd with add_nonlinearity_to_latent.
  void latent(Belief& b) const {
    if (config_.add_nonlinearity_to_latent) {
      b.mean = b.mean.cwiseMax(Scalar(0));
      b.logvar = b.logvar.cwiseMax(Scalar(0));
    }
  }

  vae::VaeConfig config_;
  std::unique_ptr<nn::ParameterArena<Scalar>> arena_;
  Rng init_rng_;
  vae::RnnEncoder<Scalar> encoder_;
  std::optional<Optimizer> optimizer_;
  vae::TrajectoryBuffer<Scalar> running_;  ///< capacity 1: only the running meta-episodes matter
  // The rollout since encode_running: T steps of N environments, time-major.
  Matrix<Scalar> h0_, roll_actions_, roll_states_, roll_rewards_;
  RowVector<double> roll_done_;
  Index steps_ = 0;
  vae::EncoderCache<Scalar> cache_, run_cache_;
  vae::TrajectoryBatch<Scalar> run_;
  Matrix<Scalar> dmean_, dlogvar_;
  Belief lat_;
  double last_grad_norm_ = 0;
  Communicator* comm_ = nullptr;
};

}  // namespace hyperx::rl2

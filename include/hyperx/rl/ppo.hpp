// Proximal policy optimisation with a clipped value loss, as the reference trains the policy.
#pragma once

#include <algorithm>
#include <cmath>
#include <numeric>
#include <span>
#include <type_traits>
#include <utility>
#include <vector>

#include "hyperx/core/communicator.hpp"
#include "hyperx/core/thread_pool.hpp"
#include "hyperx/nn/loss.hpp"
#include "hyperx/optim/adam.hpp"
#include "hyperx/optim/clip_grad_norm.hpp"
#include "hyperx/optim/lr_schedule.hpp"
#include "hyperx/rl/actor_critic.hpp"
#include "hyperx/rl/rollout_storage.hpp"

namespace hyperx::rl {

/// The reference's PPO options; defaults as its Treasure Mountain configuration.
struct PpoConfig {
  double lr = 7e-4;          ///< lr_policy
  double eps = 1e-8;         ///< Adam epsilon
  double clip_param = 0.05;  ///< ppo_clip_param: ratio and value clipping
  double value_loss_coef = 0.5;
  double entropy_coef = 0.001;  ///< policy_entropy_coef
  double max_grad_norm = 0.5;
  Index num_epochs = 2;         ///< ppo_num_epochs
  Index num_minibatch = 8;      ///< ppo_num_minibatch
  bool anneal_lr = false;       ///< policy_anneal_lr: linear decay over total_updates
  long long total_updates = 1;  ///< updates in the whole run (for anneal_lr)

  void validate() const {
    detail::require(lr > 0 && std::isfinite(lr), "PpoConfig.lr: expected a positive value, got ",
                    lr);
    detail::require(clip_param > 0, "PpoConfig.clip_param: expected > 0, got ", clip_param);
    detail::require(value_loss_coef >= 0, "PpoConfig.value_loss_coef: expected >= 0, got ",
                    value_loss_coef);
    detail::require(entropy_coef >= 0, "PpoConfig.entropy_coef: expected >= 0, got ", entropy_coef);
    detail::require(max_grad_norm > 0, "PpoConfig.max_grad_norm: expected > 0, got ",
                    max_grad_norm);
    detail::require(num_epochs > 0, "PpoConfig.num_epochs: expected > 0, got ", num_epochs);
    detail::require(num_minibatch > 0, "PpoConfig.num_minibatch: expected > 0, got ",
                    num_minibatch);
    detail::require(total_updates > 0, "PpoConfig.total_updates: expected > 0, got ",
                    total_updates);
  }
};

/// Averages over the minibatch steps of one update, for logging.
struct PpoStats {
  double value_loss = 0, action_loss = 0, entropy = 0, loss = 0;
  double approx_kl = 0;      ///< mean(log pi_old - log pi) before each step
  double clip_fraction = 0;  ///< share of samples with |ratio - 1| > clip_param
  double grad_norm = 0;      ///< before clipping
  double lr = 0;             ///< the learning rate used
};

/// The PPO loss of one minibatch of m samples and its per-sample gradients:
///   L = value_loss_coef * 1/2 mean max(l(V), l(V_clip)) - mean min(rho A, clip(rho) A) - c_H mean
///   H,
/// l = smooth-L1 to the return, V_clip = V_old + clip(V - V_old, -eps, eps), rho = exp(log pi -
/// log pi_old). Where the two branches of a min/max tie, the gradient is split evenly (torch).
template <class Scalar>
struct PpoLoss {
  double value_loss = 0, action_loss = 0, entropy = 0, total = 0, approx_kl = 0, clip_fraction = 0;
  RowVector<Scalar> dvalue, dlogp, dentropy;

  PpoLoss() = default;
  PpoLoss(const RowVector<Scalar>& values, const RowVector<Scalar>& log_probs,
          const RowVector<Scalar>& entropies, const RowVector<Scalar>& old_values,
          const RowVector<Scalar>& old_log_probs, const RowVector<Scalar>& returns,
          const RowVector<Scalar>& advantages, const PpoConfig& c) {
    compute(values, log_probs, entropies, old_values, old_log_probs, returns, advantages, c);
  }

  /// (Re)computes the loss and its gradients, reusing the gradients' storage.
  void compute(const RowVector<Scalar>& values, const RowVector<Scalar>& log_probs,
               const RowVector<Scalar>& entropies, const RowVector<Scalar>& old_values,
               const RowVector<Scalar>& old_log_probs, const RowVector<Scalar>& returns,
               const RowVector<Scalar>& advantages, const PpoConfig& c) {
    value_loss = action_loss = entropy = total = approx_kl = clip_fraction = 0;
    const Index m = values.size();
    const Scalar eps = Scalar(c.clip_param), inv_m = Scalar(1) / Scalar(m);
    dvalue.resize(m);
    dlogp.resize(m);
    dentropy.setConstant(m, -Scalar(c.entropy_coef) * inv_m);
    const auto smooth_l1 = [](Scalar d) {
      return std::abs(d) < Scalar(1) ? Scalar(0.5) * d * d : std::abs(d) - Scalar(0.5);
    };
    const auto smooth_l1_grad = [](Scalar d) { return std::clamp(d, Scalar(-1), Scalar(1)); };
    for (Index j = 0; j < m; ++j) {
      // Policy: -min(rho A, clip(rho, 1 - eps, 1 + eps) A).
      const Scalar ratio = std::exp(log_probs(j) - old_log_probs(j));
      const Scalar a = advantages(j);
      const Scalar clipped = std::clamp(ratio, Scalar(1) - eps, Scalar(1) + eps);
      const Scalar s1 = ratio * a, s2 = clipped * a;
      const Scalar inside =
          (ratio >= Scalar(1) - eps && ratio <= Scalar(1) + eps) ? Scalar(1) : Scalar(0);
      const Scalar dmin = s1 < s2   ? a
                          : s2 < s1 ? a * inside
                                    : Scalar(0.5) * (a + a * inside);  // d min / d rho
      action_loss -= double(std::min(s1, s2)) / double(m);
      dlogp(j) = -inv_m * dmin * ratio;
      approx_kl += double(old_log_probs(j) - log_probs(j)) / double(m);
      clip_fraction += (std::abs(ratio - Scalar(1)) > eps ? 1.0 : 0.0) / double(m);
      // Value: value_loss_coef * 1/2 max(l(V), l(V_clip)).
      const Scalar dv = values(j) - old_values(j);
      const Scalar vclip = old_values(j) + std::clamp(dv, -eps, eps);
      const Scalar l1 = smooth_l1(values(j) - returns(j)), l2 = smooth_l1(vclip - returns(j));
      const Scalar g1 = smooth_l1_grad(values(j) - returns(j));
      const Scalar g2 =
          smooth_l1_grad(vclip - returns(j)) * ((dv >= -eps && dv <= eps) ? Scalar(1) : Scalar(0));
      const Scalar dmax = l1 > l2 ? g1 : l2 > l1 ? g2 : Scalar(0.5) * (g1 + g2);
      value_loss += 0.5 * double(std::max(l1, l2)) / double(m);
      dvalue(j) = Scalar(c.value_loss_coef) * Scalar(0.5) * inv_m * dmax;
      entropy += double(entropies(j)) / double(m);
    }
    total = c.value_loss_coef * value_loss + action_loss - c.entropy_coef * entropy;
  }
};

/// An encoder trained through the RL loss (RL2): before every minibatch step it recomputes the
/// policy's latent input of the whole rollout (latent dim x T N, the storage's column order)
/// with its current parameters; after the policy's backward pass it takes dL/d(latent input)
/// of the minibatch's columns back through time into itself and steps its own optimizer.
template <class E, class Scalar>
concept LatentEncoder = requires(E e, Matrix<Scalar>& latent, const std::vector<Index>& cols,
                                 const Matrix<Scalar>& dlatent) {
  e.encode_rollout(latent);
  e.backward_rollout(cols, dlatent);
};

/// The encoder argument of a PPO update that trains no encoder.
struct NoLatentEncoder {};

/// PPO over a policy's parameters with any first-order optimizer (Options with lr, and eps
/// when it has one); Adam as the reference by default.
template <class Scalar, class Optimizer = optim::Adam<Scalar>>
class Ppo {
 public:
  Ppo(ActorCritic<Scalar>& policy, const PpoConfig& config)
      : policy_(policy),
        config_((config.validate(), config)),
        adam_(policy.parameters().size(), optimizer_options(config)),
        schedule_(config.lr, config.total_updates) {}

  [[nodiscard]] const PpoConfig& config() const { return config_; }
  /// A new length of the learning-rate schedule (a run extended to more updates): from the
  /// next update on, lr(k) = lr_0 (1 - k / total_updates).
  void set_total_updates(long long total_updates) {
    detail::require(total_updates > 0, "Ppo::set_total_updates: expected > 0, got ", total_updates);
    config_.total_updates = total_updates;
    schedule_ = optim::LinearSchedule(config_.lr, total_updates);
  }
  [[nodiscard]] Optimizer& optimizer() { return adam_; }
  [[nodiscard]] long long updates() const { return updates_; }

  /// One PPO update on a full rollout whose returns have been computed: normalises the
  /// advantages, updates the policy's input normalisers, recomputes the old log-probs with
  /// them (as the reference does), then num_epochs x num_minibatch clipped steps with Adam and
  /// the gradient norm clipped at max_grad_norm.
  PpoStats update(RolloutStorage<Scalar>& storage, Rng& rng) {
    return update(storage, rng, static_cast<NoLatentEncoder*>(nullptr));
  }

  /// The same, training `encoder` through the loss as well (rl::LatentEncoder): the latent
  /// input of every minibatch is recomputed by the encoder's current parameters, as the
  /// reference's recompute_embeddings does after every step.
  template <class Encoder>
  PpoStats update(RolloutStorage<Scalar>& storage, Rng& rng, Encoder* encoder) {
    constexpr bool trains_encoder = LatentEncoder<Encoder, Scalar>;
    static_assert(trains_encoder || std::is_same_v<Encoder, NoLatentEncoder>,
                  "Ppo::update: the encoder must be an rl::LatentEncoder (encode_rollout, "
                  "backward_rollout)");
    if constexpr (trains_encoder)
      detail::require(encoder != nullptr, "Ppo::update: the encoder is null");
    const Index n = storage.num_steps() * storage.num_envs();
    // Everything below lives in w_ and is reused from update to update.
    auto& w = w_;
    PolicyInput<Scalar>& inputs = w.inputs;
    storage.acted_inputs(inputs);
    // A = R - V, normalised by its mean and (unbiased) std + 1e-5.
    RowVector<Scalar>& adv = w.adv;
    adv = storage.returns.head(n) - storage.values.head(n);
    const Scalar mean = adv.mean();
    const Scalar stddev =
        n > 1 ? std::sqrt((adv.array() - mean).square().sum() / Scalar(n - 1)) : Scalar(0);
    adv = ((adv.array() - mean) / (stddev + Scalar(1e-5))).matrix();
    policy_.update_normalisers(inputs, comm_);
    // The old log-probs of the whole rollout, in fixed shards of consecutive columns (each
    // column's log-prob is its own: nothing is summed across shards). The rollout's shards and
    // the minibatches' have their own caches, so each keeps its size.
    {
      const Index R = rollout_shards(n);
      if (Index(w.rollout_shards.size()) < R) w.rollout_shards.resize(std::size_t(R));
      w.old_log_probs.resize(n);
      parallel_for(pool_, R, [&](Index sh) {
        Shard& d = w.rollout_shards[std::size_t(sh)];
        const Index b = sh * n / R, e = (sh + 1) * n / R;
        d.cols.resize(std::size_t(e - b));
        std::iota(d.cols.begin(), d.cols.end(), b);
        inputs.select(d.cols, d.in);
        gather(storage.actions, d.cols, d.act);
        policy_.evaluate(d.in, d.act, d.cache, d.eval);
        w.old_log_probs.segment(b, e - b) = d.eval.log_probs;
      });
    }
    const RowVector<Scalar>& old_log_probs = w.old_log_probs;

    PpoStats stats;
    stats.lr = adam_.learning_rate();
    const Index steps = config_.num_epochs * config_.num_minibatch;
    auto& arena = policy_.parameters();
    for (Index e = 0; e < config_.num_epochs; ++e) {
      storage.minibatches(config_.num_minibatch, rng, w.order, w.minibatches);
      for (const std::vector<Index>& mb : w.minibatches) {
        if constexpr (trains_encoder) {
          encoder->encode_rollout(inputs.latent);
          detail::require(inputs.latent.cols() == n, "Ppo::update: the encoder gave ",
                          inputs.latent.cols(), " latent columns for a rollout of ", n);
        }
        // The minibatch in shards (fixed by its size alone), evaluated in parallel; the loss
        // over the whole minibatch; the shards' backward passes in parallel, each into its own
        // gradient buffer; the buffers added in shard order.
        const Index m = Index(mb.size());
        const Index S = std::min<Index>(max_shards, std::max<Index>(1, m / min_shard_columns));
        const Index width = (m + S - 1) / S;
        if (Index(w.shards.size()) < S) w.shards.resize(std::size_t(S));
        const auto columns = [&](Index sh) {
          return std::make_pair(sh * width, std::min(m, (sh + 1) * width));
        };
        w.eval.values.resize(m);
        w.eval.log_probs.resize(m);
        w.eval.entropy.resize(m);
        parallel_for(pool_, S, [&](Index sh) {
          Shard& d = w.shards[std::size_t(sh)];
          const auto [b, e] = columns(sh);
          d.cols.assign(mb.begin() + b, mb.begin() + e);
          inputs.select(d.cols, d.in);
          gather(storage.actions, d.cols, d.act);
          policy_.evaluate(d.in, d.act, d.cache, d.eval);
          w.eval.values.segment(b, e - b) = d.eval.values;
          w.eval.log_probs.segment(b, e - b) = d.eval.log_probs;
          w.eval.entropy.segment(b, e - b) = d.eval.entropy;
        });
        const auto& ev = w.eval;
        gather(storage.values, mb, w.old_values);
        gather(old_log_probs, mb, w.old_lp);
        gather(storage.returns, mb, w.returns);
        gather(adv, mb, w.advantages);
        PpoLoss<Scalar>& loss = w.loss;
        loss.compute(ev.values, ev.log_probs, ev.entropy, w.old_values, w.old_lp, w.returns,
                     w.advantages, config_);
        parallel_for(pool_, S, [&](Index sh) {
          Shard& d = w.shards[std::size_t(sh)];
          const auto [b, e] = columns(sh);
          d.dvalue = loss.dvalue.segment(b, e - b);
          d.dlogp = loss.dlogp.segment(b, e - b);
          d.dentropy = loss.dentropy.segment(b, e - b);
          d.grads.setZero(arena.size());
          policy_.backward(d.act, d.dvalue, d.dlogp, d.dentropy, d.cache,
                           trains_encoder ? &d.dinput : nullptr, {d.grads.data(), 0});
        });
        arena.zero_grad();
        for (Index sh = 0; sh < S; ++sh) arena.grads() += w.shards[std::size_t(sh)].grads;
        // Data-parallel: the mean gradient of all processes' minibatches.
        if (comm_)
          comm_->average(std::span<Scalar>(arena.grads().data(), std::size_t(arena.size())));
        if constexpr (trains_encoder) {
          w.dinput.latent.resize(w.shards[0].dinput.latent.rows(), m);
          for (Index sh = 0; sh < S; ++sh) {
            const auto [b, e] = columns(sh);
            w.dinput.latent.middleCols(b, e - b) = w.shards[std::size_t(sh)].dinput.latent;
          }
          encoder->backward_rollout(mb, w.dinput.latent);
        }
        stats.grad_norm +=
            double(optim::clip_grad_norm(arena.grads(), config_.max_grad_norm)) / double(steps);
        adam_.step(arena.values(), arena.grads());
        stats.value_loss += loss.value_loss / double(steps);
        stats.action_loss += loss.action_loss / double(steps);
        stats.entropy += loss.entropy / double(steps);
        stats.loss += loss.total / double(steps);
        stats.approx_kl += loss.approx_kl / double(steps);
        stats.clip_fraction += loss.clip_fraction / double(steps);
      }
    }
    ++updates_;
    if (config_.anneal_lr) adam_.set_learning_rate(schedule_(updates_));
    return stats;
  }

  /// The minibatch shards run on `pool` (null: on the calling thread); the result is the same
  /// either way. The pool must outlive its use here.
  void set_thread_pool(ThreadPool* pool) { pool_ = pool; }
  /// Data-parallel training: the policy's gradients are averaged over `comm`'s processes
  /// before clipping, and the input normalisers see every process's rollout (null: alone).
  void set_communicator(Communicator* comm) { comm_ = comm; }

  /// A minibatch is cut into at most max_shards shards of at least min_shard_columns columns
  /// (fewer for a smaller minibatch): fixed by its size, never by the number of threads. Each
  /// shard zeroes and adds a gradient buffer of the whole policy, so a few wide shards beat
  /// many narrow ones (4: even on 1, 2 and 4 threads).
  static constexpr Index max_shards = 4, min_shard_columns = 64;
  /// The old log-probs of a rollout of n columns are computed in rollout_shards(n) shards of
  /// consecutive columns: at most 8 of at least 256 (8 of 300 at Treasure Mountain).
  [[nodiscard]] static Index rollout_shards(Index n) { return std::clamp<Index>(n / 256, 1, 8); }

  /// Saves or restores the optimiser (with its annealed learning rate) and the update count;
  /// the policy is saved on its own (see core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("adam", adam_);
    ar("updates", updates_);
  }

 private:
  static typename Optimizer::Options optimizer_options(const PpoConfig& c) {
    typename Optimizer::Options o{};
    o.lr = c.lr;
    if constexpr (requires { o.eps; }) o.eps = c.eps;
    return o;
  }

  template <class M>
  static void gather(const M& m, const std::vector<Index>& cols, M& out) {
    out.resize(m.rows(), Index(cols.size()));
    for (std::size_t j = 0; j < cols.size(); ++j) out.col(Index(j)) = m.col(cols[j]);
  }

  /// One shard of a minibatch: its columns, inputs, forward pass and gradients.
  struct Shard {
    std::vector<Index> cols;
    PolicyInput<Scalar> in, dinput;
    Matrix<Scalar> act;
    ActorCriticCache<Scalar> cache;
    typename ActorCritic<Scalar>::Evaluation eval;
    RowVector<Scalar> dvalue, dlogp, dentropy;
    Vector<Scalar> grads;  ///< laid out like the policy's arena
  };

  /// What an update computes on the way, kept so that the next update reuses its storage.
  struct Workspace {
    std::vector<Shard> shards, rollout_shards;
    PolicyInput<Scalar> inputs, dinput;
    RowVector<Scalar> adv, old_log_probs, old_values, old_lp, returns, advantages;
    typename ActorCritic<Scalar>::Evaluation eval;
    std::vector<Index> order;
    std::vector<std::vector<Index>> minibatches;
    PpoLoss<Scalar> loss;
  };

  ActorCritic<Scalar>& policy_;
  PpoConfig config_;
  Optimizer adam_;
  optim::LinearSchedule schedule_;
  long long updates_ = 0;
  ThreadPool* pool_ = nullptr;
  Communicator* comm_ = nullptr;
  Workspace w_;
};

}  // namespace hyperx::rl

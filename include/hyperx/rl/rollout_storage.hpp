// On-policy rollout storage for policy_num_steps x N environments, with GAE returns and the
// shuffled minibatches PPO trains on.
#pragma once

#include <numeric>
#include <vector>

#include "hyperx/core/rng.hpp"
#include "hyperx/rl/actor_critic.hpp"

namespace hyperx::rl {

/// Time-major storage, column t * N + i for step t of environment i. Inputs, values, masks and
/// bad masks have T + 1 steps (step T is the state after the rollout, kept for the next one);
/// actions, rewards and log-probs have T. `masks(t + 1)` is 0 where the meta-episode ended at
/// step t (a true end); `bad_masks(t + 1)` is 0 where the step was cut by a time limit.
template <class Scalar>
class RolloutStorage {
 public:
  RolloutStorage(Index num_steps, Index num_envs, const PolicyConfig& policy)
      : T_(num_steps), N_(num_envs) {
    detail::require_positive("RolloutStorage: num_steps", num_steps);
    detail::require_positive("RolloutStorage: num_envs", num_envs);
    const Index cols = (T_ + 1) * N_;
    const auto alloc = [&](const PolicyInputSpec& spec, Matrix<Scalar>& m) {
      if (spec.dim > 0) m = Matrix<Scalar>::Zero(spec.dim, cols);
    };
    alloc(policy.state, inputs.state);
    alloc(policy.latent, inputs.latent);
    alloc(policy.belief, inputs.belief);
    alloc(policy.task, inputs.task);
    actions = Matrix<Scalar>::Zero(policy.discrete ? 1 : policy.action_dim, T_ * N_);
    rewards_raw = RowVector<Scalar>::Zero(T_ * N_);
    rewards_normalised = RowVector<Scalar>::Zero(T_ * N_);
    rewards_bonus = RowVector<Scalar>::Zero(T_ * N_);
    if (policy.state.dim > 0) next_states = Matrix<Scalar>::Zero(policy.state.dim, T_ * N_);
    log_probs = RowVector<Scalar>::Zero(T_ * N_);
    values = RowVector<Scalar>::Zero(cols);
    returns = RowVector<Scalar>::Zero(cols);
    masks = RowVector<Scalar>::Ones(cols);
    bad_masks = RowVector<Scalar>::Ones(cols);
  }

  [[nodiscard]] Index num_steps() const { return T_; }
  [[nodiscard]] Index num_envs() const { return N_; }
  [[nodiscard]] Index step() const { return step_; }
  [[nodiscard]] Index col(Index t, Index i) const { return t * N_ + i; }

  /// Sets the inputs of step 0 (the first observations of a run).
  void set_initial_inputs(const PolicyInput<Scalar>& in) { write_inputs(0, in); }

  /// Stores one step for all environments: the action taken, its log-prob and value, the
  /// rewards, and the inputs, masks and bad masks of the next step.
  void insert(const PolicyInput<Scalar>& next_inputs, const Matrix<Scalar>& action,
              const RowVector<Scalar>& log_prob, const RowVector<Scalar>& value,
              const RowVector<Scalar>& reward_raw, const RowVector<Scalar>& reward_normalised,
              const RowVector<Scalar>& mask, const RowVector<Scalar>& bad_mask) {
    detail::require(step_ < T_, "RolloutStorage::insert: the storage is full (", T_,
                    " steps); call after_update");
    detail::require_shape("RolloutStorage::insert: actions", action, actions.rows(), N_);
    const Index c = step_ * N_;
    actions.middleCols(c, N_) = action;
    log_probs.segment(c, N_) = log_prob;
    values.segment(c, N_) = value;
    rewards_raw.segment(c, N_) = reward_raw;
    rewards_normalised.segment(c, N_) = reward_normalised;
    masks.segment(c + N_, N_) = mask;
    bad_masks.segment(c + N_, N_) = bad_mask;
    ++step_;
    write_inputs(step_, next_inputs);
  }

  /// The observations s_{t+1} the last inserted step produced, before any reset (the inputs
  /// of the next step hold the first observation of a new meta-episode where one began; the
  /// bonuses need the state the step reached).
  void set_next_states(const MatrixRef<Scalar>& s) {
    detail::require(step_ > 0, "RolloutStorage::set_next_states: no step inserted yet");
    detail::require_shape("RolloutStorage::set_next_states: states", s, next_states.rows(), N_);
    next_states.middleCols((step_ - 1) * N_, N_) = s;
  }

  /// After the update: the last step becomes the first of the next rollout.
  void after_update() {
    const Index last = T_ * N_;
    for (auto* m : {&inputs.state, &inputs.latent, &inputs.belief, &inputs.task})
      if (m->size() > 0) m->leftCols(N_) = m->middleCols(last, N_);
    masks.head(N_) = masks.segment(last, N_);
    bad_masks.head(N_) = bad_masks.segment(last, N_);
    step_ = 0;
  }

  /// GAE(gamma, lambda) returns from `rewards` (1 x TN) and V(s_T) = `next_value` (1 x N):
  ///   delta_t = r_t + gamma V_{t+1} m_{t+1} - V_t,   A_t = delta_t + gamma lambda m_{t+1} A_{t+1},
  ///   R_t = A_t + V_t.
  /// With proper time limits A_t is zeroed where the step was cut by a time limit
  /// (bad_masks(t + 1) = 0), so R_t = V_t there: the return bootstraps through the cut instead
  /// of treating it as an end (the reference, after ikostrikov's PPO).
  void compute_returns(const RowVector<Scalar>& next_value, const RowVector<Scalar>& rewards,
                       double gamma, double lambda, bool use_proper_time_limits) {
    detail::require(step_ == T_, "RolloutStorage::compute_returns: the rollout has ", step_, " of ",
                    T_, " steps");
    detail::require_shape("RolloutStorage::compute_returns: next_value", next_value, 1, N_);
    detail::require_shape("RolloutStorage::compute_returns: rewards", rewards, 1, T_ * N_);
    values.segment(T_ * N_, N_) = next_value;
    const Scalar g = Scalar(gamma), gl = Scalar(gamma * lambda);
    for (Index i = 0; i < N_; ++i) {
      Scalar gae = 0;
      for (Index t = T_; t-- > 0;) {
        const Index c = t * N_ + i, n = c + N_;
        const Scalar delta = rewards(c) + g * values(n) * masks(n) - values(c);
        gae = delta + gl * masks(n) * gae;
        if (use_proper_time_limits) gae *= bad_masks(n);
        returns(c) = gae + values(c);
      }
    }
  }

  /// The T N (step, env) samples in `num_minibatch` shuffled minibatches of T N / num_minibatch
  /// (the remainder dropped, as torch's BatchSampler with drop_last).
  [[nodiscard]] std::vector<std::vector<Index>> minibatches(Index num_minibatch, Rng& rng) const {
    std::vector<Index> order;
    std::vector<std::vector<Index>> out;
    minibatches(num_minibatch, rng, order, out);
    return out;
  }
  /// The same into `out`, shuffling in `order` (both reused from call to call).
  void minibatches(Index num_minibatch, Rng& rng, std::vector<Index>& order,
                   std::vector<std::vector<Index>>& out) const {
    const Index n = T_ * N_;
    detail::require(num_minibatch > 0 && num_minibatch <= n,
                    "RolloutStorage::minibatches: expected 1..", n, " minibatches, got ",
                    num_minibatch);
    order.resize(static_cast<std::size_t>(n));
    std::iota(order.begin(), order.end(), Index(0));
    for (Index k = n - 1; k > 0; --k)
      std::swap(order[std::size_t(k)], order[std::size_t(rng.below(std::uint64_t(k + 1)))]);
    const Index size = n / num_minibatch;
    out.resize(static_cast<std::size_t>(num_minibatch));
    for (Index b = 0; b < num_minibatch; ++b)
      out[std::size_t(b)].assign(order.begin() + b * size, order.begin() + (b + 1) * size);
  }

  /// The inputs of steps 0..T-1 (what the actions were taken from).
  [[nodiscard]] PolicyInput<Scalar> acted_inputs() const {
    PolicyInput<Scalar> out;
    acted_inputs(out);
    return out;
  }
  void acted_inputs(PolicyInput<Scalar>& out) const {
    const auto head = [&](const Matrix<Scalar>& m, Matrix<Scalar>& o) {
      if (m.size() > 0) o = m.leftCols(T_ * N_);
    };
    head(inputs.state, out.state);
    head(inputs.latent, out.latent);
    head(inputs.belief, out.belief);
    head(inputs.task, out.task);
  }

  PolicyInput<Scalar> inputs;                                    ///< (T+1) N columns
  Matrix<Scalar> actions;                                        ///< T N
  RowVector<Scalar> rewards_raw, rewards_normalised, log_probs;  ///< T N
  Matrix<Scalar> next_states;       ///< T N: s_{t+1} before any reset (set_next_states)
  RowVector<Scalar> rewards_bonus;  ///< T N: the exploration bonus of each step, once computed
  RowVector<Scalar> values, returns, masks, bad_masks;  ///< (T+1) N

  /// Saves or restores every stored matrix and the step; the sizes are the constructor's (see
  /// core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("inputs.state", inputs.state);
    ar("inputs.latent", inputs.latent);
    ar("inputs.belief", inputs.belief);
    ar("inputs.task", inputs.task);
    ar("actions", actions);
    ar("rewards_raw", rewards_raw);
    ar("rewards_normalised", rewards_normalised);
    ar("log_probs", log_probs);
    ar("next_states", next_states);
    ar("rewards_bonus", rewards_bonus);
    ar("values", values);
    ar("returns", returns);
    ar("masks", masks);
    ar("bad_masks", bad_masks);
    ar("step", step_);
    detail::require(step_ >= 0 && step_ <= T_, "RolloutStorage: the checkpoint's step ", step_,
                    " is outside [0, ", T_, "]");
  }

 private:
  void write_inputs(Index t, const PolicyInput<Scalar>& in) {
    const auto put = [&](Matrix<Scalar>& m, const Matrix<Scalar>& x, const char* name) {
      if (m.size() == 0) return;
      if (x.rows() != m.rows() || x.cols() != N_)  // the message is built only for the error
        detail::require_shape((std::string("RolloutStorage: input ") + name).c_str(), x, m.rows(),
                              N_);
      m.middleCols(t * N_, N_) = x;
    };
    put(inputs.state, in.state, "state");
    put(inputs.latent, in.latent, "latent");
    put(inputs.belief, in.belief, "belief");
    put(inputs.task, in.task, "task");
  }

  Index T_, N_;
  Index step_ = 0;
};

}  // namespace hyperx::rl

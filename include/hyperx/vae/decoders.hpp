// The VariBAD decoders: reward p(r_{t+1} | s_t, a_t, s_{t+1}, m), state p(s_{t+1} | s_t, a_t, m)
// and task p(task | m). Transitions are embedded once each; the MLP on [m; embeddings] is a
// SplitInputMlp evaluated over (latent, transition) pairs.
#pragma once

#include <memory>
#include <optional>

#include "hyperx/nn/categorical.hpp"
#include "hyperx/vae/config.hpp"
#include "hyperx/vae/feature_extractor.hpp"
#include "hyperx/vae/split_input_mlp.hpp"
#include "hyperx/vae/trajectory_batch.hpp"

namespace hyperx::vae {

/// Embedded transitions of a batch and what the backward pass needs.
template <class Scalar>
struct TransitionEmbedding {
  Matrix<Scalar> prev_obs, actions, next_obs;  ///< inputs (actions after the optional tanh)
  Matrix<Scalar> e_prev, e_action, e_next;     ///< per-input embeddings
  Matrix<Scalar> e;                            ///< concatenated decoder input (without the latent)
};

/// p(r_{t+1} | s_t, a_t, s_{t+1}, m): input [m; e(s_{t+1}); e(a_t); e(s_t)] (the action and the
/// previous state optional), one state embedding shared by both states, as the reference.
template <class Scalar>
class RewardDecoder {
 public:
  RewardDecoder(nn::ParameterArena<Scalar>& arena, const VaeConfig& c, Rng& rng)
      : input_action_(c.input_action),
        input_prev_state_(c.input_prev_state),
        squash_(c.squash_actions),
        scope_(std::make_unique<typename nn::ParameterArena<Scalar>::GroupScope>(arena,
                                                                                 "reward_decoder")),
        state_embed_(arena, "state_embed", c.state_dim, c.state_embedding_size, rng),
        action_embed_(arena, "action_embed", c.action_dim,
                      c.input_action ? c.action_embedding_size : 0, rng),
        mlp_(arena, "mlp", c.latent_dim,
             c.state_embedding_size * (c.input_prev_state ? 2 : 1) +
                 (c.input_action ? c.action_embedding_size : 0),
             c.reward_decoder_layers, 1, rng) {
    scope_.reset();
  }

  [[nodiscard]] SplitInputMlp<Scalar>& mlp() { return mlp_; }

  /// Embeds every transition (column) of prev_obs, actions, next_obs.
  void embed(const MatrixRef<Scalar>& prev_obs, const MatrixRef<Scalar>& actions,
             const MatrixRef<Scalar>& next_obs, TransitionEmbedding<Scalar>& t) const {
    t.prev_obs = prev_obs;
    t.next_obs = next_obs;
    t.actions = squash_ ? Matrix<Scalar>(actions.array().tanh().matrix()) : Matrix<Scalar>(actions);
    state_embed_.forward(t.next_obs, t.e_next);
    if (input_action_)
      action_embed_.forward(t.actions, t.e_action);
    else
      t.e_action.resize(0, actions.cols());
    if (input_prev_state_)
      state_embed_.forward(t.prev_obs, t.e_prev);
    else
      t.e_prev.resize(0, actions.cols());
    t.e.resize(t.e_next.rows() + t.e_action.rows() + t.e_prev.rows(), next_obs.cols());
    t.e << t.e_next, t.e_action, t.e_prev;
  }

  /// Accumulates the embeddings' parameter gradients from dL/de (rows as `embed` stacked them).
  void backward_embedding(const TransitionEmbedding<Scalar>& t, const Matrix<Scalar>& de) {
    const Index ns = t.e_next.rows(), na = t.e_action.rows(), np = t.e_prev.rows();
    Matrix<Scalar> d_next = de.topRows(ns), d_action = de.middleRows(ns, na),
                   d_prev = de.bottomRows(np);
    state_embed_.backward(t.next_obs, t.e_next, d_next);
    if (input_action_) action_embed_.backward(t.actions, t.e_action, d_action);
    if (input_prev_state_) state_embed_.backward(t.prev_obs, t.e_prev, d_prev);
  }

 private:
  bool input_action_, input_prev_state_, squash_;
  std::unique_ptr<typename nn::ParameterArena<Scalar>::GroupScope> scope_;
  FeatureExtractor<Scalar> state_embed_, action_embed_;
  SplitInputMlp<Scalar> mlp_;
};

/// p(s_{t+1} | s_t, a_t, m): input [m; e(s_t); e(a_t)], output the next state.
template <class Scalar>
class StateDecoder {
 public:
  StateDecoder(nn::ParameterArena<Scalar>& arena, const VaeConfig& c, Rng& rng)
      : squash_(c.squash_actions),
        scope_(std::make_unique<typename nn::ParameterArena<Scalar>::GroupScope>(arena,
                                                                                 "state_decoder")),
        state_embed_(arena, "state_embed", c.state_dim, c.state_embedding_size, rng),
        action_embed_(arena, "action_embed", c.action_dim, c.action_embedding_size, rng),
        mlp_(arena, "mlp", c.latent_dim, c.state_embedding_size + c.action_embedding_size,
             c.state_decoder_layers, c.state_dim, rng) {
    scope_.reset();
  }

  [[nodiscard]] SplitInputMlp<Scalar>& mlp() { return mlp_; }

  void embed(const MatrixRef<Scalar>& prev_obs, const MatrixRef<Scalar>& actions,
             TransitionEmbedding<Scalar>& t) const {
    t.prev_obs = prev_obs;
    t.actions = squash_ ? Matrix<Scalar>(actions.array().tanh().matrix()) : Matrix<Scalar>(actions);
    state_embed_.forward(t.prev_obs, t.e_prev);
    action_embed_.forward(t.actions, t.e_action);
    t.e.resize(t.e_prev.rows() + t.e_action.rows(), prev_obs.cols());
    t.e << t.e_prev, t.e_action;
  }

  void backward_embedding(const TransitionEmbedding<Scalar>& t, const Matrix<Scalar>& de) {
    Matrix<Scalar> d_prev = de.topRows(t.e_prev.rows()),
                   d_action = de.bottomRows(t.e_action.rows());
    state_embed_.backward(t.prev_obs, t.e_prev, d_prev);
    action_embed_.backward(t.actions, t.e_action, d_action);
  }

 private:
  bool squash_;
  std::unique_ptr<typename nn::ParameterArena<Scalar>::GroupScope> scope_;
  FeatureExtractor<Scalar> state_embed_, action_embed_;
  SplitInputMlp<Scalar> mlp_;
};

/// p(task | m): an MLP on the latent sample; the task vector by MSE (Description) or the task
/// id by cross-entropy (Id).
template <class Scalar>
class TaskDecoder {
 public:
  TaskDecoder(nn::ParameterArena<Scalar>& arena, const VaeConfig& c, Rng& rng)
      : type_(c.task_pred_type),
        mlp_(arena, "task_decoder", widths(c), nn::Activation::ReLU, rng) {}

  [[nodiscard]] TaskPrediction type() const { return type_; }

  /// Loss per column of Z (latent_dim x n): mean squared error to tasks(:, col_task[j]) or the
  /// cross-entropy of ids[col_task[j]]. With weights w, returns sum_j w_j loss_j and
  /// accumulates `scale` times the gradients into the parameters and into dZ (when not null).
  Scalar weighted_loss(const MatrixRef<Scalar>& Z, const std::vector<Index>& z_cols,
                       const std::vector<Index>& task_of, const std::vector<Scalar>& weight,
                       const MatrixRef<Scalar>& tasks, const std::vector<Index>& ids,
                       Matrix<Scalar>* dZ, Scalar scale = 1) {
    const Index n = static_cast<Index>(z_cols.size());
    Matrix<Scalar> x(Z.rows(), n);
    for (Index j = 0; j < n; ++j) x.col(j) = Z.col(z_cols[std::size_t(j)]);
    nn::MlpCache<Scalar> cache;
    const Matrix<Scalar>& y = mlp_.forward(x, cache);
    Matrix<Scalar> dy(y.rows(), n);
    Scalar loss = 0;
    if (type_ == TaskPrediction::Description) {
      detail::require_rows("TaskDecoder: tasks", tasks, y.rows());
      for (Index j = 0; j < n; ++j) {
        const Scalar w = weight[std::size_t(j)] / Scalar(y.rows());
        dy.col(j) = y.col(j) - tasks.col(task_of[std::size_t(j)]);
        loss += w * dy.col(j).squaredNorm();
        dy.col(j) *= Scalar(2) * w * scale;
      }
    } else {
      std::vector<Index> labels(static_cast<std::size_t>(n));
      for (Index j = 0; j < n; ++j)
        labels[std::size_t(j)] = ids.at(std::size_t(task_of[std::size_t(j)]));
      using C = nn::Categorical<Scalar>;
      const Eigen::Map<const RowVector<Scalar>> w(weight.data(), n);
      loss = -(C::log_prob(y, labels).array() * w.array()).sum();
      dy = C::backward(y, labels, -scale * w, RowVector<Scalar>::Zero(n));
    }
    Matrix<Scalar> dx;
    mlp_.backward(dy, cache, &dx);
    if (dZ)
      for (Index j = 0; j < n; ++j) dZ->col(z_cols[std::size_t(j)]) += dx.col(j);
    return loss;
  }

  /// Unweighted loss per column of Z, no gradients.
  [[nodiscard]] RowVector<Scalar> loss_per_column(const MatrixRef<Scalar>& Z,
                                                  const MatrixRef<Scalar>& tasks,
                                                  const std::vector<Index>& ids) const {
    const Matrix<Scalar> y = mlp_.forward(Z);
    if (type_ == TaskPrediction::Description)
      return (y - tasks).array().square().colwise().mean().matrix();
    return -nn::Categorical<Scalar>::log_prob(y, ids);
  }

 private:
  static std::vector<Index> widths(const VaeConfig& c) {
    std::vector<Index> w{c.latent_dim};
    w.insert(w.end(), c.task_decoder_layers.begin(), c.task_decoder_layers.end());
    w.push_back(c.task_pred_type == TaskPrediction::Description ? c.task_dim : c.num_tasks);
    return w;
  }

  TaskPrediction type_;
  nn::Mlp<Scalar> mlp_;
};

}  // namespace hyperx::vae

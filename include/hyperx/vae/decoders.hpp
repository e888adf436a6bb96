// The VariBAD decoders: reward p(r_{t+1} | s_t, a_t, s_{t+1}, m), state p(s_{t+1} | s_t, a_t, m)
// and task p(task | m). Transitions are embedded once each; the MLP on [m; embeddings] is a
// SplitInputMlp evaluated over (latent, transition) pairs.
#pragma once

#include <algorithm>
#include <memory>
#include <optional>
#include <string>
#include <vector>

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
  std::vector<Matrix<Scalar>> parts;           ///< each part's embedding, in input order
  Matrix<Scalar> e;                            ///< concatenated decoder input (without the latent)
  Matrix<Scalar> de;                           ///< dL/de, for backward_embedding
  std::vector<Matrix<Scalar>> d_parts;         ///< scratch of backward_embedding, one per part
};

/// The parts of a transition (s_t, a_t, s_{t+1}) a decoder can take as input.
enum class TransitionPart { PrevState, Action, NextState };

/// A decoder p(y | transition, m): each chosen part of the transition embedded by a one-layer
/// ReLU feature extractor (one state extractor serves both states, as in the reference), then
/// a SplitInputMlp on [m; embeddings] evaluated over (latent, transition) pairs.
template <class Scalar>
class TransitionDecoder {
 public:
  TransitionDecoder(nn::ParameterArena<Scalar>& arena, const std::string& name, const VaeConfig& c,
                    std::vector<TransitionPart> inputs, const std::vector<Index>& layers,
                    Index out_dim, Rng& rng)
      : inputs_(std::move(inputs)),
        squash_(c.squash_actions),
        scope_(std::make_unique<typename nn::ParameterArena<Scalar>::GroupScope>(arena, name)),
        state_embed_(arena, "state_embed", c.state_dim, c.state_embedding_size, rng),
        action_embed_(arena, "action_embed", c.action_dim,
                      uses(TransitionPart::Action) ? c.action_embedding_size : 0, rng),
        mlp_(arena, "mlp", c.latent_dim, embed_width(c), layers, out_dim, rng) {
    scope_.reset();
  }

  [[nodiscard]] SplitInputMlp<Scalar>& mlp() { return mlp_; }

  /// Embeds every transition (column) of (prev_obs, actions, next_obs).
  void embed(const MatrixRef<Scalar>& prev_obs, const MatrixRef<Scalar>& actions,
             const MatrixRef<Scalar>& next_obs, TransitionEmbedding<Scalar>& t) const {
    t.prev_obs = prev_obs;
    t.next_obs = next_obs;
    if (squash_)
      t.actions = actions.array().tanh().matrix();
    else
      t.actions = actions;
    t.parts.resize(inputs_.size());
    Index rows = 0;
    for (std::size_t p = 0; p < inputs_.size(); ++p) {
      extractor(inputs_[p]).forward(input(t, inputs_[p]), t.parts[p]);
      rows += t.parts[p].rows();
    }
    t.e.resize(rows, actions.cols());
    Index r = 0;
    for (const auto& part : t.parts) {
      t.e.middleRows(r, part.rows()) = part;
      r += part.rows();
    }
  }

  /// Accumulates the embeddings' parameter gradients from dL/de (rows as `embed` stacked them).
  void backward_embedding(TransitionEmbedding<Scalar>& t, const Matrix<Scalar>& de) {
    Index r = 0;
    for (std::size_t p = 0; p < inputs_.size(); ++p) {
      const Index rows = t.parts[p].rows();
      t.d_parts.resize(inputs_.size());
      Matrix<Scalar>& d = t.d_parts[p];
      d = de.middleRows(r, rows);
      r += rows;
      extractor(inputs_[p]).backward(input(t, inputs_[p]), t.parts[p], d);
    }
  }

 private:
  [[nodiscard]] bool uses(TransitionPart part) const {
    return std::find(inputs_.begin(), inputs_.end(), part) != inputs_.end();
  }
  [[nodiscard]] Index embed_width(const VaeConfig& c) const {
    Index w = 0;
    for (TransitionPart p : inputs_)
      w += p == TransitionPart::Action ? c.action_embedding_size : c.state_embedding_size;
    return w;
  }
  [[nodiscard]] const FeatureExtractor<Scalar>& extractor(TransitionPart p) const {
    return p == TransitionPart::Action ? action_embed_ : state_embed_;
  }
  [[nodiscard]] FeatureExtractor<Scalar>& extractor(TransitionPart p) {
    return p == TransitionPart::Action ? action_embed_ : state_embed_;
  }
  static const Matrix<Scalar>& input(const TransitionEmbedding<Scalar>& t, TransitionPart p) {
    return p == TransitionPart::PrevState ? t.prev_obs
           : p == TransitionPart::Action  ? t.actions
                                          : t.next_obs;
  }

  std::vector<TransitionPart> inputs_;
  bool squash_;
  std::unique_ptr<typename nn::ParameterArena<Scalar>::GroupScope> scope_;
  FeatureExtractor<Scalar> state_embed_, action_embed_;
  SplitInputMlp<Scalar> mlp_;
};

/// p(r_{t+1} | s_t, a_t, s_{t+1}, m): input [m; e(s_{t+1}); e(a_t); e(s_t)], the action and the
/// previous state optional (`input_action`, `input_prev_state`).
template <class Scalar>
class RewardDecoder : public TransitionDecoder<Scalar> {
 public:
  RewardDecoder(nn::ParameterArena<Scalar>& arena, const VaeConfig& c, Rng& rng)
      : TransitionDecoder<Scalar>(arena, "reward_decoder", c, inputs(c), c.reward_decoder_layers, 1,
                                  rng) {}

 private:
  static std::vector<TransitionPart> inputs(const VaeConfig& c) {
    std::vector<TransitionPart> in{TransitionPart::NextState};
    if (c.input_action) in.push_back(TransitionPart::Action);
    if (c.input_prev_state) in.push_back(TransitionPart::PrevState);
    return in;
  }
};

/// p(s_{t+1} | s_t, a_t, m): input [m; e(s_t); e(a_t)], output the next state.
template <class Scalar>
class StateDecoder : public TransitionDecoder<Scalar> {
 public:
  StateDecoder(nn::ParameterArena<Scalar>& arena, const VaeConfig& c, Rng& rng)
      : TransitionDecoder<Scalar>(arena, "state_decoder", c,
                                  {TransitionPart::PrevState, TransitionPart::Action},
                                  c.state_decoder_layers, c.state_dim, rng) {}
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
    nn::MlpCache<Scalar>& cache = cache_;
    Matrix<Scalar>& x = cache.input();
    x.resize(Z.rows(), n);
    for (Index j = 0; j < n; ++j) x.col(j) = Z.col(z_cols[std::size_t(j)]);
    const Matrix<Scalar>& y = mlp_.forward_cached(cache);
    Matrix<Scalar>& dy = dy_;
    dy.resize(y.rows(), n);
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
      std::vector<Index>& labels = labels_;
      labels.resize(static_cast<std::size_t>(n));
      for (Index j = 0; j < n; ++j)
        labels[std::size_t(j)] = ids.at(std::size_t(task_of[std::size_t(j)]));
      using C = nn::Categorical<Scalar>;
      const Eigen::Map<const RowVector<Scalar>> w(weight.data(), n);
      loss = -(C::log_prob(y, labels).array() * w.array()).sum();
      dy = C::backward(y, labels, -scale * w, RowVector<Scalar>::Zero(n));
    }
    mlp_.backward(dy, cache, dZ ? &dx_ : nullptr);
    if (dZ)
      for (Index j = 0; j < n; ++j) dZ->col(z_cols[std::size_t(j)]) += dx_.col(j);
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
  // Kept between calls of weighted_loss, so that a steady-state update allocates nothing.
  nn::MlpCache<Scalar> cache_;
  Matrix<Scalar> dy_, dx_;
  std::vector<Index> labels_;
};

}  // namespace hyperx::vae

// Novelty bonuses from random prior functions: on the hyper-state (the HyperX bonus), on the
// state only, or on the belief only.
#pragma once

#include <cmath>
#include <string>

#include "hyperx/bonus/bonus_batch.hpp"
#include "hyperx/bonus/rnd.hpp"

namespace hyperx::bonus {

enum class NoveltyOf { HyperState, State, Belief };

/// r(s+) from an RndEnsemble on (s restricted to state_expl_idx, b), on s, or on b.
///
/// The predictor trains on hyper-states from the belief model's trajectory buffer, their
/// beliefs recomputed with the current encoder, as the reference does: floor(sqrt(batch))
/// steps from each of floor(batch / floor(sqrt(batch))) trajectories (11 x 11 = 121 for 128).
template <class Scalar, NoveltyOf What>
class Novelty {
 public:
  static constexpr const char* name = What == NoveltyOf::HyperState ? "hyperstate"
                                      : What == NoveltyOf::State    ? "state"
                                                                    : "belief";

  Novelty(const BonusConfig& c, const BonusDims& d, std::uint64_t seed)
      : config_(c), state_idx_(state_indices(c, d)), rnd_(c, part_dims(c, d), seed) {
    detail::require(What == NoveltyOf::State || d.belief_dim > 0, "Novelty(", name,
                    "): the belief dimension must be positive, got ", d.belief_dim);
  }

  [[nodiscard]] static double weight(const BonusConfig& c) {
    return What == NoveltyOf::HyperState ? c.weight_exploration_bonus_hyperstate
           : What == NoveltyOf::State    ? c.weight_exploration_bonus_state
                                         : c.weight_exploration_bonus_belief;
  }
  [[nodiscard]] RndEnsemble<Scalar>& rnd() { return rnd_; }

  /// The raw bonus of every hyper-state of the batch; updates the input normalisation first
  /// (the reference does so with every rollout).
  BonusValue<Scalar> reward(const BonusBatch<Scalar>& batch, vae::VariBad<Scalar>*, Rng&) {
    const InputParts<Scalar> x = parts(batch.next_states, batch.belief_vectors());
    rnd_.update_normalisation(x);
    BonusValue<Scalar> v;
    v.total = rnd_.bonus(x);
    v.parts.emplace_back(std::string(name) + "_raw", v.total);
    return v;
  }

  /// One predictor step on a batch drawn from the belief model's trajectory buffer.
  void update(double, vae::VariBad<Scalar>* model, Rng& rng) {
    detail::require(model != nullptr, "Novelty(", name,
                    ")::update: needs the belief model for its buffer");
    const Index per_traj = std::max<Index>(1, Index(std::sqrt(double(config_.rpf_batch_size))));
    const Index trajs = std::max<Index>(1, config_.rpf_batch_size / per_traj);
    const auto batch = model->buffer().sample(trajs, rng);
    const Index B = batch.batch();
    vae::EncoderCache<Scalar> cache;
    vae::Belief<Scalar> q;
    model->encoder().encode(batch.actions, batch.next_obs, batch.rewards, B, cache, q);
    const Index L = q.mean.rows();
    std::vector<Index> steps;  // (t, b) column of s_{t+1}; its belief is b_{t+1}
    for (Index b = 0; b < B; ++b) {
      const Index len = batch.lengths[std::size_t(b)];
      if (len == 0) continue;
      for (Index k = 0; k < per_traj; ++k)
        steps.push_back(Index(rng.below(std::uint64_t(len))) * B + b);
    }
    Matrix<Scalar> s(batch.next_obs.rows(), Index(steps.size())), bel(2 * L, Index(steps.size()));
    for (std::size_t j = 0; j < steps.size(); ++j) {
      s.col(Index(j)) = batch.next_obs.col(steps[j]);
      bel.col(Index(j)) << q.mean.col(steps[j] + B), q.logvar.col(steps[j] + B);
    }
    last_loss_ = rnd_.update(parts(s, bel));
  }

  [[nodiscard]] Scalar last_loss() const { return last_loss_; }

 private:
  static std::vector<Index> state_indices(const BonusConfig& c, const BonusDims& d) {
    std::vector<Index> idx;
    if (c.state_expl_idx && !c.state_expl_idx->empty()) {
      for (Index i : *c.state_expl_idx)
        detail::require(i >= 0 && i < d.state_dim, "BonusConfig.state_expl_idx: index ", i,
                        " is outside [0, ", d.state_dim, ")");
      idx = *c.state_expl_idx;
    } else {
      for (Index i = 0; i < d.state_dim; ++i) idx.push_back(i);
    }
    return idx;
  }
  static std::vector<Index> part_dims(const BonusConfig& c, const BonusDims& d) {
    const Index s = Index(state_indices(c, d).size());
    if (What == NoveltyOf::HyperState) return {s, d.belief_dim};
    if (What == NoveltyOf::State) return {s};
    return {d.belief_dim};
  }
  [[nodiscard]] InputParts<Scalar> parts(const Matrix<Scalar>& states,
                                         const Matrix<Scalar>& beliefs) const {
    Matrix<Scalar> s(Index(state_idx_.size()), states.cols());
    for (std::size_t r = 0; r < state_idx_.size(); ++r) s.row(Index(r)) = states.row(state_idx_[r]);
    if (What == NoveltyOf::HyperState) return {s, beliefs};
    if (What == NoveltyOf::State) return {s};
    return {beliefs};
  }

  BonusConfig config_;
  std::vector<Index> state_idx_;
  RndEnsemble<Scalar> rnd_;
  Scalar last_loss_ = 0;
};

template <class Scalar>
using HyperStateNovelty = Novelty<Scalar, NoveltyOf::HyperState>;
template <class Scalar>
using StateNovelty = Novelty<Scalar, NoveltyOf::State>;
template <class Scalar>
using BeliefNovelty = Novelty<Scalar, NoveltyOf::Belief>;

/// The HyperX error bonus: the VAE's reconstruction loss of each step's transition given the
/// posterior that has just seen it (vae::VariBad::reconstruction_error).
template <class Scalar>
class VaeError {
 public:
  static constexpr const char* name = "vae_error";
  VaeError(const BonusConfig&, const BonusDims&, std::uint64_t) {}
  [[nodiscard]] static double weight(const BonusConfig& c) {
    return c.weight_exploration_bonus_vae_error;
  }

  BonusValue<Scalar> reward(const BonusBatch<Scalar>& batch, vae::VariBad<Scalar>* model, Rng&) {
    detail::require(model != nullptr, "VaeError::reward: needs the belief model");
    BonusValue<Scalar> v;
    v.total = model->reconstruction_error(batch.beliefs, batch.prev_states, batch.actions,
                                          batch.rewards, batch.next_states);
    v.parts.emplace_back("vae_error_raw", v.total);
    return v;
  }
  void update(double, vae::VariBad<Scalar>*, Rng&) {}  // trained with the VAE itself
};

}  // namespace hyperx::bonus

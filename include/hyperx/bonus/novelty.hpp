// Novelty bonuses from random prior functions: on the hyper-state (the HyperX bonus), on the
// state only, or on the belief only.
#pragma once

#include <cmath>
#include <string>

#include "hyperx/bonus/belief_model.hpp"
#include "hyperx/bonus/bonus_batch.hpp"
#include "hyperx/bonus/compose.hpp"
#include "hyperx/bonus/hyper_state_buffer.hpp"
#include "hyperx/bonus/rnd.hpp"

namespace hyperx::bonus {

enum class NoveltyOf { HyperState, State, Belief };

/// r(s+) from an RndEnsemble on (s restricted to state_expl_idx, b), on s, or on b.
///
/// The predictor trains every rpf_update_frequency calls of `update`. With a belief model that
/// replays hyper-states (ReplaysHyperStates), on hyper-states from its trajectory buffer with
/// the beliefs recomputed by the current encoder, as the reference does: floor(sqrt(batch))
/// steps from each of floor(batch / floor(sqrt(batch))) trajectories (11 x 11 = 121 for 128).
/// Otherwise (no model, beliefs from an oracle, or a model without a buffer such as RL2), on
/// rpf_batch_size hyper-states drawn uniformly from a ring of the last size_rpf_buffer seen
/// (their state_expl_idx entries only: the oracle's ring of 10^7 keeps 3 numbers each).
template <class Scalar, NoveltyOf What>
class Novelty {
 public:
  static constexpr const char* name = What == NoveltyOf::HyperState ? "hyperstate"
                                      : What == NoveltyOf::State    ? "state"
                                                                    : "belief";

  Novelty(const BonusConfig& c, const BonusDims& d, std::uint64_t seed)
      : config_(c),
        state_idx_(state_indices(c, d)),
        rnd_(c, part_dims(c, d), seed),
        seen_(c.size_rpf_buffer, Index(state_idx_.size()), std::max<Index>(d.belief_dim, 1)) {
    detail::require(What == NoveltyOf::State || d.belief_dim > 0, "Novelty(", name,
                    "): the belief dimension must be positive, got ", d.belief_dim);
    belief_dim_ = d.belief_dim;
  }

  [[nodiscard]] static double weight(const BonusConfig& c) {
    return What == NoveltyOf::HyperState ? c.weight_exploration_bonus_hyperstate
           : What == NoveltyOf::State    ? c.weight_exploration_bonus_state
                                         : c.weight_exploration_bonus_belief;
  }
  [[nodiscard]] RndEnsemble<Scalar>& rnd() { return rnd_; }
  static std::vector<std::string> part_names() { return {raw_label()}; }

  /// The raw bonus of every hyper-state of the batch; updates the input normalisation first
  /// (the reference does so with every rollout).
  template <class Model>
  BonusValue<Scalar> reward(const BonusBatch<Scalar>& batch, Model* model, Rng& rng) {
    return value_of(*this, batch, model, rng);
  }
  template <class Model>
  void reward(const BonusBatch<Scalar>& batch, Model* model, Rng&, BonusValue<Scalar>& out) {
    batch.belief_vectors(beliefs_);
    select(batch.next_states, states_);
    parts(states_, beliefs_, x_);
    rnd_.update_normalisation(x_);
    // Without a replaying model the predictor trains on the hyper-states seen; with one it
    // trains on the model's buffer (re-encoded), so keeping them would only cost memory.
    if (!replays(model)) {
      if (belief_dim_ > 0) {
        seen_.add(states_, beliefs_);
      } else {
        no_belief_.setZero(1, batch.size());
        seen_.add(states_, no_belief_);
      }
    }
    rnd_.bonus(x_, out.total);
    out.push_part(raw_label(), out.total);
  }

  /// One predictor step every rpf_update_frequency calls (the class comment says on what); a
  /// call that fails does not count.
  template <class Model>
  void update(double, Model* model, Rng& rng) {
    if (calls_ % config_.rpf_update_frequency != 0) {
      ++calls_;
      return;
    }
    Training& w = training_;
    if (replays(model)) {
      if constexpr (ReplaysHyperStates<Model, Scalar>) {
        const Index per_traj = std::max<Index>(1, Index(std::sqrt(double(config_.rpf_batch_size))));
        const Index trajs = std::max<Index>(1, config_.rpf_batch_size / per_traj);
        model->replay_hyper_states(trajs, per_traj, rng, w.replayed, w.beliefs);
        select(w.replayed, w.states);
      }
    } else {
      detail::require(seen_.size() > 0, "Novelty(", name, ")::update: no hyper-states seen yet");
      seen_.sample(config_.rpf_batch_size, rng, w.states, w.beliefs);
    }
    parts(w.states, w.beliefs, w.x);
    last_loss_ = rnd_.update(w.x);
    ++calls_;
  }

  [[nodiscard]] Scalar last_loss() const { return last_loss_; }
  [[nodiscard]] const HyperStateBuffer<Scalar>& seen() const { return seen_; }

  /// Saves or restores the ensemble, the ring of seen hyper-states, the call count (the update
  /// schedule) and the last loss (see core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    ar("rnd", rnd_);
    ar("seen", seen_);
    ar("calls", calls_);
    ar("last_loss", last_loss_);
  }

 private:
  static const std::string& raw_label() {
    static const std::string label = std::string(name) + "_raw";
    return label;
  }
  /// Whether the predictor trains on hyper-states replayed by `model`.
  template <class Model>
  static bool replays(const Model* model) {
    if constexpr (ReplaysHyperStates<Model, Scalar>)
      return model != nullptr;
    else
      return false;
  }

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
  /// The state entries the bonus sees (state_expl_idx; all by default), into s.
  void select(const Matrix<Scalar>& states, Matrix<Scalar>& s) const {
    s.resize(Index(state_idx_.size()), states.cols());
    for (std::size_t r = 0; r < state_idx_.size(); ++r) s.row(Index(r)) = states.row(state_idx_[r]);
  }
  /// The RND's input parts from selected states and beliefs, into x.
  void parts(const Matrix<Scalar>& states, const Matrix<Scalar>& beliefs,
             InputParts<Scalar>& x) const {
    x.resize(What == NoveltyOf::HyperState ? 2 : 1);
    if (What != NoveltyOf::Belief) x[0] = states;
    if (What != NoveltyOf::State) x.back() = beliefs;
  }

  BonusConfig config_;
  std::vector<Index> state_idx_;
  RndEnsemble<Scalar> rnd_;
  HyperStateBuffer<Scalar> seen_;
  Index belief_dim_ = 0;
  long long calls_ = 0;
  Scalar last_loss_ = 0;
  // Kept between calls, so that the steady state allocates nothing: the rollout's hyper-states
  // for the bonus, and the predictor's training batch (another size).
  Matrix<Scalar> beliefs_, states_, no_belief_;
  InputParts<Scalar> x_;
  struct Training {
    Matrix<Scalar> replayed, states, beliefs;
    InputParts<Scalar> x;
  } training_;
};

template <class Scalar>
using HyperStateNovelty = Novelty<Scalar, NoveltyOf::HyperState>;
template <class Scalar>
using StateNovelty = Novelty<Scalar, NoveltyOf::State>;
template <class Scalar>
using BeliefNovelty = Novelty<Scalar, NoveltyOf::Belief>;

/// The HyperX error bonus: the belief model's reconstruction loss of each step's transition
/// given the posterior that has just seen it. Any model that ScoresTransitions carries it
/// (vae::VariBad::reconstruction_error).
template <class Scalar>
class VaeError {
 public:
  static constexpr const char* name = "vae_error";
  VaeError(const BonusConfig&, const BonusDims&, std::uint64_t) {}
  [[nodiscard]] static double weight(const BonusConfig& c) {
    return c.weight_exploration_bonus_vae_error;
  }
  static std::vector<std::string> part_names() { return {raw_label()}; }

  template <class Model>
  BonusValue<Scalar> reward(const BonusBatch<Scalar>& batch, Model* model, Rng& rng) {
    static_assert(ScoresTransitions<Model, Scalar>,
                  "bonus::VaeError: the belief model must score transitions "
                  "(RowVector<Scalar> reconstruction_error(belief, prev_states, actions, "
                  "rewards, next_states); see bonus/belief_model.hpp)");
    return value_of(*this, batch, model, rng);
  }
  template <class Model>
  void reward(const BonusBatch<Scalar>& batch, Model* model, Rng&, BonusValue<Scalar>& out) {
    detail::require(model != nullptr, "VaeError::reward: needs the belief model");
    if constexpr (requires {
                    model->reconstruction_error(batch.beliefs, batch.prev_states, batch.actions,
                                                batch.rewards, batch.next_states, out.total);
                  })
      model->reconstruction_error(batch.beliefs, batch.prev_states, batch.actions, batch.rewards,
                                  batch.next_states, out.total);
    else
      out.total = model->reconstruction_error(batch.beliefs, batch.prev_states, batch.actions,
                                              batch.rewards, batch.next_states);
    out.push_part(raw_label(), out.total);
  }
  template <class Model>
  void update(double, Model*, Rng&) {}  // trained with the belief model itself
  /// Stateless: saves nothing (the belief model is saved on its own).
  template <class Archive>
  void serialize(Archive&) {}

 private:
  static const std::string& raw_label() {
    static const std::string label = std::string(name) + "_raw";
    return label;
  }
};

}  // namespace hyperx::bonus

// What the bonuses need of a belief model, and nothing more: the narrow interfaces through
// which an error bonus and a novelty bonus see the model, so that any model providing them
// carries those bonuses (vae::VariBad provides both; rl2::Rl2 neither).
#pragma once

#include <concepts>

#include "hyperx/core/rng.hpp"
#include "hyperx/core/types.hpp"
#include "hyperx/vae/belief.hpp"

namespace hyperx::bonus {

/// A model that scores transitions: for each column j, how badly the model reconstructs
/// transition (s_j, a_j, r_j, s'_j) under belief j (the HyperX error bonus, eq. 9).
template <class M, class Scalar>
concept ScoresTransitions = requires(M& m, const vae::Belief<Scalar>& belief,
                                     const Matrix<Scalar>& x) {
  { m.reconstruction_error(belief, x, x, x, x) } -> std::same_as<RowVector<Scalar>>;
};

/// A model that replays hyper-states: `per_traj` steps from each of `trajs` stored
/// trajectories, the states s_{t+1} and beliefs [mean; logvar] of b_{t+1} recomputed by its
/// current encoder (what the reference trains the novelty predictor on).
template <class M, class Scalar>
concept ReplaysHyperStates = requires(M& m, Index n, Rng& rng, Matrix<Scalar>& states,
                                      Matrix<Scalar>& beliefs) {
  m.replay_hyper_states(n, n, rng, states, beliefs);
};

/// The model argument of a bonus used on its own (beliefs from elsewhere): pass a null
/// `NoBeliefModel*`. It satisfies neither interface.
struct NoBeliefModel {};

}  // namespace hyperx::bonus

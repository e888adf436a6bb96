// HyperX and the paper's ablations as compositions of bonuses.
#pragma once

#include "hyperx/bonus/compose.hpp"
#include "hyperx/bonus/novelty.hpp"

namespace hyperx::bonus {

/// HyperX: the hyper-state novelty and the VAE-error bonus, each normalised by its own return
/// scale and weighted, summed and annealed to zero over training.
template <class Scalar>
using HyperX = Annealed<Sum<Normalised<HyperStateNovelty<Scalar>>, Normalised<VaeError<Scalar>>>>;

/// Ablation: the hyper-state novelty bonus only.
template <class Scalar>
using HyperStateOnly = Annealed<Normalised<HyperStateNovelty<Scalar>>>;

/// Ablation: the VAE-error bonus only.
template <class Scalar>
using ErrorOnly = Annealed<Normalised<VaeError<Scalar>>>;

/// VariBAD with a state-novelty bonus (novelty in the environment's state space only).
template <class Scalar>
using VariBadStateNovelty = Annealed<Normalised<StateNovelty<Scalar>>>;

}  // namespace hyperx::bonus

// The HyperX / VariBAD agent in one include: the Agent template, the paper's compositions,
// presets, callbacks, checkpoints, load_run and the Actor that deploys a trained policy.
//
//   using Agent = hyperx::HyperXAgent<hyperx::env::TreasureMountain>;
//   Agent agent(hyperx::presets::treasure_mountain(), /*seed=*/73);
//   agent.train(hyperx::train::Progress{}, hyperx::train::CsvLog{"runs/tm"});
#pragma once

#include "hyperx/bonus/hyperx.hpp"
#include "hyperx/env.hpp"
#include "hyperx/optim/adam.hpp"
#include "hyperx/oracle/belief_oracle.hpp"
#include "hyperx/rl2/rl2.hpp"
#include "hyperx/train/actor.hpp"
#include "hyperx/train/agent.hpp"
#include "hyperx/train/callbacks.hpp"
#include "hyperx/train/checkpoint.hpp"
#include "hyperx/train/fields.hpp"
#include "hyperx/train/load_run.hpp"
#include "hyperx/train/presets.hpp"
#include "hyperx/vae/varibad.hpp"

namespace hyperx {

/// HyperX: VariBAD plus the hyper-state novelty and VAE-error bonuses, annealed.
template <class Env, class Scalar = float>
using HyperXAgent = Agent<vae::VariBad<Scalar>, bonus::HyperX<Scalar>, optim::Adam<Scalar>, Env>;

/// VariBAD: the same agent without a bonus.
template <class Env, class Scalar = float>
using VariBadAgent = Agent<vae::VariBad<Scalar>, bonus::None<Scalar>, optim::Adam<Scalar>, Env>;

/// Ablation: the hyper-state novelty bonus only.
template <class Env, class Scalar = float>
using HyperStateOnlyAgent =
    Agent<vae::VariBad<Scalar>, bonus::HyperStateOnly<Scalar>, optim::Adam<Scalar>, Env>;

/// Ablation: the VAE-error bonus only.
template <class Env, class Scalar = float>
using ErrorOnlyAgent =
    Agent<vae::VariBad<Scalar>, bonus::ErrorOnly<Scalar>, optim::Adam<Scalar>, Env>;

/// VariBAD with a novelty bonus on the environment state only.
template <class Env, class Scalar = float>
using VariBadStateNoveltyAgent =
    Agent<vae::VariBad<Scalar>, bonus::VariBadStateNovelty<Scalar>, optim::Adam<Scalar>, Env>;

/// RL2: a recurrent policy whose GRU core reads (a, s', r) and is trained by the PPO loss only,
/// back-propagated through time over the rollout (configure with presets::rl2).
template <class Env, class Scalar = float>
using Rl2Agent = Agent<rl2::Rl2<Scalar>, bonus::None<Scalar>, optim::Adam<Scalar>, Env>;

/// Humplik et al. (2019): the belief learned by predicting the true task during meta-training.
/// The VariBAD agent with a task decoder only (configure with presets::humplik).
template <class Env, class Scalar = float>
using HumplikAgent = VariBadAgent<Env, Scalar>;

/// The belief oracle (appendix B.4, Fig. 9A): the environment's exact belief (env::HasBelief)
/// instead of a VAE, with the hyper-state bonus on (state[state_expl_idx], belief), annealed.
template <class Env, class Scalar = float>
using BeliefOracleAgent =
    Agent<oracle::BeliefOracle<Scalar>, bonus::HyperStateOnly<Scalar>, optim::Adam<Scalar>, Env>;

/// The belief oracle without a bonus.
template <class Env, class Scalar = float>
using BeliefOracleNoBonusAgent =
    Agent<oracle::BeliefOracle<Scalar>, bonus::None<Scalar>, optim::Adam<Scalar>, Env>;

}  // namespace hyperx

// With hyperx::agents linked: the agents it holds compiled are not instantiated again here.
#include "hyperx/prebuilt_agents.hpp"

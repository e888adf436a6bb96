// The agents compiled once into a library: every method of hyperx/agent.hpp (HyperX, VariBAD
// and Humplik et al., the three ablations, RL2) in float on the three navigation tasks in
// hyperx::agents, and (inside the project, where MuJoCo was found) on the two MuJoCo tasks,
// with the belief oracle on Sparse HalfCheetahDir, in hyperx_mujoco_agents. A program that
// links such a library (which defines HYPERX_PREBUILT_AGENTS or HYPERX_PREBUILT_MUJOCO_AGENTS)
// gets these explicit instantiation declarations from hyperx/agent.hpp, so its translation
// units use the compiled members instead of instantiating the agent again: one that trains the
// README's HyperX agent compiles in half the time (docs/performance.md, "Compile time"). Any
// other agent type (another scalar, your own environment or belief model) is instantiated in
// the program as usual. Included by hyperx/agent.hpp only.
#pragma once

/// X(belief model, bonus, environment) for each agent type of one environment that the
/// libraries compile (HumplikAgent is VariBadAgent's type with another configuration).
#define HYPERX_FOR_EACH_PREBUILT_METHOD(X, Env)                  \
  X(vae::VariBad<float>, bonus::HyperX<float>, Env)              \
  X(vae::VariBad<float>, bonus::None<float>, Env)                \
  X(vae::VariBad<float>, bonus::HyperStateOnly<float>, Env)      \
  X(vae::VariBad<float>, bonus::ErrorOnly<float>, Env)           \
  X(vae::VariBad<float>, bonus::VariBadStateNovelty<float>, Env) \
  X(rl2::Rl2<float>, bonus::None<float>, Env)

/// The belief oracle's two agents, on an environment with an exact belief (env::HasBelief).
#define HYPERX_FOR_EACH_PREBUILT_ORACLE(X, Env)                     \
  X(oracle::BeliefOracle<float>, bonus::HyperStateOnly<float>, Env) \
  X(oracle::BeliefOracle<float>, bonus::None<float>, Env)

#define HYPERX_DECLARE_PREBUILT_AGENT(Model, Bonus, Env)                                        \
  extern template class hyperx::Agent<hyperx::Model, hyperx::Bonus, hyperx::optim::Adam<float>, \
                                      hyperx::env::Env>;

#ifdef HYPERX_PREBUILT_AGENTS
HYPERX_FOR_EACH_PREBUILT_METHOD(HYPERX_DECLARE_PREBUILT_AGENT, TreasureMountain)
HYPERX_FOR_EACH_PREBUILT_METHOD(HYPERX_DECLARE_PREBUILT_AGENT, MultiStageGridWorld)
HYPERX_FOR_EACH_PREBUILT_METHOD(HYPERX_DECLARE_PREBUILT_AGENT, SparsePointRobot)
#endif

#ifdef HYPERX_PREBUILT_MUJOCO_AGENTS
#include "hyperx/env/mujoco.hpp"
HYPERX_FOR_EACH_PREBUILT_METHOD(HYPERX_DECLARE_PREBUILT_AGENT, SparseHalfCheetahDir)
HYPERX_FOR_EACH_PREBUILT_ORACLE(HYPERX_DECLARE_PREBUILT_AGENT, SparseHalfCheetahDir)
HYPERX_FOR_EACH_PREBUILT_METHOD(HYPERX_DECLARE_PREBUILT_AGENT, SparseAntGoal)
#endif

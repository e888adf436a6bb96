// The agents the hyperx::agents library holds compiled: every method of hyperx/agent.hpp
// (HyperX, VariBAD and Humplik et al., the three ablations, RL2) in float on the three
// navigation tasks. A program that links hyperx::agents (which defines HYPERX_PREBUILT_AGENTS)
// gets these explicit instantiation declarations from hyperx/agent.hpp, so its translation
// units use the compiled members instead of instantiating the agent again: one that trains the
// README's HyperX agent compiles in half the time (docs/performance.md, "Compile time"). Any
// other agent type (another scalar, the MuJoCo tasks, your own environment or belief model) is
// instantiated in the program as usual. Included by hyperx/agent.hpp only.
#pragma once

/// X(belief model, bonus, environment) for each agent type of one environment that
/// hyperx::agents compiles (HumplikAgent is VariBadAgent's type with another configuration).
#define HYPERX_FOR_EACH_PREBUILT_METHOD(X, Env)                  \
  X(vae::VariBad<float>, bonus::HyperX<float>, Env)              \
  X(vae::VariBad<float>, bonus::None<float>, Env)                \
  X(vae::VariBad<float>, bonus::HyperStateOnly<float>, Env)      \
  X(vae::VariBad<float>, bonus::ErrorOnly<float>, Env)           \
  X(vae::VariBad<float>, bonus::VariBadStateNovelty<float>, Env) \
  X(rl2::Rl2<float>, bonus::None<float>, Env)

/// X(environment) for each environment of hyperx::agents.
#define HYPERX_FOR_EACH_PREBUILT_ENV(X) \
  X(TreasureMountain) X(MultiStageGridWorld) X(SparsePointRobot)

#ifdef HYPERX_PREBUILT_AGENTS

#define HYPERX_DECLARE_AGENT(Model, Bonus, Env)                                                 \
  extern template class hyperx::Agent<hyperx::Model, hyperx::Bonus, hyperx::optim::Adam<float>, \
                                      hyperx::env::Env>;
#define HYPERX_DECLARE_AGENTS_OF(Env) HYPERX_FOR_EACH_PREBUILT_METHOD(HYPERX_DECLARE_AGENT, Env)
HYPERX_FOR_EACH_PREBUILT_ENV(HYPERX_DECLARE_AGENTS_OF)
#undef HYPERX_DECLARE_AGENTS_OF
#undef HYPERX_DECLARE_AGENT

#endif

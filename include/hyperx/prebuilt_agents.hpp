// The agents the hyperx::agents library holds compiled: HyperX and VariBAD (float) on the three
// navigation tasks. A program that links hyperx::agents (which defines HYPERX_PREBUILT_AGENTS)
// gets these explicit instantiation declarations from hyperx/agent.hpp, so its translation
// units use the compiled members instead of instantiating the agent again: one that trains the
// README's HyperX agent compiles in half the time (docs/performance.md, "Compile time"). Any
// other agent type is instantiated in the program as usual. Included by hyperx/agent.hpp only.
#pragma once

#ifdef HYPERX_PREBUILT_AGENTS

extern template class hyperx::Agent<hyperx::vae::VariBad<float>, hyperx::bonus::HyperX<float>,
                                    hyperx::optim::Adam<float>, hyperx::env::TreasureMountain>;
extern template class hyperx::Agent<hyperx::vae::VariBad<float>, hyperx::bonus::None<float>,
                                    hyperx::optim::Adam<float>, hyperx::env::TreasureMountain>;
extern template class hyperx::Agent<hyperx::vae::VariBad<float>, hyperx::bonus::HyperX<float>,
                                    hyperx::optim::Adam<float>, hyperx::env::MultiStageGridWorld>;
extern template class hyperx::Agent<hyperx::vae::VariBad<float>, hyperx::bonus::None<float>,
                                    hyperx::optim::Adam<float>, hyperx::env::MultiStageGridWorld>;
extern template class hyperx::Agent<hyperx::vae::VariBad<float>, hyperx::bonus::HyperX<float>,
                                    hyperx::optim::Adam<float>, hyperx::env::SparsePointRobot>;
extern template class hyperx::Agent<hyperx::vae::VariBad<float>, hyperx::bonus::None<float>,
                                    hyperx::optim::Adam<float>, hyperx::env::SparsePointRobot>;

#endif

// Heap allocations of Agent::iterate in the steady state, for the no-allocation tests.
#pragma once

#include <cstddef>
#include <vector>

#include <hyperx/agent.hpp>

#include "support/alloc_counter.hpp"

namespace hyperx::test {

/// The allocations of `measured` iterations of an agent of type A at `config`, after a warm-up
/// in which every buffer reaches its final size. The buffers that grow with use (the VAE's
/// trajectories, the novelty bonus's ring of hyper-states) get small capacities here, so that
/// they are full after a few iterations; the code that runs is the same as with the presets'.
template <class A>
std::vector<std::size_t> steady_state_allocations(train::AgentConfig config, unsigned threads,
                                                  int warmup = 6, int measured = 3,
                                                  typename A::env_type prototype = {}) {
  const Index N = config.run.num_processes, T = config.run.policy_num_steps;
  config.vae.size_vae_buffer = N;  // full once every environment finished a meta-episode
  config.bonus.size_rpf_buffer = 2 * N * T;
  config.run.precollect_len = 0;
  A agent(config, 5, std::move(prototype), {.threads = threads});
  for (int i = 0; i < warmup; ++i) (void)agent.iterate();
  std::vector<std::size_t> counts;
  for (int i = 0; i < measured; ++i) {
    const AllocationCounter counter;
    const train::IterationStats& st = agent.iterate();
    counts.push_back(counter.count());
    if (!st.updated) counts.back() = std::size_t(-1);  // not the steady state: fail loudly
  }
  return counts;
}

}  // namespace hyperx::test

// The body of the training benchmarks (training_fps.cpp, training_fps_mujoco.cpp): frames per
// second of Agent::iterate at a preset, with the share of each phase and the heap allocations
// per iteration.
#pragma once

#include <chrono>

#include <benchmark/benchmark.h>

#include "hyperx/agent.hpp"
#include "support/alloc_counter.hpp"

namespace hyperx::bench {

template <class A>
void training_loop(benchmark::State& state, hyperx::train::AgentConfig (*preset)()) {
  hyperx::train::AgentConfig config = preset();
  // state.range(0) threads: the environments and the VAE's decoder grid (AgentOptions).
  A agent(config, 73, typename A::env_type{}, {.threads = unsigned(state.range(0))});
  // Warm-up: precollect, the bonus fit, and real updates until the first updates' storage has
  // grown (40 iterations, or 3 seconds for the slow presets, and at least 4), so that the
  // allocation counter sees the steady state (the ring buffers still grow by doubling).
  const auto start = std::chrono::steady_clock::now();
  while (agent.frames() < double(config.run.precollect_len) || agent.iteration() < 4 ||
         (agent.iteration() < 40 &&
          std::chrono::steady_clock::now() - start < std::chrono::seconds(3)))
    (void)agent.iterate();
  hyperx::train::PhaseTimes times;
  double frames = 0, iterations = 0, allocations = 0;
  for (auto _ : state) {
    const hyperx::test::AllocationCounter counter;
    const hyperx::train::IterationStats& st = agent.iterate();
    allocations += double(counter.count());
    benchmark::DoNotOptimize(st.ppo.loss);
    times += st.times;
    frames += double(config.run.num_processes * config.run.policy_num_steps);
    iterations += 1;
  }
  const double total = times.total();
  state.counters["frames/s"] = benchmark::Counter(frames, benchmark::Counter::kIsRate);
  state.counters["rollout%"] = 100 * times.rollout / total;
  state.counters["bonus%"] = 100 * times.bonus / total;
  state.counters["ppo%"] = 100 * times.ppo / total;
  state.counters["vae%"] = 100 * times.vae / total;
  state.counters["rnd%"] = 100 * times.rnd / total;
  // Heap allocations per iteration (malloc, calloc, realloc, memalign; glibc only, else 0).
  if (hyperx::test::AllocationCounter::supported())
    state.counters["allocs/iter"] = allocations / iterations;
}

}  // namespace hyperx::bench

// One function per (preset, method): the benchmark names are the report's row names; the rates
// (frames/s) are per second of wall time (UseRealTime), which counts the other threads' work.
#define HYPERX_TRAINING_BENCHMARK(name, agent, preset)                                       \
  void name(benchmark::State& state) { hyperx::bench::training_loop<agent>(state, preset); } \
  BENCHMARK(name)                                                                            \
      ->ArgName("threads")                                                                   \
      ->Arg(1)                                                                               \
      ->Arg(2)                                                                               \
      ->Unit(benchmark::kMillisecond)                                                        \
      ->MinTime(3.0)                                                                         \
      ->UseRealTime()

// The allocation check of the vector runner, shared by the environment test executables:
// after one whole meta-episode (the warm-up that sizes every buffer), the next meta-episodes
// (steps, MDP restarts inside the BAMDP, resets with new tasks) allocate nothing.
#pragma once

#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>

#include <hyperx/env/vec_env.hpp>

#include "support/alloc_counter.hpp"

namespace hyperx::test {

/// `action(t)` is the action matrix of step t (built before counting starts).
template <class E>
std::size_t vec_env_allocations(const E& prototype, unsigned threads, Index episodes_per_task,
                                const Matrix<double>& actions) {
  env::VecEnv<E> venv(prototype, 4, 11,
                      {.episodes_per_task = episodes_per_task, .threads = threads});
  venv.reset();
  const Index H = venv.horizon();
  double sum = 0;
  for (Index t = 0; t < H; ++t) sum += venv.step(actions).rewards.sum();
  AllocationCounter counter;
  for (Index t = 0; t < 2 * H; ++t) sum += venv.step(actions).rewards.sum();
  const std::size_t n = counter.count();
  EXPECT_TRUE(std::isfinite(sum));
  return n;
}

}  // namespace hyperx::test

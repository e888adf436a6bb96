// Environment steps per second through VecEnv with N = 16, one thread, random actions.
#include <benchmark/benchmark.h>

#include "hyperx/env.hpp"

namespace {

using hyperx::Index;
namespace env = hyperx::env;

constexpr Index kEnvs = 16;

template <class E>
void bm_vec_env(benchmark::State& state, Index episodes_per_task) {
  env::VecEnv<E> venv(E{}, kEnvs, 1, {.episodes_per_task = episodes_per_task});
  venv.reset();
  hyperx::Rng rng(2);
  // A pool of random actions drawn up front, so the timing is the environments'.
  std::vector<hyperx::Matrix<double>> actions(64, hyperx::Matrix<double>(venv.action_dim(), kEnvs));
  for (auto& a : actions)
    for (Index i = 0; i < a.size(); ++i) {
      if constexpr (env::DiscreteActions<E>)
        a(i) = double(rng.below(5));
      else
        a(i) = rng.uniform(-1, 1);
    }
  std::size_t k = 0;
  for (auto _ : state) {
    const env::VecStep s = venv.step(actions[k++ % actions.size()]);
    benchmark::DoNotOptimize(s.rewards.data());
  }
  state.SetItemsProcessed(kEnvs * state.iterations());  // environment steps
}
void bm_treasure_mountain(benchmark::State& s) { bm_vec_env<env::TreasureMountain>(s, 1); }
void bm_gridworld(benchmark::State& s) { bm_vec_env<env::MultiStageGridWorld>(s, 1); }
void bm_sparse_point_robot(benchmark::State& s) { bm_vec_env<env::SparsePointRobot>(s, 3); }
BENCHMARK(bm_treasure_mountain)->UseRealTime();
BENCHMARK(bm_gridworld)->UseRealTime();
BENCHMARK(bm_sparse_point_robot)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

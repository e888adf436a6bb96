// Environment steps per second through VecEnv with N = 16, random actions: the navigation
// tasks on one thread; with MuJoCo, Sparse HalfCheetahDir and Sparse AntGoal on one and two
// threads, beside the physics alone (frame_skip = 5 mj_step calls on one mjData).
#include <benchmark/benchmark.h>

#include "hyperx/env.hpp"
#ifdef HYPERX_HAVE_MUJOCO
#include "hyperx/env/mujoco.hpp"
#endif

namespace {

using hyperx::Index;
namespace env = hyperx::env;

constexpr Index kEnvs = 16;

template <class E>
void bm_vec_env(benchmark::State& state, Index episodes_per_task, unsigned threads = 1) {
  env::VecEnv<E> venv(E{}, kEnvs, 1, {.episodes_per_task = episodes_per_task, .threads = threads});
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
    const env::VecStep& s = venv.step(actions[k++ % actions.size()]);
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

#ifdef HYPERX_HAVE_MUJOCO
void bm_sparse_cheetah_dir(benchmark::State& s) {
  bm_vec_env<env::SparseHalfCheetahDir>(s, 1, unsigned(s.range(0)));
}
void bm_sparse_ant_goal(benchmark::State& s) {
  bm_vec_env<env::SparseAntGoal>(s, 6, unsigned(s.range(0)));
}
BENCHMARK(bm_sparse_cheetah_dir)->Arg(1)->Arg(2)->UseRealTime();
BENCHMARK(bm_sparse_ant_goal)->Arg(1)->Arg(2)->UseRealTime();

/// The physics alone: one environment step is frame_skip = 5 mj_step calls, on one mjData,
/// constant controls, restarted from the model's initial state every 200 steps (an episode).
template <class E>
void bm_physics(benchmark::State& state) {
  const E e;
  const mjModel& m = e.simulation().m();
  mjData* d = mj_makeData(&m);
  for (int a = 0; a < m.nu; ++a) d->ctrl[a] = 0.3 * (a % 2 ? 1 : -1);
  long step = 0;
  for (auto _ : state) {
    if (step++ % 200 == 0) {
      mj_resetData(&m, d);
      for (int a = 0; a < m.nu; ++a) d->ctrl[a] = 0.3 * (a % 2 ? 1 : -1);
    }
    for (int k = 0; k < 5; ++k) mj_step(&m, d);
    benchmark::DoNotOptimize(d->qpos[0]);
  }
  mj_deleteData(d);
  state.SetItemsProcessed(state.iterations());  // environment steps
}
void bm_physics_half_cheetah(benchmark::State& s) { bm_physics<env::SparseHalfCheetahDir>(s); }
void bm_physics_ant(benchmark::State& s) { bm_physics<env::SparseAntGoal>(s); }
BENCHMARK(bm_physics_half_cheetah)->UseRealTime();
BENCHMARK(bm_physics_ant)->UseRealTime();
#endif

}  // namespace

BENCHMARK_MAIN();

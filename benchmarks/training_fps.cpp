// Frames per second of the whole meta-training loop at each preset, HyperX and VariBAD (and the
// baselines RL2 and Humplik et al. on Treasure Mountain): one
// benchmark iteration is one agent iteration (num_processes x policy_num_steps frames: the
// rollout with one encoder step per env step, the bonuses, PPO, the VAE and RND updates).
// Agents are warmed up past precollect_len and the bonus fit first, so every timed iteration
// updates everything. Counters: frames/s, and the share of the time each phase takes.
// Evaluations, logging and checkpoints are not included (hyperx-train adds them).
#include <benchmark/benchmark.h>

#include <cstdlib>

#include "hyperx/core/allocator.hpp"
#include "training_loop.hpp"

namespace {

using namespace hyperx;

HYPERX_TRAINING_BENCHMARK(treasure_mountain_hyperx, HyperXAgent<env::TreasureMountain>,
                          presets::treasure_mountain);
HYPERX_TRAINING_BENCHMARK(treasure_mountain_varibad, VariBadAgent<env::TreasureMountain>,
                          presets::treasure_mountain);
train::AgentConfig treasure_mountain_rl2() { return presets::by_name("treasure_mountain", "rl2"); }
train::AgentConfig treasure_mountain_humplik() {
  return presets::by_name("treasure_mountain", "humplik");
}
HYPERX_TRAINING_BENCHMARK(treasure_mountain_rl2, Rl2Agent<env::TreasureMountain>,
                          treasure_mountain_rl2);
HYPERX_TRAINING_BENCHMARK(treasure_mountain_humplik, HumplikAgent<env::TreasureMountain>,
                          treasure_mountain_humplik);
HYPERX_TRAINING_BENCHMARK(gridworld_hyperx, HyperXAgent<env::MultiStageGridWorld>,
                          presets::gridworld);
HYPERX_TRAINING_BENCHMARK(gridworld_varibad, VariBadAgent<env::MultiStageGridWorld>,
                          presets::gridworld);
HYPERX_TRAINING_BENCHMARK(point_robot_hyperx, HyperXAgent<env::SparsePointRobot>,
                          presets::point_robot);
HYPERX_TRAINING_BENCHMARK(point_robot_varibad, VariBadAgent<env::SparsePointRobot>,
                          presets::point_robot);

}  // namespace

// As hyperx-train: freed memory is kept for reuse (core/allocator.hpp), unless
// HYPERX_DEFAULT_ALLOCATOR is set (to measure what that setting is worth).
int main(int argc, char** argv) {
  if (!std::getenv("HYPERX_DEFAULT_ALLOCATOR")) hyperx::keep_freed_memory();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

// Frames per second of the meta-training loop on the MuJoCo tasks (built with MuJoCo only):
// Sparse HalfCheetahDir with HyperX, VariBAD and the belief oracle, Sparse AntGoal with HyperX
// and VariBAD, at their presets (see training_fps.cpp for what one iteration is).
#include "hyperx/env/mujoco.hpp"
#include "training_loop.hpp"

namespace {

using namespace hyperx;

train::AgentConfig sparse_cheetah_dir_oracle() {
  return presets::by_name("sparse_cheetah_dir", "belief_oracle");
}

HYPERX_TRAINING_BENCHMARK(sparse_cheetah_dir_hyperx, HyperXAgent<env::SparseHalfCheetahDir>,
                          presets::sparse_cheetah_dir);
HYPERX_TRAINING_BENCHMARK(sparse_cheetah_dir_varibad, VariBadAgent<env::SparseHalfCheetahDir>,
                          presets::sparse_cheetah_dir);
HYPERX_TRAINING_BENCHMARK(sparse_cheetah_dir_belief_oracle,
                          BeliefOracleAgent<env::SparseHalfCheetahDir>, sparse_cheetah_dir_oracle);
HYPERX_TRAINING_BENCHMARK(sparse_ant_goal_hyperx, HyperXAgent<env::SparseAntGoal>,
                          presets::sparse_ant_goal);
HYPERX_TRAINING_BENCHMARK(sparse_ant_goal_varibad, VariBadAgent<env::SparseAntGoal>,
                          presets::sparse_ant_goal);

}  // namespace

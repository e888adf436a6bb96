// After warm-up, one Agent::iterate allocates nothing: every preset and method on the
// navigation tasks (Treasure Mountain at its preset's size, the others with 4 environments), on
// one and two threads (the MuJoCo tasks: tests/agent/test_belief_oracle.cpp).
#include <gtest/gtest.h>

#include <hyperx/agent.hpp>

#include "support/agent_allocations.hpp"

namespace hyperx {
namespace {

const std::vector<std::size_t> none(2, 0);

/// Two iterations after the warm-up; the preset as it is, or with fewer environments (the same
/// code runs: the counts do not depend on the number).
template <class A>
std::vector<std::size_t> steady_state_allocations(train::AgentConfig c, unsigned threads,
                                                  int warmup = 4, Index envs = 0) {
  if (envs > 0) c.run.num_processes = envs;
  return test::steady_state_allocations<A>(std::move(c), threads, warmup, 2);
}

class NoAllocation : public testing::TestWithParam<unsigned> {
 protected:
  void SetUp() override {
    if (!test::AllocationCounter::supported()) GTEST_SKIP() << "no allocation counter here";
  }
};

TEST_P(NoAllocation, TreasureMountainEveryMethod) {
  using Env = env::TreasureMountain;
  const unsigned n = GetParam();
  const auto tm = presets::treasure_mountain;
  EXPECT_EQ(steady_state_allocations<HyperXAgent<Env>>(tm(), n), none) << "hyperx";
  EXPECT_EQ(steady_state_allocations<VariBadAgent<Env>>(tm(), n), none) << "varibad";
  EXPECT_EQ(steady_state_allocations<HyperStateOnlyAgent<Env>>(tm(), n), none)
      << "hyperx_hyper_only";
  EXPECT_EQ(steady_state_allocations<ErrorOnlyAgent<Env>>(tm(), n), none) << "hyperx_error_only";
  EXPECT_EQ(steady_state_allocations<VariBadStateNoveltyAgent<Env>>(tm(), n), none)
      << "varibad_state_novelty";
  EXPECT_EQ(
      steady_state_allocations<Rl2Agent<Env>>(presets::by_name("treasure_mountain", "rl2"), n),
      none)
      << "rl2";
  EXPECT_EQ(steady_state_allocations<HumplikAgent<Env>>(
                presets::by_name("treasure_mountain", "humplik"), n),
            none)
      << "humplik";
}

TEST_P(NoAllocation, GridWorldAndPointRobot) {
  const unsigned n = GetParam();
  using Grid = env::MultiStageGridWorld;
  using Robot = env::SparsePointRobot;
  EXPECT_EQ(steady_state_allocations<HyperXAgent<Grid>>(presets::gridworld(), n, 4, 4), none)
      << "gridworld hyperx";
  EXPECT_EQ(steady_state_allocations<VariBadAgent<Grid>>(presets::gridworld(), n, 4, 4), none)
      << "gridworld varibad";
  EXPECT_EQ(steady_state_allocations<HyperXAgent<Robot>>(presets::point_robot(), n, 3, 4), none)
      << "point_robot hyperx";
  EXPECT_EQ(steady_state_allocations<VariBadAgent<Robot>>(presets::point_robot(), n, 3, 4), none)
      << "point_robot varibad";
}

INSTANTIATE_TEST_SUITE_P(Threads, NoAllocation, testing::Values(1u, 2u),
                         [](const testing::TestParamInfo<unsigned>& i) {
                           return std::to_string(i.param) + "_threads";
                         });

}  // namespace
}  // namespace hyperx

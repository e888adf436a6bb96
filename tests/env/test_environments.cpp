// The paper's environments: every rule pinned at chosen positions.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <set>

#include <hyperx/env.hpp>

namespace hyperx::env {
namespace {

using V = Vector<double>;

V vec(double x, double y) { return V{{x, y}}; }

/// Walks a Box environment with constant action `a` for `n` steps; returns the last step.
template <class E>
StepResult walk(E& env, const V& a, int n) {
  StepResult r;
  for (int i = 0; i < n; ++i) r = env.step(a);
  return r;
}

static_assert(Environment<TreasureMountain>);
static_assert(Environment<MultiStageGridWorld>);
static_assert(Environment<PointRobot>);
static_assert(Environment<SparsePointRobot>);
static_assert(HasTaskIds<MultiStageGridWorld>);
static_assert(!Environment<int>);
// A navigation step is cheaper than a thread hand-off: VecEnv steps these on one thread.
static_assert(!steps_in_parallel<TreasureMountain>() && !steps_in_parallel<MultiStageGridWorld>() &&
              !steps_in_parallel<SparsePointRobot>());

// ---- Treasure Mountain -------------------------------------------------------------------

TEST(TreasureMountain, StartsBelowTheMountainWithoutHint) {
  TreasureMountain env;
  env.set_task(vec(0.6, 0.8));
  const V obs = env.reset();
  EXPECT_EQ(obs, (V{{0.0, -1.0, 0.0, 0.0}}));
  EXPECT_EQ(env.max_episode_steps(), 100);
}

TEST(TreasureMountain, MountainPenaltyGrowsTowardsTheTop) {
  TreasureMountain env;
  env.set_task(vec(1.0, 0.0));
  env.reset();
  // Walk straight up: after 6 steps y = -0.4, distance 0.4 <= 0.5: reward -5.5 + 0.4.
  const StepResult r = walk(env, vec(0, 1), 6);
  EXPECT_NEAR(env.position()(1), -0.4, 1e-12);
  EXPECT_NEAR(r.reward, -5.5 + 0.4, 1e-12);
  // Exactly on the rim (d = 0.5) counts as the mountain.
  env.reset();
  const StepResult rim = walk(env, vec(0, 1), 5);
  EXPECT_NEAR(rim.reward, -5.5 + 0.5, 1e-9);
}

TEST(TreasureMountain, HintAppearsOnlyWithinPointOneOfTheTop) {
  TreasureMountain env;
  env.set_task(vec(-0.6, 0.8));
  env.reset();
  StepResult r = walk(env, vec(0, 1), 8);  // y = -0.2: on the mountain, not on the top
  EXPECT_EQ(r.observation.tail(2), V::Zero(2));
  r = env.step(vec(0, 0.5));  // y = -0.15
  EXPECT_EQ(r.observation.tail(2), V::Zero(2));
  r = env.step(vec(0, 1));  // y = -0.05: within 0.1 of the top
  EXPECT_EQ(r.observation.tail(2), vec(-0.6, 0.8));
  EXPECT_NEAR(r.reward, -5.5 + 0.05, 1e-12);
  r = env.step(vec(0, 1));  // y = 0.05: still within 0.1
  EXPECT_EQ(r.observation.tail(2), vec(-0.6, 0.8));
  r = env.step(vec(0, 1));  // y = 0.15: hint gone
  EXPECT_EQ(r.observation.tail(2), V::Zero(2));
}

TEST(TreasureMountain, TreasurePaysTenAndOffMountainPenaltyScalesWithDistance) {
  TreasureMountain env;
  env.set_task(vec(0.0, -1.0));  // the treasure at the start position
  env.reset();
  StepResult r = env.step(vec(0, 0));
  EXPECT_EQ(r.reward, 10.0);
  EXPECT_TRUE(r.info.success.value());
  env.set_task(vec(1.0, 0.0));
  env.reset();
  r = env.step(vec(0, 0));  // at (0, -1): d = 1, not near the treasure
  EXPECT_EQ(r.reward, -5.0);
  EXPECT_FALSE(r.info.success.value());
  r = walk(env, vec(0, -1), 3);  // (0, -1.3): -5 * 1.3
  EXPECT_NEAR(r.reward, -5.0 * 1.3, 1e-12);
  env.reset();
  r = walk(env, vec(-1, 0), 4);  // (-0.4, -1): d = sqrt(1.16)
  EXPECT_NEAR(r.reward, -5.0 * std::sqrt(1.16), 1e-12);
}

TEST(TreasureMountain, ActionsAreClippedAndPositionsStayInTheArena) {
  TreasureMountain env;
  env.set_task(vec(1.0, 0.0));
  env.reset();
  env.step(vec(0, -50));  // clipped to -1: moves 0.1
  EXPECT_NEAR(env.position()(1), -1.1, 1e-12);
  walk(env, vec(-3, -3), 30);
  EXPECT_EQ(env.position(), vec(-1.5, -1.5));
  EXPECT_THROW(env.step(vec(std::nan(""), 0)), Error);
  EXPECT_THROW(env.step(V::Zero(3)), Error);
}

TEST(TreasureMountain, EndsAfterTheHorizonAndSamplesTheUnitCircle) {
  TreasureMountain env;
  env.reset();
  EXPECT_FALSE(walk(env, vec(0, 0), 99).done);
  EXPECT_TRUE(env.step(vec(0, 0)).done);
  Rng rng(1);
  double min_angle = 10, max_angle = -10;
  for (int i = 0; i < 2000; ++i) {
    const V t = env.sample_task(rng);
    EXPECT_NEAR(t.norm(), 1.0, 1e-12);
    const double a = std::atan2(t(1), t(0));
    min_angle = std::min(min_angle, a);
    max_angle = std::max(max_angle, a);
  }
  EXPECT_LT(min_angle, -std::numbers::pi + 0.02);  // the whole circle is covered
  EXPECT_GT(max_angle, std::numbers::pi - 0.02);
}

// ---- Multi-Stage GridWorld ---------------------------------------------------------------

using Grid = MultiStageGridWorld;

StepResult moves(Grid& env, std::initializer_list<Index> actions) {
  StepResult r;
  for (Index a : actions) r = env.step(a);
  return r;
}

TEST(MultiStageGridWorld, StartsInTheMiddleRoomCentre) {
  Grid env;
  EXPECT_EQ(env.reset(), vec(0, 0));
  EXPECT_EQ(env.max_episode_steps(), 50);
  EXPECT_EQ(env.action_space().n, 5);
}

TEST(MultiStageGridWorld, WallsBlockAndCorridorsAllowOnlyLeftRight) {
  using C = Grid::Cell;
  EXPECT_EQ(Grid::transition({0, 1}, Grid::Up), (C{0, 1}));     // top wall
  EXPECT_EQ(Grid::transition({1, 1}, Grid::Right), (C{1, 1}));  // wall beside the corridor
  EXPECT_EQ(Grid::transition({1, 0}, Grid::Right), (C{2, 0}));  // into the corridor
  EXPECT_EQ(Grid::transition({2, 0}, Grid::Up), (C{2, 0}));     // corridor: up blocked
  EXPECT_EQ(Grid::transition({3, 0}, Grid::Down), (C{3, 0}));   // corridor: down blocked
  EXPECT_EQ(Grid::transition({4, 0}, Grid::Right), (C{5, 0}));  // into the right room
  EXPECT_EQ(Grid::transition({5, 1}, Grid::Left), (C{5, 1}));   // wall beside the corridor
  EXPECT_EQ(Grid::transition({7, 0}, Grid::Right), (C{7, 0}));  // outer wall
  EXPECT_EQ(Grid::transition({-7, -1}, Grid::Down), (C{-7, -1}));
  EXPECT_EQ(Grid::transition({-2, 0}, Grid::Left), (C{-3, 0}));
  EXPECT_EQ(Grid::transition({0, 0}, Grid::NoOp), (C{0, 0}));
  // Every reachable cell: 3 rooms of 9 plus 2 corridors of 3.
  std::set<C> seen{{0, 0}}, frontier{{0, 0}};
  while (!frontier.empty()) {
    std::set<C> next;
    for (const C& c : frontier)
      for (Index a = 0; a < 5; ++a) {
        const C n = Grid::transition(c, a);
        if (seen.insert(n).second) next.insert(n);
      }
    frontier = next;
  }
  EXPECT_EQ(seen.size(), 3u * 9u + 2u * 3u);
}

TEST(MultiStageGridWorld, GoalsPayOnlyInOrder) {
  Grid env;
  // G1 = top-right of the middle room, G2 = top-left of the right room (5, 1), G3 = (-1, -1).
  env.set_task(Grid::task_from_slots(2, 0, 1));
  EXPECT_EQ(env.task(), (V{{1, 1, 5, 1, -1, -1}}));
  env.reset();
  // G3 before G1 pays nothing.
  EXPECT_DOUBLE_EQ(moves(env, {Grid::Down, Grid::Left}).reward, -0.1);
  EXPECT_EQ(env.cell(), (Grid::Cell{-1, -1}));
  // G2 before G1 pays nothing either.
  env.reset();
  StepResult r =
      moves(env, {Grid::Right, Grid::Right, Grid::Right, Grid::Right, Grid::Right, Grid::Up});
  EXPECT_EQ(env.cell(), (Grid::Cell{5, 1}));
  EXPECT_DOUBLE_EQ(r.reward, -0.1);
  // Now in order: G1 (1), staying on G1 pays 1 again, then G2 (10), then G3 (100).
  env.reset();
  EXPECT_DOUBLE_EQ(moves(env, {Grid::Up, Grid::Right}).reward, 1.0);
  EXPECT_DOUBLE_EQ(env.step(Grid::NoOp).reward, 1.0);
  r = moves(env, {Grid::Down, Grid::Right, Grid::Right, Grid::Right, Grid::Right, Grid::Up});
  EXPECT_EQ(env.cell(), (Grid::Cell{5, 1}));
  EXPECT_DOUBLE_EQ(r.reward, 10.0);
  EXPECT_FALSE(r.info.success.value());
  r = moves(env, {Grid::Down, Grid::Left, Grid::Left, Grid::Left, Grid::Left, Grid::Left,
                  Grid::Left, Grid::Down, Grid::Left});
  EXPECT_EQ(env.cell(), (Grid::Cell{-1, -1}));
  EXPECT_DOUBLE_EQ(r.reward, 100.0);
  EXPECT_TRUE(r.info.success.value());
  // A reset forgets the progress.
  env.reset();
  EXPECT_DOUBLE_EQ(moves(env, {Grid::Down, Grid::Left}).reward, -0.1);
}

TEST(MultiStageGridWorld, SamplesExactlyTheFortyEightValidTasksUniformly) {
  Grid env;
  Rng rng(3);
  std::map<Index, int> counts;
  for (int i = 0; i < 48000; ++i) {
    env.set_task(env.sample_task(rng));  // set_task rejects invalid tasks
    ++counts[env.task_id()];
  }
  EXPECT_EQ(counts.size(), 48u);
  for (const auto& [id, c] : counts) {
    EXPECT_LT(id, env.num_tasks());
    EXPECT_NEAR(c, 1000, 150) << "task " << id;
  }
  // G2 is always on G1's side.
  for (int i = 0; i < 100; ++i) {
    const V t = env.sample_task(rng);
    EXPECT_EQ(t(0) < 0, t(2) < 0);
    EXPECT_NE(t.head(2), t.tail(2));
  }
}

TEST(MultiStageGridWorld, RejectsInvalidTasksAndActions) {
  Grid env;
  EXPECT_THROW(env.set_task(V{{1, 1, -5, 1, -1, -1}}), Error);  // G2 on the wrong side
  EXPECT_THROW(env.set_task(V{{1, 1, 5, 1, 1, 1}}), Error);     // G3 == G1
  EXPECT_THROW(env.set_task(V{{0, 0, 5, 1, 1, -1}}), Error);    // G1 not a corner
  EXPECT_THROW(env.set_task(V::Zero(4)), Error);
  EXPECT_THROW(env.step(5), Error);
  EXPECT_THROW(env.step(-1), Error);
}

TEST(MultiStageGridWorld, EndsAfterFiftySteps) {
  Grid env;
  env.reset();
  for (int i = 0; i < 49; ++i) EXPECT_FALSE(env.step(Grid::NoOp).done);
  EXPECT_TRUE(env.step(Grid::NoOp).done);
}

// ---- Point robot ---------------------------------------------------------------------------

TEST(PointRobot, DenseAndSparseRewardsAtChosenPositions) {
  SparsePointRobot env;
  env.set_task(vec(0.0, 1.0));
  EXPECT_EQ(env.reset(), V::Zero(2));
  StepResult r = env.step(vec(0, 1));  // (0, 0.1): distance 0.9
  EXPECT_NEAR(*r.info.dense_reward, -0.9, 1e-12);
  EXPECT_EQ(*r.info.sparse_reward, 0.0);
  EXPECT_EQ(r.reward, 0.0);
  EXPECT_FALSE(*r.info.success);
  r = walk(env, vec(0, 1), 6);  // (0, 0.7): distance 0.3, outside the goal radius
  EXPECT_NEAR(*r.info.dense_reward, -0.3, 1e-12);
  EXPECT_EQ(r.reward, 0.0);
  r = env.step(vec(0, 1.5));  // clipped to 1: (0, 0.8), distance 0.2 up to rounding
  r = env.step(vec(0, 0.5));  // (0, 0.85): inside, reward 1 - 0.15
  EXPECT_NEAR(r.reward, 0.85, 1e-12);
  EXPECT_TRUE(*r.info.success);
  r = env.step(vec(0, 1));  // (0, 0.95)
  EXPECT_NEAR(r.reward, 0.95, 1e-12);
  PointRobot dense;
  dense.set_task(vec(1.0, 0.0));
  dense.reset();
  r = dense.step(vec(5, 0));  // clipped: (0.1, 0)
  EXPECT_NEAR(r.reward, -0.9, 1e-12);
  EXPECT_NEAR(*r.info.sparse_reward, 0.0, 1e-12);
}

TEST(PointRobot, GoalsCoverTheUpperSemicircleAndTheHorizonIsATimeLimit) {
  PointRobot env;
  Rng rng(4);
  double min_angle = 10, max_angle = -10;
  for (int i = 0; i < 2000; ++i) {
    const V g = env.sample_task(rng);
    EXPECT_NEAR(g.norm(), 1.0, 1e-12);
    EXPECT_GE(g(1), 0.0);
    min_angle = std::min(min_angle, std::atan2(g(1), g(0)));
    max_angle = std::max(max_angle, std::atan2(g(1), g(0)));
  }
  EXPECT_LT(min_angle, 0.01);
  EXPECT_GT(max_angle, std::numbers::pi - 0.01);
  env.reset();
  EXPECT_FALSE(walk(env, vec(0, 0), 99).done);
  EXPECT_TRUE(env.step(vec(0, 0)).done);
  EXPECT_TRUE(PointRobot::truncates_at_horizon);
  EXPECT_FALSE(TreasureMountain::truncates_at_horizon);
  EXPECT_THROW(env.step(vec(0, INFINITY)), Error);
}

}  // namespace
}  // namespace hyperx::env

// The BAMDP wrapper, the vector runner and reward normalisation.
#include <gtest/gtest.h>

#include <cstring>

#include <hyperx/env.hpp>

namespace hyperx::env {
namespace {

using V = Vector<double>;

TEST(Bamdp, RunsKEpisodesPerTaskAndKeepsTheTask) {
  Bamdp<PointRobot> bamdp(PointRobot{}, 3);
  EXPECT_TRUE(bamdp.adds_done_flag());
  EXPECT_EQ(bamdp.observation_dim(), 3);
  EXPECT_EQ(bamdp.horizon(), 300);
  Rng rng(1);
  const V first = bamdp.reset(rng);
  EXPECT_EQ(first, (V{{0, 0, 0}}));
  const V task = bamdp.env().task();
  int mdp_ends = 0;
  for (int t = 1; t <= 300; ++t) {
    const BamdpStep s = bamdp.step(V{{1, 0}});
    EXPECT_EQ(bamdp.env().task(), task);
    EXPECT_EQ(s.done_mdp, t % 100 == 0) << t;
    EXPECT_EQ(s.time_limit, s.done_mdp);  // the point robot's horizon is a time limit
    EXPECT_EQ(s.observation(2), s.done_mdp ? 1.0 : 0.0);
    EXPECT_EQ(s.done, t == 300);
    if (s.done_mdp && !s.done) {
      ++mdp_ends;
      ASSERT_TRUE(s.restarted);
      EXPECT_EQ(s.start_observation, (V{{0, 0, 0}}));  // the MDP restarted at the origin
      EXPECT_NEAR(s.observation(0), 10.0, 1e-9);       // the terminal observation is kept
    } else {
      EXPECT_FALSE(s.restarted);
    }
  }
  EXPECT_EQ(mdp_ends, 2);
}

TEST(Bamdp, SingleEpisodeHasNoDoneFlagAndNoBadTransitionWhereTheEnvHasNone) {
  Bamdp<TreasureMountain> bamdp(TreasureMountain{}, 1);
  EXPECT_EQ(bamdp.observation_dim(), 4);
  bamdp.reset(V{{1, 0}});
  BamdpStep s;
  for (int t = 0; t < 100; ++t) s = bamdp.step(V{{0, 0}});
  EXPECT_TRUE(s.done);
  EXPECT_TRUE(s.done_mdp);
  EXPECT_FALSE(s.time_limit);
  EXPECT_THROW(Bamdp<TreasureMountain>(TreasureMountain{}, 0), Error);
}

template <class E>
std::vector<Matrix<double>> rollout(VecEnv<E>& venv, int steps, std::uint64_t action_seed) {
  Rng rng(action_seed);
  std::vector<Matrix<double>> out{venv.reset()};
  for (int t = 0; t < steps; ++t) {
    Matrix<double> a(venv.action_dim(), venv.num_envs());
    for (Index i = 0; i < a.size(); ++i) {
      if constexpr (DiscreteActions<E>)
        a(i) = double(rng.below(5));
      else
        a(i) = rng.uniform(-1.5, 1.5);
    }
    const VecStep s = venv.step(a);
    out.push_back(s.next_observations);
    out.push_back(s.rewards);
    out.push_back(s.tasks);
  }
  return out;
}

TEST(VecEnv, SameSeedSameTrajectoriesWhateverTheThreadCount) {
  VecEnv<TreasureMountain> a(TreasureMountain{}, 16, 7), b(TreasureMountain{}, 16, 7);
  VecEnv<TreasureMountain> threaded(TreasureMountain{}, 16, 7, {.threads = 2});
  VecEnv<TreasureMountain> other(TreasureMountain{}, 16, 8);
  const auto ra = rollout(a, 250, 1), rb = rollout(b, 250, 1), rt = rollout(threaded, 250, 1);
  const auto ro = rollout(other, 250, 1);
  ASSERT_EQ(ra.size(), rb.size());
  for (std::size_t k = 0; k < ra.size(); ++k) {
    EXPECT_EQ(ra[k], rb[k]) << k;
    EXPECT_EQ(ra[k], rt[k]) << k;
  }
  EXPECT_NE(ra[3], ro[3]);  // a different seed draws different tasks
}

TEST(VecEnv, EnvironmentsDrawDifferentTasksAndResetFinishedMetaEpisodes) {
  VecEnv<MultiStageGridWorld> venv(MultiStageGridWorld{}, 8, 3);
  venv.reset();
  const Matrix<double> tasks = venv.tasks();
  int distinct = 0;
  for (Index i = 1; i < 8; ++i) distinct += tasks.col(i) != tasks.col(0);
  EXPECT_GT(distinct, 0);
  const Matrix<double> noop = Matrix<double>::Zero(1, 8);
  VecStep s;
  for (int t = 0; t < 50; ++t) s = venv.step(noop);
  EXPECT_EQ(s.done, RowVector<double>::Ones(8));
  EXPECT_EQ(s.tasks, tasks);
  EXPECT_NE(s.next_tasks, tasks);  // new tasks after the reset
  EXPECT_EQ(s.next_tasks, venv.tasks());
  EXPECT_EQ(s.next_observations, Matrix<double>::Zero(2, 8));
}

TEST(VecEnv, ActsFromTheTerminalObservationBetweenEpisodesOfOneTask) {
  VecEnv<PointRobot> venv(PointRobot{}, 2, 5, {.episodes_per_task = 2});
  EXPECT_EQ(venv.observation_dim(), 3);
  venv.reset();
  const Matrix<double> right = Matrix<double>::Constant(2, 2, 1.0);
  VecStep s;
  for (int t = 0; t < 100; ++t) s = venv.step(right);
  EXPECT_EQ(s.done_mdp, RowVector<double>::Ones(2));
  EXPECT_EQ(s.done, RowVector<double>::Zero(2));
  EXPECT_EQ(s.time_limit, RowVector<double>::Ones(2));
  EXPECT_EQ(s.next_observations, s.observations);
  EXPECT_EQ(s.next_observations.row(2), RowVector<double>::Ones(2));
  s = venv.step(right);  // the MDP restarted at the origin: one step to the right
  EXPECT_NEAR(s.observations(0, 0), 0.1, 1e-12);
}

TEST(VecEnv, BadActionBatchesThrowAndChangeNothing) {
  VecEnv<TreasureMountain> venv(TreasureMountain{}, 3, 1);
  venv.reset();
  Matrix<double> a = Matrix<double>::Zero(2, 3);
  a(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(venv.step(a), Error);
  EXPECT_EQ(venv.env(0).env().position(), (V{{0, -1}}));  // nobody moved
  EXPECT_THROW(venv.step(Matrix<double>::Zero(3, 3)), Error);
  VecEnv<MultiStageGridWorld> grid(MultiStageGridWorld{}, 2, 1);
  grid.reset();
  EXPECT_THROW(grid.step(Matrix<double>::Constant(1, 2, 5.0)), Error);
  EXPECT_THROW(grid.step(Matrix<double>::Constant(1, 2, 1.5)), Error);
  EXPECT_NO_THROW(grid.step(Matrix<double>::Constant(1, 2, 4.0)));
}

TEST(RewardNormaliser, DividesByTheStdOfTheDiscountedReturnAndClips) {
  RewardNormaliser norm(2, {.gamma = 0.5, .clip = 3.0});
  RowVector<double> r{{1.0, -2.0}};
  const RowVector<double> out = norm(r, RowVector<double>::Zero(2));
  // Returns after one step are the rewards; their variance merges with the prior (var 1,
  // count 1e-4): essentially var([1, -2]) = 2.25.
  const RunningMeanStd& stats = norm.return_statistics();
  EXPECT_NEAR(stats.var()(0), 2.25, 1e-3);
  EXPECT_NEAR(out(0), 1.0 / std::sqrt(stats.var()(0) + 1e-8), 1e-12);
  EXPECT_EQ(norm.returns(), (V{{1.0, -2.0}}));
  norm(r, RowVector<double>{{1.0, 0.0}});  // env 0's meta-episode ended: its return restarts
  EXPECT_EQ(norm.returns()(0), 0.0);
  EXPECT_EQ(norm.returns()(1), -3.0);
  norm.eval();
  const double count = stats.count();
  const RowVector<double> big = norm(RowVector<double>{{1e6, 0.0}}, RowVector<double>::Zero(2));
  EXPECT_EQ(big(0), 3.0);           // clipped
  EXPECT_EQ(stats.count(), count);  // frozen statistics in evaluation
  EXPECT_THROW(norm(RowVector<double>::Zero(3), RowVector<double>::Zero(3)), Error);
}

TEST(ThreadPool, RunsEveryIndexOnceAndRethrows) {
  ThreadPool pool(2);
  std::vector<int> hits(101, 0);
  pool.parallel_for(101, [&](Index i) { ++hits[std::size_t(i)]; });
  for (int h : hits) EXPECT_EQ(h, 1);
  EXPECT_THROW(pool.parallel_for(10,
                                 [](Index i) {
                                   if (i == 7) throw Error("boom");
                                 }),
               Error);
  pool.parallel_for(4, [&](Index i) { hits[std::size_t(i)] = 0; });  // still usable
  EXPECT_EQ(hits[3], 0);
}

}  // namespace
}  // namespace hyperx::env

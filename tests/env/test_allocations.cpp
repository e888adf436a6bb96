// No heap allocation in the steady state of a rollout: the vector runner over every
// navigation task (one and two threads, one and several MDP episodes per task), the policy's
// act into reused outputs, and the matrix products that keep their packing buffers.
#include <gtest/gtest.h>

#include <hyperx/env.hpp>
#include <hyperx/nn/gemm.hpp>
#include <hyperx/rl/actor_critic.hpp>
#include <hyperx/vae/trajectory_buffer.hpp>

#include "support/alloc_counter.hpp"
#include "support/vec_env_allocations.hpp"

namespace hyperx {
namespace {

using test::AllocationCounter;
using test::vec_env_allocations;

TEST(Allocations, TheCounterSeesAllocations) {
  if (!AllocationCounter::supported()) GTEST_SKIP() << "allocations are counted on glibc only";
  AllocationCounter counter;
  Matrix<double> m(100, 100);
  m.setZero();
  std::vector<int> v(10);
  EXPECT_EQ(counter.count(), 2u);
  EXPECT_EQ(m.sum() + double(v.size()), 10.0);
}

TEST(Allocations, VecEnvStepsWithoutAllocating) {
  if (!AllocationCounter::supported()) GTEST_SKIP() << "allocations are counted on glibc only";
  const Matrix<double> box = Matrix<double>::Constant(2, 4, 0.7);
  Matrix<double> discrete(1, 4);
  discrete << 0, 1, 2, 4;
  for (unsigned threads : {1u, 2u})
    for (Index k : {1, 3}) {
      SCOPED_TRACE(testing::Message() << threads << " threads, " << k << " episodes per task");
      EXPECT_EQ(vec_env_allocations(env::TreasureMountain{}, threads, k, box), 0u);
      EXPECT_EQ(vec_env_allocations(env::PointRobot{}, threads, k, box), 0u);
      EXPECT_EQ(vec_env_allocations(env::SparsePointRobot{}, threads, k, box), 0u);
      EXPECT_EQ(vec_env_allocations(env::MultiStageGridWorld{}, threads, k, discrete), 0u);
    }
}

// act(in, rng, out, cache) reuses out and cache: the second call on a batch of the same size
// allocates nothing, for Box and Discrete actions, sampled or deterministic, with and without
// the tanh squashing of the actions.
TEST(Allocations, PolicyActsWithoutAllocating) {
  if (!AllocationCounter::supported()) GTEST_SKIP() << "allocations are counted on glibc only";
  for (int kind = 0; kind < 3; ++kind) {
    SCOPED_TRACE(kind == 0 ? "box" : kind == 1 ? "box, squashed" : "discrete");
    rl::PolicyConfig pc;
    pc.state = {4, true, 8};
    pc.latent = {6, false, {}};
    pc.layers = {16, 16};
    pc.discrete = kind == 2;
    pc.action_dim = kind == 2 ? 5 : 2;
    pc.squash_actions = kind == 1;
    Rng init(3);
    rl::ActorCritic<float> policy(pc, init);
    rl::PolicyInput<float> in;
    in.state = Matrix<float>::Random(4, 16);
    in.latent = Matrix<float>::Random(6, 16);
    Rng rng(5);
    rl::ActorCritic<float>::Action out;
    rl::ActorCriticCache<float> cache;
    policy.act(in, rng, out, cache);
    policy.act(in, rng, out, cache, /*deterministic=*/true);
    float sum = 0;
    AllocationCounter counter;
    for (int i = 0; i < 3; ++i) {
      policy.act(in, rng, out, cache);
      sum += out.log_probs.sum();
      policy.act(in, rng, out, cache, /*deterministic=*/true);
      sum += out.log_probs.sum() + policy.value(in, cache).sum();
    }
    EXPECT_EQ(counter.count(), 0u);
    EXPECT_TRUE(std::isfinite(sum));
    // The in-place act is the same as the one that returns its result.
    Rng a(9), b(9);
    policy.act(in, a, out, cache);
    const auto fresh = policy.act(in, b);
    EXPECT_EQ(out.actions, fresh.actions);
    EXPECT_EQ(out.env_actions, fresh.env_actions);
    EXPECT_EQ(out.log_probs, fresh.log_probs);
    EXPECT_EQ(out.values, fresh.values);
  }
}

// Once a thread's buffers have grown (Eigen's packed panels, or the register kernel's
// transposed left operands), a large product allocates nothing: Eigen's own allocates its
// packed panels on every call above 128 KB. (What the products compute: tests/nn.)
TEST(Allocations, ProductsKeepTheirBuffers) {
  if (!AllocationCounter::supported()) GTEST_SKIP() << "allocations are counted on glibc only";
  const Matrix<float> w = Matrix<float>::Random(384, 128), x = Matrix<float>::Random(128, 2400);
  Matrix<float> y, dx;
  nn::gemm(y, w, x);  // grows this thread's buffers
  nn::gemm(dx, w.transpose(), y);
  AllocationCounter counter;
  for (int i = 0; i < 3; ++i) {
    nn::gemm(y, w, x);
    nn::gemm(dx, w.transpose(), y);
    nn::gemm_add(y, w, dx);
  }
  EXPECT_EQ(counter.count(), 0u);
}

// While the ring of trajectories fills, a sample of a fixed number of them allocates nothing:
// the list of slots it shuffles is reserved for the ring's capacity once (resized to the
// growing number of stored trajectories it used to reallocate on every call).
TEST(Allocations, SamplingTrajectoriesAllocatesNothingWhileTheRingFills) {
  if (!AllocationCounter::supported()) GTEST_SKIP() << "allocations are counted on glibc only";
  vae::TrajectoryBuffer<float> buffer(1000, 2, 2, 1, 1, 1);
  Matrix<float> s(1, 2), task(1, 2);
  task << 1, 2;
  Rng rng(3);
  vae::TrajectoryBatch<float> batch;
  for (int step = 0; step < 400; ++step) {
    s << float(step), float(-step);
    const RowVector<double> done = RowVector<double>::Constant(2, step % 2 == 1 ? 1.0 : 0.0);
    buffer.insert(s, s, s, s, done, task);  // may grow the ring: not counted
    if (buffer.size() < 8) continue;
    if (buffer.size() == 8) {
      buffer.sample(8, rng, batch);  // sizes the batch
      continue;
    }
    AllocationCounter counter;
    buffer.sample(8, rng, batch);
    ASSERT_EQ(counter.count(), 0u) << "at " << buffer.size() << " stored trajectories";
  }
  EXPECT_EQ(buffer.size(), 400);
}

}  // namespace
}  // namespace hyperx

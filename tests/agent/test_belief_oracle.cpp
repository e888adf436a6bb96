// The belief oracle composed in the Agent on Sparse HalfCheetahDir: the policy and the
// hyper-state bonus see the environment's exact belief, nothing is trained for it, the bonus
// sees only state_expl_idx of the state; determinism and resume.
#include <gtest/gtest.h>

#include <filesystem>

#include <hyperx/agent.hpp>
#include <hyperx/env/mujoco.hpp>

#include "support/agent_allocations.hpp"
#include "support/agent_state.hpp"

namespace hyperx {
namespace {

namespace fs = std::filesystem;
using Oracle = BeliefOracleAgent<env::SparseHalfCheetahDir>;
using OracleNoBonus = BeliefOracleNoBonusAgent<env::SparseHalfCheetahDir>;

static_assert(train::BeliefEncoder<oracle::BeliefOracle<float>>);
static_assert(train::ReadsEnvironmentBelief<oracle::BeliefOracle<float>>);
static_assert(!train::ReadsEnvironmentBelief<vae::VariBad<float>>);
static_assert(Oracle::reads_environment_belief && !Oracle::trains_through_policy);

/// The preset at a size that runs in seconds: 2 environments x 50 steps.
train::AgentConfig small(const std::string& method) {
  train::AgentConfig c = presets::by_name("sparse_cheetah_dir", method);
  c.run.num_processes = 2;
  c.run.policy_num_steps = 50;
  c.run.num_frames = 1e4;
  c.ppo.num_minibatch = 2;
  c.bonus.rpf_batch_size = 16;
  c.bonus.size_rpf_buffer = 1000;
  c.policy.policy_layers = {16};
  c.bonus.layers_rpf_prior = {16};
  c.bonus.layers_rpf_predictor = {16};
  c.bonus.rpf_output_dim = 8;
  return c;
}

TEST(BeliefOracle, ThePolicyAndTheBonusSeeTheEnvironmentsBelief) {
  Oracle agent(small("belief_oracle"), 4);
  EXPECT_EQ(agent.config().vae.latent_dim, 2);  // set from the environment's belief
  EXPECT_EQ(agent.policy().config().latent.dim, 2);
  EXPECT_EQ(agent.belief_model().hidden_size(), 0);
  // The hyper-state bonus on (x, belief): 1 + 2 inputs, its ring keeps exactly those.
  auto& novelty = agent.bonus().inner().inner();
  EXPECT_EQ(novelty.seen().state_dim(), 1);
  EXPECT_EQ(novelty.seen().belief_dim(), 2);
  int updates = 0;
  for (int i = 0; i < 4; ++i) {
    const train::IterationStats st = agent.iterate();
    EXPECT_EQ(st.vae.total, 0.0);  // no VAE
    EXPECT_DOUBLE_EQ(st.belief_logvar, 0.0);
    if (!st.updated) continue;
    ++updates;
    bool hyperstate = false;  // the hyper-state novelty only, no VAE-error part
    for (const auto& [name, value] : st.bonus_parts) {
      EXPECT_EQ(name.find("vae_error"), std::string::npos) << name;
      hyperstate = hyperstate || name == "hyperstate";
    }
    EXPECT_TRUE(hyperstate);
    EXPECT_TRUE(std::isfinite(st.ppo.loss));
  }
  EXPECT_GE(updates, 2);
  EXPECT_EQ(novelty.seen().size(), 4 * 2 * 50);
  // Every belief the agent acted on is one of the three the environment can report.
  const Matrix<double> b = agent.envs().beliefs();
  for (Index i = 0; i < b.cols(); ++i)
    EXPECT_TRUE(b.col(i) == Vector<double>::Constant(2, 0.5) ||
                b.col(i) == Vector<double>({{1.0, 0.0}}) ||
                b.col(i) == Vector<double>({{0.0, 1.0}}));
  // Evaluation starts from the prior and reads the belief online.
  const train::EvalReport r = agent.evaluate(3, 7, 1);
  EXPECT_TRUE(r.returns.allFinite());
}

TEST(BeliefOracle, WithoutTheBonusOnlyThePolicyTrains) {
  OracleNoBonus agent(small("belief_oracle_no_bonus"), 4);
  for (int i = 0; i < 3; ++i) {
    const train::IterationStats st = agent.iterate();
    EXPECT_TRUE(st.bonus_parts.empty());
    EXPECT_EQ(st.bonus, 0.0);
  }
}

TEST(BeliefOracle, SameSeedIsBitIdenticalAndResumeContinuesBitExactly) {
  const train::AgentConfig c = small("belief_oracle");
  const fs::path dir = fs::path(testing::TempDir()) / "hyperx_belief_oracle";
  fs::remove_all(dir);
  Oracle a(c, 3), twin(c, 3);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(a.iterate().ppo.loss, twin.iterate().ppo.loss);
  EXPECT_EQ(test::state_bytes(a), test::state_bytes(twin));
  train::save_checkpoint(a, dir / "checkpoint");
  std::vector<train::IterationStats> after;
  for (int i = 0; i < 3; ++i) after.push_back(a.iterate());
  Oracle b(c, 3);
  train::load_checkpoint(b, dir / "checkpoint");
  for (int i = 0; i < 3; ++i) {
    const train::IterationStats s = b.iterate();
    EXPECT_EQ(s.ppo.loss, after[std::size_t(i)].ppo.loss) << i;
    EXPECT_EQ(s.bonus, after[std::size_t(i)].bonus) << i;
  }
  EXPECT_EQ(test::state_bytes(a), test::state_bytes(b));
  EXPECT_EQ(a.evaluate(2, 1).returns, b.evaluate(2, 1).returns);
}

TEST(BeliefOracle, PresetsFollowTheAuthorsConfigsAndNeedAnExactBelief) {
  const train::AgentConfig c = presets::by_name("sparse_cheetah_dir", "belief_oracle");
  EXPECT_EQ(c.bonus.weight_exploration_bonus_hyperstate, 5.0);
  EXPECT_EQ(c.bonus.rpf_init_weight_scale, 5.0);
  EXPECT_EQ(c.bonus.intrinsic_rew_clip_rewards, 10.0);
  EXPECT_EQ(c.bonus.state_expl_idx, std::vector<Index>{0});
  EXPECT_EQ(c.policy.policy_latent_embedding_dim, 32);
  EXPECT_THROW((void)presets::by_name("treasure_mountain", "belief_oracle"), Error);
  const train::AgentConfig ant = presets::sparse_ant_goal();
  EXPECT_EQ(ant.run.max_rollouts_per_task, 6);
  EXPECT_EQ(ant.bonus.state_expl_idx, (std::vector<Index>{0, 1}));
}

// After warm-up, one iteration allocates nothing on the MuJoCo tasks either: every method, one
// and two threads (4 environments, 2 for Sparse AntGoal, whose 200-step rollouts let its
// 1,200-step meta-episodes fill the buffers within the warm-up).
TEST(BeliefOracleAgent, NoMethodAllocatesInTheSteadyState) {
  if (!test::AllocationCounter::supported()) GTEST_SKIP() << "counted on glibc only";
  using Cheetah = env::SparseHalfCheetahDir;
  using Ant = env::SparseAntGoal;
  const auto sized = [](const std::string& env, const std::string& method, Index steps) {
    train::AgentConfig c = presets::by_name(env, method);
    c.run.num_processes = env == "sparse_ant_goal" ? 2 : 4;
    c.run.policy_num_steps = steps;
    return c;
  };
  const std::vector<std::size_t> none(2, 0);
  for (unsigned n : {1u, 2u}) {
    SCOPED_TRACE(testing::Message() << n << " threads");
    using test::steady_state_allocations;
    EXPECT_EQ(steady_state_allocations<HyperXAgent<Cheetah>>(
                  sized("sparse_cheetah_dir", "hyperx", 200), n, 3, 2),
              none)
        << "cheetah hyperx";
    EXPECT_EQ(steady_state_allocations<VariBadAgent<Cheetah>>(
                  sized("sparse_cheetah_dir", "varibad", 200), n, 3, 2),
              none)
        << "cheetah varibad";
    EXPECT_EQ(steady_state_allocations<Oracle>(sized("sparse_cheetah_dir", "belief_oracle", 200), n,
                                               3, 2),
              none)
        << "cheetah belief_oracle";
    EXPECT_EQ(steady_state_allocations<OracleNoBonus>(
                  sized("sparse_cheetah_dir", "belief_oracle_no_bonus", 200), n, 3, 2),
              none)
        << "cheetah belief_oracle_no_bonus";
    EXPECT_EQ(steady_state_allocations<HyperXAgent<Ant>>(sized("sparse_ant_goal", "hyperx", 200), n,
                                                         7, 2),
              none)
        << "ant hyperx";
    EXPECT_EQ(steady_state_allocations<VariBadAgent<Ant>>(sized("sparse_ant_goal", "varibad", 200),
                                                          n, 7, 2),
              none)
        << "ant varibad";
  }
}

}  // namespace
}  // namespace hyperx

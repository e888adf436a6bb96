// The paper's baselines as compositions of the Agent: RL2 (a recurrent core trained through
// the PPO loss) and Humplik et al. (a belief trained to predict the true task). Gradients of
// the PPO loss through the latent into the GRU over the rollout by central differences,
// recomputed latents equal to the acted ones, training, determinism and resume.
#include <gtest/gtest.h>

#include <filesystem>
#include <sstream>

#include <hyperx/agent.hpp>

#include "support/agent_state.hpp"

#include "support/gradcheck.hpp"

namespace hyperx {
namespace {

namespace fs = std::filesystem;
using test::Mat;

static_assert(train::BeliefEncoder<rl2::Rl2<float>>);
static_assert(train::BeliefEncoder<vae::VariBad<float>>);
static_assert(rl::LatentEncoder<rl2::Rl2<float>, float>);
static_assert(!rl::LatentEncoder<vae::VariBad<float>, float>);
static_assert(bonus::ScoresTransitions<vae::VariBad<float>, float>);
static_assert(bonus::ReplaysHyperStates<vae::VariBad<float>, float>);
static_assert(!bonus::ScoresTransitions<rl2::Rl2<float>, float>);

/// A small RL2 core: 3-d states, 2-d actions, a GRU of 5, latent 3, ReLU'd heads.
vae::VaeConfig core_config(bool relu = true) {
  vae::VaeConfig c;
  c.state_dim = 3;
  c.action_dim = 2;
  c.task_dim = 2;
  c.action_embedding_size = 4;
  c.state_embedding_size = 5;
  c.reward_embedding_size = 3;
  c.encoder_gru_hidden_size = 5;
  c.latent_dim = 3;
  c.add_nonlinearity_to_latent = relu;
  c.lr_vae = 1e-3;
  return c;
}

/// Acts T steps of N environments with random inputs through `core.step`, resetting where a
/// meta-episode ends (every `episode` steps, staggered), as the agent does; records every
/// step with `observe`. Returns the latent inputs [mean; logvar] the policy acted on.
template <class Core>
Matrix<typename Core::scalar_type> act(Core& core, Index N, Index T, Index episode, Rng& rng) {
  using S = typename Core::scalar_type;
  vae::Belief<S> belief, post;
  Matrix<S> hidden;
  core.encode_running(belief, hidden);
  const Index L = belief.mean.rows();
  Matrix<S> acted(2 * L, T * N);
  for (Index t = 0; t < T; ++t) {
    acted.middleCols(t * N, N) << belief.mean, belief.logvar;
    const Matrix<S> s = test::random_matrix(3, N, rng).cast<S>();
    const Matrix<S> a = test::random_matrix(2, N, rng).cast<S>();
    const Matrix<S> r = test::random_matrix(1, N, rng).cast<S>();
    RowVector<double> done(N);
    for (Index i = 0; i < N; ++i) done(i) = (t + i) % episode == episode - 1 ? 1 : 0;
    core.step(a, s, r, hidden, post);
    core.observe(s, a, r, s, done, Matrix<S>::Zero(2, N), {});
    belief = post;
    core.reset_hidden(hidden, done);
    const vae::Belief<S> prior = core.prior(1);
    for (Index i = 0; i < N; ++i)
      if (done(i) != 0) {
        belief.mean.col(i) = prior.mean.col(0);
        belief.logvar.col(i) = prior.logvar.col(0);
      }
  }
  return acted;
}

TEST(Rl2, RecomputedRolloutLatentsAreTheOnesThePolicyActedOn) {
  // The reference asserts this at its first update: the rollout re-encoded from its first
  // hidden state, with the resets inside it, gives the latents computed step by step.
  rl2::Rl2<double> core(core_config(), 3, 20, 1);
  Rng rng(2);
  (void)act(core, 3, 10, 7, rng);  // a first rollout leaves meta-episodes running
  const Mat acted = act(core, 3, 10, 7, rng);
  Mat latent;
  core.encode_rollout(latent);
  ASSERT_EQ(latent.cols(), acted.cols());
  EXPECT_LT((latent - acted).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Rl2, PpoLossGradientThroughTheLatentIntoTheGruMatchesCentralDifferences) {
  // L(theta) = the PPO loss of one minibatch of a small policy on the latents of the whole
  // rollout: its gradient runs through the ReLU'd heads, the GRU over time (with resets) and
  // the embeddings. Every parameter of the core is checked in double.
  for (const bool relu : {true, false}) {
    rl2::Rl2<double> core(core_config(relu), 3, 20, 4);
    Rng rng(5);
    (void)act(core, 3, 8, 6, rng);
    (void)act(core, 3, 8, 6, rng);
    Mat latent;
    core.encode_rollout(latent);
    const Index n = latent.cols();
    rl::PolicyConfig pc;
    pc.latent = {latent.rows(), false, 4};
    pc.layers = {6};
    pc.action_dim = 2;
    Rng init(6);
    rl::ActorCritic<double> policy(pc, init);
    const Mat actions = test::random_matrix(2, n, rng);
    rl::ActorCriticCache<double> cache;
    rl::PolicyInput<double> in;
    in.latent = latent;
    const auto ev0 = policy.evaluate(in, actions, cache);
    // Old values and log-probs off the current ones (no tie inside the min and the max).
    const RowVector<double> old_lp = (ev0.log_probs.array() - 0.02).matrix();
    const RowVector<double> old_v = (ev0.values.array() + 0.01).matrix();
    const RowVector<double> returns = test::random_matrix(1, n, rng);
    const RowVector<double> adv = test::random_matrix(1, n, rng);
    std::vector<Index> mb;
    for (Index j = 0; j < n; j += 2) mb.push_back(j);
    const auto gather = [&](const RowVector<double>& v) {
      RowVector<double> o(Index(mb.size()));
      for (std::size_t j = 0; j < mb.size(); ++j) o(Index(j)) = v(mb[j]);
      return o;
    };
    Mat act_mb(2, Index(mb.size()));
    for (std::size_t j = 0; j < mb.size(); ++j) act_mb.col(Index(j)) = actions.col(mb[j]);
    rl::PpoConfig ppo;
    ppo.clip_param = 0.1;
    const auto loss_and_grad = [&](bool backward) {
      Mat lat;
      core.encode_rollout(lat);
      rl::PolicyInput<double> all;
      all.latent = lat;
      const rl::PolicyInput<double> sel = all.select(mb);
      rl::ActorCriticCache<double> c;
      const auto ev = policy.evaluate(sel, act_mb, c);
      const rl::PpoLoss<double> l(ev.values, ev.log_probs, ev.entropy, gather(old_v),
                                  gather(old_lp), gather(returns), gather(adv), ppo);
      if (backward) {
        policy.parameters().zero_grad();
        rl::PolicyInput<double> d;
        policy.backward(act_mb, l.dvalue, l.dlogp, l.dentropy, c, &d);
        core.rollout_gradient(mb, d.latent);
      }
      return l.total;
    };
    (void)loss_and_grad(true);
    const Vector<double> analytic = core.parameters().grads();
    EXPECT_GT(analytic.norm(), 0.0);
    test::expect_arena_gradients(core.parameters(), [&] { return loss_and_grad(false); });
    // rollout_gradient sets (does not accumulate): the arena holds the same gradient.
    EXPECT_EQ(core.parameters().grads(), analytic);
  }
}

TEST(Rl2, BackwardRolloutStepsTheCoreAndIsBoundedByItsClip) {
  vae::VaeConfig c = core_config();
  c.encoder_max_grad_norm = 1e-3;
  rl2::Rl2<double> core(c, 2, 20, 3);
  Rng rng(4);
  (void)act(core, 2, 6, 5, rng);
  Mat latent;
  core.encode_rollout(latent);
  const Vector<double> before = core.parameters().values();
  core.backward_rollout({0, 3, 5}, test::random_matrix(latent.rows(), 3, rng, 10.0));
  EXPECT_GT(core.last_grad_norm(), 1e-3);
  EXPECT_NE(core.parameters().values(), before);
  EXPECT_THROW(core.backward_rollout({12}, Mat::Zero(latent.rows(), 1)), Error);  // no column 12
  EXPECT_THROW(core.backward_rollout({0}, Mat::Zero(1, 1)), Error);
  // VariBAD's belief needs a free log-variance: the ReLU is RL2's only.
  vae::VaeConfig v = core_config();
  EXPECT_THROW(vae::VariBad<double>(v, 2, 5, 1), Error);
}

/// A small Treasure Mountain configuration for `method`, at test sizes.
train::AgentConfig small(const std::string& method) {
  train::AgentConfig c = presets::by_name("treasure_mountain", method);
  for (const char* kv :
       {"num_processes=4", "policy_num_steps=30", "eval_interval=2", "eval_tasks=3",
        "save_interval=2", "policy_layers=[16]", "latent_dim=3", "encoder_gru_hidden_size=8",
        "task_decoder_layers=[8]", "vae_batch_num_trajs=4", "size_vae_buffer=20", "num_frames=2000",
        "ppo_num_minibatch=2"})
    train::set_field(c, kv);
  if (method != "rl2") train::set_field(c, "precollect_len=0");
  return c;
}

using test::state_bytes;

TEST(Presets, Rl2AndHumplikFollowTheAuthorsTreasureMountainConfigs) {
  const train::AgentConfig r = presets::by_name("treasure_mountain", "rl2");
  EXPECT_FALSE(r.policy.pass_state_to_policy);
  EXPECT_TRUE(r.vae.add_nonlinearity_to_latent);
  EXPECT_EQ(r.vae.latent_dim, 64);
  EXPECT_EQ(r.vae.encoder_gru_hidden_size, 64);
  EXPECT_EQ(r.vae.lr_vae, 7e-4);
  EXPECT_EQ(r.policy.policy_layers, std::vector<Index>{128});
  EXPECT_EQ(r.run.precollect_len, 0);
  const train::AgentConfig h = presets::by_name("treasure_mountain", "humplik");
  EXPECT_TRUE(h.vae.decode_task && !h.vae.decode_reward && !h.vae.decode_state);
  EXPECT_EQ(h.vae.task_pred_type, vae::TaskPrediction::Description);
  EXPECT_EQ(h.vae.task_decoder_layers, (std::vector<Index>{32, 32}));
  EXPECT_EQ(presets::by_name("gridworld", "hyperx").vae.latent_dim,
            presets::gridworld().vae.latent_dim);
  for (const auto& p : presets::all())
    for (const char* m : {"rl2", "humplik"})
      EXPECT_NO_THROW(presets::by_name(p.name, m).validate()) << p.name << " " << m;
  // RL2 reads nothing but its latent: a policy without it is refused by name.
  train::AgentConfig bad = small("rl2");
  bad.policy.pass_latent_to_policy = false;
  bad.policy.pass_state_to_policy = true;
  try {
    Rl2Agent<env::TreasureMountain> a(bad, 1);
    ADD_FAILURE() << "accepted an RL2 policy without its latent";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pass_latent_to_policy"), std::string::npos);
  }
  train::AgentConfig zero = small("rl2");
  EXPECT_THROW(train::set_field(zero, "latent_dim=0"), Error);  // out of its range
  zero.vae.latent_dim = 0;  // set in code: caught when the agent is built
  EXPECT_THROW(Rl2Agent<env::TreasureMountain>(zero, 1), Error);
}

TEST(Rl2Agent, TrainsItsCoreThroughThePolicyLossOnly) {
  Rl2Agent<env::TreasureMountain> agent(small("rl2"), 2);
  const Vector<float> core0 = agent.belief_model().parameters().values();
  int updates = 0;
  for (int i = 0; i < 4; ++i) {
    const train::IterationStats st = agent.iterate();
    if (!st.updated) continue;
    ++updates;
    EXPECT_TRUE(std::isfinite(st.ppo.loss));
    EXPECT_EQ(st.vae.total, 0.0);  // no ELBO
    EXPECT_GT(agent.belief_model().last_grad_norm(), 0.0);
  }
  EXPECT_GE(updates, 2);
  EXPECT_NE(agent.belief_model().parameters().values(), core0);
  const train::EvalReport r = agent.evaluate(3, 7);
  EXPECT_TRUE(r.returns.allFinite());
}

TEST(HumplikAgent, LearnsTheBeliefFromTheTaskOnly) {
  HumplikAgent<env::TreasureMountain> agent(small("humplik"), 2);
  int updates = 0;
  for (int i = 0; i < 6; ++i) {
    const train::IterationStats st = agent.iterate();
    if (!st.updated) continue;
    ++updates;
    EXPECT_GT(st.vae.task, 0.0);
    EXPECT_EQ(st.vae.reward, 0.0);
    EXPECT_EQ(st.vae.state, 0.0);
    EXPECT_GT(st.vae.kl, 0.0);
  }
  EXPECT_GE(updates, 2);
  EXPECT_NE(agent.belief_model().task_decoder(), nullptr);
  EXPECT_EQ(agent.belief_model().reward_decoder(), nullptr);
}

template <class A>
void resumes_bit_exactly(const std::string& method) {
  const train::AgentConfig c = small(method);
  const fs::path dir = fs::path(testing::TempDir()) / ("hyperx_baseline_" + method);
  fs::remove_all(dir);
  A a(c, 3), twin(c, 3);
  for (int i = 0; i < 3; ++i) {
    const auto sa = a.iterate();
    const auto st = twin.iterate();
    EXPECT_EQ(sa.ppo.loss, st.ppo.loss) << method;
  }
  EXPECT_EQ(state_bytes(a), state_bytes(twin)) << method;
  train::save_checkpoint(a, dir / "checkpoint");
  std::vector<train::IterationStats> after;
  for (int i = 0; i < 3; ++i) after.push_back(a.iterate());
  A b(c, 3);
  train::load_checkpoint(b, dir / "checkpoint");
  for (int i = 0; i < 3; ++i) {
    const auto s = b.iterate();
    EXPECT_TRUE(s.updated);
    EXPECT_EQ(s.ppo.loss, after[std::size_t(i)].ppo.loss) << method << " iteration " << i;
    EXPECT_EQ(s.vae.total, after[std::size_t(i)].vae.total) << method;
  }
  EXPECT_EQ(state_bytes(a), state_bytes(b)) << method;
  EXPECT_EQ(a.evaluate(4, 1).returns, b.evaluate(4, 1).returns) << method;
}

TEST(Baselines, SameSeedIsBitIdenticalAndResumeContinuesBitExactly) {
  resumes_bit_exactly<Rl2Agent<env::TreasureMountain>>("rl2");
  resumes_bit_exactly<HumplikAgent<env::TreasureMountain>>("humplik");
}

}  // namespace
}  // namespace hyperx

// PPO and the actor-critic: GAE by hand, exact gradients of the whole PPO loss, storage rules.
#include <gtest/gtest.h>

#include <hyperx/rl.hpp>

#include "support/gradcheck.hpp"

namespace hyperx::rl {
namespace {

using test::Mat;
using RowVec = RowVector<double>;

TEST(Gae, HandComputedCaseWithATimeLimitAndATrueEnd) {
  // One environment, 4 steps; a true end after step 1, a time-limit cut after step 3.
  PolicyConfig pc;
  pc.state.dim = 1;
  pc.action_dim = 1;
  RolloutStorage<double> s(4, 1, pc);
  const double V[5] = {1.0, 2.0, 3.0, 4.0, 5.0}, r[4] = {1.0, 2.0, 3.0, 4.0};
  const double mask_next[4] = {1, 0, 1, 1}, bad_next[4] = {1, 1, 1, 0};
  PolicyInput<double> in;
  in.state = Mat::Zero(1, 1);
  for (int t = 0; t < 4; ++t)
    s.insert(in, Mat::Zero(1, 1), RowVec::Zero(1), RowVec::Constant(1, V[t]),
             RowVec::Constant(1, r[t]), RowVec::Constant(1, r[t]),
             RowVec::Constant(1, mask_next[t]), RowVec::Constant(1, bad_next[t]));
  const double g = 0.9, l = 0.8;
  s.compute_returns(RowVec::Constant(1, V[4]), s.rewards_raw, g, l, true);
  // By hand, backwards: step 3 is cut by the time limit: A_3 = 0, R_3 = V_3.
  const double A3 = 0;
  const double d2 = r[2] + g * V[3] * 1 - V[2], A2 = d2 + g * l * 1 * A3;
  const double d1 = r[1] + g * V[2] * 0 - V[1], A1 = d1 + g * l * 0 * A2;  // true end: no bootstrap
  const double d0 = r[0] + g * V[1] * 1 - V[0], A0 = d0 + g * l * 1 * A1;
  EXPECT_DOUBLE_EQ(s.returns(3), A3 + V[3]);
  EXPECT_DOUBLE_EQ(s.returns(2), A2 + V[2]);
  EXPECT_DOUBLE_EQ(s.returns(1), A1 + V[1]);
  EXPECT_DOUBLE_EQ(s.returns(0), A0 + V[0]);
  // Without proper time limits the cut is bootstrapped like any step.
  s.compute_returns(RowVec::Constant(1, V[4]), s.rewards_raw, g, l, false);
  EXPECT_DOUBLE_EQ(s.returns(3), r[3] + g * V[4] - V[3] + V[3]);
}

TEST(RolloutStorage, MinibatchesCoverEverySampleOnceAndDropTheRemainder) {
  PolicyConfig pc;
  pc.state.dim = 2;
  pc.action_dim = 1;
  RolloutStorage<double> s(5, 3, pc);  // 15 samples
  Rng rng(1);
  const auto mbs = s.minibatches(4, rng);
  ASSERT_EQ(mbs.size(), 4u);
  std::set<Index> seen;
  for (const auto& mb : mbs) {
    EXPECT_EQ(mb.size(), 3u);
    seen.insert(mb.begin(), mb.end());
  }
  EXPECT_EQ(seen.size(), 12u);
  EXPECT_THROW((void)s.minibatches(16, rng), Error);
  // The states a step reached, before any reset, are kept beside the next inputs.
  EXPECT_THROW(s.set_next_states(Mat::Zero(2, 3)), Error);  // no step yet
  PolicyInput<double> in;
  in.state = Mat::Constant(2, 3, 5.0);  // e.g. the first observation after a reset
  s.insert(in, Mat::Zero(1, 3), RowVec::Zero(3), RowVec::Zero(3), RowVec::Zero(3), RowVec::Zero(3),
           RowVec::Ones(3), RowVec::Ones(3));
  s.set_next_states(Mat::Constant(2, 3, 7.0));
  EXPECT_EQ(Mat(s.next_states.leftCols(3)), Mat::Constant(2, 3, 7.0));
  EXPECT_EQ(Mat(s.inputs.state.middleCols(3, 3)), Mat::Constant(2, 3, 5.0));
}

PolicyConfig gradient_config(bool discrete) {
  PolicyConfig c;
  c.state = {3, true, 4};
  c.latent = {4, true, std::nullopt};
  c.task = {2, false, 3};
  c.layers = {6, 5};
  c.action_dim = discrete ? 4 : 2;
  c.discrete = discrete;
  c.init_std = 0.8;
  c.squash_mean = !discrete;
  return c;
}

/// The whole PPO minibatch loss against central differences, w.r.t. every parameter and the
/// latent input.
void check_ppo_gradients(bool discrete) {
  Rng rng(3);
  ActorCritic<double> policy(gradient_config(discrete), rng);
  const Index m = 9;
  PolicyInput<double> in;
  in.state = test::random_matrix(3, m, rng);
  in.latent = test::random_matrix(4, m, rng);
  in.task = test::random_matrix(2, m, rng);
  policy.update_normalisers(in);  // non-trivial normalisation
  Mat actions(policy.action_rows(), m);
  for (Index i = 0; i < actions.size(); ++i)
    actions(i) = discrete ? double(rng.below(4)) : rng.uniform(-1, 1);
  PpoConfig pc;
  pc.clip_param = 0.2;
  pc.entropy_coef = 0.05;
  ActorCriticCache<double> cache;
  const auto ev0 = policy.evaluate(in, actions, cache);
  // Old log-probs and values around the current ones: some samples inside the clip range,
  // some outside.
  RowVec old_lp = ev0.log_probs, old_v = ev0.values, returns(m), adv(m);
  for (Index j = 0; j < m; ++j) {
    old_lp(j) += rng.uniform(-0.5, 0.5);
    old_v(j) += rng.uniform(-0.5, 0.5);
    returns(j) = rng.uniform(-2, 2);
    adv(j) = rng.uniform(-1, 1);
  }
  const auto loss = [&] {
    ActorCriticCache<double> c;
    const auto ev = policy.evaluate(in, actions, c);
    return PpoLoss<double>(ev.values, ev.log_probs, ev.entropy, old_v, old_lp, returns, adv, pc)
        .total;
  };
  const auto ev = policy.evaluate(in, actions, cache);
  const PpoLoss<double> l(ev.values, ev.log_probs, ev.entropy, old_v, old_lp, returns, adv, pc);
  EXPECT_GT(l.clip_fraction, 0.0);
  EXPECT_LT(l.clip_fraction, 1.0);
  policy.parameters().zero_grad();
  PolicyInput<double> dinput;
  policy.backward(actions, l.dvalue, l.dlogp, l.dentropy, cache, &dinput);
  test::expect_arena_gradients(policy.parameters(), loss);
  test::expect_input_gradient("dL/dlatent", in.latent, dinput.latent, loss);
  test::expect_input_gradient("dL/dstate", in.state, dinput.state, loss);
}

TEST(PpoGradient, GaussianPolicyLossMatchesFiniteDifferences) { check_ppo_gradients(false); }
TEST(PpoGradient, CategoricalPolicyLossMatchesFiniteDifferences) { check_ppo_gradients(true); }

TEST(ActorCritic, InitialisesAsTheReferenceAndActsDeterministically) {
  Rng rng(4);
  PolicyConfig c = gradient_config(false);
  c.squash_mean = false;
  ActorCritic<double> policy(c, rng);
  auto& arena = policy.parameters();
  for (const auto& e : arena.entries()) {
    if (e.name.rfind("actor.", 0) == 0 && e.name.find("weight") != std::string::npos) {
      const Mat w = arena.value(e.param);
      for (Index r = 0; r < w.rows(); ++r) EXPECT_NEAR(w.row(r).norm(), 5.0 / 3.0, 1e-12) << e.name;
    }
    if (e.name.rfind("actor.", 0) == 0 && e.name.find("bias") != std::string::npos) {
      EXPECT_EQ(Mat(arena.value(e.param)).squaredNorm(), 0.0) << e.name;
    }
    if (e.name == "dist.log_std") {
      EXPECT_NEAR(arena.value(e.param)(0), std::log(0.8), 1e-15);
    }
  }
  PolicyInput<double> in;
  in.state = test::random_matrix(3, 5, rng);
  in.latent = test::random_matrix(4, 5, rng);
  in.task = test::random_matrix(2, 5, rng);
  Rng a(1), b(2);
  const auto x = policy.act(in, a, true), y = policy.act(in, b, true);
  EXPECT_EQ(x.actions, y.actions);
  const auto s1 = policy.act(in, a), s2 = policy.act(in, b);
  EXPECT_NE(s1.actions, s2.actions);
  PolicyInput<double> bad = in;
  bad.latent = Mat::Zero(3, 5);
  EXPECT_THROW((void)policy.value(bad), Error);
}

TEST(ActorCritic, SquashedActionsGoToTheEnvironmentAsTanhWithTheTanhGaussianLogProb) {
  Rng rng(5);
  PolicyConfig c = gradient_config(false);
  c.squash_mean = false;
  c.squash_actions = true;
  ActorCritic<double> squashed(c, rng);
  Rng same(5);
  c.squash_actions = false;
  ActorCritic<double> plain(c, same);
  PolicyInput<double> in;
  in.state = test::random_matrix(3, 4, rng);
  in.latent = test::random_matrix(4, 4, rng);
  in.task = test::random_matrix(2, 4, rng);
  Rng a(9), b(9);
  const auto s = squashed.act(in, a), p = plain.act(in, b);
  EXPECT_EQ(s.actions, p.actions);  // the same Gaussian sample is stored
  EXPECT_LT((s.env_actions - p.actions.array().tanh().matrix()).norm(), 1e-15);
  EXPECT_EQ(p.env_actions, p.actions);
  for (Index j = 0; j < 4; ++j) {
    double jacobian = 0;
    for (Index r = 0; r < 2; ++r) jacobian += std::log(1 - std::pow(std::tanh(p.actions(r, j)), 2));
    EXPECT_NEAR(s.log_probs(j), p.log_probs(j) - jacobian, 1e-9);
  }
}

}  // namespace
}  // namespace hyperx::rl

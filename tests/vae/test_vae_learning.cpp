// The belief model learns: on dense point-robot trajectories under a random policy, a few
// hundred updates cut the reward reconstruction error, and the posterior after a whole
// trajectory predicts its rewards better than the prior does.
#include <gtest/gtest.h>

#include <numbers>

#include <hyperx/env.hpp>
#include <hyperx/vae.hpp>

namespace hyperx::vae {
namespace {

constexpr Index kHorizon = 30, kEnvs = 16;

/// Fills the model's buffer with `meta_episodes` meta-episodes of the dense point robot (goals
/// on the upper semicircle, horizon 30) under a random policy that walks in a random heading
/// per meta-episode, so the trajectories cover the plane and the rewards depend on the goal.
void collect(VariBad<float>& model, int meta_episodes, std::uint64_t seed) {
  env::VecEnv<env::PointRobot> venv(env::PointRobot({.max_episode_steps = kHorizon}), kEnvs, seed);
  Matrix<double> obs = venv.reset();
  Rng rng(seed + 1);
  Vector<double> heading(kEnvs);
  for (Index i = 0; i < kEnvs; ++i) heading(i) = rng.uniform(0, 2 * std::numbers::pi);
  for (int done = 0; done < meta_episodes;) {
    Matrix<double> a(2, kEnvs);
    for (Index i = 0; i < kEnvs; ++i)
      a.col(i) << 0.8 * std::cos(heading(i)) + rng.uniform(-0.5, 0.5),
          0.8 * std::sin(heading(i)) + rng.uniform(-0.5, 0.5);
    const env::VecStep s = venv.step(a);
    model.buffer().insert(obs.cast<float>(), a.cast<float>(), s.rewards.cast<float>(),
                          s.observations.cast<float>(), s.done, s.tasks.cast<float>());
    obs = s.next_observations;
    done += int(s.done.sum());
    for (Index i = 0; i < kEnvs; ++i)
      if (s.done(i) != 0) heading(i) = rng.uniform(0, 2 * std::numbers::pi);
  }
}

/// Mean squared reward error over all transitions of `batch`, decoding each trajectory with
/// the mean of its belief after t steps (t = 0: the prior; t = -1: after the whole trajectory).
double reward_error_given_belief(VariBad<float>& model, const TrajectoryBatch<float>& batch,
                                 Index t) {
  const Index B = batch.batch(), T = batch.steps();
  EncoderCache<float> cache;
  Belief<float> q;
  model.encoder().encode(batch.actions, batch.next_obs, batch.rewards, B, cache, q);
  TransitionEmbedding<float> emb;
  model.reward_decoder()->embed(batch.prev_obs, batch.actions, batch.next_obs, emb);
  DecodePairs<float> pairs;
  for (Index b = 0; b < B; ++b)
    for (Index k = 0; k < batch.lengths[std::size_t(b)]; ++k)
      pairs.push((t < 0 ? batch.lengths[std::size_t(b)] : t) * B + b, k * B + b, 1.0f);
  const Matrix<float> target = model.config().normalise_rew_targets
                                   ? Matrix<float>(batch.rewards / float(model.max_reward_seen()))
                                   : batch.rewards;

  const RowVector<float> err =
      model.reward_decoder()->mlp().mse_per_pair(q.mean, emb.e, target, pairs);
  (void)T;
  return double(err.mean());
}

TEST(VaeLearning, UpdatesCutTheRewardErrorAndThePosteriorBeatsThePrior) {
  VaeConfig c;
  c.state_dim = 2;
  c.action_dim = 2;
  c.task_dim = 2;
  c.latent_dim = 5;
  c.encoder_gru_hidden_size = 64;
  c.decode_state = false;
  c.normalise_rew_targets = false;
  c.vae_avg_elbo_terms = true;
  c.vae_avg_reconstruction_terms = true;
  c.vae_batch_num_trajs = 16;
  c.kl_weight = 0.1;
  VariBad<float> model(c, kEnvs, kHorizon, 2);
  collect(model, 400, 10);
  ASSERT_EQ(model.buffer().size(), 400);

  // Held-out trajectories from other tasks.
  VariBad<float> held_out_source(c, kEnvs, kHorizon, 3);
  collect(held_out_source, 32, 20);
  Rng rng(4);
  const TrajectoryBatch<float> held_out = held_out_source.buffer().sample(32, rng);

  const double before = reward_error_given_belief(model, held_out, -1);
  double first_loss = 0, last_loss = 0;
  for (int i = 0; i < 300; ++i) {
    const ElboLosses l = model.update();
    if (i < 10) first_loss += l.reward / 10;
    if (i >= 290) last_loss += l.reward / 10;
  }
  const double after = reward_error_given_belief(model, held_out, -1);
  const double prior = reward_error_given_belief(model, held_out, 0);
  std::printf(
      "reward error on held-out tasks: %.4f before training, %.4f after (prior: %.4f); "
      "training reward loss %.4f -> %.4f\n",
      before, after, prior, first_loss, last_loss);
  EXPECT_LT(after, before / 10);
  EXPECT_LT(last_loss, first_loss / 10);
  EXPECT_LT(after, 0.5 * prior);  // the belief carries what the rewards told about the goal
}

}  // namespace
}  // namespace hyperx::vae

// PPO learns: with the task (the goal) given to the policy, it solves the dense point robot.
//
// Threshold: a policy that walks straight to the goal (10 steps of 0.1 to cover the unit
// distance) and stays collects about -(0.9 + 0.8 + ... + 0.1) = -4.5 per 100-step episode; a
// policy that does not move collects -100 (distance 1 throughout), and the untrained policy,
// which drifts, less than that. Solving the task is asserted as an average evaluation return
// above -15 on fresh goals: within reach only by walking to the goal and staying there
// (staying even 0.1 away costs -10 over the episode).
#include <gtest/gtest.h>

#include <hyperx/env.hpp>
#include <hyperx/rl.hpp>

namespace hyperx::rl {
namespace {

constexpr Index kEnvs = 16, kSteps = 100;

PolicyInput<float> inputs(const Matrix<double>& obs, const Matrix<double>& tasks) {
  PolicyInput<float> in;
  in.state = obs.cast<float>();
  in.task = tasks.cast<float>();
  return in;
}

/// Mean return of 100-step episodes on `episodes` fresh goals, acting deterministically.
double evaluate(const ActorCritic<float>& policy, int episodes, std::uint64_t seed) {
  env::VecEnv<env::PointRobot> venv(env::PointRobot{}, episodes, seed);
  Matrix<double> obs = venv.reset();
  Rng rng(seed);
  double total = 0;
  for (Index t = 0; t < kSteps; ++t) {
    const auto a = policy.act(inputs(obs, venv.tasks()), rng, true);
    const env::VecStep s = venv.step(a.actions.cast<double>());
    total += s.rewards.sum();
    obs = s.next_observations;
  }
  return total / episodes;
}

TEST(PpoLearning, SolvesTheDensePointRobotWhenGivenTheGoal) {
  PolicyConfig pc;
  pc.state = {2, true, std::nullopt};
  pc.task = {2, true, std::nullopt};
  pc.layers = {64, 64};
  pc.action_dim = 2;
  PpoConfig cfg;
  cfg.lr = 7e-4;
  cfg.clip_param = 0.1;
  cfg.entropy_coef = 0.0;
  cfg.num_epochs = 4;
  cfg.num_minibatch = 4;
  Rng rng(1);
  ActorCritic<float> policy(pc, rng);
  Ppo<float> ppo(policy, cfg);
  env::VecEnv<env::PointRobot> venv(env::PointRobot{}, kEnvs, 2);
  env::RewardNormaliser normalise(kEnvs, {.gamma = 0.99, .clip = 10.0});
  RolloutStorage<float> storage(kSteps, kEnvs, pc);
  Matrix<double> obs = venv.reset();
  storage.set_initial_inputs(inputs(obs, venv.tasks()));
  const double before = evaluate(policy, 32, 100);
  for (int iteration = 0; iteration < 120; ++iteration) {
    for (Index t = 0; t < kSteps; ++t) {
      const PolicyInput<float> in = inputs(obs, venv.tasks());
      const auto a = policy.act(in, rng);
      const env::VecStep s = venv.step(a.actions.cast<double>());
      const RowVector<double> r_norm = normalise(s.rewards, s.done);
      obs = s.next_observations;
      storage.insert(inputs(obs, s.next_tasks), a.actions, a.log_probs, a.values,
                     s.rewards.cast<float>(), r_norm.cast<float>(),
                     (1.0 - s.done.array()).matrix().cast<float>(),
                     (1.0 - s.time_limit.array()).matrix().cast<float>());
    }
    const RowVector<float> next_value = policy.value(inputs(obs, venv.tasks()));
    storage.compute_returns(next_value, storage.rewards_normalised, 0.99, 0.95, true);
    ppo.update(storage, rng);
    storage.after_update();
  }
  const double after = evaluate(policy, 32, 100);
  std::printf("dense point robot, mean evaluation return: %.1f before, %.1f after %d frames\n",
              before, after, 120 * int(kSteps * kEnvs));
  EXPECT_LT(before, -50.0);
  EXPECT_GT(after, -15.0);
}

}  // namespace
}  // namespace hyperx::rl

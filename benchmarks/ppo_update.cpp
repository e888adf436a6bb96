// The belief-conditioned actor-critic at the Treasure Mountain preset: one full PPO update
// (150 steps x 16 environments = 2400 samples, 2 epochs x 8 minibatches of 300, including the
// normaliser update and the recomputation of the old log-probs), and acting for 16
// environments (one forward pass and a sample). tools/bench_torch_ppo.py times the same two
// computations in PyTorch.
//
// The policy sees the state (4) and the latent belief (50: mean and logvar of 25), both
// normalised, without embeddings, through tanh layers [128, 128, 128] and a diagonal-Gaussian
// head over 2 actions. Items are samples (2400 per update, 16 per act). Each timed update starts
// from the same policy, normalisers and Adam state (restored inside the loop).
#include <benchmark/benchmark.h>

#include "hyperx/rl.hpp"

namespace {

using hyperx::Index;
using Mat = hyperx::Matrix<float>;
using RowVec = hyperx::RowVector<float>;
namespace rl = hyperx::rl;

constexpr Index kSteps = 150, kEnvs = 16, kStateDim = 4, kLatentDim = 50, kActionDim = 2;

rl::PolicyConfig treasure_policy() {
  rl::PolicyConfig c;
  c.state = {kStateDim, true, std::nullopt};
  c.latent = {kLatentDim, true, std::nullopt};
  c.layers = {128, 128, 128};
  c.action_dim = kActionDim;
  return c;
}

Mat uniform(Index rows, Index cols, hyperx::Rng& rng) {
  Mat m(rows, cols);
  for (Index i = 0; i < m.size(); ++i) m(i) = float(rng.uniform(-1, 1));
  return m;
}

rl::PolicyInput<float> random_inputs(Index n, hyperx::Rng& rng) {
  rl::PolicyInput<float> in;
  in.state = uniform(kStateDim, n, rng);
  in.latent = uniform(kLatentDim, n, rng);
  return in;
}

/// A full rollout of random data with its GAE returns, as before an update.
void fill(rl::RolloutStorage<float>& storage, hyperx::Rng& rng) {
  storage.set_initial_inputs(random_inputs(kEnvs, rng));
  for (Index t = 0; t < kSteps; ++t) {
    const RowVec reward = uniform(1, kEnvs, rng);
    storage.insert(random_inputs(kEnvs, rng), uniform(kActionDim, kEnvs, rng),
                   uniform(1, kEnvs, rng), uniform(1, kEnvs, rng), reward, reward,
                   RowVec::Ones(kEnvs), RowVec::Ones(kEnvs));
  }
  storage.compute_returns(uniform(1, kEnvs, rng), storage.rewards_normalised, 0.99, 0.95, true);
}

void bm_ppo_update(benchmark::State& state) {
  const rl::PolicyConfig pc = treasure_policy();
  hyperx::Rng rng(1);
  rl::ActorCritic<float> policy(pc, rng);
  rl::Ppo<float> ppo(policy, rl::PpoConfig{});  // Treasure Mountain: 2 epochs x 8 minibatches
  rl::RolloutStorage<float> storage(kSteps, kEnvs, pc);
  fill(storage, rng);
  // Every update starts from the same parameters, normalisers and optimiser state: repeated
  // updates on one random rollout would otherwise overfit it until the gradients overflow
  // (after about 50 updates). Restoring them costs < 0.1 % of an update.
  const hyperx::Vector<float> initial = policy.parameters().values();
  const hyperx::Vector<float> zeros = hyperx::Vector<float>::Zero(initial.size());
  const hyperx::RunningMeanStd state_rms = policy.normaliser(0), latent_rms = policy.normaliser(1);
  for (auto _ : state) {
    policy.parameters().values() = initial;
    policy.normaliser(0) = state_rms;
    policy.normaliser(1) = latent_rms;
    ppo.optimizer().set_state(0, zeros, zeros);
    const rl::PpoStats stats = ppo.update(storage, rng);
    benchmark::DoNotOptimize(stats.loss);
  }
  state.SetItemsProcessed(kSteps * kEnvs * state.iterations());
}
BENCHMARK(bm_ppo_update)->Unit(benchmark::kMillisecond)->UseRealTime();

void bm_act(benchmark::State& state) {
  hyperx::Rng rng(2);
  rl::ActorCritic<float> policy(treasure_policy(), rng);
  const rl::PolicyInput<float> in = random_inputs(kEnvs, rng);
  policy.update_normalisers(in);
  for (auto _ : state) {
    const auto action = policy.act(in, rng);
    benchmark::DoNotOptimize(action.actions.data());
  }
  state.SetItemsProcessed(kEnvs * state.iterations());
}
BENCHMARK(bm_act)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

// The VariBAD belief model at the Treasure Mountain preset: one full VAE update (15
// trajectories of H = 100, reward and state decoders, all 101 ELBO terms x 100 decodes), with
// the factorised decoder grid against the naive one; one encoder step for 16 environments;
// re-encoding 16 running trajectories.
//
// "GFLOP" counts the naive computation's GEMM work (so both grid modes report the same work
// and the factorised one shows its effective rate); items are decoded (term, transition) pairs.
#include <benchmark/benchmark.h>

#include "hyperx/vae.hpp"

namespace {

using hyperx::Index;
using Mat = hyperx::Matrix<float>;
namespace vae = hyperx::vae;

constexpr Index kH = 100, kTrajs = 15, kEnvs = 16;

vae::VaeConfig treasure_config() {
  vae::VaeConfig c;  // the seed's Treasure Mountain column
  c.state_dim = 4;
  c.action_dim = 2;
  c.task_dim = 2;
  return c;
}

vae::TrajectoryBatch<float> full_batch(hyperx::Rng& rng) {
  vae::TrajectoryBatch<float> b;
  b.lengths.assign(kTrajs, kH);
  const auto fill = [&](Index rows) {
    Mat m(rows, kH * kTrajs);
    for (Index i = 0; i < m.size(); ++i) m(i) = float(rng.uniform(-1, 1));
    return m;
  };
  b.prev_obs = fill(4);
  b.next_obs = fill(4);
  b.actions = fill(2);
  b.rewards = fill(1);
  b.tasks = Mat::Zero(2, kTrajs);
  return b;
}

/// GEMM flops of the naive ELBO grid, forward and backward (x3), for an MLP on `in` inputs.
double naive_decoder_flops(Index in, const std::vector<Index>& hidden, Index out, double pairs) {
  double f = 0;
  Index prev = in;
  for (Index w : hidden) {
    f += 2.0 * double(prev) * double(w);
    prev = w;
  }
  f += 2.0 * double(prev) * double(out);
  return 3.0 * f * pairs;
}

void bm_vae_update(benchmark::State& state, vae::GridMode mode) {
  const vae::VaeConfig c = treasure_config();
  vae::VariBad<float> model(c, kEnvs, kH, 1);
  // The factorised grid's shards (one per trajectory) on state.range(0) threads.
  hyperx::ThreadPool pool(unsigned(state.range(0)));
  model.set_thread_pool(&pool);
  hyperx::Rng rng(2);
  const auto batch = full_batch(rng);
  const double pairs = double(kH + 1) * double(kH) * double(kTrajs);
  for (auto _ : state) {
    model.parameters().zero_grad();
    const vae::ElboLosses l = model.elbo(batch, true, mode);
    model.optimizer().step(model.parameters().values(), model.parameters().grads());
    benchmark::DoNotOptimize(l.total);
  }
  const Index e = c.state_embedding_size, a = c.action_embedding_size, z = c.latent_dim;
  const double flops = naive_decoder_flops(z + 2 * e + a, c.reward_decoder_layers, 1, pairs) +
                       naive_decoder_flops(z + e + a, c.state_decoder_layers, c.state_dim, pairs);
  state.SetItemsProcessed(static_cast<std::int64_t>(pairs) * state.iterations());
  state.counters["GFLOP"] =
      benchmark::Counter(flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK_CAPTURE(bm_vae_update, factorised_grid, vae::GridMode::Factorised)
    ->ArgName("threads")
    ->Arg(1)
    ->Arg(2)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_CAPTURE(bm_vae_update, naive_grid, vae::GridMode::Naive)
    ->ArgName("threads")
    ->Arg(1)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

/// The serial part of the update: the encoder over the batch, forward and backward.
void bm_vae_encoder(benchmark::State& state) {
  const vae::VaeConfig c = treasure_config();
  vae::VariBad<float> model(c, kEnvs, kH, 1);
  hyperx::Rng rng(2);
  const auto batch = full_batch(rng);
  vae::EncoderCache<float> cache;
  vae::Belief<float> q;
  const Mat dmean = Mat::Random(c.latent_dim, (kH + 1) * kTrajs), dlogvar = dmean;
  for (auto _ : state) {
    model.encoder().encode(batch.actions, batch.next_obs, batch.rewards, kTrajs, cache, q);
    model.encoder().backward(dmean, dlogvar, cache);
    benchmark::DoNotOptimize(q.mean.data());
  }
}
BENCHMARK(bm_vae_encoder)->Unit(benchmark::kMillisecond)->UseRealTime();

void bm_encoder_step(benchmark::State& state) {
  vae::VariBad<float> model(treasure_config(), kEnvs, kH, 1);
  const Mat a = Mat::Random(2, kEnvs), s = Mat::Random(4, kEnvs), r = Mat::Random(1, kEnvs);
  Mat h = Mat::Zero(128, kEnvs);
  vae::Belief<float> b;
  for (auto _ : state) {
    model.encoder().step(a, s, r, h, b);
    benchmark::DoNotOptimize(b.mean.data());
  }
  state.SetItemsProcessed(kEnvs * state.iterations());
}
BENCHMARK(bm_encoder_step)->Unit(benchmark::kMicrosecond)->UseRealTime();

void bm_reencode_running(benchmark::State& state) {
  vae::VariBad<float> model(treasure_config(), kEnvs, kH, 1);
  hyperx::Rng rng(3);
  // 16 running trajectories of 60 steps each (the buffer pads them to H = 100).
  for (Index t = 0; t < 60; ++t) {
    Mat s(4, kEnvs), a(2, kEnvs), r(1, kEnvs), task = Mat::Zero(2, kEnvs);
    for (Index i = 0; i < s.size(); ++i) s(i) = float(rng.uniform(-1, 1));
    for (Index i = 0; i < a.size(); ++i) a(i) = float(rng.uniform(-1, 1));
    for (Index i = 0; i < r.size(); ++i) r(i) = float(rng.uniform(-1, 1));
    model.buffer().insert(s, a, r, s, hyperx::RowVector<double>::Zero(kEnvs), task);
  }
  vae::Belief<float> b;
  Mat h;
  for (auto _ : state) {
    model.encode_running(b, h);
    benchmark::DoNotOptimize(b.mean.data());
  }
  state.SetItemsProcessed(kEnvs * kH * state.iterations());
}
BENCHMARK(bm_reencode_running)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

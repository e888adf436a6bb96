// The HyperX hyper-state novelty bonus (RND with a random prior) at the Treasure Mountain
// preset: hyper-states of state 4 and belief 50 (mean and logvar of a latent of 25); prior
// and predictor [256, 256], output 128, prior embeddings 64, one (prior, predictor) pair.
//
//   bm_bonus/rollout_2400             RndEnsemble::bonus on one rollout batch of 2400
//                                     hyper-states (16 environments x 150 steps): prior and
//                                     predictor forward, e and eq. (8);
//   bm_bonus/rollout_2400_with_stats  the same after update_normalisation on the batch, as
//                                     Novelty::reward does with every rollout (the reference
//                                     updates its input statistics even when rpf_norm_inputs
//                                     is off, as in this preset);
//   bm_update/batch_121               RndEnsemble::update on 121 hyper-states (11
//                                     trajectories x 11 steps, the reference's draw for
//                                     rpf_batch_size 128): prior forward, predictor forward
//                                     and backward, one Adam step.
//
// Items are hyper-states. "GFLOP" counts the GEMM work (2 flops per multiply-add) of the
// forward passes (and, for update, the predictor's backward: weight gradients of every layer
// and input gradients of all but the first).
//
// Built by hand (benchmarks/CMakeLists.txt does not list it), from the repository root:
//   g++ -std=c++20 -O3 -march=native -Wall -Wextra -Wpedantic -Wno-maybe-uninitialized
//       -Wno-uninitialized -I include -isystem /usr/include/eigen3 benchmarks/bonus.cpp
//       -lbenchmark -lpthread -o /tmp/bonus_bench
// and compared with tools/bench_torch_bonus.py (the same shapes in PyTorch).
#include <benchmark/benchmark.h>

#include <cstdint>
#include <vector>

#include "hyperx/bonus/rnd.hpp"

namespace {

using hyperx::Index;
using Mat = hyperx::Matrix<float>;
namespace bonus = hyperx::bonus;

constexpr Index kState = 4, kLatent = 25, kBelief = 2 * kLatent;
constexpr Index kRollout = 16 * 150;  // num_processes x policy_num_steps
constexpr Index kUpdate = 11 * 11;    // floor(sqrt(128)) steps from 128 / 11 trajectories

bonus::BonusConfig treasure_config() {
  return bonus::BonusConfig{};  // defaults: the seed's Treasure Mountain column
}

/// Hyper-states: states uniform in [-1, 1], belief means N(0, 1)-like, logvars around -2.
bonus::InputParts<float> hyper_states(Index n, hyperx::Rng& rng) {
  Mat s(kState, n), b(kBelief, n);
  for (Index i = 0; i < s.size(); ++i) s(i) = float(rng.uniform(-1, 1));
  for (Index j = 0; j < n; ++j)
    for (Index r = 0; r < kBelief; ++r)
      b(r, j) = r < kLatent ? float(rng.uniform(-1.5, 1.5)) : float(rng.uniform(-3, -1));
  return {s, b};
}

/// 2 x multiply-adds of an MLP forward pass on `in` inputs.
double forward_flops(Index in, const std::vector<Index>& hidden, Index out) {
  double f = 0;
  Index prev = in;
  for (Index w : hidden) {
    f += 2.0 * double(prev) * double(w);
    prev = w;
  }
  return f + 2.0 * double(prev) * double(out);
}

double prior_flops(const bonus::BonusConfig& c) {
  const double embed = 2.0 * double(kState + kBelief) * double(c.rpf_embedding_dim);
  return embed + forward_flops(2 * c.rpf_embedding_dim, c.layers_rpf_prior, c.rpf_output_dim);
}

double predictor_flops(const bonus::BonusConfig& c) {
  return forward_flops(kState + kBelief, c.layers_rpf_predictor, c.rpf_output_dim);
}

void bm_bonus(benchmark::State& state, bool with_statistics) {
  const bonus::BonusConfig c = treasure_config();
  bonus::RndEnsemble<float> rnd(c, {kState, kBelief}, 1);
  hyperx::Rng rng(2);
  const bonus::InputParts<float> x = hyper_states(kRollout, rng);
  for (auto _ : state) {
    if (with_statistics) rnd.update_normalisation(x);
    const hyperx::RowVector<float> b = rnd.bonus(x);
    benchmark::DoNotOptimize(b.data());
  }
  state.SetItemsProcessed(kRollout * state.iterations());
  state.counters["GFLOP"] =
      benchmark::Counter((prior_flops(c) + predictor_flops(c)) * double(kRollout) * 1e-9,
                         benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK_CAPTURE(bm_bonus, rollout_2400, false)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_CAPTURE(bm_bonus, rollout_2400_with_stats, true)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void bm_update(benchmark::State& state) {
  const bonus::BonusConfig c = treasure_config();
  bonus::RndEnsemble<float> rnd(c, {kState, kBelief}, 1);
  hyperx::Rng rng(3);
  const bonus::InputParts<float> x = hyper_states(kUpdate, rng);
  for (auto _ : state) {
    const float loss = rnd.update(x);
    benchmark::DoNotOptimize(loss);
  }
  // Backward: weight gradients of every layer, input gradients of all but the first.
  const double first = 2.0 * double(kState + kBelief) * double(c.layers_rpf_predictor.front());
  const double predictor = predictor_flops(c);
  state.SetItemsProcessed(kUpdate * state.iterations());
  state.counters["GFLOP"] =
      benchmark::Counter((prior_flops(c) + 3 * predictor - first) * double(kUpdate) * 1e-9,
                         benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(bm_update)->Name("bm_update/batch_121")->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();

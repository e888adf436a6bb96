// Kernel benchmarks at the Treasure Mountain preset shapes, in float: 16 environments, GRU
// hidden 128 and input 64, T = 100 steps, 15 trajectories per VAE batch.
//
// Every benchmark reports items/s and, where the work is GEMMs, a "GFLOP" rate counter that
// counts 2 m n k per product. Times are wall-clock (UseRealTime) so they compare directly with
// tools/bench_torch.py. The tool names (BM_Gemm/decoder_grid_64x105x151500, ...) are matched
// by tools/compare_benchmarks.py; keep them in step with tools/bench_torch.py.
#include <cstdint>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <Eigen/Core>

#include "hyperx/core/rng.hpp"
#include "hyperx/core/types.hpp"
#include "hyperx/nn/activation.hpp"
#include "hyperx/nn/gemm.hpp"
#include "hyperx/nn/gru.hpp"
#include "hyperx/nn/mlp.hpp"
#include "hyperx/nn/parameter_arena.hpp"
#include "hyperx/optim/adam.hpp"

namespace {

using hyperx::Index;
using Mat = hyperx::Matrix<float>;
using Vec = hyperx::Vector<float>;

// Treasure Mountain preset.
constexpr Index kEnvs = 16;
constexpr Index kGruInput = 64;
constexpr Index kGruHidden = 128;
constexpr Index kSteps = 100;
constexpr Index kVaeBatch = 15;
// One PPO minibatch of the policy MLP, and the Adam benchmark's parameter count.
constexpr Index kPpoMinibatch = 300;
const std::vector<Index> kPolicyWidths = {54, 128, 128, 128};
constexpr Index kAdamParams = 200000;

/// items/s and, when flops > 0, the GEMM rate in GFLOP/s (the counter divides by the time).
void report(benchmark::State& state, double items_per_iter, double flops_per_iter) {
  state.SetItemsProcessed(static_cast<std::int64_t>(items_per_iter) * state.iterations());
  if (flops_per_iter > 0)
    state.counters["GFLOP"] =
        benchmark::Counter(flops_per_iter * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
}

double gemm_flops(Index m, Index k, Index n) { return 2.0 * double(m) * double(k) * double(n); }

// C = A B with C m x n, the product every layer uses (noalias: no temporary).
void bm_gemm(benchmark::State& state, Index m, Index k, Index n) {
  const Mat a = Mat::Random(m, k), b = Mat::Random(k, n);
  Mat c(m, n);
  for (auto _ : state) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  report(state, double(n), gemm_flops(m, k, n));
}

// The same through nn::gemm (a register kernel on a CPU with AVX2 and FMA or AVX-512, else
// Eigen's product with kept buffers), in the three forms of a layer: Y = W X, dW = dY X^T
// (transposed right operand, the depth is the batch) and dX = W^T dY (transposed left operand);
// and dW += dY X^T (nn::gemm_add), as the backward passes accumulate their weight gradients.
enum class Form { forward, weight_grad, input_grad, weight_grad_add };

void bm_nn_gemm(benchmark::State& state, Form form, Index m, Index k, Index n) {
  const Mat w = Mat::Random(m, k), x = Mat::Random(k, n), dy = Mat::Random(m, n);
  Mat out;
  if (form == Form::weight_grad_add) out = Mat::Zero(m, k);
  for (auto _ : state) {
    if (form == Form::forward)
      hyperx::nn::gemm(out, w, x);
    else if (form == Form::weight_grad)
      hyperx::nn::gemm(out, dy, x.transpose());
    else if (form == Form::weight_grad_add)
      hyperx::nn::gemm_add(out, dy, x.transpose());
    else
      hyperx::nn::gemm(out, w.transpose(), dy);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  report(state, double(n), gemm_flops(m, k, n));
}

// Both GEMMs of a GRU step (input projection and recurrent product) for T x B columns.
double gru_forward_flops(Index steps, Index batch) {
  return gemm_flops(3 * kGruHidden, kGruInput, steps * batch) +
         gemm_flops(3 * kGruHidden, kGruHidden, steps * batch);
}

// Reset masks as the VAE batch has them; the multiply runs every step whatever the pattern.
hyperx::RowVector<float> reset_masks(Index steps, Index batch) {
  hyperx::RowVector<float> masks = hyperx::RowVector<float>::Ones(steps * batch);
  for (Index t = 0; t < steps; t += 25) masks.segment(t * batch, batch).setZero();
  return masks;
}

void bm_gru_forward(benchmark::State& state) {
  hyperx::nn::ParameterArena<float> arena;
  hyperx::Rng rng(1);
  const hyperx::nn::Gru<float> gru(arena, "gru", kGruInput, kGruHidden, rng);
  const Mat x = Mat::Random(kGruInput, kSteps * kVaeBatch);
  const Mat h0 = Mat::Zero(kGruHidden, kVaeBatch);
  const auto masks = reset_masks(kSteps, kVaeBatch);
  Mat hs;
  hyperx::nn::GruCache<float> cache;
  for (auto _ : state) {
    gru.forward(x, h0, masks, hs, cache);
    benchmark::DoNotOptimize(hs.data());
    benchmark::ClobberMemory();
  }
  report(state, double(kSteps * kVaeBatch), gru_forward_flops(kSteps, kVaeBatch));
}

// BPTT with dL/dx (the encoder's input comes from trained embeddings), parameter gradients
// accumulating across iterations as they do over minibatches.
void bm_gru_backward(benchmark::State& state) {
  hyperx::nn::ParameterArena<float> arena;
  hyperx::Rng rng(1);
  hyperx::nn::Gru<float> gru(arena, "gru", kGruInput, kGruHidden, rng);
  const Mat x = Mat::Random(kGruInput, kSteps * kVaeBatch);
  const Mat h0 = Mat::Zero(kGruHidden, kVaeBatch);
  const auto masks = reset_masks(kSteps, kVaeBatch);
  Mat hs, dx;
  hyperx::nn::GruCache<float> cache;
  gru.forward(x, h0, masks, hs, cache);  // backward only reads the cache, so reuse it
  const Mat dhs = Mat::Random(kGruHidden, kSteps * kVaeBatch);
  for (auto _ : state) {
    gru.backward(dhs, cache, &dx, nullptr);
    benchmark::DoNotOptimize(dx.data());
    benchmark::ClobberMemory();
  }
  // dW_ih, dW_hh, W_hh^T dgh per step and dx: twice the forward's GEMM work.
  report(state, double(kSteps * kVaeBatch), 2.0 * gru_forward_flops(kSteps, kVaeBatch));
}

// One acting step for all environments.
void bm_gru_step(benchmark::State& state) {
  hyperx::nn::ParameterArena<float> arena;
  hyperx::Rng rng(1);
  const hyperx::nn::Gru<float> gru(arena, "gru", kGruInput, kGruHidden, rng);
  const Mat x = Mat::Random(kGruInput, kEnvs);
  Mat h = Mat::Zero(kGruHidden, kEnvs);
  for (auto _ : state) {
    gru.step(x, h);
    benchmark::DoNotOptimize(h.data());
    benchmark::ClobberMemory();
  }
  report(state, double(kEnvs), gru_forward_flops(1, kEnvs));
}

// Forward + backward of the policy trunk for one PPO minibatch. No dL/dx: the policy input
// is the (detached) state and latent.
void bm_mlp(benchmark::State& state) {
  hyperx::nn::ParameterArena<float> arena;
  hyperx::Rng rng(1);
  hyperx::nn::Mlp<float> mlp(arena, "policy", kPolicyWidths, hyperx::nn::Activation::Tanh, rng,
                             hyperx::nn::Activation::Tanh);
  const Mat x = Mat::Random(kPolicyWidths.front(), kPpoMinibatch);
  const Mat dy = Mat::Random(kPolicyWidths.back(), kPpoMinibatch);
  hyperx::nn::MlpCache<float> cache;
  for (auto _ : state) {
    benchmark::DoNotOptimize(mlp.forward(x, cache).data());
    mlp.backward(dy, cache, nullptr);
    benchmark::ClobberMemory();
  }
  double flops = 0;
  for (std::size_t l = 0; l + 1 < kPolicyWidths.size(); ++l) {
    const double layer = gemm_flops(kPolicyWidths[l + 1], kPolicyWidths[l], kPpoMinibatch);
    flops += 2 * layer;         // forward W x and dW += dy x^T
    if (l > 0) flops += layer;  // W^T dy, not needed below the first layer
  }
  report(state, double(kPpoMinibatch), flops);
}

void bm_adam(benchmark::State& state) {
  Vec values = Vec::Random(kAdamParams);
  const Vec grads = Vec::Random(kAdamParams) * 1e-2f;
  hyperx::optim::Adam<float> adam(kAdamParams);
  for (auto _ : state) {
    adam.step(values, grads);
    benchmark::DoNotOptimize(values.data());
    benchmark::ClobberMemory();
  }
  // Element-wise, no GEMM: report parameters/s and the memory stream instead of GFLOP/s
  // (reads values, grads, m, v; writes values, m, v).
  report(state, double(kAdamParams), 0);
  state.SetBytesProcessed(state.iterations() * kAdamParams * 7 *
                          static_cast<std::int64_t>(sizeof(float)));
}

void register_all() {
  struct Shape {
    const char* what;
    Index m, k, n;
  };
  // The reward decoder's two layers over the full ELBO grid (15 trajectories x 101 latents x
  // 100 targets) and over one trajectory's shard of it, the GRU input projection of a VAE batch
  // and one recurrent step.
  const Shape shapes[] = {{"decoder_grid", 64, 105, 151500},
                          {"decoder_grid", 32, 64, 151500},
                          {"grid_shard", 32, 64, 10100},
                          {"gru_input_proj", 3 * kGruHidden, kGruInput, kSteps * kVaeBatch},
                          {"gru_recurrent_step", 3 * kGruHidden, kGruHidden, kEnvs}};
  for (const Shape& s : shapes) {
    const std::string name = std::string("BM_Gemm/") + s.what + "_" + std::to_string(s.m) + "x" +
                             std::to_string(s.k) + "x" + std::to_string(s.n);
    benchmark::RegisterBenchmark(name.c_str(), bm_gemm, s.m, s.k, s.n)
        ->UseRealTime()
        ->Unit(benchmark::kMicrosecond);
  }
  // nn::gemm at the same shapes, and the backward products of the decoder grid's second layer
  // [64 -> 32] over one trajectory's shard (101 latents x 100 targets = 10,100 pairs).
  // HYPERX_REGISTER_KERNEL=none|avx2|avx512 picks the kernel (default: the widest there is).
  namespace rk = hyperx::nn::register_kernel;
  benchmark::AddCustomContext(
      "nn_gemm", rk::available() ? std::string("register kernel (") + rk::name(rk::chosen()) + ")"
                                 : "Eigen's blocked product, kept buffers");
  for (const Shape& s : shapes) {
    const std::string name = std::string("BM_NnGemm/") + s.what + "_" + std::to_string(s.m) + "x" +
                             std::to_string(s.k) + "x" + std::to_string(s.n);
    benchmark::RegisterBenchmark(name.c_str(), bm_nn_gemm, Form::forward, s.m, s.k, s.n)
        ->UseRealTime()
        ->Unit(benchmark::kMicrosecond);
  }
  for (const auto& [what, form] :
       {std::pair{"weight_grad", Form::weight_grad}, std::pair{"input_grad", Form::input_grad}}) {
    const std::string name = std::string("BM_NnGemm/grid_shard_") + what + "_32x64x10100";
    benchmark::RegisterBenchmark(name.c_str(), bm_nn_gemm, form, Index(32), Index(64), Index(10100))
        ->UseRealTime()
        ->Unit(benchmark::kMicrosecond);
  }
  // The accumulated weight gradients: the decoder layer's over its shard, and the GRU's two
  // over a VAE batch (the gate gradients, 3 x 128 rows, against the inputs and the previous
  // hidden states over 100 steps x 15 trajectories).
  const Shape accumulated[] = {{"grid_shard", 32, 64, 10100},
                               {"gru_input", 3 * kGruHidden, kGruInput, kSteps * kVaeBatch},
                               {"gru_recurrent", 3 * kGruHidden, kGruHidden, kSteps * kVaeBatch}};
  for (const Shape& s : accumulated) {
    const std::string name = std::string("BM_NnGemm/") + s.what + "_weight_grad_add_" +
                             std::to_string(s.m) + "x" + std::to_string(s.k) + "x" +
                             std::to_string(s.n);
    benchmark::RegisterBenchmark(name.c_str(), bm_nn_gemm, Form::weight_grad_add, s.m, s.k, s.n)
        ->UseRealTime()
        ->Unit(benchmark::kMicrosecond);
  }
  benchmark::RegisterBenchmark("BM_GruForward/I64_H128_T100_B15_masks", bm_gru_forward)
      ->UseRealTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BM_GruBackward/I64_H128_T100_B15_masks", bm_gru_backward)
      ->UseRealTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BM_GruStep/I64_H128_B16", bm_gru_step)
      ->UseRealTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BM_MlpForwardBackward/54x128x128x128_tanh_N300", bm_mlp)
      ->UseRealTime()
      ->Unit(benchmark::kMicrosecond);
  benchmark::RegisterBenchmark("BM_AdamStep/200000_params", bm_adam)
      ->UseRealTime()
      ->Unit(benchmark::kMicrosecond);
}

}  // namespace

int main(int argc, char** argv) {
  // Recorded in the JSON context so every result says how Eigen was built.
  benchmark::AddCustomContext("eigen_version", std::to_string(EIGEN_WORLD_VERSION) + "." +
                                                   std::to_string(EIGEN_MAJOR_VERSION) + "." +
                                                   std::to_string(EIGEN_MINOR_VERSION));
  benchmark::AddCustomContext("eigen_simd", Eigen::SimdInstructionSetsInUse());
  benchmark::AddCustomContext("eigen_threads", std::to_string(Eigen::nbThreads()));
  benchmark::AddCustomContext("compiler", __VERSION__);
#ifdef EIGEN_USE_BLAS
  benchmark::AddCustomContext("eigen_products", "external BLAS (EIGEN_USE_BLAS)");
#else
  benchmark::AddCustomContext("eigen_products", "Eigen's own GEMM");
#endif
  register_all();
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

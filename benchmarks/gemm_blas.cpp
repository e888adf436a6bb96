// Eigen's GEMM against OpenBLAS sgemm (through cblas) at the four kernel-benchmark shapes, in
// one process so both see the same machine state. OpenBLAS runs at 1 and 2 threads; Eigen is
// single-threaded here (built without OpenMP). Decides whether hyperx should depend on an
// external BLAS (docs/performance.md).
#include <cblas.h>

#include <string>

#include <benchmark/benchmark.h>
#include <Eigen/Core>

#include "hyperx/core/types.hpp"

namespace {

using hyperx::Index;
using Mat = hyperx::Matrix<float>;

void report(benchmark::State& state, Index m, Index k, Index n) {
  state.SetItemsProcessed(static_cast<std::int64_t>(n) * state.iterations());
  state.counters["GFLOP"] = benchmark::Counter(2e-9 * double(m) * double(k) * double(n),
                                               benchmark::Counter::kIsIterationInvariantRate);
}

void bm_eigen(benchmark::State& state, Index m, Index k, Index n) {
  const Mat a = Mat::Random(m, k), b = Mat::Random(k, n);
  Mat c(m, n);
  for (auto _ : state) {
    c.noalias() = a * b;
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  report(state, m, k, n);
}

// The same column-major C = A B as Eigen's, with OpenBLAS limited to `threads` threads.
void bm_openblas(benchmark::State& state, Index m, Index k, Index n, int threads) {
  openblas_set_num_threads(threads);
  const Mat a = Mat::Random(m, k), b = Mat::Random(k, n);
  Mat c(m, n);
  const auto bi = [](Index v) { return static_cast<blasint>(v); };
  for (auto _ : state) {
    cblas_sgemm(CblasColMajor, CblasNoTrans, CblasNoTrans, bi(m), bi(n), bi(k), 1.0f, a.data(),
                bi(m), b.data(), bi(k), 0.0f, c.data(), bi(m));
    benchmark::DoNotOptimize(c.data());
    benchmark::ClobberMemory();
  }
  report(state, m, k, n);
}

}  // namespace

int main(int argc, char** argv) {
  benchmark::AddCustomContext("eigen_simd", Eigen::SimdInstructionSetsInUse());
  benchmark::AddCustomContext("eigen_threads", std::to_string(Eigen::nbThreads()));
  benchmark::AddCustomContext("openblas_config", openblas_get_config());
  benchmark::AddCustomContext("openblas_core", openblas_get_corename());
  struct Shape {
    const char* what;
    Index m, k, n;
  };
  const Shape shapes[] = {{"decoder_grid", 64, 105, 151500},
                          {"decoder_grid", 32, 64, 151500},
                          {"gru_input_proj", 384, 64, 1500},
                          {"gru_recurrent_step", 384, 128, 16}};
  // Interleaved per shape, so a burst of load from elsewhere hits all three alike.
  for (const Shape& s : shapes) {
    const std::string shape = std::string(s.what) + "_" + std::to_string(s.m) + "x" +
                              std::to_string(s.k) + "x" + std::to_string(s.n);
    benchmark::RegisterBenchmark(("BM_Gemm/" + shape).c_str(), bm_eigen, s.m, s.k, s.n)
        ->UseRealTime()
        ->Unit(benchmark::kMicrosecond);
    for (int threads : {1, 2})
      benchmark::RegisterBenchmark(
          ("BM_GemmOpenBLAS_" + std::to_string(threads) + "thread/" + shape).c_str(), bm_openblas,
          s.m, s.k, s.n, threads)
          ->UseRealTime()
          ->Unit(benchmark::kMicrosecond);
  }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}

// A register-tiled single-precision product for x86-64 CPUs with AVX-512: C (+)= A B with both
// operands read where they lie, never packed.
//
// The products of a training iteration are thin: a decoder grid's layers are 32 or 64 rows by
// thousands of columns, a rollout step's are hundreds of rows by 16 columns. A blocked GEMM
// (Eigen's) copies panels of both operands into packed buffers before its kernel runs; at
// these shapes the copies cost as much as the arithmetic. Here a tile of C, 32 rows by up to 12
// columns, lives in 24 of the 32 vector registers for the whole depth: each step p loads A's
// column p (two vectors, contiguous in a column-major A) and broadcasts B(p, j) for the tile's
// columns, one fused multiply-add per register:
//
//   C(i, j) = sum_{p = 0}^{k-1} A(i, p) B(p, j),   accumulated in the order p = 0, 1, ..., k-1
//
// starting from zero, with one rounding per step (the FMA). Every entry of C is that one chain
// whatever the shapes, the tiles or the thread: a column of C has the same bits in a product of
// 1 column or of 10,000, and a block of rows or columns the same bits as the whole product.
// The network code relies on this (a rollout's batch of 16 columns against an evaluation's one;
// a shard of sequences against the batch). gemm_add adds the chain to C at the end:
// C(i, j) + sum_p (...), one more rounding.
//
// The kernel is compiled for AVX-512 with a function attribute and chosen at run time, so a
// portable build (no -march) uses it on a CPU that has AVX-512 and Eigen's product elsewhere.
// nn::gemm (gemm.hpp) gives it every float product of stored operands into a column-major
// destination; what it leaves to Eigen (expressions, a row-major destination such as the
// critic's RowVector of values) does not have this property.
#pragma once

#include <cstdint>

#include "hyperx/core/types.hpp"

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__) && \
    !defined(HYPERX_NO_REGISTER_KERNEL)
#define HYPERX_REGISTER_KERNEL 1
#include <immintrin.h>
#else
#define HYPERX_REGISTER_KERNEL 0
#endif

namespace hyperx::nn::register_kernel {

/// An operand of k x n (or m x k) entries: entry (r, c) at data[r * row_stride + c * col_stride].
/// Column-major storage has row_stride 1; the transpose of a column-major matrix has col_stride 1.
struct View {
  const float* data;
  Index row_stride, col_stride;
};

#if HYPERX_REGISTER_KERNEL

/// Whether this CPU runs the kernel (checked once).
inline bool available() {
  static const bool yes = __builtin_cpu_supports("avx512f") != 0;
  return yes;
}

namespace detail {

#define HYPERX_AVX512 __attribute__((target("avx512f")))

/// One tile: V (1 or 2) vectors of 16 rows, the last one masked by `last`, by NR columns of C.
/// a points at A(i0, 0) (column-major, stride lda); b at B(0, j0); c at C(i0, j0). The
/// accumulators are named arrays, unrolled, so that they stay in registers.
template <int V, int NR, bool Accumulate>
HYPERX_AVX512 inline void tile(const float* a, Index lda, View b, float* c, Index ldc, Index k,
                               __mmask16 last) {
  static_assert(V == 1 || V == 2);
  __m512 c0[NR], c1[NR];
#pragma GCC unroll 16
  for (int j = 0; j < NR; ++j) c0[j] = c1[j] = _mm512_setzero_ps();
  const float* bp = b.data;
  const Index bs = b.col_stride;
  for (Index p = 0; p < k; ++p, a += lda, bp += b.row_stride) {
    if constexpr (V == 2) {
      const __m512 a0 = _mm512_loadu_ps(a), a1 = _mm512_maskz_loadu_ps(last, a + 16);
#pragma GCC unroll 16
      for (int j = 0; j < NR; ++j) {
        const __m512 x = _mm512_set1_ps(bp[j * bs]);
        c0[j] = _mm512_fmadd_ps(a0, x, c0[j]);
        c1[j] = _mm512_fmadd_ps(a1, x, c1[j]);
      }
    } else {
      const __m512 a0 = _mm512_maskz_loadu_ps(last, a);
#pragma GCC unroll 16
      for (int j = 0; j < NR; ++j) c0[j] = _mm512_fmadd_ps(a0, _mm512_set1_ps(bp[j * bs]), c0[j]);
    }
  }
#pragma GCC unroll 16
  for (int j = 0; j < NR; ++j) {
    float* cj = c + j * ldc;
    if constexpr (V == 2) {
      __m512 o0 = c0[j], o1 = c1[j];
      if constexpr (Accumulate) {
        o0 = _mm512_add_ps(_mm512_loadu_ps(cj), o0);
        o1 = _mm512_add_ps(_mm512_maskz_loadu_ps(last, cj + 16), o1);
      }
      _mm512_storeu_ps(cj, o0);
      _mm512_mask_storeu_ps(cj + 16, last, o1);
    } else {
      __m512 o0 = c0[j];
      if constexpr (Accumulate) o0 = _mm512_add_ps(_mm512_maskz_loadu_ps(last, cj), o0);
      _mm512_mask_storeu_ps(cj, last, o0);
    }
  }
}

/// The mask of the first `rows` (1 to 16) lanes of a vector.
inline __mmask16 rows_mask(Index rows) { return __mmask16(0xFFFFu >> (16 - rows)); }

/// The tiles of NR columns j0, j0 + NR, ... below n_end, over every block of 32 rows.
template <int NR, bool Accumulate>
HYPERX_AVX512 inline Index column_tiles(Index m, Index j0, Index n_end, Index k, const float* a,
                                        Index lda, View b, float* c, Index ldc) {
  for (; j0 + NR <= n_end; j0 += NR) {
    const View bj{b.data + j0 * b.col_stride, b.row_stride, b.col_stride};
    float* cj = c + j0 * ldc;
    Index i = 0;
    for (; i + 32 <= m; i += 32)
      tile<2, NR, Accumulate>(a + i, lda, bj, cj + i, ldc, k, rows_mask(16));
    const Index rest = m - i;
    if (rest > 16)
      tile<2, NR, Accumulate>(a + i, lda, bj, cj + i, ldc, k, rows_mask(rest - 16));
    else if (rest > 0)
      tile<1, NR, Accumulate>(a + i, lda, bj, cj + i, ldc, k, rows_mask(rest));
  }
  return j0;
}

template <bool Accumulate>
HYPERX_AVX512 void product(Index m, Index n, Index k, const float* a, Index lda, View b, float* c,
                           Index ldc) {
  Index j = column_tiles<12, Accumulate>(m, 0, n, k, a, lda, b, c, ldc);
  j = column_tiles<8, Accumulate>(m, j, n, k, a, lda, b, c, ldc);
  j = column_tiles<4, Accumulate>(m, j, n, k, a, lda, b, c, ldc);
  column_tiles<1, Accumulate>(m, j, n, k, a, lda, b, c, ldc);
}

#undef HYPERX_AVX512

}  // namespace detail

/// C = A B (accumulate = false) or C += A B (true): A is m x k column-major (leading dimension
/// lda), B a k x n View, C m x n column-major (ldc). Only where available().
inline void product(Index m, Index n, Index k, const float* a, Index lda, View b, float* c,
                    Index ldc, bool accumulate) {
  if (accumulate)
    detail::product<true>(m, n, k, a, lda, b, c, ldc);
  else
    detail::product<false>(m, n, k, a, lda, b, c, ldc);
}

#else

inline bool available() { return false; }
inline void product(Index, Index, Index, const float*, Index, View, float*, Index, bool) {}

#endif

}  // namespace hyperx::nn::register_kernel

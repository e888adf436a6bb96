// A register-tiled single-precision product for x86-64 CPUs with AVX-512 or with AVX2 and FMA:
// C (+)= A B with both operands read where they lie, never packed.
//
// The products of a training iteration are thin: a decoder grid's layers are 32 or 64 rows by
// thousands of columns, a rollout step's are hundreds of rows by 16 columns. A blocked GEMM
// (Eigen's) copies panels of both operands into packed buffers before its kernel runs; at
// these shapes the copies cost as much as the arithmetic. Here a tile of C lives in vector
// registers for the whole depth: with AVX-512, 32 rows by up to 12 columns in 24 of the 32
// registers; with AVX2, 16 rows by up to 6 columns in 12 of the 16 (a deep product, such as a
// weight gradient over a batch, goes through its depth in blocks that stay in the L2 cache, each
// tile storing its partial sums and resuming from them). Each step p loads A's column p (two
// vectors, contiguous in a column-major A) and broadcasts B(p, j) for the tile's columns, one
// fused multiply-add per register:
//
//   C(i, j) = sum_{p = 0}^{k-1} A(i, p) B(p, j),   accumulated in the order p = 0, 1, ..., k-1
//
// starting from zero, with one rounding per step (the FMA). Every entry of C is that one chain
// whatever the shapes, the tiles, the thread or the instruction set: a column of C has the same
// bits in a product of 1 column or of 10,000, a block of rows or columns the same bits as the
// whole product, and the AVX2 kernel the same bits as the AVX-512 one. The network code relies
// on this (a rollout's batch of 16 columns against an evaluation's one; a shard of sequences
// against the batch). gemm_add adds the chain to C at the end: C(i, j) + sum_p (...), one more
// rounding.
//
// Both kernels are compiled with function attributes and one is chosen at run time (the widest
// the CPU has, or the one HYPERX_REGISTER_KERNEL names), so a portable build (no -march) uses
// them too and Eigen's product runs only where neither is there. nn::gemm (gemm.hpp) gives the
// chosen kernel every float product of stored operands into a column-major destination; what
// it leaves to Eigen (expressions, a row-major destination such as the critic's RowVector of
// values) does not have this property.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"

#if (defined(__GNUC__) || defined(__clang__)) && defined(__x86_64__) && \
    !defined(HYPERX_NO_REGISTER_KERNEL)
#define HYPERX_HAS_REGISTER_KERNEL 1
#include <immintrin.h>
#else
#define HYPERX_HAS_REGISTER_KERNEL 0
#endif

namespace hyperx::nn::register_kernel {

/// An operand of k x n (or m x k) entries: entry (r, c) at data[r * row_stride + c * col_stride].
/// Column-major storage has row_stride 1; the transpose of a column-major matrix has col_stride 1.
struct View {
  const float* data;
  Index row_stride, col_stride;
};

#if HYPERX_HAS_REGISTER_KERNEL

namespace detail::avx512 {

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

}  // namespace detail::avx512

namespace detail::avx2 {

#define HYPERX_AVX2 __attribute__((target("avx2,fma")))

/// The lanes of a vector of 8 rows that hold rows: the first `rows` (1 to 8).
HYPERX_AVX2 inline __m256i rows_mask(Index rows) {
  return _mm256_cmpgt_epi32(_mm256_set1_epi32(int(rows)),
                            _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
}

/// A vector of 8 rows at x: all of them (Full) or those of the mask `last`, the others zero.
template <bool Full>
HYPERX_AVX2 inline __m256 load(const float* x, __m256i last) {
  if constexpr (Full)
    return _mm256_loadu_ps(x);
  else
    return _mm256_maskload_ps(x, last);
}

/// Writes v's rows to x: all 8 (Full) or those of the mask `last`, leaving the others.
template <bool Full>
HYPERX_AVX2 inline void store(float* x, __m256i last, __m256 v) {
  if constexpr (Full)
    _mm256_storeu_ps(x, v);
  else
    _mm256_maskstore_ps(x, last, v);
}

/// What a tile does with C: set it to the chain, add the chain to it (gemm_add), or resume the
/// chain from the partial sums it holds (the next block of a deep product's depth).
enum class Mode { set, add, resume };

/// One tile: V (1 or 2) vectors of 8 rows by NR columns of C. The last vector holds the rows
/// of `last` (rows_mask); Full says it holds all 8 and needs no mask. Pointers as in the
/// AVX-512 tile. At NR = 6 the 12 accumulators, A's two vectors and the broadcast take 15
/// registers, the mask of a masked tile the 16th.
template <int V, int NR, Mode M, bool Full>
HYPERX_AVX2 inline void tile(const float* a, Index lda, View b, float* c, Index ldc, Index k,
                             __m256i last) {
  static_assert(V == 1 || V == 2);
  __m256 c0[NR], c1[NR];
#pragma GCC unroll 8
  for (int j = 0; j < NR; ++j) {
    if constexpr (M == Mode::resume) {
      // A register holds a float exactly, so the chain goes on as if it had never left it.
      c0[j] = V == 2 ? _mm256_loadu_ps(c + j * ldc) : load<Full>(c + j * ldc, last);
      if constexpr (V == 2) c1[j] = load<Full>(c + j * ldc + 8, last);
    } else {
      c0[j] = c1[j] = _mm256_setzero_ps();
    }
  }
  const float* bp = b.data;
  const Index bs = b.col_stride;
  for (Index p = 0; p < k; ++p, a += lda, bp += b.row_stride) {
    if constexpr (V == 2) {
      const __m256 a0 = _mm256_loadu_ps(a), a1 = load<Full>(a + 8, last);
#pragma GCC unroll 8
      for (int j = 0; j < NR; ++j) {
        const __m256 x = _mm256_broadcast_ss(bp + j * bs);
        c0[j] = _mm256_fmadd_ps(a0, x, c0[j]);
        c1[j] = _mm256_fmadd_ps(a1, x, c1[j]);
      }
    } else {
      const __m256 a0 = load<Full>(a, last);
#pragma GCC unroll 8
      for (int j = 0; j < NR; ++j)
        c0[j] = _mm256_fmadd_ps(a0, _mm256_broadcast_ss(bp + j * bs), c0[j]);
    }
  }
#pragma GCC unroll 8
  for (int j = 0; j < NR; ++j) {
    float* cj = c + j * ldc;
    if constexpr (V == 2) {
      __m256 o0 = c0[j], o1 = c1[j];
      if constexpr (M == Mode::add) {
        o0 = _mm256_add_ps(_mm256_loadu_ps(cj), o0);
        o1 = _mm256_add_ps(load<Full>(cj + 8, last), o1);
      }
      _mm256_storeu_ps(cj, o0);
      store<Full>(cj + 8, last, o1);
    } else {
      __m256 o0 = c0[j];
      if constexpr (M == Mode::add) o0 = _mm256_add_ps(load<Full>(cj, last), o0);
      store<Full>(cj, last, o0);
    }
  }
}

/// The tiles of NR columns j0, j0 + NR, ... below n_end, over every block of 16 rows.
template <int NR, Mode M>
HYPERX_AVX2 inline Index column_tiles(Index m, Index j0, Index n_end, Index k, const float* a,
                                      Index lda, View b, float* c, Index ldc) {
  for (; j0 + NR <= n_end; j0 += NR) {
    const View bj{b.data + j0 * b.col_stride, b.row_stride, b.col_stride};
    float* cj = c + j0 * ldc;
    Index i = 0;
    for (; i + 16 <= m; i += 16) tile<2, NR, M, true>(a + i, lda, bj, cj + i, ldc, k, rows_mask(8));
    const Index rest = m - i;
    if (rest > 8)
      tile<2, NR, M, false>(a + i, lda, bj, cj + i, ldc, k, rows_mask(rest - 8));
    else if (rest > 0)
      tile<1, NR, M, false>(a + i, lda, bj, cj + i, ldc, k, rows_mask(rest));
  }
  return j0;
}

/// Every tile of C over the depth k.
template <Mode M>
HYPERX_AVX2 void tiles(Index m, Index n, Index k, const float* a, Index lda, View b, float* c,
                       Index ldc) {
  Index j = column_tiles<6, M>(m, 0, n, k, a, lda, b, c, ldc);
  j = column_tiles<4, M>(m, j, n, k, a, lda, b, c, ldc);
  j = column_tiles<2, M>(m, j, n, k, a, lda, b, c, ldc);
  column_tiles<1, M>(m, j, n, k, a, lda, b, c, ldc);
}

/// The depth of one block of a deep product: A's and B's share of it, (m + n) x block floats,
/// take 256 KB, which stays in a core's L2 cache while every tile reads it. (An empty C, m + n
/// = 0 included, has no tiles and takes any block.)
inline Index depth_block(Index m, Index n) {
  return std::max<Index>(128, (Index(1) << 16) / std::max<Index>(1, m + n));
}

/// Whether a product goes through its depth in blocks: when it is deeper than two.
inline bool in_blocks(Index m, Index n, Index k) { return k > 2 * depth_block(m, n); }

/// `scratch` (`scratch_floats` floats) holds the partial sums of a deep gemm_add (m x n, see
/// scratch_size()). With less, the product runs in one pass: the blocks only change its speed.
template <bool Accumulate>
HYPERX_AVX2 void product(Index m, Index n, Index k, const float* a, Index lda, View b, float* c,
                         Index ldc, float* scratch, Index scratch_floats) {
  const Index block = depth_block(m, n);
  if (!in_blocks(m, n, k) || (Accumulate && scratch_floats < m * n)) {
    tiles<Accumulate ? Mode::add : Mode::set>(m, n, k, a, lda, b, c, ldc);
    return;
  }
  // A deep product (a weight gradient, whose depth is the batch: 32 x 64 x 10,100 for a
  // decoder layer's shard) goes through its depth in blocks, each tile resuming its chain from
  // the partial sums, so that the tiles (22 of 16 x 6 there) read their operands from the cache
  // rather than from memory. The chains, and so the bits, are those of one pass.
  float* sums = c;
  Index ld = ldc;
  if constexpr (Accumulate) {
    sums = scratch;
    ld = m;
  }
  for (Index p = 0; p < k; p += block) {
    const Index depth = std::min(block, k - p);
    const View bp{b.data + p * b.row_stride, b.row_stride, b.col_stride};
    if (p == 0)
      tiles<Mode::set>(m, n, depth, a, lda, bp, sums, ld);
    else
      tiles<Mode::resume>(m, n, depth, a + p * lda, lda, bp, sums, ld);
  }
  // C + chain, as Mode::add rounds it.
  if constexpr (Accumulate)
    for (Index j = 0; j < n; ++j)
      for (Index i = 0; i < m; ++i) c[i + j * ldc] += sums[i + j * m];
}

#undef HYPERX_AVX2

}  // namespace detail::avx2

#endif  // HYPERX_HAS_REGISTER_KERNEL

/// The kernels: none (Eigen's product), AVX2 with FMA, AVX-512.
enum class Isa { none, avx2, avx512 };

/// Its name, as HYPERX_REGISTER_KERNEL and a run's config.json give it: "none", "avx2" or
/// "avx512".
inline const char* name(Isa isa) {
  switch (isa) {
    case Isa::avx2: return "avx2";
    case Isa::avx512: return "avx512";
    case Isa::none: break;
  }
  return "none";
}

/// Whether this build and CPU can run the kernel (none always can).
inline bool supported(Isa isa) {
#if HYPERX_HAS_REGISTER_KERNEL
  switch (isa) {
    case Isa::avx512: return __builtin_cpu_supports("avx512f") != 0;
    case Isa::avx2:
      return __builtin_cpu_supports("avx2") != 0 && __builtin_cpu_supports("fma") != 0;
    case Isa::none: break;
  }
#endif
  return isa == Isa::none;
}

/// The widest kernel this CPU runs.
inline Isa widest() {
  return supported(Isa::avx512) ? Isa::avx512 : supported(Isa::avx2) ? Isa::avx2 : Isa::none;
}

/// The kernel of a name ("none", "avx2", "avx512"); false where the name is no kernel's.
inline bool parse(std::string_view text, Isa& isa) {
  for (const Isa candidate : {Isa::none, Isa::avx2, Isa::avx512})
    if (text == name(candidate)) {
      isa = candidate;
      return true;
    }
  return false;
}

namespace detail {

/// The kernel HYPERX_REGISTER_KERNEL names (unset or empty: the widest), refused with a message
/// when the value is not a kernel's name or this CPU (or build) does not run that kernel.
inline Isa from_environment() {
  const char* value = std::getenv("HYPERX_REGISTER_KERNEL");
  if (value == nullptr || *value == 0) return widest();
  Isa isa = Isa::none;
  hyperx::detail::require(parse(value, isa), "HYPERX_REGISTER_KERNEL=", value,
                          ": expected none, avx2 or avx512 (or unset: the widest this CPU "
                          "runs, here ",
                          name(widest()), ")");
  hyperx::detail::require(supported(isa), "HYPERX_REGISTER_KERNEL=", value,
                          ": this CPU (or build) does not run that kernel (the widest it runs "
                          "is ",
                          name(widest()), ")");
  return isa;
}

inline std::atomic<Isa>& choice() {
  static std::atomic<Isa> isa{from_environment()};
  return isa;
}

}  // namespace detail

/// The kernel nn::gemm runs: HYPERX_REGISTER_KERNEL's, else the widest (the variable is read at
/// the first use of the choice: chosen(), available(), choose() or a product).
inline Isa chosen() { return detail::choice().load(std::memory_order_relaxed); }

/// Makes nn::gemm run `isa` from now on (tests and benchmarks compare the kernels with it). Not
/// to be called while another thread computes a product. Throws hyperx::Error, choosing
/// nothing, when this CPU (or build) does not run `isa`, or when it is the first use of the
/// choice and HYPERX_REGISTER_KERNEL holds a value chosen() refuses.
inline void choose(Isa isa) {
  hyperx::detail::require(supported(isa), "register_kernel::choose(", name(isa),
                          "): this CPU (or build) does not run that kernel (the widest it runs "
                          "is ",
                          name(widest()), ")");
  detail::choice().store(isa, std::memory_order_relaxed);
}

/// Whether nn::gemm runs a register kernel (rather than Eigen's product).
inline bool available() { return chosen() != Isa::none; }

/// The floats of scratch the chosen kernel needs for C (+)= A B of these sizes: the partial
/// sums of a gemm_add the AVX2 kernel takes in blocks (m x n), else none. The caller keeps the
/// storage (nn::gemm: in each thread's buffers), so the kernel allocates nothing.
inline Index scratch_size([[maybe_unused]] Index m, [[maybe_unused]] Index n,
                          [[maybe_unused]] Index k, [[maybe_unused]] bool accumulate) {
#if HYPERX_HAS_REGISTER_KERNEL
  if (chosen() == Isa::avx2 && accumulate && detail::avx2::in_blocks(m, n, k)) return m * n;
#endif
  return 0;
}

/// C = A B (accumulate = false) or C += A B (true) with the chosen kernel: A is m x k
/// column-major (leading dimension lda), B a k x n View, C m x n column-major (ldc), and
/// `scratch` the caller's `scratch_floats` floats (null and 0 for none). With fewer than
/// scratch_size(m, n, k, accumulate) the product is the same, bit for bit, only slower. Only
/// where available().
inline void product(Index m, Index n, Index k, [[maybe_unused]] const float* a,
                    [[maybe_unused]] Index lda, [[maybe_unused]] View b, float* c, Index ldc,
                    bool accumulate, [[maybe_unused]] float* scratch,
                    [[maybe_unused]] Index scratch_floats) {
  if (k == 0) {
    // The empty chain: +0 in every entry, C + (+0) when accumulating. A's storage may be null
    // then, and the tiles' pointer arithmetic (a + i) is not run on it.
    for (Index j = 0; j < n; ++j)
      for (Index i = 0; i < m; ++i) c[i + j * ldc] = accumulate ? c[i + j * ldc] + 0.0f : 0.0f;
    return;
  }
#if HYPERX_HAS_REGISTER_KERNEL
  switch (chosen()) {
    case Isa::avx512:
      if (accumulate)
        detail::avx512::product<true>(m, n, k, a, lda, b, c, ldc);
      else
        detail::avx512::product<false>(m, n, k, a, lda, b, c, ldc);
      return;
    case Isa::avx2:
      if (accumulate)
        detail::avx2::product<true>(m, n, k, a, lda, b, c, ldc, scratch, scratch_floats);
      else
        detail::avx2::product<false>(m, n, k, a, lda, b, c, ldc, scratch, scratch_floats);
      return;
    case Isa::none: break;
  }
#endif
  throw Error("register_kernel::product: no kernel is chosen (nn::gemm checks available())");
}

}  // namespace hyperx::nn::register_kernel

// Matrix products without allocation, and with the same bits for a column whatever the batch.
//
// On an x86-64 CPU with AVX-512, or with AVX2 and FMA, single-precision products of stored
// operands into a column-major destination run a register-tiled kernel of register_kernel.hpp
// (the widest, or the one HYPERX_REGISTER_KERNEL names): no packing, every entry of
// the result the chain sum_p A(i, p) B(p, j) in the order of p, so a column's bits never depend
// on how many columns the product has. A left operand whose columns are not contiguous (W^T in
// a layer's backward pass) is first copied into a buffer each thread keeps. The shapes are
// checked on every call (hyperx::Error naming them).
//
// Elsewhere (double, CPUs with neither kernel or HYPERX_REGISTER_KERNEL=none, expression
// operands, a row-major destination) Eigen's blocked
// product runs, with the same blocking sizes as Eigen's own (so the results are bit-identical to
// `dst.noalias() = lhs * rhs` and `dst.noalias() += lhs * rhs`), but with the panels packed
// into buffers each thread keeps and grows to the largest product it has seen: Eigen's own
// allocates them on every call once they exceed EIGEN_STACK_ALLOCATION_LIMIT (128 KB). Small
// products and matrix-vector products take Eigen's own paths, which pack nothing.
//
// After warm-up a product allocates nothing on either path.
#pragma once

#include <type_traits>

#include <Eigen/Core>

#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"
#include "hyperx/nn/register_kernel.hpp"

namespace hyperx::nn {

namespace gemm_detail {

/// Grow-only, aligned storage for one thread's products: Eigen's packed panels, and the register
/// kernel's transposed operands and scratch.
template <class Scalar>
class PackingBuffers {
 public:
  Scalar* lhs(Index n) { return grow(lhs_, n); }
  Scalar* rhs(Index n) { return grow(rhs_, n); }
  /// For the register kernel's transposed left operands.
  Scalar* transposed(Index n) { return grow(transposed_, n); }
  /// For the register kernel's scratch (register_kernel::scratch_size).
  Scalar* scratch(Index n) { return grow(scratch_, n); }

 private:
  static Scalar* grow(Vector<Scalar>& v, Index n) {
    if (v.size() < n) v.resize(n);
    return v.data();
  }
  Vector<Scalar> lhs_, rhs_, transposed_, scratch_;
};

template <class Scalar>
PackingBuffers<Scalar>& thread_buffers() {
  thread_local PackingBuffers<Scalar> buffers;
  return buffers;
}

/// Eigen's level-3 blocking (the sizes gemm_blocking_space computes for a column-major
/// destination on one thread) over the thread's kept buffers instead of new ones.
template <class Scalar>
class KeptBlocking : public Eigen::internal::level3_blocking<Scalar, Scalar> {
 public:
  KeptBlocking(Index rows, Index cols, Index depth) {
    this->m_mc = rows;
    this->m_nc = cols;
    this->m_kc = depth;
    Eigen::internal::computeProductBlockingSizes<Scalar, Scalar, 1>(this->m_kc, this->m_mc,
                                                                    this->m_nc, Index(1));
    PackingBuffers<Scalar>& b = thread_buffers<Scalar>();
    this->m_blockA = b.lhs(this->m_mc * this->m_kc);
    this->m_blockB = b.rhs(this->m_kc * this->m_nc);
  }
  // What gemm_functor asks of a blocking in a parallel session (never here: one thread).
  void initParallel(Index, Index, Index, Index) {}
  void allocateA() {}
  void allocateB() {}
  void allocateAll() {}
};

/// dst += lhs * rhs by Eigen's blocked kernel (its generic_product_impl::scaleAndAddTo for the
/// GEMM case, with the kept blocking). dst is column-major with unit inner stride.
template <class Dst, class Lhs, class Rhs>
void blocked_add(Dst& dst, const Lhs& a_lhs, const Rhs& a_rhs) {
  using namespace Eigen;
  using Scalar = typename Dst::Scalar;
  using LhsTraits = internal::blas_traits<Lhs>;
  using RhsTraits = internal::blas_traits<Rhs>;
  using ActualLhs = typename LhsTraits::DirectLinearAccessType;
  using ActualRhs = typename RhsTraits::DirectLinearAccessType;
  using ActualLhsCleaned = typename internal::remove_all<ActualLhs>::type;
  using ActualRhsCleaned = typename internal::remove_all<ActualRhs>::type;
  typename internal::add_const_on_value_type<ActualLhs>::type lhs = LhsTraits::extract(a_lhs);
  typename internal::add_const_on_value_type<ActualRhs>::type rhs = RhsTraits::extract(a_rhs);
  const Scalar alpha =
      LhsTraits::extractScalarFactor(a_lhs) * RhsTraits::extractScalarFactor(a_rhs);
  using Blocking = KeptBlocking<Scalar>;
  using Functor = internal::gemm_functor<
      Scalar, Index,
      internal::general_matrix_matrix_product<
          Index, Scalar, (ActualLhsCleaned::Flags & RowMajorBit) ? RowMajor : ColMajor,
          bool(LhsTraits::NeedToConjugate), Scalar,
          (ActualRhsCleaned::Flags & RowMajorBit) ? RowMajor : ColMajor,
          bool(RhsTraits::NeedToConjugate), ColMajor, Dst::InnerStrideAtCompileTime>,
      ActualLhsCleaned, ActualRhsCleaned, Dst, Blocking>;
  Blocking blocking(dst.rows(), dst.cols(), lhs.cols());
  Functor(lhs, rhs, dst, alpha, blocking)(0, a_lhs.rows(), 0, a_rhs.cols());
}

/// dst (+)= lhs * rhs by the register kernel, when the scalars are float, one is chosen, both
/// operands are stored (not expressions) without a scalar factor, and the destination is
/// column-major with unit inner stride. Returns false, having done nothing, otherwise. The
/// choice depends on the operands' types and on the scalar factors' values, never on sizes or
/// strides, so that a column's bits do not depend on the batch or on where an operand lies:
/// strided operands are read through their strides (a left operand whose columns are not
/// contiguous, W^T or a row of W, is first copied).
template <class Dst, class Lhs, class Rhs>
bool register_product(Dst& dst, const Lhs& a_lhs, const Rhs& a_rhs, bool accumulate) {
  using namespace Eigen;
  using D = std::remove_cvref_t<Dst>;
  using LhsTraits = internal::blas_traits<Lhs>;
  using RhsTraits = internal::blas_traits<Rhs>;
  using L = typename internal::remove_all<typename LhsTraits::DirectLinearAccessType>::type;
  using R = typename internal::remove_all<typename RhsTraits::DirectLinearAccessType>::type;
  // A row-major destination (a RowVector: one output, the critic's value) is left to Eigen's
  // matrix-vector product: the kernel would run a single row at 1/16 of its vector width.
  constexpr bool eligible =
      std::is_same_v<typename D::Scalar, float> && std::is_same_v<typename L::Scalar, float> &&
      std::is_same_v<typename R::Scalar, float> &&
      bool(internal::traits<D>::Flags & DirectAccessBit) && !(D::Flags & RowMajorBit) &&
      D::InnerStrideAtCompileTime == 1 && bool(LhsTraits::HasUsableDirectAccess) &&
      bool(RhsTraits::HasUsableDirectAccess) && !LhsTraits::NeedToConjugate &&
      !RhsTraits::NeedToConjugate;
  if constexpr (!eligible || !HYPERX_HAS_REGISTER_KERNEL) {
    return false;
  } else {
    if (!register_kernel::available()) return false;
    const auto& lhs = LhsTraits::extract(a_lhs);
    const auto& rhs = RhsTraits::extract(a_rhs);
    if (LhsTraits::extractScalarFactor(a_lhs) != 1.0f ||
        RhsTraits::extractScalarFactor(a_rhs) != 1.0f)
      return false;
    const Index m = lhs.rows(), k = lhs.cols(), n = rhs.cols();
    const float* a = lhs.data();
    Index lda = lhs.outerStride();
    if (bool(L::Flags & RowMajorBit) || lhs.innerStride() != 1) {
      // W^T (its columns are W's rows) or a strided block: copied, exactly, into columns.
      float* t = thread_buffers<float>().transposed(m * k);
      Map<Matrix<float>>(t, m, k) = lhs;
      a = t;
      lda = m;
    }
    const register_kernel::View b =
        bool(R::Flags & RowMajorBit)
            ? register_kernel::View{rhs.data(), rhs.outerStride(), rhs.innerStride()}
            : register_kernel::View{rhs.data(), rhs.innerStride(), rhs.outerStride()};
    const Index floats = register_kernel::scratch_size(m, n, k, accumulate);
    float* scratch = thread_buffers<float>().scratch(floats);
    register_kernel::product(m, n, k, a, lda, b, dst.data(), dst.outerStride(), accumulate, scratch,
                             floats);
    return true;
  }
}

/// The shapes of dst (+)= lhs * rhs must agree: the register kernel reads and writes by them,
/// so a mismatch would touch memory outside the operands (or, in a block, beside it).
template <class Dst, class Lhs, class Rhs>
void require_shapes(const Dst& dst, const Lhs& lhs, const Rhs& rhs, const char* where) {
  detail::require(lhs.cols() == rhs.rows() && dst.rows() == lhs.rows() && dst.cols() == rhs.cols(),
                  where, ": shapes do not agree: ", dst.rows(), "x", dst.cols(), " = ", lhs.rows(),
                  "x", lhs.cols(), " * ", rhs.rows(), "x", rhs.cols());
}

/// Whether Eigen evaluates this product without its blocked kernel: small products
/// (coefficient-based below EIGEN_GEMM_TO_COEFFBASED_THRESHOLD), matrix-vector products, empty
/// ones. Then Eigen's own product packs nothing and is used as it is.
template <class Dst, class Lhs, class Rhs>
bool eigen_packs_nothing(const Dst& dst, const Lhs& lhs, const Rhs& rhs) {
  return (rhs.rows() + dst.rows() + dst.cols() < EIGEN_GEMM_TO_COEFFBASED_THRESHOLD &&
          rhs.rows() > 0) ||
         dst.cols() == 1 || dst.rows() == 1 || lhs.cols() == 0 || lhs.rows() == 0 ||
         rhs.cols() == 0;
}

}  // namespace gemm_detail

/// dst = lhs * rhs (dst resized when it is a matrix), as `dst.noalias() = lhs * rhs`.
template <class Dst, class Lhs, class Rhs>
void gemm(Dst&& dst, const Lhs& lhs, const Rhs& rhs) {
  using D = std::remove_cvref_t<Dst>;
  if constexpr (requires { dst.resize(lhs.rows(), rhs.cols()); })
    dst.resize(lhs.rows(), rhs.cols());
  gemm_detail::require_shapes(dst, lhs, rhs, "nn::gemm");
  if (dst.size() == 0) return;
  if (gemm_detail::register_product(dst, lhs, rhs, false)) return;
  if constexpr (bool(D::Flags & Eigen::RowMajorBit)) {
    dst.noalias() = lhs * rhs;  // row-major, not taken by the kernel: Eigen's own path
  } else {
    if (gemm_detail::eigen_packs_nothing(dst, lhs, rhs)) {
      dst.noalias() = lhs * rhs;
      return;
    }
    dst.setZero();
    gemm_detail::blocked_add(dst, lhs, rhs);
  }
}

/// dst += lhs * rhs, as `dst.noalias() += lhs * rhs`.
template <class Dst, class Lhs, class Rhs>
void gemm_add(Dst&& dst, const Lhs& lhs, const Rhs& rhs) {
  using D = std::remove_cvref_t<Dst>;
  gemm_detail::require_shapes(dst, lhs, rhs, "nn::gemm_add");
  if (dst.size() == 0) return;
  if (gemm_detail::register_product(dst, lhs, rhs, true)) return;
  if constexpr (bool(D::Flags & Eigen::RowMajorBit)) {
    dst.noalias() += lhs * rhs;  // row-major, not taken by the kernel: Eigen's own path
  } else {
    if (gemm_detail::eigen_packs_nothing(dst, lhs, rhs)) {
      dst.noalias() += lhs * rhs;
      return;
    }
    gemm_detail::blocked_add(dst, lhs, rhs);
  }
}

}  // namespace hyperx::nn

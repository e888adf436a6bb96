// nn::gemm and nn::gemm_add: each register kernel the CPU runs (AVX2 with FMA, AVX-512) gives
// every entry of a float product the chain of fused multiply-adds in the order of the depth,
// for every operand form, remainder of rows and columns and block destination, so the kernels
// agree bit for bit; a column's bits never depend on the batch. Without a kernel, and for
// double, the result is Eigen's product bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include <hyperx/nn/gemm.hpp>

#include "support/errors.hpp"

namespace hyperx {
namespace {

struct Shape {
  Index m, k, n;
};

// Shapes that meet every remainder of the kernels' tiles: rows by 32, 16, 8 and masked; columns
// by 12, 8, 6, 4, 2 and 1; an empty depth. The last five are deep enough for the AVX2 kernel to
// take their depth in blocks (three or more, the last one shorter), with masked tiles of one and
// two vectors, columns by 6, 4, 2 and 1, and (the last) a right operand of one strided column
// deep enough too.
const Shape shapes[] = {{1, 1, 1},      {5, 7, 3},      {16, 64, 12},   {17, 3, 13},
                        {31, 64, 25},   {32, 64, 100},  {33, 2, 8},     {64, 32, 37},
                        {100, 9, 4},    {384, 128, 16}, {48, 0, 5},     {7, 200, 1},
                        {24, 5, 10},    {40, 3, 2},     {40, 3000, 10}, {33, 2000, 60},
                        {45, 3000, 11}, {29, 4000, 9},  {100, 3000, 4}};

namespace rk = nn::register_kernel;

// Puts the kernel chosen before back when a test ends, whatever it chose.
struct KeepChoice {
  rk::Isa before = rk::chosen();
  ~KeepChoice() { rk::detail::choice().store(before); }
};

// Puts HYPERX_REGISTER_KERNEL back as it was (set or unset) when a test ends.
struct KeepVariable {
  const char* name = "HYPERX_REGISTER_KERNEL";
  bool was_set = std::getenv(name) != nullptr;
  std::string value = was_set ? std::getenv(name) : "";
  ~KeepVariable() { was_set ? setenv(name, value.c_str(), 1) : unsetenv(name); }
};

// Runs `check` with each register kernel this CPU runs; skips the test where it runs none.
template <class Check>
void with_each_kernel(Check check) {
  KeepChoice keep;
  bool ran = false;
  for (const rk::Isa isa : {rk::Isa::avx2, rk::Isa::avx512})
    if (rk::supported(isa)) {
      SCOPED_TRACE(rk::name(isa));
      rk::choose(isa);
      check();
      ran = true;
    }
  if (!ran)
    GTEST_SKIP() << "this CPU runs no register kernel (it has neither AVX2 and FMA nor AVX-512)";
}

// The reference: C(i, j) = fma(A(i, p), B(p, j), ...) for p = 0..k-1 from zero, then C + that
// for an accumulating product.
Matrix<float> chain(const Matrix<float>& a, const Matrix<float>& b, const Matrix<float>* c) {
  Matrix<float> out(a.rows(), b.cols());
  for (Index j = 0; j < b.cols(); ++j)
    for (Index i = 0; i < a.rows(); ++i) {
      float s = 0;
      for (Index p = 0; p < a.cols(); ++p) s = std::fma(a(i, p), b(p, j), s);
      out(i, j) = c ? (*c)(i, j) + s : s;
    }
  return out;
}

TEST(Products, EveryEntryIsTheChainOfFusedMultiplyAdds) {
  with_each_kernel([] {
    for (const Shape& s : shapes) {
      SCOPED_TRACE(testing::Message() << s.m << " x " << s.k << " x " << s.n);
      const Matrix<float> a = Matrix<float>::Random(s.m, s.k), b = Matrix<float>::Random(s.k, s.n);
      const Matrix<float> at = a.transpose(), bt = b.transpose();
      const Matrix<float> c0 = Matrix<float>::Random(s.m, s.n);
      const Matrix<float> want = chain(a, b, nullptr), want_add = chain(a, b, &c0);
      Matrix<float> got;
      nn::gemm(got, a, b);
      EXPECT_EQ(got, want);
      nn::gemm(got, at.transpose(), b);
      EXPECT_EQ(got, want);
      nn::gemm(got, a, bt.transpose());
      EXPECT_EQ(got, want);
      nn::gemm(got, at.transpose(), bt.transpose());
      EXPECT_EQ(got, want);
      got = c0;
      nn::gemm_add(got, a, bt.transpose());
      EXPECT_EQ(got, want_add);
      // Into a block of a wider matrix (a leading dimension other than the rows).
      Matrix<float> wide = Matrix<float>::Zero(s.m + 5, s.n + 3);
      nn::gemm(wide.block(2, 3, s.m, s.n), a, bt.transpose());
      EXPECT_EQ(Matrix<float>(wide.block(2, 3, s.m, s.n)), want);
      wide.block(2, 3, s.m, s.n) = c0;
      nn::gemm_add(wide.block(2, 3, s.m, s.n), at.transpose(), b);
      EXPECT_EQ(Matrix<float>(wide.block(2, 3, s.m, s.n)), want_add);
      EXPECT_EQ(wide.topRows(2).norm() + wide.bottomRows(3).norm() + wide.leftCols(3).norm(), 0);
    }
  });
}

// What the network code relies on: a column of the product has the same bits whether the
// product has that column alone, a block of columns or all of them (a rollout's 16 against an
// evaluation's one; a shard of sequences against the batch).
TEST(Products, AColumnHasTheSameBitsInAnyBatch) {
  with_each_kernel([] {
    const Matrix<float> w = Matrix<float>::Random(384, 128), x = Matrix<float>::Random(128, 2400);
    Matrix<float> all, part;
    nn::gemm(all, w, x);
    for (const auto& [begin, width] : {std::pair<Index, Index>{0, 1}, {7, 1}, {16, 16}, {5, 300}}) {
      nn::gemm(part, w, x.middleCols(begin, width));
      EXPECT_EQ(part, all.middleCols(begin, width));
    }
    // A block of rows: the first 128 rows of W give the first 128 rows of W x.
    nn::gemm(part, w.topRows(128), x);
    EXPECT_EQ(part, all.topRows(128));
  });
}

// Operands read through their strides (a row of a matrix, a row-major matrix) take the kernel
// too, with the same chains: where an operand lies never changes the bits. A row-major
// destination (a RowVector) is Eigen's product, bit for bit, and leaves the rest untouched.
TEST(Products, StridedOperandsAreTheChainToo) {
  with_each_kernel([] {
    using RowMajorMatrix = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    for (const Shape& s : shapes) {
      SCOPED_TRACE(testing::Message() << s.m << " x " << s.k << " x " << s.n);
      const Matrix<float> a = Matrix<float>::Random(s.m, s.k), b = Matrix<float>::Random(s.k, s.n);
      const Matrix<float> x = Matrix<float>::Random(3, s.k), w = Matrix<float>::Random(4, s.k);
      Matrix<float> got;
      // The right operand a row of X (a column of stride 3).
      nn::gemm(got, a, x.row(1).transpose());
      EXPECT_EQ(got, chain(a, x.row(1).transpose(), nullptr));
      // The left operand a row-major matrix, and a row of W (stride 4).
      nn::gemm(got, RowMajorMatrix(a), b);
      EXPECT_EQ(got, chain(a, b, nullptr));
      nn::gemm(got, w.row(2), b);
      EXPECT_EQ(got, chain(w.row(2), b, nullptr));
      // Into a RowVector, and added into a row of a matrix (stride 5): Eigen's results.
      Eigen::Matrix<float, 1, Eigen::Dynamic> row, want_row;
      nn::gemm(row, w.row(2), b);
      want_row.noalias() = w.row(2) * b;
      EXPECT_EQ(row, want_row);
      Matrix<float> y = Matrix<float>::Random(5, s.n);
      Matrix<float> want = y;
      want.row(1).noalias() += w.row(2) * b;
      nn::gemm_add(y.row(1), w.row(2), b);
      EXPECT_EQ(y, want);
    }
  });
}

#if HYPERX_HAS_REGISTER_KERNEL
// The shapes meant to reach the AVX2 kernel's blocks do: the last five of `shapes`, the last one
// with a right operand of one column as well, and the empty results below.
TEST(Products, TheDeepShapesReachTheBlocks) {
  const auto blocked = [](Index m, Index k, Index n) {
    return rk::detail::avx2::in_blocks(m, n, k);
  };
  int deep = 0;
  for (const Shape& s : shapes) deep += blocked(s.m, s.k, s.n) ? 1 : 0;
  EXPECT_EQ(deep, 5);
  EXPECT_TRUE(blocked(100, 3000, 1));
  EXPECT_TRUE(blocked(0, 5000, 64));
  EXPECT_TRUE(blocked(64, 5000, 0));
  // Only a gemm_add in blocks asks nn::gemm for scratch: its m x n partial sums.
  if (rk::supported(rk::Isa::avx2)) {
    KeepChoice keep;
    rk::choose(rk::Isa::avx2);
    EXPECT_EQ(rk::scratch_size(40, 10, 3000, true), 400);
    EXPECT_EQ(rk::scratch_size(40, 10, 3000, false), 0);
    EXPECT_EQ(rk::scratch_size(40, 10, 100, true), 0);
  }
}
#endif

// The kernel's own entry point with an empty result and a deep product (nn::gemm returns before
// it for an empty destination): nothing is written, nothing divided by the empty shape.
TEST(Products, TheKernelWritesNothingForAnEmptyResult) {
  with_each_kernel([] {
    const Matrix<float> a = Matrix<float>::Random(64, 5000), b = Matrix<float>::Random(5000, 64);
    float guard[4] = {1, 2, 3, 4};
    const rk::View bv{b.data(), 1, b.outerStride()};
    for (const bool accumulate : {false, true}) {
      rk::product(0, 0, 5000, a.data(), 64, bv, guard, 1, accumulate, nullptr, 0);
      rk::product(0, 64, 5000, a.data(), 64, bv, guard, 1, accumulate, nullptr, 0);   // in blocks
      rk::product(64, 0, 5000, a.data(), 64, bv, guard, 64, accumulate, nullptr, 0);  // in blocks
      EXPECT_EQ(rk::scratch_size(0, 64, 5000, accumulate), 0);
      EXPECT_EQ(rk::scratch_size(64, 0, 5000, accumulate), 0);
    }
    EXPECT_EQ(guard[0] + guard[1] + guard[2] + guard[3], 10);
  });
}

// A deep gemm_add given less scratch than it asks for (none, or one float short) runs in one
// pass: the same bits as with its scratch, and nothing written beyond what it was given.
TEST(Products, ADeepGemmAddWithTooLittleScratchIsTheSame) {
  with_each_kernel([] {
    const Index m = 40, k = 3000, n = 10;
    const Matrix<float> a = Matrix<float>::Random(m, k), b = Matrix<float>::Random(k, n);
    const Matrix<float> c0 = Matrix<float>::Random(m, n);
    const rk::View bv{b.data(), 1, b.outerStride()};
    const Index wanted = rk::scratch_size(m, n, k, true);
    std::vector<float> scratch(std::size_t(std::max<Index>(wanted, 1)) + 1, -7.0f);
    Matrix<float> with = c0;
    rk::product(m, n, k, a.data(), m, bv, with.data(), m, true, scratch.data(), wanted);
    for (const Index given : {Index(0), std::max<Index>(wanted - 1, 0)}) {
      std::fill(scratch.begin(), scratch.end(), -7.0f);
      Matrix<float> short_of = c0;
      rk::product(m, n, k, a.data(), m, bv, short_of.data(), m, true,
                  given > 0 ? scratch.data() : nullptr, given);
      EXPECT_EQ(short_of, with) << "scratch of " << given << " floats";
      EXPECT_TRUE(std::all_of(scratch.begin(), scratch.end(), [](float x) { return x == -7.0f; }));
    }
  });
}

// An expression operand (not stored) is evaluated by Eigen's path; mismatched shapes are
// refused with a message naming them, before anything is read or written.
TEST(Products, ExpressionsAreEvaluatedAndMismatchedShapesRefused) {
  const Matrix<float> a = Matrix<float>::Random(6, 5), b = Matrix<float>::Random(5, 4);
  Matrix<float> got;
  nn::gemm(got, a + a, b);
  const Matrix<double> want = 2.0 * a.cast<double>() * b.cast<double>();
  EXPECT_LE((got.cast<double>() - want).cwiseAbs().maxCoeff(), 1e-5);
  Matrix<float> dst = Matrix<float>::Zero(6, 3);
  EXPECT_CONTAINS(test::error_of([&] { nn::gemm_add(dst, a, b); }),
                  "nn::gemm_add: shapes do not agree: 6x3 = 6x5 * 5x4");
  EXPECT_CONTAINS(test::error_of([&] { nn::gemm(got, a, a); }),
                  "nn::gemm: shapes do not agree: 6x5 = 6x5 * 6x5");
  EXPECT_EQ(dst, Matrix<float>::Zero(6, 3));
}

// double (and a CPU without the kernel): Eigen's blocked product with kept buffers, bit for bit.
template <class Scalar>
void same_as_eigen() {
  for (const Shape& s : shapes) {
    SCOPED_TRACE(testing::Message() << s.m << " x " << s.k << " x " << s.n);
    const Matrix<Scalar> a = Matrix<Scalar>::Random(s.m, s.k), b = Matrix<Scalar>::Random(s.k, s.n);
    const Matrix<Scalar> at = a.transpose(), bt = b.transpose();
    const Matrix<Scalar> c0 = Matrix<Scalar>::Random(s.m, s.n);
    Matrix<Scalar> want, got;
    want.noalias() = a * b;
    nn::gemm(got, a, b);
    EXPECT_EQ(got, want);
    want.noalias() = at.transpose() * bt.transpose();
    nn::gemm(got, at.transpose(), bt.transpose());
    EXPECT_EQ(got, want);
    want = c0;
    want.noalias() += a * bt.transpose();
    got = c0;
    nn::gemm_add(got, a, bt.transpose());
    EXPECT_EQ(got, want);
  }
}

TEST(Products, DoubleProductsAreEigensBitForBit) { same_as_eigen<double>(); }

TEST(Products, FloatProductsWithoutTheKernelAreEigens) {
  KeepChoice keep;
  rk::choose(rk::Isa::none);
  EXPECT_FALSE(rk::available());
  same_as_eigen<float>();
}

// HYPERX_REGISTER_KERNEL names the kernel (unset: the widest the CPU runs); a name that is no
// kernel's, or a kernel this CPU lacks, is refused with a message, and choose() then leaves the
// choice as it was.
TEST(Products, TheKernelIsChosenByNameAndRefusedWhereTheCpuLacksIt) {
  KeepChoice keep;
  KeepVariable keep_variable;
  ASSERT_EQ(setenv("HYPERX_REGISTER_KERNEL", "avx3", 1), 0);
  EXPECT_CONTAINS(test::error_of([] { rk::detail::from_environment(); }),
                  "HYPERX_REGISTER_KERNEL=avx3: expected none, avx2 or avx512");
  ASSERT_EQ(setenv("HYPERX_REGISTER_KERNEL", "none", 1), 0);
  EXPECT_EQ(rk::detail::from_environment(), rk::Isa::none);
  ASSERT_EQ(unsetenv("HYPERX_REGISTER_KERNEL"), 0);
  EXPECT_EQ(rk::detail::from_environment(), rk::widest());
  EXPECT_TRUE(rk::supported(rk::Isa::none));
  for (const rk::Isa isa : {rk::Isa::avx2, rk::Isa::avx512}) {
    ASSERT_EQ(setenv("HYPERX_REGISTER_KERNEL", rk::name(isa), 1), 0);
    if (rk::supported(isa)) {
      EXPECT_EQ(rk::detail::from_environment(), isa);
      continue;
    }
    EXPECT_CONTAINS(test::error_of([] { rk::detail::from_environment(); }),
                    "this CPU (or build) does not run that kernel");
    const rk::Isa before = rk::chosen();
    EXPECT_CONTAINS(test::error_of([isa] { rk::choose(isa); }),
                    std::string("register_kernel::choose(") + rk::name(isa) +
                        "): this CPU (or build) does not run that kernel");
    EXPECT_EQ(rk::chosen(), before);
  }
  // The names round-trip, as config.json records them.
  for (const rk::Isa isa : {rk::Isa::none, rk::Isa::avx2, rk::Isa::avx512}) {
    rk::Isa parsed = rk::Isa::none;
    EXPECT_TRUE(rk::parse(rk::name(isa), parsed));
    EXPECT_EQ(parsed, isa);
  }
  rk::Isa untouched = rk::Isa::avx2;
  EXPECT_FALSE(rk::parse("AVX2", untouched));
  EXPECT_EQ(untouched, rk::Isa::avx2);
}

// The kernel's results agree with a double-precision product to float rounding.
TEST(Products, FloatProductsAgreeWithDouble) {
  for (const Shape& s : shapes) {
    SCOPED_TRACE(testing::Message() << s.m << " x " << s.k << " x " << s.n);
    const Matrix<float> a = Matrix<float>::Random(s.m, s.k), b = Matrix<float>::Random(s.k, s.n);
    Matrix<float> got;
    nn::gemm(got, a, b);
    const Matrix<double> want = a.cast<double>() * b.cast<double>();
    EXPECT_LE((got.cast<double>() - want).cwiseAbs().maxCoeff(), 1e-6 * double(s.k + 1));
  }
}

}  // namespace
}  // namespace hyperx

// RunningMeanStd: the batched (Chan et al.) merge equals the statistics of all data at once.
#include <gtest/gtest.h>

#include <hyperx/core/rng.hpp>
#include <hyperx/core/running_mean_std.hpp>

namespace hyperx {
namespace {

TEST(RunningMeanStd, BatchedUpdatesEqualOnePassOverAllData) {
  Rng rng(1);
  Matrix<double> all(3, 70);
  for (Index c = 0; c < all.cols(); ++c)
    for (Index r = 0; r < 3; ++r) all(r, c) = rng.normal(static_cast<double>(r), 1.0 + r);
  RunningMeanStd rms(3, 1e-12);
  rms.update(all.leftCols(10));
  rms.update(all.middleCols(10, 1));
  rms.update(all.rightCols(59));
  const Vector<double> mean = all.rowwise().mean();
  const Vector<double> var = (all.colwise() - mean).array().square().rowwise().mean();
  EXPECT_LT((rms.mean() - mean).norm(), 1e-9);
  EXPECT_LT((rms.var() - var).norm(), 1e-9);
  EXPECT_NEAR(rms.count(), 70.0, 1e-9);
}

TEST(RunningMeanStd, StartsAtTheBaselinesPriorAndWorksInFloat) {
  RunningMeanStd rms(2);
  EXPECT_DOUBLE_EQ(rms.count(), 1e-4);
  EXPECT_EQ(rms.var(), Vector<double>::Ones(2));
  Matrix<float> x(2, 2);
  x << 1, 3, -1, -1;
  rms.update(x);
  EXPECT_NEAR(rms.mean()(0), 2.0, 1e-3);
  EXPECT_NEAR(rms.var()(1), 0.0, 1e-3);
}

TEST(RunningMeanStd, RejectsBadInputNamingIt) {
  RunningMeanStd rms(2);
  EXPECT_THROW(rms.update(Matrix<double>::Zero(3, 4)), Error);
  EXPECT_THROW(rms.update(Matrix<double>::Zero(2, 0)), Error);
  Matrix<double> bad = Matrix<double>::Zero(2, 2);
  bad(1, 1) = std::numeric_limits<double>::quiet_NaN();
  try {
    rms.update(bad);
    FAIL() << "expected hyperx::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("finite"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("(1, 1)"), std::string::npos) << e.what();
  }
  EXPECT_EQ(rms.count(), 1e-4);  // nothing merged from the rejected batch
  EXPECT_THROW(RunningMeanStd(0), Error);
}

}  // namespace
}  // namespace hyperx

// The seeded RNG: reproducible, independent streams, correct distributions, restorable state.
#include <gtest/gtest.h>

#include <set>
#include <vector>

#include <hyperx/core/rng.hpp>

namespace hyperx {
namespace {

std::vector<std::uint64_t> draw(Rng rng, int n) {
  std::vector<std::uint64_t> out;
  for (int i = 0; i < n; ++i) out.push_back(rng());
  return out;
}

TEST(Rng, SameSeedSameSequenceDifferentSeedDifferentSequence) {
  EXPECT_EQ(draw(Rng(42), 100), draw(Rng(42), 100));
  EXPECT_NE(draw(Rng(42), 100), draw(Rng(43), 100));
}

TEST(Rng, StreamsDependOnlyOnSeedAndIdNotOnDrawsMade) {
  Rng a(7), b(7);
  for (int i = 0; i < 1000; ++i) (void)b();
  EXPECT_EQ(draw(a.stream(3), 50), draw(b.stream(3), 50));
  std::set<std::vector<std::uint64_t>> distinct;
  for (std::uint64_t id = 0; id < 16; ++id) distinct.insert(draw(a.stream(id), 8));
  distinct.insert(draw(a, 8));
  EXPECT_EQ(distinct.size(), 17u);
  EXPECT_NE(draw(Rng(1).stream(0), 8), draw(Rng(2).stream(0), 8));
}

TEST(Rng, UniformAndNormalHaveTheirMoments) {
  Rng rng(1);
  constexpr int n = 200000;
  double su = 0, su2 = 0, sn = 0, sn2 = 0, umin = 1, umax = 0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform(), z = rng.normal();
    su += u;
    su2 += u * u;
    sn += z;
    sn2 += z * z;
    umin = std::min(umin, u);
    umax = std::max(umax, u);
  }
  EXPECT_NEAR(su / n, 0.5, 0.005);
  EXPECT_NEAR(su2 / n - 0.25, 1.0 / 12, 0.002);
  EXPECT_GE(umin, 0.0);
  EXPECT_LT(umax, 1.0);
  EXPECT_NEAR(sn / n, 0.0, 0.01);
  EXPECT_NEAR(sn2 / n, 1.0, 0.01);
}

TEST(Rng, BelowIsUniformOverItsRangeAndRejectsZero) {
  Rng rng(2);
  std::vector<int> counts(6, 0);
  for (int i = 0; i < 60000; ++i) ++counts[rng.below(6)];
  for (int c : counts) EXPECT_NEAR(c, 10000, 400);
  EXPECT_THROW(rng.below(0), Error);
}

TEST(Rng, SavedStateResumesTheExactSequence) {
  Rng rng(3);
  for (int i = 0; i < 10; ++i) (void)rng();
  const auto state = rng.state();
  const auto key = rng.key();
  const auto expected = draw(rng, 20);
  Rng restored(999);
  restored.set_state(state, key);
  EXPECT_EQ(draw(restored, 20), expected);
  EXPECT_EQ(draw(restored.stream(5), 4), draw(Rng(3).stream(5), 4));
  EXPECT_THROW(restored.set_state({0, 0, 0, 0}, key), Error);
}

// Pinned values: the generator is specified bit for bit, on every platform.
TEST(Rng, FirstDrawsArePinned) {
  // xoshiro256** with its state expanded from seed 0 by splitmix64, as computed by an
  // independent implementation of the published algorithms.
  Rng rng(0);
  EXPECT_EQ(rng(), 0x99EC5F36CB75F2B4ull);
  EXPECT_EQ(rng(), 0xBF6E1F784956452Aull);
}

}  // namespace
}  // namespace hyperx

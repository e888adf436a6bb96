// Adam, gradient clipping, schedules, and bit-identical training from the same seed.
#include <gtest/gtest.h>

#include <cstring>

#include <hyperx/nn.hpp>
#include <hyperx/optim.hpp>

namespace hyperx {
namespace {

TEST(Adam, FirstStepMovesEachParameterByLrAgainstTheGradientSign) {
  // With m and v bias-corrected, step 1 is lr * g / (|g| + eps): a step of ~lr per entry.
  optim::Adam<double> adam(3, {.lr = 0.1});
  Vector<double> x(3), g(3);
  x << 1, 2, 3;
  g << 0.5, -2, 1e-3;
  adam.step(x, g);
  EXPECT_NEAR(x(0), 0.9, 1e-7);
  EXPECT_NEAR(x(1), 2.1, 1e-7);
  EXPECT_NEAR(x(2), 3 - 0.1 * 1e-3 / (1e-3 + 1e-8), 1e-12);
  EXPECT_EQ(adam.steps(), 1);
}

TEST(Adam, MinimisesAQuadratic) {
  optim::Adam<double> adam(2, {.lr = 0.05});
  Vector<double> x(2);
  x << 3, -4;
  for (int i = 0; i < 2000; ++i) {
    const Vector<double> g = 2 * x;  // d/dx ||x||^2
    adam.step(x, g);
  }
  EXPECT_LT(x.norm(), 1e-3);
}

TEST(ClipGradNorm, ScalesOnlyWhenTheNormExceedsTheBound) {
  Vector<float> g(2);
  g << 3, 4;
  EXPECT_FLOAT_EQ(optim::clip_grad_norm(g, 0.5), 5.0f);
  EXPECT_NEAR(g.norm(), 0.5, 1e-6);
  Vector<float> small(2);
  small << 0.1f, 0.1f;
  const Vector<float> before = small;
  optim::clip_grad_norm(small, 0.5);
  EXPECT_EQ(small, before);
}

TEST(LinearSchedule, DecaysLinearlyToZero) {
  const optim::LinearSchedule schedule(7e-4, 100);
  EXPECT_DOUBLE_EQ(schedule(0), 7e-4);
  EXPECT_DOUBLE_EQ(schedule(50), 3.5e-4);
  EXPECT_DOUBLE_EQ(schedule(100), 0.0);
  EXPECT_DOUBLE_EQ(schedule(150), 0.0);
}

// Builds a model from `seed`, trains it for `steps` Adam steps on data drawn from the same
// seed, and returns the parameters.
Vector<float> train(std::uint64_t seed, int steps) {
  Rng rng(seed);
  Rng init = rng.stream(0), data = rng.stream(1);
  nn::ParameterArena<float> arena;
  nn::Mlp<float> mlp(arena, "mlp", {6, 32, 32, 2}, nn::Activation::Tanh, init);
  nn::Gru<float> gru(arena, "gru", 2, 16, init);
  optim::Adam<float> adam(arena.size(), {.lr = 1e-3});
  nn::MlpCache<float> mlp_cache;
  nn::GruCache<float> gru_cache;
  for (int s = 0; s < steps; ++s) {
    Matrix<float> x(6, 40);
    for (Index i = 0; i < x.size(); ++i) x(i) = static_cast<float>(data.normal());
    arena.zero_grad();
    const Matrix<float>& y = mlp.forward(x, mlp_cache);
    Matrix<float> hs, dhs, dy;
    gru.forward(y, Matrix<float>::Zero(16, 8), hs, gru_cache);
    nn::mse_loss<float>(hs, Matrix<float>::Zero(16, 40), &dhs);
    gru.backward(dhs, gru_cache, &dy, nullptr);
    mlp.backward(dy, mlp_cache, nullptr);
    optim::clip_grad_norm(arena.grads(), 0.5);
    adam.step(arena.values(), arena.grads());
  }
  return arena.values();
}

TEST(Determinism, SameSeedGivesBitIdenticalParametersAfterTraining) {
  const Vector<float> a = train(123, 25), b = train(123, 25), c = train(124, 25);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_EQ(std::memcmp(a.data(), b.data(), sizeof(float) * static_cast<std::size_t>(a.size())), 0);
  EXPECT_NE(a, c);
}

}  // namespace
}  // namespace hyperx

// Forward semantics, initialisers and the parameter arena (gradients: test_gradients.cpp).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <numbers>

#include <hyperx/nn.hpp>

#include "support/gradcheck.hpp"

namespace hyperx::test {
namespace {

using Arena = nn::ParameterArena<double>;

TEST(ParameterArena, TensorsAreContiguousNamedAndGrouped) {
  Rng rng(1);
  Arena arena;
  {
    Arena::GroupScope encoder(arena, "encoder");
    nn::Linear<double> a(arena, "embed", 3, 2, rng);
    nn::Gru<double> gru(arena, "gru", 2, 4, rng);
  }
  nn::Mlp<double> head(arena, "head", {4, 5, 1}, nn::Activation::Tanh, rng);
  const Index encoder_size = 2 * 3 + 2 + 12 * 2 + 12 * 4 + 12 + 12;
  EXPECT_EQ(arena.size(), encoder_size + 4 * 5 + 5 + 5 + 1);
  EXPECT_EQ(arena.entries().front().name, "encoder.embed.weight");
  EXPECT_EQ(arena.entries()[2].name, "encoder.gru.weight_ih");
  EXPECT_EQ(arena.entries().back().name, "head.fc1.bias");
  EXPECT_EQ(arena.group("encoder").offset, 0);
  EXPECT_EQ(arena.group("encoder").size, encoder_size);
  EXPECT_EQ(arena.group("head").offset, encoder_size);
  EXPECT_EQ(arena.group("encoder.gru").size, 12 * 2 + 12 * 4 + 12 + 12);
  EXPECT_THROW((void)arena.group("decoder"), Error);
  Index expected_offset = 0;
  for (const auto& e : arena.entries()) {
    EXPECT_EQ(e.param.offset, expected_offset) << e.name;
    expected_offset += e.param.size();
  }
}

TEST(ParameterArena, LayerViewsSurviveLaterRegistrationsAndZeroGrad) {
  Rng rng(2);
  Arena arena;
  nn::Linear<double> first(arena, "first", 3, 3, rng);
  const Mat w = first.weight();
  for (int i = 0; i < 20; ++i)
    nn::Linear<double> more(arena, "more" + std::to_string(i), 8, 8, rng);
  EXPECT_EQ(Mat(first.weight()), w);  // storage moved, the layer still sees its weights
  arena.grads().setOnes();
  arena.zero_grad();
  EXPECT_EQ(arena.grads().squaredNorm(), 0.0);
}

TEST(Linear, ComputesWxPlusBPerColumn) {
  Rng rng(3);
  Arena arena;
  nn::Linear<double> fc(arena, "fc", 2, 2, rng);
  fc.weight() << 1, 2, 3, 4;
  fc.bias() << 0.5, -1;
  Mat x(2, 2);
  x << 1, 0, 1, 2;
  Mat expected(2, 2);
  expected << 3.5, 4.5, 6, 7;
  EXPECT_EQ(fc.forward(x), expected);
}

TEST(Activation, ValuesMatchTheirDefinitions) {
  Mat x(1, 4);
  x << -2, -0.5, 0.5, 2;
  Mat relu = x, tanh = x, elu = x;
  nn::activate(nn::Activation::ReLU, relu);
  nn::activate(nn::Activation::Tanh, tanh);
  nn::activate(nn::Activation::ELU, elu);
  for (Index i = 0; i < 4; ++i) {
    EXPECT_DOUBLE_EQ(relu(i), std::max(0.0, x(i)));
    EXPECT_DOUBLE_EQ(tanh(i), std::tanh(x(i)));
    EXPECT_DOUBLE_EQ(elu(i), x(i) > 0 ? x(i) : std::expm1(x(i)));
  }
  EXPECT_EQ(nn::activation_from_string("elu"), nn::Activation::ELU);
  EXPECT_THROW(nn::activation_from_string("gelu"), Error);
}

TEST(Mlp, InferenceForwardEqualsTrainingForward) {
  Rng rng(4);
  Arena arena;
  nn::Mlp<double> mlp(arena, "mlp", {5, 7, 7, 2}, nn::Activation::ELU, rng);
  const Mat x = random_matrix(5, 9, rng);
  nn::MlpCache<double> cache;
  EXPECT_EQ(mlp.forward(x, cache), mlp.forward(x));
  EXPECT_EQ(mlp.num_layers(), 3u);
}

// One GRU step by hand from the PyTorch equations.
TEST(Gru, StepFollowsTorchGateEquations) {
  Rng rng(5);
  Arena arena;
  constexpr Index I = 3, H = 4;
  nn::Gru<double> gru(arena, "gru", I, H, rng);
  const Mat x = random_matrix(I, 1, rng), h = random_matrix(H, 1, rng);
  const Mat gi = gru.weight_ih() * x + gru.bias_ih();
  const Mat gh = gru.weight_hh() * h + gru.bias_hh();
  const auto sigmoid = [](double a) { return 1 / (1 + std::exp(-a)); };
  Mat expected(H, 1);
  for (Index i = 0; i < H; ++i) {
    const double r = sigmoid(gi(i) + gh(i));
    const double z = sigmoid(gi(H + i) + gh(H + i));
    const double n = std::tanh(gi(2 * H + i) + r * gh(2 * H + i));
    expected(i) = (1 - z) * n + z * h(i);
  }
  Mat state = h;
  gru.step(x, state);
  EXPECT_LT((state - expected).norm(), 1e-14);
}

TEST(Gru, SequenceEqualsRepeatedStepsAndResetsZeroTheState) {
  Rng rng(6);
  Arena arena;
  constexpr Index I = 3, H = 5, T = 6, B = 2;
  nn::Gru<double> gru(arena, "gru", I, H, rng);
  const Mat x = random_matrix(I, T * B, rng), h0 = random_matrix(H, B, rng);
  RowVector<double> masks = RowVector<double>::Ones(T * B);
  masks(3 * B + 1) = 0;
  Mat hs;
  nn::GruCache<double> cache;
  gru.forward(x, h0, masks, hs, cache);
  Mat h = h0;
  for (Index t = 0; t < T; ++t) {
    if (t == 3) h.col(1).setZero();
    gru.step(x.middleCols(t * B, B), h);
    EXPECT_LT((hs.middleCols(t * B, B) - h).norm(), 1e-13) << "t = " << t;
  }
  // After the reset, sequence 1 continues exactly as a fresh run from a zero state.
  Mat fresh = Mat::Zero(H, 1);
  for (Index t = 3; t < T; ++t) gru.step(x.col(t * B + 1), fresh);
  EXPECT_LT((hs.col((T - 1) * B + 1) - fresh).norm(), 1e-13);
}

// No pool and pools of 1, 2 and 3 threads (the steps in 1, 1, 2 and 3 blocks of sequences)
// give the same bits (float, a batch of 20, with a reset, at the encoder's hidden size).
TEST(Gru, BlocksOfSequencesGiveTheSameBitsOnAnyNumberOfThreads) {
  constexpr Index I = 24, H = 128, T = 9, B = 20;  // H as the VAE encoder's
  using MatF = Matrix<float>;
  struct Result {
    MatF hs, dx, dh0;
    Vector<float> grads;
  };
  const auto run = [&](ThreadPool* pool) {
    Rng rng(12);
    nn::ParameterArena<float> arena;
    nn::Gru<float> gru(arena, "gru", I, H, rng);
    const MatF x = random_matrix(I, T * B, rng).cast<float>();
    const MatF h0 = random_matrix(H, B, rng).cast<float>();
    const MatF g = random_matrix(H, T * B, rng).cast<float>();
    RowVector<float> masks = RowVector<float>::Ones(T * B);
    masks(4 * B + 6) = 0;
    Result r;
    nn::GruCache<float> cache;
    gru.forward(x, h0, masks, r.hs, cache, pool);
    gru.backward(g, cache, &r.dx, &r.dh0, 0, pool);
    r.grads = arena.grads();
    return r;
  };
  ASSERT_EQ(nn::Gru<float>::blocks_for(B, 3), 3);
  const Result alone = run(nullptr);
  for (const unsigned threads : {1U, 2U, 3U}) {
    ThreadPool pool(threads);
    const Result r = run(&pool);
    EXPECT_TRUE(r.hs == alone.hs) << threads << " threads";
    EXPECT_TRUE(r.dx == alone.dx) << threads << " threads";
    EXPECT_TRUE(r.dh0 == alone.dh0) << threads << " threads";
    EXPECT_TRUE(r.grads == alone.grads) << threads << " threads";
  }
}

TEST(Gru, RejectsInputsThatDoNotFitTheLayer) {
  Rng rng(7);
  Arena arena;
  nn::Gru<double> gru(arena, "gru", 3, 4, rng);
  Mat hs;
  nn::GruCache<double> cache;
  EXPECT_THROW(gru.forward(Mat::Zero(2, 6), Mat::Zero(4, 2), hs, cache), Error);  // input rows
  EXPECT_THROW(gru.forward(Mat::Zero(3, 5), Mat::Zero(4, 2), hs, cache), Error);  // T*B
  EXPECT_THROW(gru.forward(Mat::Zero(3, 6), Mat::Zero(3, 2), hs, cache), Error);  // hidden rows
  EXPECT_THROW(gru.forward(Mat::Zero(3, 6), Mat::Zero(4, 2), RowVector<double>::Ones(5), hs, cache),
               Error);  // masks
  Mat h = Mat::Zero(4, 2);
  EXPECT_THROW(gru.step(Mat::Zero(3, 3), h), Error);
  nn::GruCache<double> empty;
  EXPECT_THROW(gru.backward(Mat::Zero(4, 2), empty, nullptr, nullptr), Error);
}

TEST(Init, LinearAndGruDefaultsStayWithinTorchBounds) {
  Rng rng(8);
  Arena arena;
  nn::Linear<double> fc(arena, "fc", 64, 32, rng);
  nn::Gru<double> gru(arena, "gru", 10, 16, rng);
  EXPECT_LE(fc.weight().cwiseAbs().maxCoeff(), 1 / std::sqrt(64.0));
  EXPECT_LE(fc.bias().cwiseAbs().maxCoeff(), 1 / std::sqrt(64.0));
  EXPECT_GT(fc.weight().cwiseAbs().maxCoeff(), 0.9 / std::sqrt(64.0));  // fills the range
  EXPECT_LE(gru.weight_hh().cwiseAbs().maxCoeff(), 1 / std::sqrt(16.0));
  // U(-b, b) has variance b^2 / 3.
  const double var = fc.weight().squaredNorm() / static_cast<double>(fc.weight().size());
  EXPECT_NEAR(var, 1.0 / (3 * 64), 0.1 / (3 * 64));
}

TEST(Init, OrthogonalHasOrthonormalRowsOrColumnsTimesGain) {
  Rng rng(9);
  Mat tall(12, 5), wide(5, 12);
  nn::init::orthogonal(tall, 2.0, rng);
  nn::init::orthogonal(wide, 1.0, rng);
  EXPECT_LT((tall.transpose() * tall - 4.0 * Mat::Identity(5, 5)).norm(), 1e-12);
  EXPECT_LT((wide * wide.transpose() - Mat::Identity(5, 5)).norm(), 1e-12);
}

TEST(Init, NormcGivesEveryRowNormGainAndScaleMultiplies) {
  Rng rng(10);
  Mat w(6, 9);
  nn::init::normc(w, 0.01, rng);
  for (Index r = 0; r < w.rows(); ++r) EXPECT_NEAR(w.row(r).norm(), 0.01, 1e-15);
  const Mat before = w;
  nn::init::scale(w, 10.0);
  EXPECT_EQ(w, 10.0 * before);
  nn::init::constant(w, 0.25);
  EXPECT_EQ(w, Mat::Constant(6, 9, 0.25));
}

TEST(DiagGaussian, LogProbAndEntropyMatchClosedForm) {
  Arena arena;
  nn::DiagGaussian<double> pi(arena, "pi", 2, 0.5);
  Mat mean(2, 1), a(2, 1);
  mean << 0.1, -0.2;
  a << 0.6, 0.3;
  const double s = 0.5, lp_each = -0.5 * 1.0 - std::log(s) - 0.5 * std::log(2 * std::numbers::pi);
  EXPECT_NEAR(pi.log_prob(mean, a)(0), 2 * lp_each, 1e-12);
  EXPECT_NEAR(pi.entropy(), 2 * (0.5 + 0.5 * std::log(2 * std::numbers::pi) + std::log(s)), 1e-12);
  // min_std clamps sigma and stops the gradient there.
  Arena arena2;
  nn::DiagGaussian<double> clamped(arena2, "pi", 1, 1e-8, 1e-3);
  EXPECT_DOUBLE_EQ(clamped.stddev()(0), 1e-3);
  clamped.backward(Mat::Zero(1, 1), Mat::Ones(1, 1), RowVector<double>::Ones(1), 1.0, nullptr);
  EXPECT_EQ(arena2.grads()(0), 0.0);
}

TEST(Categorical, SamplesFollowTheProbabilitiesAndModeIsArgmax) {
  Mat logits(3, 1);
  logits << std::log(0.2), std::log(0.5), std::log(0.3);
  Rng rng(11);
  std::array<int, 3> counts{};
  const Mat many = logits.replicate(1, 20000);
  for (Index a : nn::Categorical<double>::sample(many, rng)) ++counts[static_cast<std::size_t>(a)];
  EXPECT_NEAR(counts[0] / 20000.0, 0.2, 0.015);
  EXPECT_NEAR(counts[1] / 20000.0, 0.5, 0.015);
  EXPECT_NEAR(counts[2] / 20000.0, 0.3, 0.015);
  EXPECT_EQ(nn::Categorical<double>::mode(logits)[0], 1);
  EXPECT_NEAR(nn::Categorical<double>::entropy(logits)(0),
              -(0.2 * std::log(0.2) + 0.5 * std::log(0.5) + 0.3 * std::log(0.3)), 1e-12);
  const std::vector<Index> bad{3};
  EXPECT_THROW((void)nn::Categorical<double>::log_prob(logits, bad), Error);
}

TEST(Gaussian, KlIsZeroForEqualDistributionsAndMatchesStandardNormalForm) {
  Rng rng(12);
  const Mat mu = random_matrix(4, 3, rng), lv = random_matrix(4, 3, rng);
  EXPECT_LT(nn::gaussian_kl<double>(mu, lv, mu, lv).cwiseAbs().maxCoeff(), 1e-15);
  // KL(q || N(0, I)) = -1/2 sum(1 + logvar - mu^2 - exp(logvar)).
  const RowVector<double> expected =
      -0.5 * (1 + lv.array() - mu.array().square() - lv.array().exp()).colwise().sum();
  const Mat zero = Mat::Zero(4, 3);
  EXPECT_LT((nn::gaussian_kl<double>(mu, lv, zero, zero) - expected).norm(), 1e-14);
}

TEST(Loss, ValuesOnAHandCase) {
  Mat p(1, 3), t(1, 3);
  p << 0.0, 2.0, -0.5;
  t << 0.5, 0.0, -0.5;
  EXPECT_DOUBLE_EQ(nn::mse_loss<double>(p, t), (0.25 + 4.0) / 3);
  EXPECT_DOUBLE_EQ(nn::smooth_l1_loss<double>(p, t), (0.125 + 1.5) / 3);
  EXPECT_THROW(nn::mse_loss<double>(p, Mat::Zero(3, 1)), Error);
}

}  // namespace
}  // namespace hyperx::test

// Finite-difference gradient checks (double precision) for every module with a hand-written
// backward pass, and for one composite: embeddings -> GRU with a reset -> heads -> KL + MSE.
#include <gtest/gtest.h>

#include <hyperx/nn.hpp>

#include "support/gradcheck.hpp"

namespace hyperx::test {
namespace {

using nn::Activation;
using Arena = nn::ParameterArena<double>;
using RowVec = RowVector<double>;

TEST(GradientCheck, LinearParametersAndInput) {
  Rng rng(1);
  Arena arena;
  nn::Linear<double> fc(arena, "fc", 5, 4, rng);
  Mat x = random_matrix(5, 3, rng);
  const Mat g = random_matrix(4, 3, rng);
  const auto loss = [&] { return weighted_sum(fc.forward(x), g); };
  Mat dx;
  fc.backward(x, g, &dx);
  expect_arena_gradients(arena, loss);
  expect_input_gradient("dL/dx", x, dx, loss);
}

class MlpGradient : public ::testing::TestWithParam<Activation> {};

TEST_P(MlpGradient, ParametersAndInputForEachActivation) {
  Rng rng(2);
  Arena arena;
  nn::Mlp<double> mlp(arena, "mlp", {6, 8, 7, 3}, GetParam(), rng, GetParam());
  Mat x = random_matrix(6, 4, rng, 2.0);
  const Mat g = random_matrix(3, 4, rng);
  const auto loss = [&] { return weighted_sum(mlp.forward(x), g); };
  nn::MlpCache<double> cache;
  mlp.forward(x, cache);
  Mat dx;
  mlp.backward(g, cache, &dx);
  expect_arena_gradients(arena, loss);
  expect_input_gradient("dL/dx", x, dx, loss);
}

INSTANTIATE_TEST_SUITE_P(Activations, MlpGradient,
                         ::testing::Values(Activation::Identity, Activation::ReLU, Activation::Tanh,
                                           Activation::ELU),
                         [](const auto& info) { return std::string(nn::to_string(info.param)); });

struct GruProblem {
  static constexpr Index I = 4, H = 5, T = 7, B = 3;
  Rng rng{3};
  Arena arena;
  nn::Gru<double> gru{arena, "gru", I, H, rng};
  Mat x = random_matrix(I, T* B, rng);
  Mat h0 = random_matrix(H, B, rng);
  Mat g = random_matrix(H, T* B, rng);
  RowVec masks = RowVec::Ones(T * B);

  GruProblem() {
    masks(3 * B + 1) = 0;  // sequence 1 starts a new task at t = 3
    masks(5 * B + 0) = 0;  // sequence 0 at t = 5
  }
  double loss() const {
    Mat hs;
    nn::GruCache<double> cache;
    gru.forward(x, h0, masks, hs, cache);
    return weighted_sum(hs, g);
  }
};

TEST(GradientCheck, GruThroughTimeWithResets) {
  GruProblem p;
  Mat hs, dx, dh0;
  nn::GruCache<double> cache;
  p.gru.forward(p.x, p.h0, p.masks, hs, cache);
  p.gru.backward(p.g, cache, &dx, &dh0);
  const auto loss = [&] { return p.loss(); };
  expect_arena_gradients(p.arena, loss);
  expect_input_gradient("dL/dx", p.x, dx, loss);
  expect_input_gradient("dL/dh0", p.h0, dh0, loss);
}

// On a pool of two threads a batch runs its steps in two blocks of sequences (19 in blocks of
// 9 and 10): the gradients through the blocks, their resets and the truncation are exact.
TEST(GradientCheck, GruInBlocksOfSequencesOnAPool) {
  constexpr Index I = 3, H = 4, T = 5, B = 19;
  ASSERT_EQ(nn::Gru<double>::blocks_for(B, 2), 2);
  Rng rng(31);
  Arena arena;
  nn::Gru<double> gru{arena, "gru", I, H, rng};
  Mat x = random_matrix(I, T * B, rng), h0 = random_matrix(H, B, rng);
  const Mat g = random_matrix(H, T * B, rng);
  RowVec masks = RowVec::Ones(T * B);
  masks(2 * B + 8) = 0;   // last sequence of the first block
  masks(3 * B + 9) = 0;   // first sequence of the second block
  masks(4 * B + 18) = 0;  // last sequence of the last block
  ThreadPool pool(2);
  const auto loss = [&] {
    Mat hs;
    nn::GruCache<double> cache;
    gru.forward(x, h0, masks, hs, cache, &pool);
    return weighted_sum(hs, g);
  };
  for (const Index truncate : {Index(0), Index(2)}) {
    SCOPED_TRACE(testing::Message() << "truncate = " << truncate);
    arena.zero_grad();
    Mat hs, dx, dh0;
    nn::GruCache<double> cache;
    gru.forward(x, h0, masks, hs, cache, &pool);
    gru.backward(g, cache, &dx, &dh0, truncate, &pool);
    if (truncate == 0) {
      expect_arena_gradients(arena, loss);
      expect_input_gradient("dL/dx", x, dx, loss);
      expect_input_gradient("dL/dh0", h0, dh0, loss);
    } else {
      // Truncated: each sequence alone (one block of one) gives the same gradients.
      const Mat blocked = arena.grads();
      arena.zero_grad();
      for (Index b = 0; b < B; ++b) {
        Mat xb(I, T), hsb, dxb, dh0b;
        RowVec mb(T);
        for (Index t = 0; t < T; ++t) {
          xb.col(t) = x.col(t * B + b);
          mb(t) = masks(t * B + b);
        }
        Mat gb(H, T);
        for (Index t = 0; t < T; ++t) gb.col(t) = g.col(t * B + b);
        nn::GruCache<double> cb;
        gru.forward(xb, h0.col(b), mb, hsb, cb);
        gru.backward(gb, cb, &dxb, &dh0b, truncate);
        for (Index t = 0; t < T; ++t)
          EXPECT_LT((dxb.col(t) - dx.col(t * B + b)).norm(), 1e-12) << "b " << b << " t " << t;
        EXPECT_LT((dh0b - dh0.col(b)).norm(), 1e-12) << "b " << b;
      }
      EXPECT_LT(relative_error(blocked, arena.grads()), 1e-12);
    }
  }
}

// Truncation every k steps must equal running each window of k steps on its own from the
// (fixed) state the previous window ended in, and summing those windows' gradients.
TEST(GradientCheck, GruTruncatedBackpropEqualsIndependentWindows) {
  GruProblem p;
  constexpr Index k = 3, B = GruProblem::B, T = GruProblem::T;
  Mat hs, dx, dh0;
  nn::GruCache<double> cache;
  p.gru.forward(p.x, p.h0, p.masks, hs, cache);
  p.gru.backward(p.g, cache, &dx, &dh0, k);
  const Mat truncated = p.arena.grads();

  p.arena.zero_grad();
  Mat dx_windows(GruProblem::I, T * B), dh0_first;
  for (Index t0 = 0; t0 < T; t0 += k) {
    const Index len = std::min(k, T - t0);
    const Mat start = t0 == 0 ? p.h0 : Mat(hs.middleCols((t0 - 1) * B, B));
    Mat hs_w, dx_w, dh0_w;
    nn::GruCache<double> cache_w;
    p.gru.forward(p.x.middleCols(t0 * B, len * B), start, p.masks.segment(t0 * B, len * B), hs_w,
                  cache_w);
    p.gru.backward(p.g.middleCols(t0 * B, len * B), cache_w, &dx_w, &dh0_w);
    dx_windows.middleCols(t0 * B, len * B) = dx_w;
    if (t0 == 0) dh0_first = dh0_w;
  }
  EXPECT_LT(relative_error(truncated, p.arena.grads()), 1e-12);
  EXPECT_LT(relative_error(dx, dx_windows), 1e-12);
  EXPECT_LT(relative_error(dh0, dh0_first), 1e-12);
}

TEST(GradientCheck, DiagGaussianLogProbAndEntropy) {
  Rng rng(4);
  Arena arena;
  nn::DiagGaussian<double> pi(arena, "pi", 3, 0.7);
  arena.values() = random_matrix(3, 1, rng, 0.5);  // distinct log-stds
  Mat mean = random_matrix(3, 5, rng);
  const Mat actions = random_matrix(3, 5, rng, 2.0);
  const RowVec w = random_matrix(1, 5, rng);
  const double entropy_coef = 0.3;
  // L = sum_b w_b log pi(a_b) + entropy_coef * sum_b H
  const auto loss = [&] {
    return (pi.log_prob(mean, actions).array() * w.array()).sum() + entropy_coef * 5 * pi.entropy();
  };
  Mat dmean;
  pi.backward(mean, actions, w, entropy_coef, &dmean);
  expect_arena_gradients(arena, loss);
  expect_input_gradient("dL/dmean", mean, dmean, loss);
}

TEST(GradientCheck, CategoricalLogProbAndEntropy) {
  Rng rng(5);
  Mat logits = random_matrix(4, 5, rng, 2.0);
  const std::vector<Index> actions{0, 3, 1, 2, 3};
  const RowVec w = random_matrix(1, 5, rng), v = random_matrix(1, 5, rng);
  using C = nn::Categorical<double>;
  const auto loss = [&] {
    return (C::log_prob(logits, actions).array() * w.array()).sum() +
           (C::entropy(logits).array() * v.array()).sum();
  };
  const Mat dlogits = C::backward(logits, actions, w, v);
  expect_input_gradient("dL/dlogits", logits, dlogits, loss);
}

TEST(GradientCheck, GaussianKlAllFourArguments) {
  Rng rng(6);
  Mat mu_q = random_matrix(5, 4, rng), lv_q = random_matrix(5, 4, rng);
  Mat mu_p = random_matrix(5, 4, rng), lv_p = random_matrix(5, 4, rng);
  const RowVec w = random_matrix(1, 4, rng);
  const auto loss = [&] {
    return (nn::gaussian_kl<double>(mu_q, lv_q, mu_p, lv_p).array() * w.array()).sum();
  };
  Mat d_mu_q, d_lv_q, d_mu_p, d_lv_p;
  nn::gaussian_kl_backward<double>(mu_q, lv_q, mu_p, lv_p, w, &d_mu_q, &d_lv_q, &d_mu_p, &d_lv_p);
  expect_input_gradient("dKL/dmu_q", mu_q, d_mu_q, loss);
  expect_input_gradient("dKL/dlogvar_q", lv_q, d_lv_q, loss);
  expect_input_gradient("dKL/dmu_p", mu_p, d_mu_p, loss);
  expect_input_gradient("dKL/dlogvar_p", lv_p, d_lv_p, loss);
}

TEST(GradientCheck, ReparameterisedSample) {
  Rng rng(7);
  Mat mu = random_matrix(5, 3, rng), logvar = random_matrix(5, 3, rng);
  const Mat g = random_matrix(5, 3, rng);
  Mat eps;
  const Rng start = rng;
  const auto loss = [&] {
    Rng same = start;  // the same eps for every evaluation
    Mat e;
    return weighted_sum(nn::gaussian_sample<double>(mu, logvar, same, e), g);
  };
  Rng draw = start;
  nn::gaussian_sample<double>(mu, logvar, draw, eps);
  Mat dmu, dlogvar;
  nn::gaussian_sample_backward<double>(logvar, eps, g, &dmu, &dlogvar);
  expect_input_gradient("dz/dmu", mu, dmu, loss);
  expect_input_gradient("dz/dlogvar", logvar, dlogvar, loss);
}

TEST(GradientCheck, MseAndSmoothL1) {
  Rng rng(8);
  Mat pred = random_matrix(3, 6, rng, 3.0);  // |pred - target| on both sides of 1
  const Mat target = random_matrix(3, 6, rng, 3.0);
  Mat grad;
  nn::mse_loss<double>(pred, target, &grad);
  expect_input_gradient("mse", pred, grad, [&] { return nn::mse_loss<double>(pred, target); });
  nn::smooth_l1_loss<double>(pred, target, &grad);
  expect_input_gradient("smooth_l1", pred, grad,
                        [&] { return nn::smooth_l1_loss<double>(pred, target); });
}

// The belief-encoder shape of VariBAD in miniature: per-input ReLU embeddings, a GRU over
// T = 7 steps with a task reset in the middle, mean and log-variance heads, then
//   L = sum_t KL(q_t || q_{t-1}) (q_{-1} = N(0, I)) + MSE(mean_t, target_t).
TEST(GradientCheck, CompositeEncoderKlAndMse) {
  constexpr Index T = 7, B = 2, S = 3, L = 4, H = 6;
  Rng rng(9);
  Arena arena;
  nn::Linear<double> embed_state(arena, "state_embed", S, 5, rng);
  nn::Linear<double> embed_reward(arena, "reward_embed", 1, 3, rng);
  nn::Gru<double> gru(arena, "gru", 8, H, rng);
  nn::Linear<double> head_mu(arena, "mu", H, L, rng), head_lv(arena, "logvar", H, L, rng);
  Mat states = random_matrix(S, T * B, rng), rewards = random_matrix(1, T * B, rng);
  const Mat target = random_matrix(L, T * B, rng);
  RowVec masks = RowVec::Ones(T * B);
  masks(4 * B + 1) = 0;

  struct Pass {
    Mat es, er, x, hs, mu, lv, mu_prev, lv_prev;
    RowVec kl;
    nn::GruCache<double> gru_cache;
  };
  const auto forward = [&](Pass& p) {
    p.es = embed_state.forward(states);
    p.er = embed_reward.forward(rewards);
    nn::activate(Activation::ReLU, p.es);
    nn::activate(Activation::ReLU, p.er);
    p.x.resize(8, T * B);
    p.x << p.es, p.er;
    gru.forward(p.x, Mat::Zero(H, B), masks, p.hs, p.gru_cache);
    p.mu = head_mu.forward(p.hs);
    p.lv = head_lv.forward(p.hs);
    // The previous posterior of step t is step t - 1's; before the first it is N(0, I).
    p.mu_prev = Mat::Zero(L, T * B);
    p.lv_prev = Mat::Zero(L, T * B);
    p.mu_prev.rightCols((T - 1) * B) = p.mu.leftCols((T - 1) * B);
    p.lv_prev.rightCols((T - 1) * B) = p.lv.leftCols((T - 1) * B);
    p.kl = nn::gaussian_kl<double>(p.mu, p.lv, p.mu_prev, p.lv_prev);
    return p.kl.sum() + nn::mse_loss<double>(p.mu, target);
  };
  const auto loss = [&] {
    Pass p;
    return forward(p);
  };

  Pass p;
  forward(p);
  Mat d_mu, d_lv, d_mu_prev, d_lv_prev, d_mse;
  nn::gaussian_kl_backward<double>(p.mu, p.lv, p.mu_prev, p.lv_prev, RowVec::Ones(T * B), &d_mu,
                                   &d_lv, &d_mu_prev, &d_lv_prev);
  d_mu.leftCols((T - 1) * B) += d_mu_prev.rightCols((T - 1) * B);
  d_lv.leftCols((T - 1) * B) += d_lv_prev.rightCols((T - 1) * B);
  nn::mse_loss<double>(p.mu, target, &d_mse);
  d_mu += d_mse;
  Mat dh_mu, dh_lv, dx;
  head_mu.backward(p.hs, d_mu, &dh_mu);
  head_lv.backward(p.hs, d_lv, &dh_lv);
  gru.backward(dh_mu + dh_lv, p.gru_cache, &dx, nullptr);
  Mat d_es = dx.topRows(5), d_er = dx.bottomRows(3), d_states, d_rewards;
  nn::activation_backward(Activation::ReLU, p.es, d_es);
  nn::activation_backward(Activation::ReLU, p.er, d_er);
  embed_state.backward(states, d_es, &d_states);
  embed_reward.backward(rewards, d_er, &d_rewards);

  expect_arena_gradients(arena, loss);
  expect_input_gradient("dL/dstates", states, d_states, loss);
  expect_input_gradient("dL/drewards", rewards, d_rewards, loss);
}

}  // namespace
}  // namespace hyperx::test

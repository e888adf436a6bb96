// The VariBAD belief model: exact gradients through the whole ELBO, the factorised grid
// against the naive one, padding, the buffer, acting vs sequence encoding, and learning.
#include <gtest/gtest.h>

#include <sstream>
#include <tuple>

#include <hyperx/env.hpp>
#include <hyperx/vae.hpp>

#include "support/gradcheck.hpp"

namespace hyperx::vae {
namespace {

using test::Mat;

VaeConfig small_config() {
  VaeConfig c;
  c.state_dim = 2;
  c.action_dim = 2;
  c.task_dim = 2;
  c.num_tasks = 3;
  c.action_embedding_size = 3;
  c.state_embedding_size = 4;
  c.reward_embedding_size = 2;
  c.encoder_layers_before_gru = {5};
  c.encoder_gru_hidden_size = 6;
  c.encoder_layers_after_gru = {4};
  c.latent_dim = 3;
  c.reward_decoder_layers = {5, 4};
  c.state_decoder_layers = {4};
  c.task_decoder_layers = {4};
  c.decode_task = true;
  c.task_pred_type = TaskPrediction::Id;
  c.vae_avg_elbo_terms = false;
  c.vae_avg_reconstruction_terms = true;
  return c;
}

template <class Scalar>
TrajectoryBatch<Scalar> random_batch(Index T, std::vector<Index> lengths, Rng& rng,
                                     Index state_dim = 2, Index action_dim = 2) {
  TrajectoryBatch<Scalar> b;
  const Index B = Index(lengths.size());
  b.lengths = lengths;
  b.prev_obs = Matrix<Scalar>::Zero(state_dim, T * B);
  b.next_obs = Matrix<Scalar>::Zero(state_dim, T * B);
  b.actions = Matrix<Scalar>::Zero(action_dim, T * B);
  b.rewards = Matrix<Scalar>::Zero(1, T * B);
  b.tasks = Matrix<Scalar>::Zero(2, B);
  for (Index j = 0; j < B; ++j) {
    b.task_ids.push_back(j % 3);
    b.tasks.col(j) << Scalar(rng.uniform(-1, 1)), Scalar(rng.uniform(-1, 1));
    for (Index t = 0; t < lengths[std::size_t(j)]; ++t) {
      const Index c = t * B + j;
      for (Index r = 0; r < state_dim; ++r) {
        b.prev_obs(r, c) = Scalar(rng.uniform(-1, 1));
        b.next_obs(r, c) = Scalar(rng.uniform(-1, 1));
      }
      for (Index r = 0; r < action_dim; ++r) b.actions(r, c) = Scalar(rng.uniform(-1, 1));
      b.rewards(0, c) = Scalar(rng.uniform(-2, 2));
    }
  }
  return b;
}

/// dELBO/dtheta against central differences of the ELBO with the same noise and plan.
void check_elbo_gradients(const VaeConfig& c, const std::vector<Index>& lengths, Index T) {
  VariBad<double> model(c, Index(lengths.size()), T, 11);
  Rng rng(5);
  const TrajectoryBatch<double> batch = random_batch<double>(T, lengths, rng);
  Mat eps(c.latent_dim, (T + 1) * Index(lengths.size()));
  for (Index i = 0; i < eps.size(); ++i) eps(i) = rng.normal();
  const auto plan = ElboPlan<double>::build(lengths, T, c, rng);
  model.elbo(batch, eps, plan, false);  // fixes the largest reward seen (target normalisation)
  model.parameters().zero_grad();
  const ElboLosses l = model.elbo(batch, eps, plan, true);
  EXPECT_GT(l.total, 0.0);
  // The ELBO sums dozens of terms, so rounding in L(theta +- h) is larger than in a single
  // module: a step of 1e-4 keeps it below the tolerance while the O(h^2) truncation error
  // stays near 1e-8.
  test::expect_arena_gradients(
      model.parameters(), [&] { return model.elbo(batch, eps, plan, false).total; }, 1e-4);
}

TEST(VaeGradient, WholeElboWithPaddingMatchesFiniteDifferences) {
  check_elbo_gradients(small_config(), {4, 2, 0}, 4);
}

TEST(VaeGradient, SubsampledElboWithAveragesMatchesFiniteDifferences) {
  VaeConfig c = small_config();
  c.vae_subsample_elbos = 3;
  c.vae_subsample_decodes = 2;
  c.vae_avg_elbo_terms = true;
  c.task_pred_type = TaskPrediction::Description;
  c.kl_over_trajectories = Reduction::Mean;
  c.input_prev_state = false;
  check_elbo_gradients(c, {4, 3, 4}, 4);
}

TEST(VaeGradient, NoActionInputsLikeTheGridWorldPreset) {
  VaeConfig c = small_config();
  c.action_embedding_size = 0;
  c.input_action = false;
  c.input_prev_state = false;
  c.decode_state = false;
  c.decode_task = false;
  c.encoder_layers_before_gru = {};
  c.encoder_layers_after_gru = {};
  check_elbo_gradients(c, {3, 3}, 3);
}

/// Treasure Mountain shapes (smaller T): the factorised grid equals the naive one.
TEST(VaeGrid, FactorisedEqualsNaiveInValuesAndGradients) {
  VaeConfig c;  // the Treasure Mountain defaults: latent 25, reward and state decoders [64, 32]
  c.state_dim = 4;
  c.action_dim = 2;
  const Index T = 20;
  const std::vector<Index> lengths{20, 20, 13, 20};
  VariBad<float> model(c, 4, T, 3);
  Rng rng(6);
  const auto batch = random_batch<float>(T, lengths, rng, 4, 2);
  Matrix<float> eps(c.latent_dim, (T + 1) * 4);
  for (Index i = 0; i < eps.size(); ++i) eps(i) = float(rng.normal());
  const auto plan = ElboPlan<float>::build(lengths, T, c, rng);
  model.parameters().zero_grad();
  const ElboLosses fast = model.elbo(batch, eps, plan, true, GridMode::Factorised);
  const Vector<float> g_fast = model.parameters().grads();
  model.parameters().zero_grad();
  const ElboLosses naive = model.elbo(batch, eps, plan, true, GridMode::Naive);
  const Vector<float> g_naive = model.parameters().grads();
  EXPECT_NEAR(fast.reward, naive.reward, 1e-5 * std::abs(naive.reward));
  EXPECT_NEAR(fast.state, naive.state, 1e-5 * std::abs(naive.state));
  EXPECT_NEAR(fast.total, naive.total, 1e-5 * std::abs(naive.total));
  EXPECT_LT((g_fast - g_naive).norm(), 1e-4 * g_naive.norm());
}

/// The decoder grid runs one shard per trajectory on a thread pool; the loss and every
/// gradient are bit-identical for any number of threads, and to the serial computation.
TEST(VaeGrid, ShardsOnAnyNumberOfThreadsGiveBitIdenticalResults) {
  VaeConfig c;  // the Treasure Mountain defaults
  c.state_dim = 4;
  c.action_dim = 2;
  const Index T = 20;
  // 9 trajectories: the encoder's GRU runs them in 1, 2 and 2 blocks on 1, 2 and 3 threads.
  const std::vector<Index> lengths{20, 20, 13, 20, 0, 7, 20, 5, 16};
  Rng rng(6);
  const auto batch = random_batch<float>(T, lengths, rng, 4, 2);
  Matrix<float> eps(c.latent_dim, (T + 1) * Index(lengths.size()));
  for (Index i = 0; i < eps.size(); ++i) eps(i) = float(rng.normal());
  const auto plan = ElboPlan<float>::build(lengths, T, c, rng);
  EXPECT_EQ(plan.decodes.shards(), Index(lengths.size()));  // one per trajectory

  const auto run = [&](ThreadPool* pool) {
    VariBad<float> model(c, 4, T, 3);
    model.set_thread_pool(pool);
    model.parameters().zero_grad();
    const ElboLosses l = model.elbo(batch, eps, plan, true);
    // The error bonus of 1,000 transitions, the same posterior sample on every pool.
    Rng brng(9);
    const auto cols = [&](Index rows) {
      Matrix<float> m(rows, 1000);
      for (Index i = 0; i < m.size(); ++i) m(i) = float(brng.uniform(-1, 1));
      return m;
    };
    Belief<float> posterior{cols(c.latent_dim), cols(c.latent_dim)};
    const RowVector<float> err =
        model.reconstruction_error(posterior, cols(4), cols(2), cols(1), cols(4));
    return std::make_tuple(l.total, Vector<float>(model.parameters().grads()), err);
  };
  const auto serial = run(nullptr);
  ASSERT_GT(std::get<1>(serial).norm(), 0.0f);
  ASSERT_GT(std::get<2>(serial).norm(), 0.0f);
  for (unsigned threads : {1u, 2u, 3u}) {
    ThreadPool pool(threads);
    const auto threaded = run(&pool);
    EXPECT_EQ(std::get<0>(threaded), std::get<0>(serial)) << threads << " threads";
    ASSERT_EQ(std::get<1>(threaded).size(), std::get<1>(serial).size());
    EXPECT_TRUE(std::get<1>(threaded) == std::get<1>(serial))
        << threads << " threads: gradients differ";
    EXPECT_TRUE(std::get<2>(threaded) == std::get<2>(serial))
        << threads << " threads: error bonus differs";
  }
}

TEST(VaeGrid, ShardsThatShareAColumnAreRejected) {
  VaeConfig c;
  c.state_dim = 4;
  c.action_dim = 2;
  VariBad<float> model(c, 4, 5, 3);
  auto& mlp = model.reward_decoder()->mlp();
  const Matrix<float> Z = Matrix<float>::Ones(c.latent_dim, 2);
  const Matrix<float> E = Matrix<float>::Ones(mlp.embed_dim(), 2);
  const Matrix<float> target = Matrix<float>::Zero(1, 2);
  DecodePairs<float> pairs;
  pairs.begin_shard();
  pairs.push(0, 0, 1.0f);
  pairs.begin_shard();
  pairs.push(0, 1, 1.0f);  // latent 0 again, in another shard
  Matrix<float> dZ = Matrix<float>::Zero(Z.rows(), Z.cols());
  try {
    mlp.weighted_mse(Z, E, target, pairs, &dZ, nullptr);
    FAIL() << "expected an error for shards sharing latent 0";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("shards 0 and 1 share latent 0"), std::string::npos)
        << e.what();
  }
}

TEST(VaeElbo, PaddedStepsContributeNothing) {
  const VaeConfig c = small_config();
  VariBad<double> model(c, 2, 5, 1);
  Rng rng(7);
  TrajectoryBatch<double> batch = random_batch<double>(5, {5, 2}, rng);
  Mat eps(c.latent_dim, 6 * 2);
  for (Index i = 0; i < eps.size(); ++i) eps(i) = rng.normal();
  const auto plan = ElboPlan<double>::build(batch.lengths, 5, c, rng);
  model.elbo(batch, eps, plan, false);
  model.parameters().zero_grad();
  const double before = model.elbo(batch, eps, plan, true).total;
  const Vector<double> grads = model.parameters().grads();
  for (Index t = 2; t < 5; ++t) {       // garbage in trajectory 1's padding
    batch.rewards(0, t * 2 + 1) = 0.5;  // small: the largest reward seen stays the same
    batch.next_obs.col(t * 2 + 1).setConstant(3.0);
    batch.actions.col(t * 2 + 1).setConstant(-1.0);
  }
  model.parameters().zero_grad();
  EXPECT_DOUBLE_EQ(model.elbo(batch, eps, plan, true).total, before);
  EXPECT_LT((model.parameters().grads() - grads).norm(), 1e-14);
}

TEST(VaeElbo, PlanCountsTermsAndDecodesPerTrajectory) {
  VaeConfig c = small_config();
  Rng rng(1);
  const auto plan = ElboPlan<double>::build({3, 1, 0}, 3, c, rng);
  EXPECT_EQ(plan.elbo_col.size(), 4u + 2u + 1u);  // t = 0..L
  EXPECT_EQ(plan.decodes.size(), 4 * 3 + 2 * 1);  // (L + 1) x L
  double w = 0;
  for (double x : plan.decodes.weight) w += x;
  EXPECT_NEAR(w, (4.0 + 2.0) / 3.0, 1e-12);  // sum over terms, mean over decodes and trajectories
}

TEST(TrajectoryBuffer, StoresFinishedMetaEpisodesInARingAndSamplesDistinctOnes) {
  TrajectoryBuffer<float> buf(3, 2, 4, 1, 1, 1);
  const RowVector<double> no = RowVector<double>::Zero(2);
  Matrix<float> s(1, 2), a(1, 2), r(1, 2), task(1, 2);
  for (int step = 0; step < 12; ++step) {
    s << float(step), float(100 + step);
    a = s;
    r = s;
    task << 7, 8;
    RowVector<double> done = no;
    if (step % 4 == 3) done(0) = 1;  // env 0: meta-episodes of 4 steps
    if (step % 2 == 1) done(1) = 1;  // env 1: of 2 steps
    buf.insert(s, a, r, s, done, task);
  }
  EXPECT_EQ(buf.size(), 3);  // 3 + 6 finished, capacity 3
  Rng rng(2);
  const auto batch = buf.sample(10, rng);
  EXPECT_EQ(batch.batch(), 3);
  std::set<float> firsts;
  for (Index b = 0; b < 3; ++b) firsts.insert(batch.rewards(0, b));
  EXPECT_EQ(firsts.size(), 3u);  // distinct trajectories
  for (Index b = 0; b < 3; ++b) {
    const Index len = batch.lengths[std::size_t(b)];
    EXPECT_TRUE(len == 2 || len == 4);
    for (Index t = len; t < 4; ++t) EXPECT_EQ(batch.rewards(0, t * 3 + b), 0.0f);  // zero padding
  }
  const auto running = buf.running();
  EXPECT_EQ(running.lengths, (std::vector<Index>{0, 0}));
  EXPECT_THROW(buf.insert(s, a, r, s, no, Matrix<float>::Zero(2, 2)), Error);
}

TEST(TrajectoryBuffer, GrowsWithUseAndACheckpointOfAGrownBufferRestoresIt) {
  // Capacity 300 of 2-step meta-episodes from 2 environments: the storage starts small and
  // doubles as trajectories arrive; a checkpoint taken after it grew loads into a fresh buffer
  // (which has not) and samples the same batches.
  const auto fill = [](TrajectoryBuffer<float>& buf, int steps) {
    Matrix<float> s(1, 2), task(1, 2);
    task << 1, 2;
    for (int step = 0; step < steps; ++step) {
      s << float(step), float(-step);
      RowVector<double> done = RowVector<double>::Constant(2, step % 2 == 1 ? 1.0 : 0.0);
      buf.insert(s, s, s, s, done, task);
    }
  };
  TrajectoryBuffer<float> grown(300, 2, 2, 1, 1, 1);
  fill(grown, 2 * 110);  // 220 finished meta-episodes: more than the first allocation
  EXPECT_EQ(grown.size(), 220);
  std::ostringstream out(std::ios::binary);
  {
    ArchiveWriter w(out);
    w("buffer", grown);
    w.finish();
  }
  TrajectoryBuffer<float> fresh(300, 2, 2, 1, 1, 1);
  {
    std::istringstream in(out.str(), std::ios::binary);
    ArchiveReader r(in);
    r("buffer", fresh);
    r.finish();
  }
  EXPECT_EQ(fresh.size(), 220);
  Rng a(3), b(3);
  const auto x = grown.sample(50, a), y = fresh.sample(50, b);
  EXPECT_EQ(x.rewards, y.rewards);
  EXPECT_EQ(x.lengths, y.lengths);
  // Both keep filling the same way, up to the capacity, and then overwrite the oldest.
  fill(grown, 2 * 200);
  fill(fresh, 2 * 200);
  EXPECT_EQ(grown.size(), 300);
  EXPECT_EQ(grown.sample(300, a).rewards, fresh.sample(300, b).rewards);
}

TEST(VaeEncoder, ActingStepByStepEqualsEncodingTheSequence) {
  VaeConfig c = small_config();
  VariBad<double> model(c, 2, 5, 3);
  Rng rng(8);
  const auto batch = random_batch<double>(5, {5, 5}, rng);
  EncoderCache<double> cache;
  Belief<double> seq;
  model.encoder().encode(batch.actions, batch.next_obs, batch.rewards, 2, cache, seq);
  Belief<double> b = model.encoder().prior(2);
  EXPECT_LT((b.mean - seq.mean.leftCols(2)).norm(), 1e-14);
  Mat h = Mat::Zero(c.encoder_gru_hidden_size, 2);
  for (Index t = 0; t < 5; ++t) {
    model.encoder().step(batch.actions.middleCols(t * 2, 2), batch.next_obs.middleCols(t * 2, 2),
                         batch.rewards.middleCols(t * 2, 2), h, b);
    EXPECT_LT((b.mean - seq.mean.middleCols((t + 1) * 2, 2)).norm(), 1e-12) << t;
    EXPECT_LT((b.logvar - seq.logvar.middleCols((t + 1) * 2, 2)).norm(), 1e-12) << t;
  }
}

TEST(VaeEncoder, ReEncodingRunningTrajectoriesGivesTheCurrentBeliefs) {
  VaeConfig c = small_config();
  VariBad<double> model(c, 2, 6, 4);
  Rng rng(9);
  Mat h = Mat::Zero(c.encoder_gru_hidden_size, 2);
  Belief<double> b;
  for (int t = 0; t < 3; ++t) {
    Mat s = test::random_matrix(2, 2, rng), a = test::random_matrix(2, 2, rng),
        r = test::random_matrix(1, 2, rng);
    model.buffer().insert(s, a, r, s, RowVector<double>::Zero(2), Mat::Zero(2, 2));
    model.encoder().step(a, s, r, h, b);
  }
  Belief<double> again;
  Mat h_again;
  model.encode_running(again, h_again);
  EXPECT_LT((again.mean - b.mean).norm(), 1e-12);
  EXPECT_LT((h_again - h).norm(), 1e-12);
}

TEST(VaeErrorBonus, EqualsTheLossOfEachTransitionUnderItsPosteriorSample) {
  VaeConfig c = small_config();
  c.decode_task = false;
  c.rew_loss_coeff = 0.7;
  c.state_loss_coeff = 1.3;
  VariBad<double> model(c, 3, 4, 5);
  Rng rng(10);
  const Belief<double> post{test::random_matrix(3, 3, rng), test::random_matrix(3, 3, rng)};
  const Mat s = test::random_matrix(2, 3, rng), a = test::random_matrix(2, 3, rng),
            s2 = test::random_matrix(2, 3, rng);
  const Mat r = test::random_matrix(1, 3, rng, 3.0);  // beyond 1: the targets are normalised
  Rng noise = model.rng();
  const RowVector<double> err = model.reconstruction_error(post, s, a, r, s2);
  // Expected, the plain way: the same noise, each transition's decoder input materialised.
  Mat eps(3, 3);
  for (Index i = 0; i < 9; ++i) eps(i) = noise.normal();
  const Mat z = (post.mean.array() + (0.5 * post.logvar.array()).exp() * eps.array()).matrix();
  TransitionEmbedding<double> re, se;
  model.reward_decoder()->embed(s, a, s2, re);
  model.state_decoder()->embed(s, a, s2, se);
  const Mat reward_target = r / model.max_reward_seen();
  EXPECT_DOUBLE_EQ(model.max_reward_seen(), r.cwiseAbs().maxCoeff());
  for (Index j = 0; j < 3; ++j) {
    DecodePairs<double> one;
    one.push(j, j, 1.0);
    const double rew = model.reward_decoder()->mlp().weighted_mse_naive(z, re.e, reward_target, one,
                                                                        nullptr, nullptr);
    const double st =
        model.state_decoder()->mlp().weighted_mse_naive(z, se.e, s2, one, nullptr, nullptr);
    EXPECT_NEAR(err(j), 0.7 * rew + 1.3 * st, 1e-12) << j;
  }
}

}  // namespace
}  // namespace hyperx::vae

// The HyperX bonuses: RND novelty falls where the predictor trained and stays high elsewhere,
// eq. (8) with an ensemble, a fixed prior, normalisation by hand, annealing, composition.
#include <gtest/gtest.h>

#include <hyperx/bonus.hpp>
#include <hyperx/vae/varibad.hpp>

#include "support/gradcheck.hpp"

namespace hyperx::bonus {
namespace {

using Mat = Matrix<float>;
NoBeliefModel* const no_model = nullptr;  // the wrappers under test need no belief model

BonusConfig small_config() {
  BonusConfig c;
  c.layers_rpf_prior = {32, 32};
  c.layers_rpf_predictor = {32, 32};
  c.rpf_output_dim = 16;
  c.rpf_embedding_dim = 16;
  c.lr_rpf = 1e-3;
  return c;
}

Mat uniform(Index rows, Index cols, double lo, double hi, Rng& rng) {
  Mat m(rows, cols);
  for (Index i = 0; i < m.size(); ++i) m(i) = float(rng.uniform(lo, hi));
  return m;
}

static_assert(BonusModel<HyperX<float>, float>);
static_assert(BonusModel<None<float>, float>);
static_assert(BonusModel<VariBadStateNovelty<float>, float>);
static_assert(!BonusModel<int, float>);

TEST(Rnd, BonusFallsWhereThePredictorTrainedAndStaysHighElsewhere) {
  RndEnsemble<float> rnd(small_config(), {2, 3}, 1);
  Rng rng(2);
  for (int i = 0; i < 600; ++i) rnd.update({uniform(2, 64, 0, 1, rng), uniform(3, 64, 0, 1, rng)});
  const RowVector<float> seen = rnd.bonus({uniform(2, 500, 0, 1, rng), uniform(3, 500, 0, 1, rng)});
  const RowVector<float> unseen =
      rnd.bonus({uniform(2, 500, 3, 4, rng), uniform(3, 500, 0, 1, rng)});
  std::printf("mean bonus: %.4g on the trained region, %.4g on an unseen one\n", seen.mean(),
              unseen.mean());
  EXPECT_GT(unseen.mean(), 20 * seen.mean());
}

TEST(Rnd, EnsembleBonusIsMeanPlusBetaVarianceMinusNoiseClampedAtZero) {
  BonusConfig c = small_config();
  c.rpf_ensemble_size = 3;
  c.rpf_beta = 0.7;
  Rng rng(3);
  const InputParts<float> x{uniform(2, 20, -1, 1, rng)};
  RndEnsemble<float> rnd(c, {2}, 4);
  const Mat e = rnd.errors(x);
  ASSERT_EQ(e.rows(), 3);
  const RowVector<float> mean = e.colwise().mean();
  const RowVector<float> var =
      ((e.rowwise() - mean).array().square().colwise().sum() / 2.0f).matrix();
  const RowVector<float> b = rnd.bonus(x);
  for (Index j = 0; j < 20; ++j) EXPECT_NEAR(b(j), mean(j) + 0.7f * var(j), 1e-4f * b(j));
  // sigma_A^2 above every error: the bonus is clamped at zero.
  c.rpf_aleatoric_noise = 2.0 * double((mean + 0.7f * var).maxCoeff());
  RndEnsemble<float> quiet(c, {2}, 4);
  EXPECT_EQ(quiet.bonus(x), RowVector<float>::Zero(20));
}

TEST(Rnd, ScoresInFixedShardsWithTheSameBitsOnAnyNumberOfThreads) {
  BonusConfig c = small_config();
  c.rpf_ensemble_size = 2;
  Rng rng(5);
  const Index n = 1000;  // 7 shards of 142-143 columns
  ASSERT_EQ(RndEnsemble<float>::score_shards(n), 7);
  ASSERT_EQ(RndEnsemble<float>::score_shards(100), 1);
  ASSERT_EQ(RndEnsemble<float>::score_shards(100000), RndEnsemble<float>::max_score_shards);
  const InputParts<float> x{uniform(2, n, -1, 1, rng), uniform(3, n, -1, 1, rng)};
  RndEnsemble<float> rnd(c, {2, 3}, 6);
  const Mat serial = rnd.errors(x);
  for (unsigned threads : {1u, 2u, 3u}) {
    ThreadPool pool(threads);
    rnd.set_thread_pool(&pool);
    EXPECT_EQ(rnd.errors(x), serial) << threads << " threads";
  }
  rnd.set_thread_pool(nullptr);
  // Every column is scored as that input alone (one shard of one column) would be.
  for (Index col : {Index(0), Index(141), Index(142), Index(143), Index(500), n - 1}) {
    const Mat alone = rnd.errors({x[0].col(col), x[1].col(col)});
    for (Index j = 0; j < 2; ++j)
      EXPECT_NEAR(serial(j, col), alone(j, 0), 1e-5f * alone(j, 0)) << "column " << col;
  }
}

TEST(Rnd, PriorIsScaledAndNeverChangesWhileThePredictorLearns) {
  BonusConfig c = small_config();
  RndEnsemble<float> scaled(c, {2, 3}, 5);
  c.rpf_init_weight_scale = 1.0;
  RndEnsemble<float> unscaled(c, {2, 3}, 5);
  EXPECT_LT(
      (scaled.prior_parameters().values() - 10.0f * unscaled.prior_parameters().values()).norm(),
      1e-5f);
  const Vector<float> before = scaled.prior_parameters().values();
  const Vector<float> predictor = scaled.predictor_parameters().values();
  Rng rng(6);
  float first = 0, last = 0;
  for (int i = 0; i < 50; ++i) {
    const float l = scaled.update({uniform(2, 32, 0, 1, rng), uniform(3, 32, 0, 1, rng)});
    if (i == 0) first = l;
    last = l;
  }
  EXPECT_EQ(scaled.prior_parameters().values(), before);
  EXPECT_NE(scaled.predictor_parameters().values(), predictor);
  EXPECT_LT(last, first);
  EXPECT_THROW((void)scaled.bonus({uniform(2, 4, 0, 1, rng)}), Error);  // missing the belief part
}

/// A bonus whose raw value is the step's reward: for testing the wrappers.
struct RewardAsBonus {
  static constexpr const char* name = "reward";
  RewardAsBonus(const BonusConfig&, const BonusDims&, std::uint64_t) {}
  static double weight(const BonusConfig&) { return 2.0; }
  static std::vector<std::string> part_names() { return {"reward_raw"}; }
  template <class Model>
  BonusValue<float> reward(const BonusBatch<float>& b, Model*, Rng&) {
    return {RowVector<float>(b.rewards), {{"reward_raw", RowVector<float>(b.rewards)}}};
  }
  int updates = 0;
  template <class Model>
  void update(double, Model*, Rng&) {
    ++updates;
  }
  template <class Archive>
  void serialize(Archive&) {}
};

BonusBatch<float> batch_of(const std::vector<float>& r, const std::vector<double>& done,
                           Index envs) {
  BonusBatch<float> b;
  b.num_envs = envs;
  b.rewards = Eigen::Map<const RowVector<float>>(r.data(), Index(r.size()));
  b.next_states = Mat::Zero(1, Index(r.size()));
  b.done = Eigen::Map<const RowVector<double>>(done.data(), Index(done.size()));
  return b;
}

TEST(Normalised, DividesByTheRunningStdOfTheBonusReturnClipsAndWeights) {
  BonusConfig c;
  c.gamma = 0.5;
  c.intrinsic_rew_clip_rewards = 3.0;
  Normalised<RewardAsBonus> n(c, {1, 1, 2}, 0);
  Rng rng(1);
  // Two environments, three steps; environment 0's meta-episode ends at step 1.
  const auto b = batch_of({1, 2, 3, 4, 5, 6}, {0, 0, 1, 0, 0, 0}, 2);
  const BonusValue<float> v = n.reward(b, no_model, rng);
  // By hand: returns per step (R0, R1): (1, 2), (0.5 + 3, 1 + 4) = (3.5, 5) then R0 restarts,
  // (0 + 5, 2.5 + 6) = (5, 8.5); the statistics merge each step's pair (sample variance).
  RunningMeanStd rms(1);
  for (const auto& pair : {std::pair{1.0, 2.0}, {3.5, 5.0}, {5.0, 8.5}}) {
    Matrix<double> m(1, 2);
    m << pair.first, pair.second;
    rms.update(m, RunningMeanStd::BatchVariance::Sample);
  }
  const double scale = 1.0 / std::sqrt(rms.var()(0) + 1e-8);
  for (Index j = 0; j < 6; ++j)
    EXPECT_NEAR(v.total(j), 2.0 * std::min(3.0, (j + 1) * scale), 1e-5) << j;
  EXPECT_NEAR(n.return_statistics().var()(0), rms.var()(0), 1e-12);
  ASSERT_EQ(v.parts.size(), 2u);
  EXPECT_EQ(v.parts[1].first, "reward");
}

TEST(Annealed, WeightFallsLinearlyToZeroAtNumFrames) {
  BonusConfig c;
  c.num_frames = 1000;
  Annealed<RewardAsBonus> a(c, {1, 1, 1}, 0);
  Rng rng(1);
  const auto b = batch_of({4}, {0}, 1);
  EXPECT_FLOAT_EQ(a.reward(b, no_model, rng).total(0), 4.0f);
  a.update(250, no_model, rng);
  EXPECT_FLOAT_EQ(a.reward(b, no_model, rng).total(0), 3.0f);
  a.update(1000, no_model, rng);
  EXPECT_FLOAT_EQ(a.reward(b, no_model, rng).total(0), 0.0f);
  a.update(2000, no_model, rng);
  EXPECT_EQ(a.weight(), 0.0);
  EXPECT_EQ(a.inner().updates, 3);
  c.anneal_exploration_bonus_weights = false;
  Annealed<RewardAsBonus> fixed(c, {1, 1, 1}, 0);
  fixed.update(900, no_model, rng);
  EXPECT_EQ(fixed.weight(), 1.0);
}

TEST(Sum, EqualsTheSumOfItsPartsAndReportsEach) {
  BonusConfig c;
  Sum<RewardAsBonus, Normalised<RewardAsBonus>> sum(c, {1, 1, 1}, 0);
  Normalised<RewardAsBonus> alone(c, {1, 1, 1}, 0);
  Rng rng(1);
  const auto b = batch_of({1, 2, 3}, {0, 0, 0}, 1);
  const BonusValue<float> v = sum.reward(b, no_model, rng);
  const BonusValue<float> n = alone.reward(b, no_model, rng);
  for (Index j = 0; j < 3; ++j) EXPECT_FLOAT_EQ(v.total(j), b.rewards(j) + n.total(j));
  EXPECT_EQ(v.parts.size(), 3u);  // reward_raw, reward_raw, reward
}

TEST(Compose, CombinatorsNestAndNameTheirPartsInTheOrderRewardReportsThem) {
  BonusConfig c;
  using Nested = Annealed<Normalised<Sum<RewardAsBonus, Normalised<RewardAsBonus>>>>;
  static_assert(BonusModel<Nested, float>);
  Nested nested(c, {1, 1, 1}, 0);
  Sum<RewardAsBonus, Normalised<RewardAsBonus>> sum(c, {1, 1, 1}, 0);
  Rng rng(3);
  const auto b = batch_of({1, 2, 3, 4}, {0, 0, 1, 0}, 1);
  const BonusValue<float> v = nested.reward(b, no_model, rng);
  std::vector<std::string> names;
  for (const auto& p : v.parts) names.push_back(p.first);
  EXPECT_EQ(names, Nested::part_names());
  EXPECT_EQ(names, (std::vector<std::string>{"reward_raw", "reward_raw", "reward", "normalised",
                                             "annealed_total"}));
  // A Sum has no weight of its own: the outer normalisation weighs it 1, so the total is the
  // sum divided by the std of its own discounted return.
  const BonusValue<float> inner = sum.reward(b, no_model, rng);
  Normalised<Sum<RewardAsBonus, Normalised<RewardAsBonus>>> by_hand(c, {1, 1, 1}, 0);
  const BonusValue<float> n = by_hand.reward(b, no_model, rng);
  const double scale = 1.0 / std::sqrt(by_hand.return_statistics().var()(0) + 1e-8);
  for (Index j = 0; j < 4; ++j) {
    EXPECT_NEAR(n.total(j), inner.total(j) * scale, 1e-5);
    EXPECT_FLOAT_EQ(v.total(j), n.total(j));  // annealing weight 1 before any update
  }
}

/// A belief model of its own that is not VariBAD: it scores a transition by its squared reward.
struct SquaredRewardModel {
  int calls = 0;
  RowVector<float> reconstruction_error(const vae::Belief<float>&, const Mat&, const Mat&,
                                        const Mat& rewards, const Mat&) {
    ++calls;
    return rewards.array().square().matrix();
  }
};

TEST(VaeError, AnyModelThatScoresTransitionsCarriesTheErrorBonus) {
  static_assert(ScoresTransitions<SquaredRewardModel, float>);
  static_assert(!ReplaysHyperStates<SquaredRewardModel, float>);
  SquaredRewardModel model;
  VaeError<float> error(BonusConfig{}, {1, 2, 1}, 0);
  Rng rng(4);
  const auto b = batch_of({1, -2, 3}, {0, 0, 0}, 1);
  const BonusValue<float> v = error.reward(b, &model, rng);
  EXPECT_EQ(model.calls, 1);
  EXPECT_FLOAT_EQ(v.total(1), 4.0f);
  EXPECT_EQ(v.parts.front().first, "vae_error_raw");
  // A novelty bonus beside it trains from its ring: the model replays nothing.
  BonusConfig c = small_config();
  c.rpf_batch_size = 4;
  HyperStateNovelty<float> novelty(c, {1, 2, 1}, 7);
  BonusBatch<float> nb = b;
  nb.next_states = uniform(1, 3, -1, 1, rng);
  nb.beliefs = {uniform(1, 3, -1, 1, rng), uniform(1, 3, -1, 1, rng)};
  novelty.reward(nb, &model, rng);
  EXPECT_EQ(novelty.seen().size(), 3);
  const Vector<float> p0 = novelty.rnd().predictor_parameters().values();
  novelty.update(0, &model, rng);
  EXPECT_NE(novelty.rnd().predictor_parameters().values(), p0);
}

TEST(HyperStateNovelty, RewardsHyperStatesAndTrainsFromTheBeliefModelsBuffer) {
  vae::VaeConfig vc;
  vc.state_dim = 2;
  vc.action_dim = 2;
  vc.task_dim = 2;
  vc.latent_dim = 3;
  vc.encoder_gru_hidden_size = 8;
  vae::VariBad<float> model(vc, 2, 5, 1);
  Rng rng(2);
  for (int t = 0; t < 10; ++t) {  // two meta-episodes of 5 steps per environment
    const Mat s = uniform(2, 2, -1, 1, rng), a = uniform(2, 2, -1, 1, rng),
              r = uniform(1, 2, -1, 1, rng);
    model.buffer().insert(s, a, r, s, RowVector<double>::Constant(2, t % 5 == 4 ? 1.0 : 0.0),
                          Mat::Zero(2, 2));
  }
  BonusConfig c = small_config();
  c.rpf_batch_size = 16;
  HyperX<float> hx(c, {2, 6, 2}, 3);
  BonusBatch<float> b;
  b.num_envs = 2;
  b.prev_states = uniform(2, 8, -1, 1, rng);
  b.actions = uniform(2, 8, -1, 1, rng);
  b.rewards = uniform(1, 8, -1, 1, rng);
  b.next_states = uniform(2, 8, -1, 1, rng);
  b.beliefs = {uniform(3, 8, -1, 1, rng), uniform(3, 8, -1, 1, rng)};
  b.done = RowVector<double>::Zero(8);
  const BonusValue<float> v = hx.reward(b, &model, rng);
  EXPECT_EQ(v.total.size(), 8);
  EXPECT_TRUE((v.total.array() > 0).all());
  std::vector<std::string> names;
  for (const auto& p : v.parts) names.push_back(p.first);
  EXPECT_EQ(names, (std::vector<std::string>{"hyperstate_raw", "hyperstate", "vae_error_raw",
                                             "vae_error", "annealed_total"}));
  EXPECT_EQ(names, HyperX<float>::part_names());  // the metrics' columns come from one place
  const Vector<float> before = hx.inner().part<0>().inner().rnd().predictor_parameters().values();
  hx.update(100, &model, rng);
  EXPECT_NE(hx.inner().part<0>().inner().rnd().predictor_parameters().values(), before);
}

TEST(HyperStateNovelty, WithoutABeliefModelTrainsFromItsRingOfSeenHyperStatesAtTheSetFrequency) {
  BonusConfig c = small_config();
  c.rpf_batch_size = 8;
  c.rpf_update_frequency = 2;
  c.size_rpf_buffer = 5;
  HyperStateNovelty<float> novelty(c, {2, 4, 1}, 7);
  Rng rng(8);
  EXPECT_THROW(novelty.update(0, no_model, rng), Error);  // nothing seen yet
  BonusBatch<float> b;
  b.num_envs = 1;
  b.next_states = uniform(2, 7, -1, 1, rng);
  b.beliefs = {uniform(2, 7, -1, 1, rng), uniform(2, 7, -1, 1, rng)};
  b.done = RowVector<double>::Zero(7);
  novelty.reward(b, no_model, rng);
  EXPECT_EQ(novelty.seen().size(), 5);  // a ring of 5: the oldest 2 were overwritten
  const Vector<float> p0 = novelty.rnd().predictor_parameters().values();
  novelty.update(0, no_model, rng);  // call 0: trains
  const Vector<float> p1 = novelty.rnd().predictor_parameters().values();
  novelty.update(0, no_model, rng);  // call 1: skipped (frequency 2)
  EXPECT_NE(p1, p0);
  EXPECT_EQ(novelty.rnd().predictor_parameters().values(), p1);
  novelty.update(0, no_model, rng);  // call 2: trains
  EXPECT_NE(novelty.rnd().predictor_parameters().values(), p1);
}

}  // namespace
}  // namespace hyperx::bonus

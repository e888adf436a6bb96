// PyTorch fixture for the VariBAD ELBO: given torch's parameters, batch and noise from
// tests/data/vae_elbo.json, VariBad<float>::elbo must reproduce the loss terms and the
// gradient of the total with respect to every parameter to 1e-5 (relative above 1). The
// fixture (written by tools/make_vae_fixture.py) computes the ELBO with the semantics of the
// authors' compute_loss, with padded steps masked for trajectories of unequal lengths.
// Tensors there are in torch's layout, (T, B, F) for a sequence and (out, in) for a weight,
// and are transposed here to hyperx's features x batch with time-major columns t * B + b.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/fixture.hpp"

#include <hyperx/vae.hpp>

namespace {

using namespace hyperx::test::fixture;

using hyperx::Index;
using Mat = hyperx::Matrix<float>;
using Vec = hyperx::Vector<float>;
namespace vae = hyperx::vae;

/// fixture::matches, folding the worst scaled error into `case_worst`.
testing::AssertionResult matches(const std::string& what, const Mat& got, const Mat& want,
                                 double& case_worst) {
  double worst = 0;
  testing::AssertionResult r = hyperx::test::fixture::matches(what, got, want, &worst);
  case_worst = std::max(case_worst, worst);
  return r;
}

std::vector<Index> widths(const Json& j) { return j.get<std::vector<Index>>(); }

/// The fixture's configuration; every field the ELBO depends on must be present.
vae::VaeConfig config_from(const Json& j) {
  vae::VaeConfig c;
  hyperx::test::fixture::read_encoder_sizes(j, c);
  c.task_dim = j.at("task_dim").get<Index>();
  c.num_tasks = j.at("num_tasks").get<Index>();
  c.decode_reward = j.at("decode_reward").get<bool>();
  c.decode_state = j.at("decode_state").get<bool>();
  c.decode_task = j.at("decode_task").get<bool>();
  c.reward_decoder_layers = widths(j.at("reward_decoder_layers"));
  c.state_decoder_layers = widths(j.at("state_decoder_layers"));
  c.task_decoder_layers = widths(j.at("task_decoder_layers"));
  c.input_prev_state = j.at("input_prev_state").get<bool>();
  c.input_action = j.at("input_action").get<bool>();
  const auto pred = j.at("task_pred_type").get<std::string>();
  require(pred == "task_id" || pred == "task_description", "unknown task_pred_type " + pred);
  c.task_pred_type = pred == "task_id" ? vae::TaskPrediction::Id : vae::TaskPrediction::Description;
  c.rew_loss_coeff = j.at("rew_loss_coeff").get<double>();
  c.state_loss_coeff = j.at("state_loss_coeff").get<double>();
  c.task_loss_coeff = j.at("task_loss_coeff").get<double>();
  c.kl_weight = j.at("kl_weight").get<double>();
  c.normalise_rew_targets = j.at("normalise_rew_targets").get<bool>();
  c.vae_avg_elbo_terms = j.at("vae_avg_elbo_terms").get<bool>();
  c.vae_avg_reconstruction_terms = j.at("vae_avg_reconstruction_terms").get<bool>();
  // The fixture sums KL and task terms over trajectories, as the reference does.
  require(j.at("kl_over_trajectories").get<std::string>() == "sum", "expected KL summed");
  require(j.at("task_loss_over_trajectories").get<std::string>() == "sum",
          "expected task loss summed");
  c.kl_over_trajectories = vae::Reduction::Sum;
  c.task_loss_over_trajectories = vae::Reduction::Sum;
  return c;  // no subsampling (the defaults), no truncated BPTT
}

vae::TrajectoryBatch<float> batch_from(const Json& c, const vae::VaeConfig& config) {
  vae::TrajectoryBatch<float> b;
  b.lengths = c.at("lengths").get<std::vector<Index>>();
  b.prev_obs = sequence(c.at("prev_obs"));
  b.next_obs = sequence(c.at("next_obs"));
  b.actions = sequence(c.at("actions"));
  b.rewards = sequence(c.at("rewards"));
  if (config.decode_task && config.task_pred_type == vae::TaskPrediction::Id)
    b.task_ids = c.at("task_ids").get<std::vector<Index>>();
  if (config.decode_task && config.task_pred_type == vae::TaskPrediction::Description)
    b.tasks = batch(c.at("tasks"));
  require(b.batch() == c.at("batch").get<Index>() && b.steps() == c.at("steps").get<Index>(),
          "the fixture's batch and steps disagree with its tensors");
  return b;
}

using hyperx::test::fixture::load_parameters;

const Json& find_case(const Json& cases, const std::string& name) {
  for (const auto& c : cases)
    if (c.at("name").get<std::string>() == name) return c;
  throw std::runtime_error("vae_elbo.json has no case " + name);
}

/// Every loss term of `l` against the fixture's.
void expect_losses(const vae::ElboLosses& l, const Json& want, const std::string& what,
                   double& worst) {
  const std::pair<const char*, double> terms[] = {
      {"reward", l.reward}, {"state", l.state}, {"task", l.task}, {"kl", l.kl}, {"total", l.total}};
  for (const auto& [name, value] : terms)
    EXPECT_TRUE(matches(what + "." + name, Mat::Constant(1, 1, static_cast<float>(value)),
                        Mat::Constant(1, 1, want.at(name).get<float>()), worst));
}

/// One case: the ELBO with gradients on the factorised grid (the default) and on the naive
/// one, and without gradients, all against torch.
void check_case(const std::string& name) {
  const Json f = load_fixture("vae_elbo.json", "tools/make_vae_fixture.py");
  const Json& c = find_case(f.at("cases"), name);
  const vae::VaeConfig config = config_from(c.at("config"));
  const vae::TrajectoryBatch<float> data = batch_from(c, config);
  const Index B = data.batch(), T = data.steps();
  const Mat eps = sequence(c.at("eps"));
  ASSERT_EQ(eps.rows(), config.latent_dim);
  ASSERT_EQ(eps.cols(), (T + 1) * B);
  vae::VariBad<float> model(config, B, T, 0);
  auto& arena = model.parameters();
  load_parameters(arena, c.at("params"));
  hyperx::Rng rng(0);  // unused: without subsampling the plan is deterministic
  const auto plan = vae::ElboPlan<float>::build(data.lengths, T, config, rng);

  double worst = 0;
  const auto check_grads = [&](const std::string& what) {
    for (const auto& entry : arena.entries())
      EXPECT_TRUE(matches(what + ".d" + entry.name, arena.grad(entry.param),
                          parameter(c.at("grads").at(entry.name)), worst));
  };
  // The first call sees the batch's rewards: the largest |r| (at least 1) normalises targets.
  const vae::ElboLosses factorised = model.elbo(data, eps, plan, true);
  EXPECT_DOUBLE_EQ(model.max_reward_seen(),
                   std::max(1.0, double(data.rewards.cwiseAbs().maxCoeff())));
  expect_losses(factorised, c.at("losses"), name, worst);
  check_grads(name);

  arena.zero_grad();
  const vae::ElboLosses naive = model.elbo(data, eps, plan, true, vae::GridMode::Naive);
  expect_losses(naive, c.at("losses"), name + ".naive", worst);
  check_grads(name + ".naive");

  arena.zero_grad();
  const vae::ElboLosses values = model.elbo(data, eps, plan, false);
  expect_losses(values, c.at("losses"), name + ".no_backward", worst);
  EXPECT_EQ(arena.grads().cwiseAbs().maxCoeff(), 0.0f) << "elbo(..., false) wrote gradients";

  std::ostringstream text;
  text << std::scientific << std::setprecision(2) << worst;
  testing::Test::RecordProperty("worst_scaled_error", text.str());
  std::cout << "[ vae_elbo ] " << name << ": worst scaled deviation from torch " << text.str()
            << " (tolerance " << kTolerance << ")\n";
}

TEST(TorchFixture, VaeElboEqualLengthsWithSumsAndTaskIdMatchesTorch) {
  check_case("equal_lengths_sums");
}

TEST(TorchFixture, VaeElboTreasureMountainAveragesAndNormalisedRewardsMatchTorch) {
  check_case("treasure_mountain_avgs");
}

TEST(TorchFixture, VaeElboUnequalLengthsMasksPaddingLikeTorch) {
  check_case("unequal_lengths_masked");
}

}  // namespace

// PyTorch fixtures: each module, given torch's parameters and inputs from tests/data/*.json,
// must reproduce torch's outputs and autograd gradients in float to 1e-5 (relative above 1).
// The fixtures are written by tools/make_fixtures.py; tensors there are in torch's layout,
// (B, F) for a batch and (T, B, F) for a sequence, and are transposed here to hyperx's
// features x batch with time-major columns t * B + b.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/fixture.hpp"

#include <hyperx/nn/activation.hpp>
#include <hyperx/nn/categorical.hpp>
#include <hyperx/nn/diag_gaussian.hpp>
#include <hyperx/nn/gaussian.hpp>
#include <hyperx/nn/gru.hpp>
#include <hyperx/nn/linear.hpp>
#include <hyperx/nn/loss.hpp>
#include <hyperx/nn/mlp.hpp>
#include <hyperx/nn/parameter_arena.hpp>
#include <hyperx/optim/adam.hpp>

namespace {

using namespace hyperx::test::fixture;

using hyperx::Index;
using Mat = hyperx::Matrix<float>;
using Vec = hyperx::Vector<float>;
using RowVec = hyperx::RowVector<float>;
using Arena = hyperx::nn::ParameterArena<float>;

/// Reset masks (T, B) as 1 x TB, entry t * B + b.
RowVec masks(const Json& j) { return batch(j).reshaped(1, Eigen::AutoSize); }

using hyperx::test::fixture::matches;  // the matrix comparison, beside the scalar one below

testing::AssertionResult matches(const std::string& what, float got, float want) {
  return matches(what, Mat::Constant(1, 1, got), Mat::Constant(1, 1, want));
}

/// Copies the fixture's parameters into every arena entry "<prefix>.<name>", requiring a
/// one-to-one match so a renamed or missing tensor cannot go unnoticed.
void load_parameters(Arena& arena, const std::string& prefix, const Json& params) {
  require(arena.entries().size() == params.size(),
          "the fixture has " + std::to_string(params.size()) + " tensors, the arena " +
              std::to_string(arena.entries().size()));
  for (const auto& entry : arena.entries()) {
    require(entry.name.rfind(prefix + ".", 0) == 0, "unexpected arena entry " + entry.name);
    const Mat value = parameter(params.at(entry.name.substr(prefix.size() + 1)));
    require(value.rows() == entry.param.rows && value.cols() == entry.param.cols,
            entry.name + ": the fixture's shape differs from the arena's");
    arena.value(entry.param) = value;
  }
  arena.zero_grad();
}

/// Every arena gradient "<prefix>.<name>" against grads[name].
void expect_gradients(const Arena& arena, const std::string& prefix, const Json& grads,
                      const std::string& what) {
  for (const auto& entry : arena.entries()) {
    const std::string name = entry.name.substr(prefix.size() + 1);
    EXPECT_TRUE(matches(what + ".d" + name, arena.grad(entry.param), parameter(grads.at(name))));
  }
}

const Json& find_case(const Json& cases, const std::string& key, const std::string& value) {
  for (const auto& c : cases)
    if (c.at(key).get<std::string>() == value) return c;
  throw std::runtime_error("the fixture has no case with " + key + " = " + value);
}

TEST(TorchFixture, LinearForwardBackwardMatchesTorch) {
  const Json f = load_fixture("linear.json");
  Arena arena;
  hyperx::Rng rng(0);
  hyperx::nn::Linear<float> layer(arena, "fc", f.at("in_features").get<Index>(),
                                  f.at("out_features").get<Index>(), rng);
  layer.weight() = matrix(f.at("weight"));
  layer.bias() = vector(f.at("bias"));
  arena.zero_grad();
  const Mat x = batch(f.at("x"));
  const Mat y = layer.forward(x);
  Mat dx;
  layer.backward(x, batch(f.at("G")), &dx);
  EXPECT_TRUE(matches("linear.y", y, batch(f.at("y"))));
  EXPECT_TRUE(matches("linear.dweight", layer.weight_grad(), matrix(f.at("dweight"))));
  EXPECT_TRUE(matches("linear.dbias", layer.bias_grad(), vector(f.at("dbias"))));
  EXPECT_TRUE(matches("linear.dx", dx, batch(f.at("dx"))));
}

/// One MLP case: forward output, every parameter gradient and dx.
void check_mlp(const std::string& activation) {
  const Json f = load_fixture("mlp.json");
  const Json& c = find_case(f.at("cases"), "activation", activation);
  const std::string what = "mlp_" + activation;
  Arena arena;
  hyperx::Rng rng(0);
  hyperx::nn::Mlp<float> mlp(
      arena, "mlp", c.at("widths").get<std::vector<Index>>(),
      hyperx::nn::activation_from_string(activation), rng,
      hyperx::nn::activation_from_string(f.at("output_activation").get<std::string>()));
  load_parameters(arena, "mlp", c.at("params"));
  const Mat x = batch(c.at("x"));
  hyperx::nn::MlpCache<float> cache;
  const Mat y = mlp.forward(x, cache);
  Mat dx;
  mlp.backward(batch(c.at("G")), cache, &dx);
  EXPECT_TRUE(matches(what + ".y", y, batch(c.at("y"))));
  EXPECT_TRUE(matches(what + ".y_inference", mlp.forward(x), batch(c.at("y"))));
  expect_gradients(arena, "mlp", c.at("grads"), what);
  EXPECT_TRUE(matches(what + ".dx", dx, batch(c.at("dx"))));
}

TEST(TorchFixture, MlpTanhMatchesTorch) { check_mlp("tanh"); }
TEST(TorchFixture, MlpReluMatchesTorch) { check_mlp("relu"); }
TEST(TorchFixture, MlpEluMatchesTorch) { check_mlp("elu"); }

/// A GRU with torch's parameters from gru.json.
struct GruFixture {
  Json f = load_fixture("gru.json");
  Arena arena;
  hyperx::Rng rng{0};
  hyperx::nn::Gru<float> gru{arena, "gru", f.at("input_size").get<Index>(),
                             f.at("hidden_size").get<Index>(), rng};
  GruFixture() { load_parameters(arena, "gru", f.at("params")); }
};

/// One sequence case: h_1..h_T, dx, dh0 and the four parameter gradients. With
/// `without_masks` the case (all masks 1) is also run through the overload without masks.
void check_gru_sequence(const std::string& name, bool without_masks = false) {
  GruFixture g;
  const Json& c = find_case(g.f.at("cases"), "name", name);
  const std::string what = "gru_" + name;
  const Mat x = sequence(g.f.at("x"));
  const Mat h0 = batch(g.f.at("h0"));
  const Mat dhs = sequence(g.f.at("G"));
  const RowVec m = masks(c.at("masks"));
  const Index truncate = c.at("truncate").get<Index>();
  Mat hs, dx, dh0;
  hyperx::nn::GruCache<float> cache;
  g.gru.forward(x, h0, m, hs, cache);
  g.gru.backward(dhs, cache, &dx, &dh0, truncate);
  EXPECT_TRUE(matches(what + ".hs", hs, sequence(c.at("hs"))));
  EXPECT_TRUE(matches(what + ".dx", dx, sequence(c.at("dx"))));
  EXPECT_TRUE(matches(what + ".dh0", dh0, batch(c.at("dh0"))));
  expect_gradients(g.arena, "gru", c.at("grads"), what);
  if (!without_masks) return;
  ASSERT_TRUE((m.array() == 1.0f).all()) << name << " has resets";
  g.arena.zero_grad();
  g.gru.forward(x, h0, hs, cache);
  g.gru.backward(dhs, cache, &dx, &dh0, truncate);
  EXPECT_TRUE(matches(what + ".no_mask.hs", hs, sequence(c.at("hs"))));
  EXPECT_TRUE(matches(what + ".no_mask.dx", dx, sequence(c.at("dx"))));
  EXPECT_TRUE(matches(what + ".no_mask.dh0", dh0, batch(c.at("dh0"))));
  expect_gradients(g.arena, "gru", c.at("grads"), what + ".no_mask");
}

TEST(TorchFixture, GruSequenceWithResetsMatchesTorch) { check_gru_sequence("resets"); }
TEST(TorchFixture, GruSequenceWithoutResetsMatchesTorch) { check_gru_sequence("no_resets", true); }
TEST(TorchFixture, GruTruncatedBpttEvery2StepsWithResetsMatchesTorch) {
  check_gru_sequence("truncated_k2_resets");
}
TEST(TorchFixture, GruTruncatedBpttEvery3StepsMatchesTorch) {
  check_gru_sequence("truncated_k3", true);
}

TEST(TorchFixture, GruStepMatchesTorch) {
  GruFixture g;
  const Json& s = g.f.at("step");
  Mat h = batch(s.at("h"));
  g.gru.step(batch(s.at("x")), h);
  EXPECT_TRUE(matches("gru_step.h_next", h, batch(s.at("h_next"))));
}

TEST(TorchFixture, AdamFiveStepsMatchTorch) {
  const Json f = load_fixture("adam.json");
  hyperx::optim::AdamOptions options;
  options.lr = f.at("lr").get<double>();
  options.beta1 = f.at("beta1").get<double>();
  options.beta2 = f.at("beta2").get<double>();
  options.eps = f.at("eps").get<double>();
  Vec theta = vector(f.at("initial"));
  hyperx::optim::Adam<float> adam(theta.size(), options);
  const Json& grads = f.at("grads");
  const Json& params = f.at("params");
  require(grads.size() == params.size() && !grads.empty(), "adam.json: grads and params differ");
  for (std::size_t k = 0; k < grads.size(); ++k) {
    adam.step(theta, vector(grads.at(k)));
    EXPECT_TRUE(
        matches("adam.params_after_step_" + std::to_string(k + 1), theta, vector(params.at(k))));
  }
}

TEST(TorchFixture, MseLossMatchesTorch) {
  const Json c = load_fixture("losses.json").at("mse");
  Mat grad;
  const float value =
      hyperx::nn::mse_loss<float>(batch(c.at("pred")), batch(c.at("target")), &grad);
  EXPECT_TRUE(matches("mse.value", value, c.at("value").get<float>()));
  EXPECT_TRUE(matches("mse.grad", grad, batch(c.at("grad"))));
}

TEST(TorchFixture, SmoothL1LossBothBranchesMatchTorch) {
  const Json c = load_fixture("losses.json").at("smooth_l1");
  ASSERT_EQ(c.at("beta").get<double>(), 1.0);  // hyperx's smooth_l1_loss has beta = 1
  Mat grad;
  const float value =
      hyperx::nn::smooth_l1_loss<float>(batch(c.at("pred")), batch(c.at("target")), &grad);
  EXPECT_TRUE(matches("smooth_l1.value", value, c.at("value").get<float>()));
  EXPECT_TRUE(matches("smooth_l1.grad", grad, batch(c.at("grad"))));
}

TEST(TorchFixture, GaussianKlMatchesTorch) {
  const Json c = load_fixture("losses.json").at("gaussian_kl");
  const Mat mu_q = batch(c.at("mu_q")), logvar_q = batch(c.at("logvar_q"));
  const Mat mu_p = batch(c.at("mu_p")), logvar_p = batch(c.at("logvar_p"));
  const RowVec kl = hyperx::nn::gaussian_kl<float>(mu_q, logvar_q, mu_p, logvar_p);
  Mat dmu_q, dlogvar_q, dmu_p, dlogvar_p;
  hyperx::nn::gaussian_kl_backward<float>(mu_q, logvar_q, mu_p, logvar_p, row(c.at("w")), &dmu_q,
                                          &dlogvar_q, &dmu_p, &dlogvar_p);
  EXPECT_TRUE(matches("gaussian_kl.kl", kl, row(c.at("kl"))));
  EXPECT_TRUE(matches("gaussian_kl.dmu_q", dmu_q, batch(c.at("dmu_q"))));
  EXPECT_TRUE(matches("gaussian_kl.dlogvar_q", dlogvar_q, batch(c.at("dlogvar_q"))));
  EXPECT_TRUE(matches("gaussian_kl.dmu_p", dmu_p, batch(c.at("dmu_p"))));
  EXPECT_TRUE(matches("gaussian_kl.dlogvar_p", dlogvar_p, batch(c.at("dlogvar_p"))));
}

TEST(TorchFixture, DiagGaussianLogProbEntropyAndGradientsMatchTorch) {
  const Json c = load_fixture("distributions.json").at("normal");
  const Mat mean = batch(c.at("mean")), actions = batch(c.at("actions"));
  Arena arena;
  hyperx::nn::DiagGaussian<float> pi(arena, "pi", mean.rows());
  pi.log_std() = vector(c.at("log_std"));
  arena.zero_grad();
  const RowVec entropy = row(c.at("entropy"));
  EXPECT_TRUE(matches("normal.log_prob", pi.log_prob(mean, actions), row(c.at("log_prob"))));
  // hyperx's entropy is per sample and state-independent; torch's is the same in every column.
  EXPECT_TRUE(matches("normal.entropy", RowVec::Constant(entropy.size(), pi.entropy()), entropy));
  Mat dmean;
  pi.backward(mean, actions, row(c.at("dlogp")), c.at("dentropy").get<float>(), &dmean);
  EXPECT_TRUE(matches("normal.dmean", dmean, batch(c.at("dmean"))));
  ASSERT_EQ(arena.entries().size(), 1u);
  EXPECT_TRUE(
      matches("normal.dlog_std", arena.grad(arena.entries()[0].param), vector(c.at("dlog_std"))));
}

TEST(TorchFixture, CategoricalLogProbEntropyAndGradientsMatchTorch) {
  using Cat = hyperx::nn::Categorical<float>;
  const Json c = load_fixture("distributions.json").at("categorical");
  const Mat logits = batch(c.at("logits"));
  const auto actions = c.at("actions").get<std::vector<Index>>();
  EXPECT_TRUE(
      matches("categorical.log_prob", Cat::log_prob(logits, actions), row(c.at("log_prob"))));
  EXPECT_TRUE(matches("categorical.entropy", Cat::entropy(logits), row(c.at("entropy"))));
  const Mat dlogits = Cat::backward(logits, actions, row(c.at("dlogp")), row(c.at("dentropy")));
  EXPECT_TRUE(matches("categorical.dlogits", dlogits, batch(c.at("dlogits"))));
}

}  // namespace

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

using hyperx::Index;
using Json = nlohmann::json;
using Mat = hyperx::Matrix<float>;
using Vec = hyperx::Vector<float>;
using RowVec = hyperx::RowVector<float>;
using Arena = hyperx::nn::ParameterArena<float>;

constexpr double kTolerance = 1e-5;

void require(bool condition, const std::string& message) {
  if (!condition) throw std::runtime_error(message);
}

/// Parses tests/data/<file>. A missing or malformed fixture throws, which fails the test.
Json load_fixture(const std::string& file) {
  const std::string path = std::string(HYPERX_TEST_DATA_DIR) + "/" + file;
  std::ifstream in(path);
  require(in.good(), "cannot open fixture " + path +
                         " (regenerate with /usr/bin/python3 tools/make_fixtures.py)");
  return Json::parse(in);
}

/// A (rows, cols) nested list as a rows x cols matrix.
Mat matrix(const Json& j) {
  require(j.is_array() && !j.empty() && j.at(0).is_array(), "expected a non-empty 2-D list");
  const auto rows = j.size(), cols = j.at(0).size();
  Mat m(static_cast<Index>(rows), static_cast<Index>(cols));
  for (std::size_t r = 0; r < rows; ++r) {
    require(j.at(r).size() == cols, "ragged 2-D list");
    for (std::size_t c = 0; c < cols; ++c)
      m(static_cast<Index>(r), static_cast<Index>(c)) = j.at(r).at(c).get<float>();
  }
  return m;
}

/// A 1-D list as a column vector.
Vec vector(const Json& j) {
  require(j.is_array() && !j.empty() && !j.at(0).is_array(), "expected a non-empty 1-D list");
  Vec v(static_cast<Index>(j.size()));
  for (std::size_t i = 0; i < j.size(); ++i) v(static_cast<Index>(i)) = j.at(i).get<float>();
  return v;
}

RowVec row(const Json& j) { return vector(j).transpose(); }

/// A torch batch (B, F) as F x B.
Mat batch(const Json& j) { return matrix(j).transpose(); }

/// A torch sequence (T, B, F) as F x TB, column t * B + b.
Mat sequence(const Json& j) {
  require(j.is_array() && !j.empty(), "expected a non-empty 3-D list");
  const Index T = static_cast<Index>(j.size());
  const Mat first = batch(j.at(0));
  const Index F = first.rows(), B = first.cols();
  Mat m(F, T * B);
  for (Index t = 0; t < T; ++t) {
    const Mat step = batch(j.at(static_cast<std::size_t>(t)));
    require(step.rows() == F && step.cols() == B, "ragged 3-D list");
    m.middleCols(t * B, B) = step;
  }
  return m;
}

/// A torch parameter (1-D bias or 2-D weight) in the arena's shape (N x 1 or out x in).
Mat parameter(const Json& j) { return j.at(0).is_array() ? matrix(j) : Mat(vector(j)); }

/// Reset masks (T, B) as 1 x TB, entry t * B + b.
RowVec masks(const Json& j) { return batch(j).reshaped(1, Eigen::AutoSize); }

/// |got - want| <= 1e-5 * max(1, |want|) for every entry. The message names the worst entry;
/// the worst scaled error is also recorded as a test property (see --gtest_output=json).
testing::AssertionResult matches(const std::string& what, const Mat& got, const Mat& want) {
  if (got.rows() != want.rows() || got.cols() != want.cols())
    return testing::AssertionFailure() << what << ": shape " << got.rows() << "x" << got.cols()
                                       << ", torch has " << want.rows() << "x" << want.cols();
  double worst = -1;
  Index wr = 0, wc = 0;
  for (Index c = 0; c < got.cols(); ++c)
    for (Index r = 0; r < got.rows(); ++r) {
      const double g = got(r, c), w = want(r, c);
      double e = std::abs(g - w) / std::max(1.0, std::abs(w));
      if (std::isnan(e)) e = std::numeric_limits<double>::infinity();
      if (e > worst) {
        worst = e;
        wr = r;
        wc = c;
      }
    }
  std::ostringstream worst_text;
  worst_text << std::scientific << std::setprecision(2) << worst;
  testing::Test::RecordProperty(what, worst_text.str());
  if (worst <= kTolerance) return testing::AssertionSuccess();
  // Formatted here: gtest's own stream would print every float with 17 digits.
  std::ostringstream message;
  message << what << ": worst entry (" << wr << ", " << wc << ") is " << std::setprecision(9)
          << got(wr, wc) << ", torch has " << want(wr, wc) << " (scaled error " << worst_text.str()
          << " > " << kTolerance << ")";
  return testing::AssertionFailure() << message.str();
}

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

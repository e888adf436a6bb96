// Bad input throws hyperx::Error naming the argument and what was expected.
#include <gtest/gtest.h>

#include <string>

#include <hyperx/nn.hpp>
#include <hyperx/optim.hpp>

namespace hyperx {
namespace {

using Mat = Matrix<float>;

/// Runs `f`, which must throw hyperx::Error whose message contains every fragment.
template <class F>
void expect_error(F&& f, std::initializer_list<const char*> fragments) {
  try {
    f();
    ADD_FAILURE() << "expected hyperx::Error";
  } catch (const Error& e) {
    for (const char* fragment : fragments)
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos)
          << "message \"" << e.what() << "\" lacks \"" << fragment << "\"";
  }
}

TEST(Errors, AreInvalidArgumentExceptions) {
  static_assert(std::is_base_of_v<std::invalid_argument, Error>);
  EXPECT_THROW(detail::require(false, "x"), std::invalid_argument);
}

TEST(Errors, ShapeMismatchesNameTheArgumentAndBothShapes) {
  Rng rng(1);
  nn::ParameterArena<float> arena;
  nn::Linear<float> fc(arena, "fc", 4, 3, rng);
  expect_error([&] { (void)fc.forward(Mat::Zero(5, 2)); },
               {"Linear::forward: input", "4 rows", "5x2"});
  expect_error([&] { fc.backward(Mat::Zero(4, 2), Mat::Zero(3, 1), nullptr); },
               {"output gradient", "3x2", "3x1"});
  nn::Mlp<float> mlp(arena, "mlp", {4, 2}, nn::Activation::ReLU, rng);
  nn::MlpCache<float> cache;
  expect_error([&] { mlp.backward(Mat::Zero(2, 1), cache, nullptr); }, {"cache"});
}

TEST(Errors, InvalidSizesNameTheField) {
  Rng rng(2);
  nn::ParameterArena<float> arena;
  expect_error([&] { nn::Linear<float>(arena, "fc", 0, 3, rng); }, {"in_features", "got 0"});
  expect_error([&] { nn::Gru<float>(arena, "gru", 3, -1, rng); }, {"hidden_size", "got -1"});
  expect_error([&] { nn::Mlp<float>(arena, "m", {3}, nn::Activation::Tanh, rng); }, {"widths"});
  expect_error(
      [&] {
        nn::Mlp<float>(arena, "m", {3, 0, 2}, nn::Activation::Tanh, rng);
      },
      {"widths[1]", "got 0"});
  expect_error([&] { nn::DiagGaussian<float>(arena, "pi", 2, -1.0); }, {"init_std", "-1"});
  expect_error([&] { (void)arena.add("w", 0, 2); }, {"\"w\"", "0x2"});
}

TEST(Errors, OptimizerSettingsAreValidated) {
  expect_error([] { optim::Adam<float>(3, {.lr = -1.0}); }, {"lr", "-1"});
  expect_error([] { optim::Adam<float>(3, {.beta1 = 1.0}); }, {"beta1", "[0, 1)"});
  expect_error([] { optim::Adam<float>(3, {.eps = 0.0}); }, {"eps"});
  optim::Adam<float> adam(3);
  Vector<float> values = Vector<float>::Zero(4), grads = Vector<float>::Zero(4);
  expect_error([&] { adam.step(values, grads); }, {"Adam::step: values", "4x1", "3x1"});
  expect_error([] { optim::LinearSchedule(1e-3, 0); }, {"total", "0"});
  Vector<float> nan_grads = Vector<float>::Constant(3, std::numeric_limits<float>::quiet_NaN());
  expect_error([&] { optim::clip_grad_norm(nan_grads, 0.5); }, {"not finite"});
  expect_error([&] { optim::clip_grad_norm(grads, 0.0); }, {"max_norm"});
}

TEST(Errors, NonFiniteValuesAreReportedWithTheirPosition) {
  Mat m = Mat::Zero(2, 3);
  m(1, 2) = std::numeric_limits<float>::infinity();
  expect_error([&] { detail::require_finite("observation", m); }, {"observation", "(1, 2)", "inf"});
}

}  // namespace
}  // namespace hyperx

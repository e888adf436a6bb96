// PyTorch fixture for one PPO minibatch step: given torch's parameters, normaliser statistics
// and minibatch from tests/data/ppo_update.json, ActorCritic<float>::evaluate, PpoLoss<float>,
// ActorCritic::backward, optim::clip_grad_norm and optim::Adam must reproduce the per-sample
// values, log-probs and entropies, the loss terms, every parameter gradient before and after
// clipping, the gradient norm, the parameters after one Adam step and d loss / d input (state,
// latent, task) to 1e-5 (relative above 1). The fixture is written by tools/make_ppo_fixture.py
// with the semantics of the authors' policy and PPO update. Tensors there are in torch's layout,
// (B, F) for a batch and (out, in) for a weight, and are transposed here to features x batch.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/fixture.hpp"

#include <hyperx/rl.hpp>

namespace {

using namespace hyperx::test::fixture;

using hyperx::Index;
using Mat = hyperx::Matrix<float>;
using Vec = hyperx::Vector<float>;
using RowVec = hyperx::RowVector<float>;
namespace rl = hyperx::rl;

/// Scaled errors |got - want| / max(1, |want|): the worst of each compared quantity.
using Worst = std::map<std::string, double>;

/// fixture::matches, recording the worst scaled error in `worst_of`.
testing::AssertionResult matches(const std::string& what, const Mat& got, const Mat& want,
                                 Worst& worst_of) {
  double worst = 0;
  testing::AssertionResult r = hyperx::test::fixture::matches(what, got, want, &worst);
  worst_of[what] = worst;
  return r;
}

testing::AssertionResult matches(const std::string& what, double got, double want,
                                 Worst& worst_of) {
  return matches(what, Mat::Constant(1, 1, float(got)), Mat::Constant(1, 1, float(want)), worst_of);
}

const Json& find_case(const Json& cases, const std::string& name) {
  for (const auto& c : cases)
    if (c.at("name").get<std::string>() == name) return c;
  throw std::runtime_error("ppo_update.json has no case " + name);
}

rl::PolicyInputSpec input_spec(const Json& j) {
  rl::PolicyInputSpec s;
  s.dim = j.at("dim").get<Index>();
  s.normalise = j.at("normalise").get<bool>();
  if (!j.at("embedding_dim").is_null()) s.embedding_dim = j.at("embedding_dim").get<Index>();
  return s;
}

/// The fixture's policy; every field the computation depends on must be present.
rl::PolicyConfig policy_config(const Json& j) {
  rl::PolicyConfig c;
  c.state = input_spec(j.at("state"));
  c.latent = input_spec(j.at("latent"));
  c.belief = input_spec(j.at("belief"));
  c.task = input_spec(j.at("task"));
  c.layers = j.at("layers").get<std::vector<Index>>();
  c.action_dim = j.at("action_dim").get<Index>();
  c.discrete = j.at("discrete").get<bool>();
  c.squash_mean = j.at("squash_mean").get<bool>();
  c.min_std = j.at("min_std").get<double>();
  return c;
}

rl::PpoConfig ppo_config(const Json& j) {
  rl::PpoConfig c;
  c.clip_param = j.at("clip_param").get<double>();
  c.value_loss_coef = j.at("value_loss_coef").get<double>();
  c.entropy_coef = j.at("entropy_coef").get<double>();
  c.max_grad_norm = j.at("max_grad_norm").get<double>();
  c.lr = j.at("lr").get<double>();
  c.eps = j.at("eps").get<double>();
  return c;
}

constexpr const char* kInputs[4] = {"state", "latent", "belief", "task"};

Mat& input(rl::PolicyInput<float>& in, std::size_t i) {
  return i == 0 ? in.state : i == 1 ? in.latent : i == 2 ? in.belief : in.task;
}

/// Every arena gradient (or value) against the fixture's tensor of the same name; the fixture
/// must have exactly the arena's names.
void expect_tensors(hyperx::nn::ParameterArena<float>& arena, const Json& tensors,
                    const std::string& what, bool values, Worst& worst) {
  ASSERT_EQ(arena.entries().size(), tensors.size()) << what;
  for (const auto& e : arena.entries()) {
    ASSERT_TRUE(tensors.contains(e.name)) << what << ": the fixture has no " << e.name;
    const Mat got = values ? Mat(arena.value(e.param)) : Mat(arena.grad(e.param));
    EXPECT_TRUE(matches(what + "." + e.name, got, parameter(tensors.at(e.name)), worst));
  }
}

/// One case: the whole minibatch step, every stored quantity.
void check_case(const std::string& name) {
  const Json f = load_fixture("ppo_update.json", "tools/make_ppo_fixture.py");
  const Json& c = find_case(f.at("cases"), name);
  Worst worst;

  hyperx::Rng rng(0);
  rl::ActorCritic<float> policy(policy_config(c.at("policy")), rng);
  auto& arena = policy.parameters();
  // Parameters by arena name, one to one.
  const Json& params = c.at("params");
  ASSERT_EQ(arena.entries().size(), params.size()) << "fixture and arena tensors differ";
  for (const auto& e : arena.entries()) {
    ASSERT_TRUE(params.contains(e.name)) << "the fixture has no " << e.name;
    const Mat value = parameter(params.at(e.name));
    ASSERT_EQ(value.rows(), e.param.rows) << e.name;
    ASSERT_EQ(value.cols(), e.param.cols) << e.name;
    arena.value(e.param) = value;
  }
  // Normaliser statistics of the normalised inputs.
  const Json& norms = c.at("normalisers");
  for (std::size_t i = 0; i < 4; ++i) {
    if (!norms.contains(kInputs[i])) continue;
    const Json& s = norms.at(kInputs[i]);
    policy.normaliser(i).set(vector_double(s.at("mean")), vector_double(s.at("var")),
                             s.at("count").get<double>());
  }

  rl::PolicyInput<float> in;
  const Json& inputs = c.at("inputs");
  for (std::size_t i = 0; i < 4; ++i)
    if (inputs.contains(kInputs[i])) input(in, i) = batch(inputs.at(kInputs[i]));
  const Index m = in.samples();
  Mat actions;
  if (policy.config().discrete) {
    const auto a = c.at("actions").get<std::vector<Index>>();
    actions.resize(1, Index(a.size()));
    for (std::size_t j = 0; j < a.size(); ++j) actions(0, Index(j)) = float(a[j]);
  } else {
    actions = batch(c.at("actions"));
  }
  ASSERT_EQ(actions.cols(), m);

  // Forward.
  rl::ActorCriticCache<float> cache;
  const auto ev = policy.evaluate(in, actions, cache);
  EXPECT_TRUE(matches(name + ".values", ev.values, row(c.at("values")), worst));
  EXPECT_TRUE(matches(name + ".log_probs", ev.log_probs, row(c.at("log_probs")), worst));
  EXPECT_TRUE(matches(name + ".entropy", ev.entropy, row(c.at("entropy")), worst));

  // The loss.
  const rl::PpoConfig pc = ppo_config(c.at("ppo"));
  const rl::PpoLoss<float> loss(ev.values, ev.log_probs, ev.entropy, row(c.at("old_values")),
                                row(c.at("old_log_probs")), row(c.at("returns")),
                                row(c.at("advantages")), pc);
  const Json& l = c.at("losses");
  EXPECT_TRUE(
      matches(name + ".value_loss", loss.value_loss, l.at("value_loss").get<double>(), worst));
  EXPECT_TRUE(
      matches(name + ".action_loss", loss.action_loss, l.at("action_loss").get<double>(), worst));
  EXPECT_TRUE(matches(name + ".mean_entropy", loss.entropy, l.at("entropy").get<double>(), worst));
  EXPECT_TRUE(matches(name + ".total", loss.total, l.at("total").get<double>(), worst));
  EXPECT_EQ(float(loss.clip_fraction), l.at("clip_fraction").get<float>()) << name;

  // Backward: every parameter gradient and d total / d input.
  arena.zero_grad();
  rl::PolicyInput<float> dinput;
  policy.backward(actions, loss.dvalue, loss.dlogp, loss.dentropy, cache, &dinput);
  expect_tensors(arena, c.at("grads"), name + ".grad", false, worst);
  const Json& dins = c.at("input_grads");
  for (std::size_t i = 0; i < 4; ++i) {
    if (!dins.contains(kInputs[i])) continue;
    EXPECT_TRUE(matches(name + ".dinput." + kInputs[i], input(dinput, i),
                        batch(dins.at(kInputs[i])), worst));
  }

  // Clipping at max_grad_norm, then one Adam step.
  const float norm = hyperx::optim::clip_grad_norm(arena.grads(), pc.max_grad_norm);
  EXPECT_TRUE(matches(name + ".grad_norm", norm, c.at("grad_norm").get<double>(), worst));
  ASSERT_GT(norm, pc.max_grad_norm) << "the fixture should exercise the clipping";
  expect_tensors(arena, c.at("grads_clipped"), name + ".grad_clipped", false, worst);
  hyperx::optim::Adam<float> adam(arena.size(), {.lr = pc.lr, .eps = pc.eps});
  adam.step(arena.values(), arena.grads());
  expect_tensors(arena, c.at("params_after_adam"), name + ".after_adam", true, worst);

  // The worst deviation of each group, for the record.
  std::map<std::string, double> groups;
  for (const auto& [what, e] : worst) {
    const std::string rest = what.substr(name.size() + 1);
    const std::string group = rest.substr(0, rest.find('.'));
    groups[group] = std::max(groups[group], e);
  }
  std::cout << name << " worst scaled errors:";
  for (const auto& [group, e] : groups)
    std::cout << " " << group << " " << std::scientific << std::setprecision(1) << e;
  std::cout << std::defaultfloat << "\n";
}

TEST(TorchPpoFixture, GaussianSquashedMeanMinibatchStepMatchesTorch) {
  check_case("gaussian_squashed");
}
TEST(TorchPpoFixture, CategoricalMinibatchStepMatchesTorch) { check_case("categorical"); }

}  // namespace

// PyTorch fixture for bonus::RndEnsemble<float>: given torch's prior and predictor parameters
// and inputs from tests/data/rnd.json, the ensemble must reproduce torch's per-pair errors
// e_j, the bonus, the MSE loss, the predictor's gradients and its parameters after one Adam
// step, to |got - want| <= 1e-5 * max(1, |want|) in float; once on raw inputs and once with
// rpf_norm_inputs after update_normalisation on a given batch. The fixture is written by
// tools/make_rnd_fixture.py; batches there are in torch's layout (B, F) and are transposed
// here to hyperx's features x batch.
#include <algorithm>
#include <cmath>
#include <cstdio>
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

#include <hyperx/bonus/rnd.hpp>

namespace hyperx::bonus {
namespace {

using namespace hyperx::test::fixture;

using Mat = Matrix<float>;
using Arena = nn::ParameterArena<float>;

/// A torch batch (B, F) as F x B; a 1-D list (B) as 1 x B.
Mat batch(const Json& j) { return parameter(j).transpose(); }

/// The fixture's {"state": (B, 2), "belief": (B, 6)} as the ensemble's two input parts.
InputParts<float> parts(const Json& j) { return {batch(j.at("state")), batch(j.at("belief"))}; }

/// The worst scaled error of every comparison of a case, printed at the end.
struct Worst {
  double value = 0;
  std::string what;
  void print(const std::string& name) const {
    std::printf("%s: worst scaled error %.2e (%s)\n", name.c_str(), value, what.c_str());
  }
};

/// fixture::matches, keeping the case's worst scaled error in `worst_of`.
testing::AssertionResult matches(const std::string& what, const Mat& got, const Mat& want,
                                 Worst& worst_of) {
  double worst = 0;
  testing::AssertionResult r = hyperx::test::fixture::matches(what, got, want, &worst);
  if (worst > worst_of.value) worst_of = {worst, what};
  return r;
}

testing::AssertionResult matches(const std::string& what, double got, double want,
                                 Worst& worst_of) {
  return matches(what, Mat::Constant(1, 1, float(got)), Mat::Constant(1, 1, float(want)), worst_of);
}

/// Copies tensors[name] into every arena entry, requiring a one-to-one match of names and
/// shapes so a renamed or missing tensor cannot go unnoticed.
void load_parameters(Arena& arena, const Json& tensors) {
  for (const auto& e : arena.entries()) {
    require(tensors.contains(e.name), "the fixture has no tensor " + e.name);
    const Mat value = parameter(tensors.at(e.name));
    require(value.rows() == e.param.rows && value.cols() == e.param.cols,
            e.name + ": the fixture's shape differs from the arena's");
    arena.value(e.param) = value;
  }
  arena.zero_grad();
}

/// The fixture's tensors of the arena's prefix ("prior0." or "predictor0.").
Json with_prefix(const Json& tensors, const std::string& prefix) {
  Json out = Json::object();
  for (const auto& [name, value] : tensors.items())
    if (name.rfind(prefix, 0) == 0) out[name] = value;
  return out;
}

BonusConfig config_of(const Json& j) {
  BonusConfig c;
  c.layers_rpf_prior = j.at("layers_rpf_prior").get<std::vector<Index>>();
  c.layers_rpf_predictor = j.at("layers_rpf_predictor").get<std::vector<Index>>();
  c.rpf_output_dim = j.at("rpf_output_dim").get<Index>();
  c.rpf_embedding_dim = j.at("rpf_embedding_dim").get<Index>();
  c.rpf_init_weight_scale = j.at("rpf_init_weight_scale").get<double>();
  c.rpf_ensemble_size = j.at("rpf_ensemble_size").get<Index>();
  c.rpf_beta = j.at("rpf_beta").get<double>();
  c.rpf_aleatoric_noise = j.at("rpf_aleatoric_noise").get<double>();
  c.lr_rpf = j.at("lr_rpf").get<double>();
  c.rpf_norm_inputs = j.at("rpf_norm_inputs").get<bool>();
  c.rpf_use_orthogonal_init = false;
  // hyperx's Adam for the predictor has the default eps; the fixture must use the same.
  require(j.at("adam_eps").get<double>() == optim::AdamOptions{}.eps, "adam_eps differs");
  return c;
}

const Json& find_case(const Json& f, const std::string& name) {
  for (const auto& c : f.at("cases"))
    if (c.at("name").get<std::string>() == name) return c;
  throw std::runtime_error("rnd.json has no case " + name);
}

void check_case(const std::string& name) {
  const Json f = load_fixture("rnd.json", "tools/make_rnd_fixture.py");
  const Json& c = find_case(f, name);
  const BonusConfig config = config_of(c.at("config"));
  RndEnsemble<float> rnd(config, c.at("config").at("part_dims").get<std::vector<Index>>(), 0);
  ASSERT_EQ(rnd.ensemble_size(), 1);

  // The prior is reachable only as const; the arena itself is not const (it is owned by the
  // ensemble through a unique_ptr to a non-const object), so writing through the cast is
  // well-defined.
  auto& prior = const_cast<Arena&>(rnd.prior_parameters());
  Arena& predictor = rnd.predictor_parameters();
  const Json& params = c.at("params");
  require(prior.entries().size() + predictor.entries().size() == params.size(),
          "the fixture has " + std::to_string(params.size()) + " tensors, the arenas " +
              std::to_string(prior.entries().size() + predictor.entries().size()));
  load_parameters(prior, with_prefix(params, "prior0."));
  load_parameters(predictor, with_prefix(params, "predictor0."));
  const Vector<float> prior_values = prior.values();

  if (config.rpf_norm_inputs) rnd.update_normalisation(parts(c.at("norm_x")));

  Worst worst;
  const InputParts<float> x = parts(c.at("bonus_x"));
  EXPECT_TRUE(matches(name + ".errors", rnd.errors(x), batch(c.at("errors")), worst));
  EXPECT_TRUE(matches(name + ".bonus", rnd.bonus(x), batch(c.at("bonus")), worst));

  const float loss = rnd.update(parts(c.at("update_x")));
  EXPECT_TRUE(matches(name + ".loss", loss, c.at("loss").get<double>(), worst));
  for (const auto& e : predictor.entries()) {
    EXPECT_TRUE(matches(name + ".grad." + e.name, predictor.grad(e.param),
                        parameter(c.at("predictor_grads").at(e.name)), worst));
    EXPECT_TRUE(matches(name + ".after_adam." + e.name, predictor.value(e.param),
                        parameter(c.at("predictor_after").at(e.name)), worst));
  }
  EXPECT_EQ(prior.values(), prior_values) << "the prior changed in the update";
  EXPECT_TRUE(matches(name + ".errors_after", rnd.errors(x), batch(c.at("errors_after")), worst));
  worst.print(name);
}

TEST(RndFixture, ForwardLossGradientsAndAdamStepMatchTorch) { check_case("plain"); }

TEST(RndFixture, NormalisedInputsMatchTorch) { check_case("norm_inputs"); }

}  // namespace
}  // namespace hyperx::bonus

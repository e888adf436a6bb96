// PyTorch fixture for the RL2 core's rollout gradient: given torch's parameters, rollout, done
// flags, h0 and upstream weights W from tests/data/rl2_rollout.json, the latents
// [relu(mu); relu(logvar)] of the whole rollout, loss = sum(W * latent) and its gradient with
// respect to every core parameter must match torch in double precision to 1e-9 (relative above
// 1). The fixture (written by tools/make_rl2_fixture.py, in float64) back-propagates through
// the latent ReLU, the heads, the GRU over the rollout across its resets (the state after a
// done step restarts from zero; h0 is a constant) and the embeddings. Case "encoder" drives
// vae::RnnEncoder<double>::encode_rollout / backward_rollout from a random h0; case "rl2"
// drives rl2::Rl2<double> as a PPO iteration does (encode_running after a running prefix,
// observe, encode_rollout, backward_rollout), with clipping disabled so that the raw gradient
// can be read after its optimizer step. Tensors there are in torch's layout, (T, B, F) for a
// sequence and (out, in) for a weight, and are transposed here to hyperx's features x batch
// with time-major columns t * B + b.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "support/fixture.hpp"

#include <hyperx/rl2/rl2.hpp>
#include <hyperx/vae.hpp>

namespace {

using hyperx::test::fixture::Json;
using hyperx::test::fixture::load_fixture;
using hyperx::test::fixture::require;

using hyperx::Index;
using DMat = hyperx::Matrix<double>;
using DRow = hyperx::RowVector<double>;
namespace vae = hyperx::vae;
namespace rl2 = hyperx::rl2;

/// The tolerance of every comparison here: |got - want| <= 1e-9 * max(1, |want|) (double).
constexpr double kTolerance = 1e-9;

const char* const kFile = "rl2_rollout.json";
const char* const kGenerator = "tools/make_rl2_fixture.py";

// ---- reading float64 tensors ----------------------------------------------------------------

DMat matrix(const Json& j) { return hyperx::test::fixture::matrix<double>(j); }
DMat sequence(const Json& j) { return hyperx::test::fixture::sequence<double>(j); }
DMat parameter(const Json& j) { return hyperx::test::fixture::parameter<double>(j); }
DMat batch(const Json& j) { return hyperx::test::fixture::batch<double>(j); }

/// Done flags (T, B) as 1 x TB, column t * B + b.
DRow flags(const Json& j) {
  const DMat m = matrix(j);  // T x B
  DRow d(m.size());
  for (Index t = 0; t < m.rows(); ++t) d.segment(t * m.cols(), m.cols()) = m.row(t);
  for (Index i = 0; i < d.size(); ++i) require(d(i) == 0 || d(i) == 1, "done flags are 0 or 1");
  return d;
}

// ---- comparing ------------------------------------------------------------------------------

/// The worst deviations from torch over every comparison of a test.
struct Worst {
  double abs = 0;     ///< max |got - want|
  double scaled = 0;  ///< max |got - want| / max(1, |want|), the tolerance's measure
  double rel = 0;     ///< max |got - want| / |want| over entries with want != 0
  void report(const std::string& name) const {
    std::ostringstream text;
    text << std::scientific << std::setprecision(2) << "max abs " << abs << ", max scaled "
         << scaled << ", max rel " << rel << " (tolerance " << kTolerance << " scaled)";
    std::ostringstream value;
    value << std::scientific << std::setprecision(2) << scaled;
    testing::Test::RecordProperty("worst_scaled_error", value.str());
    std::cout << "[ rl2_rollout ] " << name << ": " << text.str() << "\n";
  }
};

/// |got - want| <= kTolerance * max(1, |want|) for every entry; the message names the worst.
testing::AssertionResult matches(const std::string& what, const DMat& got, const DMat& want,
                                 Worst& worst) {
  if (got.rows() != want.rows() || got.cols() != want.cols())
    return testing::AssertionFailure() << what << ": shape " << got.rows() << "x" << got.cols()
                                       << ", torch has " << want.rows() << "x" << want.cols();
  double err = -1;
  Index wr = 0, wc = 0;
  for (Index c = 0; c < got.cols(); ++c)
    for (Index r = 0; r < got.rows(); ++r) {
      const double g = got(r, c), x = want(r, c), d = std::abs(g - x);
      double e = d / std::max(1.0, std::abs(x));
      if (std::isnan(e)) e = std::numeric_limits<double>::infinity();
      worst.abs = std::max(worst.abs, std::isnan(d) ? e : d);
      if (x != 0) worst.rel = std::max(worst.rel, std::isnan(d) ? e : d / std::abs(x));
      if (e > err) err = e, wr = r, wc = c;
    }
  worst.scaled = std::max(worst.scaled, err);
  if (err <= kTolerance) return testing::AssertionSuccess();
  std::ostringstream message;
  message << what << ": worst entry (" << wr << ", " << wc << ") is " << std::setprecision(17)
          << got(wr, wc) << ", torch has " << want(wr, wc) << " (scaled error " << std::scientific
          << std::setprecision(2) << err << " > " << kTolerance << ")";
  return testing::AssertionFailure() << message.str();
}

testing::AssertionResult matches(const std::string& what, double got, double want, Worst& worst) {
  return matches(what, DMat::Constant(1, 1, got), DMat::Constant(1, 1, want), worst);
}

// ---- the model ----------------------------------------------------------------------------

/// The fixture's core: the encoder's sizes, no layers before or after the GRU, the latent
/// ReLU'd; no decoders (RL2 has none).
vae::VaeConfig rl2_config_from(const Json& j) {
  vae::VaeConfig c;
  hyperx::test::fixture::read_encoder_sizes(j, c);
  c.add_nonlinearity_to_latent = j.at("add_nonlinearity_to_latent").get<bool>();
  require(c.add_nonlinearity_to_latent, "the fixture's latent is [relu(mu); relu(logvar)]");
  c.decode_reward = c.decode_state = c.decode_task = false;
  return c;  // full BPTT over the rollout (no tbptt_stepsize)
}

using hyperx::test::fixture::load_parameters;

/// The rollout of the fixture in hyperx's layout.
struct Rollout {
  Index T = 0, B = 0;
  DMat actions, states, rewards, prev_obs, W;  ///< W: 2 latent_dim x TB
  DRow done;
};

Rollout rollout_from(const Json& f) {
  Rollout r;
  r.T = f.at("steps").get<Index>();
  r.B = f.at("batch").get<Index>();
  r.actions = sequence(f.at("actions"));
  r.states = sequence(f.at("states"));
  r.rewards = sequence(f.at("rewards"));
  r.prev_obs = sequence(f.at("prev_obs"));
  r.W = sequence(f.at("W"));
  r.done = flags(f.at("done"));
  require(r.rewards.cols() == r.T * r.B && r.done.size() == r.T * r.B && r.W.cols() == r.T * r.B,
          "the fixture's steps and batch disagree with its tensors");
  return r;
}

DMat relu(const DMat& x) { return x.cwiseMax(0.0); }

/// Every parameter gradient of the arena against the case's.
void expect_grads(const hyperx::nn::ParameterArena<double>& arena, const Json& grads,
                  const std::string& what, Worst& worst) {
  ASSERT_EQ(arena.entries().size(), grads.size());
  for (const auto& entry : arena.entries())
    EXPECT_TRUE(matches(what + ".d" + entry.name, arena.grad(entry.param),
                        parameter(grads.at(entry.name)), worst));
}

// The encoder from a random h0: encode_rollout, then backward_rollout of dL/dmean and
// dL/dlogvar through the latent ReLU ([x > 0], as Rl2::backward_rollout applies it).
TEST(TorchFixture, Rl2RolloutEncoderGradientMatchesTorch) {
  const Json f = load_fixture(kFile, kGenerator);
  const Json& c = f.at("cases").at("encoder");
  const vae::VaeConfig config = rl2_config_from(f.at("config"));
  const Rollout r = rollout_from(f);
  const Index L = config.latent_dim;

  hyperx::nn::ParameterArena<double> arena;
  hyperx::Rng rng(0);
  vae::RnnEncoder<double> encoder(arena, config, rng);
  load_parameters(arena, f.at("params"));
  const DMat h0 = batch(c.at("h0"));
  ASSERT_EQ(h0.rows(), encoder.hidden_size());
  ASSERT_EQ(h0.cols(), r.B);

  Worst worst;
  vae::EncoderCache<double> cache;
  vae::Belief<double> belief;
  encoder.encode_rollout(r.actions, r.states, r.rewards, h0, r.done, cache, belief);
  EXPECT_TRUE(matches("mu", belief.mean, sequence(c.at("mu")), worst));
  EXPECT_TRUE(matches("logvar", belief.logvar, sequence(c.at("logvar")), worst));
  DMat latent(2 * L, r.T * r.B);
  latent << relu(belief.mean), relu(belief.logvar);
  EXPECT_TRUE(matches("latent", latent, sequence(c.at("latent")), worst));
  EXPECT_TRUE(matches("loss", r.W.cwiseProduct(latent).sum(), c.at("loss").get<double>(), worst));

  const DMat dmean = (belief.mean.array() > 0).select(r.W.topRows(L), 0.0);
  const DMat dlogvar = (belief.logvar.array() > 0).select(r.W.bottomRows(L), 0.0);
  arena.zero_grad();
  encoder.backward_rollout(dmean, dlogvar, cache);
  expect_grads(arena, c.at("grads"), "encoder", worst);
  worst.report("encoder (random h0)");
}

// Rl2 as one PPO iteration uses it: the rollout starts from the hidden states of the running
// meta-episodes (a prefix of P steps from the zero state), its latents are recomputed by
// encode_rollout and dL/dlatent = W of every column (given in reverse column order) goes back
// through backward_rollout. Clipping is disabled, so the gradient read after the optimizer's
// step is the raw one.
TEST(TorchFixture, Rl2CoreRolloutGradientMatchesTorch) {
  const Json f = load_fixture(kFile, kGenerator);
  const Json& c = f.at("cases").at("rl2");
  vae::VaeConfig config = rl2_config_from(f.at("config"));
  config.encoder_max_grad_norm = 1e30;  // max_norm / (norm + 1e-6) >= 1: nothing is clipped
  const Rollout r = rollout_from(f);
  const Index L = config.latent_dim, T = r.T, B = r.B, P = f.at("prefix_steps").get<Index>();
  const Json& prefix = c.at("prefix");
  const DMat pre_prev = sequence(prefix.at("prev_obs")),
             pre_actions = sequence(prefix.at("actions"));
  const DMat pre_states = sequence(prefix.at("states")),
             pre_rewards = sequence(prefix.at("rewards"));
  ASSERT_EQ(pre_rewards.cols(), P * B);

  rl2::Rl2<double> model(config, B, P + T, 0);
  load_parameters(model.parameters(), f.at("params"));
  const DMat tasks(0, B);
  Worst worst;
  vae::Belief<double> belief;
  DMat hidden;
  model.encode_running(belief, hidden);
  EXPECT_EQ(hidden.cwiseAbs().maxCoeff(), 0.0) << "no step yet: the zero state";
  for (Index t = 0; t < P; ++t)
    model.observe(pre_prev.middleCols(t * B, B), pre_actions.middleCols(t * B, B),
                  pre_rewards.middleCols(t * B, B), pre_states.middleCols(t * B, B), DRow::Zero(B),
                  tasks, {});
  model.encode_running(belief, hidden);
  EXPECT_TRUE(matches("h0", hidden, batch(c.at("h0")), worst));
  const DMat want_latent = sequence(c.at("latent"));
  EXPECT_TRUE(matches("b0.mean", belief.mean, want_latent.topRows(L).leftCols(B), worst));
  EXPECT_TRUE(matches("b0.logvar", belief.logvar, want_latent.bottomRows(L).leftCols(B), worst));

  for (Index t = 0; t < T; ++t)
    model.observe(r.prev_obs.middleCols(t * B, B), r.actions.middleCols(t * B, B),
                  r.rewards.middleCols(t * B, B), r.states.middleCols(t * B, B),
                  r.done.segment(t * B, B), tasks, {});
  DMat latent;
  model.encode_rollout(latent);
  EXPECT_TRUE(matches("latent", latent, want_latent, worst));
  EXPECT_TRUE(matches("loss", r.W.cwiseProduct(latent).sum(), c.at("loss").get<double>(), worst));

  std::vector<Index> cols(std::size_t(T * B));
  DMat dlatent(2 * L, T * B);
  for (Index j = 0; j < T * B; ++j) {
    cols[std::size_t(j)] = T * B - 1 - j;
    dlatent.col(j) = r.W.col(T * B - 1 - j);
  }
  model.backward_rollout(cols, dlatent);
  expect_grads(model.parameters(), c.at("grads"), "rl2", worst);
  EXPECT_TRUE(matches("grad_norm", model.last_grad_norm(), c.at("grad_norm").get<double>(), worst));
  worst.report("rl2 (h0 after a running prefix)");
}

}  // namespace

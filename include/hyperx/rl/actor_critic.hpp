// The belief-conditioned actor-critic of VariBAD and HyperX: separate tanh MLPs for the policy
// and the value over the (normalised, optionally embedded) state, latent belief, belief and
// task inputs; a diagonal-Gaussian head for Box actions, a categorical one for Discrete.
#pragma once

#include <array>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hyperx/core/running_mean_std.hpp"
#include "hyperx/nn/categorical.hpp"
#include "hyperx/nn/diag_gaussian.hpp"
#include "hyperx/nn/mlp.hpp"

namespace hyperx::rl {

/// One input of the policy: its size (0: not given to the policy), whether it is normalised by
/// its running mean and std, and the width of its own tanh embedding (none: used as it is).
struct PolicyInputSpec {
  Index dim = 0;
  bool normalise = true;
  std::optional<Index> embedding_dim{};
};

/// The reference's policy options (pass_*_to_policy, norm_*_for_policy, policy_*_embedding_dim,
/// policy_layers, norm_actions_pre_sampling); defaults as its Treasure Mountain configuration.
struct PolicyConfig {
  PolicyInputSpec state{};
  PolicyInputSpec latent{};  ///< the belief from the encoder: (mean, logvar), 2 x latent_dim
  PolicyInputSpec belief{};  ///< an exact belief (belief oracle)
  PolicyInputSpec task{};    ///< the task itself (upper bound, oracle)
  std::vector<Index> layers{128, 128, 128};
  Index action_dim = 0;  ///< Box dimension, or the number of actions when `discrete`
  bool discrete = false;
  double init_std = 1.0;  ///< initial standard deviation of the Gaussian head
  double min_std = 1e-6;
  bool squash_mean = false;  ///< tanh on the Gaussian mean (norm_actions_pre_sampling)
  /// The environment gets tanh(a) of the sampled a, whose log-prob is then the tanh-Gaussian's,
  /// log N(a) - sum log(1 - tanh(a)^2); the entropy stays the Gaussian's, as the reference
  /// (norm_actions_post_sampling).
  bool squash_actions = false;

  void validate() const {
    const std::array<std::pair<const char*, const PolicyInputSpec*>, 4> inputs{
        {{"state", &state}, {"latent", &latent}, {"belief", &belief}, {"task", &task}}};
    Index total = 0;
    for (const auto& [name, spec] : inputs) {
      detail::require(spec->dim >= 0, "PolicyConfig.", name, ".dim: expected >= 0, got ",
                      spec->dim);
      if (spec->embedding_dim)
        detail::require(*spec->embedding_dim > 0, "PolicyConfig.", name,
                        ".embedding_dim: expected a positive width, got ", *spec->embedding_dim);
      total += spec->dim;
    }
    detail::require(total > 0, "PolicyConfig: the policy gets no input (every input dim is 0)");
    detail::require(!layers.empty(), "PolicyConfig.layers: expected at least one hidden layer");
    for (std::size_t i = 0; i < layers.size(); ++i)
      detail::require(layers[i] > 0, "PolicyConfig.layers[", i,
                      "]: expected a positive width, got ", layers[i]);
    detail::require(action_dim > 0, "PolicyConfig.action_dim: expected a positive value, got ",
                    action_dim);
    detail::require(init_std > 0, "PolicyConfig.init_std: expected > 0, got ", init_std);
    detail::require(min_std >= 0, "PolicyConfig.min_std: expected >= 0, got ", min_std);
  }
};

/// The policy's inputs for n samples (one column each); unused inputs are empty.
template <class Scalar>
struct PolicyInput {
  Matrix<Scalar> state, latent, belief, task;
  [[nodiscard]] Index samples() const {
    for (const auto* m : {&state, &latent, &belief, &task})
      if (m->size() > 0) return m->cols();
    return 0;
  }
  /// The columns `cols` of every input.
  [[nodiscard]] PolicyInput select(const std::vector<Index>& cols) const {
    PolicyInput out;
    select(cols, out);
    return out;
  }
  /// The same into `out` (its storage reused).
  void select(const std::vector<Index>& cols, PolicyInput& out) const {
    const auto pick = [&](const Matrix<Scalar>& m, Matrix<Scalar>& o) {
      if (m.size() == 0) return;
      o.resize(m.rows(), Index(cols.size()));
      for (std::size_t j = 0; j < cols.size(); ++j) o.col(Index(j)) = m.col(cols[j]);
    };
    pick(state, out.state);
    pick(latent, out.latent);
    pick(belief, out.belief);
    pick(task, out.task);
  }
};

/// What one forward pass keeps for the backward pass (caller-owned).
template <class Scalar>
struct ActorCriticCache {
  std::array<Matrix<Scalar>, 4> normalised, embedded;
  Matrix<Scalar> features;
  nn::MlpCache<Scalar> actor, critic;
  Matrix<Scalar> dist;  ///< Gaussian mean (after the optional tanh) or logits, A x n
  RowVector<Scalar> value;
  // Scratch of the action heads (act, evaluate), kept so that repeated calls reuse it.
  typename nn::DiagGaussian<Scalar>::Workspace gaussian;
  typename nn::Categorical<Scalar>::Workspace categorical;
  std::vector<Index> indices;
  /// Scratch of backward.
  struct Backward {
    Matrix<Scalar> dha, dhc, dfeat_a, dfeat_c, ddist, dfeat;
    std::array<Matrix<Scalar>, 4> de, dn;
  } backward;
};

template <class Scalar>
class ActorCritic {
 public:
  static constexpr double tanh_gain = 5.0 / 3.0;  ///< torch.nn.init.calculate_gain("tanh")

  ActorCritic(const PolicyConfig& config, Rng& rng)
      : config_((config.validate(), config)),
        arena_(std::make_unique<nn::ParameterArena<Scalar>>()) {
    auto& arena = *arena_;
    Index width = 0;
    for (std::size_t i = 0; i < 4; ++i) {
      const PolicyInputSpec& spec = *specs()[i];
      rms_[i].emplace(std::max<Index>(spec.dim, 1));
      if (spec.dim > 0 && spec.embedding_dim) {
        embed_[i].emplace(arena, std::string(names[i]) + "_embed", spec.dim, *spec.embedding_dim,
                          rng);
        width += *spec.embedding_dim;
      } else {
        width += spec.dim;
      }
    }
    std::vector<Index> widths{width};
    widths.insert(widths.end(), config_.layers.begin(), config_.layers.end());
    actor_.emplace(arena, "actor", widths, nn::Activation::Tanh, rng, nn::Activation::Tanh);
    critic_.emplace(arena, "critic", widths, nn::Activation::Tanh, rng, nn::Activation::Tanh);
    // The reference: normc init with the tanh gain and zero biases for both trunks.
    for (auto* mlp : {&*actor_, &*critic_})
      for (std::size_t l = 0; l < mlp->num_layers(); ++l) {
        nn::init::normc(mlp->layer(l).weight(), tanh_gain, rng);
        nn::init::constant(mlp->layer(l).bias(), 0.0);
      }
    value_head_.emplace(arena, "critic_linear", config_.layers.back(), 1,
                        rng);  // torch default init
    head_.emplace(arena, "dist_head", config_.layers.back(), config_.action_dim, rng);
    if (config_.discrete) {
      nn::init::orthogonal(head_->weight(), 0.01, rng);
    } else {
      nn::init::normc(head_->weight(), 1.0, rng);
      gaussian_.emplace(arena, "dist", config_.action_dim, config_.init_std, config_.min_std);
    }
    nn::init::constant(head_->bias(), 0.0);
  }

  [[nodiscard]] const PolicyConfig& config() const { return config_; }
  [[nodiscard]] nn::ParameterArena<Scalar>& parameters() { return *arena_; }
  [[nodiscard]] const RunningMeanStd& normaliser(std::size_t input) const {
    return *rms_.at(input);
  }
  [[nodiscard]] RunningMeanStd& normaliser(std::size_t input) { return *rms_.at(input); }
  /// Rows of an action matrix: the Box dimension, or 1 (the action index) for Discrete.
  [[nodiscard]] Index action_rows() const { return config_.discrete ? 1 : config_.action_dim; }

  /// Updates each normalised input's running statistics from a batch (the reference does this
  /// with each rollout before the PPO update; torch's unbiased batch variance).
  /// With a communicator, from the batches of all its processes (RunningMeanStd::update).
  void update_normalisers(const PolicyInput<Scalar>& batch, Communicator* comm = nullptr) {
    for (std::size_t i = 0; i < 4; ++i)
      if (specs()[i]->dim > 0 && specs()[i]->normalise)
        rms_[i]->update(input(batch, i), RunningMeanStd::BatchVariance::Sample, comm);
  }

  /// Values (1 x n) and distribution parameters (A x n) of the inputs.
  void forward(const PolicyInput<Scalar>& in, ActorCriticCache<Scalar>& c) const {
    const Index n = in.samples();
    detail::require(n > 0, "ActorCritic: the input batch is empty");
    Index rows = 0;
    for (std::size_t i = 0; i < 4; ++i) {
      const Index dim = specs()[i]->dim;
      const Matrix<Scalar>& x = input(in, i);
      if (dim == 0) {
        c.embedded[i].resize(0, n);
        continue;
      }
      if (x.rows() != dim || x.cols() != n)  // the message is built only for the error
        detail::require_shape((std::string("ActorCritic: input ") + names[i]).c_str(), x, dim, n);
      normalise(i, x, c.normalised[i]);
      if (embed_[i]) {
        embed_[i]->forward(c.normalised[i], c.embedded[i]);
        nn::activate(nn::Activation::Tanh, c.embedded[i]);
      } else {
        c.embedded[i] = c.normalised[i];
      }
      rows += c.embedded[i].rows();
    }
    c.features.resize(rows, n);
    c.features << c.embedded[0], c.embedded[1], c.embedded[2], c.embedded[3];
    const Matrix<Scalar>& ha = actor_->forward(c.features, c.actor);
    const Matrix<Scalar>& hc = critic_->forward(c.features, c.critic);
    value_head_->forward(hc, c.value);
    head_->forward(ha, c.dist);
    if (!config_.discrete && config_.squash_mean) nn::activate(nn::Activation::Tanh, c.dist);
  }

  struct Action {
    Matrix<Scalar> actions;      ///< action_rows() x n, as stored and evaluated
    Matrix<Scalar> env_actions;  ///< what the environment gets: tanh(actions) with squash_actions
    RowVector<Scalar> values, log_probs;
  };

  /// Samples (or, deterministic, takes the mean / most likely) actions for a batch.
  [[nodiscard]] Action act(const PolicyInput<Scalar>& in, Rng& rng,
                           bool deterministic = false) const {
    ActorCriticCache<Scalar> c;
    Action out;
    act(in, rng, out, c, deterministic);
    return out;
  }
  /// The same into `out`, with the forward pass in `c` (both reused from call to call).
  void act(const PolicyInput<Scalar>& in, Rng& rng, Action& out, ActorCriticCache<Scalar>& c,
           bool deterministic = false) const {
    forward(in, c);
    out.values = c.value;
    if (config_.discrete) {
      using C = nn::Categorical<Scalar>;
      std::vector<Index>& a = c.indices;
      if (deterministic)
        C::mode(c.dist, a);
      else
        C::sample(c.dist, rng, a, c.categorical);
      out.actions.resize(1, Index(a.size()));
      for (std::size_t j = 0; j < a.size(); ++j) out.actions(0, Index(j)) = Scalar(a[j]);
      C::log_prob(c.dist, a, out.log_probs, c.categorical);
    } else {
      if (deterministic)
        out.actions = c.dist;  // the mode
      else
        gaussian_->sample(c.dist, rng, out.actions, c.gaussian);
      gaussian_log_prob(c.dist, out.actions, out.log_probs, c.gaussian);
    }
    if (squashes())
      out.env_actions = out.actions.array().tanh().matrix();
    else
      out.env_actions = out.actions;
  }

  /// V(s) for a batch.
  [[nodiscard]] RowVector<Scalar> value(const PolicyInput<Scalar>& in) const {
    ActorCriticCache<Scalar> c;
    forward(in, c);
    return c.value;
  }
  /// V(s) for a batch, in c.value (the forward pass in `c`, reused from call to call).
  const RowVector<Scalar>& value(const PolicyInput<Scalar>& in, ActorCriticCache<Scalar>& c) const {
    forward(in, c);
    return c.value;
  }

  struct Evaluation {
    RowVector<Scalar> values, log_probs, entropy;  ///< per sample
  };

  /// Values, log pi(a | s) and entropies of given actions (PPO's evaluate_actions).
  Evaluation evaluate(const PolicyInput<Scalar>& in, const Matrix<Scalar>& actions,
                      ActorCriticCache<Scalar>& c) const {
    Evaluation e;
    evaluate(in, actions, c, e);
    return e;
  }
  /// The same into `e` (its storage reused).
  void evaluate(const PolicyInput<Scalar>& in, const Matrix<Scalar>& actions,
                ActorCriticCache<Scalar>& c, Evaluation& e) const {
    forward(in, c);
    detail::require_shape("ActorCritic::evaluate: actions", actions, action_rows(), in.samples());
    e.values = c.value;
    if (config_.discrete) {
      using C = nn::Categorical<Scalar>;
      indices(actions, c.indices);
      C::log_prob(c.dist, c.indices, e.log_probs, c.categorical);
      C::entropy(c.dist, e.entropy, c.categorical);
    } else {
      gaussian_log_prob(c.dist, actions, e.log_probs, c.gaussian);
      e.entropy.setConstant(in.samples(), gaussian_->entropy(c.gaussian));
    }
  }

  /// Backward from per-sample gradients of the loss with respect to the values, the log-probs
  /// and the entropies of the last `evaluate`; accumulates every parameter's gradient and,
  /// when `dinput` is not null, sets dL/d(input) for each given input (the latent's is what an
  /// encoder trained through the RL loss needs).
  void backward(const Matrix<Scalar>& actions, const RowVector<Scalar>& dvalue,
                const RowVector<Scalar>& dlogp, const RowVector<Scalar>& dentropy,
                ActorCriticCache<Scalar>& c, PolicyInput<Scalar>* dinput = nullptr) {
    backward(actions, dvalue, dlogp, dentropy, c, dinput, arena_->gradient_target());
  }
  /// The same, accumulating the parameter gradients into `grads` (see nn::GradientTarget):
  /// shards of a batch evaluated and differentiated in parallel, each into its own buffer.
  void backward(const Matrix<Scalar>& actions, const RowVector<Scalar>& dvalue,
                const RowVector<Scalar>& dlogp, const RowVector<Scalar>& dentropy,
                ActorCriticCache<Scalar>& c, PolicyInput<Scalar>* dinput,
                const nn::GradientTarget<Scalar>& grads) {
    const Index n = c.features.cols();
    detail::require(dvalue.size() == n && dlogp.size() == n && dentropy.size() == n,
                    "ActorCritic::backward: expected ", n, " gradients per term");
    auto& b = c.backward;
    Matrix<Scalar>&dha = b.dha, &dhc = b.dhc, &dfeat_a = b.dfeat_a, &dfeat_c = b.dfeat_c,
    &ddist = b.ddist;
    if (config_.discrete) {
      indices(actions, c.indices);
      nn::Categorical<Scalar>::backward(c.dist, c.indices, dlogp, dentropy, ddist, c.categorical);
    } else {
      // The Gaussian entropy is the same for every sample (it depends on log_std only).
      gaussian_->backward(c.dist, actions, dlogp, dentropy.sum() / Scalar(n), &ddist, c.gaussian,
                          grads);
      if (config_.squash_mean) nn::activation_backward(nn::Activation::Tanh, c.dist, ddist);
    }
    head_->backward(c.actor.a.back(), ddist, &dha, grads);
    value_head_->backward(c.critic.a.back(), dvalue, &dhc, grads);
    actor_->backward(dha, c.actor, &dfeat_a, grads);
    critic_->backward(dhc, c.critic, &dfeat_c, grads);
    b.dfeat = dfeat_a + dfeat_c;
    const Matrix<Scalar>& dfeat = b.dfeat;
    Index row = 0;
    for (std::size_t i = 0; i < 4; ++i) {
      const Index rows = c.embedded[i].rows();
      if (specs()[i]->dim == 0) continue;
      Matrix<Scalar>&de = b.de[i], &dn = b.dn[i];
      de = dfeat.middleRows(row, rows);
      row += rows;
      if (embed_[i]) {
        nn::activation_backward(nn::Activation::Tanh, c.embedded[i], de);
        embed_[i]->backward(c.normalised[i], de, dinput ? &dn : nullptr, grads);
      } else {
        dn.swap(de);
      }
      if (dinput) {
        // x_norm = (x - mean) / sqrt(var + 1e-8) where the input is normalised and var != 0.
        if (specs()[i]->normalise)
          for (Index r = 0; r < dn.rows(); ++r) {
            const double var = rms_[i]->var()(r);
            if (var != 0) dn.row(r) /= Scalar(std::sqrt(var + 1e-8));
          }
        input(*dinput, i) = dn;
      }
    }
  }

  /// Saves or restores the parameters and the running statistics of the four inputs (see
  /// core/archive.hpp); everything else is the constructor's configuration.
  template <class Archive>
  void serialize(Archive& ar) {
    ar("parameters", *arena_);
    for (std::size_t i = 0; i < 4; ++i) ar(std::string("rms.") + names[i], *rms_[i]);
  }

 private:
  static constexpr std::array<const char*, 4> names{"state", "latent", "belief", "task"};

  [[nodiscard]] bool squashes() const { return !config_.discrete && config_.squash_actions; }

  /// log N(a; mean, sigma), minus the tanh Jacobian sum log(1 - tanh(a)^2) with squash_actions
  /// (a constant of the parameters: the gradients are the Gaussian's), written stably as
  /// log(1 - tanh(a)^2) = 2 (log 2 - a - softplus(-2 a)).
  [[nodiscard]] RowVector<Scalar> gaussian_log_prob(const Matrix<Scalar>& mean,
                                                    const Matrix<Scalar>& a) const {
    typename nn::DiagGaussian<Scalar>::Workspace w;
    RowVector<Scalar> lp;
    gaussian_log_prob(mean, a, lp, w);
    return lp;
  }
  void gaussian_log_prob(const Matrix<Scalar>& mean, const Matrix<Scalar>& a, RowVector<Scalar>& lp,
                         typename nn::DiagGaussian<Scalar>::Workspace& w) const {
    gaussian_->log_prob(mean, a, lp, w);
    if (squashes()) {
      const auto x = a.array();
      const auto softplus =
          ((-Scalar(2) * x).max(Scalar(0)) + (-(Scalar(2) * x).abs()).exp().log1p());
      lp -= (Scalar(2) * (Scalar(std::log(2.0)) - x - softplus)).colwise().sum().matrix();
    }
  }

  [[nodiscard]] std::array<const PolicyInputSpec*, 4> specs() const {
    return {&config_.state, &config_.latent, &config_.belief, &config_.task};
  }
  static const Matrix<Scalar>& input(const PolicyInput<Scalar>& in, std::size_t i) {
    return i == 0 ? in.state : i == 1 ? in.latent : i == 2 ? in.belief : in.task;
  }
  static Matrix<Scalar>& input(PolicyInput<Scalar>& in, std::size_t i) {
    return i == 0 ? in.state : i == 1 ? in.latent : i == 2 ? in.belief : in.task;
  }
  static void indices(const Matrix<Scalar>& actions, std::vector<Index>& a) {
    a.resize(static_cast<std::size_t>(actions.cols()));
    for (Index j = 0; j < actions.cols(); ++j)
      a[std::size_t(j)] = static_cast<Index>(actions(0, j));
  }
  /// (x - mean) / sqrt(var + 1e-8), leaving entries with zero variance unscaled (the reference).
  void normalise(std::size_t i, const Matrix<Scalar>& x, Matrix<Scalar>& out) const {
    out = x;
    if (!specs()[i]->normalise) return;
    const RunningMeanStd& rms = *rms_[i];
    for (Index r = 0; r < x.rows(); ++r) {
      out.row(r).array() -= Scalar(rms.mean()(r));
      if (rms.var()(r) != 0) out.row(r) /= Scalar(std::sqrt(rms.var()(r) + 1e-8));
    }
  }
  PolicyConfig config_;
  std::unique_ptr<nn::ParameterArena<Scalar>> arena_;
  std::array<std::optional<RunningMeanStd>, 4> rms_;
  std::array<std::optional<nn::Linear<Scalar>>, 4> embed_;
  std::optional<nn::Mlp<Scalar>> actor_, critic_;
  std::optional<nn::Linear<Scalar>> value_head_, head_;
  std::optional<nn::DiagGaussian<Scalar>> gaussian_;
};

}  // namespace hyperx::rl

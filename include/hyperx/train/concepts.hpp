// What the agent's template parameters must provide: every member the Agent, its evaluation,
// its checkpoints and its callbacks use, so that a type satisfying a concept compiles inside
// the Agent. Each concept has a check that fails with one readable sentence naming the first
// missing member (a static_assert) instead of a page of substitution errors.
#pragma once

#include <concepts>
#include <cstdint>
#include <vector>

#include "hyperx/bonus/compose.hpp"
#include "hyperx/core/archive.hpp"
#include "hyperx/env/environment.hpp"
#include "hyperx/vae/belief.hpp"
#include "hyperx/vae/config.hpp"

namespace hyperx::train {

namespace concepts_detail {

/// The arguments the agent passes a belief model, by scalar type: inputs as const matrices,
/// the recurrent state and the belief as outputs (task ids as a temporary, see the concept).
template <class S>
struct EncoderArgs {
  Index n;
  const Matrix<S> x;
  Matrix<S> hidden;
  vae::Belief<S> belief;
  const RowVector<double> done;
};

}  // namespace concepts_detail

/// A belief model (vae::VariBad, rl2::Rl2, or your own; docs/extending.md):
///   scalar_type                                   float or double
///   M(const VaeConfig&, num_envs, horizon, seed)  sizes come from the config
///   prior(n) const -> Belief                      b_0 of n fresh meta-episodes
///   hidden_size() const -> Index                  rows of the recurrent state
///   step(a, s', r, hidden&, belief&) const        one online update of the belief
///   reset_hidden(hidden&, done) const             restart where a meta-episode ended
///   encode_running(belief&, hidden&)              re-encode the running meta-episodes
///   observe(s, a, r, s', done, tasks, task_ids)   one step of every environment
///   ready() const -> bool                         whether update() has data
///   update() -> vae::ElboLosses                   one training step (zeros if it has none)
///   serialize(Archive&)                           checkpoints
/// Optional: rl::LatentEncoder (trained through the policy loss, as RL2), and the bonuses'
/// interfaces bonus::ScoresTransitions and bonus::ReplaysHyperStates.
template <class M>
concept BeliefEncoder = requires {
  typename M::scalar_type;
}
&&std::constructible_from<M, const vae::VaeConfig&, Index, Index, std::uint64_t>&& requires(
    M m, const M cm, concepts_detail::EncoderArgs<typename M::scalar_type>& a, ArchiveWriter& w,
    ArchiveReader& r) {
  { cm.prior(a.n) } -> std::same_as<vae::Belief<typename M::scalar_type>>;
  { cm.hidden_size() } -> std::convertible_to<Index>;
  cm.step(a.x, a.x, a.x, a.hidden, a.belief);
  cm.reset_hidden(a.hidden, a.done);
  m.encode_running(a.belief, a.hidden);
  m.observe(a.x, a.x, a.x, a.x, a.done, a.x, std::vector<Index>{});
  { cm.ready() } -> std::convertible_to<bool>;
  { m.update() } -> std::same_as<vae::ElboLosses>;
  m.serialize(w);
  m.serialize(r);
};

/// Optional: a belief model whose belief is the environment's exact one (oracle::BeliefOracle
/// over an env::HasBelief environment). The agent reads env.belief() after every step and
/// reset and passes it to `from_environment(beliefs, out)`; the belief vector is `out.mean`,
/// `out.logvar` has no rows.
template <class M>
concept ReadsEnvironmentBelief = requires(const M cm, const Matrix<double>& beliefs,
                                          vae::Belief<typename M::scalar_type>& out) {
  cm.from_environment(beliefs, out);
};

/// Optional: a belief model that acts without allocating. `M::StepWorkspace` holds what
/// `step` and `prior` compute on the way; the agent keeps one for its rollout and passes it to
/// step(actions, states, rewards, hidden, out, workspace) and prior(n, out, workspace).
template <class M>
concept HasStepWorkspace = requires(const M cm, typename M::StepWorkspace& w,
                                    const Matrix<typename M::scalar_type>& x,
                                    Matrix<typename M::scalar_type>& hidden,
                                    vae::Belief<typename M::scalar_type>& out) {
  cm.step(x, x, x, hidden, out, w);
  cm.prior(Index{1}, out, w);
};

/// M::StepWorkspace where M has one, else an empty stand-in.
struct NoStepWorkspace {};
template <class M>
struct step_workspace {
  using type = NoStepWorkspace;
};
template <HasStepWorkspace M>
struct step_workspace<M> {
  using type = typename M::StepWorkspace;
};
template <class M>
using step_workspace_t = typename step_workspace<M>::type;

/// A first-order optimizer over one flat parameter vector: built from (size, Options) where
/// Options has a learning rate `lr` (and `eps`, when it has one, is set from the PPO config);
/// `step(values, grads)`; the learning rate can be read and changed (annealing); `serialize`
/// for checkpoints. The Agent's Optimizer trains the policy; each belief model names its own
/// (vae::VariBad<S, Optimizer>, rl2::Rl2<S, Optimizer>); the RND predictor uses Adam.
template <class O, class Scalar>
concept Optimizer = requires {
  typename O::Options;
}
&&std::constructible_from<O, Index, typename O::Options>&& requires(
    O o, const O co, typename O::Options opt, Vector<Scalar>& v, const Vector<Scalar>& g, double lr,
    ArchiveWriter& w, ArchiveReader& r) {
  opt.lr = lr;
  o.step(v, g);
  o.set_learning_rate(lr);
  { co.learning_rate() } -> std::convertible_to<double>;
  o.serialize(w);
  o.serialize(r);
};

/// One sentence per missing member of a belief model.
template <class M>
constexpr bool check_belief_encoder() {
  static_assert(
      requires { typename M::scalar_type; },
      "hyperx::Agent: the belief model needs `using scalar_type = float` (or double)");
  if constexpr (requires { typename M::scalar_type; }) {
    using S = typename M::scalar_type;
    using Args = concepts_detail::EncoderArgs<S>;
    static_assert(std::constructible_from<M, const vae::VaeConfig&, Index, Index, std::uint64_t>,
                  "hyperx::Agent: the belief model needs a constructor "
                  "(const vae::VaeConfig&, Index num_envs, Index horizon, std::uint64_t seed)");
    static_assert(
        requires(const M cm, Index n) {
          { cm.prior(n) } -> std::same_as<vae::Belief<S>>;
        },
        "hyperx::Agent: the belief model needs `vae::Belief<S> prior(Index n) const`");
    static_assert(
        requires(const M cm) {
          { cm.hidden_size() } -> std::convertible_to<Index>;
        },
        "hyperx::Agent: the belief model needs `Index hidden_size() const`");
    static_assert(
        requires(const M cm, Args& a) { cm.step(a.x, a.x, a.x, a.hidden, a.belief); },
        "hyperx::Agent: the belief model needs `void step(actions, states, rewards, "
        "Matrix<S>& hidden, vae::Belief<S>& out) const`");
    static_assert(
        requires(const M cm, Args& a) { cm.reset_hidden(a.hidden, a.done); },
        "hyperx::Agent: the belief model needs `void reset_hidden(Matrix<S>& hidden, "
        "const RowVector<double>& done) const`");
    static_assert(
        requires(M m, Args & a) { m.encode_running(a.belief, a.hidden); },
        "hyperx::Agent: the belief model needs `void encode_running(vae::Belief<S>&, "
        "Matrix<S>& hidden)`");
    static_assert(
        requires(M m, Args & a) {
          m.observe(a.x, a.x, a.x, a.x, a.done, a.x, std::vector<Index>{});
        },
        "hyperx::Agent: the belief model needs `void observe(prev_states, actions, rewards, "
        "next_states, done, tasks, task_ids)`");
    static_assert(
        requires(const M cm) {
          { cm.ready() } -> std::convertible_to<bool>;
        },
        "hyperx::Agent: the belief model needs `bool ready() const`");
    static_assert(
        requires(M m) {
          { m.update() } -> std::same_as<vae::ElboLosses>;
        },
        "hyperx::Agent: the belief model needs `vae::ElboLosses update()`");
    static_assert(
        requires(M m, ArchiveWriter & w, ArchiveReader & r) {
          m.serialize(w);
          m.serialize(r);
        },
        "hyperx::Agent: the belief model needs `template <class Archive> void "
        "serialize(Archive&)` (checkpoints)");
  }
  return BeliefEncoder<M>;
}

/// One sentence per missing member of a bonus.
template <class B, class S, class Model>
constexpr bool check_bonus_model() {
  static_assert(
      std::constructible_from<B, const bonus::BonusConfig&, const bonus::BonusDims&, std::uint64_t>,
      "hyperx::Agent: the bonus needs a constructor (const bonus::BonusConfig&, "
      "const bonus::BonusDims&, std::uint64_t seed)");
  static_assert(
      requires(B b, const bonus::BonusBatch<S>& batch, Model* m, Rng& rng) {
        { b.reward(batch, m, rng) } -> std::same_as<bonus::BonusValue<S>>;
      },
      "hyperx::Agent: the bonus needs `bonus::BonusValue<S> reward(const BonusBatch<S>&, "
      "Model*, Rng&)` for the agent's belief model type");
  static_assert(
      requires(B b, Model * m, Rng & rng) { b.update(1.0, m, rng); },
      "hyperx::Agent: the bonus needs `void update(double frames, Model*, Rng&)`");
  static_assert(
      requires {
        { B::part_names() } -> std::same_as<std::vector<std::string>>;
      },
      "hyperx::Agent: the bonus needs `static std::vector<std::string> part_names()` (the "
      "names of the parts reward() reports, in order)");
  static_assert(
      requires(B b, ArchiveWriter & w, ArchiveReader & r) {
        b.serialize(w);
        b.serialize(r);
      },
      "hyperx::Agent: the bonus needs `template <class Archive> void serialize(Archive&)`");
  return bonus::BonusModel<B, S, Model>;
}

/// One sentence per missing member of an optimizer.
template <class O, class S>
constexpr bool check_optimizer() {
  static_assert(
      requires(typename O::Options o) { o.lr = 1.0; },
      "hyperx::Agent: the optimizer needs `struct Options` with a `double lr`");
  if constexpr (requires { typename O::Options; }) {
    static_assert(std::default_initializable<typename O::Options>,
                  "hyperx::Agent: the optimizer's Options must be default-constructible (the "
                  "agent sets lr, and eps where it exists, on `Options{}`)");
    static_assert(std::constructible_from<O, Index, typename O::Options>,
                  "hyperx::Agent: the optimizer needs a constructor (Index size, Options)");
    static_assert(
        requires(O o, Vector<S> & v, const Vector<S>& g) { o.step(v, g); },
        "hyperx::Agent: the optimizer needs `void step(values, grads)`");
    static_assert(
        requires(O o, const O co) {
          { co.learning_rate() } -> std::convertible_to<double>;
          o.set_learning_rate(1.0);
        },
        "hyperx::Agent: the optimizer needs `double learning_rate() const` and "
        "`void set_learning_rate(double)`");
    static_assert(
        requires(O o, ArchiveWriter & w, ArchiveReader & r) {
          o.serialize(w);
          o.serialize(r);
        },
        "hyperx::Agent: the optimizer needs `template <class Archive> void "
        "serialize(Archive&)` (checkpoints)");
  }
  return Optimizer<O, S>;
}

template <class Encoder, class Bonus, class Opt, class Env>
constexpr bool check_agent_parameters() {
  constexpr bool encoder_ok = check_belief_encoder<Encoder>();
  if constexpr (encoder_ok) {
    using S = typename Encoder::scalar_type;
    (void)check_bonus_model<Bonus, S, Encoder>();
    (void)check_optimizer<Opt, S>();
  }
  static_assert(env::check_environment<Env>());
  if constexpr (encoder_ok)
    static_assert(!ReadsEnvironmentBelief<Encoder> || env::HasBelief<Env>,
                  "hyperx::Agent: a belief oracle needs an environment with an exact belief "
                  "(env::HasBelief: `Vector<double> belief() const`)");
  return true;
}

}  // namespace hyperx::train

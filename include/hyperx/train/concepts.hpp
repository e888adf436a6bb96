// What the agent's template parameters must provide. Each concept has a check that fails with
// one readable sentence (a static_assert) instead of a page of substitution errors.
#pragma once

#include <concepts>
#include <cstdint>

#include "hyperx/bonus/compose.hpp"
#include "hyperx/env/environment.hpp"
#include "hyperx/optim/adam.hpp"
#include "hyperx/vae/varibad.hpp"

namespace hyperx::train {

/// A belief model: built from (VaeConfig, num_envs, horizon, seed); infers beliefs online
/// (encoder().prior / step), re-encodes the running trajectories, stores transitions and
/// trains itself. vae::VariBad<Scalar> is one.
template <class E>
concept BeliefEncoder = requires {
  typename E::scalar_type;
}
&&std::constructible_from<E, const vae::VaeConfig&, Index, Index, std::uint64_t>&& requires(
    E e, const E ce, Index n, vae::Belief<typename E::scalar_type>& b,
    Matrix<typename E::scalar_type>& h) {
  { ce.encoder().prior(n) } -> std::same_as<vae::Belief<typename E::scalar_type>>;
  ce.encode_running(b, h);
  e.buffer();
  { e.update() } -> std::same_as<vae::ElboLosses>;
};

/// A first-order optimizer over one flat parameter vector: built from (size, Options) where
/// Options has a learning rate `lr`; `step(values, grads)`; the learning rate can be changed.
template <class O, class Scalar>
concept Optimizer = requires {
  typename O::Options;
}
&&std::constructible_from<O, Index, typename O::Options>&& requires(O o, typename O::Options opt,
                                                                    Vector<Scalar>& v,
                                                                    const Vector<Scalar>& g,
                                                                    double lr) {
  opt.lr = lr;
  o.step(v, g);
  o.set_learning_rate(lr);
  { o.learning_rate() } -> std::convertible_to<double>;
};

template <class Encoder, class Bonus, class Opt, class Env>
constexpr bool check_agent_parameters() {
  static_assert(BeliefEncoder<Encoder>,
                "hyperx::Agent: Encoder must be a belief model such as vae::VariBad<float> "
                "(scalar_type; constructible from (VaeConfig, num_envs, horizon, seed); "
                "encoder().prior(n), encode_running(belief, hidden), buffer(), update())");
  if constexpr (BeliefEncoder<Encoder>) {
    using S = typename Encoder::scalar_type;
    static_assert(bonus::BonusModel<Bonus, S>,
                  "hyperx::Agent: BonusModel must be a bonus such as bonus::HyperX<float> or "
                  "bonus::None<float> over the encoder's scalar type (constructible from "
                  "(BonusConfig, BonusDims, seed); reward(batch, model, rng); update(frames, "
                  "model, rng))");
    static_assert(Optimizer<Opt, S>,
                  "hyperx::Agent: Optimizer must be such as optim::Adam<float> (Options with "
                  "lr; constructible from (size, Options); step(values, grads); "
                  "learning_rate(); set_learning_rate(lr))");
  }
  static_assert(env::check_environment<Env>());
  return true;
}

}  // namespace hyperx::train

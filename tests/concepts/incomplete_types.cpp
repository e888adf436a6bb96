// Compile-time tests of the agent's concepts (train/concepts.hpp, env/environment.hpp): an
// Agent whose belief model, bonus, optimizer or environment lacks one member must fail with
// the one sentence naming that member. Each case is one build of this file with
// -DHYPERX_CASE=<name> (tests/CMakeLists.txt checks the compiler's output for the sentence);
// the `control` case has every member and must compile, so the other cases cannot pass
// because this file is broken. The parts wrap the library's own (vae::VariBad, bonus::None,
// optim::Adam, env::TreasureMountain) and forward exactly the members the concepts name, no
// more: the control also proves that these members are all the Agent needs.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <hyperx/agent.hpp>

// The cases. HX_IS(name) is true in the build of case `name`.
#define HX_CASE_control 1
#define HX_CASE_belief_model_without_step 2
#define HX_CASE_belief_model_without_observe 3
#define HX_CASE_belief_model_without_serialize 4
#define HX_CASE_bonus_without_part_names 5
#define HX_CASE_bonus_without_update 6
#define HX_CASE_optimizer_without_set_learning_rate 7
#define HX_CASE_optimizer_without_serialize 8
#define HX_CASE_environment_without_serialize 9
#define HX_CASE_environment_without_reset 10
#define HX_CASE_environment_discrete_with_int_action 11
#define HX_CASE_belief_oracle_without_belief 12

#define HX_CAT2(a, b) a##b
#define HX_CAT(a, b) HX_CAT2(a, b)
#define HX_ID HX_CAT(HX_CASE_, HYPERX_CASE)
#define HX_IS(name) (HX_ID == HX_CASE_##name)

#ifndef HYPERX_CASE
#error "build with -DHYPERX_CASE=<case>, one of the HX_CASE_ names above"
#elif HX_ID == 0
#error "unknown HYPERX_CASE"
#endif

namespace hyperx_concept_case {

using namespace hyperx;

// The parts are templates so that only the control, which calls their member functions,
// instantiates those of the library's parts: a case that fails takes seconds, not a minute.

/// vae::VariBad<float> as the agent uses it (train::BeliefEncoder).
template <class Inner = vae::VariBad<float>>
class BeliefModel {
 public:
  using scalar_type = float;

  BeliefModel(const vae::VaeConfig& config, Index num_envs, Index horizon, std::uint64_t seed)
      : m_(config, num_envs, horizon, seed) {}

  [[nodiscard]] vae::Belief<float> prior(Index n) const { return m_.prior(n); }
  [[nodiscard]] Index hidden_size() const { return m_.hidden_size(); }
#if !HX_IS(belief_model_without_step)
  void step(const MatrixRef<float>& actions, const MatrixRef<float>& states,
            const MatrixRef<float>& rewards, Matrix<float>& hidden, vae::Belief<float>& out) const {
    m_.step(actions, states, rewards, hidden, out);
  }
#endif
  void reset_hidden(Matrix<float>& hidden, const Eigen::Ref<const RowVector<double>>& done) const {
    m_.reset_hidden(hidden, done);
  }
  void encode_running(vae::Belief<float>& belief, Matrix<float>& hidden) {
    m_.encode_running(belief, hidden);
  }
#if !HX_IS(belief_model_without_observe)
  void observe(const MatrixRef<float>& prev_obs, const MatrixRef<float>& actions,
               const MatrixRef<float>& rewards, const MatrixRef<float>& next_obs,
               const Eigen::Ref<const RowVector<double>>& done, const MatrixRef<float>& tasks,
               const std::vector<Index>& task_ids) {
    m_.observe(prev_obs, actions, rewards, next_obs, done, tasks, task_ids);
  }
#endif
  [[nodiscard]] bool ready() const { return m_.ready(); }
  vae::ElboLosses update() { return m_.update(); }
#if !HX_IS(belief_model_without_serialize)
  template <class Archive>
  void serialize(Archive& ar) {
    ar("model", m_);
  }
#endif

 private:
  Inner m_;
};

/// A bonus (bonus::BonusModel) for BeliefModel: bonus::None's members. Not bonus::None itself,
/// so the agent takes its bonus code paths.
template <class Inner = bonus::None<float>>
class BonusModel {
 public:
  BonusModel(const bonus::BonusConfig& config, const bonus::BonusDims& dims, std::uint64_t seed)
      : b_(config, dims, seed) {}

  bonus::BonusValue<float> reward(const bonus::BonusBatch<float>& batch, BeliefModel<>* model,
                                  Rng& rng) {
    return b_.reward(batch, model, rng);
  }
#if !HX_IS(bonus_without_update)
  void update(double frames, BeliefModel<>* model, Rng& rng) { b_.update(frames, model, rng); }
#endif
#if !HX_IS(bonus_without_part_names)
  static std::vector<std::string> part_names() { return Inner::part_names(); }
#endif
  template <class Archive>
  void serialize(Archive& ar) {
    ar("bonus", b_);
  }

 private:
  Inner b_;
};

/// optim::Adam<float> as the policy's optimizer (train::Optimizer).
template <class Inner = optim::Adam<float>>
class Optimizer {
 public:
  using Options = typename Inner::Options;

  Optimizer(Index size, Options options) : o_(size, options) {}

  void step(Vector<float>& values, const Vector<float>& grads) { o_.step(values, grads); }
  [[nodiscard]] double learning_rate() const { return o_.learning_rate(); }
#if !HX_IS(optimizer_without_set_learning_rate)
  void set_learning_rate(double lr) { o_.set_learning_rate(lr); }
#endif
#if !HX_IS(optimizer_without_serialize)
  template <class Archive>
  void serialize(Archive& ar) {
    ar("optimizer", o_);
  }
#endif

 private:
  Inner o_;
};

/// An environment (env::Environment) wrapping Inner, with Inner's action type unless given.
template <class Inner, class ActionType = typename Inner::Action>
class Environment {
 public:
  using Action = ActionType;
  static constexpr bool truncates_at_horizon = Inner::truncates_at_horizon;

  [[nodiscard]] env::Box observation_space() const { return e_.observation_space(); }
  [[nodiscard]] auto action_space() const { return e_.action_space(); }
  [[nodiscard]] Index max_episode_steps() const { return e_.max_episode_steps(); }
  [[nodiscard]] Index task_dim() const { return e_.task_dim(); }
  Vector<double> sample_task(Rng& rng) { return e_.sample_task(rng); }
  void set_task(const Vector<double>& task) { e_.set_task(task); }
  [[nodiscard]] Vector<double> task() const { return e_.task(); }
#if !HX_IS(environment_without_reset)
  Vector<double> reset() { return e_.reset(); }
#endif
  env::StepResult step(const Action& action) {
    return e_.step(static_cast<typename Inner::Action>(action));
  }
#if !HX_IS(environment_without_serialize)
  template <class Archive>
  void serialize(Archive& ar) {
    ar("env", e_);
  }
#endif

 private:
  Inner e_;
};

#if HX_IS(environment_discrete_with_int_action)
using Env = Environment<env::MultiStageGridWorld, int>;
#else
using Env = Environment<env::TreasureMountain>;
#endif

#if HX_IS(belief_oracle_without_belief)
// The belief oracle reads env.belief(), which Treasure Mountain does not have.
using TestAgent = Agent<oracle::BeliefOracle<float>, bonus::None<float>, optim::Adam<float>,
                        env::TreasureMountain>;
#else
using TestAgent = Agent<BeliefModel<>, BonusModel<>, Optimizer<>, Env>;
#endif

#if HX_IS(control)
// Every member function of the Agent, for both kinds of action space, and its member
// templates: training, checkpoints.
using DiscreteEnv = Environment<env::MultiStageGridWorld>;
using DiscreteAgent = Agent<BeliefModel<>, BonusModel<>, Optimizer<>, DiscreteEnv>;

template <class A>
void use(A& agent, const std::filesystem::path& dir) {
  agent.train();
  train::save_checkpoint(agent, dir);
  train::load_checkpoint(agent, dir);
}

template void use(TestAgent&, const std::filesystem::path&);
template void use(DiscreteAgent&, const std::filesystem::path&);

}  // namespace hyperx_concept_case

namespace hx = hyperx_concept_case;
template class hx::BeliefModel<>;
template class hx::BonusModel<>;
template class hx::Optimizer<>;
template class hx::Environment<hyperx::env::TreasureMountain>;
template class hx::Environment<hyperx::env::MultiStageGridWorld>;
template class hyperx::Agent<hx::BeliefModel<>, hx::BonusModel<>, hx::Optimizer<>, hx::Env>;
template class hyperx::Agent<hx::BeliefModel<>, hx::BonusModel<>, hx::Optimizer<>, hx::DiscreteEnv>;
#else
// Instantiating the class runs its first line, the concepts' check.
static_assert(sizeof(TestAgent) > 0);

}  // namespace hyperx_concept_case
#endif

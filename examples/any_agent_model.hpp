// AnyAgent (any_agent.hpp) for one agent type: the library's Agent, Actor and Bamdp behind
// the run-time interface. make_any<Env>() dispatches on the method; train_<env>.cpp
// instantiates it beside hyperx-train's drivers, so each agent is compiled once for both.
#pragma once

#include <exception>
#include <memory>
#include <string>
#include <utility>

#include "any_agent.hpp"
#include "trainer.hpp"

namespace hyperx::cli {

namespace any_detail {

namespace fs = std::filesystem;

/// The user's hooks as a callback. A hook that throws stops training after its iteration;
/// the exception is kept for rethrow() once Agent::train has returned (after every callback's
/// on_end: the checkpoint is saved as on any stop).
struct Hooks {
  const TrainOptions& options;
  std::exception_ptr error;

  template <class F>
  void guard(F&& f) {
    try {
      f();
    } catch (...) {
      error = std::current_exception();
    }
  }
  template <class A>
  void on_evaluation(A&, const train::EvalReport& report) {
    if (options.on_evaluation && !error) guard([&] { options.on_evaluation(report); });
  }
  template <class A>
  bool on_iteration(A&, const train::IterationStats& stats) {
    bool stop = false;
    if (options.on_iteration && !error) guard([&] { stop = options.on_iteration(stats); });
    return stop || error != nullptr;
  }
  void rethrow() const {
    if (error) std::rethrow_exception(error);
  }
};

/// An action from the interface's vector form: its one entry as an index for Discrete actions.
template <class Env>
typename Env::Action env_action(const Env& e, const Vector<double>& action, const char* who) {
  if constexpr (env::DiscreteActions<Env>) {
    const Index n = e.action_space().n;
    detail::require(action.size() == 1 && std::isfinite(action(0)) &&
                        action(0) == std::floor(action(0)) && action(0) >= 0 && action(0) < n,
                    who, ": expected an action in [0, ", n, "), got ",
                    action.size() == 1 ? std::to_string(action(0)) : "a vector");
    return Index(action(0));
  } else {
    const Index dim = e.action_space().dim();
    detail::require(action.size() == dim, who, ": expected an action of ", dim, " entries, got ",
                    action.size());
    detail::require(action.allFinite(), who, ": the action is not finite");
    return action;
  }
}

/// The interface's vector form of an action.
template <class Action>
Vector<double> vector_of(const Action& a) {
  if constexpr (std::is_same_v<Action, Index>)
    return Vector<double>::Constant(1, double(a));
  else
    return a;
}

template <class A>
class ActorModel final : public AnyActor {
 public:
  ActorModel(const A& agent, ActorOptions options) : actor_(agent, options) {}
  [[nodiscard]] Index observation_dim() const override { return actor_.observation_dim(); }
  [[nodiscard]] Index steps() const override { return actor_.steps(); }
  [[nodiscard]] Matrix<double> belief_mean() const override {
    return actor_.belief().mean.template cast<double>();
  }
  [[nodiscard]] Matrix<double> belief_logvar() const override {
    return actor_.belief().logvar.template cast<double>();
  }
  Vector<double> reset(const Vector<double>& observation, const Vector<double>& task) override {
    return vector_of(actor_.reset(observation, task));
  }
  Vector<double> act(const Vector<double>& observation, double reward) override {
    return vector_of(actor_.act(observation, reward));
  }

 private:
  Actor<A> actor_;
};

template <class Env>
class EnvModel final : public AnyEnv {
 public:
  EnvModel(Env prototype, Index episodes, std::uint64_t seed)
      : bamdp_(std::move(prototype), episodes), rng_(seed) {
    if constexpr (env::SeedsNoise<Env>) bamdp_.env().seed(Rng(seed).stream(1)());
  }
  [[nodiscard]] Index observation_dim() const override { return bamdp_.observation_dim(); }
  [[nodiscard]] Index horizon() const override { return bamdp_.horizon(); }
  [[nodiscard]] Index episodes_per_task() const override { return bamdp_.episodes_per_task(); }
  [[nodiscard]] Vector<double> task() const override { return bamdp_.env().task(); }
  Vector<double> reset(const Vector<double>& task) override {
    started_ = true;
    if (task.size() == 0) return bamdp_.reset(rng_);
    const Index dim = bamdp_.env().task_dim();
    detail::require(task.size() == dim && task.allFinite(), "Env.reset: expected a task of ", dim,
                    " finite entries, got ", task.size(), task.allFinite() ? "" : " (not finite)");
    return bamdp_.reset(task);
  }
  env::BamdpStep step(const Vector<double>& action) override {
    detail::require(started_, "Env.step: call reset() first, to start a meta-episode");
    bamdp_.step(env_action(bamdp_.env(), action, "Env.step"), step_);
    if (step_.done) started_ = false;
    return step_;
  }

 private:
  env::Bamdp<Env> bamdp_;
  Rng rng_;
  env::BamdpStep step_;
  bool started_ = false;
};

template <class A>
class AgentModel final : public AnyAgent {
 public:
  explicit AgentModel(const AgentSpec& s)
      : env_(s.env), method_(s.method), threads_(s.threads), agent_(build(s)) {}

  [[nodiscard]] const std::string& env() const override { return env_; }
  [[nodiscard]] const std::string& method() const override { return method_; }
  [[nodiscard]] const train::AgentConfig& config() const override { return agent_->config(); }
  [[nodiscard]] std::uint64_t seed() const override { return agent_->seed(); }
  [[nodiscard]] unsigned threads() const override { return threads_; }
  [[nodiscard]] double frames() const override { return agent_->frames(); }
  [[nodiscard]] Index iteration() const override { return agent_->iteration(); }
  [[nodiscard]] double elapsed() const override { return agent_->elapsed(); }
  [[nodiscard]] bool done() const override { return agent_->done(); }
  [[nodiscard]] bool discrete_actions() const override {
    return env::DiscreteActions<typename A::env_type>;
  }
  [[nodiscard]] Index action_size() const override {
    const auto space = agent_->prototype().action_space();
    if constexpr (env::DiscreteActions<typename A::env_type>)
      return space.n;
    else
      return space.dim();
  }

  void train(const TrainOptions& t) override {
    Hooks hooks{t, nullptr};
    driver_detail::Maybe<train::Progress> progress;
    if (t.progress) progress.c.emplace();
    if (t.dir.empty()) {
      agent_->train(progress, hooks);
    } else {
      run_folder(t.dir, t.keep, t.tensorboard);
      train::CsvLog csv(t.dir);
      train::JsonLines jsonl(t.dir);
      driver_detail::Maybe<train::TensorBoard> tensorboard;
      if (t.tensorboard) tensorboard.c.emplace(t.dir / "tensorboard");
      train::PeriodicCheckpoint checkpoint(t.dir / "checkpoint");
      checkpoint.keep(t.keep);
      agent_->train(progress, csv, jsonl, tensorboard, checkpoint, hooks);
    }
    hooks.rethrow();
  }
  train::IterationStats iterate() override { return agent_->iterate(); }
  train::EvalReport evaluate(Index tasks, std::uint64_t seed, Index record) override {
    detail::require(tasks > 0, "evaluate: expected a positive number of tasks, got ", tasks);
    detail::require(record >= 0 && record <= tasks, "evaluate: record = ", record,
                    " must be in [0, tasks = ", tasks, "]");
    train::EvalReport report = agent_->evaluate(tasks, seed, record);
    // The strategy metrics read every task's record, as in training.
    if (record == tasks) report.strategy = train::strategy_of(agent_->prototype(), report);
    return report;
  }
  void extend(double num_frames) override { agent_->extend(num_frames); }
  void save(const fs::path& dir) override {
    run_folder(dir, 0, false);
    train::save_checkpoint(*agent_, dir / "checkpoint");
  }
  [[nodiscard]] std::unique_ptr<AnyActor> actor(ActorOptions options) const override {
    if constexpr (A::reads_environment_belief) {
      (void)options;
      throw Error("actor: the " + method_ +
                  " agent's belief is the environment's true posterior, which a deployed "
                  "policy has no access to; deploy an agent with a learned belief");
    } else {
      return std::make_unique<ActorModel<A>>(*agent_, options);
    }
  }
  [[nodiscard]] std::unique_ptr<AnyEnv> environment(std::uint64_t seed) const override {
    return std::make_unique<EnvModel<typename A::env_type>>(
        agent_->prototype(), agent_->config().run.max_rollouts_per_task, seed);
  }

 private:
  static LoadedAgent<A> build(const AgentSpec& s) {
    check_threads("threads", s.threads);
    const AgentOptions options{.threads = s.threads};
    if (!s.load.empty()) return load_run<A>(s.load, typename A::env_type{}, options);
    return LoadedAgent<A>(nullptr,
                          std::make_unique<A>(s.config, s.seed, typename A::env_type{}, options));
  }

  /// Makes `dir` a run folder: config.json for a folder without one (as hyperx-train writes it).
  void run_folder(const fs::path& dir, Index keep, bool tensorboard) const {
    if (fs::exists(dir / "config.json")) return;
    Options o;
    o.env = env_;
    o.method = method_;
    o.seed = agent_->seed();
    o.threads = threads_;
    o.dir = dir;
    o.keep = keep;
    o.tensorboard = tensorboard;
    o.command = "python: hyperx.Agent";
    write_run(o, train::to_json(agent_->config()));
  }

  std::string env_, method_;
  unsigned threads_;
  LoadedAgent<A> agent_;
};

}  // namespace any_detail

/// The AnyAgent of `spec.method` on the environment Env.
template <class Env>
std::unique_ptr<AnyAgent> make_any(const AgentSpec& spec) {
  return with_agent_type<Env>(spec.method, spec.env, [&]<class A>() -> std::unique_ptr<AnyAgent> {
    return std::make_unique<any_detail::AgentModel<A>>(spec);
  });
}

}  // namespace hyperx::cli

// An agent chosen at run time: any environment and method by name behind one interface, for
// the Python module (python/). The agents themselves are compiled once, in the trainers'
// translation units (train_<env>.cpp, through any_agent_model.hpp), beside hyperx-train's
// drivers; this header stays light: no agent templates.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>

#include <hyperx/env/bamdp.hpp>
#include <hyperx/train/actor.hpp>
#include <hyperx/train/report.hpp>

#include "cli.hpp"

namespace hyperx::cli {

/// The policy of one agent, step by step, with its belief (a hyperx::Actor). Actions are
/// vectors: one entry, the index, for a discrete action space.
class AnyActor {
 public:
  virtual ~AnyActor() = default;
  [[nodiscard]] virtual Index observation_dim() const = 0;
  [[nodiscard]] virtual Index steps() const = 0;
  /// The belief after the last step: mean and log-variance (the RL2 core's state for RL2).
  [[nodiscard]] virtual Matrix<double> belief_mean() const = 0;
  [[nodiscard]] virtual Matrix<double> belief_logvar() const = 0;
  virtual Vector<double> reset(const Vector<double>& observation, const Vector<double>& task) = 0;
  virtual Vector<double> act(const Vector<double>& observation, double reward) = 0;
};

/// The agent's BAMDP (env::Bamdp of its environment with its episodes per task), with its own
/// stream of tasks.
class AnyEnv {
 public:
  virtual ~AnyEnv() = default;
  [[nodiscard]] virtual Index observation_dim() const = 0;
  [[nodiscard]] virtual Index horizon() const = 0;
  [[nodiscard]] virtual Index episodes_per_task() const = 0;
  [[nodiscard]] virtual Vector<double> task() const = 0;
  /// A new meta-episode in a task from the task distribution, or in `task` (when not empty).
  virtual Vector<double> reset(const Vector<double>& task) = 0;
  virtual env::BamdpStep step(const Vector<double>& action) = 0;
};

/// What a training call does besides training: hooks (on_iteration returns true to stop; an
/// exception from either stops training after that iteration, is kept, and is rethrown after
/// the run has ended as usual, checkpoint included) and, with `dir`, the run folder's files.
struct TrainOptions {
  std::function<bool(const train::IterationStats&)> on_iteration;
  std::function<void(const train::EvalReport&)> on_evaluation;
  std::filesystem::path dir;  ///< empty: no files; else config.json, logs and checkpoints
  bool progress = false;      ///< train::Progress lines on stdout
  Index keep = 0;             ///< checkpoints kept besides the newest (PeriodicCheckpoint::keep)
  bool tensorboard = false;   ///< event files in dir/tensorboard/
};

/// Which agent to build: env and method by name (cli::methods()), the configuration (a preset
/// plus overrides), the seed and threads; or, with `load`, the run folder to rebuild it from.
struct AgentSpec {
  std::string env, method;
  train::AgentConfig config;
  std::uint64_t seed = 1;
  unsigned threads = 1;
  std::filesystem::path load;  ///< a run folder: configuration and state from its checkpoint
};

/// A hyperx::Agent of any composition (any_agent_model.hpp).
class AnyAgent {
 public:
  virtual ~AnyAgent() = default;
  [[nodiscard]] virtual const std::string& env() const = 0;
  [[nodiscard]] virtual const std::string& method() const = 0;
  [[nodiscard]] virtual const train::AgentConfig& config() const = 0;
  [[nodiscard]] virtual std::uint64_t seed() const = 0;
  [[nodiscard]] virtual unsigned threads() const = 0;
  [[nodiscard]] virtual double frames() const = 0;
  [[nodiscard]] virtual Index iteration() const = 0;
  [[nodiscard]] virtual double elapsed() const = 0;
  [[nodiscard]] virtual bool done() const = 0;
  /// Discrete actions (then action_size() is their count) or a vector of action_size().
  [[nodiscard]] virtual bool discrete_actions() const = 0;
  [[nodiscard]] virtual Index action_size() const = 0;

  virtual void train(const TrainOptions& options) = 0;
  virtual train::IterationStats iterate() = 0;
  virtual train::EvalReport evaluate(Index tasks, std::uint64_t seed, Index record) = 0;
  virtual void extend(double num_frames) = 0;
  /// Saves the checkpoint into `dir`/checkpoint/ and, for a folder without one, config.json:
  /// `dir` becomes a run folder (load_agent, hyperx-eval and hyperx-train --resume read it).
  virtual void save(const std::filesystem::path& dir) = 0;
  [[nodiscard]] virtual std::unique_ptr<AnyActor> actor(ActorOptions options) const = 0;
  [[nodiscard]] virtual std::unique_ptr<AnyEnv> environment(std::uint64_t seed) const = 0;
};

/// The per-environment factories (train_<env>.cpp); they throw hyperx::Error for bad input.
std::unique_ptr<AnyAgent> make_treasure_mountain(const AgentSpec& spec);
std::unique_ptr<AnyAgent> make_gridworld(const AgentSpec& spec);
std::unique_ptr<AnyAgent> make_point_robot(const AgentSpec& spec);
std::unique_ptr<AnyAgent> make_sparse_cheetah_dir(const AgentSpec& spec);  // with MuJoCo only
std::unique_ptr<AnyAgent> make_sparse_ant_goal(const AgentSpec& spec);     // with MuJoCo only

/// Builds the agent `spec` names (dispatch on spec.env).
inline std::unique_ptr<AnyAgent> make_agent(const AgentSpec& spec) {
  check_method(spec.method);
  if (spec.env == "treasure_mountain") return make_treasure_mountain(spec);
  if (spec.env == "gridworld") return make_gridworld(spec);
  if (spec.env == "point_robot") return make_point_robot(spec);
  if (spec.env == "sparse_cheetah_dir" || spec.env == "sparse_ant_goal") {
    if constexpr (have_mujoco) {
      return spec.env == "sparse_cheetah_dir" ? make_sparse_cheetah_dir(spec)
                                              : make_sparse_ant_goal(spec);
    } else {
      throw Error("env '" + spec.env +
                  "': this build has no MuJoCo (install Debian's libmujoco-dev and configure "
                  "again)");
    }
  }
  (void)presets::by_name(spec.env);  // throws, listing the names
  throw Error("no agent for environment '" + spec.env + "'");
}

/// Rebuilds the agent of the run folder `dir` (its config.json names the environment and the
/// method; the checkpoint holds the configuration, the seed and the state).
inline std::unique_ptr<AnyAgent> load_agent(const std::filesystem::path& dir, unsigned threads) {
  const RunInfo run = read_run(dir);
  AgentSpec spec{.env = run.env,
                 .method = run.method,
                 .config = run.config,
                 .seed = run.seed,
                 .threads = threads,
                 .load = dir};
  return make_agent(spec);
}

}  // namespace hyperx::cli

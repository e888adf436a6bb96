// N BAMDPs stepped in lock-step, one column per environment.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hyperx/core/error.hpp"
#include "hyperx/core/rng.hpp"
#include "hyperx/core/thread_pool.hpp"
#include "hyperx/env/bamdp.hpp"

namespace hyperx::env {

/// The batched result of one step of all environments (column i = environment i).
struct VecStep {
  Matrix<double> observations;       ///< what the step produced, before any reset
  Matrix<double> next_observations;  ///< what to act from next (see VecEnv::step)
  RowVector<double> rewards;
  RowVector<double> done;        ///< 1 where the meta-episode ended (then reset)
  RowVector<double> done_mdp;    ///< 1 where an MDP episode ended
  RowVector<double> time_limit;  ///< 1 where the MDP episode was truncated ("bad transition")
  Matrix<double> tasks;          ///< the task each step was taken in
  Matrix<double> next_tasks;     ///< the task of the next step (new where done)
  /// Environments with an exact belief (HasBelief) only: the belief after the step, before
  /// any reset, and the one to act from next (the prior where done).
  Matrix<double> beliefs, next_beliefs;
  std::vector<StepInfo> infos;
};

template <class E>
class VecEnv {
  static_assert(check_environment<E>());

 public:
  struct Options {
    Index episodes_per_task = 1;             ///< k, the reference's max_rollouts_per_task
    std::optional<bool> add_done_flag = {};  ///< default: k > 1, as the reference
    /// The pool's threads: > 1 steps the environments on it where E gains from it
    /// (steps_in_parallel); the agent runs the rest of its parallel work on it too.
    unsigned threads = 1;
  };

  /// N copies of `prototype`; environment i draws its tasks from Rng(seed).stream(i).
  VecEnv(const E& prototype, Index num_envs, std::uint64_t seed, Options options = {})
      : VecEnv([&](Index) { return prototype; }, num_envs, seed, options) {}

  /// Environment i is make(i) (for environments that differ per rank).
  VecEnv(const std::function<E(Index)>& make, Index num_envs, std::uint64_t seed,
         Options options = {})
      : options_(options), pool_(std::make_unique<ThreadPool>(options.threads)) {
    detail::require_positive("VecEnv: num_envs", num_envs);
    detail::require_positive("VecEnv: episodes_per_task", options.episodes_per_task);
    const bool flag = options.add_done_flag.value_or(options.episodes_per_task > 1);
    const Rng root(seed);
    for (Index i = 0; i < num_envs; ++i) {
      envs_.emplace_back(make(i), options.episodes_per_task, flag);
      rngs_.push_back(root.stream(static_cast<std::uint64_t>(i)));
      // Environments with noise of their own (the MuJoCo tasks' reset noise) get one
      // stream each, derived from the task stream.
      if constexpr (SeedsNoise<E>) envs_.back().env().seed(rngs_.back().stream(1)());
    }
    work_.resize(std::size_t(num_envs));
    if constexpr (DiscreteActions<E>) {
      action_dim_ = 1;
      num_actions_ = action_space().n;
    } else {
      action_dim_ = action_space().dim();
    }
  }

  /// The thread pool stepping the environments (Options::threads); the agent runs the rest of
  /// its iteration's parallel work on it too.
  [[nodiscard]] ThreadPool& pool() { return *pool_; }
  [[nodiscard]] Index num_envs() const { return static_cast<Index>(envs_.size()); }
  [[nodiscard]] Index observation_dim() const { return envs_.front().observation_dim(); }
  [[nodiscard]] Index task_dim() const { return envs_.front().env().task_dim(); }
  [[nodiscard]] auto action_space() const { return envs_.front().env().action_space(); }
  /// Rows of the action matrix `step` takes: the Box dimension, or 1 for Discrete.
  [[nodiscard]] Index action_dim() const { return action_dim_; }
  [[nodiscard]] Index horizon() const { return envs_.front().horizon(); }
  [[nodiscard]] Bamdp<E>& env(Index i) { return envs_.at(static_cast<std::size_t>(i)); }
  [[nodiscard]] const Bamdp<E>& env(Index i) const { return envs_.at(static_cast<std::size_t>(i)); }

  /// New tasks and meta-episodes everywhere; returns the first observations.
  Matrix<double> reset() {
    Matrix<double> obs(observation_dim(), num_envs());
    for_each_env([&](Index i) {
      auto& w = work_[std::size_t(i)];
      envs_[std::size_t(i)].reset(rngs_[std::size_t(i)], w.start);
      obs.col(i) = w.start;
    });
    return obs;
  }

  /// The current belief of every environment (belief_dim x N; HasBelief only).
  [[nodiscard]] Matrix<double> beliefs() const requires HasBelief<E> {
    Matrix<double> b(belief_dim(), num_envs());
    for (Index i = 0; i < num_envs(); ++i) b.col(i) = envs_[std::size_t(i)].env().belief();
    return b;
  }
  [[nodiscard]] Index belief_dim() const requires HasBelief<E> {
    return Index(envs_.front().env().belief().size());
  }

  /// The current task of every environment (task_dim x N).
  [[nodiscard]] Matrix<double> tasks() const {
    Matrix<double> t(task_dim(), num_envs());
    for (Index i = 0; i < num_envs(); ++i) t.col(i) = envs_[std::size_t(i)].env().task();
    return t;
  }

  /// Steps every environment with its column of `actions` (action_dim x N; for Discrete
  /// actions a 1 x N matrix of integral values). All actions are checked before any
  /// environment moves, so a bad batch changes nothing. Box actions outside the bounds are
  /// clipped by the environment, as the reference does.
  ///
  /// Where a meta-episode ended, the environment is reset with a new task and
  /// `next_observations` holds its first observation. Where only an MDP episode ended, the
  /// MDP has been reset inside the BAMDP and, as in the reference, the agent acts next from the
  /// terminal observation (whose done flag marks the episode end).
  ///
  /// The result lives in the VecEnv and is overwritten by the next step (copy what must
  /// outlast it); its storage is reused, so stepping allocates nothing after the first step.
  const VecStep& step(const Matrix<double>& actions) {
    check_actions(actions);
    const Index n = num_envs();
    VecStep& out = out_;
    out.observations.resize(observation_dim(), n);
    out.rewards.resize(n);
    out.done.resize(n);
    out.done_mdp.resize(n);
    out.time_limit.resize(n);
    out.tasks.resize(task_dim(), n);
    out.infos.resize(std::size_t(n));
    out.next_observations.resize(observation_dim(), n);
    out.next_tasks.resize(task_dim(), n);
    if constexpr (HasBelief<E>) {
      out.beliefs.resize(belief_dim(), n);
      out.next_beliefs.resize(belief_dim(), n);
    }
    for_each_env([&](Index i) {
      auto& env = envs_[std::size_t(i)];
      auto& w = work_[std::size_t(i)];
      if constexpr (DiscreteActions<E>) {
        env.step(static_cast<Index>(actions(0, i)), w.step);
      } else {
        w.action = actions.col(i);
        env.step(w.action, w.step);
      }
      const BamdpStep& s = w.step;
      out.observations.col(i) = s.observation;
      out.rewards(i) = s.reward;
      out.done(i) = s.done;
      out.done_mdp(i) = s.done_mdp;
      out.time_limit(i) = s.time_limit;
      out.tasks.col(i) = s.info.task;
      if constexpr (HasBelief<E>) out.beliefs.col(i) = env.env().belief();
      if (s.done) {
        env.reset(rngs_[std::size_t(i)], w.start);
        out.next_observations.col(i) = w.start;
      } else {
        out.next_observations.col(i) = s.observation;
      }
      out.next_tasks.col(i) = env.env().task();
      if constexpr (HasBelief<E>) out.next_beliefs.col(i) = env.env().belief();
      out.infos[std::size_t(i)] = s.info;
    });
    return out;
  }

  /// Saves or restores every environment and its task generator (see core/archive.hpp). The
  /// environments are entered one by one under a count that must match (a Bamdp cannot be
  /// default-constructed, so the archive cannot resize the vector).
  template <class Archive>
  void serialize(Archive& ar) {
    auto n = std::uint64_t(envs_.size());
    ar("envs.size", n);
    detail::require(n == envs_.size(), "VecEnv: the checkpoint holds ", n,
                    " environments, this VecEnv has ", envs_.size());
    for (std::size_t i = 0; i < envs_.size(); ++i) ar("envs." + std::to_string(i), envs_[i]);
    ar("rngs", rngs_);
  }

 private:
  /// f(i) for every environment: on the pool where E gains from it (steps_in_parallel).
  template <class F>
  void for_each_env(F&& f) {
    parallel_for(steps_in_parallel<E>() ? pool_.get() : nullptr, num_envs(), f);
  }

  void check_actions(const Matrix<double>& actions) const {
    detail::require_shape("VecEnv::step: actions", actions, action_dim(), num_envs());
    for (Index i = 0; i < num_envs(); ++i)
      for (Index r = 0; r < actions.rows(); ++r)
        detail::require(std::isfinite(actions(r, i)), "VecEnv::step: actions(", r, ", ", i,
                        ") = ", actions(r, i), " is not finite");
    if constexpr (DiscreteActions<E>) {
      const Index count = num_actions_;
      for (Index i = 0; i < num_envs(); ++i) {
        const double a = actions(0, i);
        detail::require(a == std::floor(a) && a >= 0 && a < double(count), "VecEnv::step: action ",
                        a, " of environment ", i, " is not an integer in [0, ", count, ")");
      }
    }
  }

  /// What one environment's step writes before it is gathered into the batch; reused.
  struct Work {
    Vector<double> action;  ///< Box actions: the column, as the environment takes it
    BamdpStep step;
    Vector<double> start;  ///< the first observation after a reset
  };

  Options options_;
  std::vector<Bamdp<E>> envs_;
  std::vector<Rng> rngs_;
  std::unique_ptr<ThreadPool> pool_;
  std::vector<Work> work_;
  VecStep out_;
  Index action_dim_ = 0, num_actions_ = 0;  // of the action space, which may allocate
};

}  // namespace hyperx::env

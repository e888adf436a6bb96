// The Environment concept: what a meta-RL task family must provide.
#pragma once

#include <concepts>
#include <cstdint>
#include <optional>
#include <utility>

#include "hyperx/core/archive.hpp"
#include "hyperx/core/rng.hpp"
#include "hyperx/core/types.hpp"
#include "hyperx/env/spaces.hpp"

namespace hyperx::env {

/// What a step reports besides observation, reward and done.
struct StepInfo {
  Vector<double> task;                 ///< the current task (goal position, goal slots, ...)
  std::optional<bool> success;         ///< where the environment defines success
  std::optional<double> dense_reward;  ///< where a dense and a sparse reward both exist
  std::optional<double> sparse_reward;
};

/// The result of one MDP step.
struct StepResult {
  Vector<double> observation;
  double reward = 0;
  bool done = false;  ///< the MDP episode ended (its horizon was reached)
  StepInfo info;
};

/// The two kinds of action space.
template <class S>
concept ActionSpace = std::same_as<S, Box> || std::same_as<S, Discrete>;

/// A task family for meta-RL. `E::Action` is `Vector<double>` for a Box action space and
/// `Index` for a Discrete one. Tasks are vectors of `task_dim()` numbers.
///
///   observation_space()  Box of the observations
///   action_space()       Box or Discrete
///   max_episode_steps()  horizon H of one MDP episode
///   task_dim()           length of a task vector
///   sample_task(rng)     a task from the task distribution
///   set_task(task), task()
///   reset()              the first observation of a new MDP episode (task kept)
///   step(action)         StepResult; Box actions outside the bounds are clipped
///   truncates_at_horizon whether the horizon end is a time-limit truncation ("bad
///                        transition" for proper time limits), as gym's TimeLimit reports it
///   serialize(Archive&)  saves and restores the task and the episode's state (checkpoints)
/// and copyable: the vector runner keeps one copy per process. Optional: `parallel_steps`
/// (steps_in_parallel), `num_tasks()`/`task_id()`, `belief()`, `seed(seed)` (below).
template <class E>
concept Environment = std::copy_constructible<E> &&
    requires(E e, const E ce, Rng& rng, const Vector<double>& task,
             const typename E::Action& action, ArchiveWriter& w, ArchiveReader& r) {
  typename E::Action;
  { ce.observation_space() } -> std::convertible_to<Box>;
  { ce.action_space() } -> ActionSpace;
  { ce.max_episode_steps() } -> std::convertible_to<Index>;
  { ce.task_dim() } -> std::convertible_to<Index>;
  { e.sample_task(rng) } -> std::convertible_to<Vector<double>>;
  e.set_task(task);
  { ce.task() } -> std::convertible_to<Vector<double>>;
  { e.reset() } -> std::convertible_to<Vector<double>>;
  { e.step(action) } -> std::same_as<StepResult>;
  { E::truncates_at_horizon } -> std::convertible_to<bool>;
  e.serialize(w);
  e.serialize(r);
};

/// Optional, for an allocation-free training loop: the in-place forms
///   step(action, StepResult& out)          writes the step into `out`
///   reset(Vector<double>& observation)     writes the first observation
///   sample_task(rng, Vector<double>& task) writes a task
/// which reuse the storage of their outputs (kept by Bamdp and VecEnv from step to step).
/// Each is used where present and the value form otherwise (env::step_into and friends), so
/// an environment without them works unchanged and only allocates its own results.
template <class E>
void step_into(E& e, const typename E::Action& action, StepResult& out) {
  if constexpr (requires { e.step(action, out); })
    e.step(action, out);
  else
    out = e.step(action);
}

template <class E>
void reset_into(E& e, Vector<double>& observation) {
  if constexpr (requires { e.reset(observation); })
    e.reset(observation);
  else
    observation = e.reset();
}

template <class E>
void sample_task_into(E& e, Rng& rng, Vector<double>& task) {
  if constexpr (requires { e.sample_task(rng, task); })
    e.sample_task(rng, task);
  else
    task = e.sample_task(rng);
}

/// The value forms written through the in-place ones, for an environment that has both:
/// `StepResult step(const Action& a) { return env::step_result(*this, a); }` and so on.
template <class E>
StepResult step_result(E& e, const typename E::Action& action) {
  StepResult out;
  e.step(action, out);
  return out;
}
template <class E>
Vector<double> first_observation(E& e) {
  Vector<double> observation;
  e.reset(observation);
  return observation;
}
template <class E>
Vector<double> sampled_task(const E& e, Rng& rng) {
  Vector<double> task;
  e.sample_task(rng, task);
  return task;
}

/// Optional: a finite task set with ids (for task-id decoders and coverage tests).
template <class E>
concept HasTaskIds = Environment<E> && requires(const E ce) {
  { ce.num_tasks() } -> std::convertible_to<Index>;
  { ce.task_id() } -> std::convertible_to<Index>;
};

/// Optional: the exact Bayesian belief over tasks (for a belief oracle).
template <class E>
concept HasBelief = Environment<E> && requires(const E ce) {
  { ce.belief() } -> std::convertible_to<Vector<double>>;
};

/// Optional: randomness of its own besides the task (the MuJoCo tasks' reset noise), seeded
/// per environment by VecEnv so that copies of one prototype differ.
template <class E>
concept SeedsNoise = requires(E e, std::uint64_t seed) {
  e.seed(seed);
};

template <class E>
concept DiscreteActions = Environment<E> && std::same_as<typename E::Action, Index>;

/// Whether VecEnv steps copies of E on its thread pool: the environment's
/// `static constexpr bool parallel_steps` where it declares one, true otherwise. A step of a
/// grid or a point mass takes well under a microsecond, less than handing it to another
/// thread (and two threads writing neighbouring columns of one batch share its cache lines),
/// so those tasks declare false; physics steps (MuJoCo: tens of microseconds) gain from it.
/// Only the speed depends on it: each environment draws from its own stream either way.
template <class E>
constexpr bool steps_in_parallel() {
  if constexpr (requires { E::parallel_steps; })
    return bool(E::parallel_steps);
  else
    return true;
}

/// Fails with one readable sentence per missing piece instead of a wall of template errors.
template <class E>
constexpr bool check_environment() {
  static_assert(
      requires { typename E::Action; },
      "hyperx::Environment: the type needs a nested `Action` type (Vector<double> for "
      "Box actions, Index for Discrete ones)");
  static_assert(
      requires(const E ce) {
        { ce.observation_space() } -> std::convertible_to<Box>;
      },
      "hyperx::Environment: needs `Box observation_space() const`");
  static_assert(
      requires(const E ce) {
        { ce.action_space() } -> ActionSpace;
      },
      "hyperx::Environment: needs `action_space() const` returning Box or Discrete");
  static_assert(
      requires(const E ce) {
        { ce.max_episode_steps() } -> std::convertible_to<Index>;
      },
      "hyperx::Environment: needs `Index max_episode_steps() const` (the horizon H)");
  static_assert(
      requires(E e, Rng & rng) {
        { e.sample_task(rng) } -> std::convertible_to<Vector<double>>;
      },
      "hyperx::Environment: needs `Vector<double> sample_task(Rng&)`");
  static_assert(
      requires(E e, const E ce, const Vector<double>& t) {
        e.set_task(t);
        { ce.task() } -> std::convertible_to<Vector<double>>;
        { ce.task_dim() } -> std::convertible_to<Index>;
      },
      "hyperx::Environment: needs `set_task(const Vector<double>&)`, `Vector<double> task() "
      "const` and `Index task_dim() const`");
  static_assert(
      requires(E e) {
        { e.reset() } -> std::convertible_to<Vector<double>>;
      },
      "hyperx::Environment: needs `Vector<double> reset()` returning the first observation");
  static_assert(
      requires(E e, const typename E::Action& a) {
        { e.step(a) } -> std::same_as<StepResult>;
      },
      "hyperx::Environment: needs `StepResult step(const Action&)`");
  static_assert(
      requires {
        { E::truncates_at_horizon } -> std::convertible_to<bool>;
      },
      "hyperx::Environment: needs `static constexpr bool truncates_at_horizon`");
  static_assert(std::copy_constructible<E>,
                "hyperx::Environment: must be copyable (the vector runner copies the prototype "
                "into every process)");
  static_assert(
      requires(E e, ArchiveWriter & w, ArchiveReader & r) {
        e.serialize(w);
        e.serialize(r);
      },
      "hyperx::Environment: needs `template <class Archive> void serialize(Archive&)` saving "
      "the task and the episode's state (checkpoints)");
  if constexpr (requires(const E ce) {
                  typename E::Action;
                  ce.action_space();
                }) {
    using Space = decltype(std::declval<const E&>().action_space());
    static_assert(!std::same_as<Space, Discrete> || std::same_as<typename E::Action, Index>,
                  "hyperx::Environment: a Discrete action space needs `using Action = Index`");
    static_assert(!std::same_as<Space, Box> || std::same_as<typename E::Action, Vector<double>>,
                  "hyperx::Environment: a Box action space needs `using Action = "
                  "Vector<double>`");
  }
  // Anything the sentences above missed still stops here rather than deep inside the agent.
  static_assert(Environment<E>, "hyperx::Environment: the type does not satisfy the concept");
  return true;
}

}  // namespace hyperx::env

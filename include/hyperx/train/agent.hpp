// The meta-learning agent: a belief model, an exploration bonus, a policy optimizer and an
// environment composed at compile time, and the meta-training loop of VariBAD / HyperX.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <type_traits>
#include <utility>

#include "hyperx/bonus/bonus_batch.hpp"
#include "hyperx/bonus/compose.hpp"
#include "hyperx/core/archive.hpp"
#include "hyperx/env/reward_normaliser.hpp"
#include "hyperx/env/vec_env.hpp"
#include "hyperx/rl/actor_critic.hpp"
#include "hyperx/rl/ppo.hpp"
#include "hyperx/rl/rollout_storage.hpp"
#include "hyperx/train/callback.hpp"
#include "hyperx/train/concepts.hpp"
#include "hyperx/train/config.hpp"
#include "hyperx/train/fields.hpp"
#include "hyperx/train/report.hpp"
#include "hyperx/train/strategy.hpp"

namespace hyperx {

namespace train {

/// Calls f on a bonus and on every part inside it: bonus::Normalised and Annealed expose their
/// inner bonus, Sum its parts.
template <class B, class F>
void visit_bonus(B& b, F&& f) {
  f(b);
  if constexpr (requires { b.inner(); }) {
    visit_bonus(b.inner(), f);
  } else if constexpr (requires { B::size; }) {
    [&]<std::size_t... I>(std::index_sequence<I...>) {
      (visit_bonus(b.template part<I>(), f), ...);
    }
    (std::make_index_sequence<B::size>{});
  }
}

/// The last RND predictor loss inside a bonus composition (summed over novelty parts; 0 if
/// it has none), for logging.
template <class B>
double last_rnd_loss(B& b) {
  double loss = 0;
  visit_bonus(b, [&](auto& part) {
    if constexpr (requires { part.last_loss(); }) loss += double(part.last_loss());
  });
  return loss;
}

/// Gives every novelty bonus inside a composed bonus the communicator (its random prior
/// functions and predictors average their gradients over the processes).
template <class B>
void share_bonus(B& b, Communicator* comm) {
  visit_bonus(b, [&](auto& part) {
    if constexpr (requires { part.rnd().set_communicator(comm); })
      part.rnd().set_communicator(comm);
  });
}

/// Gives every novelty bonus inside a composed bonus the thread pool (its scoring runs in
/// fixed shards of columns).
template <class B>
void pool_bonus(B& b, ThreadPool* pool) {
  visit_bonus(b, [&](auto& part) {
    if constexpr (requires { part.rnd().set_thread_pool(pool); }) part.rnd().set_thread_pool(pool);
  });
}

}  // namespace train

/// How an agent runs: on how many threads (never a change of its results), and as one of how
/// many processes of a data-parallel run.
struct AgentOptions {
  /// Threads of one iteration: the environments' steps (where the environment gains from it,
  /// env::steps_in_parallel), PPO's minibatch shards, the decoder grid of the VAE update and the
  /// novelty bonus's scoring (fixed shards added in a fixed order: the results do not depend on
  /// the number).
  unsigned threads = 1;
  /// The processes of a data-parallel run (null: this process alone). Each process steps its
  /// own environments with its own streams of the seed (rank 0 the same as a process alone),
  /// the gradients of the policy, the belief model and the novelty predictors are averaged
  /// over the processes before every optimiser step, the policy's and the predictors' input
  /// statistics merge every process's data, and the parameters stay identical on every process
  /// (checked every check_interval iterations). frames() counts the frames of all processes.
  /// Must outlive the agent.
  Communicator* communicator = nullptr;
  /// Iterations between two checks that every process holds the same parameters.
  Index check_interval = 10;
};

/// Agent<Encoder, BonusModel, Optimizer, Env>: trains a policy pi(a | s, b) on the hyper-state
/// (state s, belief b) with PPO, the belief model on the trajectories it collects, and adds
/// the bonus to the rewards during meta-training. Encoder is any train::BeliefEncoder
/// (vae::VariBad for VariBAD, HyperX and Humplik et al.; rl2::Rl2, which PPO trains through
/// the policy loss because it is an rl::LatentEncoder); Optimizer trains the policy (each
/// belief model names its own). One iteration (docs/architecture.md):
///   1. re-encode the running trajectories with the current encoder;
///   2. policy_num_steps steps of all N environments: act, step, one encoder step, store in
///      the rollout storage, the VAE buffer and the bonus batch; reset where a meta-episode
///      ended (belief back to the prior);
///   3. the bonus of the whole rollout in one batch, GAE, PPO, num_vae_updates VAE updates, the
///      bonus's own update (the RND predictor, annealing).
/// Before the first update the agent collects precollect_len frames and, with a bonus, fits
/// the bonus once (the reference's warm-up).
template <class Encoder, class BonusModel, class Optimizer, class Env>
class Agent {
  static_assert(train::check_agent_parameters<Encoder, BonusModel, Optimizer, Env>());

 public:
  using Scalar = typename Encoder::scalar_type;
  using encoder_type = Encoder;
  using bonus_type = BonusModel;
  using env_type = Env;
  static constexpr bool has_bonus = !std::is_same_v<BonusModel, bonus::None<Scalar>>;
  /// Whether the belief model learns from the policy loss (RL2) rather than on its own.
  static constexpr bool trains_through_policy = rl::LatentEncoder<Encoder, Scalar>;
  /// Whether the belief is the environment's exact one (the belief oracle) rather than inferred.
  static constexpr bool reads_environment_belief = train::ReadsEnvironmentBelief<Encoder>;

  /// Builds every part from `config` (validated; an invalid field throws hyperx::Error naming
  /// it) and `seed`; `prototype` is the environment copied into every process.
  Agent(train::AgentConfig config, std::uint64_t seed, Env prototype = Env{},
        AgentOptions options = {})
      : config_(prepare(std::move(config), prototype, processes_of(options))),
        seed_(seed),
        options_(options),
        prototype_(std::move(prototype)),
        venv_(prototype_, config_.run.num_processes, data_stream(seed, 3, options)(),
              env_options(options, config_.run.max_rollouts_per_task)),
        vae_(config_.vae, config_.run.num_processes, venv_.horizon(), Rng(seed).stream(1)()),
        init_rng_(Rng(seed).stream(0)),
        policy_(policy_config(config_, venv_), init_rng_),
        ppo_(policy_, config_.ppo),
        storage_(config_.run.policy_num_steps, config_.run.num_processes, policy_.config()),
        reward_norm_(config_.run.num_processes, {.gamma = config_.policy.policy_gamma,
                                                 .clip = config_.policy.norm_rew_clip_param}),
        bonus_(config_.bonus,
               {.state_dim = venv_.observation_dim(),
                .belief_dim = belief_size(config_),
                .num_envs = config_.run.num_processes},
               Rng(seed).stream(2)()),
        act_rng_(data_stream(seed, 4, options)),
        update_rng_(data_stream(seed, 5, options)) {
    // One pool for the iteration's parallel work: environments, PPO shards, the decoder grid,
    // the novelty bonus's scoring.
    ppo_.set_thread_pool(&venv_.pool());
    if constexpr (requires(ThreadPool * p) { vae_.set_thread_pool(p); })
      vae_.set_thread_pool(&venv_.pool());
    train::pool_bonus(bonus_, &venv_.pool());
    if (Communicator* comm = options_.communicator) {
      // Data-parallel: shared gradients and statistics; the belief model samples its own
      // batches and noise on each process.
      ppo_.set_communicator(comm);
      if constexpr (requires { vae_.set_communicator(comm); }) vae_.set_communicator(comm);
      if constexpr (requires { vae_.rng(); })
        if (comm->rank() > 0) vae_.rng() = vae_.rng().stream(std::uint64_t(comm->rank()));
      train::share_bonus(bonus_, comm);
    }
    obs_ = venv_.reset();
    tasks_ = venv_.tasks();
    belief_ = prior_of(venv_, config_.run.num_processes);
    hidden_ = Matrix<Scalar>::Zero(vae_.hidden_size(), config_.run.num_processes);
    storage_.set_initial_inputs(inputs(obs_, belief_, tasks_));
  }

  Agent(const Agent&) = delete;
  Agent& operator=(const Agent&) = delete;

  [[nodiscard]] const train::AgentConfig& config() const { return config_; }
  /// The processes of a data-parallel run (1 alone) and this one's rank.
  [[nodiscard]] int processes() const { return processes_of(options_); }
  [[nodiscard]] int rank() const {
    return options_.communicator ? options_.communicator->rank() : 0;
  }
  [[nodiscard]] std::uint64_t seed() const { return seed_; }
  [[nodiscard]] double frames() const { return frames_; }
  [[nodiscard]] Index iteration() const { return iteration_; }
  /// Wall time spent training (carried over by checkpoints), in seconds.
  [[nodiscard]] double elapsed() const { return elapsed_; }
  [[nodiscard]] bool done() const { return frames_ >= config_.run.num_frames; }
  [[nodiscard]] Encoder& belief_model() { return vae_; }
  [[nodiscard]] const Encoder& belief_model() const { return vae_; }
  [[nodiscard]] rl::ActorCritic<Scalar>& policy() { return policy_; }
  [[nodiscard]] const rl::ActorCritic<Scalar>& policy() const { return policy_; }
  [[nodiscard]] BonusModel& bonus() { return bonus_; }
  [[nodiscard]] env::VecEnv<Env>& envs() { return venv_; }
  [[nodiscard]] const Env& prototype() const { return prototype_; }

  /// Meta-trains until num_frames (or a callback stops it). Callbacks are plain objects with
  /// any of the hooks on_begin(agent), on_iteration(agent, stats) [-> bool: true stops],
  /// on_evaluation(agent, report), on_end(agent); see train/callbacks.hpp.
  template <class... Callbacks>
  void train(Callbacks&&... callbacks) {
    (train::callback::begin(callbacks, *this), ...);
    bool stop = false;
    while (!done() && !stop) {
      const train::IterationStats& stats = iterate();
      // Every process holds the same policy: the first one evaluates it.
      if (rank() == 0 && (iteration_ % config_.run.eval_interval == 0 || done())) {
        // Every task is recorded so the strategy metrics see all of them.
        train::EvalReport report =
            evaluate(config_.run.eval_tasks, eval_seed(), config_.run.eval_tasks);
        report.strategy = train::strategy_of(prototype_, report);
        (train::callback::evaluation(callbacks, *this, report), ...);
      }
      // Every callback sees the iteration, even when an earlier one asks to stop.
      ((stop = train::callback::iteration(callbacks, *this, stats) || stop), ...);
    }
    (train::callback::end(callbacks, *this), ...);
  }

  /// Extends the run to `num_frames` frames in all (more than it has trained, and at least its
  /// current num_frames). The schedules tied to the run's length continue as if it had been
  /// configured with `num_frames`: the bonuses' annealing weight becomes 1 - frames / num_frames
  /// from the next update on (so a finished run's bonus, annealed to 0, comes back at
  /// 1 - frames / num_frames), and with policy_anneal_lr the policy's learning rate follows
  /// lr_0 (1 - k / K) for the new number of updates K. The configuration (config().run.num_frames)
  /// changes with it: a checkpoint saved afterwards records the new length.
  void extend(double num_frames) {
    detail::require(
        std::isfinite(num_frames) && num_frames > frames_ && num_frames >= config_.run.num_frames,
        "extend: num_frames = ", num_frames, " must exceed the ", frames_,
        " frames trained and the run's num_frames ", config_.run.num_frames);
    train::AgentConfig c = config_;  // prepare() checks the new length against its range
    c.run.num_frames = num_frames;
    c = prepare(std::move(c), prototype_, processes());
    config_ = std::move(c);
    ppo_.set_total_updates(config_.ppo.total_updates);
    train::visit_bonus(bonus_, [&](auto& part) {
      if constexpr (requires { part.set_num_frames(num_frames); }) part.set_num_frames(num_frames);
    });
  }

  /// The policy's inputs from observations, beliefs and tasks (one column per environment;
  /// tasks only for a policy that reads them), into `in` (its storage reused).
  void fill_inputs(rl::PolicyInput<Scalar>& in, const Matrix<double>& obs,
                   const vae::Belief<Scalar>& b, const Matrix<double>& tasks) const {
    const rl::PolicyConfig& pc = policy_.config();
    if (pc.state.dim > 0) in.state = obs.template cast<Scalar>();
    if (pc.latent.dim > 0) {
      in.latent.resize(b.mean.rows() + b.logvar.rows(), b.mean.cols());
      in.latent << b.mean, b.logvar;
    }
    if (pc.task.dim > 0) in.task = tasks.template cast<Scalar>();
  }

  /// The seed of the evaluation after the current iteration: fresh tasks each time, and the
  /// same tasks for the same iteration (so a resumed run evaluates exactly as the original).
  [[nodiscard]] std::uint64_t eval_seed() const {
    return Rng(seed_).stream(1000 + std::uint64_t(iteration_))();
  }

  /// One meta-training iteration (public for benchmarks and tests). The statistics stay valid
  /// until the next call (the agent keeps their storage, so that an iteration allocates
  /// nothing once every buffer has its size).
  const train::IterationStats& iterate() {
    train::IterationStats fresh;
    fresh.bonus_parts.swap(stats_.bonus_parts);  // keep the names' storage
    stats_ = std::move(fresh);
    train::IterationStats& st = stats_;
    const Index N = config_.run.num_processes, T = config_.run.policy_num_steps;
    auto t0 = clock::now();

    // 1. The VAE changed since the running trajectories were encoded: encode them again.
    vae_.encode_running(belief_, hidden_);
    fill_inputs(in_, obs_, belief_, tasks_);
    storage_.set_initial_inputs(in_);
    auto t1 = clock::now();
    st.times.vae += seconds(t0, t1);

    // 2. The rollout.
    if constexpr (has_bonus) resize_batch(N, T);
    double reward_sum = 0, normalised_sum = 0, mean_sum = 0, logvar_sum = 0;
    // The step's matrices live in the agent (rollout_) and are reused from step to step.
    auto& ro = rollout_;
    ro.ids.resize(static_cast<std::size_t>(N), 0);
    const std::vector<Index>& ids = env::HasTaskIds<Env> ? ro.ids : ro.no_ids;
    for (Index t = 0; t < T; ++t) {
      fill_inputs(in_, obs_, belief_, tasks_);
      policy_.act(in_, act_rng_, ro.act, ro.policy);
      const auto& a = ro.act;
      guard(a.env_actions.allFinite(), "the rollout: the policy's actions",
            "lr_policy, policy_max_grad_norm");
      if constexpr (env::HasTaskIds<Env>)
        for (Index i = 0; i < N; ++i) ro.ids[std::size_t(i)] = venv_.env(i).env().task_id();
      ro.prev = obs_.template cast<Scalar>();
      const Matrix<Scalar>& prev = ro.prev;
      ro.env_actions = a.env_actions.template cast<double>();
      const env::VecStep& s = venv_.step(ro.env_actions);
      reward_norm_(s.rewards, s.done, ro.r_norm);
      const RowVector<double>& r_norm = ro.r_norm;
      ro.next = s.observations.template cast<Scalar>();
      ro.r = s.rewards.template cast<Scalar>();
      const Matrix<Scalar>& next = ro.next;
      const Matrix<Scalar>& r = ro.r;
      reward_sum += s.rewards.sum();
      normalised_sum += r_norm.sum();

      // b_{t+1}: one encoder step from (a_t, s_{t+1}, r_{t+1}); the posterior that has seen
      // the step is what the bonus scores, also where the meta-episode just ended.
      next_belief(a.actions, next, r, s, hidden_, posterior_, &ro.belief_model);
      mean_sum += double(posterior_.mean.sum());
      logvar_sum += double(posterior_.logvar.sum());
      ro.tasks = s.tasks.template cast<Scalar>();
      vae_.observe(prev, a.actions, r, next, s.done, ro.tasks, ids);
      if constexpr (has_bonus) {
        const Index c = t * N;
        batch_.prev_states.middleCols(c, N) = prev;
        batch_.actions.middleCols(c, N) = a.actions;
        batch_.rewards.middleCols(c, N) = r;
        batch_.next_states.middleCols(c, N) = next;
        batch_.beliefs.mean.middleCols(c, N) = posterior_.mean;
        batch_.beliefs.logvar.middleCols(c, N) = posterior_.logvar;
        batch_.done.segment(c, N) = s.done;
      }
      // Where the meta-episode ended the task changed: the belief restarts at the prior.
      belief_ = posterior_;
      if constexpr (reads_environment_belief) {
        vae_.from_environment(s.next_beliefs, belief_);
      } else if (s.done.any()) {
        vae_.reset_hidden(hidden_, s.done);
        vae::Belief<Scalar>& prior = ro.prior;
        if constexpr (train::HasStepWorkspace<Encoder>)
          vae_.prior(1, prior, ro.prior_model);
        else
          prior = vae_.prior(1);
        for (Index i = 0; i < N; ++i)
          if (s.done(i) != 0) {
            belief_.mean.col(i) = prior.mean.col(0);
            belief_.logvar.col(i) = prior.logvar.col(0);
          }
      }
      obs_ = s.next_observations;
      tasks_ = s.next_tasks;
      fill_inputs(in_, obs_, belief_, tasks_);
      ro.reward = r.row(0);
      ro.reward_normalised = r_norm.template cast<Scalar>();
      ro.mask = (1.0 - s.done.array()).matrix().template cast<Scalar>();
      ro.bad_mask = (1.0 - s.time_limit.array()).matrix().template cast<Scalar>();
      storage_.insert(in_, a.actions, a.log_probs, a.values, ro.reward, ro.reward_normalised,
                      ro.mask, ro.bad_mask);
      if (policy_.config().state.dim > 0) storage_.set_next_states(next);
      frames_ += double(N * processes());
    }
    st.reward_raw = reward_sum / double(N * T);
    st.reward_normalised = normalised_sum / double(N * T);
    const double entries = double(N * T * config_.vae.latent_dim);
    st.belief_mean = mean_sum / entries;
    st.belief_logvar = logvar_sum / entries;
    auto t2 = clock::now();
    st.times.rollout += seconds(t1, t2);

    // 3. The updates, once enough data is collected.
    const bool collecting = !vae_.ready() || double(config_.run.precollect_len) > frames_;
    if (!collecting) {
      if (has_bonus && !bonus_fitted_) {
        // Warm-up: score one rollout (this sets the bonus's input and return statistics) and
        // fit the bonus once, as if at the end of training, before the first real update.
        if constexpr (has_bonus) bonus::bonus_of(bonus_, batch_, &vae_, update_rng_, bonus_value_);
        auto t3 = clock::now();
        st.times.bonus += seconds(t2, t3);
        bonus_.update(config_.run.num_frames, &vae_, update_rng_);
        st.times.rnd += seconds(t3, clock::now());
        bonus_fitted_ = true;
      } else if (iteration_ > 0) {
        update(st, t2);
      }
    }
    storage_.after_update();
    ++iteration_;
    st.iteration = iteration_;
    st.frames = frames_;
    elapsed_ += st.times.total();
    if (options_.communicator && (iteration_ % options_.check_interval == 0 || done()))
      check_same_parameters();
    return st;
  }

  /// Evaluates the current policy on `tasks` fresh tasks drawn with `seed`: one meta-episode
  /// each (max_rollouts_per_task MDP episodes), deterministic actions, the belief updated
  /// online from the prior. The first `record` meta-episodes are kept step by step.
  [[nodiscard]] train::EvalReport evaluate(Index tasks, std::uint64_t seed, Index record = 0) {
    detail::require_positive("Agent::evaluate: tasks", tasks);
    const Index k = config_.run.max_rollouts_per_task;
    env::VecEnv<Env> envs(prototype_, tasks, seed, env_options(options_, k));
    Rng rng(seed);
    Matrix<double> obs = envs.reset();
    Matrix<double> task = envs.tasks();
    vae::Belief<Scalar> belief = prior_of(envs, tasks), post;
    Matrix<Scalar> hidden = Matrix<Scalar>::Zero(vae_.hidden_size(), tasks);
    train::EvalReport rep;
    rep.frames = frames_;
    rep.iteration = iteration_;
    rep.returns = Matrix<double>::Zero(k, tasks);
    bool success_defined = false;
    Matrix<double> success = Matrix<double>::Zero(k, tasks);
    record = std::min(record, tasks);
    rep.records.resize(std::size_t(record));
    std::vector<std::vector<Vector<double>>> path(static_cast<std::size_t>(record));
    for (Index j = 0; j < record; ++j) {
      rep.records[std::size_t(j)].task = task.col(j);
      path[std::size_t(j)].push_back(obs.col(j));
    }
    std::vector<Index> episode(std::size_t(tasks), 0);
    for (Index step = 0; step < envs.horizon(); ++step) {
      const auto a = policy_.act(inputs(obs, belief, task), rng, /*deterministic=*/true);
      const env::VecStep& s = envs.step(a.env_actions.template cast<double>());
      next_belief(a.actions, s.observations.template cast<Scalar>(),
                  s.rewards.template cast<Scalar>(), s, hidden, post);
      belief = post;
      for (Index j = 0; j < tasks; ++j) {
        const Index e = std::min(episode[std::size_t(j)], k - 1);
        rep.returns(e, j) += s.rewards(j);
        if (const auto& ok = s.infos[std::size_t(j)].success) {
          success_defined = true;
          if (*ok) success(e, j) = 1;
        }
        if (j < record) {
          auto& r = rep.records[std::size_t(j)];
          path[std::size_t(j)].push_back(s.observations.col(j));
          r.rewards.push_back(s.rewards(j));
          r.episode.push_back(e);
        }
        if (s.done_mdp(j) != 0) ++episode[std::size_t(j)];
      }
      if (s.done.all()) break;
      obs = s.next_observations;
    }
    for (Index j = 0; j < record; ++j) {
      auto& p = path[std::size_t(j)];
      auto& m = rep.records[std::size_t(j)].observations;
      m.resize(p.front().size(), Index(p.size()));
      for (std::size_t c = 0; c < p.size(); ++c) m.col(Index(c)) = p[c];
    }
    if (success_defined) rep.success = success;
    return rep;
  }

  /// Saves or restores the whole training state (see core/archive.hpp): everything a run
  /// needs to continue bit-exactly.
  template <class Archive>
  void serialize(Archive& ar) {
    if (processes() > 1) {
      // Each process saves its own state; a checkpoint fits only the same rank of as many.
      auto k = std::int64_t(processes()), r = std::int64_t(rank());
      ar("processes", k);
      ar("rank", r);
      detail::require(k == processes() && r == rank(), "checkpoint of rank ", r, " of ", k,
                      " processes; this is rank ", rank(), " of ", processes());
    }
    ar("frames", frames_);
    ar("iteration", iteration_);
    ar("elapsed", elapsed_);
    if constexpr (!Archive::saving) {
      // Every iteration steps at least one frame.
      detail::require(std::isfinite(frames_) && frames_ >= 0 && frames_ <= 1e15 &&
                          iteration_ >= 0 && double(iteration_) <= frames_,
                      "checkpoint: agent.frames = ", frames_, " and agent.iteration = ", iteration_,
                      " are no state of a run (expected 0 <= iteration <= frames)");
      detail::require(std::isfinite(elapsed_) && elapsed_ >= 0,
                      "checkpoint: agent.elapsed = ", elapsed_, ", expected a finite time >= 0");
    }
    ar("bonus_fitted", bonus_fitted_);
    ar("envs", venv_);
    ar("belief_model", vae_);
    ar("policy", policy_);
    ar("ppo", ppo_);
    ar("storage", storage_);
    ar("reward_normaliser", reward_norm_);
    ar("bonus", bonus_);
    ar("act_rng", act_rng_);
    ar("update_rng", update_rng_);
    ar("obs", obs_);
    ar("tasks", tasks_);
    ar("belief_mean", belief_.mean);
    ar("belief_logvar", belief_.logvar);
    ar("hidden", hidden_);
  }

 private:
  using clock = std::chrono::steady_clock;
  using BeliefWorkspace = train::step_workspace_t<Encoder>;
  static double seconds(clock::time_point a, clock::time_point b) {
    return std::chrono::duration<double>(b - a).count();
  }

  static int processes_of(const AgentOptions& o) {
    return o.communicator ? o.communicator->size() : 1;
  }
  /// Stream k of the seed where it draws data (environments, actions, minibatches): its own
  /// per process of a data-parallel run, rank 0's the same as a process alone's.
  static Rng data_stream(std::uint64_t seed, std::uint64_t k, const AgentOptions& o) {
    const Rng r = Rng(seed).stream(k);
    const int rank = o.communicator ? o.communicator->rank() : 0;
    return rank == 0 ? r : r.stream(std::uint64_t(rank));
  }

  /// Every process must hold the same parameters; throws naming the iteration where not.
  void check_same_parameters() {
    detail::Fnv1a h;  // 64-bit FNV-1a of the parameters' bytes
    const auto feed = [&](const auto& values) {
      h.feed(values.data(), std::size_t(values.size()) * sizeof(Scalar));
    };
    feed(policy_.parameters().values());
    if constexpr (requires { vae_.parameters().values(); }) feed(vae_.parameters().values());
    options_.communicator->check_same(
        h.hash, "the parameters after iteration " + std::to_string(iteration_));
  }

  /// Fills the sizes that come from the environment and ties the shared fields together.
  static train::AgentConfig prepare(train::AgentConfig c, const Env& e, int processes) {
    train::check_ranges(c);
    c.validate();
    detail::require(!(c.policy.norm_actions_pre_sampling && c.policy.norm_actions_post_sampling),
                    "norm_actions_pre_sampling and norm_actions_post_sampling: choose one");
    const Index k = c.run.max_rollouts_per_task;
    env::Bamdp<Env> probe(e, k);
    c.vae.state_dim = probe.observation_dim();
    if constexpr (env::DiscreteActions<Env>)
      c.vae.action_dim = 1;
    else
      c.vae.action_dim = e.action_space().dim();
    c.vae.task_dim = e.task_dim();
    if constexpr (reads_environment_belief) c.vae.latent_dim = probe.env().belief().size();
    if constexpr (env::HasTaskIds<Env>) c.vae.num_tasks = e.num_tasks();
    c.vae.squash_actions = c.policy.norm_actions_post_sampling;
    c.vae.validate();
    if constexpr (trains_through_policy)
      detail::require(c.policy.pass_latent_to_policy,
                      "pass_latent_to_policy: a belief model trained through the policy loss "
                      "(rl2) needs the policy to read its latent; got false");
    c.vae.encoder_max_grad_norm = c.ppo.max_grad_norm;
    c.bonus.gamma = c.policy.policy_gamma;
    c.bonus.num_frames = c.run.num_frames;
    const double per_iteration = double(c.run.num_processes * c.run.policy_num_steps) * processes;
    c.ppo.total_updates = std::max<long long>(1, (long long)(c.run.num_frames / per_iteration));
    return c;
  }

  static typename env::VecEnv<Env>::Options env_options(const AgentOptions& o, Index k) {
    typename env::VecEnv<Env>::Options v;
    v.threads = o.threads;
    v.episodes_per_task = k;
    return v;
  }

  static rl::PolicyConfig policy_config(const train::AgentConfig& c, const env::VecEnv<Env>& v) {
    const auto& p = c.policy;
    rl::PolicyConfig pc;
    if (p.pass_state_to_policy)
      pc.state = {v.observation_dim(), p.norm_state_for_policy, p.policy_state_embedding_dim};
    if (p.pass_latent_to_policy)
      pc.latent = {belief_size(c), p.norm_latent_for_policy, p.policy_latent_embedding_dim};
    if (p.pass_task_to_policy)
      pc.task = {v.task_dim(), p.norm_task_for_policy, p.policy_task_embedding_dim};
    pc.layers = p.policy_layers;
    if constexpr (env::DiscreteActions<Env>) {
      pc.discrete = true;
      pc.action_dim = v.action_space().n;
    } else {
      pc.action_dim = v.action_dim();
    }
    pc.init_std = p.policy_init_std;
    pc.squash_mean = p.norm_actions_pre_sampling;
    pc.squash_actions = p.norm_actions_post_sampling;
    return pc;
  }

  /// The length of the belief vector the policy and the bonus see: (mean, logvar) of the
  /// latent, or the environment's belief for an oracle.
  static Index belief_size(const train::AgentConfig& c) {
    return reads_environment_belief ? c.vae.latent_dim : 2 * c.vae.latent_dim;
  }

  /// b_0 of n fresh meta-episodes: the belief model's prior, or the environments' own belief
  /// after their reset for an oracle.
  vae::Belief<Scalar> prior_of(const env::VecEnv<Env>& envs, Index n) const {
    if constexpr (reads_environment_belief) {
      vae::Belief<Scalar> b;
      vae_.from_environment(envs.beliefs(), b);
      return b;
    } else {
      (void)envs;
      return vae_.prior(n);
    }
  }

  /// b_{t+1} after the step s: one encoder step from (a_t, s_{t+1}, r_{t+1}), or the
  /// environments' belief after the step for an oracle.
  /// `workspace`: the belief model's step workspace where it has one (and the caller keeps
  /// it), else null.
  void next_belief(const Matrix<Scalar>& actions, const Matrix<Scalar>& next,
                   const Matrix<Scalar>& rewards, const env::VecStep& s, Matrix<Scalar>& hidden,
                   vae::Belief<Scalar>& out, BeliefWorkspace* workspace = nullptr) const {
    if constexpr (reads_environment_belief) {
      (void)workspace;
      vae_.from_environment(s.beliefs, out);
    } else if constexpr (train::HasStepWorkspace<Encoder>) {
      if (workspace)
        vae_.step(actions, next, rewards, hidden, out, *workspace);
      else
        vae_.step(actions, next, rewards, hidden, out);
    } else {
      (void)workspace;
      vae_.step(actions, next, rewards, hidden, out);
    }
  }

  /// The policy's inputs from observations, beliefs and tasks (one column per environment).
  rl::PolicyInput<Scalar> inputs(const Matrix<double>& obs, const vae::Belief<Scalar>& b,
                                 const Matrix<double>& tasks) const {
    rl::PolicyInput<Scalar> in;
    fill_inputs(in, obs, b, tasks);
    return in;
  }

  void resize_batch(Index N, Index T) {
    const Index S = venv_.observation_dim(), L = config_.vae.latent_dim;
    auto& b = batch_;
    b.num_envs = N;
    b.prev_states.resize(S, T * N);
    b.next_states.resize(S, T * N);
    b.actions.resize(policy_.action_rows(), T * N);
    b.rewards.resize(1, T * N);
    b.beliefs.mean.resize(L, T * N);
    b.beliefs.logvar.resize(reads_environment_belief ? 0 : L, T * N);
    b.done.resize(T * N);
  }

  /// Step 3 of the iteration: bonus, returns, PPO, the VAE, the bonus's own update.
  /// The NaN guard: throws Diverged naming the phase, the iteration and the settings to look
  /// at unless `finite`. Checked after every phase of an update, before any callback can save
  /// the state: no non-finite value ever reaches a checkpoint.
  void guard(bool finite, const char* phase, const char* settings, const char* cause = "") const {
    if (finite) return;
    throw Diverged(detail::concat("training diverged in iteration ", iteration_ + 1, ", in ", phase,
                                  ": a loss, gradient or parameter is not finite",
                                  *cause ? std::string(" (") + cause + ")" : std::string(),
                                  "; the last checkpoint is intact. Look at ", settings,
                                  " (a smaller learning rate, a tighter clip)"));
  }

  /// Runs one phase of an update; a Diverged thrown inside it (a non-finite loss or gradient
  /// norm) is rethrown naming the phase, the iteration and the settings.
  template <class F>
  void phase(const char* name, const char* settings, F&& f) {
    try {
      f();
    } catch (const Diverged& e) {
      guard(false, name, settings, e.what());
    }
  }

  void update(train::IterationStats& st, clock::time_point t2) {
    const auto& p = config_.policy;
    RowVector<Scalar>& rewards = rewards_;
    rewards = p.norm_rew_for_policy ? storage_.rewards_normalised : storage_.rewards_raw;
    if constexpr (has_bonus) {
      bonus::bonus_of(bonus_, batch_, &vae_, update_rng_, bonus_value_);
      const bonus::BonusValue<Scalar>& v = bonus_value_;
      storage_.rewards_bonus = v.total;
      rewards += v.total;
      st.bonus = double(v.total.mean());
      st.bonus_parts.resize(v.parts.size());
      for (std::size_t k = 0; k < v.parts.size(); ++k) {
        auto& [name, mean] = st.bonus_parts[k];
        if (name != v.parts[k].first) name = v.parts[k].first;
        mean = double(v.parts[k].second.mean());
      }
    }
    auto t3 = clock::now();
    st.times.bonus += seconds(t2, t3);
    if constexpr (has_bonus)
      guard(bonus_value_.total.allFinite(), "the exploration bonus",
            "rpf_init_weight_scale, weight_exploration_bonus_*, lr_rpf");

    fill_inputs(in_, obs_, belief_, tasks_);
    const RowVector<Scalar>& next_value = policy_.value(in_, rollout_.policy);
    storage_.compute_returns(next_value, rewards, Scalar(p.policy_gamma), Scalar(p.policy_tau),
                             p.use_proper_time_limits);
    phase("the PPO update", "lr_policy, policy_max_grad_norm", [&] {
      if constexpr (trains_through_policy)
        st.ppo = ppo_.update(storage_, update_rng_, &vae_);
      else
        st.ppo = ppo_.update(storage_, update_rng_);
    });
    auto t4 = clock::now();
    st.times.ppo += seconds(t3, t4);
    guard(std::isfinite(st.ppo.loss) && std::isfinite(st.ppo.grad_norm) &&
              policy_.parameters().values().allFinite(),
          "the PPO update", "lr_policy, policy_max_grad_norm");

    phase("the belief model's update", "lr_vae, kl_weight", [&] {
      for (Index u = 0; u < config_.run.num_vae_updates; ++u) st.vae = vae_.update();
    });
    auto t5 = clock::now();
    st.times.vae += seconds(t4, t5);
    if constexpr (requires { vae_.parameters().values(); })
      guard(vae_.parameters().values().allFinite(), "the belief model's update",
            "lr_vae, kl_weight");

    if constexpr (has_bonus) {
      phase("the novelty predictors' update", "lr_rpf",
            [&] { bonus_.update(frames_, &vae_, update_rng_); });
      st.rnd_loss = train::last_rnd_loss(bonus_);
      guard(std::isfinite(st.rnd_loss), "the novelty predictors' update", "lr_rpf");
    }
    st.times.rnd += seconds(t5, clock::now());
    st.updated = true;
  }

  train::AgentConfig config_;
  std::uint64_t seed_;
  AgentOptions options_;
  train::IterationStats stats_;            ///< of the last iteration
  bonus::BonusValue<Scalar> bonus_value_;  ///< of the last rollout
  RowVector<Scalar> rewards_;              ///< the rewards PPO sees (with the bonus)
  Env prototype_;
  env::VecEnv<Env> venv_;
  Encoder vae_;
  Rng init_rng_;
  rl::ActorCritic<Scalar> policy_;
  rl::Ppo<Scalar, Optimizer> ppo_;
  rl::RolloutStorage<Scalar> storage_;
  env::RewardNormaliser reward_norm_;
  BonusModel bonus_;
  Rng act_rng_, update_rng_;

  Matrix<double> obs_, tasks_;
  vae::Belief<Scalar> belief_, posterior_;
  Matrix<Scalar> hidden_;
  bonus::BonusBatch<Scalar> batch_;
  /// What one rollout step computes, kept from step to step so that its storage is reused.
  struct RolloutWork {
    BeliefWorkspace belief_model, prior_model;  // one per batch size: N and 1
    vae::Belief<Scalar> prior;
    typename rl::ActorCritic<Scalar>::Action act;
    rl::ActorCriticCache<Scalar> policy;
    Matrix<Scalar> prev, next, r, tasks;
    Matrix<double> env_actions;
    RowVector<double> r_norm;
    RowVector<Scalar> reward, reward_normalised, mask, bad_mask;
    std::vector<Index> ids, no_ids;
  };
  rl::PolicyInput<Scalar> in_;
  RolloutWork rollout_;
  double frames_ = 0;
  Index iteration_ = 0;
  double elapsed_ = 0;
  bool bonus_fitted_ = false;
};

}  // namespace hyperx

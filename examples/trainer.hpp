// The drivers behind hyperx-train and hyperx-eval, templated on the agent: build it from a
// run's options, train it with the library's callbacks plus pictures of its progress, or
// evaluate a saved checkpoint. run_on<Env>() dispatches on the method; train_<env>.cpp
// instantiates it once per environment (the agent templates compile slowly, so each
// environment gets its own translation unit).
#pragma once

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <span>
#include <sstream>
#include <string>
#include <vector>

#include <hyperx/agent.hpp>
#include <hyperx/train/tensorboard.hpp>
#include <hyperx/viz/plot.hpp>
#include <hyperx/viz/scenes.hpp>

#ifdef HYPERX_HAVE_MUJOCO
#include <hyperx/env/mujoco.hpp>
#endif

#include "cli.hpp"

namespace hyperx::cli {

namespace driver_detail {

namespace fs = std::filesystem;

// ---- pictures of rollouts ------------------------------------------------------------------

inline viz::Svg scene(const env::TreasureMountain&, const Vector<double>& task,
                      const std::vector<Matrix<double>>& paths, const std::string& title) {
  return viz::treasure_mountain_scene(task, paths, title);
}
inline viz::Svg scene(const env::MultiStageGridWorld&, const Vector<double>& task,
                      const std::vector<Matrix<double>>& paths, const std::string& title) {
  return viz::gridworld_scene(task, paths, title);
}
inline viz::Svg scene(const env::SparsePointRobot& e, const Vector<double>& task,
                      const std::vector<Matrix<double>>& paths, const std::string& title) {
  return viz::point_robot_scene(task, e.options().goal_radius, paths, title);
}

#ifdef HYPERX_HAVE_MUJOCO
inline viz::Svg scene(const env::SparseHalfCheetahDir& e, const Vector<double>& task,
                      const std::vector<Matrix<double>>& paths, const std::string& title) {
  return viz::cheetah_dir_scene(task(0), e.options().sparse_dist, double(e.max_episode_steps()),
                                paths, title);
}
inline viz::Svg scene(const env::SparseAntGoal& e, const Vector<double>& task,
                      const std::vector<Matrix<double>>& paths, const std::string& title) {
  return viz::ant_goal_scene(task, e.options().goal_radius, e.options().task_radius, paths, title);
}
#endif

/// One path of positions (2 x n) per MDP episode of a recorded meta-episode. Observations may
/// carry more entries than the position (the treasure hint, the BAMDP's done flag): the first
/// two are the position. Every MDP episode starts where the meta-episode did (the environments
/// reset to a fixed start), so each path begins at the first observation.
inline std::vector<Matrix<double>> episode_paths(const train::EpisodeRecord& r) {
  Index episodes = 1;
  for (Index e : r.episode) episodes = std::max(episodes, e + 1);
  std::vector<std::vector<Index>> columns(static_cast<std::size_t>(episodes));
  for (std::size_t t = 0; t < r.episode.size(); ++t)
    columns[std::size_t(r.episode[t])].push_back(Index(t) + 1);
  std::vector<Matrix<double>> paths;
  for (const auto& cols : columns) {
    Matrix<double> m(2, Index(cols.size()) + 1);
    m.col(0) = r.observations.col(0).head(2);
    for (std::size_t i = 0; i < cols.size(); ++i)
      m.col(Index(i) + 1) = r.observations.col(cols[i]).head(2);
    paths.push_back(std::move(m));
  }
  return paths;
}

/// The paths a scene draws: positions, or for HalfCheetahDir the torso's x against the step.
template <class Env>
std::vector<Matrix<double>> scene_paths(const Env& e, const train::EpisodeRecord& r) {
  std::vector<Matrix<double>> paths = episode_paths(r);
#ifdef HYPERX_HAVE_MUJOCO
  if constexpr (std::is_base_of_v<env::HalfCheetahDir, Env>) {
    for (Matrix<double>& p : paths) {
      p.row(1) = RowVector<double>::LinSpaced(p.cols(), 0.0, double(p.cols() - 1));
      (void)e;
    }
  }
#else
  (void)e;
#endif
  return paths;
}

/// "return per episode 1.2 3.4" of task j.
inline std::string returns_text(const train::EvalReport& rep, Index j) {
  std::string s = "return per episode";
  for (Index k = 0; k < rep.episodes(); ++k) {
    char buf[32];
    std::snprintf(buf, sizeof buf, " %.1f", rep.returns(k, j));
    s += buf;
  }
  return s;
}

/// One SVG per recorded meta-episode of `rep`: `dir`/task<j>.svg.
template <class Agent>
void write_rollouts(const Agent& agent, const train::EvalReport& rep, const fs::path& dir,
                    const std::string& caption) {
  fs::create_directories(dir);
  for (std::size_t j = 0; j < rep.records.size(); ++j) {
    const train::EpisodeRecord& r = rep.records[j];
    const std::string title =
        caption + " task " + std::to_string(j) + ": " + returns_text(rep, Index(j));
    files::write_atomically(
        dir / ("task" + std::to_string(j) + ".svg"),
        scene(agent.prototype(), r.task, scene_paths(agent.prototype(), r), title).str());
  }
}

// ---- the learning curve --------------------------------------------------------------------

/// One evaluation: frames, and the return of each MDP episode (mean and 95% CI half-width).
struct CurvePoint {
  double frames = 0;
  std::vector<double> mean, ci95;
};

/// `v` as metrics.csv holds it (9 significant digits), so that a curve drawn from the file and
/// one drawn from memory are the same picture.
inline double as_logged(double v) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return std::strtod(buf, nullptr);
}

inline CurvePoint curve_point(const train::EvalReport& r) {
  CurvePoint p;
  p.frames = as_logged(r.frames);
  for (Index k = 0; k < r.episodes(); ++k) {
    const train::Summary s = r.episode_return(k);
    p.mean.push_back(as_logged(s.mean));
    p.ci95.push_back(as_logged(s.ci95));
  }
  return p;
}

inline double cell_value(const std::vector<std::string>& cells, std::size_t i) {
  if (i >= cells.size() || cells[i].empty()) return std::nan("");
  try {
    return std::stod(cells[i]);
  } catch (const std::exception&) {
    return std::nan("");
  }
}

/// The learning curve in a metrics.csv that train::CsvLog wrote (empty if there is none).
inline std::vector<CurvePoint> read_curve(const fs::path& csv) {
  std::ifstream in(csv);
  std::string line;
  if (!in || !std::getline(in, line)) return {};
  const std::vector<std::string> header = split_csv(line);
  std::size_t frames = header.size();
  std::vector<std::size_t> mean, ci;
  for (std::size_t i = 0; i < header.size(); ++i) {
    if (header[i] == "frames") frames = i;
    for (std::size_t k = 1; k <= header.size(); ++k) {
      if (header[i] == "return_ep" + std::to_string(k)) mean.resize(k, i), mean[k - 1] = i;
      if (header[i] == "return_ci95_ep" + std::to_string(k)) ci.resize(k, i), ci[k - 1] = i;
    }
  }
  if (frames == header.size() || mean.empty() || ci.size() != mean.size()) return {};
  std::vector<CurvePoint> points;
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = split_csv(line);
    if (cells.size() < header.size()) continue;  // a row cut short by a crash
    CurvePoint p;
    p.frames = cell_value(cells, frames);
    for (std::size_t k = 0; k < mean.size(); ++k) {
      p.mean.push_back(cell_value(cells, mean[k]));
      p.ci95.push_back(cell_value(cells, ci[k]));
    }
    points.push_back(std::move(p));
  }
  return points;
}

/// The evaluation return of each MDP episode against frames, with its 95% CI as a band.
inline void write_curve(const fs::path& file, const std::string& title,
                        const std::vector<CurvePoint>& points) {
  if (points.empty()) return;
  const std::size_t episodes = points.front().mean.size();
  std::vector<viz::Series> series;
  for (std::size_t k = 0; k < episodes; ++k) {
    viz::Series s;
    s.name = episodes == 1 ? "evaluation return" : "episode " + std::to_string(k + 1);
    for (const CurvePoint& p : points) {
      if (k >= p.mean.size()) continue;
      s.x.push_back(p.frames);
      s.y.push_back(p.mean[k]);
      s.lower.push_back(p.mean[k] - p.ci95[k]);
      s.upper.push_back(p.mean[k] + p.ci95[k]);
    }
    series.push_back(std::move(s));
  }
  viz::write_learning_curve(file.string(), title, std::move(series), "frames",
                            "return per episode (mean, 95% CI)");
}

/// The seed of the tasks in the rollout pictures: the same tasks at every checkpoint, for
/// every method and seed, so pictures compare directly.
inline constexpr std::uint64_t picture_seed = 1;
inline constexpr Index picture_tasks = 4;

/// The pictures of a run: after every evaluation, `dir`/learning_curve.png; every
/// save_interval iterations and at the end, `dir`/rollouts/task<j>.svg of picture_tasks fixed
/// tasks. Must come after train::CsvLog in the callbacks: on resume it reads the curve so far
/// back from the metrics.csv CsvLog has just cut to the checkpoint.
class Pictures {
 public:
  Pictures(fs::path dir, std::string title) : dir_(std::move(dir)), title_(std::move(title)) {}

  [[nodiscard]] const std::vector<CurvePoint>& curve() const { return curve_; }

  template <class Agent>
  void on_begin(Agent& agent) {
    if (agent.iteration() > 0) curve_ = read_curve(dir_ / "metrics.csv");
    fs::create_directories(dir_ / "rollouts");
  }
  template <class Agent>
  void on_evaluation(Agent&, const train::EvalReport& report) {
    curve_.push_back(curve_point(report));
    write_curve(dir_ / "learning_curve.png", title_, curve_);
  }
  template <class Agent>
  void on_iteration(Agent& agent, const train::IterationStats& st) {
    if (st.iteration % agent.config().run.save_interval == 0 && !agent.done()) rollouts(agent);
  }
  template <class Agent>
  void on_end(Agent& agent) {
    rollouts(agent);
    write_curve(dir_ / "learning_curve.png", title_, curve_);
  }

 private:
  template <class Agent>
  void rollouts(Agent& agent) {
    const train::EvalReport rep = agent.evaluate(picture_tasks, picture_seed, picture_tasks);
    write_rollouts(agent, rep, dir_ / "rollouts",
                   "iteration " + std::to_string(agent.iteration()) + ", " +
                       train::compact_count(agent.frames()) + " frames,");
  }

  fs::path dir_;
  std::string title_;
  std::vector<CurvePoint> curve_;
};

// ---- stopping on a signal ------------------------------------------------------------------

inline volatile std::sig_atomic_t stop_signal = 0;

extern "C" inline void on_stop_signal(int sig) {
  stop_signal = sig;
  std::signal(sig, SIG_DFL);  // a second signal ends the process at once
}

/// Stops training after the current iteration on SIGINT or SIGTERM, so the callbacks' on_end
/// hooks save a checkpoint and the pictures; a second signal kills the process. In a run of
/// several processes, all stop after the same iteration: the first one any of them is signalled
/// in (the flag is max-reduced every iteration).
struct StopOnSignal {
  Communicator* communicator = nullptr;
  template <class Agent>
  void on_begin(Agent&) {
    stop_signal = 0;
    std::signal(SIGINT, on_stop_signal);
    std::signal(SIGTERM, on_stop_signal);
  }
  template <class Agent>
  bool on_iteration(Agent&, const train::IterationStats&) {
    double stop = stop_signal;
    if (communicator) communicator->max(std::span<double>(&stop, 1));
    return stop != 0;
  }
  template <class Agent>
  void on_end(Agent&) {
    std::signal(SIGINT, SIG_DFL);
    std::signal(SIGTERM, SIG_DFL);
  }
};

// ---- the drivers ---------------------------------------------------------------------------

/// Where rank r keeps its checkpoint: the run's checkpoint/ for rank 0, checkpoint/rank<r>/.
inline fs::path checkpoint_of(const fs::path& dir, int rank) {
  return rank == 0 ? dir / "checkpoint" : dir / "checkpoint" / ("rank" + std::to_string(rank));
}

/// std::optional of a callback, as a callback (train::TensorBoard when the run asked for it,
/// train::Progress when a caller wants it).
template <class C>
struct Maybe {
  std::optional<C> c;
  template <class A>
  void on_begin(A& a) {
    if (c) train::callback::begin(*c, a);
  }
  template <class A>
  bool on_iteration(A& a, const train::IterationStats& st) {
    return c && train::callback::iteration(*c, a, st);
  }
  template <class A>
  void on_evaluation(A& a, const train::EvalReport& r) {
    if (c) train::callback::evaluation(*c, a, r);
  }
  template <class A>
  void on_end(A& a) {
    if (c) train::callback::end(*c, a);
  }
};

template <class Agent>
int train_agent(const Options& o) {
  using clock = std::chrono::steady_clock;
  const fs::path& dir = o.dir;
  Agent agent(o.config, o.seed, typename Agent::env_type{},
              AgentOptions{.threads = o.threads, .communicator = o.communicator});
  // Rank 0 writes the run folder; every rank keeps its own checkpoint (its environments,
  // buffers and streams differ): rank r > 0 in checkpoint/rank<r>.
  const bool lead = o.rank() == 0;
  const fs::path checkpoint_dir = checkpoint_of(dir, o.rank());
  if (o.resume) {
    train::load_checkpoint(agent, checkpoint_dir);
    if (lead) note_resumed(dir, o.trained_kernel);
    if (lead)
      std::printf(
          "hyperx-train: resuming %s on %s (seed %llu) in %s at iteration %ld, %.0f frames\n",
          o.method.c_str(), o.env.c_str(), static_cast<unsigned long long>(o.seed), dir.c_str(),
          long(agent.iteration()), agent.frames());
    if (o.extend_to > 0) {
      // The checkpoint first (every rank its own), then config.json: a resume reads the
      // configuration from the checkpoint, so a crash in between loses nothing.
      const double before = agent.config().run.num_frames;
      agent.extend(o.extend_to);
      train::save_checkpoint(agent, checkpoint_dir);
      if (lead) note_extended(dir, train::to_json(agent.config()), o.extend_to);
      if (lead)
        std::printf(
            "hyperx-train: extended from %.4g to %.4g frames (the bonuses anneal and "
            "the schedules run over the new length)\n",
            before, o.extend_to);
    }
  } else if (lead) {
    write_run(o, train::to_json(agent.config()));
    std::printf(
        "hyperx-train: %s on %s (seed %llu), %.3g frames, %ld environments, %u thread%s%s -> %s\n",
        o.method.c_str(), o.env.c_str(), static_cast<unsigned long long>(o.seed),
        agent.config().run.num_frames, long(agent.config().run.num_processes), o.threads,
        o.threads == 1 ? "" : "s",
        o.processes() > 1 ? (", x " + std::to_string(o.processes()) + " processes").c_str() : "",
        dir.c_str());
  }
  std::fflush(stdout);

  train::PeriodicCheckpoint checkpoint(checkpoint_dir);
  checkpoint.keep(o.keep);
  StopOnSignal stop{o.communicator};
  const double frames0 = agent.frames();
  const Index iterations0 = agent.iteration();
  const auto t0 = clock::now();
  std::optional<Pictures> pictures;
  if (lead) {
    train::Progress progress;
    train::CsvLog csv(dir);
    train::JsonLines jsonl(dir);
    Maybe<train::TensorBoard> tensorboard;
    if (o.tensorboard) tensorboard.c.emplace(dir / "tensorboard");
    pictures.emplace(dir, o.method + " on " + o.env + ", seed " + std::to_string(o.seed));
    agent.train(progress, csv, jsonl, tensorboard, checkpoint, *pictures, stop);
  } else {
    agent.train(checkpoint, stop);
  }
  const double wall = std::chrono::duration<double>(clock::now() - t0).count();
  if (!lead) return stop_signal != 0 ? 128 + int(stop_signal) : 0;

  const double frames = agent.frames() - frames0;
  std::printf("\n%s: %.0f frames (%ld iterations)", agent.done() ? "done" : "stopped",
              agent.frames(), long(agent.iteration()));
  if (o.resume) std::printf(", %.0f of them in this session", frames);
  std::printf("\nwall time %s (training in total %s), %.0f frames/s\n",
              train::compact_duration(wall).c_str(),
              train::compact_duration(agent.elapsed()).c_str(), wall > 0 ? frames / wall : 0.0);
  if (o.processes() > 1 && o.communicator) {
    const double iterations = std::max<double>(1, double(agent.iteration() - iterations0));
    std::printf("%d processes: all-reduce %.2f MB and %.2f ms per iteration (rank 0)\n",
                o.processes(), double(o.communicator->bytes_moved()) / 1e6 / iterations,
                1e3 * o.communicator->seconds_spent() / iterations);
  }
  if (!pictures->curve().empty()) {
    const CurvePoint& last = pictures->curve().back();
    std::printf("last evaluation (%.0f frames, %ld tasks): return per episode", last.frames,
                long(agent.config().run.eval_tasks));
    for (std::size_t k = 0; k < last.mean.size(); ++k)
      std::printf(" %.2f +- %.2f", last.mean[k], last.ci95[k]);
    std::printf("\n");
  }
  std::printf(
      "files in %s: config.json, metrics.csv, iterations.jsonl, learning_curve.png,\n"
      "  checkpoint/agent.bin, rollouts/task0..%ld.svg%s\n",
      dir.c_str(), long(picture_tasks - 1),
      o.processes() > 1 ? ", checkpoint/rank<r>/agent.bin of the other ranks" : "");
  if (!agent.done()) std::printf("continue with: hyperx-train --resume %s\n", dir.c_str());
  std::fflush(stdout);
  return stop_signal != 0 ? 128 + int(stop_signal) : 0;
}

/// Evaluates the run's checkpoint: the agent comes back with load_run (its configuration and
/// seed from the checkpoint; rank 0 of a data-parallel run under that run's layout).
template <class Agent>
int evaluate_agent(const Options& o) {
  using clock = std::chrono::steady_clock;
  auto loaded = load_run<Agent>(o.dir, typename Agent::env_type{}, {.threads = o.threads});
  Agent& agent = *loaded;
  detail::require(o.eval_tasks > 0, "--tasks: expected a positive number, got ", o.eval_tasks);
  const Index record = o.render ? std::min<Index>(8, o.eval_tasks) : 0;
  const auto t0 = clock::now();
  const train::EvalReport rep = agent.evaluate(o.eval_tasks, o.eval_seed, record);
  const double secs = std::chrono::duration<double>(clock::now() - t0).count();

  std::printf("%s on %s (seed %llu): checkpoint at iteration %ld, %.0f frames\n", o.method.c_str(),
              o.env.c_str(), static_cast<unsigned long long>(agent.seed()), long(agent.iteration()),
              agent.frames());
  std::printf("evaluated %ld tasks (seed %llu), %ld episode%s each, deterministic actions, in %s\n",
              long(rep.tasks()), static_cast<unsigned long long>(o.eval_seed), long(rep.episodes()),
              rep.episodes() == 1 ? "" : "s", train::compact_duration(secs).c_str());
  for (Index k = 0; k < rep.episodes(); ++k) {
    const train::Summary s = rep.episode_return(k);
    std::printf("  episode %ld: return %10.3f +- %.3f (95%% CI)", long(k + 1), s.mean, s.ci95);
    if (rep.has_success()) std::printf("   success %5.1f%%", 100 * rep.success_rate(k));
    std::printf("\n");
  }
  const train::Summary m = rep.meta_return();
  std::printf("  meta-episode return %.3f +- %.3f (95%% CI)\n", m.mean, m.ci95);
  if (o.render) {
    write_rollouts(agent, rep, o.dir / "eval", "eval seed " + std::to_string(o.eval_seed) + ",");
    std::printf("pictures of the first %ld tasks: %s/task*.svg\n", long(record),
                (o.dir / "eval").c_str());
  }
  return 0;
}

template <class Agent>
int drive(const Options& o) {
  return o.mode == Options::Mode::train ? train_agent<Agent>(o) : evaluate_agent<Agent>(o);
}

}  // namespace driver_detail

/// Calls `f.template operator()<A>()` with the agent type A of `method` on the environment
/// Env (the compositions of hyperx/agent.hpp) and returns what it returns; throws
/// hyperx::Error for an unknown method, or one the environment (named `env`) cannot have.
template <class Env, class F>
auto with_agent_type(const std::string& method, const std::string& env, F&& f) {
  if (method == "hyperx") return f.template operator()<HyperXAgent<Env>>();
  if (method == "varibad") return f.template operator()<VariBadAgent<Env>>();
  if (method == "hyperx_hyper_only") return f.template operator()<HyperStateOnlyAgent<Env>>();
  if (method == "hyperx_error_only") return f.template operator()<ErrorOnlyAgent<Env>>();
  if (method == "varibad_state_novelty")
    return f.template operator()<VariBadStateNoveltyAgent<Env>>();
  if (method == "rl2") return f.template operator()<Rl2Agent<Env>>();
  if (method == "humplik") return f.template operator()<HumplikAgent<Env>>();
  if (method == "belief_oracle" || method == "belief_oracle_no_bonus") {
    if constexpr (env::HasBelief<Env>) {
      if (method == "belief_oracle") return f.template operator()<BeliefOracleAgent<Env>>();
      return f.template operator()<BeliefOracleNoBonusAgent<Env>>();
    } else {
      throw Error("method " + method +
                  ": needs an environment with an exact belief "
                  "(sparse_cheetah_dir), got '" +
                  env + "'");
    }
  }
  check_method(method);  // throws, listing the names
  throw Error("no agent for method '" + method + "'");
}

/// Trains or evaluates `o.method` on the environment Env.
template <class Env>
int run_on(const Options& o) {
  return with_agent_type<Env>(o.method, o.env,
                              [&]<class A>() { return driver_detail::drive<A>(o); });
}

}  // namespace hyperx::cli

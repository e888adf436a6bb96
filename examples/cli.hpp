// What hyperx-train and hyperx-eval share: the environments and methods by name, the options
// of one run, the run directory's config.json, and the per-environment drivers (trainer.hpp,
// instantiated in train_<env>.cpp). This header stays light: no agent templates.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <hyperx/core/communicator.hpp>
#include <hyperx/core/files.hpp>
#include <hyperx/core/thread_pool.hpp>
#include <hyperx/nn/register_kernel.hpp>
#include <hyperx/train/config.hpp>
#include <hyperx/train/fields.hpp>
#include <hyperx/train/presets.hpp>

namespace hyperx::cli {

/// A name the command line takes, and what it means.
struct Choice {
  std::string name, description;
};

/// The --method values: the agent compositions of hyperx/agent.hpp.
inline const std::vector<Choice>& methods() {
  static const std::vector<Choice> m{
      {"hyperx", "HyperX: VariBAD + hyper-state novelty + VAE-error bonuses (HyperXAgent)"},
      {"varibad", "VariBAD without an exploration bonus (VariBadAgent)"},
      {"hyperx_hyper_only", "ablation: the hyper-state novelty bonus only (HyperStateOnlyAgent)"},
      {"hyperx_error_only", "ablation: the VAE-error bonus only (ErrorOnlyAgent)"},
      {"varibad_state_novelty",
       "VariBAD + a novelty bonus on the state only (VariBadStateNoveltyAgent)"},
      {"rl2",
       "RL2: a GRU policy core trained by the PPO loss through time (Rl2Agent, presets::rl2)"},
      {"humplik",
       "Humplik et al. 2019: the belief learned by predicting the true task (HumplikAgent, "
       "presets::humplik)"},
      {"belief_oracle",
       "the environment's exact belief instead of a VAE, with the hyper-state bonus "
       "(BeliefOracleAgent, presets::belief_oracle; sparse_cheetah_dir only)"},
      {"belief_oracle_no_bonus",
       "the belief oracle without a bonus (BeliefOracleNoBonusAgent; sparse_cheetah_dir only)"},
  };
  return m;
}

/// Throws hyperx::Error unless `name` is a method.
inline void check_method(const std::string& name) {
  std::string names;
  for (const Choice& m : methods()) {
    if (m.name == name) return;
    names += (names.empty() ? "" : ", ") + m.name;
  }
  throw Error("unknown method '" + name + "'; expected one of: " + names);
}

/// A check for a CLI11 option of an unsigned type, which would wrap "-1" around: the error
/// for a negative value (or "" for the others).
inline std::function<std::string(const std::string&)> non_negative(std::string what) {
  return [what](const std::string& text) {
    return text.find('-') == 0 ? "expected " + what + " >= 0, got " + text : std::string();
  };
}

/// A thread count must be in [1, ThreadPool::max_threads].
inline void check_threads(const std::string& what, long long threads) {
  detail::require(threads >= 1 && threads <= ThreadPool::max_threads, what,
                  ": expected a number of threads in [1, ", ThreadPool::max_threads, "], got ",
                  threads);
}

/// Everything one run of a driver needs.
struct Options {
  enum class Mode { train, evaluate };
  Mode mode = Mode::train;
  std::string env, method;
  std::uint64_t seed = 1;
  unsigned threads = 1;
  std::filesystem::path dir;  ///< the run directory
  train::AgentConfig config;  ///< the flat configuration (a preset plus overrides)
  bool resume = false;        ///< train: continue from dir/checkpoint
  double extend_to = 0;       ///< resume: extend the run to this many frames (0: as it was)
  Index keep = 0;             ///< train: checkpoints kept besides the newest (and the best)
  bool tensorboard = false;   ///< train: TensorBoard event files in dir/tensorboard/
  std::string command;        ///< the command line, recorded in config.json
  /// The processes of a run under mpirun (null: one process); rank 0 writes the run folder.
  Communicator* communicator = nullptr;
  [[nodiscard]] int processes() const { return communicator ? communicator->size() : 1; }
  [[nodiscard]] int rank() const { return communicator ? communicator->rank() : 0; }
  int run_processes = 1;  ///< resume: the processes the run was trained by
  /// resume: the products' kernel the run was trained with (recorded if the products now run
  /// another)
  nn::register_kernel::Isa trained_kernel = nn::register_kernel::Isa::none;

  // hyperx-eval
  Index eval_tasks = 100;
  std::uint64_t eval_seed = 1;
  bool render = false;
};

/// What config.json records of a run (enough to rebuild its agent).
struct RunInfo {
  std::string env, method;
  std::uint64_t seed = 1;
  unsigned threads = 1;
  int processes = 1;         ///< of a data-parallel run (mpirun -np K)
  Index keep = 0;            ///< --keep: checkpoints kept besides the newest
  bool tensorboard = false;  ///< --tensorboard: event files in tensorboard/
  /// The products' kernel it was trained with ("none", "avx2", "avx512"; "" in a config.json
  /// from before the entry).
  std::string register_kernel;
  train::AgentConfig config;
};

/// Applies the flat keys of a JSON object (numbers, bools, arrays, null, strings) with
/// train::set_field. "env_name" must match the preset when present. If the object is a run's
/// config.json (it has a "config" object), that object's keys are used. Throws hyperx::Error
/// naming the file and key.
void apply_json_config(train::AgentConfig& c, const std::filesystem::path& file);

/// Reads `dir`/config.json; throws hyperx::Error when it is missing, malformed or incomplete.
RunInfo read_run(const std::filesystem::path& dir);

/// The commit the programs are built from (12 or more hex digits, "-dirty" when tracked files
/// had changes), or "unknown" when built outside a git checkout; written by
/// cmake/build_commit.cmake.
extern const char* const build_commit;

/// Writes `dir`/config.json for a new run (the build and the machine, the time, the
/// configuration `config_json`, which is train::to_json of the agent's configuration).
void write_run(const Options& o, const std::string& config_json);

/// The kernel a resumed run was trained with, and a line for the log ("" when the products
/// run that kernel again).
struct ResumedKernel {
  nn::register_kernel::Isa trained = nn::register_kernel::Isa::none;
  std::string note;
};

/// On --resume: makes the products run the kernel the run was trained with, so that it goes on
/// bit-exactly, unless HYPERX_REGISTER_KERNEL names another or this CPU lacks it (a run whose
/// config.json predates the entry ran the AVX-512 kernel where the CPU had it, Eigen's product
/// elsewhere). Throws hyperx::Error for a HYPERX_REGISTER_KERNEL the CPU cannot run.
ResumedKernel resume_register_kernel(const RunInfo& run);

/// Adds the current time to config.json's "resumed" list; {"time", "from", "to"} to its
/// "build_changes" when this build is not the one that last trained the run ("build", or the
/// last change's "to"), and to its "register_kernel_changes" when the products now run another
/// kernel than `trained`, the run's.
void note_resumed(const std::filesystem::path& dir, nn::register_kernel::Isa trained);

/// Records in config.json that the run was extended: its "config" becomes `config_json` (the
/// agent's configuration with the new num_frames), and {"time", "num_frames"} joins its
/// "extended" list.
void note_extended(const std::filesystem::path& dir, const std::string& config_json,
                   double num_frames);

/// The per-environment drivers: train or evaluate `o.method` on that environment. They return
/// the process's exit status and throw hyperx::Error for bad input.
int run_treasure_mountain(const Options& o);
int run_gridworld(const Options& o);
int run_point_robot(const Options& o);
int run_sparse_cheetah_dir(const Options& o);  // built with MuJoCo only
int run_sparse_ant_goal(const Options& o);     // built with MuJoCo only

/// Whether this build has the MuJoCo tasks.
inline constexpr bool have_mujoco =
#ifdef HYPERX_HAVE_MUJOCO
    true;
#else
    false;
#endif

/// Dispatches on o.env.
inline int run(const Options& o) {
  check_method(o.method);
  if (o.env == "treasure_mountain") return run_treasure_mountain(o);
  if (o.env == "gridworld") return run_gridworld(o);
  if (o.env == "point_robot") return run_point_robot(o);
  if (o.env == "sparse_cheetah_dir" || o.env == "sparse_ant_goal") {
    if constexpr (have_mujoco) {
      return o.env == "sparse_cheetah_dir" ? run_sparse_cheetah_dir(o) : run_sparse_ant_goal(o);
    } else {
      throw Error("--env " + o.env +
                  ": this build has no MuJoCo (install Debian's libmujoco-dev and configure "
                  "again)");
    }
  }
  (void)presets::by_name(o.env);  // throws, listing the names
  throw Error("no driver for environment '" + o.env + "'");
}

/// The cells of one metrics.csv line (an empty last cell kept).
inline std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream in(line);
  std::string cell;
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

}  // namespace hyperx::cli

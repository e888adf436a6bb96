// A trained agent back from its run folder: the checkpoint records the configuration and the
// seed it was built with, so the agent type is all a program has to name.
//
//   auto agent = hyperx::load_run<hyperx::HyperXAgent<hyperx::env::TreasureMountain>>("runs/tm");
//   hyperx::train::EvalReport report = agent->evaluate(100, /*seed=*/7);
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>
#include <utility>

#include "hyperx/core/communicator.hpp"
#include "hyperx/core/error.hpp"
#include "hyperx/train/agent.hpp"
#include "hyperx/train/checkpoint.hpp"
#include "hyperx/train/fields.hpp"

namespace hyperx {

namespace load_detail {

/// The name of type T as the compiler spells it ("hyperx::Agent<...>"), for error messages.
template <class T>
std::string type_name() {
  const std::string_view f = __PRETTY_FUNCTION__;  // "... [with T = X; ...]" or "[T = X]"
  const std::size_t at = f.find("T = ");
  if (at == std::string_view::npos) return std::string(f);
  const std::size_t end = f.find_first_of(";]", at);
  return std::string(f.substr(at + 4, end - at - 4));
}

}  // namespace load_detail

/// An agent rebuilt from a run folder, used like a pointer (`agent->evaluate(...)`). It owns
/// what the agent needs besides itself: for a checkpoint of rank 0 of a data-parallel run, the
/// LoneRank that gives it that run's layout.
template <class A>
class LoadedAgent {
 public:
  LoadedAgent(std::unique_ptr<Communicator> lone, std::unique_ptr<A> agent)
      : lone_(std::move(lone)), agent_(std::move(agent)) {}
  [[nodiscard]] A& operator*() const { return *agent_; }
  [[nodiscard]] A* operator->() const { return agent_.get(); }
  [[nodiscard]] A& get() const { return *agent_; }

 private:
  std::unique_ptr<Communicator> lone_;  // declared first: outlives the agent
  std::unique_ptr<A> agent_;
};

/// Rebuilds the agent of type A that wrote the checkpoint in `dir` (a run folder with
/// checkpoint/agent.bin, or a checkpoint folder with agent.bin): its configuration and seed
/// come from the checkpoint itself, its whole training state with them, so the agent evaluates,
/// acts (hyperx::Actor) and trains on exactly as the run would have. `prototype` is the
/// environment (its options must be the run's), `options` how to run (threads). A checkpoint of
/// one process of a data-parallel run loads under that run's layout (options.communicator, or
/// a LoneRank for rank 0: then the agent evaluates and acts, and training it on needs all the
/// run's processes, hyperx-train --resume under mpirun). Throws hyperx::Error naming the folder
/// when it is not one, holds no checkpoint, or its checkpoint does not fit A (another
/// composition, environment or library format).
template <class A>
LoadedAgent<A> load_run(const std::filesystem::path& dir, typename A::env_type prototype = {},
                        AgentOptions options = {}) {
  namespace fs = std::filesystem;
  detail::require(fs::is_directory(dir), "load_run: '", dir.string(), "' is not a directory");
  const fs::path at = train::has_checkpoint(dir / "checkpoint") ? dir / "checkpoint" : dir;
  detail::require(train::has_checkpoint(at), "load_run: '", dir.string(),
                  "' holds no checkpoint (checkpoint/agent.bin): the run saved none yet, or "
                  "this is not a run folder");
  const train::CheckpointHeader h = train::read_checkpoint_header(at);
  train::AgentConfig config;
  try {
    config = train::from_json(h.config);
  } catch (const Error& e) {
    throw Error("load_run: the configuration in '" + train::checkpoint_file(at).string() +
                "' does not fit this library (" + h.version + " wrote it): " + e.what());
  }
  const std::string env_name = config.env_name;
  std::unique_ptr<Communicator> lone;
  if (h.processes > 1 && options.communicator == nullptr) {
    detail::require(h.rank == 0, "load_run: '", at.string(), "' is the checkpoint of rank ", h.rank,
                    " of ", h.processes, " processes; load the run's own (rank 0)");
    lone = std::make_unique<LoneRank>(h.processes);
    options.communicator = lone.get();
  }
  try {
    auto agent = std::make_unique<A>(std::move(config), h.seed, std::move(prototype), options);
    train::load_checkpoint(*agent, at);
    return LoadedAgent<A>(std::move(lone), std::move(agent));
  } catch (const Error& e) {
    throw Error("load_run: the checkpoint in '" + at.string() + "' (written by hyperx " +
                h.version + " for env_name '" + env_name + "') does not fit " +
                load_detail::type_name<A>() + ": " + e.what());
  }
}

}  // namespace hyperx

// Checkpoints: the whole training state of an agent in one file, `<dir>/agent.bin`, replaced
// atomically (written to a temporary file, flushed to disk, then renamed over the old one), so
// a crash or a full disk while saving leaves the previous checkpoint intact.
#pragma once

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <string>

#include "hyperx/core/archive.hpp"
#include "hyperx/core/files.hpp"
#include "hyperx/train/fields.hpp"
#include "hyperx/version.hpp"

namespace hyperx::train {

inline constexpr std::uint32_t kCheckpointFormat = 1;

/// The checkpoint file inside a checkpoint directory.
inline std::filesystem::path checkpoint_file(const std::filesystem::path& dir) {
  return dir / "agent.bin";
}

/// Writes `agent`'s state to `dir`/agent.bin atomically (creating `dir`). The archive is
/// streamed to the file as it is serialised: saving needs 1 MiB beside the agent, not a copy
/// of its state (a large run's state can fill most of the memory).
template <class Agent>
void save_checkpoint(const Agent& agent, const std::filesystem::path& dir) {
  files::create_directories(dir);
  files::stream_atomically(checkpoint_file(dir), [&](std::ostream& out) {
    ArchiveWriter ar(out);
    std::uint32_t format = kCheckpointFormat;
    std::string version = hyperx::version_string, config = to_json(agent.config());
    std::uint64_t seed = agent.seed();
    ar("format", format);
    ar("version", version);
    ar("config", config);
    ar("seed", seed);
    ar("agent", agent);
    ar.finish();
  });
}

/// True if `dir` holds a checkpoint.
inline bool has_checkpoint(const std::filesystem::path& dir) {
  return std::filesystem::exists(checkpoint_file(dir));
}

/// What a checkpoint records of itself before the agent's state: enough to rebuild the agent
/// that wrote it (see load_run).
struct CheckpointHeader {
  std::uint32_t format = 0;
  std::string version;     ///< of the library that wrote it
  std::string config;      ///< train::to_json of the agent's configuration
  std::uint64_t seed = 0;  ///< the agent's seed
  int processes = 1;       ///< of the data-parallel run that wrote it (1: one process)
  int rank = 0;            ///< the writer's rank in that run
};

namespace checkpoint_detail {

/// Reads the header entries of an open checkpoint; a file of another format throws naming both.
inline CheckpointHeader read_header(ArchiveReader& ar, const std::filesystem::path& path) {
  CheckpointHeader h;
  ar("format", h.format);
  detail::require(h.format == kCheckpointFormat, "load_checkpoint: '", path.string(),
                  "' has format ", h.format, ", this library (", hyperx::version_string,
                  ") reads format ", kCheckpointFormat,
                  ": load it with the version that wrote it, or train anew");
  ar("version", h.version);
  ar("config", h.config);
  ar("seed", h.seed);
  return h;
}

inline std::ifstream open(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  detail::require(bool(in), "load_checkpoint: no checkpoint at '", path.string(), "'");
  return in;
}

}  // namespace checkpoint_detail

/// The header of `dir`/agent.bin (format, library version, configuration, seed and the
/// processes of the run that wrote it), read without building an agent.
inline CheckpointHeader read_checkpoint_header(const std::filesystem::path& dir) {
  const std::filesystem::path path = checkpoint_file(dir);
  std::ifstream in = checkpoint_detail::open(path);
  ArchiveReader ar(in);
  CheckpointHeader h = checkpoint_detail::read_header(ar, path);
  // A process of a data-parallel run saves its place first (Agent::serialize).
  if (ar.next_path() == "agent.processes") {
    std::int64_t k = 0, r = 0;
    ar("agent.processes", k);
    ar("agent.rank", r);
    detail::require(k >= 1 && k <= 1'000'000 && r >= 0 && r < k, "load_checkpoint: '",
                    path.string(), "' claims rank ", r, " of ", k, " processes");
    h.processes = int(k);
    h.rank = int(r);
  }
  return h;
}

/// Restores `agent` from `dir`/agent.bin. The agent must have been built with the same
/// configuration and seed; anything else throws hyperx::Error saying what differs, and a
/// failed load leaves no half-restored state behind only if the caller discards the agent
/// (the restore writes into it in place).
template <class Agent>
void load_checkpoint(Agent& agent, const std::filesystem::path& dir) {
  const std::filesystem::path path = checkpoint_file(dir);
  std::ifstream in = checkpoint_detail::open(path);
  ArchiveReader ar(in);
  const CheckpointHeader h = checkpoint_detail::read_header(ar, path);
  const std::string& config = h.config;
  const std::string expected = to_json(agent.config());
  if (config != expected) {
    // Name the first field that differs.
    std::size_t a = 0;
    while (a < config.size() && a < expected.size() && config[a] == expected[a]) ++a;
    const std::size_t line =
        config.rfind('\n', a) == std::string::npos ? 0 : config.rfind('\n', a) + 1;
    const std::string saved = config.substr(line, config.find('\n', line) - line);
    const std::size_t eline =
        expected.rfind('\n', a) == std::string::npos ? 0 : expected.rfind('\n', a) + 1;
    const std::string now = expected.substr(eline, expected.find('\n', eline) - eline);
    throw Error("load_checkpoint: '" + path.string() +
                "' was written with another configuration: saved" + saved + " vs now" + now);
  }
  detail::require(h.seed == agent.seed(), "load_checkpoint: '", path.string(), "' has seed ",
                  h.seed, ", the agent was built with seed ", agent.seed());
  ar("agent", agent);
  ar.finish();
}

}  // namespace hyperx::train

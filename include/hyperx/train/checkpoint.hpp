// Checkpoints: the whole training state of an agent in one file, `<dir>/agent.bin`, replaced
// atomically (written to a temporary file, flushed to disk, then renamed over the old one), so
// a crash or a full disk while saving leaves the previous checkpoint intact.
#pragma once

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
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

/// Writes `agent`'s state to `dir`/agent.bin atomically (creating `dir`).
template <class Agent>
void save_checkpoint(const Agent& agent, const std::filesystem::path& dir) {
  files::create_directories(dir);
  std::ostringstream out(std::ios::binary);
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
  files::write_atomically(checkpoint_file(dir), out.view());
}

/// True if `dir` holds a checkpoint.
inline bool has_checkpoint(const std::filesystem::path& dir) {
  return std::filesystem::exists(checkpoint_file(dir));
}

/// Restores `agent` from `dir`/agent.bin. The agent must have been built with the same
/// configuration and seed; anything else throws hyperx::Error saying what differs, and a
/// failed load leaves no half-restored state behind only if the caller discards the agent
/// (the restore writes into it in place).
template <class Agent>
void load_checkpoint(Agent& agent, const std::filesystem::path& dir) {
  const std::filesystem::path path = checkpoint_file(dir);
  std::ifstream in(path, std::ios::binary);
  detail::require(bool(in), "load_checkpoint: no checkpoint at '", path.string(), "'");
  ArchiveReader ar(in);
  std::uint32_t format = 0;
  std::string version, config;
  std::uint64_t seed = 0;
  ar("format", format);
  detail::require(format == kCheckpointFormat, "load_checkpoint: '", path.string(), "' has format ",
                  format, ", this library reads format ", kCheckpointFormat);
  ar("version", version);
  ar("config", config);
  ar("seed", seed);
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
  detail::require(seed == agent.seed(), "load_checkpoint: '", path.string(), "' has seed ", seed,
                  ", the agent was built with seed ", agent.seed());
  ar("agent", agent);
  ar.finish();
}

}  // namespace hyperx::train

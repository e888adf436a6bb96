// config.json of a run directory: written when a run starts, read to resume or evaluate it.
#include <chrono>
#include <cstdlib>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string_view>
#include <thread>

#include <nlohmann/json.hpp>

#include <hyperx/nn/register_kernel.hpp>
#include <hyperx/version.hpp>

#include "cli.hpp"

namespace hyperx::cli {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::ordered_json;  // keys in the order written

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::string compiler() {
#if defined(__clang__)
  return std::string("clang ") + __clang_version__;
#elif defined(__GNUC__)
  return std::string("GCC ") + __VERSION__;
#else
  return "unknown";
#endif
}

/// The first value of `key` in /proc/cpuinfo (its first processor), or "" where there is none.
std::string cpuinfo(std::string_view key) {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    const auto colon = line.find(':');
    if (colon != std::string::npos && train::field_text::trim(line.substr(0, colon)) == key)
      return train::field_text::trim(line.substr(colon + 1));
  }
  return "";
}

/// The CPU's kind, "family F model M" (the model name of a virtual machine often leaves it
/// out), or "" where /proc/cpuinfo does not say.
std::string cpu_kind() {
  const std::string family = cpuinfo("cpu family"), model = cpuinfo("model");
  return family.empty() || model.empty() ? "" : "family " + family + " model " + model;
}

/// The x86 vector extensions that decide which kernels and widths the products run with (none
/// listed on other CPUs).
json cpu_features() {
  json features = json::array();
#if (defined(__x86_64__) || defined(__i386__)) && (defined(__GNUC__) || defined(__clang__))
  if (__builtin_cpu_supports("avx512f")) features.push_back("avx512f");
  if (__builtin_cpu_supports("avx2")) features.push_back("avx2");
  if (__builtin_cpu_supports("fma")) features.push_back("fma");
#endif
  return features;
}

json parse_file(const fs::path& file) {
  std::ifstream in(file);
  detail::require(bool(in), "cannot read '", file.string(), "'");
  try {
    return json::parse(in);
  } catch (const json::exception& e) {
    throw Error("'" + file.string() + "' is not valid JSON: " + e.what());
  }
}

/// A JSON value as the text train::set_field parses.
std::string as_text(const json& v) { return v.is_string() ? v.get<std::string>() : v.dump(); }

void apply_object(train::AgentConfig& c, const json& object, const fs::path& file) {
  detail::require(object.is_object(), "'", file.string(),
                  "': expected a JSON object of configuration keys");
  for (const auto& [key, value] : object.items()) {
    if (key == "env_name") {
      detail::require(value.is_string() && value.get<std::string>() == c.env_name, "'",
                      file.string(), "': env_name ", value.dump(), " does not match the preset '",
                      c.env_name, "'");
      continue;
    }
    try {
      train::set_field(c, key, as_text(value));
    } catch (const Error& e) {
      throw Error("'" + file.string() + "': " + e.what());
    }
  }
}

void write_json(const fs::path& file, const json& j) {
  files::write_atomically(file, j.dump(2) + "\n");
}

/// The kernel a run was trained with: config.json's entry, or for a run from before the entry
/// the rule of the builds that wrote it (the AVX-512 kernel where the CPU has it, else none).
nn::register_kernel::Isa trained_kernel(const std::string& recorded) {
  namespace rk = nn::register_kernel;
  rk::Isa isa = rk::Isa::none;
  if (!recorded.empty()) {
    detail::require(rk::parse(recorded, isa), "unknown register kernel '", recorded, "'");
    return isa;
  }
  return rk::supported(rk::Isa::avx512) ? rk::Isa::avx512 : rk::Isa::none;
}

}  // namespace

void apply_json_config(train::AgentConfig& c, const fs::path& file) {
  const json j = parse_file(file);
  if (j.is_object() && j.contains("config") && j["config"].is_object())
    apply_object(c, j["config"], file);
  else
    apply_object(c, j, file);
}

RunInfo read_run(const fs::path& dir) {
  const fs::path file = dir / "config.json";
  detail::require(fs::is_directory(dir), "'", dir.string(), "' is not a directory");
  detail::require(fs::exists(file), "'", dir.string(),
                  "' is not a hyperx-train run: it has no config.json");
  const json j = parse_file(file);
  const auto need = [&](const char* key) -> const json& {
    detail::require(j.is_object() && j.contains(key), "'", file.string(), "': no \"", key,
                    "\" entry");
    return j[key];
  };
  // Counts are whole JSON numbers in their range: 2.5, "2" or -1 are errors, never rounded
  // or wrapped.
  const auto integer = [&](const char* key, double lo, double hi) -> const json& {
    const json& v = need(key);
    detail::require(v.is_number_integer() && v.get<double>() >= lo && v.get<double>() <= hi, "'",
                    file.string(), "': \"", key, "\" must be an integer in [", lo, ", ", hi,
                    "], got ", v.dump());
    return v;
  };
  RunInfo r;
  try {
    r.env = need("env").get<std::string>();
    r.method = need("method").get<std::string>();
    r.seed = integer("seed", 0, 1.8e19).get<std::uint64_t>();
    if (j.contains("threads"))
      r.threads = integer("threads", 1, ThreadPool::max_threads).get<unsigned>();
    if (j.contains("processes")) r.processes = integer("processes", 1, 1e6).get<int>();
    if (j.contains("keep")) r.keep = integer("keep", 0, 1e6).get<Index>();
    if (j.contains("register_kernel")) {
      const json& v = j["register_kernel"];
      nn::register_kernel::Isa isa{};
      detail::require(v.is_string() && nn::register_kernel::parse(v.get<std::string>(), isa), "'",
                      file.string(), "': \"register_kernel\" must be \"none\", \"avx2\" or ",
                      "\"avx512\", got ", v.dump());
      r.register_kernel = v.get<std::string>();
    }
    if (j.contains("tensorboard")) {
      detail::require(j["tensorboard"].is_boolean(), "'", file.string(),
                      "': \"tensorboard\" must be true or false, got ", j["tensorboard"].dump());
      r.tensorboard = j["tensorboard"].get<bool>();
    }
  } catch (const json::exception& e) {
    throw Error("'" + file.string() + "': " + e.what());
  }
  check_method(r.method);
  r.config = presets::by_name(r.env, r.method);
  apply_object(r.config, need("config"), file);
  return r;
}

void write_run(const Options& o, const std::string& config_json) {
  json j;
  j["env"] = o.env;
  j["method"] = o.method;
  j["seed"] = o.seed;
  j["threads"] = o.threads;
  j["processes"] = o.processes();
  j["keep"] = o.keep;
  j["tensorboard"] = o.tensorboard;
  j["library_version"] = hyperx::version_string;
  j["build"] = build_commit;
  j["compiler"] = compiler();
  j["cpu"] = cpuinfo("model name");
  j["cpu_kind"] = cpu_kind();
  j["cpu_features"] = cpu_features();
  j["cores"] = std::thread::hardware_concurrency();
  // The products' bits depend on it: a run is reproduced by the same build on the same kernel.
  j["register_kernel"] = hyperx::nn::register_kernel::name(hyperx::nn::register_kernel::chosen());
  j["started"] = utc_now();
  j["command"] = o.command;
  j["config"] = json::parse(config_json);
  fs::create_directories(o.dir);
  write_json(o.dir / "config.json", j);
}

void note_extended(const fs::path& dir, const std::string& config_json, double num_frames) {
  json j = parse_file(dir / "config.json");
  j["config"] = json::parse(config_json);
  if (!j.contains("extended") || !j["extended"].is_array()) j["extended"] = json::array();
  j["extended"].push_back({{"time", utc_now()}, {"num_frames", num_frames}});
  write_json(dir / "config.json", j);
}

ResumedKernel resume_register_kernel(const RunInfo& run) {
  namespace rk = nn::register_kernel;
  const rk::Isa now = rk::chosen();  // throws for a HYPERX_REGISTER_KERNEL it cannot run
  ResumedKernel r{.trained = trained_kernel(run.register_kernel), .note = ""};
  if (now == r.trained) return r;
  const char* variable = std::getenv("HYPERX_REGISTER_KERNEL");
  if (variable != nullptr && *variable != 0)
    r.note = detail::concat("the run was trained with the register kernel ", rk::name(r.trained),
                            "; HYPERX_REGISTER_KERNEL=", variable, " resumes it with ",
                            rk::name(now), ", whose products round differently");
  else if (rk::supported(r.trained))
    rk::choose(r.trained);
  else
    r.note = detail::concat("the run was trained with the register kernel ", rk::name(r.trained),
                            ", which this CPU lacks; it resumes with ", rk::name(now),
                            ", whose products round differently");
  return r;
}

void note_resumed(const fs::path& dir, nn::register_kernel::Isa trained) {
  json j = parse_file(dir / "config.json");
  if (!j.contains("resumed") || !j["resumed"].is_array()) j["resumed"] = json::array();
  const std::string now = utc_now();
  j["resumed"].push_back(now);
  // The build that resumes it, where it is not the one that last trained it ("unrecorded" for a
  // run from a build before the entry): the bits depend on the build.
  std::string last =
      j.contains("build") && j["build"].is_string() ? j["build"].get<std::string>() : "unrecorded";
  if (j.contains("build_changes") && j["build_changes"].is_array() && !j["build_changes"].empty() &&
      j["build_changes"].back().contains("to") && j["build_changes"].back()["to"].is_string())
    last = j["build_changes"].back()["to"].get<std::string>();
  if (last != build_commit) {
    json& changes = j["build_changes"];
    if (!changes.is_array()) changes = json::array();
    changes.push_back({{"time", now}, {"from", last}, {"to", build_commit}});
  }
  const nn::register_kernel::Isa running = nn::register_kernel::chosen();
  if (running != trained) {
    json& changes = j["register_kernel_changes"];
    if (!changes.is_array()) changes = json::array();
    changes.push_back({{"time", now},
                       {"from", nn::register_kernel::name(trained)},
                       {"to", nn::register_kernel::name(running)}});
  }
  write_json(dir / "config.json", j);
}

}  // namespace hyperx::cli

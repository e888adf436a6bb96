// TensorBoard event files: every scalar of metrics.csv and iterations.jsonl, under the tags the
// reference code logs where it has one (policy_losses/value_loss, vae_losses/kl,
// return_avg_per_iter/episode_1, ...), so `tensorboard --logdir runs` shows a hyperx run as it
// shows one of the authors'.
//
// The file is TensorFlow's record format: per record a little-endian uint64 length, the masked
// CRC-32C of those 8 bytes, the data, and the masked CRC-32C of the data. Each record is an
// Event protocol buffer (tensorflow/core/util/event.proto): wall_time = 1 (double),
// step = 2 (int64), file_version = 3 (string), summary = 5 (Summary), session_log = 6. A
// Summary (summary.proto) holds repeated value = 1 (Value: tag = 1 string, simple_value = 2
// float). These five fields are all a scalar log needs, so they are encoded here in protobuf's
// wire format directly, and the core keeps Eigen as its only dependency.
#pragma once

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <string_view>

#include "hyperx/core/crc.hpp"
#include "hyperx/core/files.hpp"
#include "hyperx/train/report.hpp"

namespace hyperx::train {

namespace tensorboard_detail {

/// CRC-32C (Castagnoli, reflected polynomial 0x82F63B78), as the record format uses.
inline std::uint32_t crc32c(std::string_view bytes) {
  return reflected_crc<0x82F63B78u>(reinterpret_cast<const unsigned char*>(bytes.data()),
                                    bytes.size());
}

/// The record format's masked CRC: rotated right by 15 bits plus a constant.
inline std::uint32_t masked_crc(std::string_view bytes) {
  const std::uint32_t c = crc32c(bytes);
  return ((c >> 15) | (c << 17)) + 0xa282ead8u;
}

template <class T>
void put_le(std::string& out, T v) {
  for (std::size_t i = 0; i < sizeof(T); ++i) out.push_back(char((v >> (8 * i)) & 0xFF));
}

// Protobuf's wire format: a key (field << 3 | wire type), then the value.
inline void varint(std::string& out, std::uint64_t v) {
  while (v >= 0x80) {
    out.push_back(char(v | 0x80));
    v >>= 7;
  }
  out.push_back(char(v));
}
inline void key(std::string& out, int field, int wire) {
  varint(out, std::uint64_t(field << 3 | wire));
}
inline void bytes_field(std::string& out, int field, std::string_view b) {
  key(out, field, 2);
  varint(out, b.size());
  out.append(b);
}
inline void double_field(std::string& out, int field, double v) {
  key(out, field, 1);
  std::uint64_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  put_le(out, bits);
}
inline void float_field(std::string& out, int field, float v) {
  key(out, field, 5);
  std::uint32_t bits;
  std::memcpy(&bits, &v, sizeof bits);
  put_le(out, bits);
}

/// One record of the file around an encoded Event.
inline std::string record(const std::string& event) {
  std::string header;
  put_le(header, std::uint64_t(event.size()));
  std::string out = header;
  put_le(out, masked_crc(header));
  out += event;
  put_le(out, masked_crc(event));
  return out;
}

inline double now_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace tensorboard_detail

/// Writes `dir`/events.out.tfevents.<time>.<host>.<pid>.hyperx (a new name for each session): at
/// every iteration its losses, belief statistics, rewards, bonuses and phase times (step =
/// iteration), at every evaluation the return and success rate of every episode and the strategy
/// metrics (per iteration, and per frame as the reference's *_per_frame tags). A resumed run starts
/// a new file with a SessionLog START at its step, which tells TensorBoard to drop the old files'
/// later steps (the resumed run writes them again). Appended, and flushed to disk every
/// save_interval iterations, like iterations.jsonl; a non-finite value is left out of its record.
class TensorBoard {
 public:
  explicit TensorBoard(std::filesystem::path dir) : dir_(std::move(dir)) {}
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

  template <class Agent>
  void on_begin(Agent& agent) {
    namespace td = tensorboard_detail;
    every_ = agent.config().run.save_interval;
    files::create_directories(dir_);
    const double t = td::now_seconds();
    std::string name = "events.out.tfevents." + std::to_string(std::int64_t(t));
#ifdef HYPERX_POSIX_FILES
    char host[256] = {};
    if (gethostname(host, sizeof host - 1) == 0 && host[0] != 0) name += std::string(".") + host;
    name += "." + std::to_string(getpid());
#endif
    path_ = dir_ / (name + ".hyperx");
    file_ = files::AppendFile(path_);
    std::string first;
    td::double_field(first, 1, t);
    td::bytes_field(first, 3, "brain.Event:2");
    std::string out = td::record(first);
    if (agent.iteration() > 0) {  // SessionLog{status: START = 1} at the resumed step
      std::string log, start;
      td::key(log, 1, 0);
      td::varint(log, 1);
      td::double_field(start, 1, t);
      td::key(start, 2, 0);
      td::varint(start, std::uint64_t(agent.iteration()));
      td::bytes_field(start, 6, log);
      out += td::record(start);
    }
    file_.append(out);
  }

  template <class Agent>
  void on_iteration(Agent&, const IterationStats& st) {
    Scalars s(st.iteration);
    s("policy_losses/value_loss", st.ppo.value_loss);
    s("policy_losses/action_loss", st.ppo.action_loss);
    s("policy_losses/dist_entropy", st.ppo.entropy);
    s("policy_losses/approx_kl", st.ppo.approx_kl);
    s("policy_losses/clip_fraction", st.ppo.clip_fraction);
    s("vae_losses/sum", st.vae.total);
    s("vae_losses/reward_reconstr_err", st.vae.reward);
    s("vae_losses/state_reconstr_err", st.vae.state);
    s("vae_losses/task_reconstr_err", st.vae.task);
    s("vae_losses/kl", st.vae.kl);
    s("encoder/latent_mean", st.belief_mean);
    s("encoder/latent_logvar", st.belief_logvar);
    s("environment/rew_avg", st.reward_raw);
    s("environment/rew_normalised_avg", st.reward_normalised);
    s("rnd/loss", st.rnd_loss);
    s("bonus/total", st.bonus);
    for (const auto& [name, value] : st.bonus_parts) s("bonus/" + name, value);
    s("time/rollout", st.times.rollout);
    s("time/bonus", st.times.bonus);
    s("time/ppo", st.times.ppo);
    s("time/vae", st.times.vae);
    s("time/rnd", st.times.rnd);
    s("frames", st.frames);
    file_.append(s.record());
    if (st.iteration % every_ == 0) file_.sync();
  }

  template <class Agent>
  void on_evaluation(Agent&, const EvalReport& r) {
    for (const char* per : {"iter", "frame"}) {
      Scalars s(std::string(per) == "iter" ? r.iteration : Index(r.frames));
      const std::string tail = std::string("_avg_per_") + per;
      for (Index k = 0; k < r.episodes(); ++k) {
        const std::string ep = "/episode_" + std::to_string(k + 1);
        const Summary sum = r.episode_return(k);
        s("return" + tail + ep, sum.mean);
        s("return_ci95_per_" + std::string(per) + ep, sum.ci95);
        if (r.has_success()) s("success" + tail + ep, r.success_rate(k));
      }
      s("return" + tail + "/meta_episode", r.meta_return().mean);
      for (const auto& [name, value] : r.strategy)
        s("strategy_per_" + std::string(per) + "/" + name, value);
      file_.append(s.record());
    }
  }

 private:
  /// The scalars of one step, as one Event.
  class Scalars {
   public:
    explicit Scalars(Index step) : step_(step) {}
    void operator()(const std::string& tag, double v) {
      if (!std::isfinite(v)) return;
      namespace td = tensorboard_detail;
      std::string value;
      td::bytes_field(value, 1, tag);
      td::float_field(value, 2, float(v));
      td::bytes_field(summary_, 1, value);
    }
    [[nodiscard]] std::string record() const {
      namespace td = tensorboard_detail;
      std::string event;
      td::double_field(event, 1, td::now_seconds());
      td::key(event, 2, 0);
      td::varint(event, std::uint64_t(step_));
      td::bytes_field(event, 5, summary_);
      return td::record(event);
    }

   private:
    Index step_;
    std::string summary_;
  };

  std::filesystem::path dir_, path_;
  Index every_ = 1;
  files::AppendFile file_;
};

}  // namespace hyperx::train

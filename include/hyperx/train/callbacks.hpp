// The callbacks shipped with the library: a progress line, metrics as CSV (one row per
// evaluation) and JSON lines (one object per iteration), periodic checkpoints, and a budget.
#pragma once

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "hyperx/bonus/compose.hpp"
#include "hyperx/core/files.hpp"
#include "hyperx/train/checkpoint.hpp"
#include "hyperx/train/report.hpp"

#if defined(__unix__) || defined(__APPLE__)
#include <unistd.h>
#endif

namespace hyperx::train {

/// Counts for people: 950, 12.5k, 2.00M.
inline std::string compact_count(double v) {
  char buf[32];
  if (std::abs(v) >= 1e6)
    std::snprintf(buf, sizeof buf, "%.2fM", v / 1e6);
  else if (std::abs(v) >= 1e4)
    std::snprintf(buf, sizeof buf, "%.1fk", v / 1e3);
  else
    std::snprintf(buf, sizeof buf, "%.0f", v);
  return buf;
}

/// Durations for people: 12.3s, 4m05s, 2h10m ("?" if unknown).
inline std::string compact_duration(double s) {
  char buf[32];
  if (!std::isfinite(s) || s < 0) return "?";
  const long t = std::lround(s);
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t / 60) % 60);
  else if (t >= 60)
    std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%.1fs", s);
  return buf;
}

namespace callbacks_detail {

inline std::string number(double v) {
  if (std::isnan(v)) return "";
  std::ostringstream s;
  s.precision(9);
  s << v;
  return s.str();
}

/// The iteration a log line starts with (its first number), or -1 if it has none.
inline Index line_iteration(std::string_view line) {
  std::size_t i = 0;
  while (i < line.size() && !std::isdigit(static_cast<unsigned char>(line[i]))) ++i;
  if (i == line.size() || i > 16) return -1;
  Index it = 0;
  for (int digits = 0; i < line.size() && std::isdigit(static_cast<unsigned char>(line[i])); ++i)
    if (++digits > 18)
      return -1;  // no iteration count of a run
    else
      it = it * 10 + (line[i] - '0');
  return it;
}

/// A resumed run's log cut back to its checkpoint: the header (when `header` is the first
/// line's start) and the complete rows of iterations up to `iteration`, rewritten atomically.
/// Returns whether the header is there.
inline bool trim_log(const std::filesystem::path& path, Index iteration, std::string_view header) {
  bool has_header = false;
  files::filter_lines(path, [&](std::string_view line, std::size_t index) {
    if (!header.empty() && line.starts_with(header)) {  // kept as the first line only
      if (index == 0) has_header = true;
      return index == 0;
    }
    const Index it = line_iteration(line);
    return it >= 0 && it <= iteration;
  });
  return has_header;
}

/// Whether a new run may replace a log that holds rows already.
enum class Existing { refuse, replace };

/// Opens a run's log: a resumed run (iteration > 0) keeps what its checkpoint covers; a new one
/// starts it empty, and refuses (hyperx::Error) to replace another run's rows unless asked to.
inline files::AppendFile open_log(const std::filesystem::path& path, Index iteration,
                                  std::string_view header, Existing existing,
                                  bool* has_header = nullptr) {
  files::create_directories(path.parent_path());
  bool kept = false;
  if (iteration > 0) {
    kept = trim_log(path, iteration, header);
  } else if (std::filesystem::exists(path) && std::filesystem::file_size(path) > 0) {
    detail::require(existing == Existing::replace, "'", path.string(),
                    "' holds another run's log; a new run does not overwrite it (remove it, "
                    "choose another folder, or construct the log with Existing::replace)");
    files::write_atomically(path, "");
  }
  if (has_header) *has_header = kept;
  return files::AppendFile(path);
}

}  // namespace callbacks_detail

/// One metrics row per evaluation into `<dir>/metrics.csv`: iteration, frames, wall time,
/// return (mean and 95% CI) and success per episode, the strategy metrics
/// (train/strategy.hpp), the meta-episode return, and the last
/// iteration's training reward, bonus parts and losses. A resumed run first drops the rows
/// after its checkpoint, so the file is what an uninterrupted run writes.
class CsvLog {
 public:
  using Existing = callbacks_detail::Existing;
  /// A new run refuses to overwrite an existing metrics.csv with rows unless `existing` is
  /// Existing::replace; a resumed one keeps the rows its checkpoint covers.
  explicit CsvLog(std::filesystem::path dir, Existing existing = Existing::refuse)
      : dir_(std::move(dir)), existing_(existing) {}

  [[nodiscard]] std::filesystem::path path() const { return dir_ / "metrics.csv"; }

  template <class Agent>
  void on_begin(Agent& agent) {
    parts_ = Agent::bonus_type::part_names();
    every_ = agent.config().run.save_interval;
    // The header comes with the first row (it names the evaluation's columns): a run stopped
    // before its first evaluation has none yet, nor has a file whose header was lost.
    file_ = callbacks_detail::open_log(path(), agent.iteration(), "iteration,", existing_,
                                       &header_written_);
  }

  template <class Agent>
  void on_evaluation(Agent&, const EvalReport& report) {
    pending_ = report;
    has_pending_ = true;
  }

  template <class Agent>
  void on_iteration(Agent& agent, const IterationStats& st) {
    if (!has_pending_) return;
    has_pending_ = false;
    const EvalReport& r = pending_;
    using callbacks_detail::number;
    std::ostringstream out;
    if (!header_written_) {
      out << "iteration,frames,wall_time";
      for (Index k = 0; k < r.episodes(); ++k)
        out << ",return_ep" << k + 1 << ",return_ci95_ep" << k + 1;
      if (r.has_success())
        for (Index k = 0; k < r.episodes(); ++k) out << ",success_ep" << k + 1;
      for (const auto& [name, value] : r.strategy) out << ',' << name;
      out << ",meta_return,train_reward,bonus_total";
      for (const auto& n : parts_) out << ",bonus_" << n;
      out << ",ppo_value_loss,ppo_action_loss,ppo_entropy,ppo_approx_kl,ppo_clip_fraction"
             ",vae_loss,vae_reward,vae_state,vae_task,vae_kl,rnd_loss\n";
      // Rows kept without their header (lost by an older version) go below it.
      const std::string rows = files::read_all(path());
      if (!rows.empty()) {
        files::write_atomically(path(), out.str() + rows);
        file_ = files::AppendFile(path());
        out.str("");
      }
      header_written_ = true;
    }
    out << st.iteration << ',' << number(st.frames) << ',' << number(agent.elapsed());
    for (Index k = 0; k < r.episodes(); ++k) {
      const Summary s = r.episode_return(k);
      out << ',' << number(s.mean) << ',' << number(s.ci95);
    }
    if (r.has_success())
      for (Index k = 0; k < r.episodes(); ++k) out << ',' << number(r.success_rate(k));
    for (const auto& [name, value] : r.strategy) out << ',' << number(value);
    out << ',' << number(r.meta_return().mean) << ',' << number(st.reward_raw) << ','
        << number(st.bonus);
    for (const auto& n : parts_) {
      double v = std::nan("");
      for (const auto& [name, value] : st.bonus_parts)
        if (name == n) v = value;
      out << ',' << number(v);
    }
    const auto& p = st.ppo;
    const auto& v = st.vae;
    out << ',' << number(p.value_loss) << ',' << number(p.action_loss) << ',' << number(p.entropy)
        << ',' << number(p.approx_kl) << ',' << number(p.clip_fraction) << ',' << number(v.total)
        << ',' << number(v.reward) << ',' << number(v.state) << ',' << number(v.task) << ','
        << number(v.kl) << ',' << number(st.rnd_loss) << '\n';
    file_.append(out.str());
    if (st.iteration % every_ == 0) file_.sync();  // on disk before the checkpoint
  }

 private:
  std::filesystem::path dir_;
  std::vector<std::string> parts_;
  EvalReport pending_;
  bool has_pending_ = false, header_written_ = false;
  Index every_ = 1;
  Existing existing_;
  files::AppendFile file_;
};

/// One JSON object per iteration into `<dir>/iterations.jsonl` (losses, bonus parts, phase
/// timings); truncated to the checkpoint on resume, and never overwriting another run's, like
/// CsvLog.
class JsonLines {
 public:
  using Existing = callbacks_detail::Existing;
  explicit JsonLines(std::filesystem::path dir, Existing existing = Existing::refuse)
      : dir_(std::move(dir)), existing_(existing) {}
  [[nodiscard]] std::filesystem::path path() const { return dir_ / "iterations.jsonl"; }

  template <class Agent>
  void on_begin(Agent& agent) {
    every_ = agent.config().run.save_interval;
    file_ = callbacks_detail::open_log(path(), agent.iteration(), "", existing_);
  }

  template <class Agent>
  void on_iteration(Agent&, const IterationStats& st) {
    using callbacks_detail::number;
    const auto num = [](double v) { return std::isfinite(v) ? number(v) : std::string("null"); };
    std::ostringstream out;
    out << "{\"iteration\": " << st.iteration << ", \"frames\": " << num(st.frames)
        << ", \"updated\": " << (st.updated ? "true" : "false")
        << ", \"train_reward\": " << num(st.reward_raw)
        << ", \"train_reward_normalised\": " << num(st.reward_normalised)
        << ", \"belief_mean\": " << num(st.belief_mean)
        << ", \"belief_logvar\": " << num(st.belief_logvar) << ", \"bonus\": " << num(st.bonus);
    for (const auto& [name, value] : st.bonus_parts)
      out << ", \"bonus_" << name << "\": " << num(value);
    out << ", \"ppo_value_loss\": " << num(st.ppo.value_loss)
        << ", \"ppo_action_loss\": " << num(st.ppo.action_loss)
        << ", \"ppo_entropy\": " << num(st.ppo.entropy) << ", \"vae_loss\": " << num(st.vae.total)
        << ", \"vae_reward\": " << num(st.vae.reward) << ", \"vae_state\": " << num(st.vae.state)
        << ", \"vae_kl\": " << num(st.vae.kl) << ", \"rnd_loss\": " << num(st.rnd_loss)
        << ", \"seconds\": {\"rollout\": " << num(st.times.rollout)
        << ", \"bonus\": " << num(st.times.bonus) << ", \"ppo\": " << num(st.times.ppo)
        << ", \"vae\": " << num(st.times.vae) << ", \"rnd\": " << num(st.times.rnd) << "}}\n";
    file_.append(out.str());
    if (st.iteration % every_ == 0) file_.sync();
  }

 private:
  std::filesystem::path dir_;
  Index every_ = 1;
  Existing existing_;
  files::AppendFile file_;
};

/// Saves a checkpoint to `dir` every `every` iterations (0: the config's save_interval), at
/// least every `max_seconds` of wall time (0: never by time; a kill then loses at most that
/// much), and at the end. Runs of several processes save by iteration only: every process must
/// checkpoint the same iteration. `dir`/agent.bin is always the newest (what a resume loads);
/// keep(k) also keeps the last k of them, each in `dir`/iteration_<n>/, and the one of the best
/// evaluation so far (the highest mean meta-episode return) in `dir`/best/ with its figures in
/// best/evaluation.txt. Every kept folder is a checkpoint folder: load_run and load_checkpoint
/// take it. The best is kept by the process that evaluates (rank 0).
class PeriodicCheckpoint {
 public:
  explicit PeriodicCheckpoint(std::filesystem::path dir, Index every = 0, double max_seconds = 600)
      : dir_(std::move(dir)), every_(every), max_seconds_(max_seconds) {}

  /// Keeps the last `k` checkpoints and the best one besides the newest (0: the newest only).
  PeriodicCheckpoint& keep(Index k) {
    detail::require(k >= 0 && k <= 1'000'000, "PeriodicCheckpoint::keep: expected a count in ",
                    "[0, 1e6], got ", k);
    keep_ = k;
    return *this;
  }
  [[nodiscard]] Index kept() const { return keep_; }

  template <class Agent>
  void on_begin(Agent&) {
    last_ = std::chrono::steady_clock::now();
    // A resumed run keeps its best: only a better evaluation replaces it.
    best_ = -INFINITY;
    std::ifstream in(dir_ / "best" / "evaluation.txt");
    std::string key;
    double value = 0;
    while (in >> key >> value)
      if (key == "meta_return" && std::isfinite(value)) best_ = value;
  }
  template <class Agent>
  void on_evaluation(Agent& agent, const EvalReport& report) {
    if (keep_ == 0) return;
    const double r = report.meta_return().mean;
    if (!(r > best_)) return;
    best_ = r;
    save_checkpoint(agent, dir_ / "best");
    std::ostringstream figures;
    figures.precision(17);
    figures << "iteration " << agent.iteration() << "\nframes " << agent.frames()
            << "\nmeta_return " << r << "\n";
    files::write_atomically(dir_ / "best" / "evaluation.txt", figures.str());
  }
  template <class Agent>
  void on_iteration(Agent& agent, const IterationStats& st) {
    const Index every = every_ > 0 ? every_ : agent.config().run.save_interval;
    const auto now = std::chrono::steady_clock::now();
    const bool late = max_seconds_ > 0 && agent.processes() == 1 &&
                      std::chrono::duration<double>(now - last_).count() >= max_seconds_;
    if (st.iteration % every == 0 || late) save(agent);
  }
  template <class Agent>
  void on_end(Agent& agent) {
    save(agent);
  }

 private:
  template <class Agent>
  void save(Agent& agent) {
    save_checkpoint(agent, dir_);
    last_ = std::chrono::steady_clock::now();
    if (keep_ == 0) return;
    // A copy of the newest under its iteration, then the oldest beyond keep_ go.
    namespace fs = std::filesystem;
    const fs::path kept = dir_ / ("iteration_" + std::to_string(agent.iteration()));
    files::create_directories(kept);
    files::copy_atomically(checkpoint_file(dir_), checkpoint_file(kept));
    std::vector<std::pair<Index, fs::path>> all;
    for (const auto& e : fs::directory_iterator(dir_)) {
      const std::string name = e.path().filename().string();
      if (!e.is_directory() || name.rfind("iteration_", 0) != 0) continue;
      Index n = -1;
      const auto [end, ec] = std::from_chars(name.data() + 10, name.data() + name.size(), n);
      if (ec == std::errc{} && end == name.data() + name.size()) all.emplace_back(n, e.path());
    }
    std::sort(all.begin(), all.end());
    for (std::size_t i = 0; i + std::size_t(keep_) < all.size(); ++i) fs::remove_all(all[i].second);
  }

  std::filesystem::path dir_;
  Index every_;
  double max_seconds_;
  Index keep_ = 0;
  double best_ = -INFINITY;
  std::chrono::steady_clock::time_point last_{};
};

/// Stops training after `max_frames` frames or `max_seconds` of wall time (either may be 0 for
/// no limit), counted from the start of this train() call.
class Budget {
 public:
  explicit Budget(double max_frames = 0, double max_seconds = 0)
      : max_frames_(max_frames), max_seconds_(max_seconds) {}

  template <class Agent>
  void on_begin(Agent& agent) {
    start_ = std::chrono::steady_clock::now();
    start_frames_ = agent.frames();
  }
  template <class Agent>
  bool on_iteration(Agent& agent, const IterationStats&) {
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    return (max_frames_ > 0 && agent.frames() - start_frames_ >= max_frames_) ||
           (max_seconds_ > 0 && s >= max_seconds_);
  }

 private:
  double max_frames_, max_seconds_;
  std::chrono::steady_clock::time_point start_{};
  double start_frames_ = 0;
};

/// One progress line (frames, frames/s, iteration, last evaluation return per episode, losses,
/// ETA), redrawn in place on a terminal; on a pipe or file, one plain line per evaluation.
class Progress {
 public:
  explicit Progress(std::FILE* out = stdout, double redraw_seconds = 0.5)
      : out_(out), redraw_(redraw_seconds) {
#if defined(__unix__) || defined(__APPLE__)
    tty_ = ::isatty(::fileno(out_)) != 0;
#endif
  }

  template <class Agent>
  void on_begin(Agent& agent) {
    start_ = last_ = std::chrono::steady_clock::now();
    start_frames_ = agent.frames();
  }
  template <class Agent>
  void on_evaluation(Agent&, const EvalReport& r) {
    eval_.clear();
    for (Index k = 0; k < r.episodes(); ++k) {
      char buf[32];
      std::snprintf(buf, sizeof buf, "%s%.2f", k ? " " : "", r.episode_return(k).mean);
      eval_ += buf;
    }
    evaluated_ = true;
  }
  template <class Agent>
  void on_iteration(Agent& agent, const IterationStats& st) {
    const auto now = std::chrono::steady_clock::now();
    const bool due =
        tty_ ? std::chrono::duration<double>(now - last_).count() >= redraw_ : evaluated_;
    evaluated_ = false;
    if (!due && !agent.done()) return;
    last_ = now;
    std::fputs(tty_ ? "\r\033[K" : "", out_);
    std::fputs(line(agent, st, now).c_str(), out_);
    if (!tty_) std::fputc('\n', out_);
    std::fflush(out_);
  }
  template <class Agent>
  void on_end(Agent&) {
    if (tty_) std::fputc('\n', out_);
    std::fflush(out_);
  }

 private:
  template <class Agent>
  std::string line(Agent& agent, const IterationStats& st,
                   std::chrono::steady_clock::time_point now) const {
    const double secs = std::chrono::duration<double>(now - start_).count();
    const double fps = secs > 0 ? (agent.frames() - start_frames_) / secs : 0;
    const double left = agent.config().run.num_frames - agent.frames();
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "frames %s/%s | %s fps | it %ld | eval return %s | ppo %.3g vae %.3g | ETA %s",
                  compact_count(agent.frames()).c_str(),
                  compact_count(agent.config().run.num_frames).c_str(), compact_count(fps).c_str(),
                  long(st.iteration), eval_.empty() ? "-" : eval_.c_str(), st.ppo.loss,
                  st.vae.total, compact_duration(fps > 0 ? left / fps : -1).c_str());
    return buf;
  }

  std::FILE* out_;
  double redraw_;
  bool tty_ = false, evaluated_ = false;
  std::chrono::steady_clock::time_point start_{}, last_{};
  double start_frames_ = 0;
  std::string eval_;
};

}  // namespace hyperx::train

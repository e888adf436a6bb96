// The VAE's trajectory buffer: finished meta-episodes (a ring), plus each environment's
// running, unfinished one.
#pragma once

#include <algorithm>
#include <numeric>
#include <vector>

#include "hyperx/core/rng.hpp"
#include "hyperx/vae/trajectory_batch.hpp"

namespace hyperx::vae {

/// Holds up to `capacity` finished meta-episodes of at most `horizon` transitions, zero-padded,
/// with their lengths, tasks and task ids; the oldest are overwritten first. Storage grows with
/// use (doubling) up to `capacity`, so a large capacity costs memory only once it is filled
/// (the AntGoal preset's 10^4 meta-episodes of 1200 steps are 11 GB when full). `insert` appends
/// one step of all N environments to their running trajectories and moves each one that finished
/// (done) into the ring.
template <class Scalar>
class TrajectoryBuffer {
 public:
  TrajectoryBuffer(Index capacity, Index num_envs, Index horizon, Index state_dim, Index action_dim,
                   Index task_dim)
      : capacity_(capacity),
        n_(num_envs),
        horizon_(horizon),
        state_dim_(state_dim),
        action_dim_(action_dim),
        task_dim_(task_dim) {
    detail::require_positive("TrajectoryBuffer: capacity", capacity);
    detail::require_positive("TrajectoryBuffer: num_envs", num_envs);
    detail::require_positive("TrajectoryBuffer: horizon", horizon);
    detail::require_positive("TrajectoryBuffer: state_dim", state_dim);
    detail::require_positive("TrajectoryBuffer: action_dim", action_dim);
    detail::require(task_dim >= 0, "TrajectoryBuffer: task_dim must be >= 0, got ", task_dim);
    allocate(store_, std::min<Index>(capacity, initial_slots));
    allocate(running_, num_envs);
    lengths_.assign(std::size_t(capacity), 0);
    running_len_.assign(std::size_t(num_envs), 0);
  }

  [[nodiscard]] Index size() const { return size_; }
  [[nodiscard]] Index capacity() const { return capacity_; }
  [[nodiscard]] Index horizon() const { return horizon_; }
  [[nodiscard]] Index num_envs() const { return n_; }
  [[nodiscard]] const std::vector<Index>& running_lengths() const { return running_len_; }

  /// Appends transition (s, a, r', s') of every environment (one column each); `done` marks the
  /// environments whose meta-episode ended with this step, `tasks`/`task_ids` the task each
  /// step was taken in (task_ids may be empty).
  void insert(const MatrixRef<Scalar>& prev_obs, const MatrixRef<Scalar>& actions,
              const MatrixRef<Scalar>& rewards, const MatrixRef<Scalar>& next_obs,
              const Eigen::Ref<const RowVector<double>>& done, const MatrixRef<Scalar>& tasks,
              const std::vector<Index>& task_ids = {}) {
    detail::require_shape("TrajectoryBuffer::insert: prev_obs", prev_obs, state_dim_, n_);
    detail::require_shape("TrajectoryBuffer::insert: next_obs", next_obs, state_dim_, n_);
    detail::require_shape("TrajectoryBuffer::insert: actions", actions, action_dim_, n_);
    detail::require_shape("TrajectoryBuffer::insert: rewards", rewards, 1, n_);
    detail::require_shape("TrajectoryBuffer::insert: tasks", tasks, task_dim_, n_);
    detail::require(done.size() == n_, "TrajectoryBuffer::insert: expected ", n_,
                    " done flags, got ", done.size());
    detail::require(task_ids.empty() || Index(task_ids.size()) == n_,
                    "TrajectoryBuffer::insert: expected ", n_, " task ids or none, got ",
                    task_ids.size());
    for (Index i = 0; i < n_; ++i)
      detail::require(running_len_[std::size_t(i)] < horizon_,
                      "TrajectoryBuffer::insert: the trajectory of environment ", i,
                      " is longer than the horizon ", horizon_, " (missing done?)");
    for (Index i = 0; i < n_; ++i) {
      Index& len = running_len_[std::size_t(i)];
      const Index c = i * horizon_ + len;
      running_.prev_obs.col(c) = prev_obs.col(i);
      running_.actions.col(c) = actions.col(i);
      running_.rewards(0, c) = rewards(0, i);
      running_.next_obs.col(c) = next_obs.col(i);
      running_.tasks.col(i) = tasks.col(i);
      running_.ids[std::size_t(i)] = task_ids.empty() ? 0 : task_ids[std::size_t(i)];
      ++len;
      if (done(i) != 0) finish(i);
    }
  }

  /// `count` distinct finished trajectories drawn uniformly (all of them if fewer are stored),
  /// as a time-major batch of `horizon` steps.
  [[nodiscard]] TrajectoryBatch<Scalar> sample(Index count, Rng& rng) const {
    TrajectoryBatch<Scalar> out;
    sample(count, rng, out);
    return out;
  }
  /// The same into `out`, reusing its storage.
  void sample(Index count, Rng& rng, TrajectoryBatch<Scalar>& out) const {
    detail::require(size_ > 0,
                    "TrajectoryBuffer::sample: the buffer holds no finished trajectory yet");
    detail::require_positive("TrajectoryBuffer::sample: count", count);
    const Index n = std::min(count, size_);
    // Partial Fisher-Yates over the stored slots: n distinct indices.
    std::vector<Index>& slots = out.slots;
    // Room for every slot the ring can hold, once: resizing to the growing size_ would
    // reallocate on every call while the ring fills (a vector grows to exactly what resize asks).
    slots.reserve(static_cast<std::size_t>(capacity_));
    slots.resize(static_cast<std::size_t>(size_));
    std::iota(slots.begin(), slots.end(), Index(0));
    for (Index k = 0; k < n; ++k)
      std::swap(slots[std::size_t(k)],
                slots[std::size_t(k + Index(rng.below(std::uint64_t(size_ - k))))]);
    slots.resize(std::size_t(n));
    gather(store_, lengths_, out);
  }

  /// The running trajectories of all environments (lengths = steps since their meta-episode
  /// began), for re-encoding with the current encoder.
  [[nodiscard]] TrajectoryBatch<Scalar> running() const {
    TrajectoryBatch<Scalar> out;
    running(out);
    return out;
  }
  /// The same into `out`, reusing its storage.
  void running(TrajectoryBatch<Scalar>& out) const {
    out.slots.resize(static_cast<std::size_t>(n_));
    std::iota(out.slots.begin(), out.slots.end(), Index(0));
    gather(running_, running_len_, out);
  }

  /// Saves or restores the ring of finished trajectories, the running ones and every length and
  /// position; the sizes are the constructor's and are checked (see core/archive.hpp).
  template <class Archive>
  void serialize(Archive& ar) {
    // The ring's storage takes the checkpoint's size (it grows with use); checked below.
    if constexpr (!Archive::saving) store_ = Storage{};
    ar("store", store_);
    ar("running", running_);
    ar("lengths", lengths_);
    ar("running_lengths", running_len_);
    ar("size", size_);
    ar("next", next_);
    if constexpr (!Archive::saving) {
      const Index slots = store_.tasks.cols();
      bool ok = Index(lengths_.size()) == capacity_ && slots <= capacity_ &&
                Index(store_.ids.size()) == slots && store_.tasks.rows() == task_dim_ &&
                store_.prev_obs.rows() == state_dim_ && store_.next_obs.rows() == state_dim_ &&
                store_.actions.rows() == action_dim_ && store_.rewards.rows() == 1 &&
                store_.prev_obs.cols() == slots * horizon_ &&
                store_.next_obs.cols() == slots * horizon_ &&
                store_.actions.cols() == slots * horizon_ &&
                store_.rewards.cols() == slots * horizon_ && size_ <= slots && next_ <= slots &&
                Index(running_len_.size()) == n_ && Index(running_.ids.size()) == n_ &&
                size_ >= 0 && size_ <= capacity_ && next_ >= 0 && next_ < capacity_;
      for (const auto* lengths : {&lengths_, &running_len_})
        for (Index len : *lengths) ok = ok && len >= 0 && len <= horizon_;
      detail::require(ok, "TrajectoryBuffer: the checkpoint does not fit a buffer of capacity ",
                      capacity_, " for ", n_, " environments and horizon ", horizon_);
    }
  }

 private:
  struct Storage {
    Matrix<Scalar> prev_obs, actions, rewards, next_obs,
        tasks;  // trajectory i at columns [i H, (i+1) H)
    std::vector<Index> ids;

    template <class Archive>
    void serialize(Archive& ar) {
      ar("prev_obs", prev_obs);
      ar("actions", actions);
      ar("rewards", rewards);
      ar("next_obs", next_obs);
      ar("tasks", tasks);
      ar("ids", ids);
    }
  };

  static constexpr Index initial_slots = 64;

  /// Doubles the ring's storage (at most to capacity) when the next slot is not there yet.
  void grow() {
    const Index slots = std::min(capacity_, std::max<Index>(2 * store_.tasks.cols(), next_ + 1));
    Storage bigger;
    allocate(bigger, slots);
    const Index cols = store_.tasks.cols() * horizon_;
    bigger.prev_obs.leftCols(cols) = store_.prev_obs;
    bigger.next_obs.leftCols(cols) = store_.next_obs;
    bigger.actions.leftCols(cols) = store_.actions;
    bigger.rewards.leftCols(cols) = store_.rewards;
    bigger.tasks.leftCols(store_.tasks.cols()) = store_.tasks;
    std::copy(store_.ids.begin(), store_.ids.end(), bigger.ids.begin());
    store_ = std::move(bigger);
  }

  void allocate(Storage& s, Index count) {
    s.prev_obs = Matrix<Scalar>::Zero(state_dim_, count * horizon_);
    s.next_obs = Matrix<Scalar>::Zero(state_dim_, count * horizon_);
    s.actions = Matrix<Scalar>::Zero(action_dim_, count * horizon_);
    s.rewards = Matrix<Scalar>::Zero(1, count * horizon_);
    s.tasks = Matrix<Scalar>::Zero(task_dim_, count);
    s.ids.assign(std::size_t(count), 0);
  }

  /// Moves environment i's running trajectory into the ring and clears it.
  void finish(Index i) {
    const Index src = i * horizon_, dst = next_ * horizon_;
    const Index len = running_len_[std::size_t(i)];
    if (next_ >= store_.tasks.cols()) grow();
    store_.prev_obs.middleCols(dst, horizon_) = running_.prev_obs.middleCols(src, horizon_);
    store_.actions.middleCols(dst, horizon_) = running_.actions.middleCols(src, horizon_);
    store_.rewards.middleCols(dst, horizon_) = running_.rewards.middleCols(src, horizon_);
    store_.next_obs.middleCols(dst, horizon_) = running_.next_obs.middleCols(src, horizon_);
    store_.tasks.col(next_) = running_.tasks.col(i);
    store_.ids[std::size_t(next_)] = running_.ids[std::size_t(i)];
    lengths_[std::size_t(next_)] = len;
    running_.prev_obs.middleCols(src, horizon_).setZero();
    running_.actions.middleCols(src, horizon_).setZero();
    running_.rewards.middleCols(src, horizon_).setZero();
    running_.next_obs.middleCols(src, horizon_).setZero();
    running_len_[std::size_t(i)] = 0;
    next_ = (next_ + 1) % capacity_;
    size_ = std::min(size_ + 1, capacity_);
  }

  /// The trajectories at out.slots of `s` into `out` (time-major).
  void gather(const Storage& s, const std::vector<Index>& lengths,
              TrajectoryBatch<Scalar>& out) const {
    const Index B = Index(out.slots.size()), T = horizon_;
    out.prev_obs.resize(state_dim_, T * B);
    out.next_obs.resize(state_dim_, T * B);
    out.actions.resize(action_dim_, T * B);
    out.rewards.resize(1, T * B);
    out.tasks.resize(task_dim_, B);
    out.lengths.clear();
    out.task_ids.clear();
    for (Index b = 0; b < B; ++b) {
      const Index slot = out.slots[std::size_t(b)];
      out.lengths.push_back(lengths[std::size_t(slot)]);
      out.task_ids.push_back(s.ids[std::size_t(slot)]);
      out.tasks.col(b) = s.tasks.col(slot);
      for (Index t = 0; t < T; ++t) {
        const Index from = slot * T + t, to = t * B + b;
        out.prev_obs.col(to) = s.prev_obs.col(from);
        out.next_obs.col(to) = s.next_obs.col(from);
        out.actions.col(to) = s.actions.col(from);
        out.rewards(0, to) = s.rewards(0, from);
      }
    }
  }

  Index capacity_, n_, horizon_, state_dim_, action_dim_, task_dim_;
  Storage store_, running_;
  std::vector<Index> lengths_, running_len_;
  Index size_ = 0, next_ = 0;
};

}  // namespace hyperx::vae

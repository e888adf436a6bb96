// The processes of a data-parallel run, as the training code sees them: a rank, a count, and
// the few collective operations data-parallel training needs. The library itself knows no
// message-passing system; hyperx/mpi/communicator.hpp implements this with MPI.
#pragma once

#include <cstdint>
#include <span>
#include <string>

namespace hyperx {

/// K processes training one agent on different data. Every process must make the same
/// collective calls in the same order (they all run the same iterations). The default object
/// is one process alone: every operation leaves its argument as it is.
///
/// The operations are deterministic and give the same bits on every process: `average` adds
/// the K contributions in rank order on every process (never in an order that depends on the
/// message-passing library's choice of algorithm), so K processes with the same seeds repeat
/// a run bit for bit, and their parameters stay identical.
class Communicator {
 public:
  virtual ~Communicator() = default;

  /// This process's number in [0, size()).
  [[nodiscard]] virtual int rank() const { return 0; }
  /// The number of processes K.
  [[nodiscard]] virtual int size() const { return 1; }

  /// x <- (x_0 + x_1 + ... + x_{K-1}) / K, the same on every process (gradients).
  virtual void average(std::span<float> x) { (void)x; }
  virtual void average(std::span<double> x) { (void)x; }
  /// x <- max over processes, element-wise.
  virtual void max(std::span<double> x) { (void)x; }
  /// out[k * n + i] <- x_k[i] for every process k (n = x.size(); out holds K n values).
  virtual void gather(std::span<const double> x, std::span<double> out) {
    for (std::size_t i = 0; i < x.size(); ++i) out[i] = x[i];
  }
  /// Throws hyperx::Error unless every process passed the same value; `what` names it.
  virtual void check_same(std::uint64_t value, const std::string& what) {
    (void)value;
    (void)what;
  }

  /// Bytes this process has sent and received in collective operations so far.
  [[nodiscard]] virtual std::uint64_t bytes_moved() const { return 0; }
  /// Seconds this process has spent in collective operations so far.
  [[nodiscard]] virtual double seconds_spent() const { return 0; }
};

/// Rank 0 of a data-parallel run's K processes, alone: what evaluates or acts with that rank's
/// checkpoint (the agent has the layout of one of K processes; every collective leaves its
/// argument as it is, so it must not train: that needs all K processes).
class LoneRank final : public Communicator {
 public:
  explicit LoneRank(int processes) : processes_(processes) {}
  [[nodiscard]] int size() const override { return processes_; }

 private:
  int processes_;
};

}  // namespace hyperx

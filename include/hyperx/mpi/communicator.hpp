// hyperx::Communicator over MPI (OpenMPI from Debian: libopenmpi-dev). Only programs that run
// across processes include this header and link MPI; the library's other headers never do.
#pragma once

#include <mpi.h>

#include <chrono>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "hyperx/core/communicator.hpp"
#include "hyperx/core/error.hpp"

namespace hyperx::mpi {

/// MPI_Init_thread / MPI_Finalize for the lifetime of the object (one per process, in main).
/// Only the thread that made it calls MPI (MPI_THREAD_FUNNELED): the agent's thread pool
/// never does.
class Session {
 public:
  Session(int& argc, char**& argv) {
    int provided = 0;
    check(MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided), "MPI_Init_thread");
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
  }
  ~Session() { MPI_Finalize(); }
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;

  /// Ends every process of the job with `code` (after an error on one of them: the others
  /// would wait forever in their next collective call).
  [[noreturn]] static void abort(int code) {
    MPI_Abort(MPI_COMM_WORLD, code);
    std::abort();
  }

  static void check(int code, const char* what) {
    if (code == MPI_SUCCESS) return;
    char text[MPI_MAX_ERROR_STRING];
    int length = 0;
    MPI_Error_string(code, text, &length);
    throw Error(detail::concat("MPI: ", what, " failed: ", std::string(text, std::size_t(length))));
  }
};

/// The processes of MPI_COMM_WORLD. `average` gathers every process's vector (MPI_Allgather)
/// and adds them in rank order on each process, so the result has the same bits everywhere and
/// in every run with the same K, whatever reduction algorithm the MPI library would pick. It
/// moves (K - 1) n values per process, where a ring all-reduce moves 2 (K - 1) n / K: the price
/// of exact reproducibility, small for the few processes of one or two machines.
class MpiCommunicator final : public Communicator {
 public:
  explicit MpiCommunicator(MPI_Comm comm = MPI_COMM_WORLD) : comm_(comm) {
    Session::check(MPI_Comm_rank(comm_, &rank_), "MPI_Comm_rank");
    Session::check(MPI_Comm_size(comm_, &size_), "MPI_Comm_size");
  }

  [[nodiscard]] int rank() const override { return rank_; }
  [[nodiscard]] int size() const override { return size_; }

  void average(std::span<float> x) override { average_in_rank_order(x, MPI_FLOAT, floats_); }
  void average(std::span<double> x) override { average_in_rank_order(x, MPI_DOUBLE, doubles_); }

  void max(std::span<double> x) override {
    if (size_ == 1 || x.empty()) return;
    const Timer t(*this, 2 * x.size_bytes() * std::uint64_t(size_ - 1));
    Session::check(MPI_Allreduce(MPI_IN_PLACE, x.data(), int(x.size()), MPI_DOUBLE, MPI_MAX, comm_),
                   "MPI_Allreduce (max)");
  }

  void gather(std::span<const double> x, std::span<double> out) override {
    detail::require(out.size() == x.size() * std::size_t(size_), "MpiCommunicator::gather: got ",
                    out.size(), " values of room for ", size_, " x ", x.size());
    const Timer t(*this, x.size_bytes() * std::uint64_t(2 * (size_ - 1)));
    Session::check(MPI_Allgather(x.data(), int(x.size()), MPI_DOUBLE, out.data(), int(x.size()),
                                 MPI_DOUBLE, comm_),
                   "MPI_Allgather");
  }

  void check_same(std::uint64_t value, const std::string& what) override {
    if (size_ == 1) return;
    all_.resize(std::size_t(size_));
    {
      const Timer t(*this, 2 * sizeof value * std::uint64_t(size_ - 1));
      Session::check(MPI_Allgather(&value, 1, MPI_UINT64_T, all_.data(), 1, MPI_UINT64_T, comm_),
                     "MPI_Allgather (check)");
    }
    for (int k = 0; k < size_; ++k)
      detail::require(all_[std::size_t(k)] == all_[0], what, " differ between processes: rank ", k,
                      " has ", all_[std::size_t(k)], ", rank 0 has ", all_[0],
                      " (the processes no longer train the same model)");
  }

  [[nodiscard]] std::uint64_t bytes_moved() const override { return bytes_; }
  [[nodiscard]] double seconds_spent() const override { return seconds_; }

 private:
  /// Counts the bytes and the time of one collective call.
  struct Timer {
    Timer(MpiCommunicator& c, std::uint64_t bytes) : c_(c), t0_(std::chrono::steady_clock::now()) {
      c_.bytes_ += bytes;
    }
    ~Timer() {
      c_.seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    }
    MpiCommunicator& c_;
    std::chrono::steady_clock::time_point t0_;
  };

  template <class T>
  void average_in_rank_order(std::span<T> x, MPI_Datatype type, std::vector<T>& all) {
    if (size_ == 1 || x.empty()) return;
    const std::size_t n = x.size();
    all.resize(n * std::size_t(size_));
    {
      const Timer t(*this, x.size_bytes() * std::uint64_t(2 * (size_ - 1)));
      Session::check(MPI_Allgather(x.data(), int(n), type, all.data(), int(n), type, comm_),
                     "MPI_Allgather (average)");
    }
    const T inv = T(1) / T(size_);
    for (std::size_t i = 0; i < n; ++i) {
      T sum = all[i];
      for (int k = 1; k < size_; ++k) sum += all[std::size_t(k) * n + i];
      x[i] = sum * inv;
    }
  }

  MPI_Comm comm_;
  int rank_ = 0, size_ = 1;
  std::vector<float> floats_;
  std::vector<double> doubles_;
  std::vector<std::uint64_t> all_;
  std::uint64_t bytes_ = 0;
  double seconds_ = 0;
};

}  // namespace hyperx::mpi

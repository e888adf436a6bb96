// A small fixed thread pool for data-parallel loops (stepping expensive environments).
#pragma once

#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <type_traits>
#include <vector>

#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx {

/// `parallel_for(n, f)` runs f(0..n-1) on `threads` threads (the caller is one of them).
/// Work is split statically, index i on thread i % threads, so which thread computes what
/// never depends on timing. The first exception thrown by f is rethrown in the caller.
/// f is called through a reference (no std::function), so a parallel loop allocates nothing.
/// f takes the index, or the index and the thread's number in [0, threads) for per-thread
/// scratch storage (never for anything that enters a result).
class ThreadPool {
 public:
  explicit ThreadPool(unsigned threads = 1) : threads_(threads) {
    detail::require(threads >= 1, "ThreadPool: threads must be >= 1, got ", threads);
    for (unsigned w = 1; w < threads; ++w) workers_.emplace_back([this, w] { work(w); });
  }
  ~ThreadPool() {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    wake_.notify_all();
    for (auto& t : workers_) t.join();
  }
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  [[nodiscard]] unsigned threads() const { return threads_; }

  template <class F>
  void parallel_for(Index n, F&& f) {
    if (threads_ == 1 || n <= 1) {
      for (Index i = 0; i < n; ++i) invoke(f, i, 0);
      return;
    }
    using Fn = std::remove_reference_t<F>;
    {
      std::lock_guard lock(mutex_);
      task_ = const_cast<void*>(static_cast<const void*>(&f));
      call_ = [](void* task, Index i, unsigned w) { invoke(*static_cast<Fn*>(task), i, w); };
      n_ = n;
      pending_ = threads_ - 1;
      error_ = nullptr;
      ++generation_;
    }
    wake_.notify_all();
    run_share(0);
    std::unique_lock lock(mutex_);
    done_.wait(lock, [this] { return pending_ == 0; });
    task_ = nullptr;
    if (error_) std::rethrow_exception(error_);
  }

 private:
  template <class F>
  static void invoke(F& f, Index i, unsigned w) {
    if constexpr (std::is_invocable_v<F&, Index, unsigned>)
      f(i, w);
    else
      f(i);
  }

  void run_share(unsigned w) {
    try {
      for (Index i = w; i < n_; i += threads_) call_(task_, i, w);
    } catch (...) {
      std::lock_guard lock(mutex_);
      if (!error_) error_ = std::current_exception();
    }
  }

  void work(unsigned w) {
    std::uint64_t seen = 0;
    for (;;) {
      {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [&] { return stop_ || generation_ != seen; });
        if (stop_) return;
        seen = generation_;
      }
      run_share(w);
      {
        std::lock_guard lock(mutex_);
        --pending_;
      }
      done_.notify_one();
    }
  }

  unsigned threads_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  void* task_ = nullptr;  // the loop body, called through call_
  void (*call_)(void*, Index, unsigned) = nullptr;
  Index n_ = 0;
  unsigned pending_ = 0;
  std::uint64_t generation_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace hyperx

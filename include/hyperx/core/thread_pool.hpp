// A small fixed thread pool for data-parallel loops: the environments' steps, PPO's minibatch
// shards and the VAE's decoder grid.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <system_error>
#include <thread>
#include <type_traits>
#include <vector>

#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx {

namespace detail {
/// f(i, w) when f takes the thread's number too, f(i) otherwise.
template <class F>
void invoke_loop_body(F& f, Index i, unsigned w) {
  if constexpr (std::is_invocable_v<F&, Index, unsigned>)
    f(i, w);
  else
    f(i);
}
}  // namespace detail

/// `parallel_for(n, f)` runs f(0..n-1) on `threads` threads (the caller is one of them).
/// Work is split statically, index i on thread i % threads, so which thread computes what
/// never depends on timing. The first exception thrown by f is rethrown in the caller.
/// f is called through a reference (no std::function), so a parallel loop allocates nothing.
/// f takes the index, or the index and the thread's number in [0, threads) for per-thread
/// scratch storage (never for anything that enters a result).
///
/// A loop of an iteration is short (one environment step of 16 environments takes
/// microseconds), so waking a sleeping thread would cost more than the work: the threads spin
/// for a while (about 50 microseconds) on the next loop, and on the end of the current one,
/// before they block on a condition variable.
class ThreadPool {
 public:
  /// More threads than any machine this runs on has cores: a larger count is a mistake.
  static constexpr unsigned max_threads = 1024;

  explicit ThreadPool(unsigned threads = 1) : threads_(threads) {
    detail::require(threads >= 1 && threads <= max_threads, "ThreadPool: threads must be in [1, ",
                    max_threads, "], got ", threads);
    try {
      for (unsigned w = 1; w < threads; ++w) workers_.emplace_back([this, w] { work(w); });
    } catch (const std::system_error& e) {  // the system ran out of threads: undo, then say so
      const std::size_t started = workers_.size() + 1;
      stop();
      throw Error(detail::concat("ThreadPool: could start only ", started, " of ", threads,
                                 " threads (", e.what(), ")"));
    }
  }
  ~ThreadPool() { stop(); }
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  [[nodiscard]] unsigned threads() const { return threads_; }

  template <class F>
  void parallel_for(Index n, F&& f) {
    if (threads_ == 1 || n <= 1) {
      for (Index i = 0; i < n; ++i) detail::invoke_loop_body(f, i, 0);
      return;
    }
    using Fn = std::remove_reference_t<F>;
    // The loop is published by the generation's release increment (under the mutex, so that a
    // sleeping worker cannot miss it).
    task_ = const_cast<void*>(static_cast<const void*>(&f));
    call_ = [](void* task, Index i, unsigned w) {
      detail::invoke_loop_body(*static_cast<Fn*>(task), i, w);
    };
    n_ = n;
    error_ = nullptr;
    pending_.store(threads_ - 1, std::memory_order_relaxed);
    {
      std::lock_guard lock(mutex_);
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    run_share(0);
    for (int i = 0; i < spins && pending_.load(std::memory_order_acquire) != 0; ++i) pause();
    if (pending_.load(std::memory_order_acquire) != 0) {
      std::unique_lock lock(mutex_);
      done_.wait(lock, [this] { return pending_.load(std::memory_order_acquire) == 0; });
    }
    task_ = nullptr;
    if (error_) std::rethrow_exception(error_);
  }

 private:
  /// Spins of a thread waiting for a loop or its end before it blocks (a pause is a few
  /// nanoseconds to tens of nanoseconds).
  static constexpr int spins = 4000;

  /// Ends the workers (the destructor, or a constructor that could not start them all).
  void stop() {
    {
      std::lock_guard lock(mutex_);
      stop_.store(true, std::memory_order_relaxed);
      generation_.fetch_add(1, std::memory_order_release);
    }
    wake_.notify_all();
    for (auto& t : workers_) t.join();
    workers_.clear();
  }

  static void pause() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#else
    std::this_thread::yield();
#endif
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
      std::uint64_t g = generation_.load(std::memory_order_acquire);
      for (int i = 0; i < spins && g == seen; ++i) {
        pause();
        g = generation_.load(std::memory_order_acquire);
      }
      if (g == seen) {
        std::unique_lock lock(mutex_);
        wake_.wait(lock, [&] { return generation_.load(std::memory_order_acquire) != seen; });
        g = generation_.load(std::memory_order_acquire);
      }
      if (stop_.load(std::memory_order_relaxed)) return;
      seen = g;
      run_share(w);
      // The last one to finish tells the caller, under the mutex so that it cannot miss it.
      if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
        std::lock_guard lock(mutex_);
        done_.notify_one();
      }
    }
  }

  unsigned threads_;
  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable wake_, done_;
  void* task_ = nullptr;  // the loop body, called through call_
  void (*call_)(void*, Index, unsigned) = nullptr;
  Index n_ = 0;
  std::exception_ptr error_;
  std::atomic<std::uint64_t> generation_{0};  // one per loop (and one to stop)
  std::atomic<unsigned> pending_{0};          // workers still in the current loop
  std::atomic<bool> stop_{false};
};

/// f(0..n-1) on `pool`, or in order on the calling thread (as thread 0) when there is none.
template <class F>
void parallel_for(ThreadPool* pool, Index n, F&& f) {
  if (pool) {
    pool->parallel_for(n, f);
  } else {
    for (Index i = 0; i < n; ++i) detail::invoke_loop_body(f, i, 0);
  }
}

}  // namespace hyperx

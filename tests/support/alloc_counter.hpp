// Counts the heap allocations of a block of code: every malloc, calloc, realloc and memalign
// of the process (Eigen, the standard library and MuJoCo all allocate through them), in the
// style of Eigen's no-malloc tests but covering more than Eigen. Link alloc_counter.cpp into
// the test executable; where the C library is not glibc and AddressSanitizer is not on,
// `supported()` is false.
#pragma once

#include <cstddef>

namespace hyperx::test {

/// Allocations are counted between construction and `count()`.
class AllocationCounter {
 public:
  AllocationCounter();
  ~AllocationCounter();
  AllocationCounter(const AllocationCounter&) = delete;
  AllocationCounter& operator=(const AllocationCounter&) = delete;
  /// Allocations since construction (by any thread).
  [[nodiscard]] std::size_t count() const;
  /// The largest single request among them, in bytes.
  [[nodiscard]] std::size_t largest() const;
  /// Whether allocations can be counted here (glibc, or AddressSanitizer's hook).
  static bool supported();
};

}  // namespace hyperx::test

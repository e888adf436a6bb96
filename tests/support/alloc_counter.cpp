// The allocation counter of alloc_counter.hpp: the C library's allocation functions are
// replaced by ones that count and forward to glibc's own (__libc_malloc and friends). Under
// AddressSanitizer, whose allocator serves every allocation (and whose free() would not know a
// block from __libc_malloc), the sanitizer's own allocation hook counts instead.
#include "support/alloc_counter.hpp"

#include <atomic>

#if defined(__SANITIZE_ADDRESS__)
#define HYPERX_COUNT_WITH_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define HYPERX_COUNT_WITH_ASAN 1
#endif
#endif

namespace {
std::atomic<std::size_t> allocations{0};
std::atomic<std::size_t> largest_request{0};
std::atomic<int> counting{0};
void note(std::size_t bytes) {
  if (counting.load(std::memory_order_relaxed) > 0) {
    allocations.fetch_add(1, std::memory_order_relaxed);
    std::size_t seen = largest_request.load(std::memory_order_relaxed);
    while (bytes > seen &&
           !largest_request.compare_exchange_weak(seen, bytes, std::memory_order_relaxed)) {
    }
  }
}
}  // namespace

#if defined(HYPERX_COUNT_WITH_ASAN)
extern "C" int __sanitizer_install_malloc_and_free_hooks(void (*on_malloc)(const volatile void*,
                                                                           std::size_t),
                                                         void (*on_free)(const volatile void*));
namespace {
void on_malloc(const volatile void*, std::size_t n) { note(n); }
void on_free(const volatile void*) {}
const int hooks_installed = __sanitizer_install_malloc_and_free_hooks(on_malloc, on_free);
}  // namespace
#elif defined(__GLIBC__)
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);

void* malloc(std::size_t n) {
  note(n);
  return __libc_malloc(n);
}
void* calloc(std::size_t n, std::size_t size) {
  note(n * size);
  return __libc_calloc(n, size);
}
void* realloc(void* p, std::size_t n) {
  note(n);
  return __libc_realloc(p, n);
}
void* memalign(std::size_t alignment, std::size_t n) {
  note(n);
  return __libc_memalign(alignment, n);
}
}
#endif

namespace hyperx::test {

AllocationCounter::AllocationCounter() {
  allocations.store(0);
  largest_request.store(0);
  counting.fetch_add(1);
}
AllocationCounter::~AllocationCounter() { counting.fetch_sub(1); }
std::size_t AllocationCounter::count() const { return allocations.load(); }
std::size_t AllocationCounter::largest() const { return largest_request.load(); }
bool AllocationCounter::supported() {
#if defined(HYPERX_COUNT_WITH_ASAN)
  return hooks_installed != 0;
#elif defined(__GLIBC__)
  return true;
#else
  return false;
#endif
}

}  // namespace hyperx::test

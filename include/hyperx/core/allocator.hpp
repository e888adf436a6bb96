// A process-wide allocator setting for training programs: keep freed memory for reuse.
//
// An iteration allocates and frees the same large temporaries over and over (the VAE's decoder
// grid, the RND batch, the PPO minibatches). glibc returns blocks above its mmap threshold to
// the system on every free and gets them back page by page on the next use; at the Treasure
// Mountain preset that page-faulting costs a third of the loop's time (docs/performance.md).
// Programs (not the library, which never changes process state on its own) call this once at
// start-up; it changes no result, only where memory comes from.
#pragma once

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace hyperx {

/// Raises glibc's mmap and trim thresholds to 1 GiB so freed blocks stay in the heap for reuse.
/// Returns false where the C library is not glibc (the call then does nothing).
inline bool keep_freed_memory() {
#if defined(__GLIBC__)
  constexpr int kThreshold = 1 << 30;
  return mallopt(M_MMAP_THRESHOLD, kThreshold) == 1 && mallopt(M_TRIM_THRESHOLD, kThreshold) == 1;
#else
  return false;
#endif
}

}  // namespace hyperx

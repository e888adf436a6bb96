// A full disk on demand, for the trainer's disk-error tests (LD_PRELOAD): write(2) to a file
// whose path contains $HYPERX_ENOSPC_MATCH fails with ENOSPC once $HYPERX_ENOSPC_AFTER writes
// to such files have succeeded (0 if unset). Every other write goes through unchanged.
#include <dlfcn.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>

namespace {

long matched_writes = 0;

bool matches(int fd) {
  const char* match = std::getenv("HYPERX_ENOSPC_MATCH");
  if (!match || !*match) return false;
  char link[64], path[4096];
  std::snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
  const ssize_t n = readlink(link, path, sizeof path - 1);
  if (n <= 0) return false;
  path[n] = '\0';
  return std::strstr(path, match) != nullptr;
}

using WriteFn = ssize_t (*)(int, const void*, size_t);

}  // namespace

extern "C" ssize_t write(int fd, const void* buf, size_t count) {
  static const auto real_write = reinterpret_cast<WriteFn>(dlsym(RTLD_NEXT, "write"));
  if (fd > 2 && matches(fd)) {
    const char* after = std::getenv("HYPERX_ENOSPC_AFTER");
    if (matched_writes >= (after ? std::atol(after) : 0)) {
      errno = ENOSPC;
      return -1;
    }
    ++matched_writes;
  }
  return real_write(fd, buf, count);
}

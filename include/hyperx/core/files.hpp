// Files that survive a crash: a replaced file is either the old one or the new one (write a
// temporary file, flush it to disk, rename it over the old one, flush the directory), an
// appended log only ever grows by whole lines, and every failed write is an error naming the
// file and the system's reason (a full disk, a read-only or forbidden directory), never a
// silent loss. A directory lock keeps two processes out of one run folder.
#pragma once

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <ostream>
#include <streambuf>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>

#include "hyperx/core/error.hpp"

#if defined(__unix__) || defined(__APPLE__)
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>
#define HYPERX_POSIX_FILES 1
#endif

namespace hyperx {

/// A file could not be read, written, flushed, renamed or locked.
class IoError : public Error {
 public:
  using Error::Error;
};

namespace files {

namespace detail {

[[noreturn]] inline void fail(std::string_view what, const std::filesystem::path& p, int err) {
  throw IoError(hyperx::detail::concat("cannot ", what, " '", p.string(),
                                       "': ", err ? std::strerror(err) : "unknown error"));
}

#ifdef HYPERX_POSIX_FILES
/// write(2) until every byte is out (a write may be partial), or throw.
inline void write_all(int fd, std::string_view bytes, const std::filesystem::path& p) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd, bytes.data(), bytes.size());
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail("write", p, n < 0 ? errno : ENOSPC);
    bytes.remove_prefix(std::size_t(n));
  }
}
inline void fsync_fd(int fd, const std::filesystem::path& p) {
  // EINVAL: the file system cannot sync this kind of file (some do not sync directories).
  if (::fsync(fd) != 0 && errno != EINVAL) fail("flush to disk", p, errno);
}
#endif

}  // namespace detail

/// Creates `dir` and its parents; throws IoError naming it when that fails.
inline void create_directories(const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) detail::fail("create the directory", dir, ec.value());
}

/// Flushes the directory's entries (a rename in it) to disk.
inline void sync_directory(const std::filesystem::path& dir) {
#ifdef HYPERX_POSIX_FILES
  const int fd = ::open(dir.empty() ? "." : dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) detail::fail("open the directory", dir, errno);
  const int err = ::fsync(fd) != 0 && errno != EINVAL ? errno : 0;
  ::close(fd);
  if (err) detail::fail("flush to disk the directory", dir, err);
#else
  (void)dir;
#endif
}

/// Replaces `file` atomically by what `produce(put)` writes through `put(std::string_view)`:
/// written to `file`.tmp, flushed, renamed over `file`, and the directory flushed. On any
/// failure (produce's own included) the temporary file is removed, `file` is as it was, and
/// the error (IoError naming what failed) propagates.
template <class Produce>
void replace_atomically(const std::filesystem::path& file, Produce&& produce) {
  namespace fs = std::filesystem;
  const fs::path tmp = fs::path(file) += ".tmp";
  const auto discard = [&] {
    std::error_code ignored;
    fs::remove(tmp, ignored);
  };
#ifdef HYPERX_POSIX_FILES
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) detail::fail("write", tmp, errno);
  try {
    produce([&](std::string_view bytes) { detail::write_all(fd, bytes, tmp); });
    detail::fsync_fd(fd, tmp);
  } catch (...) {
    ::close(fd);
    discard();
    throw;
  }
  if (::close(fd) != 0) {
    const int err = errno;
    discard();
    detail::fail("write", tmp, err);
  }
#else
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    try {
      produce(
          [&](std::string_view bytes) { out.write(bytes.data(), std::streamsize(bytes.size())); });
    } catch (...) {
      out.close();
      discard();
      throw;
    }
    out.close();
    if (!out) {
      discard();
      detail::fail("write", tmp, EIO);
    }
  }
#endif
  std::error_code ec;
  fs::rename(tmp, file, ec);
  if (ec) {
    discard();
    detail::fail(hyperx::detail::concat("rename '", tmp.string(), "' to"), file, ec.value());
  }
  sync_directory(file.parent_path());
}

/// A stream buffer that hands what is written through it to `put(std::string_view)` a chunk
/// at a time (writes larger than a chunk pass straight through): an std::ostream over it
/// writes a file of any size through a fixed 1 MiB of memory.
template <class Put>
class PutStreambuf final : public std::streambuf {
 public:
  static constexpr std::size_t kChunk = std::size_t(1) << 20;

  explicit PutStreambuf(const Put& put) : put_(put), chunk_(kChunk, '\0') { reset(); }

 protected:
  int_type overflow(int_type ch) override {
    drain();
    if (!traits_type::eq_int_type(ch, traits_type::eof())) {
      *pptr() = traits_type::to_char_type(ch);
      pbump(1);
    }
    return traits_type::not_eof(ch);
  }
  std::streamsize xsputn(const char* s, std::streamsize n) override {
    if (std::size_t(n) < kChunk) return std::streambuf::xsputn(s, n);
    drain();
    put_(std::string_view(s, std::size_t(n)));
    return n;
  }
  int sync() override {
    drain();
    return 0;
  }

 private:
  void reset() { setp(chunk_.data(), chunk_.data() + chunk_.size()); }
  void drain() {
    const auto n = std::size_t(pptr() - pbase());
    reset();  // before put_, which may throw: the chunk is then dropped, never sent twice
    if (n > 0) put_(std::string_view(chunk_.data(), n));
  }

  const Put& put_;
  std::string chunk_;
};

/// Replaces `file` atomically (replace_atomically) by what `write(std::ostream&)` writes. The
/// bytes reach the file as they are written, never held in memory whole, so a file as large
/// as the free memory can still be saved. A failed write throws its IoError out of the
/// stream (badbit is an exception on it).
template <class Write>
void stream_atomically(const std::filesystem::path& file, Write&& write) {
  replace_atomically(file, [&](const auto& put) {
    PutStreambuf buffer(put);
    std::ostream out(&buffer);
    out.exceptions(std::ios::badbit);
    write(out);
    out.flush();
  });
}

/// Replaces `file` by `bytes` atomically (replace_atomically).
inline void write_atomically(const std::filesystem::path& file, std::string_view bytes) {
  replace_atomically(file, [&](const auto& put) { put(bytes); });
}

/// Copies `from` over `to` atomically (replace_atomically), 1 MiB at a time: a checkpoint is
/// never held in memory whole.
inline void copy_atomically(const std::filesystem::path& from, const std::filesystem::path& to) {
  std::ifstream in(from, std::ios::binary);
  if (!in) detail::fail("read", from, errno);
  replace_atomically(to, [&](const auto& put) {
    std::string chunk(std::size_t(1) << 20, '\0');
    while (in) {
      in.read(chunk.data(), std::streamsize(chunk.size()));
      if (in.bad()) detail::fail("read", from, errno);
      put(std::string_view(chunk.data(), std::size_t(in.gcount())));
    }
  });
}

/// The whole content of `file` ("" if it does not exist).
inline std::string read_all(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) {
    if (!std::filesystem::exists(file)) return {};
    detail::fail("read", file, errno);
  }
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (in.bad()) detail::fail("read", file, errno);
  return s;
}

/// Rewrites a line-oriented log atomically, keeping the complete lines (those ending in a
/// newline: a line cut short by a crash is dropped) for which keep(line, index) is true.
inline void filter_lines(const std::filesystem::path& file,
                         const std::function<bool(std::string_view, std::size_t)>& keep) {
  const std::string text = read_all(file);
  std::string out;
  std::size_t begin = 0, index = 0;
  for (std::size_t nl; (nl = text.find('\n', begin)) != std::string::npos; begin = nl + 1) {
    const std::string_view line(text.data() + begin, nl - begin);
    if (keep(line, index++)) out.append(line).push_back('\n');
  }
  if (out != text) write_atomically(file, out);
}

/// A log file opened for appending: each append() is one write of whole lines, checked;
/// sync() flushes it to disk.
class AppendFile {
 public:
  AppendFile() = default;
  explicit AppendFile(std::filesystem::path file) : path_(std::move(file)) {
#ifdef HYPERX_POSIX_FILES
    fd_ = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) detail::fail("open for writing", path_, errno);
#else
    out_.open(path_, std::ios::app | std::ios::binary);
    if (!out_) detail::fail("open for writing", path_, EIO);
#endif
  }
  AppendFile(AppendFile&& o) noexcept { *this = std::move(o); }
  AppendFile& operator=(AppendFile&& o) noexcept {
    if (this != &o) {
      close();
      path_ = std::move(o.path_);
#ifdef HYPERX_POSIX_FILES
      fd_ = std::exchange(o.fd_, -1);
#else
      out_ = std::move(o.out_);
#endif
    }
    return *this;
  }
  AppendFile(const AppendFile&) = delete;
  AppendFile& operator=(const AppendFile&) = delete;
  ~AppendFile() { close(); }

  [[nodiscard]] bool is_open() const {
#ifdef HYPERX_POSIX_FILES
    return fd_ >= 0;
#else
    return out_.is_open();
#endif
  }
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

  void append(std::string_view lines) {
    hyperx::detail::require(is_open(), "AppendFile: no file is open");
#ifdef HYPERX_POSIX_FILES
    detail::write_all(fd_, lines, path_);
#else
    out_.write(lines.data(), std::streamsize(lines.size()));
    out_.flush();
    if (!out_) detail::fail("write", path_, EIO);
#endif
  }
  void sync() {
#ifdef HYPERX_POSIX_FILES
    if (fd_ >= 0) detail::fsync_fd(fd_, path_);
#endif
  }

 private:
  void close() {
#ifdef HYPERX_POSIX_FILES
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
#else
    out_.close();
#endif
  }

  std::filesystem::path path_;
#ifdef HYPERX_POSIX_FILES
  int fd_ = -1;
#else
  std::ofstream out_;
#endif
};

/// An advisory lock on a directory (`dir`/lock, holding the holder's process id), held for
/// the object's lifetime: a second process asking for it fails at once, naming the holder.
/// The lock ends with the process, however it ends (the system releases it), so a killed run
/// never leaves a stale lock behind.
class DirectoryLock {
 public:
  explicit DirectoryLock(const std::filesystem::path& dir) : path_(dir / "lock") {
#ifdef HYPERX_POSIX_FILES
    files::create_directories(dir);
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) detail::fail("open the lock file", path_, errno);
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      std::string holder;
      char buf[32] = {};
      if (::pread(fd_, buf, sizeof buf - 1, 0) > 0) holder = buf;
      while (!holder.empty() && (holder.back() == '\n' || holder.back() == ' ')) holder.pop_back();
      ::close(fd_);
      fd_ = -1;
      if (err == EWOULDBLOCK)
        throw IoError(
            hyperx::detail::concat("'", dir.string(), "' is in use by another process",
                                   holder.empty() ? std::string() : " (PID " + holder + ")",
                                   "; wait for it to end, or stop it first"));
      detail::fail("lock", path_, err);
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd_, 0) != 0 || ::pwrite(fd_, pid.data(), pid.size(), 0) < 0) {
      const int err = errno;
      ::close(fd_);
      fd_ = -1;
      detail::fail("write", path_, err);
    }
#else
    (void)dir;
#endif
  }
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;
  ~DirectoryLock() {
#ifdef HYPERX_POSIX_FILES
    if (fd_ >= 0) ::close(fd_);
#endif
  }

 private:
  std::filesystem::path path_;
#ifdef HYPERX_POSIX_FILES
  int fd_ = -1;
#endif
};

}  // namespace files
}  // namespace hyperx

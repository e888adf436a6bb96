// Corrupt archives that pass the checksum: an entry's value replaced and the checksum computed
// again, so that only the loader's own checks of the values can catch them (what a file
// written by a buggy or hostile program holds).
#pragma once

#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>

#include <hyperx/core/archive.hpp>

namespace hyperx::test {

/// `bytes` with the data of entry `path` replaced by the `n` bytes at `data` (the entry's own
/// size), and the checksum recomputed. Throws std::logic_error if there is no such entry.
inline std::string reseal(std::string bytes, const std::string& path, const void* data,
                          std::size_t n) {
  std::size_t at = sizeof detail::kArchiveMagic;
  const std::size_t end = bytes.size() - sizeof(std::uint64_t);  // the checksum
  bool found = false;
  while (at < end) {
    std::uint32_t len = 0;
    std::memcpy(&len, bytes.data() + at, sizeof len);
    const std::string name = bytes.substr(at + sizeof len, len);
    std::size_t p = at + sizeof len + len;
    const auto type = std::uint8_t(bytes[p]);
    std::uint64_t rows = 0, cols = 0;
    std::memcpy(&rows, bytes.data() + p + 1, sizeof rows);
    std::memcpy(&cols, bytes.data() + p + 1 + sizeof rows, sizeof cols);
    p += 1 + sizeof rows + sizeof cols;
    const std::size_t size = std::size_t(rows * cols) * (type & 0x0F);  // the element's bytes
    if (name == path) {
      if (n != size) throw std::logic_error("reseal: entry '" + path + "' has another size");
      std::memcpy(bytes.data() + p, data, n);
      found = true;
    }
    at = p + size;
  }
  if (!found) throw std::logic_error("reseal: no entry '" + path + "'");
  detail::Fnv1a sum;
  sum.feed(bytes.data(), end);
  std::memcpy(bytes.data() + end, &sum.hash, sizeof sum.hash);
  return bytes;
}

template <class T>
std::string reseal(const std::string& bytes, const std::string& path, const T& value) {
  return reseal(bytes, path, &value, sizeof value);
}

}  // namespace hyperx::test

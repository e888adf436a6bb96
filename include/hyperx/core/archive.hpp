// A binary archive of named entries: how every stateful part of an agent is checkpointed.
//
// A class opts in with one member template that both saves and loads it:
//
//   template <class Archive> void serialize(Archive& ar) { ar("mean", mean_); ar("rng", rng_); }
//
// `ar(name, x)` writes x (ArchiveWriter) or reads it back into x (ArchiveReader); a member
// that itself has `serialize` is entered recursively under the dotted path "outer.name". The
// reader checks every entry's path, kind and shape against what it expects and throws
// hyperx::Error naming the entry, so a checkpoint of another configuration, a truncated file
// or a flipped byte (an FNV-1a checksum covers the whole archive) never loads silently.
#pragma once

#include <array>
#include <cstdint>
#include <cstring>
#include <istream>
#include <limits>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include "hyperx/core/error.hpp"
#include "hyperx/core/types.hpp"

namespace hyperx {

namespace detail {

template <class T>
struct is_std_vector : std::false_type {};
template <class T, class A>
struct is_std_vector<std::vector<T, A>> : std::true_type {};

template <class T>
struct is_std_array : std::false_type {};
template <class T, std::size_t N>
struct is_std_array<std::array<T, N>> : std::true_type {};

template <class T>
struct is_optional : std::false_type {};
template <class T>
struct is_optional<std::optional<T>> : std::true_type {};

template <class T>
concept EigenDense = std::is_base_of_v<Eigen::PlainObjectBase<std::decay_t<T>>, std::decay_t<T>>;

/// A one-byte code of an arithmetic type: its kind and size, so float and double (or int32
/// and int64) entries are never confused.
template <class T>
constexpr std::uint8_t type_code() {
  static_assert(std::is_arithmetic_v<T>, "archive entries hold arithmetic types");
  const std::uint8_t kind = std::is_same_v<T, bool>       ? 0
                            : std::is_floating_point_v<T> ? 1
                            : std::is_signed_v<T>         ? 2
                                                          : 3;
  return std::uint8_t(kind << 4 | sizeof(T));
}

/// 64-bit FNV-1a, fed incrementally.
struct Fnv1a {
  std::uint64_t hash = 14695981039346656037ull;
  void feed(const void* data, std::size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (std::size_t i = 0; i < n; ++i) hash = (hash ^ p[i]) * 1099511628211ull;
  }
};

inline constexpr char kArchiveMagic[8] = {'H', 'Y', 'P', 'X', 'A', 'R', 'C', '1'};

}  // namespace detail

/// What every entry records besides its bytes.
struct ArchiveEntry {
  std::string path;
  std::uint8_t type = 0;  ///< detail::type_code of the element type
  std::uint64_t rows = 0, cols = 0;
};

/// Writes entries to a stream; `finish()` appends the checksum (call it once at the end).
class ArchiveWriter {
 public:
  static constexpr bool saving = true;

  explicit ArchiveWriter(std::ostream& out) : out_(out) {
    raw(detail::kArchiveMagic, sizeof detail::kArchiveMagic);
  }

  template <class T>
  void operator()(std::string_view name, const T& value) {
    const std::string path = join(name);
    if constexpr (requires(T & t, ArchiveWriter & ar) { t.serialize(ar); }) {
      const std::string saved = std::exchange(prefix_, path);
      const_cast<T&>(value).serialize(*this);
      prefix_ = saved;
    } else if constexpr (std::is_enum_v<T>) {
      (*this)(name, static_cast<std::underlying_type_t<T>>(value));
    } else if constexpr (std::is_arithmetic_v<T>) {
      entry(path, detail::type_code<T>(), 1, 1, &value, sizeof(T));
    } else if constexpr (detail::EigenDense<T>) {
      using S = typename T::Scalar;
      entry(path, detail::type_code<S>(), std::uint64_t(value.rows()), std::uint64_t(value.cols()),
            value.data(), sizeof(S) * std::size_t(value.size()));
    } else if constexpr (std::is_same_v<T, std::string>) {
      entry(path, detail::type_code<char>(), value.size(), 1, value.data(), value.size());
    } else if constexpr (detail::is_std_vector<T>::value || detail::is_std_array<T>::value) {
      using E = typename T::value_type;
      if constexpr (std::is_arithmetic_v<E> && !std::is_same_v<E, bool>) {
        entry(path, detail::type_code<E>(), value.size(), 1, value.data(),
              sizeof(E) * value.size());
      } else {
        (*this)(std::string(name) + ".size", std::uint64_t(value.size()));
        for (std::size_t i = 0; i < value.size(); ++i) {
          if constexpr (std::is_same_v<E, bool>)
            (*this)(std::string(name) + "." + std::to_string(i), bool(value[i]));
          else
            (*this)(std::string(name) + "." + std::to_string(i), value[i]);
        }
      }
    } else if constexpr (detail::is_optional<T>::value) {
      (*this)(std::string(name) + ".has_value", value.has_value());
      if (value) (*this)(std::string(name) + ".value", *value);
    } else {
      static_assert(sizeof(T) == 0,
                    "ArchiveWriter: this type has no serialize(Archive&) member and is not an "
                    "arithmetic type, enum, Eigen matrix, std::string, vector, array or optional");
    }
  }

  /// Appends the checksum of everything written so far.
  void finish() {
    const std::uint64_t h = sum_.hash;
    out_.write(reinterpret_cast<const char*>(&h), sizeof h);
    detail::require(bool(out_), "ArchiveWriter: the stream failed while writing");
  }

 private:
  std::string join(std::string_view name) const {
    return prefix_.empty() ? std::string(name) : prefix_ + "." + std::string(name);
  }
  void raw(const void* data, std::size_t n) {
    out_.write(static_cast<const char*>(data), std::streamsize(n));
    sum_.feed(data, n);
  }
  void entry(const std::string& path, std::uint8_t type, std::uint64_t rows, std::uint64_t cols,
             const void* data, std::size_t bytes) {
    const auto len = std::uint32_t(path.size());
    raw(&len, sizeof len);
    raw(path.data(), path.size());
    raw(&type, 1);
    raw(&rows, sizeof rows);
    raw(&cols, sizeof cols);
    if (bytes > 0) raw(data, bytes);
    detail::require(bool(out_), "ArchiveWriter: the stream failed while writing '", path, "'");
  }

  std::ostream& out_;
  std::string prefix_;
  detail::Fnv1a sum_;
};

/// Reads entries back in the order they were written; every mismatch throws hyperx::Error
/// naming the entry. Call `finish()` at the end to verify the checksum.
class ArchiveReader {
 public:
  static constexpr bool saving = false;

  explicit ArchiveReader(std::istream& in) : in_(in) {
    // The bytes the stream holds, so that no length read from it is trusted beyond them
    // (unknown for a stream that cannot seek: then every length is taken as it is).
    const std::istream::pos_type here = in.tellg();
    if (here != std::istream::pos_type(-1) && in.seekg(0, std::ios::end)) {
      const std::istream::pos_type end = in.tellg();
      in.seekg(here);
      if (end != std::istream::pos_type(-1) && end >= here) left_ = std::uint64_t(end - here);
    }
    in.clear();
    char magic[sizeof detail::kArchiveMagic];
    raw(magic, sizeof magic, "the header");
    detail::require(std::memcmp(magic, detail::kArchiveMagic, sizeof magic) == 0,
                    "ArchiveReader: not a hyperx archive (bad magic bytes)");
  }

  template <class T>
  void operator()(std::string_view name, T& value) {
    const std::string path = join(name);
    if constexpr (requires(T & t, ArchiveReader & ar) { t.serialize(ar); }) {
      const std::string saved = std::exchange(prefix_, path);
      value.serialize(*this);
      prefix_ = saved;
    } else if constexpr (std::is_enum_v<T>) {
      std::underlying_type_t<T> v{};
      (*this)(name, v);
      value = static_cast<T>(v);
    } else if constexpr (std::is_same_v<T, bool>) {
      // A byte that must be 0 or 1 (any other value in a bool is undefined behaviour).
      expect(path, detail::type_code<T>(), 1, 1);
      std::uint8_t byte = 0;
      raw(&byte, 1, path);
      detail::require(byte <= 1, "checkpoint entry '", path, "': a flag holds ", int(byte),
                      ", expected 0 or 1");
      value = byte == 1;
    } else if constexpr (std::is_arithmetic_v<T>) {
      expect(path, detail::type_code<T>(), 1, 1);
      raw(&value, sizeof(T), path);
    } else if constexpr (detail::EigenDense<T>) {
      using S = typename T::Scalar;
      const ArchiveEntry e = header(path, detail::type_code<S>());
      const bool fits =
          std::uint64_t(value.rows()) == e.rows && std::uint64_t(value.cols()) == e.cols;
      if (!fits) {
        detail::require(value.size() == 0, "checkpoint entry '", path, "': expected shape ",
                        value.rows(), "x", value.cols(), ", the archive holds ", e.rows, "x",
                        e.cols);
        require_shape<T>(path, e);
        require_bytes(path, e.rows, e.cols, sizeof(S));
        value.resize(Index(e.rows), Index(e.cols));
      }
      raw(value.data(), sizeof(S) * std::size_t(value.size()), path);
      if constexpr (std::is_same_v<S, bool>) {  // a bool must hold 0 or 1 (any other is UB)
        static_assert(sizeof(bool) == 1);
        const auto* bytes = reinterpret_cast<const unsigned char*>(value.data());
        for (Index i = 0; i < value.size(); ++i)
          detail::require(bytes[i] <= 1, "checkpoint entry '", path, "': a flag holds ",
                          int(bytes[i]), ", expected 0 or 1");
      }
    } else if constexpr (std::is_same_v<T, std::string>) {
      const ArchiveEntry e = header(path, detail::type_code<char>());
      require_column(path, e);
      require_bytes(path, e.rows, e.cols, 1);
      value.resize(std::size_t(e.rows));
      raw(value.data(), value.size(), path);
    } else if constexpr (detail::is_std_vector<T>::value || detail::is_std_array<T>::value) {
      using E = typename T::value_type;
      if constexpr (std::is_arithmetic_v<E> && !std::is_same_v<E, bool>) {
        const ArchiveEntry e = header(path, detail::type_code<E>());
        require_column(path, e);
        require_bytes(path, e.rows, e.cols, sizeof(E));
        resize_or_check(path, value, e.rows);
        raw(value.data(), sizeof(E) * value.size(), path);
      } else {
        std::uint64_t n = 0;
        (*this)(std::string(name) + ".size", n);
        require_bytes(path, n, 1, 1);  // every element is at least one byte
        if constexpr (detail::is_std_vector<T>::value) {
          // Grown as its elements are read, not sized by n first: an element can need far more
          // memory than its entries' bytes (an Rng 40 bytes), so a corrupt n fails at the first
          // missing element, having allocated only for the elements the file holds.
          if (value.size() > n) value.resize(std::size_t(n));
        } else {
          resize_or_check(path, value, n);
        }
        for (std::size_t i = 0; i < std::size_t(n); ++i) {
          if constexpr (detail::is_std_vector<T>::value)
            if (i == value.size()) value.emplace_back();
          if constexpr (std::is_same_v<E, bool>) {
            bool b = false;
            (*this)(std::string(name) + "." + std::to_string(i), b);
            value[i] = b;
          } else {
            (*this)(std::string(name) + "." + std::to_string(i), value[i]);
          }
        }
      }
    } else if constexpr (detail::is_optional<T>::value) {
      bool has = false;
      (*this)(std::string(name) + ".has_value", has);
      if (!has) {
        value.reset();
      } else {
        if (!value) value.emplace();
        (*this)(std::string(name) + ".value", *value);
      }
    } else {
      static_assert(sizeof(T) == 0,
                    "ArchiveReader: this type has no serialize(Archive&) member and is not an "
                    "arithmetic type, enum, Eigen matrix, std::string, vector, array or optional");
    }
  }

  /// The path of the next entry, without reading it ("" at the end of the archive, or when the
  /// stream cannot go back): for a caller that must know what comes before it reads it.
  [[nodiscard]] std::string next_path() {
    const std::istream::pos_type here = in_.tellg();
    if (here == std::istream::pos_type(-1)) return {};
    std::uint32_t len = 0;
    std::string path;
    if (left_ >= sizeof len + sizeof(std::uint64_t) &&
        in_.read(reinterpret_cast<char*>(&len), sizeof len) && len < (1u << 16) &&
        len <= left_ - sizeof len) {
      path.resize(len);
      if (!in_.read(path.data(), len)) path.clear();
    }
    in_.clear();
    in_.seekg(here);
    return path;
  }

  /// Verifies the checksum; throws if the archive was altered or has trailing entries.
  void finish() {
    const std::uint64_t expected = sum_.hash;
    std::uint64_t stored = 0;
    in_.read(reinterpret_cast<char*>(&stored), sizeof stored);
    detail::require(bool(in_), "checkpoint: truncated before its checksum");
    detail::require(stored == expected,
                    "checkpoint: checksum mismatch (the file is corrupt or has extra entries)");
    detail::require(in_.peek() == std::istream::traits_type::eof(),
                    "checkpoint: bytes after the checksum (two files joined, or junk appended)");
  }

 private:
  std::string join(std::string_view name) const {
    return prefix_.empty() ? std::string(name) : prefix_ + "." + std::string(name);
  }
  void raw(void* data, std::size_t n, std::string_view what) {
    detail::require(n <= left_, "checkpoint: truncated while reading '", what, "'");
    in_.read(static_cast<char*>(data), std::streamsize(n));
    detail::require(in_.gcount() == std::streamsize(n), "checkpoint: truncated while reading '",
                    what, "'");
    left_ -= n;
    sum_.feed(data, n);
  }
  /// An entry of rows x cols elements of `size` bytes must fit into the bytes left: checked
  /// before anything is allocated for it, so a corrupt length fails at once.
  void require_bytes(const std::string& path, std::uint64_t rows, std::uint64_t cols,
                     std::uint64_t size) const {
    const bool fits = rows == 0 || cols == 0 ||
                      (rows <= left_ && cols <= left_ / rows && rows * cols <= left_ / size);
    detail::require(fits, "checkpoint entry '", path, "': ", rows, "x", cols,
                    " elements do not fit into the ", left_,
                    " bytes left in the file (corrupt length?)");
  }
  /// An empty matrix takes the archive's shape, so the shape must be one its type can hold: a
  /// dimension fixed by the type must match, one the type caps (MaxRowsAtCompileTime, held
  /// inline) must stay within the cap, and each must be an Eigen Index (signed). With no
  /// elements the byte bound holds for any shape, so nothing else would catch a corrupt one.
  template <class T>
  static void require_shape(const std::string& path, const ArchiveEntry& e) {
    constexpr auto largest = std::uint64_t(std::numeric_limits<Index>::max());
    detail::require(e.rows <= largest && e.cols <= largest, "checkpoint entry '", path, "': shape ",
                    e.rows, "x", e.cols, " has a dimension above ", largest, " (corrupt file?)");
    const auto within = [](std::uint64_t n, Index fixed, Index cap) {
      return (fixed == Eigen::Dynamic || n == std::uint64_t(fixed)) &&
             (cap == Eigen::Dynamic || n <= std::uint64_t(cap));
    };
    const auto describe = [](Index fixed, Index cap) {
      if (fixed != Eigen::Dynamic) return std::to_string(fixed);
      return cap == Eigen::Dynamic ? std::string("any") : "at most " + std::to_string(cap);
    };
    detail::require(within(e.rows, T::RowsAtCompileTime, T::MaxRowsAtCompileTime) &&
                        within(e.cols, T::ColsAtCompileTime, T::MaxColsAtCompileTime),
                    "checkpoint entry '", path, "': the archive holds ", e.rows, "x", e.cols,
                    ", expected ", describe(T::RowsAtCompileTime, T::MaxRowsAtCompileTime),
                    " rows and ", describe(T::ColsAtCompileTime, T::MaxColsAtCompileTime),
                    " columns (the destination's type)");
  }
  /// A string or vector is written as one column of `rows` elements. Any other width is a
  /// corrupt entry, and must be refused before `rows` sizes an allocation: with 0 columns the
  /// byte bound below holds for every `rows`.
  static void require_column(const std::string& path, const ArchiveEntry& e) {
    detail::require(e.cols == 1, "checkpoint entry '", path, "': a sequence of ", e.rows,
                    " elements in ", e.cols, " columns, expected 1 column (corrupt file?)");
  }
  ArchiveEntry header(const std::string& path, std::uint8_t type) {
    ArchiveEntry e;
    std::uint32_t len = 0;
    raw(&len, sizeof len, path);
    detail::require(len < (1u << 16), "checkpoint: implausible entry name length ", len, " where '",
                    path, "' was expected (corrupt file?)");
    e.path.resize(len);
    raw(e.path.data(), len, path);
    detail::require(e.path == path, "checkpoint: expected entry '", path, "', found '", e.path,
                    "' (written by another configuration or version?)");
    raw(&e.type, 1, path);
    raw(&e.rows, sizeof e.rows, path);
    raw(&e.cols, sizeof e.cols, path);
    detail::require(e.type == type, "checkpoint entry '", path, "': element type code ",
                    int(e.type), ", expected ", int(type));
    return e;
  }
  void expect(const std::string& path, std::uint8_t type, std::uint64_t rows, std::uint64_t cols) {
    const ArchiveEntry e = header(path, type);
    detail::require(e.rows == rows && e.cols == cols, "checkpoint entry '", path,
                    "': expected shape ", rows, "x", cols, ", the archive holds ", e.rows, "x",
                    e.cols);
  }
  template <class C>
  static void resize_or_check(const std::string& path, C& c, std::uint64_t n) {
    if constexpr (detail::is_std_vector<C>::value) {
      c.resize(std::size_t(n));
    } else {
      detail::require(n == c.size(), "checkpoint entry '", path, "': expected ", c.size(),
                      " elements, the archive holds ", n);
    }
  }

  std::istream& in_;
  std::string prefix_;
  detail::Fnv1a sum_;
  std::uint64_t left_ = ~std::uint64_t(0);  ///< bytes not yet read
};

}  // namespace hyperx

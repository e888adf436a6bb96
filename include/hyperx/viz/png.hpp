// An RGB8 raster image and a dependency-free PNG writer (stored deflate blocks, no compression).
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "hyperx/core/crc.hpp"
#include "hyperx/core/error.hpp"
#include "hyperx/core/files.hpp"

namespace hyperx::viz {

struct Rgb {
  std::uint8_t r = 0, g = 0, b = 0;

  friend bool operator==(const Rgb&, const Rgb&) = default;

  /// "#rrggbb" (the form the SVG scenes use) to a colour.
  static Rgb hex(std::string_view s) {
    auto digit = [&](std::size_t i) {
      const char c = s[i];
      if (c >= '0' && c <= '9') return c - '0';
      if (c >= 'a' && c <= 'f') return c - 'a' + 10;
      if (c >= 'A' && c <= 'F') return c - 'A' + 10;
      throw Error(detail::concat("Rgb::hex: expected \"#rrggbb\", got \"", s, "\""));
    };
    detail::require(s.size() == 7 && s[0] == '#', "Rgb::hex: expected \"#rrggbb\", got \"", s,
                    "\"");
    auto byte = [&](std::size_t i) {
      return static_cast<std::uint8_t>(digit(i) * 16 + digit(i + 1));
    };
    return {byte(1), byte(3), byte(5)};
  }
};

/// width x height RGB pixels, row-major from the top-left. Writes outside the image are
/// ignored so that drawing code clips for free; reads outside throw.
class Image {
 public:
  Image(int width, int height, Rgb background = {255, 255, 255}) : width_(width), height_(height) {
    detail::require(width > 0 && height > 0, "Image: expected a positive size, got ", width, "x",
                    height);
    detail::require(static_cast<long long>(width) * height <= (1LL << 28), "Image: ", width, "x",
                    height, " is too large");
    pixels_.resize(static_cast<std::size_t>(width) * height * 3);
    fill(background);
  }

  [[nodiscard]] int width() const { return width_; }
  [[nodiscard]] int height() const { return height_; }
  [[nodiscard]] bool contains(int x, int y) const {
    return x >= 0 && y >= 0 && x < width_ && y < height_;
  }

  void fill(Rgb c) {
    for (std::size_t i = 0; i < pixels_.size(); i += 3) {
      pixels_[i] = c.r;
      pixels_[i + 1] = c.g;
      pixels_[i + 2] = c.b;
    }
  }

  void set(int x, int y, Rgb c) {
    if (!contains(x, y)) return;
    std::uint8_t* p = &pixels_[offset(x, y)];
    p[0] = c.r;
    p[1] = c.g;
    p[2] = c.b;
  }

  [[nodiscard]] Rgb get(int x, int y) const {
    detail::require(contains(x, y), "Image::get: pixel (", x, ", ", y, ") is outside ", width_, "x",
                    height_);
    const std::uint8_t* p = &pixels_[offset(x, y)];
    return {p[0], p[1], p[2]};
  }

  /// Mixes `c` over the pixel: alpha 0 keeps it, 1 replaces it.
  void blend(int x, int y, Rgb c, double alpha) {
    if (!contains(x, y)) return;
    const double a = std::clamp(alpha, 0.0, 1.0);
    std::uint8_t* p = &pixels_[offset(x, y)];
    auto mix = [a](std::uint8_t old, std::uint8_t add) {
      return static_cast<std::uint8_t>(std::lround(old + a * (add - old)));
    };
    p[0] = mix(p[0], c.r);
    p[1] = mix(p[1], c.g);
    p[2] = mix(p[2], c.b);
  }

  /// Fills the rectangle [x0, x1) x [y0, y1), clipped to the image.
  void fill_rect(int x0, int y0, int x1, int y1, Rgb c, double alpha = 1) {
    for (int y = std::max(y0, 0); y < std::min(y1, height_); ++y)
      for (int x = std::max(x0, 0); x < std::min(x1, width_); ++x)
        if (alpha >= 1)
          set(x, y, c);
        else
          blend(x, y, c, alpha);
  }

  /// The raw RGB bytes, 3 per pixel, rows top to bottom.
  [[nodiscard]] const std::vector<std::uint8_t>& pixels() const { return pixels_; }

 private:
  [[nodiscard]] std::size_t offset(int x, int y) const {
    return (static_cast<std::size_t>(y) * width_ + x) * 3;
  }

  int width_, height_;
  std::vector<std::uint8_t> pixels_;
};

/// CRC-32 (ISO-HDLC, as PNG chunks use); pass the previous result as `crc` to continue.
inline std::uint32_t crc32(const unsigned char* data, std::size_t size, std::uint32_t crc = 0) {
  return reflected_crc<0xEDB88320u>(data, size, crc);
}

/// Adler-32 (the zlib trailer); pass the previous result as `adler` to continue.
inline std::uint32_t adler32(const unsigned char* data, std::size_t size, std::uint32_t adler = 1) {
  std::uint32_t a = adler & 0xFFFF, b = adler >> 16;
  while (size > 0) {
    // 5552 bytes is the longest run whose sums cannot overflow 32 bits before the modulo.
    const std::size_t n = std::min<std::size_t>(size, 5552);
    for (std::size_t i = 0; i < n; ++i) {
      a += data[i];
      b += a;
    }
    a %= 65521;
    b %= 65521;
    data += n;
    size -= n;
  }
  return (b << 16) | a;
}

namespace png_detail {

inline void put_u32(std::vector<unsigned char>& out, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8)
    out.push_back(static_cast<unsigned char>(v >> shift));
}

inline void put_chunk(std::vector<unsigned char>& out, const char (&type)[5],
                      const std::vector<unsigned char>& data) {
  put_u32(out, static_cast<std::uint32_t>(data.size()));
  const std::size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  out.insert(out.end(), data.begin(), data.end());
  put_u32(out, crc32(out.data() + start, out.size() - start));  // covers type and data
}

}  // namespace png_detail

/// The image as PNG bytes: 8-bit RGB, no filtering, a zlib stream of stored deflate blocks.
inline std::vector<unsigned char> encode_png(const Image& image) {
  const auto w = static_cast<std::size_t>(image.width());
  const auto h = static_cast<std::size_t>(image.height());
  std::vector<unsigned char> raw;  // each row: filter type 0, then the pixels
  raw.reserve(h * (1 + 3 * w));
  const auto& px = image.pixels();
  for (std::size_t y = 0; y < h; ++y) {
    raw.push_back(0);
    raw.insert(raw.end(), px.begin() + y * 3 * w, px.begin() + (y + 1) * 3 * w);
  }

  std::vector<unsigned char> z{0x78, 0x01};  // deflate, 32K window, check bits: 0x7801 % 31 == 0
  z.reserve(raw.size() + raw.size() / 65535 * 5 + 16);
  for (std::size_t pos = 0; pos < raw.size(); pos += 65535) {
    const std::size_t len = std::min<std::size_t>(65535, raw.size() - pos);
    z.push_back(pos + len == raw.size() ? 1 : 0);  // BFINAL, BTYPE 00 (stored)
    z.push_back(static_cast<unsigned char>(len));
    z.push_back(static_cast<unsigned char>(len >> 8));
    z.push_back(static_cast<unsigned char>(~len));
    z.push_back(static_cast<unsigned char>(~len >> 8));
    z.insert(z.end(), raw.begin() + static_cast<std::ptrdiff_t>(pos),
             raw.begin() + static_cast<std::ptrdiff_t>(pos + len));
  }
  png_detail::put_u32(z, adler32(raw.data(), raw.size()));

  std::vector<unsigned char> ihdr;
  png_detail::put_u32(ihdr, static_cast<std::uint32_t>(w));
  png_detail::put_u32(ihdr, static_cast<std::uint32_t>(h));
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, 0});  // bit depth 8, colour type RGB, deflate, no interlace

  std::vector<unsigned char> png{0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  png_detail::put_chunk(png, "IHDR", ihdr);
  png_detail::put_chunk(png, "IDAT", z);
  png_detail::put_chunk(png, "IEND", {});
  return png;
}

/// Writes the PNG atomically (files::write_atomically: readers never see half a file, and a
/// failed write leaves the old one); throws IoError naming the path when it cannot be written.
inline void write_png(const Image& image, const std::string& path) {
  const std::vector<unsigned char> bytes = encode_png(image);
  files::write_atomically(
      path, std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

}  // namespace hyperx::viz

// Table-driven CRC-32 in its reflected form, the one both PNG chunks (CRC-32/ISO-HDLC,
// polynomial 0xEDB88320) and TFRecord files (CRC-32C, Castagnoli, 0x82F63B78) use.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace hyperx {

/// The 256-entry table of the reflected polynomial `poly`: t[n] is n shifted out over 8 bits.
template <std::uint32_t poly>
inline constexpr std::array<std::uint32_t, 256> crc_table = [] {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t n = 0; n < 256; ++n) {
    std::uint32_t c = n;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? poly ^ (c >> 1) : c >> 1;
    t[n] = c;
  }
  return t;
}();

/// The CRC of `size` bytes with initial and final XOR 0xFFFFFFFF; pass the previous result as
/// `crc` to continue over more bytes.
template <std::uint32_t poly>
std::uint32_t reflected_crc(const unsigned char* data, std::size_t size, std::uint32_t crc = 0) {
  crc = ~crc;
  for (std::size_t i = 0; i < size; ++i) crc = crc_table<poly>[(crc ^ data[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

}  // namespace hyperx

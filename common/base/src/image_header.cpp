#include "parallax/base/image_header.hpp"

#include <array>
#include <cstring>

namespace parallax {
namespace {

std::uint32_t be32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}

std::uint16_t be16(const std::uint8_t* p) {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}

}  // namespace

std::optional<PixelSize> png_size(const std::uint8_t* data, std::size_t size) {
  static constexpr std::array<std::uint8_t, 8> kSignature{0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  // signature (8) | IHDR length (4) | "IHDR" (4) | width (4) | height (4)
  if (data == nullptr || size < 24 || std::memcmp(data, kSignature.data(), kSignature.size()) != 0) return std::nullopt;
  if (std::memcmp(data + 12, "IHDR", 4) != 0) return std::nullopt;
  return PixelSize{be32(data + 16), be32(data + 20)};
}

std::optional<PixelSize> jpeg_size(const std::uint8_t* data, std::size_t size) {
  if (data == nullptr || size < 4 || data[0] != 0xFF || data[1] != 0xD8) return std::nullopt;
  std::size_t i = 2;
  while (i + 4 <= size) {
    if (data[i] != 0xFF) return std::nullopt;
    const std::uint8_t marker = data[i + 1];
    if (marker == 0xFF) {  // fill byte
      ++i;
      continue;
    }
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) {  // TEM, RSTn: no length
      i += 2;
      continue;
    }
    if (marker == 0xD9 || marker == 0xDA) return std::nullopt;  // EOI or scan data before a frame
    const std::size_t length = be16(data + i + 2);
    if (length < 2) return std::nullopt;
    const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
    if (sof) {
      // length (2) | precision (1) | height (2) | width (2)
      if (length < 7 || i + 9 > size) return std::nullopt;
      return PixelSize{be16(data + i + 7), be16(data + i + 5)};
    }
    i += 2 + length;
  }
  return std::nullopt;
}

}  // namespace parallax

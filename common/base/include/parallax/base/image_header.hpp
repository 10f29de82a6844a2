#pragma once
/// The pixel size an encoded image declares in its header, read without decoding it, so that
/// a receiver can refuse an image whose decoded size it would not hold before allocating it
/// (a 1.7 MB PNG can decode to 400 MB).
#include <cstddef>
#include <cstdint>
#include <optional>

namespace parallax {

struct PixelSize {
  std::int64_t width = 0;
  std::int64_t height = 0;
};

/// PNG: the IHDR chunk (the first chunk, by the PNG specification). Empty when `data` is not
/// a PNG signature followed by a whole IHDR.
std::optional<PixelSize> png_size(const std::uint8_t* data, std::size_t size);

/// JPEG: the first start-of-frame marker (SOF0..SOF15 except DHT, JPG and DAC), walking the
/// marker segments from SOI. Empty when no frame header is found within `data`.
std::optional<PixelSize> jpeg_size(const std::uint8_t* data, std::size_t size);

}  // namespace parallax

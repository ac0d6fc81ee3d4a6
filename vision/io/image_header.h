// The size an encoded picture declares in its header, read without decoding a single pixel, so
// that a picture too large to accept is refused before a decoder allocates or inflates anything.
#ifndef RECOGNITION_VISION_IO_IMAGE_HEADER_H_
#define RECOGNITION_VISION_IO_IMAGE_HEADER_H_

#include <cstdint>
#include <string_view>

#include "absl/status/statusor.h"

namespace vision {

struct ImageHeader {
  // "PNG", "JPEG", "WebP", "TIFF", "BMP" or "PNM"; a literal, valid for the life of the program.
  std::string_view format;
  int64_t width = 0;
  int64_t height = 0;
  // A tiled TIFF's tile size, else 0. The decoder buffers and fills whole tiles, and a tile may be
  // far larger than the picture, so it costs as much as a picture of that size.
  int64_t tile_width = 0;
  int64_t tile_height = 0;
};

// The format and pixel dimensions an encoded picture's header declares, read without decoding any
// pixel and without reading past `bytes`. INVALID_ARGUMENT if the bytes are not PNG, JPEG, WebP,
// TIFF, BMP or PNM (other formats are refused, not guessed at), or the header is truncated,
// inconsistent, or declares a zero size or a side above 2^31 - 1. A TIFF must also have at most 4
// samples per pixel and no depth (volumetric) tags, since those multiply the decoder's work.
absl::StatusOr<ImageHeader> ReadImageHeader(std::string_view bytes);

}  // namespace vision

#endif  // RECOGNITION_VISION_IO_IMAGE_HEADER_H_

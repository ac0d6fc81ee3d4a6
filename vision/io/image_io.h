// Turning bytes that arrive over the wire into 8-bit gray images the recognisers work on.
#ifndef RECOGNITION_VISION_IO_IMAGE_IO_H_
#define RECOGNITION_VISION_IO_IMAGE_IO_H_

#include <cstdint>
#include <string_view>

#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"

namespace vision {

// Decodes an encoded picture (PNG, JPEG, WebP, TIFF, BMP or PNM) into CV_8UC1. INVALID_ARGUMENT if
// the bytes are empty or in another format, if their header is truncated or inconsistent (see
// ReadImageHeader), if it declares more than `max_pixels` pixels (or TIFF tiles that large), or if
// the pixels do not decode to the size it declares. The size is checked from the header before any
// pixel is decoded, so a decompression bomb costs next to nothing. A JPEG's EXIF orientation is
// applied, so its width and height may come out swapped.
absl::StatusOr<cv::Mat> DecodeGray(std::string_view bytes, int64_t max_pixels);

enum class PixelLayout { kGray8, kBgr8, kRgb8, kBgra8 };

// Copies a raw frame into CV_8UC1. `stride` 0 means packed. INVALID_ARGUMENT if a size is zero, the
// frame has more than `max_pixels` pixels, the stride is shorter than a row, or `bytes` is too short.
absl::StatusOr<cv::Mat> GrayFromRaw(std::string_view bytes, PixelLayout layout, int width, int height,
                                    int stride, int64_t max_pixels);

}  // namespace vision

#endif  // RECOGNITION_VISION_IO_IMAGE_IO_H_

#include "vision/io/image_io.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "vision/io/image_header.h"

namespace vision {
namespace {

absl::Status CheckPixels(int64_t width, int64_t height, int64_t max_pixels) {
  if (width <= 0 || height <= 0) {
    return absl::InvalidArgumentError(absl::StrCat("image has zero size (", width, "x", height, ")"));
  }
  if (width * height > max_pixels) {
    return absl::InvalidArgumentError(absl::StrCat("image is ", width, "x", height, " = ",
                                                   width * height, " pixels, above the limit of ",
                                                   max_pixels));
  }
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<cv::Mat> DecodeGray(std::string_view bytes, int64_t max_pixels) {
  if (bytes.empty()) return absl::InvalidArgumentError("image is empty (0 bytes)");
  // OpenCV allocates and inflates whatever size the file declares (only JPEG can be shrunk while
  // decoding), so the size is bounded from the header before a decoder sees the bytes.
  const absl::StatusOr<ImageHeader> header = ReadImageHeader(bytes);
  if (!header.ok()) return header.status();
  if (absl::Status size = CheckPixels(header->width, header->height, max_pixels); !size.ok()) {
    return size;
  }
  if (header->tile_width * header->tile_height > max_pixels) {
    return absl::InvalidArgumentError(absl::StrCat(
        "image tiles are ", header->tile_width, "x", header->tile_height, " = ",
        header->tile_width * header->tile_height, " pixels, above the limit of ", max_pixels));
  }
  const cv::Mat buffer(1, static_cast<int>(bytes.size()), CV_8UC1,
                       const_cast<char*>(bytes.data()));
  cv::Mat gray;
  try {
    gray = cv::imdecode(buffer, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("image could not be decoded: ", e.what()));
  }
  if (gray.empty()) {
    return absl::InvalidArgumentError(
        absl::StrCat("image bytes (", bytes.size(), ") are not a picture this server can decode"));
  }
  // The bound above holds only if the decoder read the size we did. EXIF orientation may transpose
  // a JPEG, which keeps the pixel count.
  const bool as_declared = (gray.cols == header->width && gray.rows == header->height) ||
                           (gray.cols == header->height && gray.rows == header->width);
  if (!as_declared) {
    return absl::InvalidArgumentError(absl::StrCat("image header says ", header->width, "x",
                                                   header->height, ", pixels are ", gray.cols, "x",
                                                   gray.rows));
  }
  if (gray.depth() != CV_8U) gray.convertTo(gray, CV_8U, 1.0 / 256);
  return gray;
}

absl::StatusOr<cv::Mat> GrayFromRaw(std::string_view bytes, PixelLayout layout, int width, int height,
                                    int stride, int64_t max_pixels) {
  if (absl::Status size = CheckPixels(width, height, max_pixels); !size.ok()) return size;
  int channels = 1;
  int conversion = -1;
  switch (layout) {
    case PixelLayout::kGray8: channels = 1; break;
    case PixelLayout::kBgr8: channels = 3; conversion = cv::COLOR_BGR2GRAY; break;
    case PixelLayout::kRgb8: channels = 3; conversion = cv::COLOR_RGB2GRAY; break;
    case PixelLayout::kBgra8: channels = 4; conversion = cv::COLOR_BGRA2GRAY; break;
  }
  const int64_t row_bytes = static_cast<int64_t>(width) * channels;
  const int64_t step = stride == 0 ? row_bytes : stride;
  if (step < row_bytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("stride ", stride, " is shorter than a row (", row_bytes, " bytes)"));
  }
  const int64_t needed = step * (height - 1) + row_bytes;
  if (static_cast<int64_t>(bytes.size()) < needed) {
    return absl::InvalidArgumentError(absl::StrCat("raw image has ", bytes.size(), " bytes, needs ",
                                                   needed, " for ", width, "x", height));
  }
  const cv::Mat view(height, width, CV_8UC(channels), const_cast<char*>(bytes.data()),
                     static_cast<size_t>(step));
  cv::Mat gray;
  if (conversion < 0) {
    gray = view.clone();
  } else {
    cv::cvtColor(view, gray, conversion);
  }
  return gray;
}

}  // namespace vision

#include "server/image_input.h"

#include <limits>

#include "absl/strings/str_cat.h"
#include "vision/io/image_io.h"

namespace server {

namespace {

using recognition::v1::PixelFormat;

absl::StatusOr<vision::PixelLayout> LayoutFromProto(PixelFormat format) {
  switch (format) {
    case recognition::v1::PIXEL_FORMAT_GRAY8:
      return vision::PixelLayout::kGray8;
    case recognition::v1::PIXEL_FORMAT_BGR8:
      return vision::PixelLayout::kBgr8;
    case recognition::v1::PIXEL_FORMAT_RGB8:
      return vision::PixelLayout::kRgb8;
    case recognition::v1::PIXEL_FORMAT_BGRA8:
      return vision::PixelLayout::kBgra8;
    default:
      return absl::InvalidArgumentError(absl::StrCat("unsupported pixel format ", format));
  }
}

// Names the field in a vision error while keeping its code.
absl::Status InField(absl::string_view field, const absl::Status& status) {
  return absl::Status(status.code(), absl::StrCat(field, ": ", status.message()));
}

}  // namespace

absl::StatusOr<cv::Mat> GrayFromProto(const recognition::v1::Image& image, absl::string_view field,
                                      int64_t max_pixels) {
  absl::StatusOr<cv::Mat> gray;
  switch (image.source_case()) {
    case recognition::v1::Image::kEncoded:
      if (image.encoded().data().empty()) {
        return absl::InvalidArgumentError(absl::StrCat(field, ".encoded.data is empty"));
      }
      gray = vision::DecodeGray(image.encoded().data(), max_pixels);
      break;
    case recognition::v1::Image::kRaw: {
      const auto& raw = image.raw();
      absl::StatusOr<vision::PixelLayout> layout = LayoutFromProto(raw.format());
      if (!layout.ok()) return InField(absl::StrCat(field, ".raw.format"), layout.status());
      constexpr uint32_t kIntMax = std::numeric_limits<int>::max();
      if (raw.width() > kIntMax || raw.height() > kIntMax || raw.stride() > kIntMax) {
        return absl::InvalidArgumentError(
            absl::StrCat(field, ".raw: width, height or stride too large"));
      }
      gray = vision::GrayFromRaw(raw.data(), *layout, static_cast<int>(raw.width()),
                                 static_cast<int>(raw.height()), static_cast<int>(raw.stride()),
                                 max_pixels);
      break;
    }
    default:
      return absl::InvalidArgumentError(absl::StrCat(field, " is required (encoded or raw)"));
  }
  if (!gray.ok()) return InField(field, gray.status());
  return gray;
}

}  // namespace server

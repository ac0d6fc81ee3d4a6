// Turns the API's Image message into the gray picture vision works on. Internal to the service: it
// brings OpenCV's core header with it.
#ifndef RECOGNITION_SERVER_IMAGE_INPUT_H_
#define RECOGNITION_SERVER_IMAGE_INPUT_H_

#include <cstdint>
#include "absl/strings/string_view.h"

#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "recognition/v1/recognition.pb.h"

namespace server {

// Decodes `image` (encoded or raw) into CV_8UC1. INVALID_ARGUMENT, naming `field`, if it is
// missing, empty, unreadable, inconsistent or larger than `max_pixels`.
absl::StatusOr<cv::Mat> GrayFromProto(const recognition::v1::Image& image, absl::string_view field,
                                      int64_t max_pixels);

}  // namespace server

#endif  // RECOGNITION_SERVER_IMAGE_INPUT_H_

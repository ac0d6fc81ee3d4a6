// CalibrateHandEye: converts the request (robot poses, target poses or pictures of the target),
// finds the target in each picture and calls vision's hand-eye solver. Internal to the service;
// stateless (nothing is stored).
#ifndef RECOGNITION_SERVER_HAND_EYE_CALIBRATION_H_
#define RECOGNITION_SERVER_HAND_EYE_CALIBRATION_H_

#include <cstdint>

#include "absl/status/status.h"
#include "recognition/v1/recognition.pb.h"
#include "vision/stop.h"

namespace server {

// At most this many stations a call: the solver uses every pair of them.
inline constexpr int kMaxHandEyeStations = 1000;

// Fills `response` from `request`. INVALID_ARGUMENT naming the field for: fewer than 3 or more
// than kMaxHandEyeStations stations, a station without its robot pose or its view, a pose that is
// not a rigid motion, picture stations without a valid target or intrinsics, a picture that does
// not decode or exceeds `max_image_pixels`, fewer than 3 stations left once pictures without the
// target are skipped, and whatever vision::CalibrateHandEye refuses (degenerate or inconsistent
// motion). CANCELLED when `stop` fires between pictures.
absl::Status CalibrateHandEye(const recognition::v1::CalibrateHandEyeRequest& request,
                              int64_t max_image_pixels, const vision::StopRequested& stop,
                              recognition::v1::CalibrateHandEyeResponse& response);

}  // namespace server

#endif  // RECOGNITION_SERVER_HAND_EYE_CALIBRATION_H_

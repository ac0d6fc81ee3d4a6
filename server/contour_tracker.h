// TrackStream's contour mode: vision::ContourTracker (attention + snake, Denzler et al. section 4)
// behind the stream's FrameTracker interface. Needs no object and no store. Internal to the
// service.
#ifndef RECOGNITION_SERVER_CONTOUR_TRACKER_H_
#define RECOGNITION_SERVER_CONTOUR_TRACKER_H_

#include <cstdint>
#include <memory>

#include "absl/status/statusor.h"
#include "recognition/v1/recognition.pb.h"
#include "server/model_family.h"

namespace server {

// A tracker for a stream whose first message set mode CONTOUR. INVALID_ARGUMENT when that message
// also names an object, a version, an initial pose or a re-detection period (they belong to object
// mode).
absl::StatusOr<std::unique_ptr<FrameTracker>> StartContourTracking(
    const recognition::v1::TrackRequest& first, int64_t max_image_pixels);

}  // namespace server

#endif  // RECOGNITION_SERVER_CONTOUR_TRACKER_H_

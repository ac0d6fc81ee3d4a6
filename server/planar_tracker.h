// TrackStream for planar objects learned with a CAD model: the edge tracker follows the CAD model,
// planar recognition (and the pose from its homography) finds it at the start and after loss.
// Internal to the service.
#ifndef RECOGNITION_SERVER_PLANAR_TRACKER_H_
#define RECOGNITION_SERVER_PLANAR_TRACKER_H_

#include <cstdint>
#include <memory>
#include <optional>

#include "absl/status/statusor.h"
#include "recognition/v1/recognition.pb.h"
#include "server/model_family.h"
#include "vision/planar/planar_model.h"
#include "vision/planar/planar_recognizer.h"
#include "vision/tracking/cad_model.h"

namespace server {

// The CAD model `model` was learned with, parsed; nullopt when it has none edge tracking follows
// (no CAD model, or not a .cao). FAILED_PRECONDITION when the stored text does not parse.
absl::StatusOr<std::optional<vision::CadModel>> StoredCadModel(const vision::PlanarModel& model);

// A tracker of the catalogue's single entry (a planar model with a CAD model and its 4 CAD
// correspondences) for the stream `first` opens. INVALID_ARGUMENT for missing or bad intrinsics or
// initial pose or detection mode; FAILED_PRECONDITION when the model has no (readable) CAD model.
// Detections beside the tracking (first.detection, the default) pass `admit`; one it turns away
// counts as none.
absl::StatusOr<std::unique_ptr<FrameTracker>> MakePlanarFrameTracker(
    std::shared_ptr<const vision::PlanarCatalogue> catalogue,
    const recognition::v1::TrackRequest& first, int64_t max_image_pixels, AdmitStreamWork admit);

}  // namespace server

#endif  // RECOGNITION_SERVER_PLANAR_TRACKER_H_

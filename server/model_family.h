// One model family (planar images, shapes, ...) as the service sees it. The service settles names,
// versions, the catalogue and admission, then hands the request to the family its source or input
// selects: the family converts messages to vision's types, calls vision and converts back. Adding a
// model kind adds a family, not a branch in recognition_service.cc.
#ifndef RECOGNITION_SERVER_MODEL_FAMILY_H_
#define RECOGNITION_SERVER_MODEL_FAMILY_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "recognition/v1/recognition.pb.h"
#include "server/admission_gate.h"
#include "server/model_cache.h"
#include "store/model_store.h"
#include "vision/stop.h"

namespace server {

// Input limits every family applies.
struct InputLimits {
  int64_t max_image_pixels = 40'000'000;  // decoded images and depth images
  int64_t max_cloud_points = 5'000'000;   // clouds on the wire or in files
};

// What a family's recognition call works with. The references outlive the call.
struct FamilyCall {
  store::ModelStore& store;
  ModelCache& cache;
  const InputLimits& limits;
  const vision::StopRequested& stop;  // the call's deadline and cancellation
};

// Lets a stream's work beside its frames (a background detection) through the admission gate the
// frames pass, until the stream's deadline: a ticket, or the gate's refusal. Valid while the
// stream lasts.
using AdmitStreamWork =
    std::function<absl::StatusOr<AdmissionGate::Ticket>(const vision::StopRequested& stop)>;

// One object followed through one TrackStream. Not thread-safe: one per stream.
class FrameTracker {
 public:
  virtual ~FrameTracker() = default;

  // Tracks the object in `frame`, filling `response`'s state, pose, contour, quality,
  // residual_px and detected; `frames_dropped` of the stream came since the last frame given and
  // were dropped (the object may have moved farther). INVALID_ARGUMENT for a frame that cannot be
  // used (unreadable, or not the size of the stream's first frame): the stream reports it and
  // goes on; CANCELLED when `stop` asks; other errors end the stream.
  virtual absl::Status Track(const recognition::v1::Image& frame, int frames_dropped,
                             const vision::StopRequested& stop,
                             recognition::v1::TrackResponse& response) = 0;
};

class ModelFamily {
 public:
  virtual ~ModelFamily() = default;

  // The store's kind of this family's objects, e.g. "planar_zernike".
  virtual std::string_view kind() const = 0;
  // The store's method this server decodes; models stored with another are FAILED_PRECONDITION.
  virtual std::string_view method() const = 0;

  // Whether this family learns from sources of this kind.
  virtual bool LearnsFrom(recognition::v1::LearnObjectRequest::SourceCase source) const = 0;
  // Checks `request`'s source without heavy work (before admission): INVALID_ARGUMENT saying what
  // to fix.
  virtual absl::Status CheckSource(const recognition::v1::LearnObjectRequest& request) const = 0;
  // Learns the model to store from `request`'s source (checked by CheckSource). CANCELLED if
  // `stop` asks.
  virtual absl::StatusOr<store::NewModel> Learn(const recognition::v1::LearnObjectRequest& request,
                                                const InputLimits& limits,
                                                const vision::StopRequested& stop) const = 0;

  // Whether this family recognises in inputs of this kind.
  virtual bool Accepts(recognition::v1::RecognizeRequest::InputCase input) const = 0;
  // Checks `request`'s options without heavy work: INVALID_ARGUMENT saying what to fix.
  virtual absl::Status CheckRecognize(const recognition::v1::RecognizeRequest& request) const = 0;
  // Recognises `entries` (this family's latest versions, in id order) in `request`'s input. Adds
  // the present instances (best first) and one absent detection per entry with none; sets the
  // timings except total_ms. `max_instances` is already resolved (> 0).
  virtual absl::Status Recognize(const FamilyCall& call,
                                 const std::vector<store::CatalogueEntry>& entries,
                                 const recognition::v1::RecognizeRequest& request,
                                 uint32_t max_instances,
                                 recognition::v1::RecognizeResponse& response) const = 0;

  // The 6D pose of `entry`'s object in `request`'s input: the best instance in `detection`, every
  // present one (at most `max_instances`, resolved) in `instances`; sets the timings except
  // total_ms.
  virtual absl::Status EstimatePose(const FamilyCall& call, const store::CatalogueEntry& entry,
                                    const recognition::v1::EstimatePoseRequest& request,
                                    uint32_t max_instances,
                                    recognition::v1::EstimatePoseResponse& response) const = 0;

  // A tracker of `entry`'s object for the stream `first` opens (its intrinsics, initial pose and
  // options; its frame, if any, is not processed here). INVALID_ARGUMENT for bad options,
  // FAILED_PRECONDITION when the object cannot be tracked (e.g. it has no CAD model). Work the
  // tracker does beside the frames passes `admit`.
  virtual absl::StatusOr<std::unique_ptr<FrameTracker>> StartTracking(
      const FamilyCall& call, const store::CatalogueEntry& entry,
      const recognition::v1::TrackRequest& first, AdmitStreamWork admit) const = 0;
};

// Names `entry` (id, name, version) in `detection`.
void SetObjectRef(const store::CatalogueEntry& entry, recognition::v1::Detection& detection);

// Writes a camera-frame pose, row-major.
void PoseToProto(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation,
                 recognition::v1::Pose& out);

}  // namespace server

#endif  // RECOGNITION_SERVER_MODEL_FAMILY_H_

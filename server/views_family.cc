#include "server/views_family.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/camera_input.h"
#include "server/image_input.h"
#include "vision/views/em_learning.h"
#include "vision/views/point_features.h"
#include "vision/views/views_matcher.h"
#include "vision/views/views_model.h"

namespace server {

namespace rv1 = recognition::v1;

namespace {

using Clock = std::chrono::steady_clock;

constexpr char kFamily[] = "views";
// A learning request carries at most this many views (each is an image to decode).
constexpr int kMaxViews = 1000;
// An upper bound on the pose hypotheses one match examines (rotations x depths x image cells at
// the default ViewsMatchOptions: ~3e5), for the score's false-alarm count.
constexpr double kPoseHypotheses = 1e6;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// The point features of one picture and the camera that took it.
struct ImagePoints {
  vision::PinholeCamera camera;
  std::vector<Eigen::Vector2d> points;
};

absl::StatusOr<ImagePoints> PointsOf(const rv1::Image& image, const std::string& image_field,
                                     const rv1::CameraIntrinsics& intrinsics,
                                     const std::string& intrinsics_field, int64_t max_pixels) {
  absl::StatusOr<cv::Mat> gray = GrayFromProto(image, image_field, max_pixels);
  if (!gray.ok()) return gray.status();
  absl::StatusOr<vision::PinholeCamera> camera =
      CameraFromProto(intrinsics, intrinsics_field, gray->cols, gray->rows);
  if (!camera.ok()) return camera.status();
  absl::StatusOr<std::vector<Eigen::Vector2d>> points = vision::DetectPointFeatures(*gray);
  if (!points.ok()) return points.status();
  return ImagePoints{*camera, *std::move(points)};
}

// The likelihood ratio against background as a significance in [0, 1], as the planar score:
// under the background hypothesis P(ratio >= e^s) <= e^-s, so with kPoseHypotheses tried the
// expected false alarms are at most kPoseHypotheses e^-s, and score = 1 / (1 + that).
double Significance(double log_likelihood_ratio) {
  return 1.0 / (1.0 + kPoseHypotheses * std::exp(-std::min(log_likelihood_ratio, 700.0)));
}

void DetectionToProto(const vision::ViewsDetection& d, const vision::ViewsModel& model,
                      const vision::PinholeCamera& camera, size_t observed,
                      const store::CatalogueEntry& entry, rv1::Detection& out) {
  SetObjectRef(entry, out);
  out.set_present(d.present);
  out.set_score(Significance(d.score));
  out.set_inliers(static_cast<uint32_t>(std::lround(std::max(0.0, d.explained_points))));
  out.set_matches(static_cast<uint32_t>(observed));
  if (!d.present) return;
  PoseToProto(d.camera_from_object.rotation(), d.camera_from_object.translation(),
              *out.mutable_pose());
  // The outline: the convex hull of the features' projections.
  std::vector<cv::Point2f> projected;
  for (const vision::ViewsFeature& f : model.features) {
    const Eigen::Vector3d p = d.camera_from_object * f.mean;
    if (p.z() <= 0) continue;
    const Eigen::Vector2d pixel = camera.Project(p);
    projected.emplace_back(static_cast<float>(pixel.x()), static_cast<float>(pixel.y()));
  }
  if (projected.size() < 3) return;
  std::vector<cv::Point2f> hull;
  cv::convexHull(projected, hull);
  for (const cv::Point2f& p : hull) {
    rv1::Point2& q = *out.add_outline();
    q.set_x(p.x);
    q.set_y(p.y);
  }
}

size_t ModelBytes(const vision::ViewsModel& model) {
  return sizeof(model) + model.features.size() * sizeof(vision::ViewsFeature);
}

absl::StatusOr<std::shared_ptr<const vision::ViewsModel>> Model(
    const FamilyCall& call, const store::CatalogueEntry& entry) {
  return CachedModel<vision::ViewsModel>(call.cache, call.store, entry, kFamily,
                                         vision::DecodeViewsModel, ModelBytes);
}

// The points of a Recognize or EstimatePose request's image, timed as features_ms.
template <typename Request>
absl::StatusOr<ImagePoints> QueryPoints(const Request& request, const InputLimits& limits,
                                        rv1::Timings& timings) {
  if (!request.has_intrinsics()) {
    return absl::InvalidArgumentError(
        "intrinsics is required: views models are matched through the camera's projection (set "
        "object_ids to planar objects only to recognise without it)");
  }
  const Clock::time_point start = Clock::now();
  absl::StatusOr<ImagePoints> seen = PointsOf(request.image(), "image", request.intrinsics(),
                                              "intrinsics", limits.max_image_pixels);
  timings.set_features_ms(MsSince(start));
  return seen;
}

class ViewsFamily final : public ModelFamily {
 public:
  std::string_view kind() const override { return "views_gmm"; }
  std::string_view method() const override { return vision::kViewsModelMethod; }

  bool LearnsFrom(rv1::LearnObjectRequest::SourceCase source) const override {
    return source == rv1::LearnObjectRequest::kViews;
  }

  absl::Status CheckSource(const rv1::LearnObjectRequest& request) const override {
    const rv1::ViewsSource& views = request.views();
    if (views.views_size() < vision::kMinLearningViews || views.views_size() > kMaxViews) {
      return absl::InvalidArgumentError(
          absl::StrCat("views: ", vision::kMinLearningViews, " to ", kMaxViews,
                       " posed views are needed, got ", views.views_size()));
    }
    for (int i = 0; i < views.views_size(); ++i) {
      const rv1::PosedView& v = views.views(i);
      if (v.image().source_case() == rv1::Image::SOURCE_NOT_SET) {
        return absl::InvalidArgumentError(absl::StrCat("views[", i, "].image is required"));
      }
      if (!v.has_camera_from_object()) {
        return absl::InvalidArgumentError(
            absl::StrCat("views[", i, "].camera_from_object is required"));
      }
      if (!v.has_intrinsics()) {
        return absl::InvalidArgumentError(absl::StrCat("views[", i, "].intrinsics is required"));
      }
    }
    return absl::OkStatus();
  }

  absl::StatusOr<store::NewModel> Learn(const rv1::LearnObjectRequest& request,
                                        const InputLimits& limits,
                                        const vision::StopRequested& stop) const override {
    const rv1::ViewsSource& source = request.views();
    std::vector<vision::PosedPoints> views;
    size_t points = 0;
    for (int i = 0; i < source.views_size(); ++i) {
      if (stop()) return absl::CancelledError("learning stopped");
      const rv1::PosedView& v = source.views(i);
      absl::StatusOr<vision::SE3> pose =
          PoseFromProto(v.camera_from_object(), absl::StrCat("views[", i, "].camera_from_object"));
      if (!pose.ok()) return pose.status();
      absl::StatusOr<ImagePoints> seen =
          PointsOf(v.image(), absl::StrCat("views[", i, "].image"), v.intrinsics(),
                   absl::StrCat("views[", i, "].intrinsics"), limits.max_image_pixels);
      if (!seen.ok()) return seen.status();
      points += seen->points.size();
      views.push_back({*pose, seen->camera, std::move(seen->points)});
    }
    const vision::EmOptions options;
    absl::StatusOr<vision::ViewsModel> model = vision::LearnViewsModel(views, options, stop);
    if (!model.ok()) return model.status();

    store::NewModel stored;
    stored.method = std::string(vision::kViewsModelMethod);
    stored.parameters = absl::StrFormat("pixel_sigma=%g min_support_fraction=%g",
                                        options.pixel_sigma, options.min_support_fraction);
    stored.summary = absl::StrFormat("views=%d points=%zu features=%zu background=%.2f size_m=%.4g",
                                     source.views_size(), points, model->features.size(),
                                     model->background_weight, model->size);
    stored.blob = vision::EncodeViewsModel(*model);
    return stored;
  }

  bool Accepts(rv1::RecognizeRequest::InputCase input) const override {
    return input == rv1::RecognizeRequest::kImage;
  }

  absl::Status CheckRecognize(const rv1::RecognizeRequest& request) const override {
    return absl::OkStatus();
  }

  absl::Status Recognize(const FamilyCall& call, const std::vector<store::CatalogueEntry>& entries,
                         const rv1::RecognizeRequest& request, uint32_t max_instances,
                         rv1::RecognizeResponse& response) const override {
    rv1::Timings& timings = *response.mutable_timings();
    absl::StatusOr<ImagePoints> seen = QueryPoints(request, call.limits, timings);
    if (!seen.ok()) return seen.status();

    const Clock::time_point start = Clock::now();
    std::vector<std::shared_ptr<const vision::ViewsModel>> models;
    std::vector<const store::CatalogueEntry*> kept;
    for (const store::CatalogueEntry& e : entries) {
      absl::StatusOr<std::shared_ptr<const vision::ViewsModel>> model = Model(call, e);
      if (!model.ok()) return model.status();
      if (*model == nullptr) continue;  // deleted meanwhile
      models.push_back(*std::move(model));
      kept.push_back(&e);
    }
    std::vector<const vision::ViewsModel*> pointers;
    for (const auto& m : models) pointers.push_back(m.get());
    absl::StatusOr<vision::ViewsClassification> found =
        vision::ClassifyViews(pointers, seen->camera, seen->points, {}, call.stop);
    if (!found.ok()) return found.status();
    timings.set_match_ms(MsSince(start));

    // One instance at most per model; present ones first, best first.
    std::vector<size_t> order(kept.size());
    for (size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      const vision::ViewsDetection &da = found->detections[a], &db = found->detections[b];
      if (da.present != db.present) return da.present;
      return da.present && da.score > db.score;
    });
    for (size_t i : order) {
      DetectionToProto(found->detections[i], *models[i], seen->camera, seen->points.size(),
                       *kept[i], *response.add_detections());
    }
    return absl::OkStatus();
  }

  absl::Status EstimatePose(const FamilyCall& call, const store::CatalogueEntry& entry,
                            const rv1::EstimatePoseRequest& request, uint32_t max_instances,
                            rv1::EstimatePoseResponse& response) const override {
    if (!request.has_image()) {
      return absl::InvalidArgumentError("views objects are posed in an image, not a 3D input");
    }
    rv1::Timings& timings = *response.mutable_timings();
    absl::StatusOr<ImagePoints> seen = QueryPoints(request, call.limits, timings);
    if (!seen.ok()) return seen.status();
    absl::StatusOr<std::shared_ptr<const vision::ViewsModel>> model = Model(call, entry);
    if (!model.ok()) return model.status();
    if (*model == nullptr) return absl::NotFoundError("deleted meanwhile");
    const Clock::time_point start = Clock::now();
    absl::StatusOr<vision::ViewsDetection> found =
        vision::MatchViewsModel(**model, seen->camera, seen->points, {}, call.stop);
    if (!found.ok()) return found.status();
    timings.set_match_ms(MsSince(start));
    DetectionToProto(*found, **model, seen->camera, seen->points.size(), entry,
                     *response.mutable_detection());
    if (found->present) *response.add_instances() = response.detection();
    return absl::OkStatus();
  }

  absl::StatusOr<std::unique_ptr<FrameTracker>> StartTracking(
      const FamilyCall& call, const store::CatalogueEntry& entry, const rv1::TrackRequest& first,
      AdmitStreamWork admit) const override {
    return absl::UnimplementedError(
        "tracking views objects is not built yet: TrackStream follows planar objects learned "
        "with a CAD model, or whatever moves in mode CONTOUR");
  }
};

}  // namespace

std::unique_ptr<ModelFamily> MakeViewsFamily() { return std::make_unique<ViewsFamily>(); }

}  // namespace server

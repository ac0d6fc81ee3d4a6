#include "server/shape_family.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <string>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/string_view.h"
#include "vision/shape/ppf_matcher.h"
#include "vision/shape/ppf_model.h"
#include "vision/shape/shape_input.h"

namespace server {

namespace rv1 = recognition::v1;

namespace {

using Clock = std::chrono::steady_clock;

constexpr char kFamily[] = "shape";

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// The file format of `file`, or INVALID_ARGUMENT naming `field`.
absl::StatusOr<vision::ShapeFileFormat> FileFormat(const rv1::Mesh& file, absl::string_view field) {
  switch (file.format()) {
    case rv1::MESH_FORMAT_PLY: return vision::ShapeFileFormat::kPly;
    case rv1::MESH_FORMAT_OBJ: return vision::ShapeFileFormat::kObj;
    case rv1::MESH_FORMAT_STL: return vision::ShapeFileFormat::kStl;
    case rv1::MESH_FORMAT_PCD: return vision::ShapeFileFormat::kPcd;
    case rv1::MESH_FORMAT_CAO:
      return absl::InvalidArgumentError(absl::StrCat(
          field, ".format: CAO files are for edge tracking; send a PLY, OBJ, STL or PCD surface"));
    default:
      return absl::InvalidArgumentError(
          absl::StrCat(field, ".format is required: PLY, OBJ, STL or PCD"));
  }
}

// Metres per unit of `file`, or INVALID_ARGUMENT naming `field`.
absl::StatusOr<double> FileUnit(const rv1::Mesh& file, absl::string_view field) {
  if (!std::isfinite(file.unit_m()) || file.unit_m() < 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        field, ".unit_m must be 0 (metres) or a positive number of metres, got ", file.unit_m()));
  }
  return file.unit_m() == 0 ? 1.0 : file.unit_m();
}

absl::Status CheckFile(const rv1::Mesh& file, absl::string_view field) {
  if (file.data().empty()) return absl::InvalidArgumentError(absl::StrCat(field, ".data is empty"));
  if (absl::Status s = FileFormat(file, field).status(); !s.ok()) return s;
  return FileUnit(file, field).status();
}

// The cloud a 3D file holds, in metres and of plausible extent.
absl::StatusOr<vision::OrientedCloud> CloudFromFile(const rv1::Mesh& file, absl::string_view field,
                                                    const InputLimits& limits,
                                                    const vision::StopRequested& stop,
                                                    vision::ShapeFileSummary* summary) {
  absl::StatusOr<vision::ShapeFileFormat> format = FileFormat(file, field);
  if (!format.ok()) return format.status();
  absl::StatusOr<double> unit = FileUnit(file, field);
  if (!unit.ok()) return unit.status();
  vision::ShapeFileLimits file_limits;
  file_limits.max_points = limits.max_cloud_points;
  absl::StatusOr<vision::ShapeFile> read =
      vision::ReadShapeFile(file.data(), *format, *unit, file_limits, stop);
  if (!read.ok()) {
    if (absl::IsCancelled(read.status())) return read.status();
    return absl::InvalidArgumentError(absl::StrCat(field, ": ", read.status().message()));
  }
  if (summary != nullptr) *summary = read->summary;
  return std::move(read->cloud);
}

// The scene of a Recognize or EstimatePose input, camera frame, metres. Exactly one of the three
// is non-null.
absl::StatusOr<vision::OrientedCloud> SceneCloud(const rv1::PointCloud* cloud,
                                                 const rv1::DepthImage* depth,
                                                 const rv1::Mesh* file, const InputLimits& limits,
                                                 const vision::StopRequested& stop) {
  absl::StatusOr<vision::OrientedCloud> scene;
  if (cloud != nullptr) {
    scene = vision::CloudFromPacked(cloud->xyz(), cloud->normals(), "cloud",
                                    limits.max_cloud_points);
  } else if (depth != nullptr) {
    vision::DepthImageView view;
    switch (depth->encoding()) {
      case rv1::DEPTH_ENCODING_UINT16_MM:
        view.encoding = vision::DepthEncoding::kUint16Millimetres;
        break;
      case rv1::DEPTH_ENCODING_FLOAT32_M:
        view.encoding = vision::DepthEncoding::kFloat32Metres;
        break;
      default:
        return absl::InvalidArgumentError("depth.encoding is required: UINT16_MM or FLOAT32_M");
    }
    const rv1::CameraIntrinsics& k = depth->intrinsics();
    if (std::any_of(k.distortion().begin(), k.distortion().end(),
                    [](double d) { return d != 0; })) {
      return absl::InvalidArgumentError(
          "depth.intrinsics.distortion: send an undistorted depth image (distortion all zero)");
    }
    if (depth->width() > (1u << 16) || depth->height() > (1u << 16)) {
      return absl::InvalidArgumentError(absl::StrCat("depth is ", depth->width(), "x",
                                                     depth->height(), "; at most 65536 a side"));
    }
    view.width = static_cast<int>(depth->width());
    view.height = static_cast<int>(depth->height());
    view.stride = depth->stride();
    view.data = depth->data();
    view.fx = k.fx();
    view.fy = k.fy();
    view.cx = k.cx();
    view.cy = k.cy();
    scene = vision::CloudFromDepth(view, "depth", limits.max_image_pixels);
  } else {
    scene = CloudFromFile(*file, "cloud_file", limits, stop, nullptr);
  }
  if (!scene.ok()) return scene.status();
  if (absl::Status s = vision::CheckMetricExtent(*scene, "the scene"); !s.ok()) return s;
  return scene;
}

// The scene of a Recognize or EstimatePose request; the time it took in `timings`.
template <typename Request>
absl::StatusOr<vision::OrientedCloud> DecodeScene(const Request& request, const FamilyCall& call,
                                                  rv1::Timings& timings) {
  const Clock::time_point start = Clock::now();
  absl::StatusOr<vision::OrientedCloud> scene =
      SceneCloud(request.has_cloud() ? &request.cloud() : nullptr,
                 request.has_depth() ? &request.depth() : nullptr,
                 request.has_cloud_file() ? &request.cloud_file() : nullptr, call.limits,
                 call.stop);
  timings.set_decode_ms(MsSince(start));
  return scene;
}

// The model's sampled points and normals placed by `pose`, packed as on the wire.
void PlacedPointsToProto(const vision::PpfModel& model, const vision::RigidPose& pose,
                         rv1::PointCloud& out) {
  const Eigen::Matrix3f r = pose.rotation.cast<float>();
  const Eigen::Vector3f t = pose.translation.cast<float>();
  std::string& xyz = *out.mutable_xyz();
  std::string& normals = *out.mutable_normals();
  const size_t n = model.points.points.size();
  xyz.resize(n * 3 * sizeof(float));
  normals.resize(model.points.normals.size() * 3 * sizeof(float));
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f p = r * model.points.points[i] + t;
    std::memcpy(xyz.data() + i * 3 * sizeof(float), p.data(), 3 * sizeof(float));
  }
  for (size_t i = 0; i < model.points.normals.size(); ++i) {
    const Eigen::Vector3f q = r * model.points.normals[i];
    std::memcpy(normals.data() + i * 3 * sizeof(float), q.data(), 3 * sizeof(float));
  }
}

void DetectionToProto(const vision::ShapeDetection& d, const store::CatalogueEntry& entry,
                      rv1::Detection& out) {
  SetObjectRef(entry, out);
  out.set_score(d.score);
  out.set_present(d.present);
  out.set_instance(d.present ? static_cast<uint32_t>(d.instance) : 0);
  PoseToProto(d.pose.rotation, d.pose.translation, *out.mutable_pose());
  out.set_inliers(static_cast<uint32_t>(std::max(0, d.supported_points)));
  out.set_matches(static_cast<uint32_t>(std::max(0, d.visible_points)));
}

absl::StatusOr<std::shared_ptr<const vision::PpfModel>> Model(const FamilyCall& call,
                                                              const store::CatalogueEntry& entry) {
  return CachedModel<vision::PpfModel>(call.cache, call.store, entry, kFamily,
                                       vision::DecodePpfModel, vision::PpfModelMemoryBytes);
}

// One model's search, its timings added to `timings`.
absl::StatusOr<vision::ShapeRecognition> Search(const vision::PpfModel& model,
                                                const vision::OrientedCloud& scene,
                                                uint32_t max_instances, const FamilyCall& call,
                                                rv1::Timings& timings) {
  vision::PpfMatchOptions options;
  options.max_instances = static_cast<int>(max_instances);
  absl::StatusOr<vision::ShapeRecognition> found =
      vision::RecognizeShape(model, scene, options, call.stop);
  if (!found.ok()) return found.status();
  timings.set_features_ms(timings.features_ms() + found->timings.prepare_ms);
  timings.set_match_ms(timings.match_ms() + found->timings.vote_ms);
  timings.set_verify_ms(timings.verify_ms() + found->timings.refine_ms +
                        found->timings.verify_ms);
  return found;
}

class ShapeFamily final : public ModelFamily {
 public:
  std::string_view kind() const override { return "shape_ppf"; }
  std::string_view method() const override { return vision::kShapeModelMethod; }

  bool LearnsFrom(rv1::LearnObjectRequest::SourceCase source) const override {
    return source == rv1::LearnObjectRequest::kShape;
  }

  absl::Status CheckSource(const rv1::LearnObjectRequest& request) const override {
    const rv1::ShapeSource& shape = request.shape();
    switch (shape.shape_case()) {
      case rv1::ShapeSource::kMesh: return CheckFile(shape.mesh(), "shape.mesh");
      case rv1::ShapeSource::kCloud:
        if (shape.cloud().xyz().empty()) {
          return absl::InvalidArgumentError("shape.cloud.xyz is empty");
        }
        return absl::OkStatus();
      default: return absl::InvalidArgumentError("shape needs a mesh or a cloud");
    }
  }

  absl::StatusOr<store::NewModel> Learn(const rv1::LearnObjectRequest& request,
                                        const InputLimits& limits,
                                        const vision::StopRequested& stop) const override {
    const rv1::ShapeSource& shape = request.shape();
    vision::ShapeFileSummary file;
    absl::StatusOr<vision::OrientedCloud> cloud;
    if (shape.has_mesh()) {
      cloud = CloudFromFile(shape.mesh(), "shape.mesh", limits, stop, &file);
    } else {
      int64_t dropped = 0;
      cloud = vision::CloudFromPacked(shape.cloud().xyz(), shape.cloud().normals(), "shape.cloud",
                                      limits.max_cloud_points, &dropped);
      if (cloud.ok()) {
        file.points_read = static_cast<int64_t>(cloud->points.size()) + dropped;
        file.dropped_invalid = dropped;
        file.has_normals = !cloud->normals.empty();
      }
    }
    if (!cloud.ok()) return cloud.status();
    if (absl::Status s = vision::CheckMetricExtent(*cloud, "the shape"); !s.ok()) return s;
    const vision::PpfOptions options;
    absl::StatusOr<vision::PpfModel> model = vision::LearnPpfModel(*cloud, options, stop);
    if (!model.ok()) return model.status();

    store::NewModel stored;
    stored.method = std::string(vision::kShapeModelMethod);
    stored.parameters = absl::StrFormat("sampling_distance=%g angle_steps=%d",
                                        options.sampling_distance, options.angle_steps);
    stored.summary = absl::StrFormat(
        "points=%d faces=%d dropped=%d normals=%s sampled=%d diameter_m=%.4g symmetries=%d%s",
        file.points_read, file.faces, file.dropped_invalid,
        model->normals_estimated ? "estimated"
        : file.normals_normalised > 0
            ? absl::StrCat("normalised:", file.normals_normalised)
            : std::string("file"),
        model->points.points.size(), model->diameter, model->symmetries.size(),
        model->continuous_symmetry ? "+continuous" : "");
    stored.blob = vision::EncodePpfModel(*model);
    return stored;
  }

  bool Accepts(rv1::RecognizeRequest::InputCase input) const override {
    return input == rv1::RecognizeRequest::kCloud || input == rv1::RecognizeRequest::kDepth ||
           input == rv1::RecognizeRequest::kCloudFile;
  }

  absl::Status CheckRecognize(const rv1::RecognizeRequest& request) const override {
    if (request.has_cloud_file()) return CheckFile(request.cloud_file(), "cloud_file");
    return absl::OkStatus();
  }

  absl::Status Recognize(const FamilyCall& call, const std::vector<store::CatalogueEntry>& entries,
                         const rv1::RecognizeRequest& request, uint32_t max_instances,
                         rv1::RecognizeResponse& response) const override {
    rv1::Timings& timings = *response.mutable_timings();
    absl::StatusOr<vision::OrientedCloud> scene = DecodeScene(request, call, timings);
    if (!scene.ok()) return scene.status();

    struct Searched {
      const store::CatalogueEntry* entry;
      std::shared_ptr<const vision::PpfModel> model;
      vision::ShapeRecognition found;
    };
    std::vector<Searched> searched;
    for (const store::CatalogueEntry& e : entries) {
      absl::StatusOr<std::shared_ptr<const vision::PpfModel>> model = Model(call, e);
      if (!model.ok()) return model.status();
      if (*model == nullptr) continue;  // deleted meanwhile
      absl::StatusOr<vision::ShapeRecognition> found =
          Search(**model, *scene, max_instances, call, timings);
      if (!found.ok()) return found.status();
      searched.push_back({&e, *std::move(model), *std::move(found)});
    }
    // A surface one object explains is not evidence for another.
    std::vector<vision::ModelDetection> all;
    for (Searched& s : searched) {
      for (vision::ShapeDetection& d : s.found.detections) all.push_back({s.model.get(), &d});
    }
    vision::SuppressExplained(all);

    struct Found {
      const store::CatalogueEntry* entry;
      const vision::PpfModel* model;
      vision::ShapeDetection detection;
    };
    std::vector<Found> present;
    std::vector<Found> absent;
    for (Searched& s : searched) {
      int instance = 0;
      for (vision::ShapeDetection& d : s.found.detections) {
        if (!d.present) continue;
        d.instance = instance++;
        present.push_back({s.entry, s.model.get(), std::move(d)});
      }
      if (instance == 0) {
        absent.push_back({s.entry, s.model.get(),
                          s.found.detections.empty() ? vision::ShapeDetection{}
                                                     : s.found.detections.front()});
        absent.back().detection.present = false;
      }
    }
    std::stable_sort(present.begin(), present.end(), [](const Found& a, const Found& b) {
      return a.detection.score > b.detection.score;
    });
    for (const Found& f : present) {
      rv1::Detection& out = *response.add_detections();
      DetectionToProto(f.detection, *f.entry, out);
      if (request.include_model_points()) {
        PlacedPointsToProto(*f.model, f.detection.pose, *out.mutable_model_points());
      }
    }
    for (const Found& f : absent) {
      DetectionToProto(f.detection, *f.entry, *response.add_detections());
    }
    return absl::OkStatus();
  }

  absl::Status EstimatePose(const FamilyCall& call, const store::CatalogueEntry& entry,
                            const rv1::EstimatePoseRequest& request, uint32_t max_instances,
                            rv1::EstimatePoseResponse& response) const override {
    if (request.has_image()) {
      return absl::InvalidArgumentError(
          "shape objects are posed in a cloud, depth or cloud_file input, not an image");
    }
    if (request.has_cloud_file()) {
      if (absl::Status s = CheckFile(request.cloud_file(), "cloud_file"); !s.ok()) return s;
    }
    rv1::Timings& timings = *response.mutable_timings();
    absl::StatusOr<vision::OrientedCloud> scene = DecodeScene(request, call, timings);
    if (!scene.ok()) return scene.status();
    absl::StatusOr<std::shared_ptr<const vision::PpfModel>> model = Model(call, entry);
    if (!model.ok()) return model.status();
    if (*model == nullptr) return absl::NotFoundError("deleted meanwhile");
    absl::StatusOr<vision::ShapeRecognition> found =
        Search(**model, *scene, max_instances, call, timings);
    if (!found.ok()) return found.status();
    if (found->detections.empty()) {
      SetObjectRef(entry, *response.mutable_detection());
      return absl::OkStatus();
    }
    DetectionToProto(found->detections.front(), entry, *response.mutable_detection());
    for (const vision::ShapeDetection& d : found->detections) {
      if (!d.present) continue;
      rv1::Detection& out = *response.add_instances();
      DetectionToProto(d, entry, out);
      if (request.include_model_points()) {
        PlacedPointsToProto(**model, d.pose, *out.mutable_model_points());
      }
    }
    if (request.include_model_points() && response.detection().present()) {
      *response.mutable_detection()->mutable_model_points() = response.instances(0).model_points();
    }
    return absl::OkStatus();
  }

  absl::StatusOr<std::unique_ptr<FrameTracker>> StartTracking(
      const FamilyCall& call, const store::CatalogueEntry& entry, const rv1::TrackRequest& first,
      AdmitStreamWork admit) const override {
    return absl::UnimplementedError(
        "tracking shape objects is not built yet: TrackStream follows planar objects learned "
        "with a CAD model");
  }
};

}  // namespace

std::unique_ptr<ModelFamily> MakeShapeFamily() { return std::make_unique<ShapeFamily>(); }

}  // namespace server

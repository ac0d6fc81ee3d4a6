#include "server/planar_family.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <optional>
#include <string>
#include <string_view>
#include <unordered_map>
#include <utility>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "server/camera_input.h"
#include "server/image_input.h"
#include "server/planar_tracker.h"
#include "vision/planar/planar_model.h"
#include "vision/planar/planar_pose.h"
#include "vision/planar/planar_recognizer.h"
#include "vision/tracking/cad_model.h"
#include "vision/tracking/edge_tracker.h"

namespace server {

namespace rv1 = recognition::v1;

namespace {

using Clock = std::chrono::steady_clock;

constexpr char kFamily[] = "planar";

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// The CAD format as vision's model records it.
std::string CadFormatName(rv1::MeshFormat format) {
  switch (format) {
    case rv1::MESH_FORMAT_PLY: return "ply";
    case rv1::MESH_FORMAT_OBJ: return "obj";
    case rv1::MESH_FORMAT_STL: return "stl";
    case rv1::MESH_FORMAT_CAO: return "cao";
    default: return "";
  }
}

void DetectionToProto(const vision::PlanarDetection& d, rv1::Detection& out) {
  out.set_score(d.score);
  out.set_present(d.present);
  out.set_instance(d.present ? static_cast<uint32_t>(d.instance) : 0);
  // An absent entry may carry no hypothesis at all; then it has no geometry to report.
  if (d.inliers > 0) {
    for (double h : d.homography) out.add_homography(h);
    for (const vision::Point2d& p : d.outline) {
      rv1::Point2& q = *out.add_outline();
      q.set_x(p.x);
      q.set_y(p.y);
    }
  }
  out.set_inliers(static_cast<uint32_t>(std::max(0, d.inliers)));
  out.set_matches(static_cast<uint32_t>(std::max(0, d.matches)));
}

// Sets `out.pose` from a present detection of `model` seen by `camera` in `gray`; leaves it empty
// when the homography gives no pose in front of the camera. With the model's CAD model `cad`
// (StoredCadModel; null without one), the homography's pose is then aligned to the image's edges
// (as a track stream's first answer is), unless the edges do not confirm it.
absl::Status SetPose(const vision::PlanarModel& model, const vision::CadModel* cad,
                     const vision::PlanarDetection& d, const vision::PinholeCamera& camera,
                     const cv::Mat& gray, const vision::StopRequested& stop, rv1::Detection& out) {
  absl::StatusOr<vision::PlanarObjectFrame> frame = vision::PlanarObjectFrame::Create(model);
  if (!frame.ok()) return frame.status();
  absl::StatusOr<vision::PlanarPose> pose = vision::EstimatePlanarPose(*frame, d, camera);
  if (!pose.ok()) return absl::OkStatus();
  vision::SE3 camera_from_object = pose->camera_from_object;
  if (cad != nullptr) {
    absl::StatusOr<std::optional<vision::SE3>> aligned =
        vision::AlignToEdges(*cad, camera, gray, camera_from_object, stop);
    if (!aligned.ok()) return aligned.status();
    if (aligned->has_value()) camera_from_object = **aligned;
  }
  PoseToProto(camera_from_object.rotation(), camera_from_object.translation(),
              *out.mutable_pose());
  return absl::OkStatus();
}

// The catalogue of `entries` for `descriptor`, its entry keys the object ids, from the cache or
// built from the entries' cached models. A version deleted since `entries` was read is left out.
absl::StatusOr<std::shared_ptr<const vision::PlanarCatalogue>> Catalogue(
    const FamilyCall& call, const std::vector<store::CatalogueEntry>& entries,
    vision::DescriptorKind descriptor) {
  std::string key = absl::StrCat(kFamily, "/catalogue/", static_cast<int>(descriptor));
  size_t bytes = 0;
  for (const store::CatalogueEntry& e : entries) {
    absl::StrAppend(&key, "/", e.object.id, ":", e.model.version);
    // The index holds about as many descriptor bytes as the models it is built from.
    bytes += e.model.blob_bytes;
  }
  if (auto hit = call.cache.Find<vision::PlanarCatalogue>(key)) return hit;
  std::vector<vision::PlanarCatalogueEntry> models;
  models.reserve(entries.size());
  for (const store::CatalogueEntry& e : entries) {
    absl::StatusOr<std::shared_ptr<const vision::PlanarModel>> model =
        CachedModel<vision::PlanarModel>(
            call.cache, call.store, e, kFamily, vision::DecodePlanarModel,
            [&](const vision::PlanarModel&) { return e.model.blob_bytes; });
    if (!model.ok()) return model.status();
    if (*model != nullptr) models.push_back({e.object.id, *std::move(model)});
  }
  const bool complete = models.size() == entries.size();
  absl::StatusOr<std::shared_ptr<const vision::PlanarCatalogue>> catalogue =
      vision::PlanarCatalogue::Build(std::move(models), descriptor);
  if (!catalogue.ok()) return catalogue.status();
  // An incomplete catalogue does not match its key.
  if (complete) call.cache.Insert(std::move(key), *catalogue, bytes);
  return catalogue;
}

absl::StatusOr<vision::PlanarOptions> OptionsFor(rv1::PlanarPipeline pipeline) {
  switch (pipeline) {
    case rv1::PLANAR_PIPELINE_DEFAULT: return vision::PlanarOptions{};
    case rv1::PLANAR_PIPELINE_PAPER: return vision::PaperOptions();
    default:
      return absl::InvalidArgumentError(absl::StrCat("planar_pipeline: unknown value ", pipeline));
  }
}

class PlanarFamily final : public ModelFamily {
 public:
  std::string_view kind() const override { return "planar_zernike"; }
  std::string_view method() const override { return vision::kPlanarModelMethod; }

  bool LearnsFrom(rv1::LearnObjectRequest::SourceCase source) const override {
    return source == rv1::LearnObjectRequest::kPlanar;
  }

  absl::Status CheckSource(const rv1::LearnObjectRequest& request) const override {
    const rv1::PlanarSource& planar = request.planar();
    if (!std::isfinite(planar.width_m()) || planar.width_m() <= 0) {
      return absl::InvalidArgumentError(
          absl::StrCat("planar.width_m must be finite and > 0, got ", planar.width_m()));
    }
    const int n2 = planar.image_points_size();
    const int n3 = planar.cad_points_size();
    if (!((n2 == 0 && n3 == 0) || (n2 == 4 && n3 == 4))) {
      return absl::InvalidArgumentError(absl::StrCat(
          "planar.image_points and planar.cad_points must both have 0 or both 4 points, got ", n2,
          " and ", n3));
    }
    for (const rv1::Point2& p : planar.image_points()) {
      if (!std::isfinite(p.x()) || !std::isfinite(p.y())) {
        return absl::InvalidArgumentError("planar.image_points must be finite");
      }
    }
    for (const rv1::Point3& p : planar.cad_points()) {
      if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) {
        return absl::InvalidArgumentError("planar.cad_points must be finite");
      }
    }
    if (n2 == 4) {
      vision::PlanarModel points;
      for (const rv1::Point2& p : planar.image_points()) {
        points.image_points.push_back({p.x(), p.y()});
      }
      for (const rv1::Point3& p : planar.cad_points()) {
        points.cad_points.push_back({p.x(), p.y(), p.z()});
      }
      if (absl::Status s = vision::CheckPlanarCadPoints(points); !s.ok()) {
        return absl::InvalidArgumentError(absl::StrCat("planar: ", std::string(s.message())));
      }
    }
    if (!planar.cad_model().data().empty()) {
      if (n2 != 4) {
        return absl::InvalidArgumentError(
            "planar.cad_model needs the 4 image_points and cad_points that tie the picture to it");
      }
      if (planar.cad_model().format() != rv1::MESH_FORMAT_CAO) {
        return absl::InvalidArgumentError(
            "planar.cad_model.format must be CAO (ViSP's format, the one edge tracking follows)");
      }
    }
    if (!planar.has_image()) return absl::InvalidArgumentError("planar.image is required");
    return absl::OkStatus();
  }

  absl::StatusOr<store::NewModel> Learn(const rv1::LearnObjectRequest& request,
                                        const InputLimits& limits,
                                        const vision::StopRequested& stop) const override {
    const rv1::PlanarSource& planar = request.planar();
    // Parsed here, behind admission: a CAD file may be as large as a message.
    if (!planar.cad_model().data().empty()) {
      absl::StatusOr<vision::CadModel> cad = vision::ParseCao(planar.cad_model().data());
      if (!cad.ok()) {
        return absl::InvalidArgumentError(
            absl::StrCat("planar.cad_model: ", std::string(cad.status().message())));
      }
      std::array<Eigen::Vector2d, 4> pixels;
      std::array<Eigen::Vector3d, 4> points;
      for (int i = 0; i < 4; ++i) {
        pixels[i] = {planar.image_points(i).x(), planar.image_points(i).y()};
        points[i] = {planar.cad_points(i).x(), planar.cad_points(i).y(), planar.cad_points(i).z()};
      }
      if (absl::Status s = vision::CheckPictureOnFace(*cad, pixels, points); !s.ok()) {
        return absl::InvalidArgumentError(absl::StrCat("planar: ", std::string(s.message())));
      }
    }
    absl::StatusOr<cv::Mat> gray =
        GrayFromProto(planar.image(), "planar.image", limits.max_image_pixels);
    if (!gray.ok()) return gray.status();
    absl::StatusOr<vision::PlanarModel> model =
        vision::LearnPlanarModel(*gray, planar.width_m(), vision::PlanarOptions{}, stop);
    if (!model.ok()) return model.status();
    for (const rv1::Point2& p : planar.image_points()) {
      model->image_points.push_back({p.x(), p.y()});
    }
    for (const rv1::Point3& p : planar.cad_points()) {
      model->cad_points.push_back({p.x(), p.y(), p.z()});
    }
    model->cad_model = planar.cad_model().data();
    model->cad_format = CadFormatName(planar.cad_model().format());

    store::NewModel stored;
    stored.method = std::string(vision::kPlanarModelMethod);
    stored.parameters =
        absl::StrCat("max_model_features=", vision::PlanarOptions{}.max_model_features);
    // "blobs" says that the picture had few corners and blobs were learned beside them.
    stored.summary = absl::StrFormat("features=%d image=%dx%d width_m=%g%s", model->features.size(),
                                     model->image_width, model->image_height, planar.width_m(),
                                     model->has_blobs ? " blobs" : "");
    stored.blob = vision::EncodePlanarModel(*model);
    return stored;
  }

  bool Accepts(rv1::RecognizeRequest::InputCase input) const override {
    return input == rv1::RecognizeRequest::kImage;
  }

  absl::Status CheckRecognize(const rv1::RecognizeRequest& request) const override {
    return OptionsFor(request.planar_pipeline()).status();
  }

  absl::Status Recognize(const FamilyCall& call, const std::vector<store::CatalogueEntry>& entries,
                         const rv1::RecognizeRequest& request, uint32_t max_instances,
                         rv1::RecognizeResponse& response) const override {
    absl::StatusOr<vision::PlanarOptions> options = OptionsFor(request.planar_pipeline());
    if (!options.ok()) return options.status();
    options->max_instances = static_cast<int>(max_instances);
    const Clock::time_point start = Clock::now();
    absl::StatusOr<cv::Mat> gray =
        GrayFromProto(request.image(), "image", call.limits.max_image_pixels);
    if (!gray.ok()) return gray.status();
    rv1::Timings& timings = *response.mutable_timings();
    timings.set_decode_ms(MsSince(start));
    std::optional<vision::PinholeCamera> camera;
    if (request.has_intrinsics()) {
      absl::StatusOr<vision::PinholeCamera> c =
          CameraFromProto(request.intrinsics(), "intrinsics", gray->cols, gray->rows);
      if (!c.ok()) return c.status();
      camera = *c;
    }
    if (entries.empty()) return absl::OkStatus();

    absl::StatusOr<std::shared_ptr<const vision::PlanarCatalogue>> catalogue =
        Catalogue(call, entries, options->descriptor);
    if (!catalogue.ok()) return catalogue.status();
    absl::StatusOr<vision::PlanarRecognition> result =
        vision::RecognizePlanar(**catalogue, *gray, *options, call.stop);
    if (!result.ok()) return result.status();

    std::unordered_map<std::string_view, const store::CatalogueEntry*> by_id;
    for (const store::CatalogueEntry& e : entries) by_id.emplace(e.object.id, &e);
    // Each posed object's CAD model, parsed once for all its instances.
    std::unordered_map<int, std::optional<vision::CadModel>> cads;
    for (const vision::PlanarDetection& d : result->detections) {
      const vision::PlanarCatalogueEntry& entry =
          (*catalogue)->entries().at(static_cast<size_t>(d.entry));
      rv1::Detection& out = *response.add_detections();
      SetObjectRef(*by_id.at(entry.key), out);
      DetectionToProto(d, out);
      if (camera.has_value() && d.present) {
        auto cad = cads.find(d.entry);
        if (cad == cads.end()) {
          absl::StatusOr<std::optional<vision::CadModel>> parsed = StoredCadModel(*entry.model);
          if (!parsed.ok()) return parsed.status();
          cad = cads.emplace(d.entry, *std::move(parsed)).first;
        }
        const vision::CadModel* cad_model = cad->second.has_value() ? &*cad->second : nullptr;
        if (absl::Status s = SetPose(*entry.model, cad_model, d, *camera, *gray, call.stop, out);
            !s.ok()) {
          return s;
        }
      }
    }
    timings.set_features_ms(result->timings.features_ms);
    timings.set_match_ms(result->timings.match_ms);
    timings.set_verify_ms(result->timings.verify_ms);
    return absl::OkStatus();
  }

  absl::Status EstimatePose(const FamilyCall& call, const store::CatalogueEntry& entry,
                            const rv1::EstimatePoseRequest& request, uint32_t max_instances,
                            rv1::EstimatePoseResponse& response) const override {
    if (!request.has_image()) {
      return absl::InvalidArgumentError("planar objects are posed in an image, not a 3D input");
    }
    if (!request.has_intrinsics()) {
      return absl::InvalidArgumentError(
          "intrinsics is required: a planar object's pose needs the camera's fx, fy, cx, cy");
    }
    const Clock::time_point start = Clock::now();
    absl::StatusOr<cv::Mat> gray =
        GrayFromProto(request.image(), "image", call.limits.max_image_pixels);
    if (!gray.ok()) return gray.status();
    absl::StatusOr<vision::PinholeCamera> camera =
        CameraFromProto(request.intrinsics(), "intrinsics", gray->cols, gray->rows);
    if (!camera.ok()) return camera.status();
    rv1::Timings& timings = *response.mutable_timings();
    timings.set_decode_ms(MsSince(start));

    vision::PlanarOptions options;
    options.max_instances = static_cast<int>(max_instances);
    absl::StatusOr<std::shared_ptr<const vision::PlanarCatalogue>> catalogue =
        Catalogue(call, {entry}, options.descriptor);
    if (!catalogue.ok()) return catalogue.status();
    if ((*catalogue)->entries().empty()) return absl::NotFoundError("deleted meanwhile");
    const vision::PlanarModel& model = *(*catalogue)->entries().front().model;
    absl::StatusOr<vision::PlanarRecognition> result =
        vision::RecognizePlanar(**catalogue, *gray, options, call.stop);
    if (!result.ok()) return result.status();
    timings.set_features_ms(result->timings.features_ms);
    timings.set_match_ms(result->timings.match_ms);
    timings.set_verify_ms(result->timings.verify_ms);

    absl::StatusOr<std::optional<vision::CadModel>> cad = StoredCadModel(model);
    if (!cad.ok()) return cad.status();
    const vision::CadModel* cad_model = cad->has_value() ? &**cad : nullptr;
    for (const vision::PlanarDetection& d : result->detections) {
      rv1::Detection& out = d.present ? *response.add_instances() : *response.mutable_detection();
      SetObjectRef(entry, out);
      DetectionToProto(d, out);
      if (d.present) {
        if (absl::Status s = SetPose(model, cad_model, d, *camera, *gray, call.stop, out);
            !s.ok()) {
          return s;
        }
      }
    }
    if (response.instances_size() > 0) *response.mutable_detection() = response.instances(0);
    if (!response.has_detection()) SetObjectRef(entry, *response.mutable_detection());
    return absl::OkStatus();
  }

  absl::StatusOr<std::unique_ptr<FrameTracker>> StartTracking(
      const FamilyCall& call, const store::CatalogueEntry& entry, const rv1::TrackRequest& first,
      AdmitStreamWork admit) const override {
    absl::StatusOr<std::shared_ptr<const vision::PlanarCatalogue>> catalogue =
        Catalogue(call, {entry}, vision::PlanarOptions{}.descriptor);
    if (!catalogue.ok()) return catalogue.status();
    if ((*catalogue)->entries().empty()) return absl::NotFoundError("deleted meanwhile");
    return MakePlanarFrameTracker(*std::move(catalogue), first, call.limits.max_image_pixels,
                                  std::move(admit));
  }
};

}  // namespace

std::unique_ptr<ModelFamily> MakePlanarFamily() { return std::make_unique<PlanarFamily>(); }

}  // namespace server

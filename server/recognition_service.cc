#include "server/recognition_service.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <string_view>
#include <thread>
#include <unordered_map>
#include <unordered_set>
#include <utility>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/string_view.h"
#include "server/grpc_status.h"
#include "server/image_input.h"
#include "server/model_cache.h"
#include "vision/planar/planar_model.h"
#include "vision/planar/planar_recognizer.h"

namespace server {

namespace rv1 = recognition::v1;

namespace {

using Clock = std::chrono::steady_clock;

constexpr char kPlanarKind[] = "planar_zernike";
constexpr size_t kMaxNameChars = 128;
constexpr uint32_t kDefaultPageSize = 100;
constexpr uint32_t kMaxPageSize = 1000;
constexpr uint32_t kDefaultMaxInstances = 8;
constexpr uint32_t kMaxMaxInstances = 1000;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

// Times a handler, logs one line and converts its status.
template <typename Body>
grpc::Status Run(bool log, absl::string_view method, Body&& body) {
  const Clock::time_point start = Clock::now();
  const absl::Status status = body();
  if (log) {
    std::fprintf(stderr, "rpc %.*s %s %.1f ms%s%.*s\n", static_cast<int>(method.size()),
                 method.data(), absl::StatusCodeToString(status.code()).c_str(), MsSince(start),
                 status.ok() ? "" : ": ", static_cast<int>(status.message().size()),
                 status.message().data());
  }
  return ToGrpcStatus(status);
}

// The call's deadline and cancellation, polled by vision's loops and the admission line.
class CallStop {
 public:
  explicit CallStop(const grpc::ServerContext* context) : context_(context) {}

  bool operator()() const {
    return context_->IsCancelled() || std::chrono::system_clock::now() >= context_->deadline();
  }

  // Why the call stopped.
  absl::Status Status() const {
    if (std::chrono::system_clock::now() >= context_->deadline()) {
      return absl::DeadlineExceededError("deadline exceeded");
    }
    return absl::CancelledError("call cancelled by the client");
  }

 private:
  const grpc::ServerContext* context_;
};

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

// Replaces a NOT_FOUND message with one naming what the caller asked for; other errors pass
// through.
absl::Status NamedNotFound(const absl::Status& status, absl::string_view what) {
  if (absl::IsNotFound(status)) return absl::NotFoundError(absl::StrCat(what, " not found"));
  return status;
}

std::string ObjectName(absl::string_view id) { return absl::StrCat("object \"", id, "\""); }

absl::Status CheckName(absl::string_view name) {
  if (name.empty()) return absl::InvalidArgumentError("name is required (1 to 128 characters)");
  size_t chars = 0;
  for (size_t i = 0; i < name.size(); ++i) {
    const auto c = static_cast<unsigned char>(name[i]);
    // C0 controls and DEL are single bytes; C1 controls (U+0080..U+009F) are 0xC2 0x80..0x9F.
    const bool c1 =
        c == 0xC2 && i + 1 < name.size() && static_cast<unsigned char>(name[i + 1]) <= 0x9F;
    if (c < 0x20 || c == 0x7F || c1) {
      return absl::InvalidArgumentError(
          absl::StrCat("name contains a control character at byte ", i));
    }
    if ((c & 0xC0) != 0x80) ++chars;  // counts UTF-8 lead bytes: characters
  }
  if (chars > kMaxNameChars) {
    return absl::InvalidArgumentError(
        absl::StrCat("name has ", chars, " characters; at most ", kMaxNameChars, " are allowed"));
  }
  return absl::OkStatus();
}

absl::Status CheckPlanarSource(const rv1::PlanarSource& planar) {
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
  if (!planar.cad_model().data().empty() &&
      planar.cad_model().format() == rv1::MESH_FORMAT_UNSPECIFIED) {
    return absl::InvalidArgumentError("planar.cad_model.format is required with its data");
  }
  if (!planar.has_image()) return absl::InvalidArgumentError("planar.image is required");
  return absl::OkStatus();
}

rv1::ModelKind KindToProto(absl::string_view kind) {
  if (kind == kPlanarKind) return rv1::MODEL_KIND_PLANAR_ZERNIKE;
  if (kind == "shape_ppf") return rv1::MODEL_KIND_SHAPE_PPF;
  if (kind == "views_gmm") return rv1::MODEL_KIND_VIEWS_GMM;
  return rv1::MODEL_KIND_UNSPECIFIED;
}

void SetTimestamp(int64_t unix_ms, google::protobuf::Timestamp& out) {
  // Floor division keeps nanos in [0, 1e9) for times before 1970.
  int64_t seconds = unix_ms / 1000;
  int64_t ms = unix_ms % 1000;
  if (ms < 0) {
    seconds -= 1;
    ms += 1000;
  }
  out.set_seconds(seconds);
  out.set_nanos(static_cast<int32_t>(ms * 1'000'000));
}

void ObjectToProto(const store::ObjectRecord& object, rv1::ObjectInfo& out) {
  out.set_id(object.id);
  out.set_name(object.name);
  out.set_kind(KindToProto(object.kind));
  SetTimestamp(object.created_unix_ms, *out.mutable_created());
  out.set_latest_version(object.latest_version);
}

void ModelToProto(const store::ModelRecord& model, absl::string_view kind, rv1::ModelVersion& out) {
  out.set_version(model.version);
  out.set_kind(KindToProto(kind));
  SetTimestamp(model.created_unix_ms, *out.mutable_created());
  out.set_model_bytes(model.blob_bytes);
  out.set_summary(model.summary);
}

void DetectionToProto(const vision::PlanarDetection& d, const store::CatalogueEntry& entry,
                      rv1::Detection& out) {
  rv1::ObjectRef& ref = *out.mutable_object();
  ref.set_id(entry.object.id);
  ref.set_name(entry.object.name);
  ref.set_version(entry.model.version);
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

// A page token is the last id of the previous page: a decimal store id.
bool IsPageToken(absl::string_view token) {
  return !token.empty() && token.size() <= 20 &&
         std::all_of(token.begin(), token.end(), [](char c) { return absl::ascii_isdigit(c); });
}

std::shared_ptr<AdmissionGate> MakeGate(const ServiceOptions& options) {
  if (options.gate != nullptr) return options.gate;
  const int concurrent = options.max_concurrent > 0
                             ? options.max_concurrent
                             : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return std::make_shared<AdmissionGate>(concurrent, options.max_queue);
}

}  // namespace

RecognitionService::RecognitionService(ServiceOptions options)
    : options_(std::move(options)),
      gate_(MakeGate(options_)),
      cache_(std::make_unique<ModelCache>(options_.cache_bytes)) {}

RecognitionService::~RecognitionService() = default;

void RecognitionService::AttachStore(std::shared_ptr<store::ModelStore> store) {
  std::lock_guard lock(store_mu_);
  store_ = std::move(store);
}

absl::StatusOr<std::shared_ptr<store::ModelStore>> RecognitionService::Store() const {
  std::lock_guard lock(store_mu_);
  if (store_ == nullptr) {
    return absl::UnavailableError("the model store is not open yet; retry shortly");
  }
  return store_;
}

grpc::Status RecognitionService::LearnObject(grpc::ServerContext* context,
                                             const rv1::LearnObjectRequest* request,
                                             rv1::LearnObjectResponse* response) {
  return Run(options_.log_rpcs, "LearnObject", [&] { return Learn(context, *request, *response); });
}

grpc::Status RecognitionService::Recognize(grpc::ServerContext* context,
                                           const rv1::RecognizeRequest* request,
                                           rv1::RecognizeResponse* response) {
  return Run(options_.log_rpcs, "Recognize",
             [&] { return RecognizeImage(context, *request, *response); });
}

grpc::Status RecognitionService::EstimatePose(grpc::ServerContext* context,
                                              const rv1::EstimatePoseRequest* request,
                                              rv1::EstimatePoseResponse* response) {
  return Run(options_.log_rpcs, "EstimatePose", [] {
    return absl::UnimplementedError(
        "EstimatePose is not built yet: 6D pose estimation (planar homography decomposition with "
        "intrinsics, point-pair-feature matching with ICP refinement) is missing");
  });
}

grpc::Status RecognitionService::TrackStream(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<rv1::TrackResponse, rv1::TrackRequest>* stream) {
  return Run(options_.log_rpcs, "TrackStream", [] {
    return absl::UnimplementedError(
        "TrackStream is not built yet: frame-to-frame pose and contour tracking is missing");
  });
}

grpc::Status RecognitionService::ListObjects(grpc::ServerContext* context,
                                             const rv1::ListObjectsRequest* request,
                                             rv1::ListObjectsResponse* response) {
  return Run(options_.log_rpcs, "ListObjects", [&] { return List(*request, *response); });
}

grpc::Status RecognitionService::GetObject(grpc::ServerContext* context,
                                           const rv1::GetObjectRequest* request,
                                           rv1::GetObjectResponse* response) {
  return Run(options_.log_rpcs, "GetObject", [&] { return Get(*request, *response); });
}

grpc::Status RecognitionService::DeleteObject(grpc::ServerContext* context,
                                              const rv1::DeleteObjectRequest* request,
                                              rv1::DeleteObjectResponse* response) {
  return Run(options_.log_rpcs, "DeleteObject", [&] { return Delete(*request, *response); });
}

absl::Status RecognitionService::Learn(grpc::ServerContext* context,
                                       const rv1::LearnObjectRequest& request,
                                       rv1::LearnObjectResponse& response) {
  switch (request.source_case()) {
    case rv1::LearnObjectRequest::kPlanar:
      break;
    case rv1::LearnObjectRequest::kShape:
      return absl::UnimplementedError(
          "learning from a shape source: point-pair-feature models are not built yet");
    case rv1::LearnObjectRequest::kViews:
      return absl::UnimplementedError(
          "learning from a views source: view-based Gaussian-mixture models are not built yet");
    default:
      return absl::InvalidArgumentError("source is required: planar, shape or views");
  }
  const rv1::PlanarSource& planar = request.planar();
  if (absl::Status s = CheckPlanarSource(planar); !s.ok()) return s;
  absl::StatusOr<std::shared_ptr<store::ModelStore>> store = Store();
  if (!store.ok()) return store.status();

  // Settle which object this is before the expensive part.
  std::string name = request.name();
  if (request.object_id().empty()) {
    if (absl::Status s = CheckName(name); !s.ok()) return s;
    absl::StatusOr<store::ObjectRecord> taken = (*store)->FindObjectByName(name);
    if (taken.ok()) {
      return absl::AlreadyExistsError(absl::StrCat("an object named \"", name, "\" exists (id ",
                                                   taken->id, "); set object_id to add a version"));
    }
    if (!absl::IsNotFound(taken.status())) return taken.status();
  } else {
    absl::StatusOr<store::ObjectRecord> object = (*store)->GetObject(request.object_id());
    if (!object.ok()) return NamedNotFound(object.status(), ObjectName(request.object_id()));
    if (!name.empty() && name != object->name) {
      return absl::InvalidArgumentError(absl::StrCat("name \"", name, "\" differs from ",
                                                     ObjectName(object->id), "'s name \"",
                                                     object->name, "\"; leave it empty or equal"));
    }
    if (object->kind != kPlanarKind) {
      return absl::FailedPreconditionError(absl::StrCat(ObjectName(object->id), " is of kind ",
                                                        object->kind, ", not ", kPlanarKind,
                                                        "; a planar source cannot add a version"));
    }
    name = object->name;
  }

  const CallStop stop(context);
  absl::StatusOr<AdmissionGate::Ticket> ticket = gate_->Enter(context->deadline(), stop);
  if (!ticket.ok()) return ticket.status();
  const Clock::time_point start = Clock::now();

  absl::StatusOr<cv::Mat> gray =
      GrayFromProto(planar.image(), "planar.image", options_.max_image_pixels);
  if (!gray.ok()) return gray.status();
  absl::StatusOr<vision::PlanarModel> model =
      vision::LearnPlanarModel(*gray, planar.width_m(), vision::PlanarOptions{}, stop);
  if (absl::IsCancelled(model.status())) return stop.Status();
  if (!model.ok()) return model.status();
  for (const rv1::Point2& p : planar.image_points()) model->image_points.push_back({p.x(), p.y()});
  for (const rv1::Point3& p : planar.cad_points()) {
    model->cad_points.push_back({p.x(), p.y(), p.z()});
  }
  model->cad_model = planar.cad_model().data();
  model->cad_format = CadFormatName(planar.cad_model().format());

  store::NewModel stored;
  stored.method = std::string(vision::kPlanarModelMethod);
  stored.parameters =
      absl::StrCat("max_model_features=", vision::PlanarOptions{}.max_model_features);
  stored.summary = absl::StrFormat("features=%d image=%dx%d width_m=%g", model->features.size(),
                                   model->image_width, model->image_height, planar.width_m());
  stored.blob = vision::EncodePlanarModel(*model);
  // Do not store what the caller will never hear about.
  if (stop()) return stop.Status();
  absl::StatusOr<store::ModelRecord> record =
      request.object_id().empty() ? (*store)->CreateObject(name, kPlanarKind, stored)
                                  : (*store)->AddVersion(request.object_id(), stored);
  if (!record.ok()) return NamedNotFound(record.status(), ObjectName(request.object_id()));

  rv1::ObjectRef& ref = *response.mutable_object();
  ref.set_id(record->object_id);
  ref.set_name(name);
  ref.set_version(record->version);
  ModelToProto(*record, kPlanarKind, *response.mutable_model());
  response.set_learn_ms(MsSince(start));
  return absl::OkStatus();
}

absl::Status RecognitionService::RecognizeImage(grpc::ServerContext* context,
                                                const rv1::RecognizeRequest& request,
                                                rv1::RecognizeResponse& response) {
  switch (request.input_case()) {
    case rv1::RecognizeRequest::kImage:
      break;
    case rv1::RecognizeRequest::kCloud:
      return absl::UnimplementedError(
          "recognition in point clouds: point-pair-feature models are not built yet");
    case rv1::RecognizeRequest::kDepth:
      return absl::UnimplementedError(
          "recognition in depth images: point-pair-feature models are not built yet");
    default:
      return absl::InvalidArgumentError("input is required: image, cloud or depth");
  }
  vision::PlanarOptions options;
  switch (request.planar_pipeline()) {
    case rv1::PLANAR_PIPELINE_DEFAULT:
      break;
    case rv1::PLANAR_PIPELINE_PAPER:
      options = vision::PaperOptions();
      break;
    default:
      return absl::InvalidArgumentError(
          absl::StrCat("planar_pipeline: unknown value ", request.planar_pipeline()));
  }
  if (request.max_instances() > kMaxMaxInstances) {
    return absl::InvalidArgumentError(absl::StrCat("max_instances: at most ", kMaxMaxInstances,
                                                   ", got ", request.max_instances()));
  }
  options.max_instances = static_cast<int>(request.max_instances() == 0 ? kDefaultMaxInstances
                                                                        : request.max_instances());

  absl::StatusOr<std::shared_ptr<store::ModelStore>> store = Store();
  if (!store.ok()) return store.status();
  absl::StatusOr<std::vector<store::CatalogueEntry>> all = (*store)->Catalogue();
  if (!all.ok()) return all.status();
  const std::unordered_set<std::string> wanted(request.object_ids().begin(),
                                               request.object_ids().end());
  for (const std::string& id : wanted) {
    const bool known = std::any_of(all->begin(), all->end(), [&](const store::CatalogueEntry& e) {
      return e.object.id == id;
    });
    if (!known) {
      return absl::NotFoundError(absl::StrCat("object_ids: ", ObjectName(id), " not found"));
    }
  }
  std::vector<store::CatalogueEntry> entries;
  for (store::CatalogueEntry& e : *all) {
    if (e.object.kind != kPlanarKind || (!wanted.empty() && !wanted.contains(e.object.id))) {
      continue;
    }
    if (e.model.method != vision::kPlanarModelMethod) {
      return absl::FailedPreconditionError(absl::StrCat(
          ObjectName(e.object.id), " version ", e.model.version, " was stored with method ",
          e.model.method, "; this server reads ", std::string(vision::kPlanarModelMethod)));
    }
    entries.push_back(std::move(e));
  }

  const CallStop stop(context);
  absl::StatusOr<AdmissionGate::Ticket> ticket = gate_->Enter(context->deadline(), stop);
  if (!ticket.ok()) return ticket.status();
  const Clock::time_point start = Clock::now();

  absl::StatusOr<cv::Mat> gray = GrayFromProto(request.image(), "image", options_.max_image_pixels);
  if (!gray.ok()) return gray.status();
  rv1::Timings& timings = *response.mutable_timings();
  timings.set_decode_ms(MsSince(start));
  if (entries.empty()) {
    timings.set_total_ms(MsSince(start));
    return absl::OkStatus();
  }

  absl::StatusOr<std::shared_ptr<const vision::PlanarCatalogue>> catalogue =
      cache_->Catalogue(**store, entries, options.descriptor);
  if (!catalogue.ok()) return catalogue.status();
  absl::StatusOr<vision::PlanarRecognition> result =
      vision::RecognizePlanar(**catalogue, *gray, options, stop);
  if (absl::IsCancelled(result.status())) return stop.Status();
  if (!result.ok()) return result.status();

  std::unordered_map<std::string_view, const store::CatalogueEntry*> by_id;
  for (const store::CatalogueEntry& e : entries) by_id.emplace(e.object.id, &e);
  for (const vision::PlanarDetection& d : result->detections) {
    const std::string& id = (*catalogue)->entries().at(static_cast<size_t>(d.entry)).key;
    DetectionToProto(d, *by_id.at(id), *response.add_detections());
  }
  timings.set_features_ms(result->timings.features_ms);
  timings.set_match_ms(result->timings.match_ms);
  timings.set_verify_ms(result->timings.verify_ms);
  timings.set_total_ms(MsSince(start));
  return absl::OkStatus();
}

absl::Status RecognitionService::List(const rv1::ListObjectsRequest& request,
                                      rv1::ListObjectsResponse& response) {
  const uint32_t page_size = request.page_size() == 0 ? kDefaultPageSize : request.page_size();
  if (page_size > kMaxPageSize) {
    return absl::InvalidArgumentError(
        absl::StrCat("page_size: at most ", kMaxPageSize, ", got ", page_size));
  }
  if (!request.page_token().empty() && !IsPageToken(request.page_token())) {
    return absl::InvalidArgumentError("page_token: not a next_page_token from ListObjects");
  }
  absl::StatusOr<std::shared_ptr<store::ModelStore>> store = Store();
  if (!store.ok()) return store.status();
  // One more than a page says whether another page follows.
  absl::StatusOr<std::vector<store::ObjectRecord>> objects =
      (*store)->ListObjects(request.page_token(), page_size + 1);
  if (!objects.ok()) return objects.status();
  const bool more = objects->size() > page_size;
  if (more) objects->resize(page_size);
  for (const store::ObjectRecord& o : *objects) ObjectToProto(o, *response.add_objects());
  if (more) response.set_next_page_token(objects->back().id);
  return absl::OkStatus();
}

absl::Status RecognitionService::Get(const rv1::GetObjectRequest& request,
                                     rv1::GetObjectResponse& response) {
  if (request.object_id().empty() == request.name().empty()) {
    return absl::InvalidArgumentError("exactly one of object_id and name is required");
  }
  absl::StatusOr<std::shared_ptr<store::ModelStore>> store = Store();
  if (!store.ok()) return store.status();
  const bool by_id = !request.object_id().empty();
  const std::string what = by_id ? ObjectName(request.object_id())
                                 : absl::StrCat("object named \"", request.name(), "\"");
  absl::StatusOr<store::ObjectRecord> object =
      by_id ? (*store)->GetObject(request.object_id()) : (*store)->FindObjectByName(request.name());
  if (!object.ok()) return NamedNotFound(object.status(), what);
  absl::StatusOr<std::vector<store::ModelRecord>> versions = (*store)->ListVersions(object->id);
  if (!versions.ok()) return NamedNotFound(versions.status(), what);
  rv1::ObjectInfo& info = *response.mutable_object();
  ObjectToProto(*object, info);
  for (const store::ModelRecord& v : *versions) ModelToProto(v, object->kind, *info.add_versions());
  return absl::OkStatus();
}

absl::Status RecognitionService::Delete(const rv1::DeleteObjectRequest& request,
                                        rv1::DeleteObjectResponse& response) {
  if (request.object_id().empty()) return absl::InvalidArgumentError("object_id is required");
  absl::StatusOr<std::shared_ptr<store::ModelStore>> store = Store();
  if (!store.ok()) return store.status();
  absl::StatusOr<uint32_t> deleted = (*store)->Delete(request.object_id(), request.version());
  if (!deleted.ok()) {
    std::string what = ObjectName(request.object_id());
    if (request.version() > 0) absl::StrAppend(&what, " version ", request.version());
    return NamedNotFound(deleted.status(), what);
  }
  response.set_deleted_versions(*deleted);
  return absl::OkStatus();
}

}  // namespace server

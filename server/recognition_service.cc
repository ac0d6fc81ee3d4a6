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
#include "server/contour_tracker.h"
#include "server/hand_eye_calibration.h"
#include "server/model_cache.h"
#include "server/planar_family.h"
#include "server/shape_family.h"
#include "server/track_stream.h"
#include "server/views_family.h"

namespace server {

namespace rv1 = recognition::v1;

namespace {

using Clock = std::chrono::steady_clock;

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

// Replaces a NOT_FOUND message with one naming what the caller asked for; other errors pass
// through.
absl::Status NamedNotFound(const absl::Status& status, absl::string_view what) {
  if (absl::IsNotFound(status)) return absl::NotFoundError(absl::StrCat(what, " not found"));
  return status;
}

std::string ObjectName(absl::string_view id) { return absl::StrCat("object \"", id, "\""); }

std::string VersionName(const store::CatalogueEntry& entry) {
  return absl::StrCat(ObjectName(entry.object.id), " version ", entry.model.version);
}

std::string SourceName(rv1::LearnObjectRequest::SourceCase source) {
  switch (source) {
    case rv1::LearnObjectRequest::kPlanar: return "planar";
    case rv1::LearnObjectRequest::kShape: return "shape";
    case rv1::LearnObjectRequest::kViews: return "views";
    default: return "unknown";
  }
}

// A request's max_instances, resolved: 0 is the default; INVALID_ARGUMENT above the cap.
absl::StatusOr<uint32_t> MaxInstances(uint32_t requested) {
  if (requested > kMaxMaxInstances) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_instances: at most ", kMaxMaxInstances, ", got ", requested));
  }
  return requested == 0 ? kDefaultMaxInstances : requested;
}

// FAILED_PRECONDITION unless `entry` was stored with the method `family` decodes.
absl::Status CheckMethod(const ModelFamily& family, const store::CatalogueEntry& entry) {
  if (entry.model.method == family.method()) return absl::OkStatus();
  return absl::FailedPreconditionError(absl::StrCat(
      ObjectName(entry.object.id), " version ", entry.model.version, " was stored with method ",
      entry.model.method, "; this server reads ", std::string(family.method())));
}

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

rv1::ModelKind KindToProto(absl::string_view kind) {
  if (kind == "planar_zernike") return rv1::MODEL_KIND_PLANAR_ZERNIKE;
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

// A page token is the last id of the previous page: a decimal store id.
bool IsPageToken(absl::string_view token) {
  return !token.empty() && token.size() <= 20 &&
         std::all_of(token.begin(), token.end(), [](char c) { return absl::ascii_isdigit(c); });
}

std::vector<std::unique_ptr<ModelFamily>> MakeFamilies() {
  std::vector<std::unique_ptr<ModelFamily>> families;
  families.push_back(MakePlanarFamily());
  families.push_back(MakeShapeFamily());
  families.push_back(MakeViewsFamily());
  return families;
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
      cache_(std::make_unique<ModelCache>(options_.cache_bytes)),
      families_(MakeFamilies()) {}

RecognitionService::~RecognitionService() = default;

void RecognitionService::AttachStore(std::shared_ptr<store::ModelStore> store) {
  std::lock_guard lock(store_mu_);
  store_ = std::move(store);
}

const ModelFamily* RecognitionService::FamilyOfKind(std::string_view kind) const {
  for (const std::unique_ptr<ModelFamily>& family : families_) {
    if (family->kind() == kind) return family.get();
  }
  return nullptr;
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
             [&] { return RecognizeInput(context, *request, *response); });
}

grpc::Status RecognitionService::EstimatePose(grpc::ServerContext* context,
                                              const rv1::EstimatePoseRequest* request,
                                              rv1::EstimatePoseResponse* response) {
  return Run(options_.log_rpcs, "EstimatePose", [&] { return Pose(context, *request, *response); });
}

grpc::Status RecognitionService::TrackStream(
    grpc::ServerContext* context,
    grpc::ServerReaderWriter<rv1::TrackResponse, rv1::TrackRequest>* stream) {
  return Run(options_.log_rpcs, "TrackStream", [&] { return Track(context, *stream); });
}

absl::Status RecognitionService::Track(grpc::ServerContext* context, TrackServerStream& stream) {
  rv1::TrackRequest first;
  if (!stream.Read(&first)) return absl::OkStatus();  // closed before it began
  if (first.mode() == rv1::TRACK_MODE_CONTOUR) {
    absl::StatusOr<std::unique_ptr<FrameTracker>> tracker =
        StartContourTracking(first, options_.limits.max_image_pixels);
    if (!tracker.ok()) return tracker.status();
    const CallStop stop(context);
    const absl::Status status =
        ServeTrackStream(*context, stream, std::move(first), **tracker, *gate_, stop);
    if (absl::IsCancelled(status) && stop()) return stop.Status();
    return status;
  }
  if (first.object_id().empty()) {
    return absl::InvalidArgumentError("object_id is required in the first message");
  }
  absl::StatusOr<std::shared_ptr<store::ModelStore>> store = Store();
  if (!store.ok()) return store.status();
  absl::StatusOr<FamilyEntry> found = Resolve(**store, first.object_id(), first.version());
  if (!found.ok()) return found.status();

  const CallStop stop(context);
  absl::StatusOr<std::unique_ptr<FrameTracker>> tracker;
  {
    absl::StatusOr<AdmissionGate::Ticket> ticket = gate_->Enter(context->deadline(), stop);
    if (!ticket.ok()) return ticket.status();
    const FamilyCall call{**store, *cache_, options_.limits, stop};
    AdmitStreamWork admit = [gate = gate_, deadline = context->deadline()](
                                const vision::StopRequested& stop) {
      return gate->Enter(deadline, stop);
    };
    tracker = found->family->StartTracking(call, found->entry, first, std::move(admit));
  }
  if (!tracker.ok()) return NamedNotFound(tracker.status(), VersionName(found->entry));
  const absl::Status status =
      ServeTrackStream(*context, stream, std::move(first), **tracker, *gate_, stop);
  if (absl::IsCancelled(status) && stop()) return stop.Status();
  return status;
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

// Needs no store: the calibration is computed and returned, nothing is kept.
grpc::Status RecognitionService::CalibrateHandEye(grpc::ServerContext* context,
                                                  const rv1::CalibrateHandEyeRequest* request,
                                                  rv1::CalibrateHandEyeResponse* response) {
  return Run(options_.log_rpcs, "CalibrateHandEye", [&] {
    const CallStop stop(context);
    absl::StatusOr<AdmissionGate::Ticket> ticket = gate_->Enter(context->deadline(), stop);
    if (!ticket.ok()) return ticket.status();
    const Clock::time_point start = Clock::now();
    const absl::Status status =
        server::CalibrateHandEye(*request, options_.limits.max_image_pixels, stop, *response);
    if (absl::IsCancelled(status)) return stop.Status();
    response->set_calibrate_ms(MsSince(start));
    return status;
  });
}

absl::Status RecognitionService::Learn(grpc::ServerContext* context,
                                       const rv1::LearnObjectRequest& request,
                                       rv1::LearnObjectResponse& response) {
  if (request.source_case() == rv1::LearnObjectRequest::SOURCE_NOT_SET) {
    return absl::InvalidArgumentError("source is required: planar, shape or views");
  }
  const ModelFamily* family = nullptr;
  for (const std::unique_ptr<ModelFamily>& f : families_) {
    if (f->LearnsFrom(request.source_case())) family = f.get();
  }
  if (family == nullptr) {
    return absl::UnimplementedError(absl::StrCat(
        "learning from a ", SourceName(request.source_case()), " source is not built yet"));
  }
  if (absl::Status s = family->CheckSource(request); !s.ok()) return s;
  absl::StatusOr<std::shared_ptr<store::ModelStore>> store = Store();
  if (!store.ok()) return store.status();
  const std::string kind(family->kind());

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
    if (object->kind != kind) {
      return absl::FailedPreconditionError(
          absl::StrCat(ObjectName(object->id), " is of kind ", object->kind, ", not ", kind,
                       "; this source cannot add a version to it"));
    }
    name = object->name;
  }

  const CallStop stop(context);
  absl::StatusOr<AdmissionGate::Ticket> ticket = gate_->Enter(context->deadline(), stop);
  if (!ticket.ok()) return ticket.status();
  const Clock::time_point start = Clock::now();

  absl::StatusOr<store::NewModel> stored = family->Learn(request, options_.limits, stop);
  if (absl::IsCancelled(stored.status())) return stop.Status();
  if (!stored.ok()) return stored.status();
  // Do not store what the caller will never hear about.
  if (stop()) return stop.Status();
  absl::StatusOr<store::ModelRecord> record =
      request.object_id().empty() ? (*store)->CreateObject(name, kind, *stored)
                                  : (*store)->AddVersion(request.object_id(), *stored);
  if (!record.ok()) return NamedNotFound(record.status(), ObjectName(request.object_id()));

  rv1::ObjectRef& ref = *response.mutable_object();
  ref.set_id(record->object_id);
  ref.set_name(name);
  ref.set_version(record->version);
  ModelToProto(*record, kind, *response.mutable_model());
  response.set_learn_ms(MsSince(start));
  return absl::OkStatus();
}

absl::Status RecognitionService::RecognizeInput(grpc::ServerContext* context,
                                                const rv1::RecognizeRequest& request,
                                                rv1::RecognizeResponse& response) {
  if (request.input_case() == rv1::RecognizeRequest::INPUT_NOT_SET) {
    return absl::InvalidArgumentError("input is required: image, cloud, depth or cloud_file");
  }
  // Every family that recognises in this kind of input (an image: planar and views) runs over its
  // own objects, and their answers are merged.
  std::vector<const ModelFamily*> families;
  for (const std::unique_ptr<ModelFamily>& f : families_) {
    if (f->Accepts(request.input_case())) families.push_back(f.get());
  }
  for (const ModelFamily* family : families) {
    if (absl::Status s = family->CheckRecognize(request); !s.ok()) return s;
  }
  absl::StatusOr<uint32_t> max_instances = MaxInstances(request.max_instances());
  if (!max_instances.ok()) return max_instances.status();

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
  struct Work {
    const ModelFamily* family;
    std::vector<store::CatalogueEntry> entries;
  };
  std::vector<Work> work;
  for (const ModelFamily* family : families) {
    Work w{family, {}};
    for (const store::CatalogueEntry& e : *all) {
      if (e.object.kind != family->kind() || (!wanted.empty() && !wanted.contains(e.object.id))) {
        continue;
      }
      if (absl::Status s = CheckMethod(*family, e); !s.ok()) return s;
      w.entries.push_back(e);
    }
    if (!w.entries.empty()) work.push_back(std::move(w));
  }
  // With nothing to look for, the first family still reads the input, so bad input is refused.
  if (work.empty()) work.push_back({families.front(), {}});

  const CallStop stop(context);
  absl::StatusOr<AdmissionGate::Ticket> ticket = gate_->Enter(context->deadline(), stop);
  if (!ticket.ok()) return ticket.status();
  const Clock::time_point start = Clock::now();
  const FamilyCall call{**store, *cache_, options_.limits, stop};
  if (work.size() == 1) {
    const absl::Status status =
        work[0].family->Recognize(call, work[0].entries, request, *max_instances, response);
    if (absl::IsCancelled(status)) return stop.Status();
    if (!status.ok()) return status;
  } else {
    // Present detections of every family first (best first), then the absent ones; timings add.
    std::vector<rv1::Detection> present, absent;
    rv1::Timings& timings = *response.mutable_timings();
    for (const Work& w : work) {
      rv1::RecognizeResponse part;
      const absl::Status status =
          w.family->Recognize(call, w.entries, request, *max_instances, part);
      if (absl::IsCancelled(status)) return stop.Status();
      if (!status.ok()) return status;
      for (rv1::Detection& d : *part.mutable_detections()) {
        (d.present() ? present : absent).push_back(std::move(d));
      }
      timings.set_decode_ms(timings.decode_ms() + part.timings().decode_ms());
      timings.set_features_ms(timings.features_ms() + part.timings().features_ms());
      timings.set_match_ms(timings.match_ms() + part.timings().match_ms());
      timings.set_verify_ms(timings.verify_ms() + part.timings().verify_ms());
    }
    std::stable_sort(present.begin(), present.end(),
                     [](const rv1::Detection& a, const rv1::Detection& b) {
                       return a.score() > b.score();
                     });
    for (rv1::Detection& d : present) *response.add_detections() = std::move(d);
    for (rv1::Detection& d : absent) *response.add_detections() = std::move(d);
  }
  response.mutable_timings()->set_total_ms(MsSince(start));
  return absl::OkStatus();
}

absl::Status RecognitionService::Pose(grpc::ServerContext* context,
                                      const rv1::EstimatePoseRequest& request,
                                      rv1::EstimatePoseResponse& response) {
  if (request.object_id().empty()) return absl::InvalidArgumentError("object_id is required");
  if (request.input_case() == rv1::EstimatePoseRequest::INPUT_NOT_SET) {
    return absl::InvalidArgumentError("input is required: image, cloud, depth or cloud_file");
  }
  absl::StatusOr<uint32_t> max_instances = MaxInstances(request.max_instances());
  if (!max_instances.ok()) return max_instances.status();
  absl::StatusOr<std::shared_ptr<store::ModelStore>> store = Store();
  if (!store.ok()) return store.status();
  absl::StatusOr<FamilyEntry> found = Resolve(**store, request.object_id(), request.version());
  if (!found.ok()) return found.status();

  const CallStop stop(context);
  absl::StatusOr<AdmissionGate::Ticket> ticket = gate_->Enter(context->deadline(), stop);
  if (!ticket.ok()) return ticket.status();
  const Clock::time_point start = Clock::now();
  const FamilyCall call{**store, *cache_, options_.limits, stop};
  const absl::Status status =
      found->family->EstimatePose(call, found->entry, request, *max_instances, response);
  if (absl::IsCancelled(status)) return stop.Status();
  if (!status.ok()) return NamedNotFound(status, VersionName(found->entry));
  response.mutable_timings()->set_total_ms(MsSince(start));
  return absl::OkStatus();
}

absl::StatusOr<RecognitionService::FamilyEntry> RecognitionService::Resolve(
    store::ModelStore& store, const std::string& object_id, uint32_t requested_version) const {
  const std::string what = ObjectName(object_id);
  absl::StatusOr<store::ObjectRecord> object = store.GetObject(object_id);
  if (!object.ok()) return NamedNotFound(object.status(), what);
  absl::StatusOr<std::vector<store::ModelRecord>> versions = store.ListVersions(object->id);
  if (!versions.ok()) return NamedNotFound(versions.status(), what);
  const uint32_t version = requested_version == 0 ? object->latest_version : requested_version;
  auto model = std::find_if(versions->begin(), versions->end(),
                            [&](const store::ModelRecord& m) { return m.version == version; });
  if (model == versions->end()) {
    return absl::NotFoundError(absl::StrCat(what, " version ", version, " not found"));
  }
  FamilyEntry found{store::CatalogueEntry{*object, *model}, FamilyOfKind(object->kind)};
  if (found.family == nullptr) {
    return absl::UnimplementedError(
        absl::StrCat(what, " is of kind ", object->kind, ", which this server does not serve"));
  }
  if (absl::Status s = CheckMethod(*found.family, found.entry); !s.ok()) return s;
  return found;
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

// recog: the command-line client of the recognition service.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include <google/protobuf/util/json_util.h>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/string_view.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/time/time.h"
#include "client/annotate.h"
#include "client/annotate_cloud.h"
#include "client/cli_args.h"
#include "client/recognition_client.h"
#include "client/track_video.h"
#include "vision/calibration/station_files.h"
#include "vision/io/camera_file.h"
#include "vision/io/image_header.h"
#include "vision/tracking/cad_model.h"
#include "vision/shape/shape_input.h"

namespace {

namespace rv1 = recognition::v1;

constexpr char kUsage[] =
    R"(usage: recog [--server HOST:PORT] [--json] [--deadline SECONDS] COMMAND ...

commands:
  learn --name NAME --width-m W [--object-id ID] IMAGE
                            learn a planar object from a frontal, cropped image W metres wide
                            (--object-id: add a new version to that object)
  learn ... --cad FILE.cao --face A,B,C,D IMAGE
                            also the object's CAD model (ViSP .cao) for tracking: the picture
                            shows the face whose vertices A, B, C, D sit at its top-left,
                            top-right, bottom-right and bottom-left corners
  learn --name NAME --mesh FILE [--units m|mm] [--object-id ID]
                            learn a 3D object from a mesh or point cloud (PLY, OBJ, STL, PCD)
  learn --name NAME --views DIR --intrinsics FILE [--object-id ID]
                            learn a 3D object's statistical model (EM) from pictures *_N.png of
                            it with their camera_from_object poses *_N.yaml (ViSP vpPoseVector)
  recognize [--annotate OUT.png] [--pipeline paper|default] [--intrinsics FILE]
            [--object-id ID]... IMAGE
                            find catalogue objects in IMAGE (--object-id: only those);
                            --intrinsics adds planar poses and is needed for views objects
  recognize --cloud FILE [--units m|mm] [--annotate OUT.ply] [--object-id ID]...
                            find 3D catalogue objects and their poses in a PLY or PCD scene
                            (camera frame); --annotate writes the scene with the models placed
  pose --object-id ID --cloud FILE [--units m|mm] [--version N] [--max-instances N]
       [--annotate OUT.ply]
                            the 6D pose of every instance of one 3D object
  pose --object-id ID --intrinsics FILE [--version N] [--max-instances N]
       [--annotate OUT.png] IMAGE
                            the 6D pose of every instance of one planar or views object; FILE
                            is the camera's OpenCV YAML/XML calibration or ViSP XML
  track --object-id ID --intrinsics FILE [--version N] [--annotate OUT.mp4] VIDEO|FOLDER
                            follow a planar object learned with a CAD model through a video or
                            a folder of pictures: one line a frame (state, quality, position)
  track --contour [--annotate OUT.mp4] VIDEO|FOLDER
                            follow whatever moves before a static camera (no learned object):
                            its contour and region each frame
  calibrate-handeye --poses DIR --images DIR --intrinsics FILE
       (--board COLSxROWS --square M | --apriltag SIZE_M [--tag-id N])
       [--eye-to-hand] [--method tsai|park|daniilidis]
                            the camera's pose on the gripper (eye in hand; --eye-to-hand: in
                            the robot's base frame) from robot poses (ViSP *_rPe_N.yaml,
                            base_from_gripper) and pictures of the target (*_image-N.png);
                            --board counts inner corners
  list                      every object in the catalogue
  get ID | get --name NAME  one object and its versions
  delete ID [--version N]   delete an object, or only its version N
  health                    SERVING (exit 0) or NOT_SERVING (exit 1), from grpc.health.v1
  help                      this text

--server defaults to $RECOG_SERVER, else localhost:50051. --deadline defaults to 60 seconds.
--json prints the response as protobuf JSON (proto field names, defaults included).
--units: the file's unit (scanner files such as the Mian set are in mm); default m.
exit status: 0 done, 1 the call or a file failed, 2 bad usage.
)";

constexpr int kExitFailed = 1;
constexpr int kExitUsage = 2;

int Usage(absl::string_view problem) {
  std::fprintf(stderr, "recog: %.*s\n(recog help shows the usage)\n",
               static_cast<int>(problem.size()), problem.data());
  return kExitUsage;
}

int Failed(const absl::Status& status) {
  std::fprintf(stderr, "recog: %s: %.*s\n", absl::StatusCodeToString(status.code()).c_str(),
               static_cast<int>(status.message().size()), status.message().data());
  return kExitFailed;
}

// What every command shares.
struct Session {
  const client::RecognitionClient& client;
  bool json = false;
};

void PrintJson(const google::protobuf::Message& message) {
  google::protobuf::util::JsonPrintOptions options;
  options.preserve_proto_field_names = true;
  options.always_print_primitive_fields = true;
  std::string out;
  // Only fails for Any with an unknown type, which the API does not use.
  (void)google::protobuf::util::MessageToJsonString(message, &out, options);
  std::printf("%s\n", out.c_str());
}

// Progress for slow calls, only for a person watching.
void Progress(const std::string& line) {
  if (isatty(STDERR_FILENO)) std::fprintf(stderr, "recog: %s\n", line.c_str());
}

absl::StatusOr<std::string> ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ", path));
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) return absl::DataLossError(absl::StrCat("cannot read ", path));
  return std::move(bytes).str();
}

// The intrinsics of a camera file (OpenCV YAML/XML or ViSP XML) as the API carries them.
absl::StatusOr<rv1::CameraIntrinsics> ReadIntrinsics(const std::string& path) {
  absl::StatusOr<std::string> bytes = ReadFile(path);
  if (!bytes.ok()) return bytes.status();
  absl::StatusOr<vision::CameraFile> file = vision::ParseCameraFile(*bytes);
  if (!file.ok()) {
    return absl::InvalidArgumentError(
        absl::StrCat(path, ": ", std::string(file.status().message())));
  }
  rv1::CameraIntrinsics k;
  k.set_fx(file->fx);
  k.set_fy(file->fy);
  k.set_cx(file->cx);
  k.set_cy(file->cy);
  for (double d : file->distortion) k.add_distortion(d);
  return k;
}

// The 3D file format its extension names.
absl::StatusOr<rv1::MeshFormat> FormatOf(const std::string& path) {
  const std::string lower = absl::AsciiStrToLower(path);
  if (absl::EndsWith(lower, ".ply")) return rv1::MESH_FORMAT_PLY;
  if (absl::EndsWith(lower, ".obj")) return rv1::MESH_FORMAT_OBJ;
  if (absl::EndsWith(lower, ".stl")) return rv1::MESH_FORMAT_STL;
  if (absl::EndsWith(lower, ".pcd")) return rv1::MESH_FORMAT_PCD;
  return absl::InvalidArgumentError(
      absl::StrCat(path, ": not a 3D file recog knows (.ply, .obj, .stl or .pcd)"));
}

// Metres per unit of --units (default metres).
absl::StatusOr<double> UnitOf(const cli::Args& args) {
  const std::string units = args.Last("units").value_or("m");
  if (units == "m") return 1.0;
  if (units == "mm") return 0.001;
  return absl::InvalidArgumentError(absl::StrCat("--units: m or mm, not ", units));
}

// The 3D file `path` as the API carries it, or a usage problem (first) or a file error.
struct FileRead {
  std::string usage;
  absl::Status status;
  rv1::Mesh mesh;
};

FileRead Read3dFile(const std::string& path, const cli::Args& args) {
  FileRead read;
  absl::StatusOr<rv1::MeshFormat> format = FormatOf(path);
  absl::StatusOr<double> unit = UnitOf(args);
  if (!format.ok() || !unit.ok()) {
    read.usage = std::string((format.ok() ? unit.status() : format.status()).message());
    return read;
  }
  absl::StatusOr<std::string> bytes = ReadFile(path);
  if (!bytes.ok()) {
    read.status = bytes.status();
    return read;
  }
  read.mesh.set_format(*format);
  read.mesh.set_unit_m(*unit);
  *read.mesh.mutable_data() = *std::move(bytes);
  return read;
}

// Writes --annotate OUT.ply: the scene file read here as the server reads it, with the models.
absl::Status AnnotateCloud(const rv1::Mesh& scene_file,
                           const std::vector<rv1::Detection>& detections,
                           const std::string& path) {
  const vision::ShapeFileFormat format =
      scene_file.format() == rv1::MESH_FORMAT_PCD   ? vision::ShapeFileFormat::kPcd
      : scene_file.format() == rv1::MESH_FORMAT_OBJ ? vision::ShapeFileFormat::kObj
      : scene_file.format() == rv1::MESH_FORMAT_STL ? vision::ShapeFileFormat::kStl
                                                    : vision::ShapeFileFormat::kPly;
  absl::StatusOr<vision::ShapeFile> scene =
      vision::ReadShapeFile(scene_file.data(), format, scene_file.unit_m());
  if (!scene.ok()) return scene.status();
  return cli::WriteAnnotatedCloud(scene->cloud, detections, path);
}

std::string KindName(rv1::ModelKind kind) {
  return absl::AsciiStrToLower(absl::StripPrefix(rv1::ModelKind_Name(kind), "MODEL_KIND_"));
}

std::string TimeText(const google::protobuf::Timestamp& t) {
  return absl::FormatTime("%Y-%m-%d %H:%M:%S", absl::FromUnixSeconds(t.seconds()),
                          absl::LocalTimeZone());
}

int SendLearn(const Session& session, const rv1::LearnObjectRequest& request,
              const std::string& path) {
  Progress(absl::StrCat("learning from ", path, "..."));
  absl::StatusOr<rv1::LearnObjectResponse> response = session.client.LearnObject(request);
  if (!response.ok()) return Failed(response.status());
  if (session.json) {
    PrintJson(*response);
  } else {
    std::printf("learned object %s \"%s\" version %u: %s (%.0f ms)\n",
                response->object().id().c_str(), response->object().name().c_str(),
                response->object().version(), response->model().summary().c_str(),
                response->learn_ms());
  }
  return 0;
}

void PoseToProto(const vision::SE3& pose, rv1::Pose& out) {
  for (int i = 0; i < 9; ++i) out.add_rotation(pose.rotation()(i / 3, i % 3));
  for (int i = 0; i < 3; ++i) out.add_translation(pose.translation()(i));
}

// learn --views DIR --intrinsics FILE: every picture *_N.png of DIR with its camera_from_object
// pose *_N.yaml (ViSP's vpPoseVector, cMo).
int LearnViews(const Session& session, const cli::Args& args, const std::string& dir,
               rv1::LearnObjectRequest& request) {
  for (const char* other : {"width-m", "mesh", "cad", "face", "units"}) {
    if (args.Last(other).has_value()) {
      return Usage(absl::StrCat("--", other, " is not for --views"));
    }
  }
  if (!args.operands.empty()) return Usage("learn --views DIR takes no IMAGE");
  const std::optional<std::string> intrinsics = args.Last("intrinsics");
  if (!intrinsics.has_value()) return Usage("learn --views needs --intrinsics FILE");
  absl::StatusOr<rv1::CameraIntrinsics> k = ReadIntrinsics(*intrinsics);
  if (!k.ok()) return Failed(k.status());
  absl::StatusOr<std::vector<vision::StationFiles>> files = vision::FindStationFiles(dir, dir);
  if (!files.ok()) return Failed(files.status());
  for (const vision::StationFiles& f : *files) {
    absl::StatusOr<std::string> text = ReadFile(f.pose.string());
    if (!text.ok()) return Failed(text.status());
    absl::StatusOr<vision::SE3> pose = vision::ParsePoseVectorFile(*text);
    if (!pose.ok()) {
      return Failed(absl::InvalidArgumentError(
          absl::StrCat(f.pose.string(), ": ", std::string(pose.status().message()))));
    }
    absl::StatusOr<std::string> image = ReadFile(f.image.string());
    if (!image.ok()) return Failed(image.status());
    rv1::PosedView& view = *request.mutable_views()->add_views();
    PoseToProto(*pose, *view.mutable_camera_from_object());
    *view.mutable_image()->mutable_encoded()->mutable_data() = *std::move(image);
    *view.mutable_intrinsics() = *k;
  }
  return SendLearn(session, request, dir);
}

int Learn(const Session& session, const std::vector<std::string>& argv) {
  absl::StatusOr<cli::Args> args =
      cli::ParseArgs(argv, {.with_value = {"name", "width-m", "object-id", "mesh", "units", "cad",
                                           "face", "views", "intrinsics"}});
  if (!args.ok()) return Usage(args.status().message());
  const std::optional<std::string> width = args->Last("width-m");
  const std::optional<std::string> mesh = args->Last("mesh");
  rv1::LearnObjectRequest request;
  request.set_name(args->Last("name").value_or(""));
  request.set_object_id(args->Last("object-id").value_or(""));
  if (request.name().empty() && request.object_id().empty()) return Usage("learn needs --name");
  if (const std::optional<std::string> views = args->Last("views")) {
    return LearnViews(session, *args, *views, request);
  }
  if (args->Last("intrinsics").has_value()) return Usage("--intrinsics goes with --views");
  if (mesh.has_value()) {
    if (width.has_value()) return Usage("--width-m is for images; a --mesh has its own size");
    if (args->Last("cad").has_value()) return Usage("--cad is for pictures; a --mesh is its own");
    if (!args->operands.empty()) return Usage("learn --mesh FILE takes no IMAGE");
    FileRead read = Read3dFile(*mesh, *args);
    if (!read.usage.empty()) return Usage(read.usage);
    if (!read.status.ok()) return Failed(read.status);
    *request.mutable_shape()->mutable_mesh() = std::move(read.mesh);
    return SendLearn(session, request, *mesh);
  }
  if (args->Last("units").has_value()) return Usage("--units goes with --mesh");
  if (args->operands.size() != 1) return Usage("learn needs exactly one IMAGE (or --mesh FILE)");
  double width_m = 0;
  if (!width.has_value()) return Usage("learn needs --width-m");
  if (!absl::SimpleAtod(*width, &width_m)) {
    return Usage(absl::StrCat("--width-m: not a number: ", *width));
  }
  const std::optional<std::string> cad = args->Last("cad");
  const std::optional<std::string> face = args->Last("face");
  if (cad.has_value() != face.has_value()) return Usage("--cad and --face go together");
  const std::string& path = args->operands[0];
  absl::StatusOr<std::string> image = ReadFile(path);
  if (!image.ok()) return Failed(image.status());
  rv1::PlanarSource& planar = *request.mutable_planar();
  planar.set_width_m(width_m);
  if (cad.has_value()) {
    // The picture's corners (top-left, top-right, bottom-right, bottom-left) show the CAD
    // vertices --face names.
    const std::vector<std::string> parts = absl::StrSplit(*face, ',');
    std::vector<int> vertices;
    for (const std::string& part : parts) {
      int v = -1;
      if (!absl::SimpleAtoi(part, &v) || v < 0) break;
      vertices.push_back(v);
    }
    if (vertices.size() != 4 || parts.size() != 4) {
      return Usage(absl::StrCat("--face: 4 CAD vertex numbers as A,B,C,D, not ", *face));
    }
    absl::StatusOr<std::string> text = ReadFile(*cad);
    if (!text.ok()) return Failed(text.status());
    absl::StatusOr<vision::CadModel> model = vision::ParseCao(*text);
    if (!model.ok()) {
      return Failed(absl::InvalidArgumentError(
          absl::StrCat(*cad, ": ", std::string(model.status().message()))));
    }
    absl::StatusOr<vision::ImageHeader> header = vision::ReadImageHeader(*image);
    if (!header.ok()) {
      return Failed(absl::InvalidArgumentError(
          absl::StrCat(path, ": ", std::string(header.status().message()))));
    }
    const double w = header->width, h = header->height;
    const double corners[4][2] = {{0, 0}, {w, 0}, {w, h}, {0, h}};
    for (int i = 0; i < 4; ++i) {
      if (vertices[i] >= static_cast<int>(model->points.size())) {
        return Usage(absl::StrCat("--face: ", *cad, " has ", model->points.size(),
                                  " vertices, no vertex ", vertices[i]));
      }
      rv1::Point2& p = *planar.add_image_points();
      p.set_x(corners[i][0]);
      p.set_y(corners[i][1]);
      const Eigen::Vector3d& v = model->points[static_cast<size_t>(vertices[i])];
      rv1::Point3& q = *planar.add_cad_points();
      q.set_x(v.x());
      q.set_y(v.y());
      q.set_z(v.z());
    }
    planar.mutable_cad_model()->set_format(rv1::MESH_FORMAT_CAO);
    *planar.mutable_cad_model()->mutable_data() = *std::move(text);
  }
  *planar.mutable_image()->mutable_encoded()->mutable_data() = *std::move(image);
  return SendLearn(session, request, path);
}

// One table, a row per detection and under a row with a pose, the pose.
void PrintDetectionTable(const google::protobuf::RepeatedPtrField<rv1::Detection>& detections) {
  std::printf("%-8s %-24s %4s %-7s %6s %4s %7s %7s\n", "ID", "NAME", "VER", "PRESENT", "SCORE",
              "INST", "INLIERS", "MATCHES");
  for (const rv1::Detection& d : detections) {
    std::printf("%-8s %-24s %4u %-7s %6.3f %4u %7u %7u\n", d.object().id().c_str(),
                d.object().name().c_str(), d.object().version(), d.present() ? "yes" : "no",
                d.score(), d.instance(), d.inliers(), d.matches());
    const rv1::Pose& pose = d.pose();
    if (d.present() && pose.rotation_size() == 9 && pose.translation_size() == 3) {
      const auto& r = pose.rotation();
      std::printf("         t = (%.4f, %.4f, %.4f) m  R = [%.4f %.4f %.4f; %.4f %.4f %.4f; "
                  "%.4f %.4f %.4f]\n",
                  pose.translation(0), pose.translation(1), pose.translation(2), r[0], r[1], r[2],
                  r[3], r[4], r[5], r[6], r[7], r[8]);
    }
  }
}

void PrintTimings(const rv1::Timings& t) {
  std::printf(
      "timings: decode %.1f ms, features %.1f ms, match %.1f ms, verify %.1f ms, total %.1f ms\n",
      t.decode_ms(), t.features_ms(), t.match_ms(), t.verify_ms(), t.total_ms());
}

// Sends `request`, prints the answer, then lets `annotate` draw it.
int SendRecognize(const Session& session, const rv1::RecognizeRequest& request,
                  const std::string& path,
                  const std::function<absl::Status(const rv1::RecognizeResponse&)>& annotate) {
  Progress(absl::StrCat("recognizing in ", path, "..."));
  absl::StatusOr<rv1::RecognizeResponse> response = session.client.Recognize(request);
  if (!response.ok()) return Failed(response.status());
  if (session.json) {
    PrintJson(*response);
  } else {
    PrintDetectionTable(response->detections());
    PrintTimings(response->timings());
  }
  if (absl::Status s = annotate(*response); !s.ok()) return Failed(s);
  return 0;
}

// `recognize --cloud FILE`: the 3D path.
int RecognizeCloud(const Session& session, const cli::Args& args, rv1::RecognizeRequest& request) {
  if (!args.operands.empty()) return Usage("recognize --cloud FILE takes no IMAGE");
  if (args.Last("pipeline").has_value()) return Usage("--pipeline is for images");
  const std::string path = *args.Last("cloud");
  const std::optional<std::string> annotate = args.Last("annotate");
  if (annotate.has_value() && !absl::EndsWith(absl::AsciiStrToLower(*annotate), ".ply")) {
    return Usage("--annotate with --cloud writes a .ply file");
  }
  FileRead read = Read3dFile(path, args);
  if (!read.usage.empty()) return Usage(read.usage);
  if (!read.status.ok()) return Failed(read.status);
  request.set_include_model_points(annotate.has_value());
  // The file goes into the request; a copy stays behind only to be annotated.
  *request.mutable_cloud_file() = annotate.has_value() ? read.mesh : std::move(read.mesh);

  return SendRecognize(session, request, path, [&](const rv1::RecognizeResponse& response) {
    if (!annotate.has_value()) return absl::OkStatus();
    const std::vector<rv1::Detection> found(response.detections().begin(),
                                            response.detections().end());
    return AnnotateCloud(read.mesh, found, *annotate);
  });
}

int Recognize(const Session& session, const std::vector<std::string>& argv) {
  absl::StatusOr<cli::Args> args = cli::ParseArgs(
      argv, {.with_value = {"annotate", "pipeline", "object-id", "cloud", "units", "intrinsics"}});
  if (!args.ok()) return Usage(args.status().message());
  rv1::RecognizeRequest request;
  if (auto ids = args->values.find("object-id"); ids != args->values.end()) {
    for (const std::string& id : ids->second) request.add_object_ids(id);
  }
  if (args->Last("cloud").has_value()) return RecognizeCloud(session, *args, request);
  if (args->Last("units").has_value()) return Usage("--units goes with --cloud");
  if (args->operands.size() != 1) return Usage("recognize needs exactly one IMAGE (or --cloud)");
  if (std::optional<std::string> intrinsics = args->Last("intrinsics")) {
    absl::StatusOr<rv1::CameraIntrinsics> k = ReadIntrinsics(*intrinsics);
    if (!k.ok()) return Failed(k.status());
    *request.mutable_intrinsics() = *std::move(k);
  }
  const std::string pipeline = args->Last("pipeline").value_or("default");
  if (pipeline == "paper") {
    request.set_planar_pipeline(rv1::PLANAR_PIPELINE_PAPER);
  } else if (pipeline != "default") {
    return Usage(absl::StrCat("--pipeline: paper or default, not ", pipeline));
  }
  const std::string& path = args->operands[0];
  absl::StatusOr<std::string> image = ReadFile(path);
  if (!image.ok()) return Failed(image.status());
  const std::optional<std::string> annotate = args->Last("annotate");
  // The bytes go into the request; a copy stays behind only to be drawn on.
  *request.mutable_image()->mutable_encoded()->mutable_data() =
      annotate.has_value() ? *image : *std::move(image);

  return SendRecognize(session, request, path, [&](const rv1::RecognizeResponse& response) {
    if (!annotate.has_value()) return absl::OkStatus();
    return cli::WriteAnnotated(*image, response, *annotate);
  });
}

// Prints an EstimatePose answer: every present instance, or the best rejected hypothesis.
void PrintPose(const Session& session, const rv1::EstimatePoseResponse& response) {
  if (session.json) {
    PrintJson(response);
    return;
  }
  google::protobuf::RepeatedPtrField<rv1::Detection> rows = response.instances();
  if (rows.empty()) *rows.Add() = response.detection();
  PrintDetectionTable(rows);
  PrintTimings(response.timings());
}

int Pose(const Session& session, const std::vector<std::string>& argv) {
  absl::StatusOr<cli::Args> args = cli::ParseArgs(
      argv, {.with_value = {"object-id", "cloud", "units", "version", "max-instances", "annotate",
                            "intrinsics"}});
  if (!args.ok()) return Usage(args.status().message());
  const std::optional<std::string> id = args->Last("object-id");
  const std::optional<std::string> cloud = args->Last("cloud");
  const std::optional<std::string> intrinsics = args->Last("intrinsics");
  if (!id.has_value()) return Usage("pose needs --object-id ID");
  if (cloud.has_value() == (args->operands.size() == 1) || args->operands.size() > 1) {
    return Usage("pose needs --cloud FILE (3D objects) or one IMAGE with --intrinsics FILE");
  }
  if (cloud.has_value() && intrinsics.has_value()) {
    return Usage("--intrinsics is for images; a --cloud is already metric");
  }
  if (!cloud.has_value() && !intrinsics.has_value()) {
    return Usage("pose IMAGE needs --intrinsics FILE (OpenCV YAML/XML or ViSP XML)");
  }
  if (!cloud.has_value() && args->Last("units").has_value()) {
    return Usage("--units goes with --cloud");
  }
  rv1::EstimatePoseRequest request;
  request.set_object_id(*id);
  if (std::optional<std::string> version = args->Last("version")) {
    uint32_t n = 0;
    if (!absl::SimpleAtoi(*version, &n) || n == 0) {
      return Usage(absl::StrCat("--version: a version number >= 1, not ", *version));
    }
    request.set_version(n);
  }
  if (std::optional<std::string> most = args->Last("max-instances")) {
    uint32_t n = 0;
    if (!absl::SimpleAtoi(*most, &n) || n == 0) {
      return Usage(absl::StrCat("--max-instances: a count >= 1, not ", *most));
    }
    request.set_max_instances(n);
  }
  const std::optional<std::string> annotate = args->Last("annotate");
  const std::string extension = cloud.has_value() ? ".ply" : ".png";
  if (annotate.has_value() && !absl::EndsWith(absl::AsciiStrToLower(*annotate), extension)) {
    return Usage(absl::StrCat("--annotate writes a ", extension, " file here"));
  }

  if (!cloud.has_value()) {
    const std::string& path = args->operands[0];
    absl::StatusOr<rv1::CameraIntrinsics> k = ReadIntrinsics(*intrinsics);
    if (!k.ok()) return Failed(k.status());
    *request.mutable_intrinsics() = *std::move(k);
    absl::StatusOr<std::string> image = ReadFile(path);
    if (!image.ok()) return Failed(image.status());
    *request.mutable_image()->mutable_encoded()->mutable_data() = *image;
    Progress(absl::StrCat("estimating the pose of object ", *id, " in ", path, "..."));
    absl::StatusOr<rv1::EstimatePoseResponse> response = session.client.EstimatePose(request);
    if (!response.ok()) return Failed(response.status());
    PrintPose(session, *response);
    if (annotate.has_value()) {
      rv1::RecognizeResponse drawn;
      *drawn.mutable_detections() = response->instances();
      if (absl::Status s = cli::WriteAnnotated(*image, drawn, *annotate); !s.ok()) return Failed(s);
    }
    return 0;
  }

  FileRead read = Read3dFile(*cloud, *args);
  if (!read.usage.empty()) return Usage(read.usage);
  if (!read.status.ok()) return Failed(read.status);
  request.set_include_model_points(annotate.has_value());
  *request.mutable_cloud_file() = annotate.has_value() ? read.mesh : std::move(read.mesh);
  Progress(absl::StrCat("estimating the pose of object ", *id, " in ", *cloud, "..."));
  absl::StatusOr<rv1::EstimatePoseResponse> response = session.client.EstimatePose(request);
  if (!response.ok()) return Failed(response.status());
  PrintPose(session, *response);
  if (annotate.has_value()) {
    const std::vector<rv1::Detection> found(response->instances().begin(),
                                            response->instances().end());
    if (absl::Status s = AnnotateCloud(read.mesh, found, *annotate); !s.ok()) return Failed(s);
  }
  return 0;
}

int Track(const Session& session, const std::vector<std::string>& argv) {
  absl::StatusOr<cli::Args> args = cli::ParseArgs(
      argv, {.with_value = {"object-id", "intrinsics", "version", "annotate"},
             .switches = {"contour"}});
  if (!args.ok()) return Usage(args.status().message());
  const std::optional<std::string> id = args->Last("object-id");
  const std::optional<std::string> intrinsics = args->Last("intrinsics");
  const bool contour = args->switches.contains("contour");
  if (contour && (id.has_value() || intrinsics.has_value() || args->Last("version"))) {
    return Usage(
        "track --contour follows whatever moves: no --object-id, --intrinsics or --version");
  }
  if ((!contour && (!id.has_value() || !intrinsics.has_value())) || args->operands.size() != 1) {
    return Usage("track needs --object-id ID and --intrinsics FILE (or --contour) and one VIDEO or "
                 "FOLDER");
  }
  const std::optional<std::string> annotate = args->Last("annotate");
  if (annotate.has_value() && !absl::EndsWith(absl::AsciiStrToLower(*annotate), ".mp4")) {
    return Usage("--annotate writes an .mp4 video");
  }
  rv1::TrackRequest first;
  if (contour) {
    first.set_mode(rv1::TRACK_MODE_CONTOUR);
  } else {
    first.set_object_id(*id);
    // A recording, sent frame by frame: each frame is answered for itself, detections included.
    first.set_detection(rv1::DETECTION_MODE_IN_FRAME);
    if (std::optional<std::string> version = args->Last("version")) {
      uint32_t n = 0;
      if (!absl::SimpleAtoi(*version, &n) || n == 0) {
        return Usage(absl::StrCat("--version: a version number >= 1, not ", *version));
      }
      first.set_version(n);
    }
    absl::StatusOr<rv1::CameraIntrinsics> k = ReadIntrinsics(*intrinsics);
    if (!k.ok()) return Failed(k.status());
    *first.mutable_intrinsics() = *std::move(k);
  }
  const std::string& path = args->operands[0];
  absl::StatusOr<std::unique_ptr<cli::FrameSource>> frames = cli::FrameSource::Open(path);
  if (!frames.ok()) return Failed(frames.status());

  Progress(contour ? absl::StrCat("following what moves through ", path, "...")
                   : absl::StrCat("tracking object ", *id, " through ", path, "..."));
  std::unique_ptr<client::TrackStreamCall> call = session.client.OpenTrackStream();
  int read = 0, sent = 0, tracked = 0, skipped = 0;
  while (true) {
    absl::StatusOr<std::optional<rv1::Image>> frame = (*frames)->Next();
    ++read;  // the frame's number: its place in the video or the folder
    if (absl::IsInvalidArgument(frame.status())) {
      // One unreadable picture of a recording is not the end of it: named, skipped, and the exit
      // status says so.
      ++skipped;
      std::fprintf(stderr, "recog: skipped %s\n", std::string(frame.status().message()).c_str());
      continue;
    }
    if (!frame.ok()) return Failed(frame.status());
    if (!frame->has_value()) break;
    rv1::TrackRequest request = sent++ == 0 ? first : rv1::TrackRequest();
    *request.mutable_frame() = **std::move(frame);
    request.set_frame_id(static_cast<uint64_t>(read));
    absl::StatusOr<rv1::TrackResponse> answer = call->Send(request);
    if (!answer.ok()) return Failed(answer.status());
    if (answer->tracked()) ++tracked;
    if (session.json) {
      rv1::TrackResponse line = *answer;
      line.clear_contour();  // one line a frame; the model's edges go to --annotate
      PrintJson(line);
    } else {
      const std::string state = absl::AsciiStrToLower(
          absl::StripPrefix(rv1::TrackState_Name(answer->state()), "TRACK_STATE_"));
      std::printf("frame %-5llu %-12s quality %.2f",
                  static_cast<unsigned long long>(answer->frame_id()), state.c_str(),
                  answer->quality());
      if (answer->tracked() && contour) {
        const rv1::Region& r = answer->region();
        std::printf("  region %.0fx%.0f at (%.0f, %.0f), %d vertices", r.width(), r.height(),
                    r.x(), r.y(), answer->polygon_size());
      } else if (answer->tracked()) {
        std::printf("  t = (%.4f, %.4f, %.4f) m", answer->pose().translation(0),
                    answer->pose().translation(1), answer->pose().translation(2));
      }
      if (!answer->error().empty()) std::printf("  %s", answer->error().c_str());
      std::printf("  %.1f ms\n", answer->latency_ms());
    }
    if (annotate.has_value()) {
      if (absl::Status s = (*frames)->Annotate(*answer, *annotate); !s.ok()) return Failed(s);
    }
  }
  if (absl::Status s = call->Finish(); !s.ok()) return Failed(s);
  if (sent == 0) return Failed(absl::InvalidArgumentError(absl::StrCat(path, ": no frames")));
  if (!session.json) {
    std::printf("%d frames, %d tracked", sent, tracked);
    if (skipped > 0) std::printf(", %d skipped (pictures that do not decode)", skipped);
    std::printf("\n");
  }
  return skipped > 0 ? 1 : 0;
}

// --board COLSxROWS --square M or --apriltag SIZE [--tag-id N]; a usage problem otherwise.
absl::StatusOr<rv1::CalibrationTarget> TargetOf(const cli::Args& args) {
  const std::optional<std::string> board = args.Last("board"), square = args.Last("square");
  const std::optional<std::string> tag = args.Last("apriltag"), id = args.Last("tag-id");
  rv1::CalibrationTarget target;
  if (board.has_value() == tag.has_value()) {
    return absl::InvalidArgumentError(
        "calibrate-handeye needs the target: --board COLSxROWS --square M, or --apriltag SIZE_M");
  }
  if (board.has_value()) {
    const std::vector<std::string> sides = absl::StrSplit(*board, 'x');
    uint32_t columns = 0, rows = 0;
    double side = 0;
    if (sides.size() != 2 || !absl::SimpleAtoi(sides[0], &columns) ||
        !absl::SimpleAtoi(sides[1], &rows)) {
      return absl::InvalidArgumentError(
          absl::StrCat("--board: inner corners as COLSxROWS (e.g. 9x6), not ", *board));
    }
    if (!square.has_value() || !absl::SimpleAtod(*square, &side)) {
      return absl::InvalidArgumentError("--board needs --square M, the square's side in metres");
    }
    if (id.has_value()) return absl::InvalidArgumentError("--tag-id goes with --apriltag");
    target.mutable_chessboard()->set_inner_columns(columns);
    target.mutable_chessboard()->set_inner_rows(rows);
    target.mutable_chessboard()->set_square_m(side);
    return target;
  }
  double size = 0;
  int32_t n = -1;
  if (!absl::SimpleAtod(*tag, &size)) {
    return absl::InvalidArgumentError(
        absl::StrCat("--apriltag: the tag's side in metres, not ", *tag));
  }
  if (id.has_value() && !absl::SimpleAtoi(*id, &n)) {
    return absl::InvalidArgumentError(absl::StrCat("--tag-id: a tag number, not ", *id));
  }
  if (square.has_value()) return absl::InvalidArgumentError("--square goes with --board");
  target.mutable_apriltag()->set_size_m(size);
  target.mutable_apriltag()->set_id(n);
  return target;
}

int CalibrateHandEye(const Session& session, const std::vector<std::string>& argv) {
  absl::StatusOr<cli::Args> args = cli::ParseArgs(
      argv, {.with_value = {"poses", "images", "intrinsics", "board", "square", "apriltag",
                            "tag-id", "method"},
             .switches = {"eye-to-hand"}});
  if (!args.ok()) return Usage(args.status().message());
  const std::optional<std::string> poses = args->Last("poses"), images = args->Last("images");
  const std::optional<std::string> intrinsics = args->Last("intrinsics");
  if (!poses.has_value() || !images.has_value() || !intrinsics.has_value()) {
    return Usage("calibrate-handeye needs --poses DIR --images DIR --intrinsics FILE");
  }
  if (!args->operands.empty()) return Usage("calibrate-handeye takes no operands");
  absl::StatusOr<rv1::CalibrationTarget> target = TargetOf(*args);
  if (!target.ok()) return Usage(target.status().message());
  rv1::CalibrateHandEyeRequest request;
  *request.mutable_target() = *std::move(target);
  const std::string method = args->Last("method").value_or("tsai");
  if (method == "tsai") {
    request.set_method(rv1::HAND_EYE_METHOD_TSAI);
  } else if (method == "park") {
    request.set_method(rv1::HAND_EYE_METHOD_PARK);
  } else if (method == "daniilidis") {
    request.set_method(rv1::HAND_EYE_METHOD_DANIILIDIS);
  } else {
    return Usage(absl::StrCat("--method: tsai, park or daniilidis, not ", method));
  }
  const bool eye_to_hand = args->switches.contains("eye-to-hand");
  request.set_setup(eye_to_hand ? rv1::HAND_EYE_SETUP_EYE_TO_HAND
                                : rv1::HAND_EYE_SETUP_EYE_IN_HAND);

  absl::StatusOr<rv1::CameraIntrinsics> k = ReadIntrinsics(*intrinsics);
  if (!k.ok()) return Failed(k.status());
  *request.mutable_intrinsics() = *std::move(k);
  absl::StatusOr<std::vector<vision::StationFiles>> files =
      vision::FindStationFiles(*poses, *images);
  if (!files.ok()) return Failed(files.status());
  for (const vision::StationFiles& f : *files) {
    absl::StatusOr<std::string> text = ReadFile(f.pose.string());
    if (!text.ok()) return Failed(text.status());
    absl::StatusOr<vision::SE3> robot = vision::ParsePoseVectorFile(*text);
    if (!robot.ok()) {
      return Failed(absl::InvalidArgumentError(
          absl::StrCat(f.pose.string(), ": ", std::string(robot.status().message()))));
    }
    absl::StatusOr<std::string> image = ReadFile(f.image.string());
    if (!image.ok()) return Failed(image.status());
    rv1::HandEyeStation& station = *request.add_stations();
    PoseToProto(*robot, *station.mutable_base_from_gripper());
    *station.mutable_image()->mutable_encoded()->mutable_data() = *std::move(image);
  }
  Progress(absl::StrCat("calibrating from ", files->size(), " stations..."));
  absl::StatusOr<rv1::CalibrateHandEyeResponse> response = session.client.CalibrateHandEye(request);
  if (!response.ok()) return Failed(response.status());
  if (session.json) {
    PrintJson(*response);
    return 0;
  }
  const rv1::Pose& x = response->transform();
  std::printf("%s (p = R p_camera + t), %u of %zu stations, residual %.3f deg / %.2f mm\n",
              response->frame().c_str(), response->stations_used(), files->size(),
              response->residual_rotation_deg(), response->residual_translation_m() * 1000);
  for (int r = 0; r < 3; ++r) {
    std::printf("  %10.6f %10.6f %10.6f   %10.6f\n", x.rotation(3 * r), x.rotation(3 * r + 1),
                x.rotation(3 * r + 2), x.translation(r));
  }
  for (int i = 0; i < response->stations_size(); ++i) {
    const rv1::HandEyeStationResult& s = response->stations(i);
    if (s.used()) {
      std::printf("  station %d (%s): %.3f deg, %.2f mm, target %.2f px\n", (*files)[i].number,
                  (*files)[i].image.filename().c_str(), s.residual_rotation_deg(),
                  s.residual_translation_m() * 1000, s.target_rms_px());
    } else {
      std::printf("  station %d (%s): skipped: %s\n", (*files)[i].number,
                  (*files)[i].image.filename().c_str(), s.skipped_reason().c_str());
    }
  }
  return 0;
}

int List(const Session& session, const std::vector<std::string>& argv) {
  if (!argv.empty()) return Usage("list takes no arguments");
  // Every page, printed as one response.
  rv1::ListObjectsResponse all;
  rv1::ListObjectsRequest request;
  request.set_page_size(1000);
  do {
    absl::StatusOr<rv1::ListObjectsResponse> page = session.client.ListObjects(request);
    if (!page.ok()) return Failed(page.status());
    for (rv1::ObjectInfo& o : *page->mutable_objects()) *all.add_objects() = std::move(o);
    request.set_page_token(page->next_page_token());
  } while (!request.page_token().empty());
  if (session.json) {
    PrintJson(all);
    return 0;
  }
  std::printf("%-8s %-24s %-16s %7s  %s\n", "ID", "NAME", "KIND", "LATEST", "CREATED");
  for (const rv1::ObjectInfo& o : all.objects()) {
    std::printf("%-8s %-24s %-16s %7u  %s\n", o.id().c_str(), o.name().c_str(),
                KindName(o.kind()).c_str(), o.latest_version(), TimeText(o.created()).c_str());
  }
  return 0;
}

int Get(const Session& session, const std::vector<std::string>& argv) {
  absl::StatusOr<cli::Args> args = cli::ParseArgs(argv, {.with_value = {"name"}});
  if (!args.ok()) return Usage(args.status().message());
  rv1::GetObjectRequest request;
  const std::optional<std::string> name = args->Last("name");
  if (name.has_value() == (args->operands.size() == 1) || args->operands.size() > 1) {
    return Usage("get needs an ID or --name NAME");
  }
  if (name.has_value()) {
    request.set_name(*name);
  } else {
    request.set_object_id(args->operands[0]);
  }
  absl::StatusOr<rv1::GetObjectResponse> response = session.client.GetObject(request);
  if (!response.ok()) return Failed(response.status());
  if (session.json) {
    PrintJson(*response);
    return 0;
  }
  const rv1::ObjectInfo& o = response->object();
  std::printf("object %s \"%s\", %s, created %s, latest version %u\n", o.id().c_str(),
              o.name().c_str(), KindName(o.kind()).c_str(), TimeText(o.created()).c_str(),
              o.latest_version());
  std::printf("%7s  %-19s %10s  %s\n", "VERSION", "CREATED", "BYTES", "SUMMARY");
  for (const rv1::ModelVersion& v : o.versions()) {
    std::printf("%7u  %-19s %10llu  %s\n", v.version(), TimeText(v.created()).c_str(),
                static_cast<unsigned long long>(v.model_bytes()), v.summary().c_str());
  }
  return 0;
}

int Delete(const Session& session, const std::vector<std::string>& argv) {
  absl::StatusOr<cli::Args> args = cli::ParseArgs(argv, {.with_value = {"version"}});
  if (!args.ok()) return Usage(args.status().message());
  if (args->operands.size() != 1) return Usage("delete needs exactly one ID");
  rv1::DeleteObjectRequest request;
  request.set_object_id(args->operands[0]);
  if (std::optional<std::string> version = args->Last("version")) {
    uint32_t n = 0;
    if (!absl::SimpleAtoi(*version, &n) || n == 0) {
      return Usage(absl::StrCat("--version: a version number >= 1, not ", *version));
    }
    request.set_version(n);
  }
  absl::StatusOr<rv1::DeleteObjectResponse> response = session.client.DeleteObject(request);
  if (!response.ok()) return Failed(response.status());
  if (session.json) {
    PrintJson(*response);
  } else {
    std::printf("deleted %u version(s) of object %s\n", response->deleted_versions(),
                request.object_id().c_str());
  }
  return 0;
}

int Health(const Session& session, const std::vector<std::string>& argv) {
  if (!argv.empty()) return Usage("health takes no arguments");
  absl::StatusOr<bool> serving = session.client.Serving();
  if (!serving.ok()) return Failed(serving.status());
  const char* status = *serving ? "SERVING" : "NOT_SERVING";
  if (session.json) {
    std::printf("{\"status\":\"%s\"}\n", status);  // grpc.health.v1.HealthCheckResponse's JSON
  } else {
    std::printf("%s\n", status);
  }
  return *serving ? 0 : kExitFailed;
}

}  // namespace

int main(int argc, char** argv) {
  const std::vector<std::string> all(argv + 1, argv + argc);
  absl::StatusOr<cli::Args> global = cli::ParseArgs(all, {.with_value = {"server", "deadline"},
                                                          .switches = {"json", "help"},
                                                          .stop_at_operand = true});
  if (!global.ok()) return Usage(global.status().message());
  if (global->switches.contains("help")) {
    std::fputs(kUsage, stdout);
    return 0;
  }
  if (global->operands.empty()) return Usage("no command given");
  const std::string& command = global->operands[0];
  const std::vector<std::string> rest(global->operands.begin() + 1, global->operands.end());
  if (command == "help") {
    std::fputs(kUsage, stdout);
    return 0;
  }

  client::ClientOptions options;
  if (std::optional<std::string> deadline = global->Last("deadline")) {
    double seconds = 0;
    if (!absl::SimpleAtod(*deadline, &seconds) || !(seconds > 0)) {
      return Usage(absl::StrCat("--deadline: seconds > 0, not ", *deadline));
    }
    options.deadline = absl::Seconds(seconds);
  }
  const char* env_server = std::getenv("RECOG_SERVER");
  const std::string server = global->Last("server").value_or(
      env_server != nullptr && *env_server != '\0' ? env_server : "localhost:50051");
  const client::RecognitionClient client(server, options);
  const Session session{client, global->switches.contains("json")};

  if (command == "learn") return Learn(session, rest);
  if (command == "recognize") return Recognize(session, rest);
  if (command == "pose") return Pose(session, rest);
  if (command == "track") return Track(session, rest);
  if (command == "calibrate-handeye") return CalibrateHandEye(session, rest);
  if (command == "list") return List(session, rest);
  if (command == "get") return Get(session, rest);
  if (command == "delete") return Delete(session, rest);
  if (command == "health") return Health(session, rest);
  return Usage(absl::StrCat("unknown command ", command));
}

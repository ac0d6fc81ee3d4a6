// recognition.v1.Recognition through a real server on a loopback port over a temp SQLite store.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <memory>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <grpcpp/client_context.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <gtest/gtest.h>

#include "health.grpc.pb.h"
#include "server/admission_gate.h"
#include "tests/server/test_server.h"
#include "tests/vision/planar/soft_discs.h"

namespace {

namespace rv1 = recognition::v1;
using testing_server::EncodePng;
using testing_server::PlanarLearnRequest;
using testing_server::TestServer;
using testing_server::TexturedImage;

constexpr int64_t kTestMaxPixels = 300'000;

class ServiceTest : public ::testing::Test {
 protected:
  void SetUp() override { StartServer(Options()); }

  static server::ServerOptions Options() {
    server::ServerOptions options = testing_server::QuietOptions();
    options.service.limits.max_image_pixels = kTestMaxPixels;
    return options;
  }

  void StartServer(server::ServerOptions options, bool attach_store = true) {
    stub_.reset();
    server_.reset();
    absl::StatusOr<std::unique_ptr<TestServer>> server = TestServer::Start(options, attach_store);
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = *std::move(server);
    stub_ = server_->NewStub();
  }

  static void SetDeadline(grpc::ClientContext& context, std::chrono::milliseconds timeout) {
    context.set_deadline(std::chrono::system_clock::now() + timeout);
  }

  grpc::Status Learn(const rv1::LearnObjectRequest& request, rv1::LearnObjectResponse* response) {
    grpc::ClientContext context;
    SetDeadline(context, std::chrono::seconds(60));
    return stub_->LearnObject(&context, request, response);
  }

  grpc::StatusCode LearnCode(const rv1::LearnObjectRequest& request) {
    rv1::LearnObjectResponse response;
    return Learn(request, &response).error_code();
  }

  // Learns a textured picture as `name`; fails the test if it does not work.
  rv1::ObjectRef LearnTextured(const std::string& name, uint64_t seed) {
    rv1::LearnObjectResponse response;
    grpc::Status status =
        Learn(PlanarLearnRequest(name, EncodePng(TexturedImage(256, 256, seed))), &response);
    EXPECT_TRUE(status.ok()) << status.error_message();
    return response.object();
  }

  grpc::Status Recognize(const rv1::RecognizeRequest& request, rv1::RecognizeResponse* response,
                         std::chrono::milliseconds timeout = std::chrono::seconds(60)) {
    grpc::ClientContext context;
    SetDeadline(context, timeout);
    return stub_->Recognize(&context, request, response);
  }

  static rv1::RecognizeRequest RecognizeRequestFor(const std::string& bytes) {
    rv1::RecognizeRequest request;
    request.mutable_image()->mutable_encoded()->set_data(bytes);
    return request;
  }

  grpc::Status List(uint32_t page_size, const std::string& token,
                    rv1::ListObjectsResponse* response) {
    grpc::ClientContext context;
    rv1::ListObjectsRequest request;
    request.set_page_size(page_size);
    request.set_page_token(token);
    return stub_->ListObjects(&context, request, response);
  }

  grpc::Status Get(const std::string& id, const std::string& name,
                   rv1::GetObjectResponse* response) {
    grpc::ClientContext context;
    rv1::GetObjectRequest request;
    request.set_object_id(id);
    request.set_name(name);
    return stub_->GetObject(&context, request, response);
  }

  grpc::Status Delete(const std::string& id, uint32_t version,
                      rv1::DeleteObjectResponse* response) {
    grpc::ClientContext context;
    rv1::DeleteObjectRequest request;
    request.set_object_id(id);
    request.set_version(version);
    return stub_->DeleteObject(&context, request, response);
  }

  std::unique_ptr<TestServer> server_;
  std::unique_ptr<rv1::Recognition::Stub> stub_;
};

// --- LearnObject
// -----------------------------------------------------------------------------------

TEST_F(ServiceTest, LearnCreatesObjectVersionOne) {
  rv1::LearnObjectResponse response;
  grpc::Status status =
      Learn(PlanarLearnRequest("poster", EncodePng(TexturedImage(320, 240, 1))), &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_FALSE(response.object().id().empty());
  EXPECT_EQ(response.object().name(), "poster");
  EXPECT_EQ(response.object().version(), 1u);
  EXPECT_EQ(response.model().version(), 1u);
  EXPECT_EQ(response.model().kind(), rv1::MODEL_KIND_PLANAR_ZERNIKE);
  EXPECT_GT(response.model().model_bytes(), 0u);
  EXPECT_GT(response.model().created().seconds(), 0);
  EXPECT_TRUE(response.model().summary().starts_with("features=")) << response.model().summary();
  EXPECT_TRUE(response.model().summary().ends_with("image=320x240 width_m=0.2"))
      << response.model().summary();  // a textured picture: no blobs
  EXPECT_GT(response.learn_ms(), 0);
}

TEST_F(ServiceTest, LearnWithObjectIdAddsVersions) {
  const rv1::ObjectRef first = LearnTextured("mug", 2);
  const std::string png = EncodePng(TexturedImage(256, 256, 3));

  rv1::LearnObjectRequest request = PlanarLearnRequest("", png);
  request.set_object_id(first.id());
  rv1::LearnObjectResponse response;
  ASSERT_TRUE(Learn(request, &response).ok());
  EXPECT_EQ(response.object().id(), first.id());
  EXPECT_EQ(response.object().name(), "mug");
  EXPECT_EQ(response.object().version(), 2u);

  request.set_name("mug");  // the same name is allowed
  ASSERT_TRUE(Learn(request, &response).ok());
  EXPECT_EQ(response.object().version(), 3u);

  request.set_name("cup");
  EXPECT_EQ(LearnCode(request), grpc::StatusCode::INVALID_ARGUMENT);

  request.set_name("");
  request.set_object_id("987654");
  EXPECT_EQ(LearnCode(request), grpc::StatusCode::NOT_FOUND);
}

TEST_F(ServiceTest, LearnDuplicateNameIsAlreadyExists) {
  LearnTextured("box", 4);
  EXPECT_EQ(LearnCode(PlanarLearnRequest("box", EncodePng(TexturedImage(256, 256, 5)))),
            grpc::StatusCode::ALREADY_EXISTS);
}

TEST_F(ServiceTest, LearnAcceptsNamesUpTo128Characters) {
  std::string accented;
  for (int i = 0; i < 128; ++i) accented += "\xc3\xa9";  // 128 characters, 256 bytes
  EXPECT_EQ(LearnTextured(accented, 6).name(), accented);
  EXPECT_EQ(LearnTextured(std::string(128, 'n'), 7).name(), std::string(128, 'n'));
}

struct BadLearn {
  std::string label;
  rv1::LearnObjectRequest request;
};

TEST_F(ServiceTest, LearnRejectsBadInputWithInvalidArgument) {
  const std::string png = EncodePng(TexturedImage(256, 256, 8));
  std::vector<BadLearn> cases;
  auto add = [&](std::string label, auto edit) {
    rv1::LearnObjectRequest request = PlanarLearnRequest("thing", png);
    edit(request);
    cases.push_back({std::move(label), std::move(request)});
  };
  add("empty image bytes",
      [](auto& r) { r.mutable_planar()->mutable_image()->mutable_encoded()->clear_data(); });
  add("corrupt image bytes", [](auto& r) {
    r.mutable_planar()->mutable_image()->mutable_encoded()->set_data(
        "\x89PNG\r\n\x1a\nnot really a png");
  });
  add("oversized image", [](auto& r) {
    r.mutable_planar()->mutable_image()->mutable_encoded()->set_data(
        EncodePng(TexturedImage(600, 600, 9)));  // 360000 pixels > kTestMaxPixels
  });
  add("no image", [](auto& r) { r.mutable_planar()->clear_image(); });
  add("raw image without format", [](auto& r) {
    rv1::RawImage& raw = *r.mutable_planar()->mutable_image()->mutable_raw();
    raw.set_width(64);
    raw.set_height(64);
    raw.set_data(std::string(64 * 64, '\x7f'));
  });
  add("raw image too short", [](auto& r) {
    rv1::RawImage& raw = *r.mutable_planar()->mutable_image()->mutable_raw();
    raw.set_format(rv1::PIXEL_FORMAT_GRAY8);
    raw.set_width(64);
    raw.set_height(64);
    raw.set_data(std::string(100, '\x7f'));
  });
  add("width_m 0", [](auto& r) { r.mutable_planar()->set_width_m(0); });
  add("width_m NaN", [](auto& r) { r.mutable_planar()->set_width_m(std::nan("")); });
  add("width_m negative", [](auto& r) { r.mutable_planar()->set_width_m(-0.1); });
  add("width_m infinite",
      [](auto& r) { r.mutable_planar()->set_width_m(std::numeric_limits<double>::infinity()); });
  add("empty name", [](auto& r) { r.set_name(""); });
  add("129-character name", [](auto& r) { r.set_name(std::string(129, 'n')); });
  add("name with a newline", [](auto& r) { r.set_name("two\nlines"); });
  add("name with DEL", [](auto& r) { r.set_name("del\x7f"); });
  add("name with a C1 control", [](auto& r) { r.set_name("c1\xc2\x85"); });
  add("3 image points", [](auto& r) {
    for (int i = 0; i < 3; ++i) r.mutable_planar()->add_image_points();
    for (int i = 0; i < 3; ++i) r.mutable_planar()->add_cad_points();
  });
  add("4 image points, no CAD points", [](auto& r) {
    for (int i = 0; i < 4; ++i) r.mutable_planar()->add_image_points();
  });
  add("non-finite image point", [](auto& r) {
    for (int i = 0; i < 4; ++i) r.mutable_planar()->add_image_points()->set_x(i == 2 ? NAN : i);
    for (int i = 0; i < 4; ++i) r.mutable_planar()->add_cad_points();
  });
  add("CAD points of a box's corners, not of one face", [](auto& r) {
    const double cad[4][3] = {{0, 0, 0}, {0.165, 0, 0}, {0.165, 0, -0.08}, {0.165, 0.068, -0.08}};
    for (int i = 0; i < 4; ++i) {
      rv1::Point2& p = *r.mutable_planar()->add_image_points();
      p.set_x(i == 1 || i == 2 ? 255 : 0);
      p.set_y(i >= 2 ? 255 : 0);
      rv1::Point3& q = *r.mutable_planar()->add_cad_points();
      q.set_x(cad[i][0]);
      q.set_y(cad[i][1]);
      q.set_z(cad[i][2]);
    }
  });
  add("CAD model without its correspondences", [](auto& r) {
    r.mutable_planar()->mutable_cad_model()->set_format(rv1::MESH_FORMAT_CAO);
    r.mutable_planar()->mutable_cad_model()->set_data(testing_server::kTeaboxCao);
  });
  add("CAD model not in CAO", [](auto& r) {
    testing_server::AddTeaboxFace(*r.mutable_planar(), 256, 256);
    r.mutable_planar()->mutable_cad_model()->set_format(rv1::MESH_FORMAT_PLY);
    r.mutable_planar()->mutable_cad_model()->set_data("ply\nformat ascii 1.0\nend_header\n");
  });
  add("CAD model a truncated CAO", [](auto& r) {
    testing_server::AddTeaboxFace(*r.mutable_planar(), 256, 256);
    r.mutable_planar()->mutable_cad_model()->set_format(rv1::MESH_FORMAT_CAO);
    r.mutable_planar()->mutable_cad_model()->set_data("V1\n8\n0 0 0\n");
  });
  add("CAD model whose face the picture shows from behind", [](auto& r) {
    testing_server::AddTeaboxFace(*r.mutable_planar(), 256, 256);
    for (int i = 0; i < 4; ++i) {  // mirrored: the same CAD corners at the other side's pixels
      rv1::Point2& p = *r.mutable_planar()->mutable_image_points(i);
      p.set_x(256 - p.x());
    }
    r.mutable_planar()->mutable_cad_model()->set_format(rv1::MESH_FORMAT_CAO);
    r.mutable_planar()->mutable_cad_model()->set_data(testing_server::kTeaboxCao);
  });
  add("CAD points on no face of the CAD model", [](auto& r) {
    testing_server::AddTeaboxFace(*r.mutable_planar(), 256, 256);
    for (int i = 0; i < 4; ++i) {  // 2 cm inside the box
      rv1::Point3& q = *r.mutable_planar()->mutable_cad_points(i);
      q.set_y(q.y() + 0.02);
    }
    r.mutable_planar()->mutable_cad_model()->set_format(rv1::MESH_FORMAT_CAO);
    r.mutable_planar()->mutable_cad_model()->set_data(testing_server::kTeaboxCao);
  });
  add("no source", [](auto& r) { r.clear_planar(); });

  for (const BadLearn& c : cases) {
    rv1::LearnObjectResponse response;
    grpc::Status status = Learn(c.request, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT)
        << c.label << ": " << status.error_message();
    EXPECT_FALSE(status.error_message().empty()) << c.label;
  }
  // None of them left an object behind.
  rv1::ListObjectsResponse list;
  ASSERT_TRUE(List(0, "", &list).ok());
  EXPECT_EQ(list.objects_size(), 0);
}

TEST_F(ServiceTest, InvalidArgumentNamesTheField) {
  rv1::LearnObjectRequest request = PlanarLearnRequest("thing", "");
  rv1::LearnObjectResponse response;
  EXPECT_NE(Learn(request, &response).error_message().find("planar.image"), std::string::npos);
  request.mutable_planar()->set_width_m(0);
  EXPECT_NE(Learn(request, &response).error_message().find("planar.width_m"), std::string::npos);
}

// --- Recognize
// -------------------------------------------------------------------------------------

TEST_F(ServiceTest, RecognizeOverEmptyCatalogueFindsNothing) {
  rv1::RecognizeResponse response;
  grpc::Status status =
      Recognize(RecognizeRequestFor(EncodePng(TexturedImage(320, 240, 10))), &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_EQ(response.detections_size(), 0);
  EXPECT_GE(response.timings().total_ms(), response.timings().decode_ms());
}

TEST_F(ServiceTest, RecognizeRestrictsToObjectIds) {
  const rv1::ObjectRef a = LearnTextured("a", 11);
  const rv1::ObjectRef b = LearnTextured("b", 12);
  rv1::RecognizeRequest request = RecognizeRequestFor(EncodePng(TexturedImage(320, 240, 11)));
  request.add_object_ids(b.id());
  rv1::RecognizeResponse response;
  ASSERT_TRUE(Recognize(request, &response).ok());
  ASSERT_GT(response.detections_size(), 0);
  for (const rv1::Detection& d : response.detections()) {
    EXPECT_EQ(d.object().id(), b.id());
    EXPECT_EQ(d.object().name(), "b");
    EXPECT_EQ(d.object().version(), 1u);
  }

  request.clear_object_ids();
  ASSERT_TRUE(Recognize(request, &response).ok());
  std::set<std::string> seen;
  for (const rv1::Detection& d : response.detections()) seen.insert(d.object().id());
  EXPECT_EQ(seen, (std::set<std::string>{a.id(), b.id()}));
}

// A picture with few corners is learned with blobs, and the store keeps that: the scene is then
// searched for blobs too, and the object is found.
TEST_F(ServiceTest, APictureWithFewCornersIsFoundThroughItsBlobs) {
  const cv::Mat soft = vision::SoftDiscs(256, 192, 10);
  rv1::LearnObjectResponse learned;
  ASSERT_TRUE(Learn(PlanarLearnRequest("soft", EncodePng(soft)), &learned).ok());
  EXPECT_TRUE(learned.model().summary().ends_with(" blobs")) << learned.model().summary();
  cv::Mat scene = TexturedImage(560, 420, 21);
  const double c = std::cos(CV_PI / 18), s = std::sin(CV_PI / 18);
  const cv::Mat h = (cv::Mat_<double>(3, 3) << c, -s, 200, s, c, 60, 0, 0, 1);
  cv::Mat warped, mask;
  cv::warpPerspective(soft, warped, h, scene.size(), cv::INTER_LINEAR);
  cv::warpPerspective(cv::Mat(soft.size(), CV_8UC1, cv::Scalar(255)), mask, h, scene.size(),
                      cv::INTER_NEAREST);
  warped.copyTo(scene, mask);
  rv1::RecognizeResponse response;
  ASSERT_TRUE(Recognize(RecognizeRequestFor(EncodePng(scene)), &response).ok());
  ASSERT_GE(response.detections_size(), 1);
  const rv1::Detection& d = response.detections(0);
  EXPECT_EQ(d.object().id(), learned.object().id());
  EXPECT_TRUE(d.present()) << d.inliers() << " inliers";
}

TEST_F(ServiceTest, RecognizeBadInput) {
  rv1::RecognizeResponse response;
  rv1::RecognizeRequest unknown = RecognizeRequestFor(EncodePng(TexturedImage(128, 128, 13)));
  unknown.add_object_ids("424242");
  EXPECT_EQ(Recognize(unknown, &response).error_code(), grpc::StatusCode::NOT_FOUND);

  EXPECT_EQ(Recognize(RecognizeRequestFor(""), &response).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Recognize(RecognizeRequestFor("garbage"), &response).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Recognize(RecognizeRequestFor(EncodePng(TexturedImage(600, 600, 14))), &response)
                .error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Recognize(rv1::RecognizeRequest(), &response).error_code(),
            grpc::StatusCode::INVALID_ARGUMENT);
  rv1::RecognizeRequest pipeline = RecognizeRequestFor(EncodePng(TexturedImage(128, 128, 13)));
  pipeline.set_planar_pipeline(static_cast<rv1::PlanarPipeline>(7));
  EXPECT_EQ(Recognize(pipeline, &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);

  // 3D inputs are checked even when no shape object is learned (tests/server/shape_family_test.cc
  // has the rest): one point at (0, 0, 0) is "no measurement", an empty depth image is no picture.
  rv1::RecognizeRequest cloud;
  cloud.mutable_cloud()->set_xyz(std::string(12, '\0'));
  EXPECT_EQ(Recognize(cloud, &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  rv1::RecognizeRequest depth;
  depth.mutable_depth()->set_encoding(rv1::DEPTH_ENCODING_UINT16_MM);
  EXPECT_EQ(Recognize(depth, &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

// A picture's size is judged from its header: a PNG that declares 16000x16000 is refused for its
// size, whatever its pixel data would have inflated to.
TEST_F(ServiceTest, RecognizeRefusesAnOversizedPictureFromItsHeader) {
  std::string png = EncodePng(TexturedImage(64, 64, 15));
  ASSERT_EQ(png.substr(12, 4), "IHDR");
  const std::string side("\x00\x00\x3e\x80", 4);  // 16000, big-endian
  png.replace(16, 4, side);
  png.replace(20, 4, side);
  rv1::RecognizeResponse response;
  const grpc::Status status = Recognize(RecognizeRequestFor(png), &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(status.error_message().find("16000x16000"), std::string::npos) << status.error_message();
  EXPECT_NE(status.error_message().find("limit"), std::string::npos) << status.error_message();
}

TEST_F(ServiceTest, MessagesAboveGrpcDefaultLimitArrive) {
  // 5.2 MB, above gRPC's default 4 MiB receive limit: the server must see it (and reject its
  // pixels), not refuse the message.
  rv1::RecognizeRequest request;
  rv1::RawImage& raw = *request.mutable_image()->mutable_raw();
  raw.set_format(rv1::PIXEL_FORMAT_GRAY8);
  raw.set_width(2600);
  raw.set_height(2000);
  raw.set_data(std::string(2600 * 2000, '\x40'));
  rv1::RecognizeResponse response;
  grpc::Status status = Recognize(request, &response);
  EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
}

TEST_F(ServiceTest, MessagesAboveMaxMessageBytesAreResourceExhausted) {
  server::ServerOptions options = Options();
  options.max_message_bytes = 1 << 20;
  StartServer(options);
  rv1::RecognizeRequest request = RecognizeRequestFor(std::string(2 << 20, 'x'));
  rv1::RecognizeResponse response;
  EXPECT_EQ(Recognize(request, &response).error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
}

// --- EstimatePose (TrackStream: track_stream_test.cc)
// ---------------------------------------------------------------------

TEST_F(ServiceTest, EstimatePoseChecksItsRequest) {
  const rv1::ObjectRef ref = LearnTextured("poster", 12);
  const auto pose_code = [&](const rv1::EstimatePoseRequest& request) {
    grpc::ClientContext context;
    rv1::EstimatePoseResponse response;
    return stub_->EstimatePose(&context, request, &response);
  };
  rv1::EstimatePoseRequest request;
  EXPECT_EQ(pose_code(request).error_code(), grpc::StatusCode::INVALID_ARGUMENT);  // no object
  request.set_object_id(ref.id());
  EXPECT_EQ(pose_code(request).error_code(), grpc::StatusCode::INVALID_ARGUMENT);  // no input
  *request.mutable_image()->mutable_encoded()->mutable_data() =
      EncodePng(TexturedImage(320, 240, 12));
  request.set_version(7);
  EXPECT_EQ(pose_code(request).error_code(), grpc::StatusCode::NOT_FOUND);
  request.set_version(0);
  request.set_object_id("31337");
  EXPECT_EQ(pose_code(request).error_code(), grpc::StatusCode::NOT_FOUND);
  // A planar object's pose needs the camera.
  request.set_object_id(ref.id());
  grpc::Status planar = pose_code(request);
  EXPECT_EQ(planar.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(planar.error_message().find("intrinsics"), std::string::npos) << planar.error_message();
  request.mutable_intrinsics()->set_fx(0);
  request.mutable_intrinsics()->set_fy(500);
  planar = pose_code(request);
  EXPECT_EQ(planar.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(planar.error_message().find("intrinsics"), std::string::npos) << planar.error_message();
  request.mutable_intrinsics()->set_fx(500);
  request.mutable_intrinsics()->add_distortion(0.1);  // 1 coefficient: neither 4 nor 5
  EXPECT_EQ(pose_code(request).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  request.mutable_intrinsics()->clear_distortion();
  request.mutable_cloud()->set_xyz(std::string(12, '\0'));
  EXPECT_EQ(pose_code(request).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

// A 256x256 picture 0.2 m wide, seen by a 700 px camera at `pose` in a 480x360 scene.
struct PosedScene {
  cv::Mat model;
  cv::Mat scene;
  cv::Matx33d rotation;
  cv::Vec3d translation;
};

// `model` (256x256) as that picture.
PosedScene PlanarSceneAt(const cv::Mat& model, const cv::Vec3d& rvec, const cv::Vec3d& tvec,
                         uint64_t seed) {
  PosedScene out;
  out.model = model;
  cv::Rodrigues(rvec, out.rotation);
  out.translation = tvec;
  // Model pixel -> object point (the image's centre is the origin, metres) -> camera -> pixel.
  const double s = 0.2 / 256;
  const cv::Matx33d to_object(s, 0, -128 * s, 0, s, -128 * s, 0, 0, 1);
  const cv::Matx33d k(700, 0, 240, 0, 700, 180, 0, 0, 1);
  const cv::Matx33d plane(out.rotation(0, 0), out.rotation(0, 1), tvec[0], out.rotation(1, 0),
                          out.rotation(1, 1), tvec[1], out.rotation(2, 0), out.rotation(2, 1),
                          tvec[2]);
  const cv::Matx33d h = k * plane * to_object;
  out.scene = testing_server::NoiseImage(480, 360, seed + 1);
  cv::GaussianBlur(out.scene, out.scene, cv::Size(), 2);
  cv::Mat warped, mask;
  cv::warpPerspective(out.model, warped, cv::Mat(h), out.scene.size());
  cv::warpPerspective(cv::Mat(out.model.size(), CV_8UC1, cv::Scalar(255)), mask, cv::Mat(h),
                      out.scene.size(), cv::INTER_NEAREST);
  warped.copyTo(out.scene, mask);
  return out;
}

PosedScene PlanarSceneAt(const cv::Vec3d& rvec, const cv::Vec3d& tvec, uint64_t seed) {
  return PlanarSceneAt(TexturedImage(256, 256, seed), rvec, tvec, seed);
}

rv1::CameraIntrinsics Camera700() {
  rv1::CameraIntrinsics k;
  k.set_fx(700);
  k.set_fy(700);
  k.set_cx(240);
  k.set_cy(180);
  return k;
}

// Rotation angle in degrees between `pose` and the truth.
double RotationErrorDeg(const rv1::Pose& pose, const PosedScene& truth) {
  cv::Matx33d r;
  for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = pose.rotation(i);
  const cv::Matx33d d = r.t() * truth.rotation;
  return std::acos(std::clamp((d(0, 0) + d(1, 1) + d(2, 2) - 1) / 2, -1.0, 1.0)) * 180 / M_PI;
}

void ExpectPose(const rv1::Pose& pose, const PosedScene& truth, double max_deg, double max_m) {
  ASSERT_EQ(pose.rotation_size(), 9);
  ASSERT_EQ(pose.translation_size(), 3);
  EXPECT_LT(RotationErrorDeg(pose, truth), max_deg);
  const cv::Vec3d t(pose.translation(0), pose.translation(1), pose.translation(2));
  EXPECT_LT(cv::norm(t - truth.translation), max_m);
}

TEST_F(ServiceTest, EstimatePoseOfAPlanarObjectFromItsHomography) {
  const PosedScene truth = PlanarSceneAt({0.5, -0.3, 0.2}, {0.03, -0.02, 0.55}, 70);
  rv1::LearnObjectResponse learned;
  ASSERT_TRUE(Learn(PlanarLearnRequest("poster", EncodePng(truth.model)), &learned).ok());

  rv1::EstimatePoseRequest request;
  request.set_object_id(learned.object().id());
  request.mutable_image()->mutable_encoded()->set_data(EncodePng(truth.scene));
  *request.mutable_intrinsics() = Camera700();
  grpc::ClientContext context;
  rv1::EstimatePoseResponse response;
  grpc::Status status = stub_->EstimatePose(&context, request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_TRUE(response.detection().present());
  ASSERT_EQ(response.instances_size(), 1);
  EXPECT_EQ(response.detection().object().id(), learned.object().id());
  ExpectPose(response.detection().pose(), truth, 0.5, 0.003);

  // Recognize gives the same pose when it is told the camera, and none when it is not.
  rv1::RecognizeRequest recognize = RecognizeRequestFor(EncodePng(truth.scene));
  rv1::RecognizeResponse found;
  ASSERT_TRUE(Recognize(recognize, &found).ok());
  ASSERT_TRUE(found.detections(0).present());
  EXPECT_FALSE(found.detections(0).has_pose());
  *recognize.mutable_intrinsics() = Camera700();
  ASSERT_TRUE(Recognize(recognize, &found).ok());
  ASSERT_TRUE(found.detections(0).present());
  ExpectPose(found.detections(0).pose(), truth, 0.5, 0.003);
  recognize.mutable_intrinsics()->set_cy(std::nan(""));
  EXPECT_EQ(Recognize(recognize, &found).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

// A small textured patch in the middle of a plain board, the teabox's situation (a small face on a
// larger object): the patch's homography leaves the tilt uncertain; with the board as CAD model
// the pose is aligned to the board's outline.
TEST_F(ServiceTest, EstimatePoseAlignsASmallFacesPoseToItsCadModelsEdges) {
  cv::Mat board(256, 256, CV_8UC1, cv::Scalar(215));
  constexpr int kPatch = 112, kAt = (256 - kPatch) / 2;
  TexturedImage(kPatch, kPatch, 73).copyTo(board(cv::Rect(kAt, kAt, kPatch, kPatch)));
  const PosedScene truth = PlanarSceneAt(board, {0.15, -0.1, 0.05}, {0.01, 0.01, 0.8}, 73);
  const cv::Mat patch = board(cv::Rect(kAt, kAt, kPatch, kPatch)).clone();
  const double half = 0.2 * kPatch / 256 / 2;  // the board is 0.2 m wide, centred at the origin

  rv1::LearnObjectRequest plain = PlanarLearnRequest("patch", EncodePng(patch));
  plain.mutable_planar()->set_width_m(2 * half);
  rv1::LearnObjectRequest with_cad = plain;
  with_cad.set_name("patch-on-board");
  const double image[4][2] = {{0, 0}, {kPatch, 0}, {kPatch, kPatch}, {0, kPatch}};
  const double cad[4][2] = {{-half, -half}, {half, -half}, {half, half}, {-half, half}};
  for (int i = 0; i < 4; ++i) {
    rv1::Point2& p = *with_cad.mutable_planar()->add_image_points();
    p.set_x(image[i][0]);
    p.set_y(image[i][1]);
    rv1::Point3& q = *with_cad.mutable_planar()->add_cad_points();
    q.set_x(cad[i][0]);
    q.set_y(cad[i][1]);
  }
  // The board, its one face wound counter-clockwise seen from the camera's side (z < 0).
  with_cad.mutable_planar()->mutable_cad_model()->set_format(rv1::MESH_FORMAT_CAO);
  with_cad.mutable_planar()->mutable_cad_model()->set_data(
      "V1\n4\n-0.1 -0.1 0\n0.1 -0.1 0\n0.1 0.1 0\n-0.1 0.1 0\n0\n0\n1\n4 0 3 2 1\n0\n0\n");

  std::vector<double> errors;
  for (const rv1::LearnObjectRequest& learn : {plain, with_cad}) {
    rv1::LearnObjectResponse learned;
    grpc::Status status = Learn(learn, &learned);
    ASSERT_TRUE(status.ok()) << status.error_message();
    rv1::EstimatePoseRequest request;
    request.set_object_id(learned.object().id());
    request.mutable_image()->mutable_encoded()->set_data(EncodePng(truth.scene));
    *request.mutable_intrinsics() = Camera700();
    grpc::ClientContext context;
    rv1::EstimatePoseResponse response;
    status = stub_->EstimatePose(&context, request, &response);
    ASSERT_TRUE(status.ok()) << status.error_message();
    ASSERT_TRUE(response.detection().present()) << learn.name();
    ExpectPose(response.detection().pose(), truth, 15, 0.02);
    errors.push_back(RotationErrorDeg(response.detection().pose(), truth));
  }
  EXPECT_LT(errors[1], 0.3);
  EXPECT_LT(errors[1], errors[0] / 2);
}

TEST_F(ServiceTest, EstimatePoseSaysAbsentWithoutPose) {
  const rv1::ObjectRef ref = LearnTextured("poster", 71);
  rv1::EstimatePoseRequest request;
  request.set_object_id(ref.id());
  request.mutable_image()->mutable_encoded()->set_data(
      EncodePng(TexturedImage(320, 240, 72)));
  *request.mutable_intrinsics() = Camera700();
  grpc::ClientContext context;
  rv1::EstimatePoseResponse response;
  ASSERT_TRUE(stub_->EstimatePose(&context, request, &response).ok());
  EXPECT_FALSE(response.detection().present());
  EXPECT_FALSE(response.detection().has_pose());
  EXPECT_EQ(response.detection().object().id(), ref.id());
  EXPECT_EQ(response.instances_size(), 0);
}

// --- ListObjects, GetObject, DeleteObject
// ----------------------------------------------------------

TEST_F(ServiceTest, ListPagesThroughEveryObjectOnce) {
  std::vector<std::string> learned;
  for (int i = 0; i < 5; ++i) {
    learned.push_back(LearnTextured("object-" + std::to_string(i), 20 + i).id());
  }

  std::vector<std::string> listed;
  std::vector<int> page_sizes;
  std::string token;
  do {
    rv1::ListObjectsResponse page;
    grpc::Status status = List(2, token, &page);
    ASSERT_TRUE(status.ok()) << status.error_message();
    page_sizes.push_back(page.objects_size());
    for (const rv1::ObjectInfo& o : page.objects()) {
      listed.push_back(o.id());
      EXPECT_EQ(o.kind(), rv1::MODEL_KIND_PLANAR_ZERNIKE);
      EXPECT_EQ(o.latest_version(), 1u);
      EXPECT_EQ(o.versions_size(), 0);  // only GetObject fills them
    }
    token = page.next_page_token();
  } while (!token.empty() && page_sizes.size() < 10);
  EXPECT_EQ(page_sizes, (std::vector<int>{2, 2, 1}));
  EXPECT_EQ(listed, learned);

  rv1::ListObjectsResponse all;
  ASSERT_TRUE(List(0, "", &all).ok());
  EXPECT_EQ(all.objects_size(), 5);
  EXPECT_TRUE(all.next_page_token().empty());
}

TEST_F(ServiceTest, ListRejectsBadPaging) {
  rv1::ListObjectsResponse response;
  EXPECT_TRUE(List(1000, "", &response).ok());
  EXPECT_EQ(List(1001, "", &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(List(10, "not-a-token", &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(List(10, "-1", &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(ServiceTest, GetByIdOrNameWithVersions) {
  const rv1::ObjectRef ref = LearnTextured("book", 30);
  rv1::LearnObjectRequest again = PlanarLearnRequest("", EncodePng(TexturedImage(256, 256, 31)));
  again.set_object_id(ref.id());
  ASSERT_EQ(LearnCode(again), grpc::StatusCode::OK);

  rv1::GetObjectResponse by_id;
  ASSERT_TRUE(Get(ref.id(), "", &by_id).ok());
  EXPECT_EQ(by_id.object().name(), "book");
  EXPECT_EQ(by_id.object().latest_version(), 2u);
  ASSERT_EQ(by_id.object().versions_size(), 2);
  EXPECT_EQ(by_id.object().versions(0).version(), 1u);
  EXPECT_EQ(by_id.object().versions(1).version(), 2u);
  EXPECT_EQ(by_id.object().versions(1).kind(), rv1::MODEL_KIND_PLANAR_ZERNIKE);
  EXPECT_GT(by_id.object().versions(1).model_bytes(), 0u);
  EXPECT_TRUE(by_id.object().versions(1).summary().starts_with("features="));

  rv1::GetObjectResponse by_name;
  ASSERT_TRUE(Get("", "book", &by_name).ok());
  EXPECT_EQ(by_name.object().id(), ref.id());
  EXPECT_EQ(by_name.object().versions_size(), 2);

  rv1::GetObjectResponse response;
  EXPECT_EQ(Get(ref.id(), "book", &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Get("", "", &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_EQ(Get("999999", "", &response).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(Get("", "no such thing", &response).error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST_F(ServiceTest, DeleteVersionThenObject) {
  const rv1::ObjectRef ref = LearnTextured("can", 40);
  rv1::LearnObjectRequest again = PlanarLearnRequest("", EncodePng(TexturedImage(256, 256, 41)));
  again.set_object_id(ref.id());
  ASSERT_EQ(LearnCode(again), grpc::StatusCode::OK);

  rv1::DeleteObjectResponse deleted;
  ASSERT_TRUE(Delete(ref.id(), 1, &deleted).ok());
  EXPECT_EQ(deleted.deleted_versions(), 1u);
  rv1::GetObjectResponse got;
  ASSERT_TRUE(Get(ref.id(), "", &got).ok());
  ASSERT_EQ(got.object().versions_size(), 1);
  EXPECT_EQ(got.object().versions(0).version(), 2u);

  EXPECT_EQ(Delete(ref.id(), 1, &deleted).error_code(), grpc::StatusCode::NOT_FOUND);
  ASSERT_TRUE(Delete(ref.id(), 0, &deleted).ok());
  EXPECT_EQ(deleted.deleted_versions(), 1u);
  EXPECT_EQ(Get(ref.id(), "", &got).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(Delete(ref.id(), 0, &deleted).error_code(), grpc::StatusCode::NOT_FOUND);
  EXPECT_EQ(Delete("", 0, &deleted).error_code(), grpc::StatusCode::INVALID_ARGUMENT);

  // The name is free again.
  EXPECT_EQ(LearnCode(PlanarLearnRequest("can", EncodePng(TexturedImage(256, 256, 42)))),
            grpc::StatusCode::OK);
}

// --- Admission, deadlines, health
// ------------------------------------------------------------------

class GatedServiceTest : public ServiceTest {
 protected:
  void SetUp() override {}

  void StartGated(int max_concurrent, int max_queue) {
    gate_ = std::make_shared<server::AdmissionGate>(max_concurrent, max_queue);
    server::ServerOptions options = Options();
    options.service.gate = gate_;
    StartServer(options);
  }

  // Takes one slot, as a running heavy call would.
  server::AdmissionGate::Ticket Occupy() {
    auto ticket = gate_->Enter(std::chrono::system_clock::now(), nullptr);
    EXPECT_TRUE(ticket.ok()) << ticket.status();
    return *std::move(ticket);
  }

  std::shared_ptr<server::AdmissionGate> gate_;
};

TEST_F(GatedServiceTest, FullGateIsResourceExhausted) {
  StartGated(1, 0);
  const std::string png = EncodePng(TexturedImage(256, 256, 50));
  {
    server::AdmissionGate::Ticket busy = Occupy();
    rv1::RecognizeResponse response;
    grpc::Status status = Recognize(RecognizeRequestFor(png), &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED);
    EXPECT_TRUE(status.error_message().starts_with("server busy: ")) << status.error_message();
    EXPECT_EQ(LearnCode(PlanarLearnRequest("late", png)), grpc::StatusCode::RESOURCE_EXHAUSTED);
    // Light calls do not pass the gate.
    rv1::ListObjectsResponse list;
    EXPECT_TRUE(List(0, "", &list).ok());
  }
  rv1::RecognizeResponse response;
  EXPECT_TRUE(Recognize(RecognizeRequestFor(png), &response).ok());
}

TEST_F(GatedServiceTest, QueuedCallGivesUpAtItsDeadline) {
  StartGated(1, 1);
  const std::string png = EncodePng(TexturedImage(256, 256, 51));
  {
    server::AdmissionGate::Ticket busy = Occupy();
    rv1::RecognizeResponse response;
    const auto start = std::chrono::steady_clock::now();
    grpc::Status status =
        Recognize(RecognizeRequestFor(png), &response, std::chrono::milliseconds(300));
    EXPECT_EQ(status.error_code(), grpc::StatusCode::DEADLINE_EXCEEDED);
    EXPECT_GE(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(250));
  }
  // The waiter leaves the line at its own deadline, which the server may notice a little after the
  // client did; a client that backs off as the busy message asks then goes through. A waiter that
  // never left would keep this RESOURCE_EXHAUSTED for the whole second.
  grpc::Status status;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(1);
  do {
    rv1::RecognizeResponse response;
    status = Recognize(RecognizeRequestFor(png), &response);
    if (status.error_code() != grpc::StatusCode::RESOURCE_EXHAUSTED) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  } while (std::chrono::steady_clock::now() < give_up);
  EXPECT_TRUE(status.ok()) << status.error_message();
}

TEST_F(ServiceTest, DeadlineExceededWhileRecognizing) {
  LearnTextured("target", 60);
  // A big busy scene and a deadline far shorter than recognising it takes.
  rv1::RecognizeRequest request =
      RecognizeRequestFor(EncodePng(testing_server::NoiseImage(540, 540, 61)));
  rv1::RecognizeResponse response;
  EXPECT_EQ(Recognize(request, &response, std::chrono::milliseconds(5)).error_code(),
            grpc::StatusCode::DEADLINE_EXCEEDED);
  // The server is still healthy afterwards.
  EXPECT_TRUE(Recognize(request, &response).ok());
}

grpc::health::v1::HealthCheckResponse::ServingStatus Health(TestServer& server,
                                                            const std::string& service) {
  auto stub = grpc::health::v1::Health::NewStub(server.NewChannel());
  grpc::ClientContext context;
  grpc::health::v1::HealthCheckRequest request;
  request.set_service(service);
  grpc::health::v1::HealthCheckResponse response;
  grpc::Status status = stub->Check(&context, request, &response);
  EXPECT_TRUE(status.ok()) << status.error_message();
  return response.status();
}

TEST_F(ServiceTest, HealthIsNotServingUntilTheStoreIsOpen) {
  StartServer(Options(), /*attach_store=*/false);
  using grpc::health::v1::HealthCheckResponse;
  EXPECT_EQ(Health(*server_, ""), HealthCheckResponse::NOT_SERVING);
  EXPECT_EQ(Health(*server_, "recognition.v1.Recognition"), HealthCheckResponse::NOT_SERVING);
  rv1::ListObjectsResponse list;
  EXPECT_EQ(List(0, "", &list).error_code(), grpc::StatusCode::UNAVAILABLE);

  ASSERT_TRUE(server_->AttachStore().ok());
  EXPECT_EQ(Health(*server_, ""), HealthCheckResponse::SERVING);
  EXPECT_EQ(Health(*server_, "recognition.v1.Recognition"), HealthCheckResponse::SERVING);
  EXPECT_TRUE(List(0, "", &list).ok());
}

}  // namespace

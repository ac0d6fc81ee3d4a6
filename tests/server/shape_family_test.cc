// The shape family through a real server: learning from clouds and files, recognition and pose in
// clouds, depth images and files, and every bad input a robot could send.
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <grpcpp/client_context.h>
#include <gtest/gtest.h>

#include "tests/server/test_server.h"
#include "tests/test_data.h"
#include "tests/vision/shape/ppf_synthetic.h"
#include "vision/shape/shape_input.h"

namespace {

namespace rv1 = recognition::v1;
using testing_server::TestServer;

std::string Pack(const std::vector<Eigen::Vector3f>& v) {
  std::string out(v.size() * 12, '\0');
  for (size_t i = 0; i < v.size(); ++i) std::memcpy(out.data() + 12 * i, v[i].data(), 12);
  return out;
}

void SetCloud(const vision::OrientedCloud& cloud, rv1::PointCloud& out) {
  out.set_xyz(Pack(cloud.points));
  out.set_normals(Pack(cloud.normals));
}

// An ASCII PLY point cloud with normals, in `unit` metres per file unit.
std::string AsciiPly(const vision::OrientedCloud& cloud, double unit) {
  std::string out = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(cloud.points.size()) +
                    "\nproperty float x\nproperty float y\nproperty float z\n"
                    "property float nx\nproperty float ny\nproperty float nz\nend_header\n";
  char line[160];
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    const Eigen::Vector3f p = cloud.points[i] / static_cast<float>(unit);
    const Eigen::Vector3f& n = cloud.normals[i];
    std::snprintf(line, sizeof(line), "%.7g %.7g %.7g %.5g %.5g %.5g\n", p.x(), p.y(), p.z(),
                  n.x(), n.y(), n.z());
    out += line;
  }
  return out;
}

constexpr double kFx = 525, kCx = 319.5, kCy = 239.5;
constexpr int kWidth = 640, kHeight = 480;

// The cloud seen by a 640x480 depth camera (fx = fy = 525), in float32 metres: per pixel, the
// nearest point's tangent plane (from its normal) cut by the pixel's ray, as a sensor measures
// the surface along its rays rather than at the cloud's points.
rv1::DepthImage DepthOf(const vision::OrientedCloud& cloud) {
  std::vector<float> depth(kWidth * kHeight, 0.0f);
  std::vector<float> nearest(kWidth * kHeight, 0.0f);
  for (size_t i = 0; i < cloud.points.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points[i];
    if (p.z() <= 0) continue;
    const int u = static_cast<int>(std::lround(kFx * p.x() / p.z() + kCx));
    const int v = static_cast<int>(std::lround(kFx * p.y() / p.z() + kCy));
    if (u < 0 || v < 0 || u >= kWidth || v >= kHeight) continue;
    const int k = v * kWidth + u;
    if (nearest[k] != 0 && p.z() >= nearest[k]) continue;
    nearest[k] = p.z();
    const Eigen::Vector3f ray((u - kCx) / kFx, (v - kCy) / kFx, 1.0f);
    const Eigen::Vector3f& n = cloud.normals[i];
    const float along = n.dot(ray);
    depth[k] = std::abs(along) > 0.2f * ray.norm() ? n.dot(p) / along : p.z();
  }
  rv1::DepthImage out;
  out.set_encoding(rv1::DEPTH_ENCODING_FLOAT32_M);
  out.set_width(kWidth);
  out.set_height(kHeight);
  out.set_data(std::string(reinterpret_cast<const char*>(depth.data()), depth.size() * 4));
  rv1::CameraIntrinsics& k = *out.mutable_intrinsics();
  k.set_fx(kFx);
  k.set_fy(kFx);
  k.set_cx(kCx);
  k.set_cy(kCy);
  return out;
}

vision::RigidPose FromProto(const rv1::Pose& pose) {
  vision::RigidPose out;
  for (int i = 0; i < 9; ++i) out.rotation(i / 3, i % 3) = pose.rotation(i);
  for (int i = 0; i < 3; ++i) out.translation(i) = pose.translation(i);
  return out;
}

class ShapeFamilyTest : public ::testing::Test {
 protected:
  void SetUp() override {
    absl::StatusOr<std::unique_ptr<TestServer>> server =
        TestServer::Start(testing_server::QuietOptions());
    ASSERT_TRUE(server.ok()) << server.status();
    server_ = *std::move(server);
    stub_ = server_->NewStub();
    object_ = ppftest::SampleShape(ppftest::AsymmetricObject(), 80000, 1);
    truth_ = ppftest::MakePose({0.3, 1, 0.2}, 0.9, {0.03, -0.02, 0.55});
    ppftest::ScanOptions scan;
    scan.noise = 0.0005;
    scene_ = ppftest::Scan({{ppftest::AsymmetricObject(), truth_}}, scan, 2);
  }

  grpc::Status Learn(const rv1::LearnObjectRequest& request, rv1::LearnObjectResponse* response) {
    grpc::ClientContext context;
    return stub_->LearnObject(&context, request, response);
  }
  grpc::Status Recognize(const rv1::RecognizeRequest& request, rv1::RecognizeResponse* response) {
    grpc::ClientContext context;
    return stub_->Recognize(&context, request, response);
  }
  grpc::Status Pose(const rv1::EstimatePoseRequest& request, rv1::EstimatePoseResponse* response) {
    grpc::ClientContext context;
    return stub_->EstimatePose(&context, request, response);
  }

  // Learns the asymmetric object from its packed cloud; fails the test if that does not work.
  rv1::ObjectRef LearnObject(const std::string& name) {
    rv1::LearnObjectRequest request;
    request.set_name(name);
    SetCloud(object_, *request.mutable_shape()->mutable_cloud());
    rv1::LearnObjectResponse response;
    const grpc::Status status = Learn(request, &response);
    EXPECT_TRUE(status.ok()) << status.error_message();
    EXPECT_EQ(response.model().kind(), rv1::MODEL_KIND_SHAPE_PPF);
    return response.object();
  }

  // The error of `pose` against the truth: millimetres and degrees.
  std::pair<double, double> Error(const rv1::Pose& pose) const {
    const vision::RigidPose found = FromProto(pose);
    return {(found.translation - truth_.translation).norm() * 1000,
            ppftest::AngleDeg(found.rotation, truth_.rotation)};
  }

  std::unique_ptr<TestServer> server_;
  std::unique_ptr<rv1::Recognition::Stub> stub_;
  vision::OrientedCloud object_;
  vision::RigidPose truth_;
  vision::OrientedCloud scene_;
};

TEST_F(ShapeFamilyTest, LearnsAndFindsTheObjectWithItsPose) {
  const rv1::ObjectRef ref = LearnObject("bracket");
  rv1::GetObjectRequest get;
  get.set_object_id(ref.id());
  grpc::ClientContext context;
  rv1::GetObjectResponse info;
  ASSERT_TRUE(stub_->GetObject(&context, get, &info).ok());
  EXPECT_EQ(info.object().kind(), rv1::MODEL_KIND_SHAPE_PPF);
  EXPECT_NE(info.object().versions(0).summary().find("diameter_m="), std::string::npos);

  rv1::RecognizeRequest request;
  SetCloud(scene_, *request.mutable_cloud());
  rv1::RecognizeResponse response;
  const grpc::Status status = Recognize(request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_GE(response.detections_size(), 1);
  const rv1::Detection& d = response.detections(0);
  EXPECT_EQ(d.object().id(), ref.id());
  EXPECT_TRUE(d.present());
  ASSERT_EQ(d.pose().rotation_size(), 9);
  ASSERT_EQ(d.pose().translation_size(), 3);
  const auto [mm, deg] = Error(d.pose());
  EXPECT_LT(mm, 3.0);
  EXPECT_LT(deg, 2.0);
  EXPECT_GT(d.inliers(), 0u);
  EXPECT_LE(d.inliers(), d.matches());
  // Exactly one instance is present.
  int present = 0;
  for (const rv1::Detection& x : response.detections()) present += x.present() ? 1 : 0;
  EXPECT_EQ(present, 1);
  EXPECT_GE(response.timings().total_ms(), response.timings().decode_ms());
}

TEST_F(ShapeFamilyTest, AnEmptyTableIsNotTheObject) {
  LearnObject("bracket");
  ppftest::ScanOptions scan;
  scan.noise = 0.0005;
  rv1::RecognizeRequest request;
  SetCloud(ppftest::Scan({}, scan, 3), *request.mutable_cloud());
  rv1::RecognizeResponse response;
  ASSERT_TRUE(Recognize(request, &response).ok());
  ASSERT_EQ(response.detections_size(), 1);
  EXPECT_FALSE(response.detections(0).present());
}

TEST_F(ShapeFamilyTest, DepthImageAndCloudGiveTheSamePose) {
  const rv1::ObjectRef ref = LearnObject("bracket");
  rv1::EstimatePoseRequest request;
  request.set_object_id(ref.id());
  SetCloud(scene_, *request.mutable_cloud());
  rv1::EstimatePoseResponse from_cloud;
  const grpc::Status cloud_status = Pose(request, &from_cloud);
  ASSERT_TRUE(cloud_status.ok()) << cloud_status.error_message();
  *request.mutable_depth() = DepthOf(scene_);
  rv1::EstimatePoseResponse from_depth;
  const grpc::Status depth_status = Pose(request, &from_depth);
  ASSERT_TRUE(depth_status.ok()) << depth_status.error_message();

  ASSERT_TRUE(from_cloud.detection().present());
  ASSERT_TRUE(from_depth.detection().present());
  ASSERT_EQ(from_cloud.instances_size(), 1);
  const vision::RigidPose a = FromProto(from_cloud.detection().pose());
  const vision::RigidPose b = FromProto(from_depth.detection().pose());
  EXPECT_LT((a.translation - b.translation).norm() * 1000, 1.0);
  EXPECT_LT(ppftest::AngleDeg(a.rotation, b.rotation), 0.5);
}

// Mian rs1 as a +z depth camera at the scanner's place would see it (the scan looks along -z: a
// half turn about x): the pose from the depth image and from the cloud agree.
TEST_F(ShapeFamilyTest, MianDepthImageAndCloudGiveTheSamePose) {
  RECOG_REQUIRE_FILE(model_path, testdata::Shared("3d/uwa_mian/models/parasaurolophus_6700.ply"));
  RECOG_REQUIRE_FILE(scene_path,
                     "/usr/share/doc/opencv-doc/examples/surface_matching/data/rs1_normals.ply");
  rv1::LearnObjectRequest learn;
  learn.set_name("parasaurolophus");
  rv1::Mesh& mesh = *learn.mutable_shape()->mutable_mesh();
  mesh.set_format(rv1::MESH_FORMAT_PLY);
  mesh.set_unit_m(0.001);
  mesh.set_data(testing_server::ReadFile(model_path));
  rv1::LearnObjectResponse learned;
  ASSERT_TRUE(Learn(learn, &learned).ok());

  absl::StatusOr<vision::ShapeFile> scan =
      vision::ReadShapeFile(testing_server::ReadFile(scene_path), vision::ShapeFileFormat::kPly,
                            0.001);
  ASSERT_TRUE(scan.ok()) << scan.status();
  vision::OrientedCloud camera = scan->cloud;
  for (Eigen::Vector3f& p : camera.points) p = Eigen::Vector3f(p.x(), -p.y(), -p.z());
  for (Eigen::Vector3f& n : camera.normals) n = Eigen::Vector3f(n.x(), -n.y(), -n.z());
  const rv1::DepthImage depth = DepthOf(camera);
  camera.normals.clear();  // a depth camera gives none; both requests estimate them alike
  rv1::EstimatePoseRequest request;
  request.set_object_id(learned.object().id());
  SetCloud(camera, *request.mutable_cloud());
  rv1::EstimatePoseResponse from_cloud;
  ASSERT_TRUE(Pose(request, &from_cloud).ok());
  *request.mutable_depth() = depth;
  rv1::EstimatePoseResponse from_depth;
  const grpc::Status status = Pose(request, &from_depth);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_TRUE(from_cloud.detection().present());
  ASSERT_TRUE(from_depth.detection().present());
  const vision::RigidPose a = FromProto(from_cloud.detection().pose());
  const vision::RigidPose b = FromProto(from_depth.detection().pose());
  EXPECT_LT((a.translation - b.translation).norm() * 1000, 1.0);
  EXPECT_LT(ppftest::AngleDeg(a.rotation, b.rotation), 0.5);
}

TEST_F(ShapeFamilyTest, LearnsFromFilesInMillimetresAndPlacesModelPoints) {
  rv1::LearnObjectRequest learn;
  learn.set_name("bracket");
  rv1::Mesh& mesh = *learn.mutable_shape()->mutable_mesh();
  mesh.set_format(rv1::MESH_FORMAT_PLY);
  mesh.set_unit_m(0.001);
  mesh.set_data(AsciiPly(object_, 0.001));
  rv1::LearnObjectResponse learned;
  const grpc::Status status = Learn(learn, &learned);
  ASSERT_TRUE(status.ok()) << status.error_message();

  rv1::RecognizeRequest request;
  rv1::Mesh& file = *request.mutable_cloud_file();
  file.set_format(rv1::MESH_FORMAT_PLY);
  file.set_data(AsciiPly(scene_, 1.0));
  request.set_include_model_points(true);
  rv1::RecognizeResponse response;
  ASSERT_TRUE(Recognize(request, &response).ok());
  ASSERT_GE(response.detections_size(), 1);
  const rv1::Detection& d = response.detections(0);
  ASSERT_TRUE(d.present());
  const auto [mm, deg] = Error(d.pose());
  EXPECT_LT(mm, 3.0);
  EXPECT_LT(deg, 2.0);
  // The placed model points lie on the scene's object: their centroid is the posed centroid.
  const std::string& xyz = d.model_points().xyz();
  ASSERT_GT(xyz.size(), 0u);
  ASSERT_EQ(xyz.size() % 12, 0u);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < xyz.size(); i += 12) {
    float p[3];
    std::memcpy(p, xyz.data() + i, 12);
    mean += Eigen::Vector3d(p[0], p[1], p[2]);
  }
  mean /= static_cast<double>(xyz.size() / 12);
  Eigen::Vector3d model_mean = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : object_.points) model_mean += p.cast<double>();
  model_mean /= static_cast<double>(object_.points.size());
  EXPECT_LT((mean - (truth_.rotation * model_mean + truth_.translation)).norm(), 0.01);
}

TEST_F(ShapeFamilyTest, RefusesBadShapeSources) {
  const auto code_and_message = [&](const rv1::LearnObjectRequest& r) {
    rv1::LearnObjectResponse response;
    const grpc::Status s = Learn(r, &response);
    return std::make_pair(s.error_code(), s.error_message());
  };
  rv1::LearnObjectRequest request;
  request.set_name("bad");
  rv1::PointCloud& cloud = *request.mutable_shape()->mutable_cloud();
  cloud.set_xyz(std::string(25, '\0'));
  auto [code, message] = code_and_message(request);
  EXPECT_EQ(code, grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(message.find("12"), std::string::npos) << message;

  SetCloud(object_, cloud);
  cloud.mutable_normals()->resize(cloud.normals().size() - 12);
  EXPECT_EQ(code_and_message(request).first, grpc::StatusCode::INVALID_ARGUMENT);

  std::vector<Eigen::Vector3f> bad = object_.points;
  bad[5].x() = std::numeric_limits<float>::quiet_NaN();
  cloud.set_xyz(Pack(bad));
  cloud.set_normals(Pack(object_.normals));
  EXPECT_EQ(code_and_message(request).first, grpc::StatusCode::INVALID_ARGUMENT);

  // Millimetres sent as metres: a 200 m object.
  std::vector<Eigen::Vector3f> mm = object_.points;
  for (Eigen::Vector3f& p : mm) p *= 1000;
  cloud.set_xyz(Pack(mm));
  std::tie(code, message) = code_and_message(request);
  EXPECT_EQ(code, grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(message.find("millimetres"), std::string::npos) << message;

  rv1::Mesh& mesh = *request.mutable_shape()->mutable_mesh();
  mesh.set_data(AsciiPly(object_, 1.0));
  EXPECT_EQ(code_and_message(request).first, grpc::StatusCode::INVALID_ARGUMENT);  // no format
  mesh.set_format(rv1::MESH_FORMAT_CAO);
  EXPECT_EQ(code_and_message(request).first, grpc::StatusCode::INVALID_ARGUMENT);
  mesh.set_format(rv1::MESH_FORMAT_PLY);
  mesh.set_unit_m(-1);
  EXPECT_EQ(code_and_message(request).first, grpc::StatusCode::INVALID_ARGUMENT);
  mesh.set_unit_m(0);
  mesh.set_data(mesh.data().substr(0, 300));  // truncated inside the vertices
  EXPECT_EQ(code_and_message(request).first, grpc::StatusCode::INVALID_ARGUMENT);
  mesh.set_data("ply\nformat ascii 1.0\nelement vertex 2000000000\nproperty float x\n"
                "property float y\nproperty float z\nend_header\n0 0 0\n");
  std::tie(code, message) = code_and_message(request);
  EXPECT_EQ(code, grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_FALSE(message.empty());
}

TEST_F(ShapeFamilyTest, RefusesBadScenes) {
  const rv1::ObjectRef ref = LearnObject("bracket");
  const auto code = [&](const rv1::RecognizeRequest& r) {
    rv1::RecognizeResponse response;
    return Recognize(r, &response).error_code();
  };
  rv1::RecognizeRequest request;
  request.mutable_cloud()->set_xyz(std::string(13, '\0'));
  EXPECT_EQ(code(request), grpc::StatusCode::INVALID_ARGUMENT);
  request.mutable_cloud()->clear_xyz();
  EXPECT_EQ(code(request), grpc::StatusCode::INVALID_ARGUMENT);

  rv1::DepthImage depth = DepthOf(scene_);
  depth.set_encoding(rv1::DEPTH_ENCODING_UNSPECIFIED);
  *request.mutable_depth() = depth;
  EXPECT_EQ(code(request), grpc::StatusCode::INVALID_ARGUMENT);
  depth.set_encoding(rv1::DEPTH_ENCODING_FLOAT32_M);
  depth.mutable_intrinsics()->set_fx(0);
  *request.mutable_depth() = depth;
  EXPECT_EQ(code(request), grpc::StatusCode::INVALID_ARGUMENT);
  depth.mutable_intrinsics()->set_fx(kFx);
  depth.mutable_intrinsics()->add_distortion(0.1);
  *request.mutable_depth() = depth;
  EXPECT_EQ(code(request), grpc::StatusCode::INVALID_ARGUMENT);
  depth.mutable_intrinsics()->clear_distortion();
  depth.set_height(kHeight + 1);  // more rows than the data holds
  *request.mutable_depth() = depth;
  EXPECT_EQ(code(request), grpc::StatusCode::INVALID_ARGUMENT);
  depth.set_width(1u << 20);
  *request.mutable_depth() = depth;
  EXPECT_EQ(code(request), grpc::StatusCode::INVALID_ARGUMENT);

  request.mutable_cloud_file()->set_format(rv1::MESH_FORMAT_PCD);
  request.mutable_cloud_file()->set_data("# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\n");
  EXPECT_EQ(code(request), grpc::StatusCode::INVALID_ARGUMENT);

  // A shape object is posed in 3D input, not in an image.
  rv1::EstimatePoseRequest pose;
  pose.set_object_id(ref.id());
  pose.mutable_image()->mutable_encoded()->set_data("not used");
  rv1::EstimatePoseResponse response;
  EXPECT_EQ(Pose(pose, &response).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(ShapeFamilyTest, KindsDoNotMix) {
  const rv1::ObjectRef ref = LearnObject("bracket");
  // A planar source cannot add a version to a shape object, nor a shape source to a planar one.
  rv1::LearnObjectRequest planar = testing_server::PlanarLearnRequest(
      "", testing_server::EncodePng(testing_server::TexturedImage(256, 256, 3)));
  planar.set_object_id(ref.id());
  rv1::LearnObjectResponse response;
  EXPECT_EQ(Learn(planar, &response).error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  // An image is searched for planar objects only; the shape object is not listed as absent there.
  rv1::RecognizeRequest image;
  image.mutable_image()->mutable_encoded()->set_data(
      testing_server::EncodePng(testing_server::TexturedImage(320, 240, 4)));
  rv1::RecognizeResponse found;
  ASSERT_TRUE(Recognize(image, &found).ok());
  EXPECT_EQ(found.detections_size(), 0);
}

}  // namespace

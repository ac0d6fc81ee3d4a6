#include "vision/io/camera_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <opencv2/core.hpp>
#include <sstream>
#include <string>

#include "tests/test_data.h"
#include "vision/geometry/pinhole_camera.h"

namespace vision {
namespace {

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// An OpenCV calibration file as cv::FileStorage writes it; `ext` picks the format.
std::string WriteOpencv(const std::string& ext, const cv::Mat& k, const cv::Mat& d) {
  cv::FileStorage fs("camera" + ext, cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs << "image_width" << 640 << "image_height" << 480 << "camera_matrix" << k;
  if (!d.empty()) fs << "distortion_coefficients" << d;
  return fs.releaseAndGetString();
}

cv::Mat DefaultK() {
  return (cv::Mat_<double>(3, 3) << 612.5, 0, 319.25, 0, 610.75, 241.5, 0, 0, 1);
}
cv::Mat DefaultD() { return (cv::Mat_<double>(1, 5) << -0.28, 0.07, 0.001, -0.002, 0.01); }

void ExpectDefault(const CameraFile& c) {
  EXPECT_DOUBLE_EQ(c.fx, 612.5);
  EXPECT_DOUBLE_EQ(c.fy, 610.75);
  EXPECT_DOUBLE_EQ(c.cx, 319.25);
  EXPECT_DOUBLE_EQ(c.cy, 241.5);
  ASSERT_EQ(c.distortion.size(), 5u);
  EXPECT_DOUBLE_EQ(c.distortion[0], -0.28);
  EXPECT_DOUBLE_EQ(c.distortion[4], 0.01);
  EXPECT_EQ(c.width, 640);
  EXPECT_EQ(c.height, 480);
}

constexpr char kVispBothModels[] = R"(<?xml version="1.0"?>
<root>
  <camera>
    <!-- a comment with <px>1</px> inside must not be read -->
    <name>Camera</name>
    <image_width>640</image_width>
    <image_height>480</image_height>
    <model>
      <type>perspectiveProjWithoutDistortion</type>
      <px>557.25</px> <py>561.18</py> <u0>360.08</u0> <v0>235.52</v0>
    </model>
    <model>
      <type>perspectiveProjWithDistortion</type>
      <px>536.98</px> <py>537.42</py> <u0>344.11</u0> <v0>235.17</v0>
      <kud>-0.2672795402</kud>
      <kdu>0.3081199235</kdu>
    </model>
  </camera>
</root>
)";

// Every prefix gives an error or a camera that passes the parser's own checks; never a crash.
void ExpectPrefixesSafe(const std::string& text) {
  int ok = 0;
  for (size_t n = 0; n <= text.size(); ++n) {
    auto camera = ParseCameraFile(std::string_view(text).substr(0, n));
    if (camera.ok()) {
      ++ok;
      EXPECT_GT(camera->fx, 0);
      EXPECT_GT(camera->fy, 0);
    }
  }
  auto whole = ParseCameraFile(text);
  EXPECT_TRUE(whole.ok()) << whole.status();
  EXPECT_GE(ok, 1);
}

TEST(CameraFileTest, ReadsTeaboxBlenderVispXml) {
  RECOG_REQUIRE_FILE(path, testdata::Shared("tracking/teabox_blender/Camera_L.xml"));
  auto camera = ParseCameraFile(ReadAll(path));
  ASSERT_TRUE(camera.ok()) << camera.status();
  EXPECT_DOUBLE_EQ(camera->fx, 700);
  EXPECT_DOUBLE_EQ(camera->fy, 700);
  EXPECT_DOUBLE_EQ(camera->cx, 320);
  EXPECT_DOUBLE_EQ(camera->cy, 240);
  EXPECT_TRUE(camera->distortion.empty());
  EXPECT_EQ(camera->width, 640);
  EXPECT_EQ(camera->height, 480);
}

TEST(CameraFileTest, ReadsVispTrackerSettingsWithoutModel) {
  RECOG_REQUIRE_FILE(teabox, testdata::Shared("tracking/teabox_real/teabox.xml"));
  auto camera = ParseCameraFile(ReadAll(teabox));
  ASSERT_TRUE(camera.ok()) << camera.status();
  EXPECT_DOUBLE_EQ(camera->fx, 839.21470);
  EXPECT_DOUBLE_EQ(camera->fy, 839.44555);
  EXPECT_DOUBLE_EQ(camera->cx, 325.66776);
  EXPECT_DOUBLE_EQ(camera->cy, 243.69727);
  EXPECT_EQ(camera->width, 0);  // teabox.xml does not say

  RECOG_REQUIRE_FILE(cube, testdata::Shared("tracking/cube_real/cube.xml"));
  auto cube_camera = ParseCameraFile(ReadAll(cube));
  ASSERT_TRUE(cube_camera.ok()) << cube_camera.status();
  EXPECT_DOUBLE_EQ(cube_camera->fx, 547.7367575);
  EXPECT_EQ(cube_camera->width, 640);
  EXPECT_EQ(cube_camera->height, 480);
}

TEST(CameraFileTest, ReadsVispCalibrationWithKud) {
  RECOG_REQUIRE_FILE(path, testdata::Shared("calib/handeye_eye_in_hand/franka_camera.xml"));
  auto camera = ParseCameraFile(ReadAll(path));
  ASSERT_TRUE(camera.ok()) << camera.status();
  EXPECT_DOUBLE_EQ(camera->fx, 607.5931396484375);
  EXPECT_DOUBLE_EQ(camera->cy, 243.25529479980469);
  ASSERT_EQ(camera->distortion.size(), 4u);
  EXPECT_EQ(camera->distortion[0], 0.0);  // "-0"
}

TEST(CameraFileTest, VispKudIsOpencvK1AndTheDistortedModelWins) {
  auto camera = ParseCameraFile(kVispBothModels);
  ASSERT_TRUE(camera.ok()) << camera.status();
  EXPECT_DOUBLE_EQ(camera->fx, 536.98);
  ASSERT_EQ(camera->distortion.size(), 4u);
  EXPECT_DOUBLE_EQ(camera->distortion[0], -0.2672795402);
  EXPECT_EQ(camera->distortion[1], 0);

  // ViSP's projection u = u0 + px x (1 + kud r^2) must be what the mapped camera computes.
  auto pinhole = PinholeCamera::Create(camera->fx, camera->fy, camera->cx, camera->cy,
                                       camera->distortion, camera->width, camera->height);
  ASSERT_TRUE(pinhole.ok()) << pinhole.status();
  const Eigen::Vector3d p(0.21, -0.13, 0.8);
  const double x = p.x() / p.z(), y = p.y() / p.z();
  const double scale = 1 + camera->distortion[0] * (x * x + y * y);
  const Eigen::Vector2d pixel = pinhole->Project(p);
  EXPECT_NEAR(pixel.x(), camera->cx + camera->fx * x * scale, 1e-9);
  EXPECT_NEAR(pixel.y(), camera->cy + camera->fy * y * scale, 1e-9);
}

TEST(CameraFileTest, ReadsOpencvYamlXmlAndJson) {
  for (const std::string ext : {".yml", ".xml", ".json"}) {
    auto camera = ParseCameraFile(WriteOpencv(ext, DefaultK(), DefaultD()));
    ASSERT_TRUE(camera.ok()) << ext << ": " << camera.status();
    ExpectDefault(*camera);
  }
  // Nx1 distortion and float matrices, as some tools write them.
  cv::Mat k32, d32;
  DefaultK().convertTo(k32, CV_32F);
  DefaultD().reshape(1, 5).convertTo(d32, CV_32F);
  auto camera = ParseCameraFile(WriteOpencv(".yml", k32, d32));
  ASSERT_TRUE(camera.ok()) << camera.status();
  EXPECT_EQ(camera->distortion.size(), 5u);
  EXPECT_FLOAT_EQ(static_cast<float>(camera->fx), 612.5f);
}

TEST(CameraFileTest, ReadsRosCameraInfoYaml) {
  const std::string ros = R"(image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [612.5, 0, 319.25, 0, 610.75, 241.5, 0, 0, 1]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.28, 0.07, 0.001, -0.002, 0.01]
)";
  auto camera = ParseCameraFile(ros);
  ASSERT_TRUE(camera.ok()) << camera.status();
  ExpectDefault(*camera);

  std::string fisheye = ros;
  fisheye.replace(fisheye.find("plumb_bob"), 9, "equidistant");
  auto refused = ParseCameraFile(fisheye);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("equidistant"), std::string::npos);
}

TEST(CameraFileTest, ReadsTheCalibrationTutorialsSpelling) {
  cv::FileStorage fs("out_camera_data.xml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs << "image_Width" << 640 << "image_Height" << 480 << "Camera_Matrix" << DefaultK()
     << "Distortion_Coefficients" << DefaultD();
  auto camera = ParseCameraFile(fs.releaseAndGetString());
  ASSERT_TRUE(camera.ok()) << camera.status();
  ExpectDefault(*camera);
}

TEST(CameraFileTest, MissingDistortionMeansNone) {
  auto camera = ParseCameraFile(WriteOpencv(".yml", DefaultK(), cv::Mat()));
  ASSERT_TRUE(camera.ok()) << camera.status();
  EXPECT_TRUE(camera->distortion.empty());
}

TEST(CameraFileTest, EveryPrefixIsAnErrorOrValid) {
  ExpectPrefixesSafe(WriteOpencv(".yml", DefaultK(), DefaultD()));
  ExpectPrefixesSafe(WriteOpencv(".xml", DefaultK(), DefaultD()));
  ExpectPrefixesSafe(WriteOpencv(".json", DefaultK(), DefaultD()));
  ExpectPrefixesSafe(kVispBothModels);
}

TEST(CameraFileTest, RefusesMissingKeys) {
  cv::FileStorage fs("x.yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs << "image_width" << 640 << "distortion_coefficients" << DefaultD();
  auto no_k = ParseCameraFile(fs.releaseAndGetString());
  ASSERT_FALSE(no_k.ok());
  EXPECT_EQ(no_k.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(no_k.status().message().find("camera_matrix"), std::string::npos);

  std::string no_px = kVispBothModels;
  no_px.replace(no_px.find("<px>536.98</px>"), 15, "");
  auto visp = ParseCameraFile(no_px);
  ASSERT_FALSE(visp.ok());
  EXPECT_NE(visp.status().message().find("<px>"), std::string::npos) << visp.status();

  EXPECT_FALSE(ParseCameraFile("<root><name>x</name></root>").ok());
  EXPECT_FALSE(ParseCameraFile("").ok());
  EXPECT_FALSE(ParseCameraFile("   \n").ok());
}

TEST(CameraFileTest, RefusesMatricesOfTheWrongShape) {
  cv::Mat k32 = (cv::Mat_<double>(3, 2) << 700, 0, 0, 700, 320, 240);
  auto camera = ParseCameraFile(WriteOpencv(".yml", k32, DefaultD()));
  ASSERT_FALSE(camera.ok());
  EXPECT_NE(camera.status().message().find("3x3"), std::string::npos) << camera.status();

  cv::Mat d22 = (cv::Mat_<double>(2, 2) << 0.1, 0.2, 0.3, 0.4);
  EXPECT_FALSE(ParseCameraFile(WriteOpencv(".yml", DefaultK(), d22)).ok());

  cv::Mat skew = DefaultK().clone();
  skew.at<double>(0, 1) = 0.5;
  EXPECT_FALSE(ParseCameraFile(WriteOpencv(".xml", skew, DefaultD())).ok());
}

TEST(CameraFileTest, RefusesNonFiniteValues) {
  cv::Mat k = DefaultK().clone();
  k.at<double>(0, 0) = std::nan("");
  EXPECT_FALSE(ParseCameraFile(WriteOpencv(".yml", k, DefaultD())).ok());
  k = DefaultK().clone();
  k.at<double>(1, 2) = INFINITY;
  EXPECT_FALSE(ParseCameraFile(WriteOpencv(".xml", k, DefaultD())).ok());
  cv::Mat d = DefaultD().clone();
  d.at<double>(0, 2) = std::nan("");
  EXPECT_FALSE(ParseCameraFile(WriteOpencv(".json", DefaultK(), d)).ok());
  k = DefaultK().clone();
  k.at<double>(0, 0) = -700;
  EXPECT_FALSE(ParseCameraFile(WriteOpencv(".yml", k, DefaultD())).ok());

  std::string visp = kVispBothModels;
  visp.replace(visp.find("536.98"), 6, "nan");
  EXPECT_FALSE(ParseCameraFile(visp).ok());
  visp = kVispBothModels;
  visp.replace(visp.find("-0.2672795402"), 13, "1e999");
  EXPECT_FALSE(ParseCameraFile(visp).ok());
}

TEST(CameraFileTest, RefusesUnsupportedDistortionCounts) {
  for (int n : {1, 3, 6, 8, 14}) {
    cv::Mat d(1, n, CV_64F, cv::Scalar(0.01));
    auto camera = ParseCameraFile(WriteOpencv(".yml", DefaultK(), d));
    ASSERT_FALSE(camera.ok()) << n;
    if (n == 8) {
      EXPECT_NE(camera.status().message().find("rational"), std::string::npos);
    }
  }
  cv::Mat four(4, 1, CV_64F, cv::Scalar(0.01));
  EXPECT_TRUE(ParseCameraFile(WriteOpencv(".yml", DefaultK(), four)).ok());

  std::string fisheye = kVispBothModels;
  fisheye.replace(fisheye.find("perspectiveProjWithDistortion"), 29,
                  "ProjWithKannalaBrandtDistortion");
  EXPECT_FALSE(ParseCameraFile(fisheye).ok());
}

TEST(CameraFileTest, RefusesOversizeAndHostileDeclarations) {
  std::string big = WriteOpencv(".yml", DefaultK(), DefaultD());
  big.append((1 << 20) + 1 - big.size(), '\n');
  auto camera = ParseCameraFile(big);
  ASSERT_FALSE(camera.ok());
  EXPECT_NE(camera.status().message().find("1 MB"), std::string::npos);

  // A declared size far beyond the data must be refused before anything is allocated for it.
  const std::string huge = R"(%YAML:1.0
camera_matrix: !!opencv-matrix
   rows: 100000
   cols: 100000
   dt: d
   data: [ 700., 0., 320., 0., 700., 240., 0., 0., 1. ]
)";
  EXPECT_FALSE(ParseCameraFile(huge).ok());
  const std::string mismatch = R"(%YAML:1.0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 700., 0., 320., 0., 700., 240., 0., 0. ]
)";
  EXPECT_FALSE(ParseCameraFile(mismatch).ok());
  EXPECT_FALSE(ParseCameraFile("%YAML:1.0\ncamera_matrix: \"text\"\n").ok());
  EXPECT_FALSE(ParseCameraFile("%YAML:1.0\nimage_width: -5\ncamera_matrix: [700, 0, 320, 0, "
                               "700, 240, 0, 0, 1]\n")
                   .ok());
  EXPECT_TRUE(
      ParseCameraFile("%YAML:1.0\ncamera_matrix: [700, 0, 320, 0, 700, 240, 0, 0, 1]\n").ok());

  // A key with an empty name makes FileStorage throw std::length_error, not cv::Exception.
  EXPECT_FALSE(
      ParseCameraFile("%YAML:1.0\ncamera_matrix: !!opencv-matrix\n   rows: 3\n   : 3\n"
                      "   dt: d\n   data: [ 700., 0., 320., 0., 700., 240., 0., 0., 1. ]\n")
          .ok());
  // Deep nesting and unterminated constructs in both readers.
  EXPECT_FALSE(ParseCameraFile(std::string(5000, '[')).ok());
  EXPECT_FALSE(ParseCameraFile("<root><camera><!-- never closed").ok());
  EXPECT_FALSE(ParseCameraFile("<root><camera><px>700</px>").ok());
  EXPECT_FALSE(ParseCameraFile("<opencv_storage><camera_matrix type_id=\"opencv-matrix\">").ok());
  std::string visp_huge_width = kVispBothModels;
  visp_huge_width.replace(visp_huge_width.find("640"), 3, "99999999999");
  EXPECT_FALSE(ParseCameraFile(visp_huge_width).ok());
}

}  // namespace
}  // namespace vision

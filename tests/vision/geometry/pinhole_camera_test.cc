#include "vision/geometry/pinhole_camera.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <ostream>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>

namespace vision {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

struct Lens {
  const char* name;
  std::vector<double> distortion;
};

// A 640x480 camera with no lens, two barrel lenses (4 and 5 coefficients, the second with strong
// tangential terms) and a pincushion lens.
const Lens kLenses[] = {
    {"none", {}},
    {"barrel4", {-0.28, 0.074, 2e-4, -1.8e-4}},
    {"barrel5", {-0.32, 0.12, 1.5e-3, -2e-3, -0.025}},
    {"pincushion5", {0.09, -0.04, -6e-4, 8e-4, 0.01}},
};

void PrintTo(const Lens& lens, std::ostream* os) { *os << lens.name; }

PinholeCamera MakeCamera(const std::vector<double>& distortion) {
  auto camera = PinholeCamera::Create(525, 523, 319.5, 239.5, distortion, 640, 480);
  EXPECT_TRUE(camera.ok()) << camera.status();
  return *camera;
}

// Points in front of the camera at depths 0.3 to 5 whose undistorted image falls in the 640x480
// frame (normalised coordinates within +-0.61 x +-0.46).
std::vector<Eigen::Vector3d> PointsInView(int count, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(-0.61, 0.61), uy(-0.46, 0.46), uz(0.3, 5);
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < count; ++i) {
    const double z = uz(rng);
    points.emplace_back(ux(rng) * z, uy(rng) * z, z);
  }
  // The image corners, where distortion is strongest.
  for (double x : {-0.61, 0.61}) {
    for (double y : {-0.46, 0.46}) points.emplace_back(x * 2, y * 2, 2);
  }
  return points;
}

class EveryLens : public testing::TestWithParam<Lens> {};

INSTANTIATE_TEST_SUITE_P(Lenses, EveryLens, testing::ValuesIn(kLenses),
                         [](const testing::TestParamInfo<Lens>& info) {
                           return std::string(info.param.name);
                         });

TEST_P(EveryLens, ProjectMatchesOpenCv) {
  const PinholeCamera camera = MakeCamera(GetParam().distortion);
  const std::vector<Eigen::Vector3d> points = PointsInView(500, 1);
  std::vector<cv::Point3d> cv_points;
  for (const Eigen::Vector3d& p : points) cv_points.emplace_back(p.x(), p.y(), p.z());
  const cv::Matx33d k(525, 0, 319.5, 0, 523, 239.5, 0, 0, 1);
  std::vector<cv::Point2d> pixels;
  cv::projectPoints(cv_points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), k, GetParam().distortion,
                    pixels);
  ASSERT_EQ(pixels.size(), points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector2d uv = camera.Project(points[i]);
    EXPECT_NEAR(uv.x(), pixels[i].x, 1e-9) << i;
    EXPECT_NEAR(uv.y(), pixels[i].y, 1e-9) << i;
  }
}

TEST_P(EveryLens, ProjectJacobianMatchesCentralDifferences) {
  const PinholeCamera camera = MakeCamera(GetParam().distortion);
  constexpr double kStep = 1e-5;
  for (const Eigen::Vector3d& p : PointsInView(200, 2)) {
    Eigen::Matrix<double, 2, 3> numeric;
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d d = kStep * Eigen::Vector3d::Unit(i);
      numeric.col(i) = (camera.Project(p + d) - camera.Project(p - d)) / (2 * kStep);
    }
    const Eigen::Matrix<double, 2, 3> analytic = camera.ProjectJacobian(p);
    // A 1e-5 step leaves ~1e-9 of the entries (truncation h^2 f'''/6 at z = 0.3, rounding
    // eps |uv| / h elsewhere); a wrong distortion term shows from ~1e-5 up.
    EXPECT_LT((analytic - numeric).cwiseAbs().maxCoeff(), 1e-7 * analytic.cwiseAbs().maxCoeff())
        << p.transpose();
  }
}

TEST_P(EveryLens, UnprojectInvertsProject) {
  const PinholeCamera camera = MakeCamera(GetParam().distortion);
  for (const Eigen::Vector3d& p : PointsInView(500, 3)) {
    const Eigen::Vector2d normalised = camera.Unproject(camera.Project(p));
    EXPECT_NEAR(normalised.x(), p.x() / p.z(), 1e-12) << p.transpose();
    EXPECT_NEAR(normalised.y(), p.y() / p.z(), 1e-12) << p.transpose();
  }
}

TEST_P(EveryLens, UnprojectMatchesOpenCv) {
  // Run OpenCV's iteration to its fixed point too (its default stops after 5 steps).
  const PinholeCamera camera = MakeCamera(GetParam().distortion);
  std::vector<cv::Point2d> pixels, normalised;
  for (const Eigen::Vector3d& p : PointsInView(500, 4)) {
    const Eigen::Vector2d uv = camera.Project(p);
    pixels.emplace_back(uv.x(), uv.y());
  }
  const cv::Matx33d k(525, 0, 319.5, 0, 523, 239.5, 0, 0, 1);
  cv::undistortPoints(pixels, normalised, k, GetParam().distortion, cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT, 100, 0));
  ASSERT_EQ(normalised.size(), pixels.size());
  for (size_t i = 0; i < pixels.size(); ++i) {
    const Eigen::Vector2d n = camera.Unproject({pixels[i].x, pixels[i].y});
    EXPECT_NEAR(n.x(), normalised[i].x, 1e-12) << i;
    EXPECT_NEAR(n.y(), normalised[i].y, 1e-12) << i;
  }
}

TEST(PinholeCamera, UnprojectBeyondTheLensFoldGivesTheDistortedCoordinates) {
  // The barrel polynomial turns negative far off axis, where a pixel has no preimage; like
  // cv::undistortPoints, Unproject then returns the normalised pixel without undistorting it.
  const PinholeCamera camera = MakeCamera(kLenses[2].distortion);
  const Eigen::Vector2d pixel(20000, -15000);
  EXPECT_EQ(camera.Unproject(pixel),
            Eigen::Vector2d((pixel.x() - 319.5) / 525, (pixel.y() - 239.5) / 523));
}

TEST(PinholeCamera, UnprojectWithoutDistortionIsExact) {
  const PinholeCamera camera = MakeCamera({});
  const Eigen::Vector2d n = camera.Unproject({319.5 + 525 * 0.25, 239.5 - 523 * 0.125});
  EXPECT_EQ(n, Eigen::Vector2d(0.25, -0.125));
}

TEST(PinholeCamera, KeepsItsParametersAndFillsMissingCoefficients) {
  const PinholeCamera camera = MakeCamera({-0.2, 0.05, 1e-3, 2e-3});
  EXPECT_EQ(camera.fx(), 525);
  EXPECT_EQ(camera.fy(), 523);
  EXPECT_EQ(camera.cx(), 319.5);
  EXPECT_EQ(camera.cy(), 239.5);
  EXPECT_EQ(camera.width(), 640);
  EXPECT_EQ(camera.height(), 480);
  EXPECT_EQ(camera.distortion(), (std::array<double, 5>{-0.2, 0.05, 1e-3, 2e-3, 0}));
}

TEST(PinholeCamera, HasDistortionWhenAnyCoefficientIsNonZero) {
  EXPECT_FALSE(MakeCamera({}).HasDistortion());
  EXPECT_FALSE(MakeCamera({0, 0, 0, 0, 0}).HasDistortion());
  for (int i = 0; i < 5; ++i) {
    std::vector<double> distortion(5, 0);
    distortion[i] = 1e-6;
    EXPECT_TRUE(MakeCamera(distortion).HasDistortion()) << i;
  }
}

// Create's status for one changed argument, with the valid camera's values elsewhere.
struct BadArgument {
  const char* name;  // must appear in the message
  double fx = 525, fy = 523, cx = 319.5, cy = 239.5;
  std::vector<double> distortion = {};
  int width = 640, height = 480;
};

TEST(PinholeCamera, CreateRefusesBadArguments) {
  const BadArgument cases[] = {
      {.name = "fx", .fx = 0},
      {.name = "fx", .fx = -525},
      {.name = "fx", .fx = kNaN},
      {.name = "fx", .fx = kInf},
      {.name = "fy", .fy = 0},
      {.name = "fy", .fy = kNaN},
      {.name = "cx", .cx = kNaN},
      {.name = "cy", .cy = -kInf},
      {.name = "distortion", .distortion = {0.1, 0.01, 0}},
      {.name = "distortion", .distortion = {0.1, 0.01, 0, 0, 0, 0}},
      {.name = "distortion", .distortion = {0.1}},
      {.name = "k1", .distortion = {kNaN, 0, 0, 0}},
      {.name = "k3", .distortion = {0, 0, 0, 0, kInf}},
      {.name = "size", .width = 0},
      {.name = "size", .width = -640},
      {.name = "size", .height = 0},
  };
  for (const BadArgument& c : cases) {
    const auto camera =
        PinholeCamera::Create(c.fx, c.fy, c.cx, c.cy, c.distortion, c.width, c.height);
    ASSERT_FALSE(camera.ok()) << c.name;
    EXPECT_EQ(camera.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(std::string(camera.status().message()).find(c.name), std::string::npos)
        << camera.status();
  }
}

}  // namespace
}  // namespace vision

#include "vision/planar/direct_alignment.h"

#include <algorithm>
#include <cmath>
#include <random>

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

#include "tests/vision/planar/soft_discs.h"

namespace vision {
namespace {

// Random rectangles of random gray: the clutter around the object.
cv::Mat Clutter(int width, int height, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> gray(0, 255), x(0, width - 1), y(0, height - 1), s(4, 60);
  cv::Mat img(height, width, CV_8UC1, cv::Scalar(gray(rng)));
  for (int i = 0; i < 150; ++i) {
    cv::rectangle(img, cv::Rect(x(rng), y(rng), s(rng), s(rng)), gray(rng), -1);
  }
  cv::GaussianBlur(img, img, cv::Size(), 1.0);
  return img;
}

Homography ToArray(const cv::Matx33d& m) {
  Homography h;
  for (int i = 0; i < 9; ++i) h[i] = m.val[i] / m.val[8];
  return h;
}

// The largest distance between the model's corners mapped by `a` and by `b`.
double CornerError(const Homography& a, const Homography& b, int width, int height) {
  double worst = 0;
  for (const auto& [x, y] : {std::pair{0.0, 0.0}, {double(width), 0.0},
                             {double(width), double(height)}, {0.0, double(height)}}) {
    Point2d pa, pb;
    EXPECT_TRUE(Apply(a, {x, y}, &pa));
    EXPECT_TRUE(Apply(b, {x, y}, &pb));
    worst = std::max(worst, std::hypot(pa.x - pb.x, pa.y - pb.y));
  }
  return worst;
}

// The model pasted into clutter by `truth`, under gain and offset `gain`, `offset`.
cv::Mat Scene(const cv::Mat& model, const cv::Matx33d& truth, double gain = 1, double offset = 0) {
  cv::Mat scene = Clutter(640, 480, 7), warped, mask;
  cv::warpPerspective(model, warped, truth, scene.size(), cv::INTER_LINEAR);
  cv::warpPerspective(cv::Mat(model.size(), CV_8UC1, cv::Scalar(255)), mask, truth, scene.size(),
                      cv::INTER_NEAREST);
  warped.convertTo(warped, CV_8U, gain, offset);
  warped.copyTo(scene, mask);
  return scene;
}

// A perspective view: the model turned, shrunk and tilted into the middle of a 640x480 scene.
const cv::Matx33d kTruth(0.8 * std::cos(0.3), -0.8 * std::sin(0.3), 220,  //
                         0.8 * std::sin(0.3), 0.8 * std::cos(0.3), 120,   //
                         0.0006, -0.0004, 1);

// `truth` with the model's corners moved by up to `px` scene pixels.
Homography Perturbed(const cv::Matx33d& truth, int width, int height, double px, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> d(-px, px);
  std::vector<cv::Point2f> from = {{0, 0}, {float(width), 0}, {float(width), float(height)},
                                   {0, float(height)}};
  std::vector<cv::Point2f> to;
  cv::perspectiveTransform(from, to, cv::Mat(truth));
  for (cv::Point2f& p : to) p += cv::Point2f(float(d(rng)), float(d(rng)));
  return ToArray(cv::Matx33d(cv::getPerspectiveTransform(from, to)));
}

TEST(AlignHomography, RecoversTheViewOfASmoothPictureFromCornersPixelsOff) {
  const cv::Mat model = SoftDiscs(256, 192, 1);
  const cv::Mat scene = Scene(model, kTruth);
  for (uint32_t seed = 1; seed <= 5; ++seed) {
    const Homography start = Perturbed(kTruth, model.cols, model.rows, 8, seed);
    ASSERT_GT(CornerError(start, ToArray(kTruth), model.cols, model.rows), 3);
    absl::StatusOr<DirectAlignment> a = AlignHomography(model, model.cols, model.rows, scene, start);
    ASSERT_TRUE(a.ok()) << a.status();
    EXPECT_LT(CornerError(a->h, ToArray(kTruth), model.cols, model.rows), 0.3) << "seed " << seed;
    EXPECT_GT(a->correlation_after, a->correlation_before);
    EXPECT_GT(a->correlation_after, 0.99);
  }
}

TEST(AlignHomography, IsInvariantToGainAndOffset) {
  const cv::Mat model = SoftDiscs(256, 192, 2);
  const cv::Mat scene = Scene(model, kTruth, 0.6, 40);
  const Homography start = Perturbed(kTruth, model.cols, model.rows, 6, 11);
  absl::StatusOr<DirectAlignment> a = AlignHomography(model, model.cols, model.rows, scene, start);
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_LT(CornerError(a->h, ToArray(kTruth), model.cols, model.rows), 0.3);
}

TEST(AlignHomography, KeepsToTheVisiblePartOfAnOccludedObject) {
  const cv::Mat model = SoftDiscs(256, 192, 3);
  cv::Mat scene = Scene(model, kTruth);
  // A bright box over the object's right third (it spans x 189 to 360).
  cv::rectangle(scene, cv::Rect(305, 100, 80, 220), cv::Scalar(250), -1);
  // Starts 2 px off converge; from 4 px, with a third hidden, these trials did not (the
  // recogniser then keeps the fit on points: direct_alignment.h).
  for (uint32_t seed = 10; seed < 16; ++seed) {
    const Homography start = Perturbed(kTruth, model.cols, model.rows, 2, seed);
    absl::StatusOr<DirectAlignment> a = AlignHomography(model, model.cols, model.rows, scene, start);
    ASSERT_TRUE(a.ok()) << a.status();
    EXPECT_LT(CornerError(a->h, ToArray(kTruth), model.cols, model.rows), 0.2) << "seed " << seed;
  }
}

TEST(AlignHomography, UsesAPictureStoredSmallerThanTheModel) {
  // The model is 512x384 pixels; its stored picture has half that resolution.
  const cv::Mat model = SoftDiscs(512, 384, 4);
  cv::Mat picture;
  cv::resize(model, picture, cv::Size(256, 192), 0, 0, cv::INTER_AREA);
  const cv::Matx33d truth = kTruth * cv::Matx33d(0.5, 0, 0, 0, 0.5, 0, 0, 0, 1);
  const cv::Mat scene = Scene(model, truth);
  const Homography start = Perturbed(truth, model.cols, model.rows, 6, 13);
  absl::StatusOr<DirectAlignment> a = AlignHomography(picture, model.cols, model.rows, scene, start);
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_LT(CornerError(a->h, ToArray(truth), model.cols, model.rows), 0.3);
}

TEST(AlignHomography, AnExactStartStaysExact) {
  const cv::Mat model = SoftDiscs(256, 192, 5);
  const cv::Mat scene = Scene(model, kTruth);
  absl::StatusOr<DirectAlignment> a =
      AlignHomography(model, model.cols, model.rows, scene, ToArray(kTruth));
  ASSERT_TRUE(a.ok()) << a.status();
  EXPECT_LT(CornerError(a->h, ToArray(kTruth), model.cols, model.rows), 0.2);
}

TEST(AlignHomography, RefusesWhatItCannotAlign) {
  const cv::Mat model = SoftDiscs(256, 192, 6);
  const cv::Mat scene = Scene(model, kTruth);
  const Homography truth = ToArray(kTruth);
  EXPECT_EQ(AlignHomography(cv::Mat(), 256, 192, scene, truth).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(AlignHomography(model, 0, 192, scene, truth).status().code(),
            absl::StatusCode::kInvalidArgument);
  cv::Mat color;
  cv::cvtColor(scene, color, cv::COLOR_GRAY2BGR);
  EXPECT_EQ(AlignHomography(model, 256, 192, color, truth).status().code(),
            absl::StatusCode::kInvalidArgument);
  // A flat picture has nothing to align on.
  EXPECT_EQ(AlignHomography(cv::Mat(192, 256, CV_8UC1, cv::Scalar(90)), 256, 192, scene, truth)
                .status().code(),
            absl::StatusCode::kNotFound);
  // Far outside the scene.
  const Homography away = ToArray(cv::Matx33d(1, 0, 5000, 0, 1, 5000, 0, 0, 1));
  EXPECT_EQ(AlignHomography(model, 256, 192, scene, away).status().code(),
            absl::StatusCode::kNotFound);
  // Behind the camera.
  const Homography behind = ToArray(cv::Matx33d(1, 0, 0, 0, 1, 0, 0, 0, -1));
  EXPECT_EQ(AlignHomography(model, 256, 192, scene, behind).status().code(),
            absl::StatusCode::kNotFound);
  // Asked to stop.
  EXPECT_EQ(AlignHomography(model, 256, 192, scene, truth, {}, [] { return true; }).status().code(),
            absl::StatusCode::kCancelled);
}

}  // namespace
}  // namespace vision

#include "vision/planar/scale_space.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/status/statusor.h"
#include "tests/test_data.h"

namespace vision {
namespace {

TEST(ScaleSpace, OctaveAndInputCoordinatesAreInverse) {
  for (int octave = 0; octave < 5; ++octave) {
    EXPECT_DOUBLE_EQ(ScaleSpace::ToOctave(ScaleSpace::ToInput(13.25, octave), octave), 13.25);
  }
  // Octave pixel j is input pixel 2^o j: decimation keeps the even pixels.
  EXPECT_DOUBLE_EQ(ScaleSpace::ToInput(5, 3), 40);
}

// Corners of `picture` and of it turned by exactly 180 degrees, per octave: how many the picture
// has, and how many of them the turned picture has at the mirrored place (within 0.05 px), octave
// and level.
struct HalfTurnCounts {
  std::map<int, int> found, matched;
};
HalfTurnCounts CountHalfTurnedCorners(const cv::Mat& picture, const ScaleSpaceOptions& options) {
  cv::Mat turned;
  cv::rotate(picture, turned, cv::ROTATE_180);
  const ScaleSpace original(picture, options), half_turn(turned, options);
  const std::vector<ScaleKeypoint> a = original.DetectCorners(1 << 20, 5.0);
  const std::vector<ScaleKeypoint> b = half_turn.DetectCorners(1 << 20, 5.0);
  HalfTurnCounts counts;
  for (const ScaleKeypoint& p : a) {
    ++counts.found[p.octave];
    const double x = picture.cols - 1 - p.x, y = picture.rows - 1 - p.y;
    for (const ScaleKeypoint& q : b) {
      if (q.octave == p.octave && q.level == p.level && std::hypot(q.x - x, q.y - y) < 0.05) {
        ++counts.matched[p.octave];
        break;
      }
    }
  }
  return counts;
}

// A crop of graf1.png 2^k m + 1 pixels on both axes, so the turned picture's octave grids fall on
// the original's.
absl::StatusOr<cv::Mat> HalfTurnPicture() {
  const cv::Mat full = cv::imread(testdata::OpencvDoc("graf1.png"), cv::IMREAD_GRAYSCALE);
  if (full.empty()) return absl::NotFoundError("graf1.png");
  return full(cv::Rect(15, 31, 769, 577)).clone();
}

// Regression for coarse-octave keypoints misplaced by (2^o - 1) / 2 px: a picture turned by exactly
// 180 degrees must give corners that map onto each other at every octave.
TEST(ScaleSpace, CornersOfAHalfTurnedPictureCoincideAtEveryOctave) {
  RECOG_REQUIRE_FILE(path, testdata::OpencvDoc("graf1.png"));
  const absl::StatusOr<cv::Mat> picture = HalfTurnPicture();
  ASSERT_TRUE(picture.ok()) << picture.status();
  ASSERT_GE(ScaleSpace(*picture).octaves(), 4);
  HalfTurnCounts counts = CountHalfTurnedCorners(*picture, {});
  EXPECT_EQ(counts.found.count(-1), 0u) << "no doubled octave by default";
  for (int octave = 0; octave < 4; ++octave) {
    ASSERT_GE(counts.found[octave], 5) << "octave " << octave;
    EXPECT_GE(counts.matched[octave], 0.9 * counts.found[octave])
        << "octave " << octave << ": " << counts.matched[octave] << " of " << counts.found[octave];
  }
}

// The doubled octave keeps the input's origin (its pixel j is input pixel j / 2), so its corners
// of the half-turned picture coincide too; and it is made only for inputs within the limit.
TEST(ScaleSpace, TheDoubledOctaveSharesTheInputsOrigin) {
  RECOG_REQUIRE_FILE(path, testdata::OpencvDoc("graf1.png"));
  const absl::StatusOr<cv::Mat> picture = HalfTurnPicture();
  ASSERT_TRUE(picture.ok()) << picture.status();
  const double pixels = static_cast<double>(picture->cols) * picture->rows;
  ScaleSpaceOptions options;
  options.upsample_max_pixels = pixels;
  const ScaleSpace doubled(*picture, options);
  EXPECT_EQ(doubled.first_octave(), -1);
  EXPECT_EQ(doubled.image(-1, 0).cols, 2 * picture->cols);
  HalfTurnCounts counts = CountHalfTurnedCorners(*picture, options);
  for (int octave = -1; octave < 4; ++octave) {
    ASSERT_GE(counts.found[octave], 5) << "octave " << octave;
    EXPECT_GE(counts.matched[octave], 0.9 * counts.found[octave])
        << "octave " << octave << ": " << counts.matched[octave] << " of " << counts.found[octave];
  }
  // The doubled octave's corners are the finer ones: half the smallest integration scale.
  float finest = 1e9f;
  for (const ScaleKeypoint& k : doubled.DetectCorners(1 << 20, 5.0)) finest = std::min(finest, k.sigma);
  EXPECT_NEAR(finest, 0.5 * ScaleSpaceOptions{}.first_sigma, 1e-6);
  options.upsample_max_pixels = pixels - 1;
  EXPECT_EQ(ScaleSpace(*picture, options).first_octave(), 0);
}

// Gaussian dots of standard deviation s: one blob at each centre, at the level whose derivation
// scale is nearest s (the scale-normalised Laplacian of such a dot peaks at sigma_D = s), none where
// a point is already taken, and none along a long bright bar, an edge on both sides whose
// Laplacian is as strong as the dots'.
TEST(ScaleSpace, BlobsSitOnDotsAtTheirScaleNotOnABarNorOnTakenPoints) {
  cv::Mat image(240, 320, CV_32F, cv::Scalar(60));
  const std::vector<cv::Point2d> dots = {{60.3, 70.6}, {150.0, 60.0}, {250.7, 80.2}};
  const double s = 5.0;
  for (int y = 0; y < image.rows; ++y) {
    for (int x = 0; x < image.cols; ++x) {
      for (const cv::Point2d& c : dots) {
        const double r2 = (x - c.x) * (x - c.x) + (y - c.y) * (y - c.y);
        image.at<float>(y, x) += static_cast<float>(150 * std::exp(-r2 / (2 * s * s)));
      }
    }
  }
  cv::rectangle(image, cv::Rect(40, 170, 240, 4), cv::Scalar(200), cv::FILLED);
  // Noise breaks the ties along the bar's ridge, where a noise-free Laplacian has no strict extremum.
  cv::Mat noise(image.size(), CV_32F);
  cv::RNG rng(7);
  rng.fill(noise, cv::RNG::NORMAL, 0, 2);
  cv::Mat gray;
  cv::Mat(image + noise).convertTo(gray, CV_8U);
  const ScaleSpace space(gray);
  const std::vector<ScaleKeypoint> blobs = space.DetectBlobs({.max_blobs = 100}, 1.0);
  for (const cv::Point2d& c : dots) {
    int found = 0;
    for (const ScaleKeypoint& b : blobs) {
      if (std::hypot(b.x - c.x, b.y - c.y) > 0.5) continue;
      ++found;
      const double derivation = space.derivation(b.level) * std::ldexp(1.0, b.octave);
      EXPECT_LT(std::abs(std::log2(derivation / s)), 0.5 / 3 + 0.05)
          << "derivation scale " << derivation << " for a dot of " << s;
    }
    EXPECT_EQ(found, 1) << "dot at " << c;
  }
  // A point already taken at the first dot's place and scale (a corner there) takes its blob.
  ASSERT_FALSE(blobs.empty());
  ScaleKeypoint taken;
  for (const ScaleKeypoint& b : blobs) {
    if (std::hypot(b.x - dots[0].x, b.y - dots[0].y) <= 0.5) taken = b;
  }
  taken.x += 1;
  for (const ScaleKeypoint& b : space.DetectBlobs({.max_blobs = 100}, 1.0, {taken})) {
    EXPECT_GT(std::hypot(b.x - dots[0].x, b.y - dots[0].y), 0.5 * b.sigma);
  }
  for (const ScaleKeypoint& b : blobs) {
    const bool on_bar = b.y > 160 && b.y < 184 && b.x > 60 && b.x < 260;
    EXPECT_FALSE(on_bar) << "blob on the bar at " << b.x << ", " << b.y;
  }
}

// A budget per cell keeps a faint dot alone in its cell, which a budget for the whole image
// spends on the strong dots elsewhere: the scene's low-contrast object against bright clutter.
TEST(ScaleSpace, BlobBudgetPerCellKeepsTheFaintDotOfAnEmptyCell) {
  cv::Mat image(128, 256, CV_32F, cv::Scalar(60));
  const std::vector<cv::Point2d> strong = {{20, 30}, {60, 30}, {100, 30}, {20, 90}, {60, 90}, {100, 90}};
  const cv::Point2d faint(190, 64);
  const double s = 4.0;
  auto add_dot = [&](const cv::Point2d& c, double amplitude) {
    for (int y = 0; y < image.rows; ++y) {
      for (int x = 0; x < image.cols; ++x) {
        const double r2 = (x - c.x) * (x - c.x) + (y - c.y) * (y - c.y);
        image.at<float>(y, x) += static_cast<float>(amplitude * std::exp(-r2 / (2 * s * s)));
      }
    }
  };
  for (size_t i = 0; i < strong.size(); ++i) add_dot(strong[i], 120 + 10 * i);
  add_dot(faint, 40);
  cv::Mat gray;
  image.convertTo(gray, CV_8U);
  const ScaleSpace space(gray);
  auto near = [](const std::vector<ScaleKeypoint>& blobs, const cv::Point2d& c) {
    return std::count_if(blobs.begin(), blobs.end(), [&](const ScaleKeypoint& b) {
      return std::hypot(b.x - c.x, b.y - c.y) <= 1.0;
    });
  };
  EXPECT_EQ(near(space.DetectBlobs({.max_blobs = 100}, 1.0), faint), 1) << "the faint dot is a blob";
  EXPECT_EQ(near(space.DetectBlobs({.max_blobs = 3}, 1.0), faint), 0)
      << "the strongest three are the strong dots";

  const std::vector<ScaleKeypoint> per_cell =
      space.DetectBlobs({.max_per_cell = 2, .cell_size = 128}, 1.0);
  EXPECT_EQ(near(per_cell, faint), 1);
  const auto in_left_cell = std::count_if(per_cell.begin(), per_cell.end(),
                                          [](const ScaleKeypoint& b) { return b.x < 128; });
  EXPECT_EQ(in_left_cell, 2);
  // The two kept there are the strongest: the last two dots drawn.
  EXPECT_EQ(near(per_cell, strong[5]) + near(per_cell, strong[4]), 2);
}

}  // namespace
}  // namespace vision

#include "vision/planar/scale_space.h"

#include <cmath>
#include <map>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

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

// Regression for coarse-octave keypoints misplaced by (2^o - 1) / 2 px: a picture turned by exactly
// 180 degrees must give corners that map onto each other at every octave. The size is 2^k m + 1 on
// both axes, so the turned picture's octave grids fall on the original's.
TEST(ScaleSpace, CornersOfAHalfTurnedPictureCoincideAtEveryOctave) {
  RECOG_REQUIRE_FILE(path, testdata::OpencvDoc("graf1.png"));
  const cv::Mat full = cv::imread(path, cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(full.empty());
  const cv::Mat picture = full(cv::Rect(15, 31, 769, 577)).clone();
  cv::Mat turned;
  cv::rotate(picture, turned, cv::ROTATE_180);
  const ScaleSpace original(picture), half_turn(turned);
  ASSERT_GE(original.octaves(), 4);
  const std::vector<ScaleKeypoint> a = original.DetectCorners(1 << 20, 5.0);
  const std::vector<ScaleKeypoint> b = half_turn.DetectCorners(1 << 20, 5.0);
  std::map<int, int> count, matched;
  for (const ScaleKeypoint& p : a) {
    ++count[p.octave];
    const double x = picture.cols - 1 - p.x, y = picture.rows - 1 - p.y;
    for (const ScaleKeypoint& q : b) {
      if (q.octave == p.octave && q.level == p.level && std::hypot(q.x - x, q.y - y) < 0.05) {
        ++matched[p.octave];
        break;
      }
    }
  }
  for (int octave = 0; octave < 4; ++octave) {
    ASSERT_GE(count[octave], 5) << "octave " << octave;
    EXPECT_GE(matched[octave], 0.9 * count[octave])
        << "octave " << octave << ": " << matched[octave] << " of " << count[octave];
  }
}

}  // namespace
}  // namespace vision

#include "bench/planar_eval.h"

#include <cmath>

#include <gtest/gtest.h>

namespace bench {
namespace {

Tally WithErrors(std::vector<double> errors) {
  Tally t;
  t.corner_errors = std::move(errors);
  return t;
}

TEST(CornerErrorOverCommonObjects, AveragesOnlyObjectsBothRecognised) {
  const Tally ours = WithErrors({0.2, NAN, 0.4, 3.0});
  const Tally peer = WithErrors({0.6, 0.5, NAN, 1.0});
  const CommonCornerError common = CornerErrorOverCommonObjects(ours, peer);
  EXPECT_EQ(common.objects, 2);
  EXPECT_DOUBLE_EQ(common.error_px, 1.6);
  EXPECT_DOUBLE_EQ(common.other_error_px, 0.8);
}

TEST(CornerErrorOverCommonObjects, ListsAlignAcrossScenesInTheOrderAdded) {
  Tally ours, peer;
  ours.Add(WithErrors({0.1, NAN}));
  ours.Add(WithErrors({0.3}));
  peer.Add(WithErrors({NAN, 0.2}));
  peer.Add(WithErrors({0.5}));
  const CommonCornerError common = CornerErrorOverCommonObjects(ours, peer);
  EXPECT_EQ(common.objects, 1);
  EXPECT_DOUBLE_EQ(common.error_px, 0.3);
  EXPECT_DOUBLE_EQ(common.other_error_px, 0.5);
}

TEST(CornerErrorOverCommonObjects, NothingInCommonOrMisalignedIsNaN) {
  const CommonCornerError none =
      CornerErrorOverCommonObjects(WithErrors({NAN, 0.2}), WithErrors({0.1, NAN}));
  EXPECT_EQ(none.objects, 0);
  EXPECT_TRUE(std::isnan(none.error_px));
  const CommonCornerError misaligned =
      CornerErrorOverCommonObjects(WithErrors({0.1}), WithErrors({0.1, 0.2}));
  EXPECT_EQ(misaligned.objects, 0);
  EXPECT_TRUE(std::isnan(misaligned.other_error_px));
}

TEST(Tally, CornerErrorPerSplitIsOverThatSplitsRecognisedObjects) {
  Tally a, b, total;
  a.recognised_by_split = {{"tuning", 2}, {"test", 1}};
  a.corner_error_sum_by_split = {{"tuning", 1.0}, {"test", 0.9}};
  b.recognised_by_split = {{"tuning", 2}};
  b.corner_error_sum_by_split = {{"tuning", 0.2}};
  total.Add(a);
  total.Add(b);
  EXPECT_DOUBLE_EQ(total.mean_corner_error_px("tuning"), 0.3);
  EXPECT_DOUBLE_EQ(total.mean_corner_error_px("test"), 0.9);
  EXPECT_TRUE(std::isnan(Tally{}.mean_corner_error_px("test")));
}

// Two shown objects: the first found twice (a right detection and one far off), the second only
// far off. The share counts the first's best detection alone, and a detection that does not say
// (-1) adds nothing.
TEST(ScoreScene, DoubledOctaveShareIsOverTheBestDetectionsOfRecognisedObjects) {
  Suite suite;
  suite.threshold_px = 5;
  suite.models = {{"a", cv::Mat(100, 100, CV_8UC1)}, {"b", cv::Mat(100, 100, CV_8UC1)}};
  const cv::Matx33d identity = cv::Matx33d::eye();
  const cv::Matx33d far_off(1, 0, 40, 0, 1, 0, 0, 0, 1);
  Scene scene;
  scene.objects = {{0, identity}, {1, identity}};
  const auto detection = [](int model, const cv::Matx33d& h, int inliers, int doubled) {
    Detection d;
    d.model = model;
    d.homography = h;
    d.inliers = inliers;
    d.doubled_octave_inliers = doubled;
    return d;
  };
  Recognition recognition;
  recognition.present = {detection(0, far_off, 50, 50), detection(0, identity, 10, 3),
                         detection(1, far_off, 20, 20)};
  Tally t = ScoreScene(suite, scene, recognition, 1, 1);
  EXPECT_EQ(t.recognised, 1);
  EXPECT_EQ(t.reporting_inliers, 10);
  EXPECT_DOUBLE_EQ(t.doubled_octave_inlier_share(), 0.3);
  recognition.present[1].doubled_octave_inliers = -1;
  EXPECT_TRUE(std::isnan(ScoreScene(suite, scene, recognition, 1, 1).doubled_octave_inlier_share()));
}

}  // namespace
}  // namespace bench

// The 2D point features of Denzler et al.'s views model: Harris corners with sub-pixel refinement,
// the image points EM learns from (em_learning.h) and the matcher explains (views_matcher.h).
#ifndef RECOGNITION_VISION_VIEWS_POINT_FEATURES_H_
#define RECOGNITION_VISION_VIEWS_POINT_FEATURES_H_

#include <Eigen/Core>
#include <vector>

#include "absl/status/statusor.h"

namespace cv {
class Mat;
}

namespace vision {

struct PointFeatureOptions {
  int max_points = 400;         // strongest corners kept
  double quality_level = 0.05;  // Harris response kept, as a fraction of the image's strongest
  double min_distance_px = 6;   // between two corners
  int block_size = 5;           // Harris integration window, pixels
  double harris_k = 0.04;
  int subpixel_half_window = 3;  // cv::cornerSubPix window (2 * 3 + 1 = 7 px)
};

// Corner positions in `gray` (CV_8UC1; pixel coordinates, first pixel's centre at 0), strongest
// first. Sub-pixel refinement solves for the point where the gradients in the window are orthogonal
// to the offset (cv::cornerSubPix), exact at saddles and L-corners. INVALID_ARGUMENT on an empty or
// non-CV_8UC1 image or options out of range (max_points < 1, quality_level outside (0, 1],
// block_size < 3, subpixel_half_window < 1).
absl::StatusOr<std::vector<Eigen::Vector2d>> DetectPointFeatures(
    const cv::Mat& gray, const PointFeatureOptions& options = {});

}  // namespace vision

#endif  // RECOGNITION_VISION_VIEWS_POINT_FEATURES_H_

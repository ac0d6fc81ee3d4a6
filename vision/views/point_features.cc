#include "vision/views/point_features.h"

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"

namespace vision {

absl::StatusOr<std::vector<Eigen::Vector2d>> DetectPointFeatures(
    const cv::Mat& gray, const PointFeatureOptions& options) {
  if (gray.empty() || gray.type() != CV_8UC1) {
    return absl::InvalidArgumentError("point features need a non-empty CV_8UC1 image");
  }
  if (options.max_points < 1 || !(options.quality_level > 0 && options.quality_level <= 1) ||
      options.block_size < 3 || options.subpixel_half_window < 1) {
    return absl::InvalidArgumentError("point feature options out of range");
  }
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(gray, corners, options.max_points, options.quality_level,
                          options.min_distance_px, cv::noArray(), options.block_size,
                          /*useHarrisDetector=*/true, options.harris_k);
  if (!corners.empty()) {
    const int w = options.subpixel_half_window;
    cv::cornerSubPix(gray, corners, cv::Size(w, w), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 40, 1e-3));
  }
  std::vector<Eigen::Vector2d> out;
  out.reserve(corners.size());
  for (const cv::Point2f& c : corners) out.emplace_back(c.x, c.y);
  return out;
}

}  // namespace vision

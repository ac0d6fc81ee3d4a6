// A synthetic sequence for contour tracking with an exact mask per frame: a static camera sees a
// textured background and one non-convex blob (a radial outline with three lobes, so it has
// concave parts) that translates along a smooth path, rotates and slowly changes its lobes'
// depth. The blob carries its own faint texture, edges are anti-aliased by supersampling, and
// Gaussian sensor noise is added to every frame.
#ifndef RECOGNITION_BENCH_SNAKE_SCENES_H_
#define RECOGNITION_BENCH_SNAKE_SCENES_H_

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "absl/status/statusor.h"

namespace bench {

struct SnakeSceneOptions {
  uint64_t seed = 1;  // background and blob textures, path, phases and noise
  int frames = 60;    // 2..10000
  int width = 640, height = 480;  // each 64..4096
  double radius_px = 80;      // the blob's mean radius, > 4 and within a third of the image
  double lobe_depth = 0.22;   // lobe amplitude relative to the radius, [0, 0.4]; deforms +-25 %
  double speed_px = 7;        // translation per frame along the path, >= 0
  double rotation_deg = 1.5;  // per frame
  // Gray levels: the blob's mean against the background's, the background texture's and the
  // blob texture's standard deviations, and the noise's.
  double contrast = 60;
  double background_texture = 12;
  double object_texture = 5;
  double noise_sigma = 3;
  int supersample = 4;  // per axis, 1..8, for the blob's edge
};

struct SnakeSequence {
  std::vector<cv::Mat> frames;  // CV_8UC1
  // CV_8UC1 (0 or 255): the pixels whose centre lies inside the blob's outline.
  std::vector<cv::Mat> masks;
  std::vector<std::vector<cv::Point2d>> outlines;  // the exact outline, 360 vertices, pixels
};

// Renders the sequence. Deterministic: the same options give the same pixels. INVALID_ARGUMENT
// for options out of the ranges above. The path keeps the blob inside the image.
absl::StatusOr<SnakeSequence> RenderSnakeSequence(const SnakeSceneOptions& options);

// The pixels whose centre lies inside `polygon` (closed, pixel centres at integers), CV_8UC1
// 0/255 of `size`.
cv::Mat PolygonMask(const std::vector<cv::Point2d>& polygon, cv::Size size);

// Intersection over union of two 0/nonzero masks of one size; 1 when both are empty.
double MaskIou(const cv::Mat& a, const cv::Mat& b);

}  // namespace bench

#endif  // RECOGNITION_BENCH_SNAKE_SCENES_H_

// Direct (intensity-based) refinement of a planar object's homography: the model's picture is
// aligned with the scene by Levenberg-Marquardt on pixel intensities (Lucas and Kanade 1981, the
// forward-additive form of Baker and Matthews 2004), with a gain and an offset for the light (as
// ECC, Evangelidis and Psarakis 2008, is invariant to them) and Tukey weights against occlusion.
// Why: a homography fitted on a few interest points is only as exact as those points, and blobs
// on a smooth picture are placed to a few pixels; every pixel with a gradient constrains the
// alignment (docs/architecture.md).
#ifndef RECOGNITION_VISION_PLANAR_DIRECT_ALIGNMENT_H_
#define RECOGNITION_VISION_PLANAR_DIRECT_ALIGNMENT_H_

#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "vision/geometry/homography.h"
#include "vision/stop.h"

namespace vision {

struct DirectAlignmentOptions {
  // Template pixels used, those of the strongest gradients at each level. With a third of a
  // soft-disc picture hidden, starts 2 px off at the corners converged in 6 of 6 seeded trials and
  // starts 4 px off in none: the strongest gradients gather on a few edges, and the occluder can
  // hide most of them. Samples spread over an 8 x 8 grid with a third, coarser level converged
  // from 4 px in all 6, but lost 4 objects of 20 under 50 % occlusion in the bench (spread
  // evenly, half the samples are hidden there, the limit of a median-based scale) and
  // oxford_boat_1to6 (docs/results.md, run 29).
  int max_samples = 2000;
  // Gaussian blur of each level, coarse to fine, in template pixels (the scene is blurred as much
  // in its own pixels): the coarse level widens the basin of convergence, the fine one is exact.
  double coarse_blur = 2.0;
  double fine_blur = 0.7;
  int max_iterations = 30;  // per level
  // A level ends when no corner of the picture moves more than this many scene pixels.
  double converged_px = 0.01;
};

struct DirectAlignment {
  Homography h{};  // model pixels -> scene pixels, h33 = 1
  // Zero-mean normalised cross-correlation of the picture and the scene over the fine level's
  // samples, at the given homography and at the result.
  double correlation_before = 0;
  double correlation_after = 0;
};

// Refines `h` (model pixels -> scene pixels) so that `picture`, the frontal model image of
// `model_width` x `model_height` pixels resampled to picture.size() (cv::resize's convention:
// pixel centres at integers, the images' outer edges coincide), matches `scene`. Both are CV_8UC1.
// The picture is used at no finer than the scene's resolution. INVALID_ARGUMENT for empty or
// non-8-bit images or a model size < 1; NOT_FOUND when `h` puts part of the picture behind the
// camera, shows it smaller than 8 pixels across, or leaves fewer than 64 textured samples of it
// in the scene; CANCELLED if `stop` asks.
absl::StatusOr<DirectAlignment> AlignHomography(const cv::Mat& picture, int model_width,
                                                int model_height, const cv::Mat& scene,
                                                const Homography& h,
                                                const DirectAlignmentOptions& options = {},
                                                const StopRequested& stop = {});

}  // namespace vision

#endif  // RECOGNITION_VISION_PLANAR_DIRECT_ALIGNMENT_H_

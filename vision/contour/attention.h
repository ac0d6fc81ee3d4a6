// The attention module of Denzler et al. (IROS 1994, section 4): where something moves between
// two frames of a static camera. Both frames are resampled to a small square image, their absolute
// difference is mean filtered and thresholded, and the region of interest around the largest
// connected moving region is described by its bounding box, its mask, the Freeman chain code of
// its boundary and a straight-line approximation of that chain, the snake's initialisation.
#ifndef RECOGNITION_VISION_CONTOUR_ATTENTION_H_
#define RECOGNITION_VISION_CONTOUR_ATTENTION_H_

#include <cstdint>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "absl/status/statusor.h"

namespace vision {

struct AttentionOptions {
  // Side of the square working image, 16..1024 (the paper: 128). The frame is resampled to it
  // without keeping its aspect (640x480 becomes 128x128 as in the paper): x and y are scaled
  // separately and every result is mapped back to input pixels with both scales.
  int resolution = 128;
  int mean_filter_px = 5;  // width of the mean filter, odd, 1..31 (the paper: 5)
  // The filtered difference is moving where it exceeds max(min_threshold, threshold_sigmas *
  // sigma): sigma is the difference's noise, estimated robustly as median(|difference|) / 0.6745
  // (the median of |N(0, s^2)| is 0.6745 s), which holds while less than half the image moves.
  // Pure noise filtered by the mean has expectation 0.8 sigma, so 3 sigma leaves it out; the
  // floor keeps compression artefacts and quantisation of noise-free frames out.
  double threshold_sigmas = 3;
  double min_threshold = 8;  // gray levels, >= 0
  // Regions smaller than this fraction of the working image are noise, not a moving object.
  double min_region_fraction = 0.003;
  // Regions whose bounding boxes come within this many working pixels of the largest region's
  // (transitively) belong to the same object (working pixels, >= 0): a uniform object moving
  // changes only its leading and trailing edges, two crescents apart at its sides.
  int merge_gap_px = 3;
  // Largest distance of the chain's pixels from their straight-line approximation (iterative
  // end-point fit), working pixels, > 0.
  double line_tolerance_px = 1.5;
};

struct AttentionResult {
  bool found = false;  // a region of at least min_region_fraction moved; false: nothing moves
  int regions = 0;     // connected regions at least min_region_fraction large
  double threshold = 0;  // applied to the filtered difference, gray levels
  // The rest describes the region of interest and is empty unless found: the convex hull of
  // the largest moving region and the regions merged with it. The hull, not their union, because
  // a snake deflates onto the object from around it, and the hull surrounds the object even when
  // the difference misses a uniform interior or breaks the outline apart.
  cv::Rect box;  // bounding box, input pixels
  cv::Mat mask;  // CV_8UC1 (0 or 255), resolution x resolution
  double area_fraction = 0;  // of the image the region covers
  // The outer boundary traced from `chain_start` (working pixels), one Freeman code a step
  // (0 = +x, counting counter-clockwise in a y-down image: 2 = -y), closing on the start.
  cv::Point chain_start;
  std::vector<uint8_t> chain_code;
  // The chain's straight-line approximation: the segments' end points in order, input pixels
  // (pixel centres at integers).
  std::vector<cv::Point2d> polygon;
};

// Finds the region that moved between `previous` and `current` (CV_8UC1, the same size, any size
// of at least 16x16). INVALID_ARGUMENT for empty frames, another type, different sizes or options
// out of range. Nothing moving is a result with found = false, not an error.
absl::StatusOr<AttentionResult> FindMovingRegion(const cv::Mat& previous, const cv::Mat& current,
                                                 const AttentionOptions& options = {});

// `gray` resampled to the working image (pixel area averaging, which also averages noise out).
// For callers that keep working frames from one call to the next (ContourTracker).
cv::Mat ResampleToWorking(const cv::Mat& gray, int resolution);

// FindMovingRegion on frames already resampled by ResampleToWorking; `input_size` is the size of
// the frames they came from, for the results' input pixel coordinates.
absl::StatusOr<AttentionResult> FindMovingRegionInWorking(const cv::Mat& previous_working,
                                                          const cv::Mat& current_working,
                                                          cv::Size input_size,
                                                          const AttentionOptions& options = {});

}  // namespace vision

#endif  // RECOGNITION_VISION_CONTOUR_ATTENTION_H_

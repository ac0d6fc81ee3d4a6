// Active contours (snakes) on edge energy, and the frame-to-frame contour tracker of Denzler et al.
// (IROS 1994, section 4): the attention module finds a moving object, the straight-line
// approximation of its region initialises a closed snake, and the snake placed on the next frame
// follows the object's outline by energy minimisation.
#ifndef RECOGNITION_VISION_CONTOUR_SNAKE_H_
#define RECOGNITION_VISION_CONTOUR_SNAKE_H_

#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/types.hpp>

#include "absl/status/statusor.h"
#include "vision/contour/attention.h"
#include "vision/stop.h"

namespace vision {

enum class SnakeMethod {
  // Williams and Shah (1992): each point moves to the best of its 8 neighbours, one pass after
  // another, with continuity and curvature normalised in the neighbourhood.
  kGreedy,
  // Kass, Witkin and Terzopoulos (1988): semi-implicit Euler steps of the internal forces
  // (elasticity and rigidity, one pentadiagonal solve) under explicit image forces.
  kKass,
};

struct SnakeOptions {
  // Greedy by default: on the synthetic sequence (recog-bench snake, test seed 1) both reach IoU
  // 0.965 (Kass with its own weights, 0.966), and greedy converges in ~6 passes a frame against
  // Kass's ~22 steps, about half the time at 128x128; see docs/results.md.
  SnakeMethod method = SnakeMethod::kGreedy;
  // The initial polygon is resampled to points this far apart along it (pixels of the image the
  // snake runs on, > 0), at least min_points (>= 4) and at most max_points.
  double spacing_px = 2.5;
  int min_points = 16;
  int max_points = 400;
  double edge_sigma_px = 1.0;  // Gaussian before the gradient magnitude, > 0
  // Energy weights, >= 0: continuity (even spacing), curvature, image (edge strength) and a
  // constant pull along the inward normal (a deflating balloon) that closes a snake started
  // around the object onto its outline, where the edge term stops it.
  double continuity = 1.0;
  double curvature = 1.0;
  double image = 2.0;
  double balloon = 0.2;
  // Gradient magnitudes (gray levels per pixel) below this are not an edge: the image term
  // flattens there so noise does not hold the snake, and quality counts points at or above it.
  double min_edge = 8;
  // Passes at most (>= 1); a greedy snake stops earlier when fewer than stop_moved_fraction of
  // its points moved in a pass, a Kass snake when no point moved more than 0.05 px.
  int max_iterations = 60;
  double stop_moved_fraction = 0.02;
  double kass_step = 0.5;  // Kass only: the explicit step's weight against the implicit one
};

struct SnakeResult {
  std::vector<cv::Point2d> points;  // the closed contour, in the image's pixels
  int iterations = 0;
  // Fraction of the points whose gradient magnitude is at least options.min_edge: the share of
  // the contour on an edge, the tracker's quality.
  double edge_fraction = 0;
  double area_px = 0;  // enclosed area, pixels^2
};

// `polygon` (closed) resampled to points evenly spaced along its perimeter, `spacing_px` apart,
// at least min_points and at most max_points of them, starting at its first vertex.
std::vector<cv::Point2d> ResampleClosed(const std::vector<cv::Point2d>& polygon,
                                        double spacing_px, int min_points, int max_points);

// Fits a closed snake to the edges of `gray` (CV_8UC1) from `initial` (at least 3 points, in
// gray's pixels), resampled first. The balloon pulls inward, so start it around the object. The
// points stay inside the image. INVALID_ARGUMENT for an empty or non-CV_8UC1 image, fewer than 3
// initial points or options out of range.
absl::StatusOr<SnakeResult> FitSnake(const cv::Mat& gray, const std::vector<cv::Point2d>& initial,
                                     const SnakeOptions& options = {});

enum class ContourState {
  kSearching,  // nothing tracked yet: the attention module looks for motion
  kTracking,   // the contour is this frame's
  kLost,       // the object was tracked and is not any more: searching again
};

struct ContourTrackerOptions {
  // Frames are resampled to resolution x resolution (AttentionOptions::resolution, aspect not
  // kept) for both attention and the snake: the paper's 128 is what meets 1000 frames/s; a
  // larger one buys accuracy on large frames at its square's cost.
  AttentionOptions attention;
  SnakeOptions snake;
  // Each frame's snake starts from the last contour, moved by the last frame's motion of its
  // centroid (constant velocity; false: not moved) and pushed this far outward along its normals
  // (working pixels, >= 0) so that the deflating snake starts outside the object.
  bool constant_velocity = true;
  double expand_px = 2.0;
  // The contour is lost when less than this fraction of it lies on an edge, when its area drops
  // below attention.min_region_fraction of the working image, or when it grows by more than
  // max_area_growth times in a frame (> 1): the outward push then found background edges to
  // hold on to, and a contour left to creep frame after frame wraps the background.
  double min_edge_fraction = 0.5;
  double max_area_growth = 1.25;
};

struct ContourStep {
  ContourState state = ContourState::kSearching;
  // The closed contour, input pixels (pixel centres at integers); empty unless tracking.
  std::vector<cv::Point2d> contour;
  // Tracking: the contour's bounding box. Otherwise the attention region's box when it found
  // one that the snake did not confirm, else empty. Input pixels.
  cv::Rect region;
  double quality = 0;  // SnakeResult::edge_fraction (0 when not tracking)
  bool attention_ran = false;
  int snake_iterations = 0;
};

// Follows one moving object in one stream from a static camera. Not thread-safe.
class ContourTracker {
 public:
  explicit ContourTracker(ContourTrackerOptions options = {});

  // Processes the next frame (CV_8UC1, at least 16x16, the size of the stream's first frame).
  // Without a contour (the first frame, searching, lost), the attention module runs on the last
  // frame and this one and a region it finds initialises the snake; with one, the snake follows
  // it. INVALID_ARGUMENT for a bad frame or options out of range, CANCELLED when `stop` asks;
  // both leave the tracker as it was.
  absl::StatusOr<ContourStep> Step(const cv::Mat& gray, const StopRequested& stop = {});

  // Forgets the stream: the next frame starts a new one.
  void Reset();

  ContourState state() const { return state_; }
  const ContourTrackerOptions& options() const { return options_; }

 private:
  ContourTrackerOptions options_;
  ContourState state_ = ContourState::kSearching;
  cv::Size input_size_;
  cv::Mat previous_;                    // last working frame; empty before the first
  std::vector<cv::Point2d> contour_;    // last contour, working pixels; empty unless tracking
  double area_ = 0;                     // its area, working pixels^2
  cv::Point2d velocity_;                // last centroid motion, working pixels a frame
};

}  // namespace vision

#endif  // RECOGNITION_VISION_CONTOUR_SNAKE_H_

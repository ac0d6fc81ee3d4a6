// Model-based edge tracking after Drummond and Cipolla (PAMI 2002), as Kim and Kweon (section V)
// use it: the visible CAD edges at the predicted pose, control points along them, a 1-D search
// along each edge normal for the image edge, and a robust (Tukey IRLS) least-squares update of the
// pose in se(3) applied through the exponential map, several iterations a frame, coarse to fine.
#ifndef RECOGNITION_VISION_TRACKING_EDGE_TRACKER_H_
#define RECOGNITION_VISION_TRACKING_EDGE_TRACKER_H_

#include <memory>
#include <optional>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "vision/geometry/pinhole_camera.h"
#include "vision/geometry/se3.h"
#include "vision/stop.h"
#include "vision/tracking/cad_model.h"

namespace vision {

struct EdgeTrackerOptions {
  double control_point_spacing_px = 8;  // along each visible edge, in the image; >= 1
  // Each side of the edge, along its normal; 1..64. It bounds the image motion a frame can
  // follow (the teabox sequence moves up to 11 px a frame).
  int search_range_px = 12;
  // Coarse to fine, 1..4: 1 = full resolution only, 2 = half resolution first. Each level
  // searches search_range_px of its own pixels, so a coarse level reaches 2^level times as far.
  // One level by default: on the teabox sequence a second one gave the same accuracy at about
  // twice the time (the search reads only ~150 normals; the pyramid filters every pixel).
  int pyramid_levels = 1;
  // IRLS iterations per level at most, >= 1; they stop early once the update is below 1e-6.
  int iterations = 6;
  // After the last level, the edges are searched again at the pose found, this far each side
  // (0: not), and the pose refined on them. The wide search takes the strongest edge within
  // search_range_px, often a texture edge beside the outline; near the converged pose the outline
  // is the strongest edge left. 4 chosen on the tuning seeds 2 and 3 (docs/results.md); 0..64.
  int refine_search_px = 4;
  // Image edges kept per control point, the strongest, while its model edge's polarity is
  // unknown (the first frame after Reset, an edge just come into view), 1..4; each IRLS iteration
  // fits the one nearest the model edge at the current pose. Once the polarity is known, the
  // strongest edge of that sign alone. 2 chosen on the tuning seeds 2 to 5 (docs/results.md).
  int edge_hypotheses = 2;
  double min_gradient = 12;  // gray levels per pixel along the normal for an edge
  double tukey_c = 4.685;    // Tukey's constant, in robust (MAD) standard deviations
  // The frame is lost below this fraction of control points matched within the search range.
  double min_matched_fraction = 0.35;
  // The frame is also lost when, of the textured surface patches recorded on the first frame
  // after construction or Reset and in view now (at least 8 of them), fewer than this fraction
  // still correlate with their recording: an occluder in front of the object, or a pose slid onto
  // the object's own texture edges. 0 turns the test off. In [0, 1].
  double min_surface_agreement = 0.5;
  double near_plane_m = 0.05;  // edge parts nearer the camera than this are not used
  int border_px = 3;           // control points this close to the image border are dropped
};

// A 2-D segment of the model's outline as seen at a pose, for display and for the stream's contour.
struct ImageSegment {
  Eigen::Vector2d a, b;
};

// Fewer recorded surface patches in view than this say nothing about the surface: the surface
// test passes.
inline constexpr int kMinSurfacePatches = 8;

struct EdgeTrackResult {
  SE3 pose;                     // camera from object after the update; `predicted` when lost
  int control_points = 0;       // sampled on visible edges (finest level)
  int matched = 0;              // found an image edge in range
  double matched_fraction = 0;  // matched / control_points (0 with no control point)
  double residual_px = 0;       // robust RMS distance of the matched points to their edge
  // Recorded surface patches in view at the pose, and the fraction of them that still agree (both
  // 0 on the frame that records them, or with the test off).
  int surface_patches = 0;
  double surface_agreement = 0;
  // matched_fraction < options.min_matched_fraction, or the surface disagrees (above)
  bool lost = false;
  std::vector<ImageSegment> visible_edges;  // at the returned pose
};

// Visible parts of the model's edges at `pose`. An edge is a candidate when a face it borders
// faces the camera (so silhouettes and edges between front faces count, edges between two back
// faces do not; edges between coplanar faces never do), and a point of it is kept when no face
// lies in front of it (exact hidden-line removal: the ray to the point is tested against every
// face). Parts nearer than `near_plane_m` are cut; segments are clipped to the image.
std::vector<ImageSegment> VisibleEdges(const CadModel& model, const PinholeCamera& camera,
                                       const SE3& pose, double near_plane_m = 0.05);

// Not thread-safe: Track keeps per-edge state (the polarity of each edge's intensity step) from one
// frame to the next, so one tracker follows one object in one stream.
class EdgeTracker {
 public:
  // `model`'s indices must be valid (as ParseCao guarantees).
  EdgeTracker(CadModel model, PinholeCamera camera, EdgeTrackerOptions options = {});
  ~EdgeTracker();
  EdgeTracker(EdgeTracker&&) noexcept;
  EdgeTracker& operator=(EdgeTracker&&) noexcept;

  // Moves `predicted` (camera from object) to where the model's edges meet the image's in `gray`
  // (CV_8UC1, the camera's size). INVALID_ARGUMENT for a wrong image type or size or for options
  // out of range; CANCELLED when `stop` asks. A lost frame is a result (lost = true, the pose left
  // at `predicted`), not an error. The first frame after construction or Reset accepts either
  // polarity on every edge; later frames expect each edge's polarity of the last frame tracked.
  // `extra_levels` (>= 0) searches this frame from that many coarser pyramid levels more than
  // the options' (4 in all at most), each doubling the reach: a frame after dropped ones, where
  // the object may have moved twice as far.
  absl::StatusOr<EdgeTrackResult> Track(const cv::Mat& gray, const SE3& predicted,
                                        const StopRequested& stop = {}, int extra_levels = 0);

  // Forgets the remembered polarities and surface, for a new stream or a pose from re-detection.
  void Reset();

  const CadModel& model() const { return model_; }
  const PinholeCamera& camera() const { return camera_; }
  const EdgeTrackerOptions& options() const { return options_; }

 private:
  struct State;  // model geometry, pyramid, per-edge polarity, scratch buffers

  // Samples control points at `pose`, searches `img` (pyramid level `level`) `range` pixels each
  // side of them, and moves `pose` onto the edges found by IRLS (not when fewer than the minimum
  // are found). The number found; CANCELLED when `stop` asks.
  absl::StatusOr<int> SearchAndFit(const cv::Mat& img, int level, int range,
                                   const StopRequested& stop, SE3& pose);

  CadModel model_;
  PinholeCamera camera_;
  EdgeTrackerOptions options_;
  std::unique_ptr<State> state_;
};

// `pose` (camera from object) moved onto the image's edges in `gray` by one frame of a fresh
// tracker with default options: a detection's pose refined by the whole model's outline. A small
// face's homography leaves the face's tilt uncertain by degrees; the model's edges fix it
// (docs/results.md, issue 7). nullopt when the tracker loses the model there; errors as Track.
absl::StatusOr<std::optional<SE3>> AlignToEdges(const CadModel& model, const PinholeCamera& camera,
                                                const cv::Mat& gray, const SE3& pose,
                                                const StopRequested& stop = {});

}  // namespace vision

#endif  // RECOGNITION_VISION_TRACKING_EDGE_TRACKER_H_

// The tracking peer: OpenCV contrib's rapid module, run as its users run it. RAPID (Harris 1990)
// with Drummond and Cipolla's control points on the silhouette: search lines along the projected
// outline's normals, the strongest 1-D edge on each, then solvePnPRefineLM. OLS (Seo et al. 2013)
// and GOS (Wang et al. 2015) pick the edge by hue-saturation histograms of object and background
// instead, so they need colour frames.
#ifndef RECOGNITION_BENCH_TRACK_RAPID_H_
#define RECOGNITION_BENCH_TRACK_RAPID_H_

#include <memory>
#include <opencv2/core/mat.hpp>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "vision/geometry/pinhole_camera.h"
#include "vision/geometry/se3.h"
#include "vision/tracking/cad_model.h"

namespace cv::rapid {
class Tracker;
}  // namespace cv::rapid

namespace bench {

enum class RapidKind {
  kRapid,  // cv::rapid::Rapid: gray or BGR frames
  kOls,    // cv::rapid::OLSTracker: BGR frames
  kGos,    // cv::rapid::GOSTracker: BGR frames
};

std::string_view RapidKindName(RapidKind kind);  // "rapid", "ols", "gos"

// What every frame's Tracker::compute gets. The defaults are OpenCV's own: its test
// (modules/rapid/test/test_main.cpp) tracks a box with 100 search lines of radius 20 px, and
// Tracker::compute's default termination is 5 iterations or an RMS line offset below 1.5 px.
// (Its Python sample track_marker.py uses 40 lines of radius 10 for a small marker, and treats a
// matched ratio below 0.8 as lost.) OLS and GOS keep their create() defaults: 8 and 4 histogram
// bins, Sobel threshold 10.
struct RapidOptions {
  int num_lines = 100;
  int search_radius_px = 20;
  int max_iterations = 5;
  double epsilon_px = 1.5;
};

class RapidTracker {
 public:
  // Triangulates every face of `model` as a fan (faces must be convex, as ViSP's are) into the
  // vertices (CV_32FC3) and triangles (CV_32SC3) rapid wants. INVALID_ARGUMENT for a model without
  // faces, an index out of range, non-positive options. A camera with distortion is handled by
  // undistorting every frame to the same camera matrix first, since rapid projects without it.
  static absl::StatusOr<RapidTracker> Create(const vision::CadModel& model,
                                             const vision::PinholeCamera& camera, RapidKind kind,
                                             const RapidOptions& options = {});

  // One frame: from `previous` (camera from object), rapid's pose for `frame` (CV_8UC1 or
  // CV_8UC3 BGR for kRapid, CV_8UC3 for OLS/GOS; the camera's size, else INVALID_ARGUMENT).
  // When rapid matches fewer than 3 lines it leaves the pose as it was; last_match_ratio() then
  // says 0. FAILED_PRECONDITION when `previous` puts a vertex at or behind the camera plane.
  // INTERNAL when OpenCV throws (rapid asserts, for one, when the projected model has no vertex
  // on its own outline inside the image, i.e. it left the view) or returns a non-finite pose or
  // one with the model behind the camera.
  absl::StatusOr<vision::SE3> Track(const cv::Mat& frame, const vision::SE3& previous);

  // Fraction of the search lines matched in the last Track (rapid's return value).
  double last_match_ratio() const { return last_match_ratio_; }
  // Forgets OLS/GOS's object and background histograms (re-initialisation after a loss).
  void Reset();

  RapidKind kind() const { return kind_; }

 private:
  RapidTracker() = default;

  RapidKind kind_ = RapidKind::kRapid;
  RapidOptions options_;
  int width_ = 0, height_ = 0;
  std::vector<Eigen::Vector3d> points_;  // the model's vertices, for the depth checks
  // CV_32FC3 and CV_32SC3, owned here: rapid keeps headers on what it was given, not copies.
  cv::Mat vertices_, triangles_;
  cv::Matx33d k_;
  cv::Mat undistort_x_, undistort_y_;  // empty without distortion
  std::shared_ptr<cv::rapid::Tracker> tracker_;
  double last_match_ratio_ = 0;
};

}  // namespace bench

#endif  // RECOGNITION_BENCH_TRACK_RAPID_H_

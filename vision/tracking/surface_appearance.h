// What the model's faces look like: gray levels sampled on a grid of points on each face, recorded
// at a trusted pose and compared, patch by patch, at later poses. The edges say where the outline
// is; the surface says whether the object is still what lies inside it. An occluder in front of
// the object, or a pose that slid onto the object's own texture edges, keeps enough edges to look
// tracked, but its patches no longer correlate with what was recorded. Internal to vision/tracking.
#ifndef RECOGNITION_VISION_TRACKING_SURFACE_APPEARANCE_H_
#define RECOGNITION_VISION_TRACKING_SURFACE_APPEARANCE_H_

#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "vision/tracking/model_view.h"

namespace vision::tracking_internal {

struct SurfaceAppearanceOptions {
  // Sample spacing on the faces, in pixels at the pose of the recording (the grid is fixed in
  // the object frame from then on, so it follows perspective and scale exactly).
  double sample_spacing_px = 3;
  int patch_samples = 5;  // a patch is patch_samples x patch_samples samples
  // A face is sampled and compared only where it is seen at most this far from edge-on:
  // cos(angle between its normal and the line of sight) >= min_cos.
  double min_cos = 0.3;
  // Patches flatter than this (gray-level standard deviation when recorded) carry no evidence.
  double min_patch_contrast = 4;
  // A patch agrees with its recording at this normalised cross-correlation or more: an affine
  // change of illumination leaves it at 1.
  double min_ncc = 0.5;
};

struct AppearanceMatch {
  int compared = 0;  // recorded, textured patches in view at the pose
  int agreeing = 0;  // of those, the ones that correlate with their recording
  double agreement() const { return compared > 0 ? static_cast<double>(agreeing) / compared : 0; }
};

class SurfaceAppearance {
 public:
  // Forgets every recording (a new stream, a pose from re-detection).
  void Clear();
  // Whether Record ran since the last Clear (it may have found no patch: a model too small or
  // entirely out of view).
  bool laid_out() const { return laid_out_; }

  // Lays the patch grid out for the model at `view`'s pose and records the patches in view there.
  void Record(const View& view, const cv::Mat& gray, const SurfaceAppearanceOptions& options);

  // Compares the recorded patches in view at `view`'s pose with `gray`.
  AppearanceMatch Compare(const View& view, const cv::Mat& gray,
                          const SurfaceAppearanceOptions& options) const;

  // Records the patches never recorded that are in view now (faces turning into view).
  void RecordNew(const View& view, const cv::Mat& gray, const SurfaceAppearanceOptions& options);

 private:
  struct Patch {
    int face = 0;
    Eigen::Vector3d origin, du, dv;  // sample (i, j) at origin + i du + j dv, object frame
    Eigen::Vector3d centre;
    bool recorded = false;
    bool textured = false;
    std::vector<float> values;  // zero-mean, unit-norm samples when textured
  };

  // The patch's samples in `gray` at `view`'s pose, or false when it is not in view there.
  static bool Sample(const Patch& patch, const View& view, const cv::Mat& gray,
                     const SurfaceAppearanceOptions& options, std::vector<float>* values);
  // Records `values` (centred in place) as `patch`'s.
  static void Store(std::vector<float>* values, double min_contrast, Patch* patch);

  std::vector<Patch> patches_;
  bool laid_out_ = false;
  mutable std::vector<float> scratch_;
};

}  // namespace vision::tracking_internal

#endif  // RECOGNITION_VISION_TRACKING_SURFACE_APPEARANCE_H_

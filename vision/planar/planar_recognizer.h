// Planar object recognition after Kim and Kweon (ICRA 2001): Harris corners in scale space, local
// Zernike moments, probabilistic voting over all models at once, area-ratio outlier rejection, a robust
// homography and verification. docs/architecture.md says where and why we depart from the paper.
#ifndef RECOGNITION_VISION_PLANAR_PLANAR_RECOGNIZER_H_
#define RECOGNITION_VISION_PLANAR_PLANAR_RECOGNIZER_H_

#include <array>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "absl/status/statusor.h"
#include "vision/geometry/homography.h"
#include "vision/planar/planar_model.h"
#include "vision/planar/scale_space.h"
#include "vision/stop.h"

namespace vision {

enum class DescriptorKind {
  kMagnitude,  // |Z_nm| / Z00: the paper
  kPhase,      // phase-normalised moments: ours
};

// How the recogniser runs. Defaults are the measured best (docs/results.md); PaperOptions() is the
// pipeline as published.
struct PlanarOptions {
  DescriptorKind descriptor = DescriptorKind::kPhase;
  HomographyMethod homography = HomographyMethod::kRansac;
  int max_scene_features = 2000;   // strongest corners kept in a scene
  int max_model_features = 1000;   // strongest corners kept when learning
  // Blobs (scale-space Laplacian extrema) beside the corners, for objects with few corners (dots,
  // soft shapes, blurred prints). A model is learned with blobs when its frontal image has fewer
  // than `blob_model_corners` corners: 4 times min_inliers, since a view that shows a quarter of
  // them again falls short of min_inliers. It then keeps at most model_blob_share *
  // max_model_features blobs an image. A scene is searched for blobs only against a catalogue
  // holding such a model, at most scene_blobs_per_cell in each 64-pixel square: a budget per
  // region, because a share of the whole scene went to the clutter's strong blobs and left a
  // low-contrast object none (docs/results.md, run 23). Blobs for every model cost textured
  // objects accuracy (docs/results.md, runs 27 and 30). 0 corners: never (the paper).
  int blob_model_corners = 32;
  double model_blob_share = 0.25;
  int scene_blobs_per_cell = 2;
  float ratio_test = 0.85f;        // nearest / second-nearest distance; 1 disables
  double inlier_threshold_px = 4;  // reprojection distance of an inlier, scene pixels
  int min_inliers = 8;
  int max_instances = 8;           // per object
  double decision_threshold = 0.5; // score at and above which a detection is present
  // View simulation at learning (ASIFT, Morel and Yu 2009): besides the frontal image's corners,
  // those of `simulated_directions` views compressed by `simulated_tilt` along directions evenly
  // spaced over 180 degrees (a camera arccos(1 / tilt) away from the plane's normal: 60 degrees at
  // 2), at most `max_view_features` each, placed in model pixels. 0 directions: the frontal image
  // only (the paper). docs/architecture.md has the measurements behind the defaults.
  double simulated_tilt = 2.0;
  int simulated_directions = 5;
  int max_view_features = 300;
  // Photometric view simulation at learning: the model image over-exposed by each of these gains
  // (clipped at white, as a sensor saturates), at most `max_view_features` corners each. Saturation
  // erases and moves corners, which no descriptor can be invariant to: a scene under gain 2 showed
  // 14 of aero1's 474 model corners again. Half a stop and one stop over by default, chosen on the
  // tuning split (docs/results.md, run 20); empty: none (the paper).
  std::vector<double> simulated_gains = {std::numbers::sqrt2, 2.0};
  // Images (model or scene) of at most this many pixels are also searched at twice their
  // resolution (ScaleSpaceOptions::upsample_max_pixels), for corners half as large. 0, never, by
  // default: doubling every image found 5 more objects of 780 but made 4 false positives, at 3.1
  // times the time (docs/results.md, run 18: ours-doubled).
  double upsample_max_pixels = 0;
  // Each present detection's homography is refined by direct alignment of the model's picture
  // with the scene (direct_alignment.h), and the result kept when it raises their correlation: a
  // fit on points is only as exact as they are placed, and blobs on a smooth picture are placed to
  // a few pixels. Mean corner error 0.29 -> 0.11 px over the bench, for 9-13 % more time; refining
  // only fits of fewer than 16 inliers gained less (docs/results.md, run 26). False: the paper.
  bool align_directly = true;
};

// Kim and Kweon as published: Zernike magnitudes and LMedS.
PlanarOptions PaperOptions();

// The interest points the recogniser learns from `gray` (CV_8UC1) under `options`: the strongest
// `max_corners` corners, then, if they are fewer than options.blob_model_corners, the strongest
// blobs, at most model_blob_share * max_corners of them. For evaluation: recog-bench repeatability.
std::vector<ScaleKeypoint> DetectPlanarKeypoints(const cv::Mat& gray, int max_corners,
                                                 const PlanarOptions& options = {});

// Learns a model from a frontal gray image of a planar object `width_m` metres wide.
// INVALID_ARGUMENT if the image is empty or smaller than 32x32, width_m is not finite and > 0, or the
// image has too little texture for at least `min_inliers` features; CANCELLED if `stop` asks.
absl::StatusOr<PlanarModel> LearnPlanarModel(const cv::Mat& gray, double width_m,
                                             const PlanarOptions& options = {},
                                             const StopRequested& stop = {});

struct PlanarCatalogueEntry {
  std::string key;  // caller's identifier, returned in detections
  std::shared_ptr<const PlanarModel> model;
};

// All models' features in one approximate-nearest-neighbour index. Immutable once built; build it once
// per catalogue state and share it between threads.
class PlanarCatalogue {
 public:
  // Indexes the descriptors `descriptor` selects. INVALID_ARGUMENT, naming the entry, if a model's
  // descriptors are not that kind's length (kPhaseDescriptorSize or kMagnitudeDescriptorSize).
  static absl::StatusOr<std::shared_ptr<const PlanarCatalogue>> Build(
      std::vector<PlanarCatalogueEntry> entries, DescriptorKind descriptor);
  ~PlanarCatalogue();

  const std::vector<PlanarCatalogueEntry>& entries() const { return entries_; }
  DescriptorKind descriptor() const { return descriptor_; }
  // Whether a model was learned with blobs, so that scenes are searched for blobs too.
  bool has_blobs() const { return has_blobs_; }

  struct Index;  // defined in the .cc: keeps OpenCV's flann out of this header
  const Index& index() const { return *index_; }

 private:
  PlanarCatalogue() = default;
  std::vector<PlanarCatalogueEntry> entries_;
  DescriptorKind descriptor_ = DescriptorKind::kPhase;
  bool has_blobs_ = false;
  std::unique_ptr<Index> index_;
};

struct PlanarDetection {
  int entry = -1;  // index into the catalogue's entries()
  double score = 0;  // in [0, 1]: 1 / (1 + NFA), see docs/architecture.md
  bool present = false;
  int instance = 0;
  std::array<double, 9> homography{};  // row-major, model pixels -> scene pixels
  std::array<Point2d, 4> outline{};     // model corners in the scene, clockwise from top-left
  // Distinct points among the homography's inlier correspondences: a point found again at a
  // neighbouring scale, within 2 pixels on the model and in the scene, counts once.
  int inliers = 0;
  int matches = 0;
  // The homography's inlier correspondences, model pixels and scene pixels (present detections),
  // repeats included.
  std::vector<Point2d> inlier_model;
  std::vector<Point2d> inlier_scene;
};

struct PlanarTimings {
  double features_ms = 0;
  double match_ms = 0;
  double verify_ms = 0;
};

struct PlanarRecognition {
  // Present instances (best first) then, for every entry with none, its best rejected hypothesis
  // (present = false, possibly with no homography: inliers 0).
  std::vector<PlanarDetection> detections;
  PlanarTimings timings;
  int scene_features = 0;
};

// Recognises the catalogue's objects in a gray scene. The catalogue must have been built with
// options.descriptor. CANCELLED if `stop` asks; INVALID_ARGUMENT for an empty scene or a descriptor
// mismatch.
absl::StatusOr<PlanarRecognition> RecognizePlanar(const PlanarCatalogue& catalogue,
                                                  const cv::Mat& gray, const PlanarOptions& options,
                                                  const StopRequested& stop = {});

}  // namespace vision

#endif  // RECOGNITION_VISION_PLANAR_PLANAR_RECOGNIZER_H_

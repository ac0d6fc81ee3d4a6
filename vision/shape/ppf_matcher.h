// Recognising a PpfModel in a scene cloud: Drost's voting over point pairs, symmetry-aware pose
// clustering, point-to-plane ICP, and a visibility-based verification that decides presence.
#ifndef RECOGNITION_VISION_SHAPE_PPF_MATCHER_H_
#define RECOGNITION_VISION_SHAPE_PPF_MATCHER_H_

#include <vector>

#include "absl/status/statusor.h"
#include "vision/shape/oriented_cloud.h"
#include "vision/shape/ppf_model.h"
#include "vision/stop.h"

namespace vision {

// Distances are fractions of the model diameter.
struct PpfMatchOptions {
  double scene_sampling_distance = 0.05;  // scene voxel, fraction of the model diameter
  int reference_stride = 5;  // srp: every srp-th subsampled scene point is a reference point
  // Hinterstoisser 2016: each pair also looks up the 15 neighbouring feature bins on the side its
  // value is nearest to (robust to noise, about 16x the look-ups), and a per-reference-point flag
  // lets one quantised scene feature (key, alpha bin) vote once (`vote_once`, cheap: repeated
  // features of flat regions otherwise dominate). See ppf_matcher.cc for the measurements.
  bool spread_votes = false;
  bool vote_once = false;
  int peaks_per_reference = 3;       // accumulator maxima taken per reference point
  double cluster_distance = 0.1;     // pose clusters: centre distance, fraction of the diameter
  double cluster_angle_deg = 24;     // and rotation distance (two angle bins), symmetry-aware
  int hypotheses = 16;               // best clusters refined and verified
  // Which clusters those are: the `prescored_clusters` with the most votes (at most 4096) are
  // ranked by a rough fit of their unrefined pose (the fraction of the facing model points with a
  // scene point within ddist / 2), and the best `hypotheses` of them refined (values <= hypotheses:
  // the most voted). Votes alone ranked the true pose of a happy Buddha in a bin 28th to 89th,
  // behind poses fitted to the walls and the other objects (its misses on the test seeds, where
  // this was diagnosed; the value was chosen on the tuning seeds). There, 64 / 128 / 256:
  // recognition 97.2 % (votes) -> 98.6 / 99.1 / 98.6 %; at 128, false positives over 306
  // object-free scenes 2.6 -> 3.3 %, and 1.31x the time of the Mian chef (docs/results.md).
  int prescored_clusters = 128;
  double refine_sampling_distance = 0.02;  // voxel of the scene ICP and verification use
  int icp_iterations = 20;         // per hypothesis, over coarse-to-fine correspondence radii
  double inlier_distance = 0.02;   // a visible model point is supported within this distance
  double inlier_angle_deg = 30;    // and this normal angle
  double free_space_distance = 0.04;  // in front of the measured surface by more: a violation
  // Background planes (a table, a bin's walls: planes over `background_plane_extent` diameters
  // across holding at least `background_plane_fraction` of the scene sample, points within
  // `background_plane_distance` of the plane) are left out of voting, refinement and support, but
  // kept for the free-space check. A primitive then cannot borrow support from the table (the
  // seed's Figure 4: planar faces found in the background); on the tuning Primitives scenes it
  // halves the spurious detections on other objects (docs/results.md). At most 4 planes.
  bool remove_background_planes = true;
  double background_plane_extent = 2.0;
  double background_plane_fraction = 0.1;
  double background_plane_distance = 0.025;
  int max_instances = 8;
  // Presence: score >= decision_threshold and free_space_violation <= max_free_space_violation
  // and at least min_visible_points visible dense model points. Chosen on the synthetic "tuning"
  // scenes (seeds 1000-1029 of DISABLED_TuneDecisionThreshold in ppf_matcher_test.cc), never on
  // Mian: with the object (clutter, noise up to 1 mm) the best score was 0.79-0.90 with violations
  // <= 0.03; without it, 0.01-0.43, and at most 0.37 among those with violations <= 0.1. 0.45 sits
  // above every object-free hypothesis and leaves room for about 40 % occlusion by other objects.
  double decision_threshold = 0.45;
  double max_free_space_violation = 0.1;
  int min_visible_points = 30;
  // The outline test: a hypothesis needs score - continuation_penalty * outline_continuation >=
  // decision_threshold, where outline_continuation is the share of its outline across which the
  // scene's surface carries on within continuation_distance in depth (ShapeDetection). A primitive
  // fitted onto a face of a larger object scores well on support alone (the seed's Figure 4); the
  // surface around it gives it away. On the bench's tuning seeds 95 % of true detections carry on
  // over less than 0.05 of their outline and all over less than 0.15, spurious ones mostly over
  // more. Penalties up to 4 lose none of the tuning seeds' true detections (4.5 loses one) but 4
  // loses the lone cuboid of the outline unit test (score 0.71, continuation 0.06); 3 keeps every
  // true detection of both, with a margin (docs/results.md).
  double continuation_distance = 0.05;
  double continuation_penalty = 3;
  // Free space counts against the score too: score - continuation_penalty * outline_continuation
  // - free_space_penalty * free_space_violation >= decision_threshold (and the violation at most
  // max_free_space_violation). A real object never occupies space the sensor saw through: on the
  // bench's tuning seeds every true detection (293, the real sets included) has a violation of 0,
  // while the 52 spurious ones that pass the hard limit (a primitive fitted onto another: a
  // second instance, or one in a scene without it) have up to 0.099. Penalties 5, 10 and 20 keep
  // every true detection and 6, 3 and 2 of the spurious ones; 10 (docs/results.md).
  double free_space_penalty = 10;
  // And occlusion from close by: the margin also subtracts close_occlusion_penalty *
  // close_occlusion, the fraction of the visible model points hidden by a measured surface less
  // than close_occlusion_distance in front of them. A primitive fitted inside a larger object is
  // hidden by that object's own surface hugging it; a real occluder stands off. On the bench's
  // tuning seeds (306 object-free scenes among them) the 302 true detections have a close
  // occlusion of at most 0.19 (the occluded Mian chefs 0.008-0.014), the 18 spurious ones
  // 0.04-0.19; penalties 0.5 / 1 / 1.5 / 2 lose 0 / 0 / 1 / 3 true detections and keep 9 / 3 /
  // 1 / 1 spurious ones (docs/results.md).
  double close_occlusion_distance = 0.1;
  double close_occlusion_penalty = 1;
  int threads = 1;  // reference points split over this many threads; 0 = hardware threads
};

struct ShapeDetection {
  RigidPose pose;       // camera from object: p_camera = R * p_object + t
  double score = 0;     // in [0,1]: fraction of the model surface visible from the sensor that the
                        // scene supports
  bool present = false;
  // score - continuation_penalty * outline_continuation - free_space_penalty *
  // free_space_violation - close_occlusion_penalty * close_occlusion - decision_threshold: by how
  // much the presence test is passed (>= 0) or failed. A present detection also meets the hard
  // limits (free space, visible points).
  double margin = 0;
  int instance = 0;     // 0-based among present ones
  double votes = 0;     // the pose cluster's accumulated votes
  // Fraction of visible model points in front of the measured surface (by more than
  // free_space_distance) in their cell and in every cell around it: space the sensor saw through.
  double free_space_violation = 0;
  // Fraction of the cells just outside the posed model's silhouette (seen from the sensor) where
  // the scene's surface, background planes left out, lies at the model's depth: a real object's
  // outline is a depth edge, a fit onto part of a larger surface is not.
  double outline_continuation = 0;
  // Fraction of visible model points behind a measured surface by less than
  // close_occlusion_distance: hidden by a surface hugging the model.
  double close_occlusion = 0;
  int visible_points = 0;
  int supported_points = 0;
  std::vector<Eigen::Vector3f> support;  // the scene points (refinement sample) that support it
};

struct ShapeTimings {
  double prepare_ms = 0, vote_ms = 0, refine_ms = 0, verify_ms = 0;
};

struct ShapeRecognition {
  // Present instances (best score first, at most max_instances, no duplicates), or if none, the
  // best rejected hypothesis with present = false (none at all when no hypothesis exists).
  std::vector<ShapeDetection> detections;
  ShapeTimings timings;
  int scene_points = 0;  // after subsampling
  int reference_points = 0;
};

// `scene` is in the camera frame (sensor at the origin looking along +z for the visibility and
// free-space checks); normals estimated (oriented toward the origin) when it has none; given
// normals are re-normalised and points with a zero normal dropped.
// INVALID_ARGUMENT for an empty scene, non-finite points or normals, a normals count != points
// count, an empty model or options out of range; CANCELLED when stop asks (polled in every long
// loop, at least every few ms).
absl::StatusOr<ShapeRecognition> RecognizeShape(const PpfModel& model, const OrientedCloud& scene,
                                                const PpfMatchOptions& options = {},
                                                const StopRequested& stop = {});

// One detection of one model, for decisions across models in a scene.
struct ModelDetection {
  const PpfModel* model = nullptr;
  ShapeDetection* detection = nullptr;
};

// Several models searched in one scene can each fit the same surface: a small, smooth model lies
// well on part of a big one. Walking present detections best score first, one whose support lies
// for more than `max_shared` within 2 % of a better detection's diameter of that detection's posed
// surface is explained already and becomes absent (present = false). Instances of one model are
// left alone (RecognizeShape already separates them).
void SuppressExplained(const std::vector<ModelDetection>& detections, double max_shared = 0.5);

}  // namespace vision

#endif  // RECOGNITION_VISION_SHAPE_PPF_MATCHER_H_

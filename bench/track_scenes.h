// Synthetic tracking sequences with exact ground truth: a convex box with quad faces (by default
// the teabox of ../shared/data/tracking) moved in front of a static camera and a textured backdrop.
// Each face carries its own seeded texture (blobs and text-like strokes), warped onto the image by
// the face's homography, back faces culled (the model is convex, so no other sorting is needed),
// shaded by a fixed light, supersampled so edges are anti-aliased where the pose puts them. Each
// condition stresses one thing an edge tracker meets: fast motion, motion blur, illumination
// change, partial and full occlusion; sensor noise is added to all of them.
#ifndef RECOGNITION_BENCH_TRACK_SCENES_H_
#define RECOGNITION_BENCH_TRACK_SCENES_H_

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "vision/geometry/pinhole_camera.h"
#include "vision/geometry/se3.h"
#include "vision/tracking/cad_model.h"

namespace bench {

enum class TrackCondition {
  kSmooth,            // slow orbit: about 0.8 deg and 1-2 mm a frame
  kFastMotion,        // 3-5 deg and 1-2 cm a frame on average
  kMotionBlur,        // medium motion (about 2 deg, 7 mm a frame) seen through an open shutter
  kIllumination,      // the smooth orbit under a gain and offset ramp (auto-exposure drift)
  kPartialOcclusion,  // the smooth orbit behind a moving bar covering about 30 % of the box
  kFullOcclusion,     // the smooth orbit; a panel hides the whole box for 10 frames mid-way
};

inline constexpr TrackCondition kAllTrackConditions[] = {
    TrackCondition::kSmooth,           TrackCondition::kFastMotion,
    TrackCondition::kMotionBlur,       TrackCondition::kIllumination,
    TrackCondition::kPartialOcclusion, TrackCondition::kFullOcclusion};

// "smooth", "fast_motion", "motion_blur", "illumination", "partial_occlusion", "full_occlusion".
std::string_view TrackConditionName(TrackCondition condition);

// The teabox of ../shared/data/tracking/teabox_blender/model/teabox.cao: 0.165 x 0.068 x 0.08 m,
// spanning [0, 0.165] x [0, 0.068] x [-0.08, 0], the .cao's 8 vertices and 6 faces in its order
// (normals outward by the right-hand rule). Face 0 is the y = 0 side, 0.165 x 0.08 m.
vision::CadModel TeaboxModel();

struct TrackSceneOptions {
  TrackCondition condition = TrackCondition::kSmooth;
  uint64_t seed = 1;  // textures, backdrop, trajectory directions, occluder and noise
  int frames = 80;
  int width = 640, height = 480;
  double fx = 700, fy = 700, cx = 320, cy = 240;  // no distortion
  // Convex, every face a planar convex quad with its normal outward (right-hand rule).
  vision::CadModel model = TeaboxModel();
  // The face returned as face_image; frame 0 shows it about 35 deg from frontal, with the two
  // faces beside its long and its short edge (teabox: top and side) also in view.
  int front_face = 0;
  double texture_px_per_m = 2000;  // face texture resolution (teabox face 0: 330 x 160)
  double distance = 0.45;          // camera to the model's centre at frame 0, metres
  double noise_sigma = 2;          // Gaussian sensor noise, gray levels, on every frame
  int supersample = 3;             // per axis, for the box and occluder edges
  bool keep_color = false;         // also return BGR frames (OpenCV's OLS/GOS trackers need hue)
  // false: the very same frames without the box (backdrop, occluders, lighting and noise as with
  // it), for false-positive runs and to check what the box covers.
  bool render_object = true;
  // kIllumination: gain and offset ramp linearly from the first frame to the last; every pixel
  // becomes gain * value + offset, saturated to [0, 255].
  double gain_start = 0.5, gain_end = 1.6;
  double offset_start = -10, offset_end = 10;
  // kMotionBlur: the fraction of the frame interval the shutter is open. The blur is a line
  // kernel along the image motion of the model's centre during that time, centred on the pose.
  double exposure = 0.6;
};

struct TrackSequence {
  std::string name;  // "<condition>_seed<seed>"
  TrackCondition condition = TrackCondition::kSmooth;
  std::vector<cv::Mat> frames;        // CV_8UC1, width x height
  std::vector<cv::Mat> color_frames;  // CV_8UC3 BGR, only with keep_color
  // Camera from object at each frame (mid-exposure), exact.
  std::vector<vision::SE3> gt_poses;
  // Fraction of the box's projected area not hidden by an occluder (1 without occluders), and
  // whether any of it is seen (false only behind the full occluder).
  std::vector<double> visible_fraction;
  std::vector<bool> object_visible;
  vision::PinholeCamera camera;
  vision::CadModel model;
  // The front face's texture as printed, frontal and rectified (CV_8UC1; BGR in face_image_color
  // with keep_color), and the CAD points of its corners: face_corners[0..3] sit at the image's
  // corners (-0.5, -0.5), (w - 0.5, -0.5), (w - 0.5, h - 0.5), (-0.5, h - 0.5), i.e. the outer
  // edges of its corner pixels. Seen from outside the box the image reads unmirrored.
  cv::Mat face_image;
  cv::Mat face_image_color;
  std::array<Eigen::Vector3d, 4> face_corners;
};

// Renders options.frames frames. Deterministic: the same options give the same pixels.
// INVALID_ARGUMENT for a model that is not convex with planar convex quad faces and outward
// normals, a front_face out of range, frames outside [1, 10000], an image side outside
// [16, 8192], a non-positive focal length or distance, a texture resolution outside
// [100, 20000] px/m, supersampling outside [1, 8], a negative noise, exposure outside [0, 1];
// FAILED_PRECONDITION if the trajectory brings a vertex within 5 cm of the camera plane (a model
// too large for `distance`).
absl::StatusOr<TrackSequence> RenderTrackSequence(const TrackSceneOptions& options);

}  // namespace bench

#endif  // RECOGNITION_BENCH_TRACK_SCENES_H_

// Synthetic data for Denzler et al.'s views models (recog-bench em): random objects made of 3D
// point features, cameras on a sphere around them with exact poses, and 8-bit renders in which each
// feature (and each background point) is a small Gaussian-windowed saddle, the corner type
// cornerSubPix localises exactly, on a smooth textured backdrop with sensor noise.
#ifndef RECOGNITION_BENCH_VIEWS_SCENES_H_
#define RECOGNITION_BENCH_VIEWS_SCENES_H_

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core/mat.hpp>
#include <vector>

#include "vision/geometry/pinhole_camera.h"
#include "vision/geometry/se3.h"

namespace bench {

struct ViewsObject {
  std::vector<Eigen::Vector3d> points;  // object frame, metres, centred on their mean
  double size = 0;                      // largest distance between two points
};

// `features` points uniform in a cube of side `side_m`, at least side_m / 10 apart, centred.
ViewsObject RandomViewsObject(int features, double side_m, uint64_t seed);

struct ViewsSceneOptions {
  int width = 640, height = 480;
  double focal_px = 500;         // fx = fy; principal point at the image centre; no distortion
  double distance_m = 0.6;       // camera to the object's centre
  double distance_jitter = 0.1;  // uniform +-, as a fraction of distance_m
  double off_centre_px = 60;     // the centre's image position, uniform +- from the image centre
  double pixel_noise_px = 1;     // Gaussian sigma added to every rendered position
  double background_fraction = 0.5;   // of all points in a view with the object
  int absent_background_points = 24;  // points of a view without the object
  bool render = true;
  double mark_contrast = 70;  // gray levels of the saddle marks
  double image_noise = 2;     // Gaussian sigma, gray levels
};

vision::PinholeCamera ViewsCamera(const ViewsSceneOptions& options);

struct ViewsScene {
  vision::SE3 camera_from_object;
  // Where each object feature was drawn (projection plus pixel noise), in the object's order; and
  // the background points. `points` holds those inside the image, shuffled: the detector-free
  // path.
  std::vector<Eigen::Vector2d> feature_points;
  std::vector<Eigen::Vector2d> background_points;
  std::vector<Eigen::Vector2d> points;
  cv::Mat image;  // CV_8UC1, empty unless options.render
};

// `count` views of `object` (nullptr: background only) from directions uniform on the sphere, each
// with a random roll about the optical axis. Seeded: the same arguments give the same scenes.
std::vector<ViewsScene> RenderViews(const ViewsObject* object, int count,
                                    const ViewsSceneOptions& options, uint64_t seed);

}  // namespace bench

#endif  // RECOGNITION_BENCH_VIEWS_SCENES_H_

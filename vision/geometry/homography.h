// Robust homography estimation for planar recognition, and the geometric tests around it.
#ifndef RECOGNITION_VISION_GEOMETRY_HOMOGRAPHY_H_
#define RECOGNITION_VISION_GEOMETRY_HOMOGRAPHY_H_

#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "vision/planar/planar_model.h"

namespace vision {

// Row-major 3x3.
using Homography = std::array<double, 9>;

enum class HomographyMethod {
  kLmeds,   // least median of squares (the paper); breaks below 50 % inliers
  kRansac,  // MSAC scoring of area-ratio-checked samples, then least-squares refinement
  kMagsac,  // OpenCV's USAC_MAGSAC, then the same refinement
};

struct HomographyOptions {
  HomographyMethod method = HomographyMethod::kRansac;
  double inlier_threshold_px = 4;  // scene pixels
  int max_iterations = 2000;
  double confidence = 0.999;
  // A sample is rejected when an area ratio changes by more than this factor between model and scene
  // (Kim and Kweon III-D; affine maps preserve area ratios, mild perspective nearly does).
  double area_ratio_tolerance = 2.0;
  uint32_t seed = 0x5eed;
  // The correspondences come best first: samples are drawn from a prefix that grows from 4 to all
  // of them over max_iterations (PROSAC, Chum and Matas 2005), so that the likeliest matches are
  // tried first; without an order, uniformly from all (LMedS and MSAC only).
  bool ordered = false;
};

struct HomographyFit {
  Homography h{};
  std::vector<uint8_t> inlier_mask;  // one per correspondence
  int inliers = 0;
};

// Fits model -> scene. NOT_FOUND when fewer than 4 correspondences or no non-degenerate sample.
absl::StatusOr<HomographyFit> EstimateHomography(std::span<const Point2d> model,
                                                 std::span<const Point2d> scene,
                                                 const HomographyOptions& options);

// Refits `h` on the correspondences within `inlier_threshold_px` of it (direct linear transform),
// until that set stops growing (at most 3 rounds), then minimises a robust (Cauchy) transfer
// error on that set (Levenberg-Marquardt); a refit that would lose inliers is not taken. `model`
// and `scene` have equal sizes; `weights`, one per correspondence or empty for all 1, scale each
// correspondence's equations and residuals (the inverse of its expected error).
HomographyFit RefineHomography(std::span<const Point2d> model, std::span<const Point2d> scene,
                               const Homography& h, double inlier_threshold_px,
                               std::span<const double> weights = {});

// The homography taking each of the 4 points `from` exactly onto `to` (no three collinear),
// normalised to h33 = 1; double precision throughout (cv::getPerspectiveTransform rounds to float).
Eigen::Matrix3d FourPointHomography(const std::array<Eigen::Vector2d, 4>& from,
                                    const std::array<Eigen::Vector2d, 4>& to);

// Maps a point; returns false if it lands at or behind the line at infinity (w <= 0).
bool Apply(const Homography& h, const Point2d& p, Point2d* out);

// Local scale of `h` at `p`: the square root of its Jacobian's determinant there (output pixels
// per input pixel). `p` must map in front (Apply true).
double LocalScale(const Homography& h, const Point2d& p);

// Whether four correspondences can come from one orientation-preserving map: every triangle of the
// four keeps its orientation, and the ratio of areas A(p1 p2 p4) / A(p1 p2 p3) changes by at most
// `tolerance` times.
bool AreaRatioConsistent(const std::array<Point2d, 4>& model, const std::array<Point2d, 4>& scene,
                         double tolerance);

// A projected model outline a real view of a plane can give: all corners in front of the camera, a
// convex quadrilateral with the model's orientation (not flipped), sides at least `min_side_px`, and
// an aspect change of at most `max_anisotropy`.
bool PlausibleOutline(const Homography& h, int model_width, int model_height, double min_side_px,
                      double max_anisotropy);

}  // namespace vision

#endif  // RECOGNITION_VISION_GEOMETRY_HOMOGRAPHY_H_

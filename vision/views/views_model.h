// The statistical 3D object model of Denzler et al. (IROS 1994, section 3): a Gaussian mixture of
// 3D point features in the object frame plus a background class, learned from posed 2D views by EM
// (em_learning.h) and matched against a new image's points (views_matcher.h).
#ifndef RECOGNITION_VISION_VIEWS_VIEWS_MODEL_H_
#define RECOGNITION_VISION_VIEWS_VIEWS_MODEL_H_

#include <Eigen/Core>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace vision {

// The store's `method` for models encoded by EncodeViewsModel.
inline constexpr std::string_view kViewsModelMethod = "views-gmm/1";

// One model feature C_i: a normally distributed 3D point.
struct ViewsFeature {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();            // object frame, metres
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // symmetric positive definite, m^2
  double weight = 0;  // p(C_i): the share of observed points this feature generates
};

struct ViewsModel {
  std::vector<ViewsFeature> features;
  // p(C_0): the share of observed points that are background, uniform over the image. The feature
  // weights and this sum to 1.
  double background_weight = 0;
  double pixel_sigma = 1;  // isotropic detector noise, pixels (the sigma^2 I of every projection)
  double size = 0;         // largest distance between two feature means, metres
  // Range of camera-to-object distances (metres, to the feature centroid) over the training views:
  // the matcher's depth search around it (views_matcher.h).
  double min_depth = 0;
  double max_depth = 0;
  int training_views = 0;
};

// Versioned little-endian binary encoding, documented in docs/model-formats.md.
std::string EncodeViewsModel(const ViewsModel& model);

// INVALID_ARGUMENT (never a crash) if `bytes` is not a complete, consistent encoding of a supported
// version: bad magic or version, counts beyond the bytes present, non-finite values, a covariance
// that is not symmetric positive definite, weights outside [0, 1] or not summing to 1, sigma, size
// or depths not > 0, min_depth > max_depth, trailing bytes.
absl::StatusOr<ViewsModel> DecodeViewsModel(std::string_view bytes);

}  // namespace vision

#endif  // RECOGNITION_VISION_VIEWS_VIEWS_MODEL_H_

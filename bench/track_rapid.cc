#include "bench/track_rapid.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/rapid.hpp>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace bench {

std::string_view RapidKindName(RapidKind kind) {
  switch (kind) {
    case RapidKind::kRapid:
      return "rapid";
    case RapidKind::kOls:
      return "ols";
    case RapidKind::kGos:
      return "gos";
  }
  return "unknown";
}

absl::StatusOr<RapidTracker> RapidTracker::Create(const vision::CadModel& model,
                                                  const vision::PinholeCamera& camera,
                                                  RapidKind kind, const RapidOptions& options) {
  if (options.num_lines < 3 || options.search_radius_px < 1 || options.max_iterations < 1 ||
      !(options.epsilon_px >= 0)) {
    return absl::InvalidArgumentError("rapid: options out of range");
  }
  std::vector<cv::Vec3f> vertices;
  for (const Eigen::Vector3d& p : model.points) {
    vertices.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()),
                          static_cast<float>(p.z()));
  }
  // A fan keeps each face's winding (outward by the right-hand rule, as in rapid's own test
  // cube), which rapid's back-face culling of the wireframe relies on.
  std::vector<cv::Vec3i> triangles;
  const int count = static_cast<int>(model.points.size());
  for (const std::vector<int>& face : model.faces) {
    for (int i : face) {
      if (i < 0 || i >= count) return absl::InvalidArgumentError("rapid: face index out of range");
    }
    for (size_t i = 2; i < face.size(); ++i) triangles.emplace_back(face[0], face[i - 1], face[i]);
  }
  if (triangles.empty()) return absl::InvalidArgumentError("rapid: the model has no faces");

  RapidTracker tracker;
  tracker.kind_ = kind;
  tracker.options_ = options;
  tracker.width_ = camera.width();
  tracker.height_ = camera.height();
  tracker.points_ = model.points;
  tracker.vertices_ = cv::Mat(vertices, /*copyData=*/true);
  tracker.triangles_ = cv::Mat(triangles, /*copyData=*/true);
  tracker.k_ = cv::Matx33d(camera.fx(), 0, camera.cx(), 0, camera.fy(), camera.cy(), 0, 0, 1);
  if (camera.HasDistortion()) {
    const std::array<double, 5>& d = camera.distortion();
    const cv::Mat coefficients = (cv::Mat_<double>(1, 5) << d[0], d[1], d[2], d[3], d[4]);
    cv::initUndistortRectifyMap(tracker.k_, coefficients, cv::noArray(), tracker.k_,
                                cv::Size(camera.width(), camera.height()), CV_32FC1,
                                tracker.undistort_x_, tracker.undistort_y_);
  }
  try {
    switch (kind) {
      case RapidKind::kRapid:
        tracker.tracker_ = cv::rapid::Rapid::create(tracker.vertices_, tracker.triangles_);
        break;
      case RapidKind::kOls:
        tracker.tracker_ = cv::rapid::OLSTracker::create(tracker.vertices_, tracker.triangles_);
        break;
      case RapidKind::kGos:
        tracker.tracker_ = cv::rapid::GOSTracker::create(tracker.vertices_, tracker.triangles_);
        break;
    }
  } catch (const cv::Exception& e) {
    return absl::InternalError(absl::StrCat("rapid: ", e.what()));
  }
  return tracker;
}

absl::StatusOr<vision::SE3> RapidTracker::Track(const cv::Mat& frame, const vision::SE3& previous) {
  if (frame.cols != width_ || frame.rows != height_) {
    return absl::InvalidArgumentError(absl::StrCat("rapid: frame is ", frame.cols, "x", frame.rows,
                                                   ", camera ", width_, "x", height_));
  }
  const bool color = frame.type() == CV_8UC3;
  if (!color && (frame.type() != CV_8UC1 || kind_ != RapidKind::kRapid)) {
    return absl::InvalidArgumentError(
        absl::StrCat("rapid: ", std::string(RapidKindName(kind_)), " needs ",
                     kind_ == RapidKind::kRapid ? "CV_8UC1 or CV_8UC3" : "CV_8UC3 (BGR)"));
  }
  // rapid projects without checking depth; a model behind the camera would give it garbage.
  for (const Eigen::Vector3d& p : points_) {
    if ((previous * p).z() <= 0) {
      return absl::FailedPreconditionError("rapid: the model is not in front of the camera");
    }
  }
  cv::Mat image = frame;
  if (!undistort_x_.empty()) cv::remap(frame, image, undistort_x_, undistort_y_, cv::INTER_LINEAR);

  const Eigen::Vector3d phi = vision::LogSO3(previous.rotation());
  cv::Mat rvec = (cv::Mat_<double>(3, 1) << phi.x(), phi.y(), phi.z());
  cv::Mat tvec = (cv::Mat_<double>(3, 1) << previous.translation().x(), previous.translation().y(),
                  previous.translation().z());
  const cv::TermCriteria termination(cv::TermCriteria::MAX_ITER | cv::TermCriteria::EPS,
                                     options_.max_iterations, options_.epsilon_px);
  try {
    last_match_ratio_ = tracker_->compute(image, options_.num_lines, options_.search_radius_px, k_,
                                          rvec, tvec, termination);
  } catch (const cv::Exception& e) {
    last_match_ratio_ = 0;
    return absl::InternalError(absl::StrCat("rapid: ", e.what()));
  }
  const Eigen::Vector3d r(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2));
  const Eigen::Vector3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  if (!r.allFinite() || !t.allFinite()) {
    last_match_ratio_ = 0;
    return absl::InternalError("rapid: non-finite pose");
  }
  const vision::SE3 pose(vision::ExpSO3(r), t);
  for (const Eigen::Vector3d& p : points_) {
    if ((pose * p).z() <= 0) {
      last_match_ratio_ = 0;
      return absl::InternalError("rapid: the pose found puts the model behind the camera");
    }
  }
  return pose;
}

void RapidTracker::Reset() { tracker_->clearState(); }

}  // namespace bench

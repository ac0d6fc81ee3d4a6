#include "vision/calibration/calibration_target.h"

#include <cmath>
#include <vector>

#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace vision {
namespace {

constexpr int kMaxInnerCorners = 64;
constexpr int kAprilTag36h11Codes = 587;

struct Correspondences {
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> image;
};

absl::StatusOr<Correspondences> FindChessboard(const cv::Mat& gray, const ChessboardTarget& board) {
  const cv::Size size(board.inner_columns, board.inner_rows);
  std::vector<cv::Point2f> corners;
  if (!cv::findChessboardCorners(gray, size, corners,
                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
    return absl::NotFoundError(absl::StrCat("no ", board.inner_columns, "x", board.inner_rows,
                                            " chessboard (inner corners) in the image"));
  }
  // The refinement window ViSP's and OpenCV's calibration samples use.
  cv::cornerSubPix(gray, corners, cv::Size(11, 11), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 30, 0.001));
  Correspondences c;
  for (int r = 0; r < board.inner_rows; ++r) {
    for (int col = 0; col < board.inner_columns; ++col) {
      c.object.emplace_back(col * board.square_m, r * board.square_m, 0.0);
      c.image.emplace_back(corners[r * board.inner_columns + col]);
    }
  }
  return c;
}

absl::StatusOr<Correspondences> FindAprilTag(const cv::Mat& gray, const AprilTagTarget& tag) {
  const cv::Ptr<cv::aruco::Dictionary> dictionary =
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11);
  cv::Ptr<cv::aruco::DetectorParameters> parameters = cv::aruco::DetectorParameters::create();
  parameters->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(gray, dictionary, corners, ids, parameters);
  int found = -1;
  for (size_t i = 0; i < ids.size(); ++i) {
    if (tag.id >= 0 && ids[i] != tag.id) continue;
    if (found >= 0) {
      return absl::NotFoundError(
          "several AprilTag 36h11 tags in view; name the target's id to choose one");
    }
    found = static_cast<int>(i);
  }
  if (found < 0) {
    return absl::NotFoundError(tag.id >= 0
                                   ? absl::StrCat("no AprilTag 36h11 tag with id ", tag.id, " in view")
                                   : std::string("no AprilTag 36h11 tag in view"));
  }
  // aruco gives the corners clockwise from the top-left as the tag is printed.
  const double h = tag.size_m / 2;
  Correspondences c;
  c.object = {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}, {-h, h, 0}};
  for (const cv::Point2f& p : corners[found]) c.image.emplace_back(p);
  return c;
}

}  // namespace

absl::Status CheckCalibrationTarget(const CalibrationTarget& target) {
  if (const auto* board = std::get_if<ChessboardTarget>(&target)) {
    if (board->inner_columns < 2 || board->inner_rows < 2 ||
        board->inner_columns > kMaxInnerCorners || board->inner_rows > kMaxInnerCorners) {
      return absl::InvalidArgumentError(absl::StrCat(
          "chessboard: 2 to ", kMaxInnerCorners, " inner corners each way, got ",
          board->inner_columns, "x", board->inner_rows));
    }
    if (board->inner_columns == board->inner_rows) {
      return absl::InvalidArgumentError(absl::StrCat(
          "chessboard: a square board (", board->inner_columns, "x", board->inner_rows,
          " inner corners) looks the same turned by 90 deg; use one with unequal sides"));
    }
    if (!std::isfinite(board->square_m) || board->square_m <= 0 || board->square_m > 1) {
      return absl::InvalidArgumentError(
          absl::StrCat("chessboard: square side in (0, 1] m, got ", board->square_m));
    }
    return absl::OkStatus();
  }
  const AprilTagTarget& tag = std::get<AprilTagTarget>(target);
  if (!std::isfinite(tag.size_m) || tag.size_m <= 0 || tag.size_m > 1) {
    return absl::InvalidArgumentError(
        absl::StrCat("AprilTag: size in (0, 1] m, got ", tag.size_m));
  }
  if (tag.id < -1 || tag.id >= kAprilTag36h11Codes) {
    return absl::InvalidArgumentError(absl::StrCat(
        "AprilTag: id -1 (any) or 0 to ", kAprilTag36h11Codes - 1, " (36h11), got ", tag.id));
  }
  return absl::OkStatus();
}

absl::StatusOr<TargetObservation> FindTargetPose(const cv::Mat& gray, const PinholeCamera& camera,
                                                 const CalibrationTarget& target) {
  if (absl::Status s = CheckCalibrationTarget(target); !s.ok()) return s;
  if (gray.empty() || gray.type() != CV_8UC1) {
    return absl::InvalidArgumentError("calibration image: an 8-bit gray image is needed");
  }
  absl::StatusOr<Correspondences> found =
      std::holds_alternative<ChessboardTarget>(target)
          ? FindChessboard(gray, std::get<ChessboardTarget>(target))
          : FindAprilTag(gray, std::get<AprilTagTarget>(target));
  if (!found.ok()) return found.status();

  const cv::Matx33d k(camera.fx(), 0, camera.cx(), 0, camera.fy(), camera.cy(), 0, 0, 1);
  const std::vector<double> distortion(camera.distortion().begin(), camera.distortion().end());
  cv::Mat rvec, tvec;
  // IPPE gives the planar target's pose in closed form; Levenberg-Marquardt then refines it.
  if (!cv::solvePnP(found->object, found->image, k, distortion, rvec, tvec, false,
                    cv::SOLVEPNP_IPPE)) {
    return absl::NotFoundError("the target's corners give no pose");
  }
  cv::solvePnPRefineLM(found->object, found->image, k, distortion, rvec, tvec);
  std::vector<cv::Point2d> projected;
  cv::projectPoints(found->object, rvec, tvec, k, distortion, projected);
  double squared = 0;
  for (size_t i = 0; i < projected.size(); ++i) {
    const cv::Point2d d = projected[i] - found->image[i];
    squared += d.dot(d);
  }
  cv::Matx33d r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d rotation;
  for (int i = 0; i < 9; ++i) rotation(i / 3, i % 3) = r(i / 3, i % 3);
  TargetObservation observation;
  observation.camera_from_target =
      SE3(NearestRotation(rotation),
          Eigen::Vector3d(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2)));
  observation.points = static_cast<int>(projected.size());
  observation.rms_px = std::sqrt(squared / static_cast<double>(projected.size()));
  return observation;
}

}  // namespace vision

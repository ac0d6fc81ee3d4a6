#include "bench/handeye_dataset.h"

#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "vision/calibration/station_files.h"
#include "vision/io/camera_file.h"

namespace bench {
namespace {

absl::StatusOr<std::string> ReadText(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ", path.string()));
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

vision::SE3 PoseOf(const double* r, const double* t) {
  Eigen::Matrix3d rotation;
  for (int i = 0; i < 9; ++i) rotation(i / 3, i % 3) = r[i];
  return vision::SE3(vision::NearestRotation(rotation), Eigen::Vector3d(t[0], t[1], t[2]));
}

vision::SE3 RandomMotion(std::mt19937& rng, double angle_rad, double translation_m) {
  std::normal_distribution<double> normal(0.0, 1.0);
  const Eigen::Vector3d axis(normal(rng), normal(rng), normal(rng));
  const Eigen::Vector3d t(normal(rng), normal(rng), normal(rng));
  return vision::SE3(vision::ExpSO3(angle_rad * axis.normalized()), translation_m * t);
}

}  // namespace

absl::StatusOr<HandEyeSet> LoadSyntheticGroundTruth(const std::filesystem::path& poses_txt) {
  absl::StatusOr<std::string> text = ReadText(poses_txt);
  if (!text.ok()) return text.status();
  HandEyeSet set;
  bool has_truth = false;
  std::istringstream lines(*text);
  for (std::string line; std::getline(lines, line);) {
    std::istringstream in(line);
    std::vector<double> values;
    if (line.rfind("# GT", 0) == 0) {
      in.ignore(4);
      for (double v; in >> v;) values.push_back(v);
      if (values.size() != 16) return absl::InvalidArgumentError("poses.txt: GT needs 16 values");
      set.truth = PoseOf(std::vector<double>{values[0], values[1], values[2], values[4], values[5],
                                             values[6], values[8], values[9], values[10]}
                             .data(),
                         std::vector<double>{values[3], values[7], values[11]}.data());
      has_truth = true;
      continue;
    }
    if (line.empty() || line[0] == '#') continue;
    for (double v; in >> v;) values.push_back(v);
    if (values.size() != 25) {
      return absl::InvalidArgumentError(absl::StrCat("poses.txt: 25 values a line, got ",
                                                     values.size(), " in: ", line));
    }
    set.stations.push_back({PoseOf(&values[1], &values[10]), PoseOf(&values[13], &values[22])});
  }
  if (!has_truth) return absl::InvalidArgumentError("poses.txt: no # GT line");
  return set;
}

absl::StatusOr<HandEyeSet> LoadRobotSet(const std::filesystem::path& dir,
                                        const vision::CalibrationTarget& target, int* skipped) {
  absl::StatusOr<std::vector<vision::StationFiles>> files = vision::FindStationFiles(dir, dir);
  if (!files.ok()) return files.status();
  absl::StatusOr<std::string> camera_text = ReadText(dir / "franka_camera.xml");
  if (!camera_text.ok()) return camera_text.status();
  absl::StatusOr<vision::CameraFile> file = vision::ParseCameraFile(*camera_text);
  if (!file.ok()) return file.status();
  *skipped = 0;
  HandEyeSet set;
  for (const vision::StationFiles& station : *files) {
    absl::StatusOr<std::string> pose_text = ReadText(station.pose);
    if (!pose_text.ok()) return pose_text.status();
    absl::StatusOr<vision::SE3> robot = vision::ParsePoseVectorFile(*pose_text);
    if (!robot.ok()) return robot.status();
    const cv::Mat gray = cv::imread(station.image.string(), cv::IMREAD_GRAYSCALE);
    if (gray.empty()) return absl::NotFoundError(absl::StrCat("cannot read ", station.image.string()));
    absl::StatusOr<vision::PinholeCamera> camera = vision::PinholeCamera::Create(
        file->fx, file->fy, file->cx, file->cy, file->distortion, gray.cols, gray.rows);
    if (!camera.ok()) return camera.status();
    absl::StatusOr<vision::TargetObservation> seen = vision::FindTargetPose(gray, *camera, target);
    if (!seen.ok()) {
      ++*skipped;
      continue;
    }
    set.stations.push_back({*robot, seen->camera_from_target});
  }
  return set;
}

absl::StatusOr<vision::SE3> LoadReferenceTransform(const std::filesystem::path& file) {
  absl::StatusOr<std::string> text = ReadText(file);
  if (!text.ok()) return text.status();
  std::vector<double> values;
  std::istringstream lines(*text);
  for (std::string line; std::getline(lines, line) && values.size() < 16;) {
    if (line.empty() || line[0] == '#') continue;
    std::istringstream in(line);
    for (double v; in >> v;) values.push_back(v);
  }
  if (values.size() != 16) {
    return absl::InvalidArgumentError(absl::StrCat(file.string(), ": a 4x4 matrix is expected"));
  }
  const double r[9] = {values[0], values[1], values[2], values[4], values[5],
                       values[6], values[8], values[9], values[10]};
  const double t[3] = {values[3], values[7], values[11]};
  return PoseOf(r, t);
}

HandEyeSet SyntheticRig(vision::HandEyeSetup setup, int stations, unsigned seed,
                        const RigNoise& noise) {
  constexpr double kDeg = std::numbers::pi / 180;
  std::mt19937 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  HandEyeSet set;
  set.truth = RandomMotion(rng, 1.2, 0.1);
  set.target = RandomMotion(rng, 2.0, 0.5);
  const vision::SE3& target = set.target;
  for (int i = 0; i < stations; ++i) {
    const vision::SE3 robot = RandomMotion(rng, 45 * kDeg, 0.3);
    vision::SE3 seen = setup == vision::HandEyeSetup::kEyeInHand
                           ? (robot * set.truth).Inverse() * target
                           : set.truth.Inverse() * robot * target;
    vision::Vector6d xi;
    for (int k = 0; k < 3; ++k) xi(k) = noise.translation_m * normal(rng);
    for (int k = 3; k < 6; ++k) xi(k) = noise.rotation_deg * kDeg * normal(rng);
    set.stations.push_back({robot, vision::SE3::Exp(xi) * seen});
  }
  return set;
}

}  // namespace bench

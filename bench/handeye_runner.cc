#include "bench/handeye_runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <numbers>

#include <opencv2/calib3d.hpp>

#include "absl/strings/str_format.h"
#include "bench/handeye_dataset.h"
#include "bench/json_writer.h"
#include "vision/calibration/hand_eye.h"

namespace bench {
namespace {

using Clock = std::chrono::steady_clock;

// One way to solve A X = X B: stations in, X out.
using Solver = std::function<absl::StatusOr<vision::SE3>(
    const std::vector<vision::HandEyeStation>&, vision::HandEyeSetup)>;

struct Pipeline {
  std::string name;
  Solver solve;
};

Solver Ours(vision::HandEyeMethod method) {
  return [method](const std::vector<vision::HandEyeStation>& stations,
                  vision::HandEyeSetup setup) -> absl::StatusOr<vision::SE3> {
    vision::HandEyeOptions options;
    options.method = method;
    options.setup = setup;
    absl::StatusOr<vision::HandEyeResult> result = vision::CalibrateHandEye(stations, options);
    if (!result.ok()) return result.status();
    return result->transform;
  };
}

cv::Mat ToMat(const Eigen::Matrix3d& r) {
  cv::Mat m(3, 3, CV_64F);
  for (int i = 0; i < 9; ++i) m.at<double>(i / 3, i % 3) = r(i / 3, i % 3);
  return m;
}

cv::Mat ToMat(const Eigen::Vector3d& t) { return (cv::Mat_<double>(3, 1) << t.x(), t.y(), t.z()); }

// cv::calibrateHandEye as its documentation says: gripper2base and target2cam for eye-in-hand;
// for eye-to-hand, base2gripper in place of gripper2base, which gives cam2base.
Solver OpenCv(cv::HandEyeCalibrationMethod method) {
  return [method](const std::vector<vision::HandEyeStation>& stations,
                  vision::HandEyeSetup setup) -> absl::StatusOr<vision::SE3> {
    std::vector<cv::Mat> r_gripper, t_gripper, r_target, t_target;
    for (const vision::HandEyeStation& s : stations) {
      const vision::SE3 robot = setup == vision::HandEyeSetup::kEyeInHand
                                    ? s.base_from_gripper
                                    : s.base_from_gripper.Inverse();
      r_gripper.push_back(ToMat(robot.rotation()));
      t_gripper.push_back(ToMat(robot.translation()));
      r_target.push_back(ToMat(s.camera_from_target.rotation()));
      t_target.push_back(ToMat(s.camera_from_target.translation()));
    }
    cv::Mat r, t;
    try {
      cv::calibrateHandEye(r_gripper, t_gripper, r_target, t_target, r, t, method);
    } catch (const cv::Exception& e) {
      return absl::InternalError(e.what());
    }
    Eigen::Matrix3d rotation;
    for (int i = 0; i < 9; ++i) rotation(i / 3, i % 3) = r.at<double>(i / 3, i % 3);
    const Eigen::Vector3d translation(t.at<double>(0), t.at<double>(1), t.at<double>(2));
    if (!rotation.allFinite() || !translation.allFinite()) {
      return absl::InternalError("non-finite answer");
    }
    return vision::SE3(vision::NearestRotation(rotation), translation);
  };
}

std::vector<Pipeline> Pipelines() {
  return {{"ours_tsai", Ours(vision::HandEyeMethod::kTsaiLenz)},
          {"ours_park", Ours(vision::HandEyeMethod::kParkMartin)},
          {"ours_daniilidis", Ours(vision::HandEyeMethod::kDaniilidis)},
          {"opencv_tsai", OpenCv(cv::CALIB_HAND_EYE_TSAI)},
          {"opencv_park", OpenCv(cv::CALIB_HAND_EYE_PARK)},
          {"opencv_horaud", OpenCv(cv::CALIB_HAND_EYE_HORAUD)},
          {"opencv_andreff", OpenCv(cv::CALIB_HAND_EYE_ANDREFF)},
          {"opencv_daniilidis", OpenCv(cv::CALIB_HAND_EYE_DANIILIDIS)}};
}

double RotationError(const vision::SE3& a, const vision::SE3& b) {
  return vision::RotationDistanceDeg(a.rotation(), b.rotation());
}
double TranslationError(const vision::SE3& a, const vision::SE3& b) {
  return (a.translation() - b.translation()).norm();
}

// Median wall time of one call over `repeats`.
double MedianMs(const std::function<void()>& call, int repeats) {
  std::vector<double> ms;
  for (int i = 0; i < repeats; ++i) {
    const Clock::time_point start = Clock::now();
    call();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
  }
  std::nth_element(ms.begin(), ms.begin() + repeats / 2, ms.end());
  return ms[repeats / 2];
}

// Mean errors of every pipeline over seeded rigs; a pipeline's failed trials count as missing.
HandEyeCurvePoint CurvePoint(const std::vector<Pipeline>& pipelines, int stations,
                             const RigNoise& noise, int trials, unsigned seed_base) {
  HandEyeCurvePoint point;
  point.stations = stations;
  point.noise_rotation_deg = noise.rotation_deg;
  point.noise_translation_mm = noise.translation_m * 1000;
  for (const Pipeline& p : pipelines) {
    double rotation = 0, translation = 0;
    int ok = 0;
    for (int trial = 0; trial < trials; ++trial) {
      const HandEyeSet set = SyntheticRig(vision::HandEyeSetup::kEyeInHand, stations,
                                          seed_base + static_cast<unsigned>(trial), noise);
      absl::StatusOr<vision::SE3> x = p.solve(set.stations, vision::HandEyeSetup::kEyeInHand);
      if (!x.ok()) continue;
      rotation += RotationError(*x, set.truth);
      translation += TranslationError(*x, set.truth) * 1000;
      ++ok;
    }
    point.rotation_error_deg[p.name] = ok > 0 ? rotation / ok : NAN;
    point.translation_error_mm[p.name] = ok > 0 ? translation / ok : NAN;
  }
  return point;
}

}  // namespace

absl::StatusOr<HandEyeBenchResult> RunHandEyeBench(const HandEyeBenchOptions& options,
                                                   std::ostream& progress) {
  const std::vector<Pipeline> pipelines = Pipelines();
  HandEyeBenchResult result;
  const std::filesystem::path calib = options.shared_data / "calib";

  progress << "handeye: synthetic ground truth\n";
  absl::StatusOr<HandEyeSet> exact = LoadSyntheticGroundTruth(calib / "handeye_synthetic_gt/poses.txt");
  if (!exact.ok()) return exact.status();
  for (const Pipeline& p : pipelines) {
    HandEyeFigures& f = result.pipelines[p.name];
    absl::StatusOr<vision::SE3> x = p.solve(exact->stations, vision::HandEyeSetup::kEyeInHand);
    if (x.ok()) {
      f.synthetic_rotation_error_deg = RotationError(*x, exact->truth);
      f.synthetic_translation_error_m = TranslationError(*x, exact->truth);
    }
  }

  progress << "handeye: eye-in-hand (Franka, chessboard)\n";
  absl::StatusOr<HandEyeSet> real = LoadRobotSet(calib / "handeye_eye_in_hand",
                                                 vision::ChessboardTarget{9, 6, 0.0236},
                                                 &result.real_skipped);
  if (!real.ok()) return real.status();
  absl::StatusOr<vision::SE3> reference =
      LoadReferenceTransform(calib / "handeye_eye_in_hand/reference_eMc_visp_doc.txt");
  if (!reference.ok()) return reference.status();
  result.real_stations = static_cast<int>(real->stations.size());
  for (const Pipeline& p : pipelines) {
    HandEyeFigures& f = result.pipelines[p.name];
    absl::StatusOr<vision::SE3> x = p.solve(real->stations, vision::HandEyeSetup::kEyeInHand);
    if (x.ok()) {
      f.real_rotation_error_deg = RotationError(*x, *reference);
      f.real_translation_error_mm = TranslationError(*x, *reference) * 1000;
    }
  }

  progress << "handeye: eye-to-hand (Franka, AprilTag)\n";
  int skipped = 0;
  absl::StatusOr<HandEyeSet> fixed = LoadRobotSet(calib / "handeye_eye_to_hand",
                                                  vision::AprilTagTarget{0.048, -1}, &skipped);
  if (!fixed.ok()) return fixed.status();
  result.eye_to_hand_stations = static_cast<int>(fixed->stations.size());
  std::map<std::string, vision::SE3> answers;
  for (const Pipeline& p : pipelines) {
    absl::StatusOr<vision::SE3> x = p.solve(fixed->stations, vision::HandEyeSetup::kEyeToHand);
    if (x.ok()) answers[p.name] = *x;
  }
  // The medoid: the answer with the least summed distance to the others.
  double best = INFINITY;
  vision::SE3 medoid;
  for (const auto& [name, a] : answers) {
    double sum = 0;
    for (const auto& [other, b] : answers) sum += TranslationError(a, b);
    if (sum < best) best = sum, medoid = a;
  }
  for (const auto& [name, x] : answers) {
    result.pipelines[name].eye_to_hand_rotation_deg = RotationError(x, medoid);
    result.pipelines[name].eye_to_hand_translation_mm = TranslationError(x, medoid) * 1000;
  }

  progress << "handeye: time for 24 stations\n";
  const HandEyeSet timed =
      SyntheticRig(vision::HandEyeSetup::kEyeInHand, 24, 1, RigNoise{0.2, 0.001});
  for (const Pipeline& p : pipelines) {
    result.pipelines[p.name].ms = MedianMs(
        [&] { (void)p.solve(timed.stations, vision::HandEyeSetup::kEyeInHand); }, 201);
  }

  progress << "handeye: noise and station curves (" << options.noise_trials << " rigs a point)\n";
  for (const RigNoise noise : {RigNoise{0, 0}, RigNoise{0.05, 0.00025}, RigNoise{0.1, 0.0005},
                               RigNoise{0.2, 0.001}, RigNoise{0.5, 0.0025}, RigNoise{1.0, 0.005}}) {
    result.noise_curve.push_back(CurvePoint(pipelines, 12, noise, options.noise_trials, 100));
  }
  for (int stations : {3, 4, 6, 8, 12, 16, 24}) {
    result.station_curve.push_back(
        CurvePoint(pipelines, stations, RigNoise{0.2, 0.001}, options.noise_trials, 1000));
  }
  return result;
}

void PrintHandEyeTable(const HandEyeBenchResult& result, std::ostream& out) {
  out << absl::StrFormat("%-18s %14s %14s %12s %12s %12s %12s %9s\n", "pipeline", "synth R deg",
                         "synth t m", "real R deg", "real t mm", "e2h R deg", "e2h t mm", "ms/24");
  for (const auto& [name, f] : result.pipelines) {
    out << absl::StrFormat("%-18s %14.3g %14.3g %12.4f %12.3f %12.4f %12.3f %9.4f\n", name,
                           f.synthetic_rotation_error_deg, f.synthetic_translation_error_m,
                           f.real_rotation_error_deg, f.real_translation_error_mm,
                           f.eye_to_hand_rotation_deg, f.eye_to_hand_translation_mm, f.ms);
  }
  out << absl::StrFormat("real eye-in-hand: %d stations (%d skipped); eye-to-hand: %d stations\n",
                         result.real_stations, result.real_skipped, result.eye_to_hand_stations);
  auto curve = [&](const char* title, const std::vector<HandEyeCurvePoint>& points) {
    out << title << "\n";
    for (const HandEyeCurvePoint& p : points) {
      out << absl::StrFormat("  %2d stations, %.2f deg / %.2f mm:", p.stations,
                             p.noise_rotation_deg, p.noise_translation_mm);
      for (const auto& [name, r] : p.rotation_error_deg) {
        out << absl::StrFormat(" %s %.3f/%.2f", name, r, p.translation_error_mm.at(name));
      }
      out << "\n";
    }
  };
  curve("error (deg / mm) against noise, 12 stations:", result.noise_curve);
  curve("error (deg / mm) against stations, 0.2 deg / 1 mm noise:", result.station_curve);
}

std::string HandEyeJson(const HandEyeBenchResult& result, const std::string& command) {
  JsonWriter json;
  json.BeginObject().StringField("suite", "handeye").StringField("command", command);
  json.IntField("real_stations", result.real_stations)
      .IntField("real_skipped", result.real_skipped)
      .IntField("eye_to_hand_stations", result.eye_to_hand_stations);
  json.BeginObject("pipelines");
  for (const auto& [name, f] : result.pipelines) {
    json.BeginObject(name)
        .NumberField("synthetic_rotation_error_deg", f.synthetic_rotation_error_deg)
        .NumberField("synthetic_translation_error_m", f.synthetic_translation_error_m)
        .NumberField("real_rotation_error_deg", f.real_rotation_error_deg)
        .NumberField("real_translation_error_mm", f.real_translation_error_mm)
        .NumberField("eye_to_hand_rotation_deg", f.eye_to_hand_rotation_deg)
        .NumberField("eye_to_hand_translation_mm", f.eye_to_hand_translation_mm)
        .NumberField("ms", f.ms)
        .EndObject();
  }
  json.EndObject();
  auto curve = [&](const char* key, const std::vector<HandEyeCurvePoint>& points) {
    json.BeginArray(key);
    for (const HandEyeCurvePoint& p : points) {
      json.BeginObject()
          .IntField("stations", p.stations)
          .NumberField("noise_rotation_deg", p.noise_rotation_deg)
          .NumberField("noise_translation_mm", p.noise_translation_mm);
      json.BeginObject("rotation_error_deg");
      for (const auto& [name, v] : p.rotation_error_deg) json.NumberField(name, v);
      json.EndObject().BeginObject("translation_error_mm");
      for (const auto& [name, v] : p.translation_error_mm) json.NumberField(name, v);
      json.EndObject().EndObject();
    }
    json.EndArray();
  };
  curve("noise_curve", result.noise_curve);
  curve("station_curve", result.station_curve);
  json.EndObject();
  return json.str();
}

}  // namespace bench

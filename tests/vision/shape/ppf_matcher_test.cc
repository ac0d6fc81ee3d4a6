#include "vision/shape/ppf_matcher.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <random>

#include <gtest/gtest.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include "absl/status/status.h"
#include "tests/test_data.h"
#include "tests/vision/shape/ppf_synthetic.h"

namespace vision {
namespace {

using ppftest::SceneObject;

double Ms(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
      .count();
}

PpfModel Learn(const ppftest::Shape& shape, uint32_t seed) {
  absl::StatusOr<PpfModel> model = LearnPpfModel(ppftest::SampleShape(shape, 40000, seed));
  EXPECT_TRUE(model.ok()) << model.status();
  return model.ok() ? *std::move(model) : PpfModel{};
}

// Pose errors minimised over the model's symmetries: translation of the centre (fraction of the
// diameter) and rotation (degrees).
struct PoseError {
  double translation = 1e9, rotation_deg = 1e9;
};
PoseError Error(const PpfModel& model, const RigidPose& got, const RigidPose& want) {
  PoseError e;
  const Eigen::Vector3d cg = got.rotation * model.centre + got.translation;
  const Eigen::Vector3d cw = want.rotation * model.centre + want.translation;
  e.translation = (cg - cw).norm() / model.diameter;
  for (const Eigen::Matrix3d& s : model.symmetries) {
    e.rotation_deg = std::min(e.rotation_deg, ppftest::AngleDeg(got.rotation * s, want.rotation));
  }
  return e;
}

ShapeRecognition Recognize(const PpfModel& model, const OrientedCloud& scene,
                           const PpfMatchOptions& options = {}) {
  absl::StatusOr<ShapeRecognition> r = RecognizeShape(model, scene, options);
  EXPECT_TRUE(r.ok()) << r.status();
  return r.ok() ? *std::move(r) : ShapeRecognition{};
}

int PresentCount(const ShapeRecognition& r) {
  int n = 0;
  for (const ShapeDetection& d : r.detections) n += d.present ? 1 : 0;
  return n;
}

void PrintTimings(const char* what, const ShapeRecognition& r) {
  std::cerr << what << ": prepare " << r.timings.prepare_ms << " vote " << r.timings.vote_ms
            << " refine " << r.timings.refine_ms << " verify " << r.timings.verify_ms
            << " ms, scene " << r.scene_points << " refs " << r.reference_points << "\n";
}

// A scene with the asymmetric object at `pose`, clutter and a table.
OrientedCloud ObjectScene(const std::vector<RigidPose>& poses, uint32_t seed, double noise = 0,
                          int clutter = 6) {
  std::mt19937 rng(seed);
  std::vector<SceneObject> objects;
  for (const RigidPose& p : poses) objects.push_back({ppftest::AsymmetricObject(), p});
  for (SceneObject& c : ppftest::Clutter(clutter, {0, 0, 0.7}, 0.25, rng)) objects.push_back(c);
  ppftest::ScanOptions o;
  o.noise = noise;
  o.normal_noise = noise > 0 ? 0.1 : 0;
  return ppftest::Scan(objects, o, seed);
}

class SyntheticTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { model_ = new PpfModel(Learn(ppftest::AsymmetricObject(), 11)); }
  static void TearDownTestSuite() { delete model_; }
  static PpfModel* model_;
};
PpfModel* SyntheticTest::model_ = nullptr;

TEST_F(SyntheticTest, FindsTheObjectInClutter) {
  const RigidPose truth = ppftest::MakePose({1, 2, 0.5}, 2.1, {0.03, -0.02, 0.65});
  const OrientedCloud scene = ObjectScene({truth}, 21);
  const ShapeRecognition r = Recognize(*model_, scene);
  PrintTimings("clutter", r);
  ASSERT_FALSE(r.detections.empty());
  const ShapeDetection& d = r.detections[0];
  EXPECT_TRUE(d.present);
  EXPECT_EQ(PresentCount(r), 1);
  const PoseError e = Error(*model_, d.pose, truth);
  EXPECT_LT(e.translation, 0.005);
  EXPECT_LT(e.rotation_deg, 1.0);
  EXPECT_GT(d.score, 0.8);  // unoccluded, noise-free
  EXPECT_LT(d.free_space_violation, 0.05);
  EXPECT_GT(d.visible_points, 100);
  EXPECT_GT(d.votes, 0);
  const PpfMatchOptions o;
  EXPECT_NEAR(d.margin,
              d.score - o.continuation_penalty * d.outline_continuation -
                  o.free_space_penalty * d.free_space_violation -
                  o.close_occlusion_penalty * d.close_occlusion - o.decision_threshold,
              1e-12);
  EXPECT_GT(d.margin, 0);
}

TEST_F(SyntheticTest, ToleratesNoiseAndEstimatesMissingNormals) {
  const RigidPose truth = ppftest::MakePose({-1, 0.3, 1}, 0.9, {-0.04, 0.01, 0.7});
  OrientedCloud scene = ObjectScene({truth}, 22, /*noise=*/0.001);
  scene.normals.clear();
  const ShapeRecognition r = Recognize(*model_, scene);
  ASSERT_FALSE(r.detections.empty());
  EXPECT_TRUE(r.detections[0].present);
  const PoseError e = Error(*model_, r.detections[0].pose, truth);
  EXPECT_LT(e.translation, 0.02);
  EXPECT_LT(e.rotation_deg, 3.0);
}

// A sensor looking along -z (a scanner's convention) sees the same scene turned half about x: the
// object is found there too, and the pose is in that frame.
TEST_F(SyntheticTest, AnySensorDirectionFromTheOrigin) {
  const RigidPose truth = ppftest::MakePose({1, 2, 0.5}, 2.1, {0.03, -0.02, 0.65});
  OrientedCloud scene = ObjectScene({truth}, 21);
  const Eigen::Matrix3d half_turn = Eigen::Vector3d(1, -1, -1).asDiagonal();
  for (Eigen::Vector3f& p : scene.points) p = half_turn.cast<float>() * p;
  for (Eigen::Vector3f& n : scene.normals) n = half_turn.cast<float>() * n;
  const ShapeRecognition r = Recognize(*model_, scene);
  ASSERT_FALSE(r.detections.empty());
  EXPECT_TRUE(r.detections[0].present);
  EXPECT_EQ(PresentCount(r), 1);
  const RigidPose turned{half_turn * truth.rotation, half_turn * truth.translation};
  const PoseError e = Error(*model_, r.detections[0].pose, turned);
  EXPECT_LT(e.translation, 0.005);
  EXPECT_LT(e.rotation_deg, 1.0);
  EXPECT_GT(r.detections[0].score, 0.8);
}

// A model of the object's body alone fits the body of the whole object in view: the scene surface
// is the object's, so across models the body's detection is explained and goes absent. (The
// outline test, off here, may already reject the body on its own: the object carries on past it.)
TEST_F(SyntheticTest, ASurfaceExplainedByABetterObjectIsNotEvidenceForAnother) {
  const RigidPose truth = ppftest::MakePose({1, 2, 0.5}, 2.1, {0.03, -0.02, 0.65});
  const OrientedCloud scene = ObjectScene({truth}, 21, 0, /*clutter=*/0);
  const PpfModel body = Learn({ppftest::AsymmetricObject()[0]}, 12);
  PpfMatchOptions without_outline;
  without_outline.continuation_penalty = 0;
  ShapeRecognition whole = Recognize(*model_, scene);
  ShapeRecognition part = Recognize(body, scene, without_outline);
  ASSERT_EQ(PresentCount(whole), 1);
  ASSERT_GE(PresentCount(part), 1);  // on its own, the body is found in the object
  ASSERT_LT(part.detections[0].score, whole.detections[0].score);
  std::vector<ModelDetection> all;
  for (ShapeDetection& d : whole.detections) all.push_back({model_, &d});
  for (ShapeDetection& d : part.detections) all.push_back({&body, &d});
  SuppressExplained(all);
  EXPECT_EQ(PresentCount(whole), 1);
  EXPECT_EQ(PresentCount(part), 0);
}

TEST_F(SyntheticTest, FindsTwoInstances) {
  const RigidPose a = ppftest::MakePose({0, 1, 0.2}, 0.7, {-0.09, 0, 0.7});
  const RigidPose b = ppftest::MakePose({1, 0, 1}, 2.5, {0.12, 0.02, 0.75});
  const ShapeRecognition r = Recognize(*model_, ObjectScene({a, b}, 23, 0, 3));
  ASSERT_EQ(PresentCount(r), 2);
  for (const RigidPose& truth : {a, b}) {
    double best = 1e9;
    for (const ShapeDetection& d : r.detections) {
      best = std::min(best, Error(*model_, d.pose, truth).translation);
    }
    EXPECT_LT(best, 0.01);
  }
  EXPECT_EQ(r.detections[0].instance, 0);
  EXPECT_EQ(r.detections[1].instance, 1);
  EXPECT_GE(r.detections[0].score, r.detections[1].score);
  PpfMatchOptions one;
  one.max_instances = 1;
  EXPECT_EQ(PresentCount(Recognize(*model_, ObjectScene({a, b}, 23, 0, 3), one)), 1);
}

TEST_F(SyntheticTest, ObjectFreeScenesAreAbsent) {
  int false_positives = 0;
  for (uint32_t seed = 31; seed < 36; ++seed) {
    const ShapeRecognition r = Recognize(*model_, ObjectScene({}, seed, 0, 12));
    false_positives += PresentCount(r);
    // The best rejected hypothesis is still reported, with the margin by which it failed.
    if (!r.detections.empty()) {
      EXPECT_FALSE(r.detections[0].present);
      EXPECT_LT(r.detections[0].margin, 0);
    }
  }
  EXPECT_EQ(false_positives, 0);
}

TEST_F(SyntheticTest, ThreadsGiveTheSameAnswer) {
  const RigidPose truth = ppftest::MakePose({0.3, -1, 0.4}, 1.4, {0.0, 0.02, 0.68});
  const OrientedCloud scene = ObjectScene({truth}, 24);
  PpfMatchOptions two;
  two.threads = 2;
  const ShapeRecognition r1 = Recognize(*model_, scene);
  const ShapeRecognition r2 = Recognize(*model_, scene, two);
  ASSERT_EQ(r1.detections.size(), r2.detections.size());
  ASSERT_FALSE(r1.detections.empty());
  EXPECT_TRUE(r1.detections[0].pose.rotation.isApprox(r2.detections[0].pose.rotation, 1e-9));
  EXPECT_EQ(r1.detections[0].score, r2.detections[0].score);
}

TEST_F(SyntheticTest, StopCancelsAndBadInputIsInvalid) {
  const OrientedCloud scene = ObjectScene({}, 25);
  EXPECT_EQ(RecognizeShape(*model_, scene, {}, [] { return true; }).status().code(),
            absl::StatusCode::kCancelled);
  for (int threads : {1, 2}) {
    int polls = 0;
    PpfMatchOptions o;
    o.threads = threads;
    EXPECT_EQ(RecognizeShape(*model_, scene, o, [&] { return ++polls > 20; }).status().code(),
              absl::StatusCode::kCancelled);
  }
  EXPECT_EQ(RecognizeShape(*model_, OrientedCloud{}).status().code(),
            absl::StatusCode::kInvalidArgument);
  OrientedCloud nan = scene;
  nan.points[3].z() = std::nanf("");
  EXPECT_EQ(RecognizeShape(*model_, nan).status().code(), absl::StatusCode::kInvalidArgument);
  OrientedCloud mismatch = scene;
  mismatch.normals.pop_back();
  EXPECT_EQ(RecognizeShape(*model_, mismatch).status().code(),
            absl::StatusCode::kInvalidArgument);
  PpfMatchOptions bad;
  bad.reference_stride = 0;
  EXPECT_EQ(RecognizeShape(*model_, scene, bad).status().code(),
            absl::StatusCode::kInvalidArgument);
  PpfMatchOptions negative_penalty;
  negative_penalty.continuation_penalty = -1;
  EXPECT_EQ(RecognizeShape(*model_, scene, negative_penalty).status().code(),
            absl::StatusCode::kInvalidArgument);
  PpfMatchOptions negative_free_space;
  negative_free_space.free_space_penalty = -1;
  EXPECT_EQ(RecognizeShape(*model_, scene, negative_free_space).status().code(),
            absl::StatusCode::kInvalidArgument);
  PpfMatchOptions negative_close_occlusion;
  negative_close_occlusion.close_occlusion_penalty = -1;
  EXPECT_EQ(RecognizeShape(*model_, scene, negative_close_occlusion).status().code(),
            absl::StatusCode::kInvalidArgument);
  PpfMatchOptions zero_close_distance;
  zero_close_distance.close_occlusion_distance = 0;
  EXPECT_EQ(RecognizeShape(*model_, scene, zero_close_distance).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(RecognizeShape(PpfModel{}, scene).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// A cuboid fitted onto a box of its length and width but 0.4 of its height, at the place of its
// top, before a wall: the top and the upper sides are supported and the outline is a depth edge,
// but where its lower sides should be the sensor sees the wall behind them. The free-space
// penalty makes it absent; without it (penalty 0) it is reported present.
TEST(FreeSpaceTest, ACuboidFittedOntoAFlatterBoxIsAbsent) {
  const PpfModel model = Learn(ppftest::Cuboid(), 12);
  const RigidPose pose = ppftest::MakePose({1, 0.2, 0}, 0.5, {0.0, 0.0, 0.62});
  const ppftest::Shape flatter = {{ppftest::Part::kBox, {0, 0, 0.015}, {0.06, 0.04, 0.01}}};
  ppftest::ScanOptions before_a_wall;
  before_a_wall.table_point = Eigen::Vector3d(0, 0, 0.68);
  before_a_wall.table_normal = Eigen::Vector3d(0, 0, -1);
  const OrientedCloud scene = ppftest::Scan({{flatter, pose}}, before_a_wall, 27);
  PpfMatchOptions without_free_space;
  without_free_space.free_space_penalty = 0;
  const ShapeRecognition plain = Recognize(model, scene, without_free_space);
  ASSERT_FALSE(plain.detections.empty());
  EXPECT_TRUE(plain.detections[0].present) << plain.detections[0].score;
  EXPECT_GT(plain.detections[0].free_space_violation, 0.05);
  EXPECT_EQ(PresentCount(Recognize(model, scene)), 0);
}

TEST(SymmetricTest, CuboidGivesOneDetectionAndAnEquivalentPose) {
  const PpfModel model = Learn(ppftest::Cuboid(), 12);
  ASSERT_EQ(model.symmetries.size(), 4u);
  const RigidPose truth = ppftest::MakePose({1, 1, 0}, 0.8, {0.02, -0.01, 0.6});
  std::mt19937 rng(26);
  std::vector<SceneObject> objects = {{ppftest::Cuboid(), truth}};
  for (SceneObject& c : ppftest::Clutter(4, {0, 0, 0.7}, 0.25, rng)) objects.push_back(c);
  const ShapeRecognition r = Recognize(model, ppftest::Scan(objects, {}, 26));
  for (const ShapeDetection& d : r.detections) {
    const PoseError e = Error(model, d.pose, truth);
    std::cerr << "cuboid: score " << d.score << " fsv " << d.free_space_violation << " err "
              << e.translation << " " << e.rotation_deg << "\n";
  }
  // One detection at the cuboid, whichever symmetric pose; a clutter box of similar size elsewhere
  // may also pass (a primitive looks like background boxes: the seed paper's failure case).
  int at_truth = 0;
  for (const ShapeDetection& d : r.detections) {
    at_truth += d.present && Error(model, d.pose, truth).translation < 0.5;
  }
  EXPECT_EQ(at_truth, 1);
  ASSERT_TRUE(r.detections[0].present);
  const PoseError e = Error(model, r.detections[0].pose, truth);
  EXPECT_LT(e.translation, 0.01);
  EXPECT_LT(e.rotation_deg, 2.0);
}

// The seed's Figure 4: a primitive fitted onto part of a larger object. The cuboid model lies
// well on a quarter of a slab twice its length and width and as thick: its top and two sides are
// supported. But the slab's surface carries on past two sides of its outline, which no real
// cuboid's outline does, and the outline test says absent; without it (penalty 0) the fit is
// reported present. The cuboid itself, alone, is still found.
TEST(OutlineTest, APrimitiveFittedOntoALargerObjectIsAbsent) {
  const PpfModel model = Learn(ppftest::Cuboid(), 12);
  const RigidPose pose = ppftest::MakePose({1, 0.2, 0}, 0.5, {0.0, 0.0, 0.62});
  const ppftest::Shape slab = {{ppftest::Part::kBox, {0.06, 0.04, 0}, {0.12, 0.08, 0.025}}};
  const OrientedCloud scene = ppftest::Scan({{slab, pose}}, {}, 27);
  PpfMatchOptions without_outline;
  without_outline.continuation_penalty = 0;
  const ShapeRecognition plain = Recognize(model, scene, without_outline);
  ASSERT_FALSE(plain.detections.empty());
  EXPECT_TRUE(plain.detections[0].present) << plain.detections[0].score;
  const ShapeRecognition r = Recognize(model, scene);
  EXPECT_EQ(PresentCount(r), 0);
  ASSERT_FALSE(r.detections.empty());
  EXPECT_GT(r.detections[0].outline_continuation, 0.1);

  const ShapeRecognition alone =
      Recognize(model, ppftest::Scan({{ppftest::Cuboid(), pose}}, {}, 27));
  EXPECT_EQ(PresentCount(alone), 1);
  ASSERT_FALSE(alone.detections.empty());
  EXPECT_LT(alone.detections[0].outline_continuation, 0.1);
}

// Decision threshold tuning on the "tuning" seeds 1000..1029 (never the test seeds above, never
// Mian): prints the best hypothesis' score / free-space violation for scenes with the object
// (partly occluded by clutter, noise) and without. Run with --gtest_also_run_disabled_tests.
TEST_F(SyntheticTest, DISABLED_TuneDecisionThreshold) {
  PpfMatchOptions o;
  o.decision_threshold = 2;  // nothing present: we want the raw best scores
  for (uint32_t seed = 1000; seed < 1030; ++seed) {
    std::mt19937 rng(seed);
    const RigidPose truth = ppftest::RandomPose(rng, {0.0, 0.0, 0.7});
    const double noise = (seed % 3) * 0.0005;
    const ShapeRecognition with = Recognize(*model_, ObjectScene({truth}, seed, noise, 10), o);
    const ShapeRecognition without = Recognize(*model_, ObjectScene({}, seed, noise, 14), o);
    const auto show = [&](const ShapeRecognition& r, const char* what) {
      if (r.detections.empty()) return;
      const ShapeDetection& d = r.detections[0];
      const PoseError e = Error(*model_, d.pose, truth);
      std::cerr << "tuning seed " << seed << " " << what << " score " << d.score << " fsv "
                << d.free_space_violation << " visible " << d.visible_points << " err "
                << e.translation << " " << e.rotation_deg << "\n";
    };
    show(with, "object");
    show(without, "empty ");
  }
}

// --- Mian rs1 (real laser scan): the seed paper's and Drost's dataset.

// Loads a Mian/opencv-doc PLY (mm, normals not unit, some zero) into metres with unit normals.
OrientedCloud LoadPly(const std::string& path) {
  pcl::PointCloud<pcl::PointNormal> cloud;
  OrientedCloud out;
  if (pcl::io::loadPLYFile(path, cloud) < 0) return out;
  for (const pcl::PointNormal& p : cloud.points) {
    const Eigen::Vector3f n(p.normal_x, p.normal_y, p.normal_z);
    if (!n.allFinite() || n.norm() < 1e-6f) continue;
    out.points.emplace_back(0.001f * p.x, 0.001f * p.y, 0.001f * p.z);
    out.normals.push_back(n.normalized());
  }
  return out;
}

bool LoadXf(const std::string& path, Eigen::Matrix4d* t) {
  std::ifstream in(path);
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      if (!(in >> (*t)(r, c))) return false;
    }
  }
  return true;
}

// The scene as scanned: its sensor at the origin looks along -z (RecognizeShape finds that).
void MianCase(const std::string& model_file, const std::string& gt_file,
              const PpfMatchOptions& options = {}) {
  RECOG_REQUIRE_FILE(model_path, testdata::Shared("3d/uwa_mian/models/" + model_file));
  RECOG_REQUIRE_FILE(gt_path, testdata::Shared("3d/uwa_mian/ground_truth/" + gt_file));
  RECOG_REQUIRE_FILE(scene_path,
                     "/usr/share/doc/opencv-doc/examples/surface_matching/data/rs1_normals.ply");
  const OrientedCloud model_cloud = LoadPly(model_path);
  OrientedCloud scene = LoadPly(scene_path);
  ASSERT_GT(scene.points.size(), 100000u);
  Eigen::Matrix4d gt;
  ASSERT_TRUE(LoadXf(gt_path, &gt));
  RigidPose truth;
  truth.rotation = gt.block<3, 3>(0, 0);
  truth.translation = gt.block<3, 1>(0, 3) * 0.001;

  auto start = std::chrono::steady_clock::now();
  absl::StatusOr<PpfModel> model = LearnPpfModel(model_cloud);
  const double learn_ms = Ms(start);
  ASSERT_TRUE(model.ok()) << model.status();
  const std::string blob = EncodePpfModel(*model);
  start = std::chrono::steady_clock::now();
  ASSERT_TRUE(DecodePpfModel(blob).ok());
  const double decode_ms = Ms(start);

  start = std::chrono::steady_clock::now();
  const ShapeRecognition r = Recognize(*model, scene, options);
  const double match_ms = Ms(start);
  ASSERT_FALSE(r.detections.empty());
  const ShapeDetection& d = r.detections[0];
  const PoseError e = Error(*model, d.pose, truth);
  std::cerr << model_file << ": learn " << learn_ms << " ms (" << model->points.points.size()
            << " sampled, " << model->symmetries.size() << " symmetries), decode " << decode_ms
            << " ms, match " << match_ms << " ms; top: present " << d.present << " score "
            << d.score << " fsv " << d.free_space_violation << " visible " << d.visible_points
            << " translation " << 100 * e.translation << " % diameter, rotation "
            << e.rotation_deg << " deg; present " << PresentCount(r) << "\n";
  PrintTimings(model_file.c_str(), r);
  EXPECT_TRUE(d.present);
  EXPECT_LT(e.translation, 0.005);
  EXPECT_LT(e.rotation_deg, 1.0);
}

TEST(MianRs1Test, Parasaurolophus) {
  MianCase("parasaurolophus_6700.ply", "parasaurolophus-rs1.xf");
}
TEST(MianRs1Test, Chef) { MianCase("cheff2_simple.ply", "chef-rs1.xf"); }


}  // namespace
}  // namespace vision

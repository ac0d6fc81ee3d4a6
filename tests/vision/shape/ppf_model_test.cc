#include "vision/shape/ppf_model.h"

#include <chrono>
#include <cmath>
#include <fstream>
#include <iostream>
#include <iterator>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "absl/status/status.h"
#include "tests/test_data.h"
#include "tests/vision/shape/ppf_synthetic.h"
#include "vision/shape/ppf_features.h"
#include "vision/shape/shape_input.h"

namespace vision {
namespace {

constexpr double kDensity = 40000;  // points per square metre: ~3 mm apart

PpfModel LearnOrDie(const OrientedCloud& cloud, const PpfOptions& options = {}) {
  absl::StatusOr<PpfModel> model = LearnPpfModel(cloud, options);
  EXPECT_TRUE(model.ok()) << model.status();
  return model.ok() ? *std::move(model) : PpfModel{};
}

TEST(PpfModelTest, LearnsAsymmetricObject) {
  const OrientedCloud cloud = ppftest::SampleShape(ppftest::AsymmetricObject(), kDensity, 1);
  const PpfModel model = LearnOrDie(cloud);
  EXPECT_EQ(model.input_points, static_cast<int64_t>(cloud.points.size()));
  EXPECT_FALSE(model.normals_estimated);
  // From the arm's end (0.105, 0.037, 0.015) to the head's far side: about 0.2 m.
  EXPECT_GT(model.diameter, 0.19);
  EXPECT_LT(model.diameter, 0.26);
  const size_t n = model.points.points.size();
  EXPECT_GT(n, 100u);
  EXPECT_LT(n, 2000u);
  ASSERT_EQ(model.points.normals.size(), n);
  for (const Eigen::Vector3f& nn : model.points.normals) EXPECT_NEAR(nn.norm(), 1.0f, 1e-4f);
  // Every ordered pair of distinct points is in the table exactly once.
  const PpfQuantizer quant(model.options.sampling_distance, model.options.angle_steps,
                           model.diameter);
  ASSERT_EQ(model.offsets.size(), static_cast<size_t>(quant.KeyCount()) + 1);
  EXPECT_EQ(model.entries.size(), n * (n - 1));
  EXPECT_GT(model.dense.points.size(), 2 * n);
  // Asymmetric: only the identity.
  EXPECT_EQ(model.symmetries.size(), 1u);
  EXPECT_FALSE(model.continuous_symmetry);
  EXPECT_GT(PpfModelMemoryBytes(model), model.entries.size() * sizeof(PpfEntry));
}

// A statue-like object: tall and slender about its vertical axis (under 0.2 of its height from
// it), with an arm, a head off the axis and a base: no symmetry. Any object overlaps itself within
// the tolerance under a small enough turn about such an axis; a candidate symmetry refined down to
// one once passed, and its closure gave dozens of "symmetries".
ppftest::Shape SlenderStatue() {
  return {{ppftest::Part::kEllipsoid, {0, 0, 0}, {0.025, 0.1, 0.02}},
          {ppftest::Part::kBox, {0.02, 0.03, 0.008}, {0.012, 0.025, 0.008}},
          {ppftest::Part::kEllipsoid, {-0.006, 0.11, 0.004}, {0.014, 0.016, 0.012}},
          {ppftest::Part::kBox, {0.004, -0.1, -0.003}, {0.03, 0.01, 0.022}}};
}

TEST(PpfModelTest, ASlenderStatueHasNoSymmetry) {
  const PpfModel model = LearnOrDie(ppftest::SampleShape(SlenderStatue(), kDensity, 11));
  EXPECT_FALSE(model.continuous_symmetry);
  EXPECT_EQ(model.symmetries.size(), 1u);
}

// The happy Buddha (Stanford), the statue that showed it: 51 symmetries of 7 degrees each.
TEST(PpfModelTest, TheHappyBuddhaHasNoSymmetry) {
  RECOG_REQUIRE_FILE(path, testdata::Shared("3d/stanford_retrieval/models/happy_vrip_res3_0.ply"));
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  absl::StatusOr<ShapeFile> file = ReadShapeFile(bytes, ShapeFileFormat::kPly, 1);
  ASSERT_TRUE(file.ok()) << file.status();
  ASSERT_TRUE(file->summary.has_normals);
  const PpfModel model = LearnOrDie(file->cloud);
  EXPECT_FALSE(model.continuous_symmetry);
  EXPECT_EQ(model.symmetries.size(), 1u);
}

TEST(PpfModelTest, FindsTheCuboidsFourSymmetries) {
  const PpfModel model = LearnOrDie(ppftest::SampleShape(ppftest::Cuboid(), kDensity, 2));
  EXPECT_FALSE(model.continuous_symmetry);
  ASSERT_EQ(model.symmetries.size(), 4u);
  EXPECT_TRUE(model.symmetries[0].isIdentity(1e-9));
  EXPECT_LT(model.centre.norm(), 0.003);
  // Each is a half turn about one of the box axes.
  for (size_t i = 1; i < model.symmetries.size(); ++i) {
    const Eigen::AngleAxisd aa(model.symmetries[i]);
    EXPECT_NEAR(aa.angle(), M_PI, 0.02);
    EXPECT_GT(aa.axis().cwiseAbs().maxCoeff(), 0.999);
  }
}

TEST(PpfModelTest, FindsAContinuousSymmetry) {
  // A squashed ellipsoid of revolution about z: continuous about z plus half turns about x/y axes.
  const ppftest::Shape spheroid = {{ppftest::Part::kEllipsoid, {0, 0, 0}, {0.06, 0.06, 0.03}}};
  const PpfModel model = LearnOrDie(ppftest::SampleShape(spheroid, kDensity, 3));
  EXPECT_TRUE(model.continuous_symmetry);
  EXPECT_GT(std::abs(model.symmetry_axis.z()), 0.99);
  EXPECT_GE(model.symmetries.size(), 2u);  // the flip
  for (const Eigen::Matrix3d& s : model.symmetries) {
    EXPECT_GT(std::abs((s * model.symmetry_axis).dot(model.symmetry_axis)), 0.99);
  }
}

TEST(PpfModelTest, EstimatesNormalsOutward) {
  OrientedCloud cloud = ppftest::SampleShape(ppftest::AsymmetricObject(), kDensity, 4);
  const OrientedCloud truth = cloud;
  cloud.normals.clear();
  const PpfModel model = LearnOrDie(cloud);
  EXPECT_TRUE(model.normals_estimated);
  // Compare with the true normal of the nearest input point: most agree within 30 degrees.
  int agree = 0;
  for (size_t i = 0; i < model.points.points.size(); ++i) {
    size_t best = 0;
    float best_d = std::numeric_limits<float>::max();
    for (size_t j = 0; j < truth.points.size(); ++j) {
      const float d = (truth.points[j] - model.points.points[i]).squaredNorm();
      if (d < best_d) best_d = d, best = j;
    }
    agree += model.points.normals[i].dot(truth.normals[best]) > std::cos(30 * M_PI / 180);
  }
  EXPECT_GT(agree, 0.7 * model.points.points.size());  // corners of the small parts differ
}

TEST(PpfModelTest, RejectsBadInput) {
  const OrientedCloud good = ppftest::SampleShape(ppftest::AsymmetricObject(), 5000, 5);
  ASSERT_GT(good.points.size(), 100u);
  OrientedCloud few;
  few.points.assign(good.points.begin(), good.points.begin() + 15);
  few.normals.assign(good.normals.begin(), good.normals.begin() + 15);
  EXPECT_EQ(LearnPpfModel(few).status().code(), absl::StatusCode::kInvalidArgument);
  OrientedCloud nan = good;
  nan.points[7].x() = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(LearnPpfModel(nan).status().code(), absl::StatusCode::kInvalidArgument);
  OrientedCloud inf_normal = good;
  inf_normal.normals[3].y() = std::numeric_limits<float>::infinity();
  EXPECT_EQ(LearnPpfModel(inf_normal).status().code(), absl::StatusCode::kInvalidArgument);
  OrientedCloud mismatch = good;
  mismatch.normals.pop_back();
  EXPECT_EQ(LearnPpfModel(mismatch).status().code(), absl::StatusCode::kInvalidArgument);
  OrientedCloud same;
  same.points.assign(100, Eigen::Vector3f(0.1f, 0.2f, 0.3f));
  same.normals.assign(100, Eigen::Vector3f::UnitZ());
  EXPECT_EQ(LearnPpfModel(same).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(LearnPpfModel(good, {.sampling_distance = 0}).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(LearnPpfModel(good, {.sampling_distance = 0.05, .angle_steps = 2}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(PpfModelTest, StopCancels) {
  const OrientedCloud cloud = ppftest::SampleShape(ppftest::AsymmetricObject(), kDensity, 6);
  EXPECT_EQ(LearnPpfModel(cloud, {}, [] { return true; }).status().code(),
            absl::StatusCode::kCancelled);
  int polls = 0;  // stops part way through the table
  EXPECT_EQ(LearnPpfModel(cloud, {}, [&] { return ++polls > 50; }).status().code(),
            absl::StatusCode::kCancelled);
}

void ExpectSameModel(const PpfModel& a, const PpfModel& b) {
  EXPECT_EQ(a.options.sampling_distance, b.options.sampling_distance);
  EXPECT_EQ(a.options.angle_steps, b.options.angle_steps);
  EXPECT_EQ(a.diameter, b.diameter);
  EXPECT_EQ(a.input_points, b.input_points);
  EXPECT_EQ(a.normals_estimated, b.normals_estimated);
  EXPECT_EQ(a.centre, b.centre);
  EXPECT_EQ(a.continuous_symmetry, b.continuous_symmetry);
  EXPECT_EQ(a.symmetry_axis, b.symmetry_axis);
  ASSERT_EQ(a.symmetries.size(), b.symmetries.size());
  for (size_t i = 0; i < a.symmetries.size(); ++i) EXPECT_EQ(a.symmetries[i], b.symmetries[i]);
  EXPECT_EQ(a.points.points, b.points.points);
  EXPECT_EQ(a.points.normals, b.points.normals);
  EXPECT_EQ(a.dense.points, b.dense.points);
  EXPECT_EQ(a.offsets, b.offsets);
  ASSERT_EQ(a.entries.size(), b.entries.size());
  for (size_t i = 0; i < a.entries.size(); ++i) {
    ASSERT_EQ(a.entries[i].point, b.entries[i].point);
    ASSERT_EQ(a.entries[i].alpha, b.entries[i].alpha);
  }
}

TEST(PpfModelTest, CodecRoundTrips) {
  const PpfModel model = LearnOrDie(ppftest::SampleShape(ppftest::Cuboid(), kDensity, 7));
  const std::string blob = EncodePpfModel(model);
  const auto start = std::chrono::steady_clock::now();
  absl::StatusOr<PpfModel> decoded = DecodePpfModel(blob);
  std::cerr << "decode of " << model.points.points.size() << " sampled points, " << blob.size()
            << " bytes: "
            << std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
                   .count()
            << " ms\n";
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  ExpectSameModel(model, *decoded);
  EXPECT_EQ(EncodePpfModel(*decoded), blob);
}

// A model stored before the symmetry search was fixed: a group of 7-degree turns is dropped.
TEST(PpfModelTest, DecodingDropsAGroupOfSmallTurns) {
  PpfModel model = LearnOrDie(ppftest::SampleShape(ppftest::AsymmetricObject(), 5000, 12));
  ASSERT_EQ(model.symmetries.size(), 1u);
  for (int k = 1; k < 4; ++k) {
    model.symmetries.push_back(
        Eigen::AngleAxisd(k * 7 * M_PI / 180, Eigen::Vector3d::UnitY()).toRotationMatrix());
  }
  absl::StatusOr<PpfModel> decoded = DecodePpfModel(EncodePpfModel(model));
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->symmetries.size(), 1u);
  EXPECT_TRUE(decoded->symmetries[0].isIdentity(1e-9));
}

TEST(PpfModelTest, EveryTruncationIsInvalid) {
  // Coarse options keep the blob small enough to decode every prefix.
  const PpfModel model =
      LearnOrDie(ppftest::SampleShape(ppftest::AsymmetricObject(), 5000, 8),
                 {.sampling_distance = 0.25, .angle_steps = 6});
  const std::string blob = EncodePpfModel(model);
  ASSERT_LT(blob.size(), 200000u);
  for (size_t len = 0; len < blob.size(); ++len) {
    ASSERT_EQ(DecodePpfModel(std::string_view(blob).substr(0, len)).status().code(),
              absl::StatusCode::kInvalidArgument)
        << "prefix " << len << " of " << blob.size();
  }
  EXPECT_EQ(DecodePpfModel(blob + "x").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_TRUE(DecodePpfModel(blob).ok());
}

TEST(PpfModelTest, CorruptionIsInvalid) {
  const PpfModel model =
      LearnOrDie(ppftest::SampleShape(ppftest::AsymmetricObject(), 5000, 9),
                 {.sampling_distance = 0.25, .angle_steps = 6});
  const std::string blob = EncodePpfModel(model);
  std::string bad_magic = blob;
  bad_magic[0] = 'X';
  EXPECT_EQ(DecodePpfModel(bad_magic).status().code(), absl::StatusCode::kInvalidArgument);
  std::string bad_version = blob;
  bad_version[4] = 2;
  EXPECT_EQ(DecodePpfModel(bad_version).status().code(), absl::StatusCode::kInvalidArgument);
  // The last entry's point index (2 bytes before its alpha) out of range.
  std::string bad_index = blob;
  bad_index[blob.size() - 4] = static_cast<char>(0xff);
  bad_index[blob.size() - 3] = static_cast<char>(0xff);
  EXPECT_EQ(DecodePpfModel(bad_index).status().code(), absl::StatusCode::kInvalidArgument);
  // Flip every byte of the header region in turn: some decode (harmless values), none crash.
  for (size_t i = 0; i < std::min<size_t>(blob.size(), 400); ++i) {
    std::string b = blob;
    b[i] = static_cast<char>(b[i] ^ 0x5a);
    (void)DecodePpfModel(b);
  }
  EXPECT_EQ(DecodePpfModel("").status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace vision

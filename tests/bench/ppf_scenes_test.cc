#include "bench/ppf_scenes.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>

#include "bench/ppf_eval.h"

namespace bench {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;

// Whether `p` (object frame) lies on some triangle of `mesh`, within `tolerance` metres.
bool OnMesh(const Mesh& mesh, const Vector3d& p, double tolerance) {
  for (const Eigen::Vector3i& f : mesh.faces) {
    const Vector3d a = mesh.vertices[f[0]], b = mesh.vertices[f[1]], c = mesh.vertices[f[2]];
    const Vector3d n = (b - a).cross(c - a);
    if (n.norm() == 0) continue;
    const Vector3d unit = n.normalized();
    if (std::abs(unit.dot(p - a)) > tolerance) continue;
    // Barycentric coordinates of the projection; slack for points on an edge.
    const Vector3d q = p - unit.dot(p - a) * unit;
    const double area = n.norm();
    const double wa = (b - q).cross(c - q).dot(unit) / area;
    const double wb = (c - q).cross(a - q).dot(unit) / area;
    const double slack = tolerance / std::sqrt(area);
    if (wa >= -slack && wb >= -slack && 1 - wa - wb >= -slack) return true;
  }
  return false;
}

Mesh Cube(double side) {
  const double h = side / 2;
  Mesh m;
  for (int i = 0; i < 8; ++i)
    m.vertices.emplace_back(i & 1 ? h : -h, i & 2 ? h : -h, i & 4 ? h : -h);
  // Outward winding, two triangles a side.
  m.faces = {{0, 2, 3}, {0, 3, 1}, {4, 5, 7}, {4, 7, 6}, {0, 1, 5}, {0, 5, 4},
             {2, 6, 7}, {2, 7, 3}, {0, 4, 6}, {0, 6, 2}, {1, 3, 7}, {1, 7, 5}};
  return m;
}

vision::RigidPose At(const Matrix3d& r, const Vector3d& t) { return {r, t}; }

TEST(PpfScenesTest, NoiseFreePointsLieOnThePosedMeshes) {
  const std::vector<SceneObject> primitives = MakePrimitives();
  for (int target = 0; target < static_cast<int>(primitives.size()); ++target) {
    SceneSpec spec{.seed = 7,
                   .target = target,
                   .instances = 2,
                   .distractors = 3,
                   .bin = target % 2 == 1,
                   .noise_fraction = 0};
    const SyntheticScene scene = RenderScene(primitives, spec);
    ASSERT_EQ(scene.cloud.points.size(), scene.point_labels.size());
    ASSERT_GE(scene.objects.size(), 2u);
    EXPECT_TRUE(scene.objects[0].is_target && scene.objects[1].is_target);
    std::vector<int> checked(scene.objects.size(), 0);
    for (size_t i = 0; i < scene.cloud.points.size(); i += 7) {
      const int k = scene.point_labels[i];
      if (k < 0) continue;
      const PlacedObject& o = scene.objects[k];
      const Vector3d p = scene.cloud.points[i].cast<double>();
      const Vector3d in_object = o.pose.rotation.transpose() * (p - o.pose.translation);
      // Float storage of camera-frame metres: ~1e-7 m; the renderer itself is exact.
      ASSERT_TRUE(OnMesh(primitives[o.object].mesh, in_object, 2e-6))
          << primitives[o.object].name << " point " << in_object.transpose();
      ++checked[k];
    }
    for (size_t k = 0; k < scene.objects.size(); ++k) {
      if (scene.objects[k].pixels > 700) {
        EXPECT_GT(checked[k], 0) << k;
      }
    }
  }
}

TEST(PpfScenesTest, SupportPointsLieOnTheFloorOrWalls) {
  const std::vector<SceneObject> primitives = MakePrimitives();
  const SyntheticScene scene =
      RenderScene(primitives, {.seed = 3, .target = 0, .instances = 0, .noise_fraction = 0});
  // Recover the floor plane from the first target-free points: all support points share it when
  // there are no walls.
  std::vector<Vector3d> floor;
  for (size_t i = 0; i < scene.cloud.points.size(); ++i) {
    if (scene.point_labels[i] < 0) floor.push_back(scene.cloud.points[i].cast<double>());
  }
  ASSERT_GT(floor.size(), 1000u);
  const Vector3d a = floor.front(), b = floor[floor.size() / 2], c = floor.back();
  const Vector3d n = (b - a).cross(c - a).normalized();
  for (size_t i = 0; i < floor.size(); i += 11) EXPECT_NEAR(n.dot(floor[i] - a), 0, 2e-6);
}

TEST(PpfScenesTest, SameSeedSameSceneOtherSeedOtherScene) {
  const std::vector<SceneObject> primitives = MakePrimitives();
  const SceneSpec spec{.seed = 1001, .target = 2, .instances = 1, .noise_fraction = 0.015};
  const SyntheticScene a = RenderScene(primitives, spec);
  const SyntheticScene b = RenderScene(primitives, spec);
  ASSERT_EQ(a.cloud.points.size(), b.cloud.points.size());
  for (size_t i = 0; i < a.cloud.points.size(); ++i) {
    ASSERT_EQ(a.cloud.points[i], b.cloud.points[i]) << i;
  }
  ASSERT_EQ(a.objects.size(), b.objects.size());
  for (size_t k = 0; k < a.objects.size(); ++k) {
    EXPECT_EQ(a.objects[k].object, b.objects[k].object);
    EXPECT_EQ(a.objects[k].pose.rotation, b.objects[k].pose.rotation);
    EXPECT_EQ(a.objects[k].pose.translation, b.objects[k].pose.translation);
  }
  SceneSpec other = spec;
  other.seed = 1002;
  const SyntheticScene c = RenderScene(primitives, other);
  EXPECT_NE(a.objects[0].pose.translation, c.objects[0].pose.translation);
  // The tag separates sets that share seeds.
  other = spec;
  other.tag = 9;
  EXPECT_NE(a.objects[0].pose.translation,
            RenderScene(primitives, other).objects[0].pose.translation);
}

TEST(PpfScenesTest, NoiseHasTheRequestedSigmaAlongTheRay) {
  const std::vector<SceneObject> primitives = MakePrimitives();
  SceneSpec spec{.seed = 5, .target = 1, .instances = 1, .noise_fraction = 0};
  const SyntheticScene clean = RenderScene(primitives, spec);
  spec.noise_fraction = 0.015;
  const SyntheticScene noisy = RenderScene(primitives, spec);
  EXPECT_NEAR(noisy.noise_sigma, 0.015 * primitives[1].diameter, 1e-12);
  // Same pixels in the same order (the noise never pushes a depth below zero here).
  ASSERT_EQ(clean.cloud.points.size(), noisy.cloud.points.size());
  double sum = 0, sum2 = 0;
  const size_t n = clean.cloud.points.size();
  for (size_t i = 0; i < n; ++i) {
    const double dz = noisy.cloud.points[i].z() - clean.cloud.points[i].z();
    sum += dz;
    sum2 += dz * dz;
    // Along the ray: x / z and y / z are kept.
    ASSERT_NEAR(noisy.cloud.points[i].x() / noisy.cloud.points[i].z(),
                clean.cloud.points[i].x() / clean.cloud.points[i].z(), 1e-5);
  }
  const double mean = sum / n, sigma = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 0, 0.02 * noisy.noise_sigma);
  EXPECT_NEAR(sigma, noisy.noise_sigma, 0.02 * noisy.noise_sigma);
}

TEST(PpfScenesTest, OcclusionOfAFrontalCubeIsFiveSixths) {
  const Camera camera;
  const Mesh cube = Cube(0.2);
  // Straight ahead, face-on: only the front face (1/6 of the area) can be seen. It spans 210 px,
  // so counting pixel centres is exact to ~1 %.
  const std::vector<RenderItem> alone = {{&cube, At(Matrix3d::Identity(), {0, 0, 0.6}), 0}};
  const DepthRender r = RenderDepth(alone, camera);
  const double visible = VisibleArea(r, 0, camera);
  EXPECT_NEAR(visible, 0.04, 0.04 * 0.012);
  EXPECT_NEAR(1 - visible / SurfaceArea(cube), 5.0 / 6, 0.002);
  const size_t centre = 240 * camera.width + 320;
  EXPECT_NEAR(r.depth[centre], 0.5, 1e-12);

  // A sheet in front hides the left half of that face.
  Mesh sheet;
  sheet.vertices = {{-0.2, -0.2, 0}, {0, -0.2, 0}, {0, 0.2, 0}, {-0.2, 0.2, 0}};
  sheet.faces = {{0, 1, 2}, {0, 2, 3}};
  const std::vector<RenderItem> hidden = {alone[0],
                                          {&sheet, At(Matrix3d::Identity(), {0, 0, 0.3}), 1}};
  const DepthRender h = RenderDepth(hidden, camera);
  EXPECT_NEAR(VisibleArea(h, 0, camera), 0.02, 0.02 * 0.015);
  EXPECT_NEAR(1 - VisibleArea(h, 0, camera) / SurfaceArea(cube), 1 - 1.0 / 12, 0.002);
}

TEST(PpfScenesTest, VisibleAreaOfAnInclinedSquareIsItsArea) {
  const Camera camera;
  Mesh square;
  square.vertices = {{-0.05, -0.05, 0}, {0.05, -0.05, 0}, {0.05, 0.05, 0}, {-0.05, 0.05, 0}};
  square.faces = {{0, 1, 2}, {0, 2, 3}};
  const Matrix3d tilt = Eigen::AngleAxisd(1.0, Vector3d::UnitY()).toRotationMatrix();  // 57 deg
  const DepthRender r = RenderDepth({{&square, At(tilt, {0.1, 0.05, 0.8}), 0}}, camera);
  EXPECT_NEAR(VisibleArea(r, 0, camera), 0.01, 0.0002);
}

TEST(PpfScenesTest, SceneOcclusionMatchesTheRenderedArea) {
  const std::vector<SceneObject> primitives = MakePrimitives();
  const SyntheticScene scene = RenderScene(
      primitives, {.seed = 11, .target = 0, .instances = 2, .distractors = 3, .bin = true});
  for (const PlacedObject& o : scene.objects) {
    const double alone_visible = VisibleArea(
        RenderDepth({{&primitives[o.object].mesh, o.pose, 0}}, scene.camera), 0, scene.camera);
    const double alone_occlusion = 1 - alone_visible / primitives[o.object].area;
    // A convex solid alone shows at most half of its surface; others only hide more of it.
    EXPECT_GE(alone_occlusion, 0.45);
    EXPECT_GE(o.occlusion, alone_occlusion - 1e-9);
    EXPECT_LE(o.occlusion, 1.0);
  }
}

TEST(PpfScenesTest, PrimitiveSymmetriesMapTheMeshOntoItself) {
  for (const SceneObject& o : MakePrimitives()) {
    std::vector<Matrix3d> group = o.symmetry.rotations;
    if (o.symmetry.continuous) {
      for (const Matrix3d& s : o.symmetry.rotations) {
        group.push_back(Eigen::AngleAxisd(0.7, o.symmetry.axis).toRotationMatrix() * s);
      }
    }
    for (const Matrix3d& s : group) {
      // Every mapped surface sample lies on the mesh (a 72-gon "cylinder" up to its facets).
      const double tolerance = o.symmetry.continuous ? 3e-4 : 1e-9;
      for (size_t i = 0; i < o.model.points.size(); i += 97) {
        const Vector3d p = s * o.model.points[i].cast<double>();
        ASSERT_TRUE(OnMesh(o.mesh, p, tolerance + 1e-6)) << o.name;
      }
    }
    EXPECT_GE(o.diameter, 0.05) << o.name;
    EXPECT_LE(o.diameter, 0.16) << o.name;
  }
}

TEST(PpfEvalTest, RotationErrorIsSymmetryAware) {
  const Matrix3d truth = Eigen::AngleAxisd(0.4, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const auto rot = [](double deg, const Vector3d& axis) {
    return Eigen::AngleAxisd(deg * std::numbers::pi / 180, axis.normalized()).toRotationMatrix();
  };
  const Symmetry none;
  EXPECT_NEAR(RotationErrorDeg(truth, truth * rot(10, Vector3d::UnitX()), none), 10, 1e-9);
  const Symmetry klein{.rotations = KleinGroup()};
  EXPECT_NEAR(RotationErrorDeg(truth, truth * rot(180, Vector3d::UnitY()), klein), 0, 1e-6);
  EXPECT_NEAR(RotationErrorDeg(truth, truth * rot(180, Vector3d::UnitY()), none), 180, 1e-6);
  const Symmetry hex{.rotations = CyclicGroup(Vector3d::UnitZ(), 6)};
  EXPECT_NEAR(RotationErrorDeg(truth, truth * rot(65, Vector3d::UnitZ()), hex), 5, 1e-6);
  const Symmetry cylinder{.rotations = {Matrix3d::Identity(), rot(180, Vector3d::UnitX())},
                          .continuous = true};
  EXPECT_NEAR(RotationErrorDeg(truth, truth * rot(137, Vector3d::UnitZ()), cylinder), 0, 1e-6);
  EXPECT_NEAR(RotationErrorDeg(truth, truth * rot(180, Vector3d::UnitX()), cylinder), 0, 1e-6);
  EXPECT_NEAR(RotationErrorDeg(
                  truth, truth * rot(80, Vector3d::UnitZ()) * rot(9, Vector3d::UnitX()), cylinder),
              9, 1e-6);
}

TEST(PpfEvalTest, TwoInstanceScoreFollowsTheSeed) {
  EvalCase c;
  c.diameter = 0.1;
  c.truth = {{At(Matrix3d::Identity(), {0, 0, 1}), 0.5},
             {At(Matrix3d::Identity(), {0.2, 0, 1}), 0.5}};
  const Hypothesis first{At(Matrix3d::Identity(), {0.2, 0.002, 1})};
  const Hypothesis second{At(Matrix3d::Identity(), {0, 0, 1.003})};
  const Hypothesis clutter{At(Matrix3d::Identity(), {0.5, 0, 1})};
  EXPECT_EQ(ScoreCase(c, {first, second}, false).two_instance_score, 1.0);
  EXPECT_EQ(ScoreCase(c, {first, first}, false).two_instance_score, 0.5);
  EXPECT_EQ(ScoreCase(c, {first, clutter}, false).two_instance_score, 0.5);
  EXPECT_EQ(ScoreCase(c, {clutter, first}, false).two_instance_score, 0.0);
  // Decisive: a rejected hypothesis is not reported.
  Hypothesis rejected = second;
  rejected.present = false;
  const CaseScore s = ScoreCase(c, {first, rejected}, true);
  EXPECT_EQ(s.two_instance_score, 0.5);
  EXPECT_EQ(s.reported, 1);
  EXPECT_FALSE(s.count_correct);
  c.truth.clear();
  EXPECT_TRUE(ScoreCase(c, {clutter}, false).false_positive);
  EXPECT_FALSE(ScoreCase(c, {rejected}, true).false_positive);
}

}  // namespace
}  // namespace bench

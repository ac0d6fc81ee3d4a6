#include "vision/shape/cloud_ops.h"

#include <algorithm>
#include <random>

#include <gtest/gtest.h>

namespace vision {
namespace {

std::vector<Eigen::Vector3f> RandomPoints(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1, 1);
  std::vector<Eigen::Vector3f> out;
  for (int i = 0; i < n; ++i) out.emplace_back(u(rng), u(rng), u(rng));
  return out;
}

TEST(CloudGridTest, RadiusQueriesMatchBruteForce) {
  const auto pts = RandomPoints(3000, 1);
  const CloudGrid grid(pts, 0.2f);
  const auto queries = RandomPoints(200, 2);
  for (float radius : {0.05f, 0.1f, 0.2f}) {
    for (const Eigen::Vector3f& q : queries) {
      std::vector<int> got, want;
      grid.ForEachWithin(q, radius, [&](int i, const Eigen::Vector3f& p, float d2) {
        EXPECT_EQ(p, pts[i]);
        EXPECT_FLOAT_EQ(d2, (p - q).squaredNorm());
        got.push_back(i);
      });
      for (size_t i = 0; i < pts.size(); ++i) {
        if ((pts[i] - q).squaredNorm() <= radius * radius) want.push_back(static_cast<int>(i));
      }
      const std::vector<int> visit_order = got;
      std::sort(got.begin(), got.end());
      ASSERT_EQ(got, want);
      // AnyWithin visits in the same order and stops at the first point its predicate accepts.
      int visited = 0;
      const bool any_even = grid.AnyWithin(q, radius, [&](int i, const Eigen::Vector3f&, float) {
        ++visited;
        return i % 2 == 0;
      });
      const auto first_even = std::find_if(visit_order.begin(), visit_order.end(),
                                           [](int i) { return i % 2 == 0; });
      EXPECT_EQ(any_even, first_even != visit_order.end());
      EXPECT_EQ(visited, std::min(first_even - visit_order.begin() + 1,
                                  static_cast<std::ptrdiff_t>(visit_order.size())));
      const int nearest = grid.Nearest(q, radius);
      if (want.empty()) {
        EXPECT_EQ(nearest, -1);
      } else {
        const auto best = std::min_element(want.begin(), want.end(), [&](int a, int b) {
          return (pts[a] - q).squaredNorm() < (pts[b] - q).squaredNorm();
        });
        EXPECT_EQ(nearest, *best);
      }
    }
  }
}

TEST(SubsampleTest, NormalAwareKeepsBothSidesOfAThinPlate) {
  // Two faces 1 mm apart with opposite normals: one voxel spans both.
  OrientedCloud plate;
  for (int i = 0; i < 20; ++i) {
    for (int j = 0; j < 20; ++j) {
      for (int side = 0; side < 2; ++side) {
        plate.points.emplace_back(i * 0.001f, j * 0.001f, side * 0.001f);
        plate.normals.emplace_back(0, 0, side ? 1.0f : -1.0f);
      }
    }
  }
  const OrientedCloud aware = SubsampleCloud(plate, 0.01f, static_cast<float>(M_PI / 6));
  int up = 0, down = 0;
  for (const Eigen::Vector3f& n : aware.normals) {
    EXPECT_NEAR(std::abs(n.z()), 1.0f, 1e-5f);
    (n.z() > 0 ? up : down)++;
  }
  EXPECT_EQ(up, down);
  EXPECT_GE(up, 4);  // 20 mm square in 10 mm voxels (alignment may add more)
  // Plain averaging cancels the opposite normals, losing the plate altogether.
  const OrientedCloud plain = SubsampleCloud(plate, 0.01f, static_cast<float>(M_PI));
  EXPECT_LT(plain.points.size(), aware.points.size());
}

TEST(NormalsTest, PlaneNormalsFaceTheOrigin) {
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 30; ++i) {
    for (int j = 0; j < 30; ++j) pts.emplace_back(i * 0.002f, j * 0.002f, 0.5f);
  }
  std::vector<bool> valid;
  const auto normals = EstimateNormals(pts, 0.005f, NormalOrientation::kTowardOrigin, &valid);
  for (size_t i = 0; i < pts.size(); ++i) {
    ASSERT_TRUE(valid[i]);
    EXPECT_NEAR(normals[i].z(), -1.0f, 1e-4f);
  }
  const std::vector<Eigen::Vector3f> line = {{0, 0, 0}, {0.001f, 0, 0}, {0.002f, 0, 0}};
  EstimateNormals(line, 0.01f, NormalOrientation::kTowardOrigin, &valid);
  EXPECT_FALSE(valid[1]);  // a line has no normal
}

TEST(DiameterTest, MatchesBruteForce) {
  const auto pts = RandomPoints(2000, 3);
  double want = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    for (size_t j = i + 1; j < pts.size(); ++j) {
      want = std::max(want, static_cast<double>((pts[i] - pts[j]).norm()));
    }
  }
  EXPECT_NEAR(CloudDiameter(pts), want, 1e-3 * want);
  EXPECT_EQ(CloudDiameter({}), 0);
}

}  // namespace
}  // namespace vision

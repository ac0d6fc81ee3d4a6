// Procedural test objects and range-scan-like scenes for the point-pair-feature tests: surfaces
// built from boxes and ellipsoids (a point on one part's surface is kept when no other part
// contains it), scanned from a sensor at the origin looking along +z (a z-buffer in an angular grid
// keeps only what the sensor sees), with Gaussian noise. Everything is seeded: same seed, same
// cloud.
#ifndef RECOGNITION_TESTS_VISION_SHAPE_PPF_SYNTHETIC_H_
#define RECOGNITION_TESTS_VISION_SHAPE_PPF_SYNTHETIC_H_

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "vision/shape/oriented_cloud.h"

namespace ppftest {

struct Part {
  enum Kind { kBox, kEllipsoid } kind = kBox;
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  Eigen::Vector3d half = Eigen::Vector3d::Ones();  // half extents / radii
  // Inside, with a small margin so surface points of touching parts are not dropped by each other.
  bool Contains(const Eigen::Vector3d& p) const {
    const Eigen::Vector3d d = (p - centre).cwiseQuotient(half);
    if (kind == kBox) return d.cwiseAbs().maxCoeff() < 1 - 1e-6;
    return d.squaredNorm() < 1 - 1e-6;
  }
  double Area() const {
    if (kind == kBox) {
      return 8 * (half.x() * half.y() + half.y() * half.z() + half.x() * half.z());
    }
    // Knud Thomsen's approximation: exact enough to apportion samples.
    const double p = 1.6075, a = std::pow(half.x(), p), b = std::pow(half.y(), p),
                 c = std::pow(half.z(), p);
    return 4 * M_PI * std::pow((a * b + a * c + b * c) / 3, 1 / p);
  }
  void Sample(std::mt19937& rng, Eigen::Vector3d* p, Eigen::Vector3d* n) const {
    std::uniform_real_distribution<double> u(-1, 1);
    if (kind == kBox) {
      const double ax = half.y() * half.z(), ay = half.x() * half.z(), az = half.x() * half.y();
      const double r = std::uniform_real_distribution<double>(0, ax + ay + az)(rng);
      const int axis = r < ax ? 0 : (r < ax + ay ? 1 : 2);
      const double sign = u(rng) < 0 ? -1 : 1;
      Eigen::Vector3d d(u(rng), u(rng), u(rng));
      d[axis] = sign;
      *p = centre + d.cwiseProduct(half);
      *n = Eigen::Vector3d::Zero();
      (*n)[axis] = sign;
      return;
    }
    Eigen::Vector3d d;
    do {
      d = Eigen::Vector3d(u(rng), u(rng), u(rng));
    } while (d.squaredNorm() > 1 || d.squaredNorm() < 1e-6);
    d.normalize();
    *p = centre + d.cwiseProduct(half);
    *n = d.cwiseQuotient(half).normalized();
  }
};

using Shape = std::vector<Part>;

// An asymmetric object about 0.2 m across: an ellipsoid body, a box "arm" and a small head.
inline Shape AsymmetricObject() {
  return {{Part::kEllipsoid, {0, 0, 0}, {0.06, 0.04, 0.03}},
          {Part::kBox, {0.07, 0.025, 0}, {0.035, 0.012, 0.015}},
          {Part::kEllipsoid, {-0.05, -0.03, 0.025}, {0.025, 0.02, 0.02}},
          {Part::kBox, {0.0, 0.045, -0.02}, {0.015, 0.02, 0.01}}};
}
// A 0.12 x 0.08 x 0.05 cuboid: its rotation group has 4 elements.
inline Shape Cuboid() { return {{Part::kBox, {0, 0, 0}, {0.06, 0.04, 0.025}}}; }

// Points on the shape's outer surface, `density` per square metre, in the shape's frame.
inline vision::OrientedCloud SampleShape(const Shape& shape, double density, uint32_t seed) {
  std::mt19937 rng(seed);
  vision::OrientedCloud out;
  for (size_t k = 0; k < shape.size(); ++k) {
    const int count = static_cast<int>(shape[k].Area() * density);
    for (int i = 0; i < count; ++i) {
      Eigen::Vector3d p, n;
      shape[k].Sample(rng, &p, &n);
      bool inside = false;
      for (size_t j = 0; j < shape.size() && !inside; ++j) inside = j != k && shape[j].Contains(p);
      if (inside) continue;
      out.points.push_back(p.cast<float>());
      out.normals.push_back(n.cast<float>());
    }
  }
  return out;
}

inline vision::RigidPose MakePose(const Eigen::Vector3d& axis, double angle,
                                  const Eigen::Vector3d& t) {
  vision::RigidPose pose;
  pose.rotation = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  pose.translation = t;
  return pose;
}

inline vision::RigidPose RandomPose(std::mt19937& rng, const Eigen::Vector3d& t) {
  std::normal_distribution<double> g(0, 1);
  const Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
  vision::RigidPose pose;
  pose.rotation = q.normalized().toRotationMatrix();
  pose.translation = t;
  return pose;
}

struct SceneObject {
  Shape shape;
  vision::RigidPose pose;  // camera from shape
};

// A scan of `objects` on a table (a plane through `table_point` with normal `table_normal`, a
// 0.4 m square) from the origin: surfaces sampled at `density`, z-buffered in angular cells of
// `cell` radians, Gaussian noise of `noise` metres along each axis and normals tilted by
// `normal_noise` radians. Normals face the sensor.
struct ScanOptions {
  double density = 60000;
  double cell = 0.004;
  double noise = 0.0;
  double normal_noise = 0.0;
  bool table = true;
  Eigen::Vector3d table_point{0, 0.08, 0.8};
  Eigen::Vector3d table_normal{0, -1, -0.4};
};

inline vision::OrientedCloud Scan(const std::vector<SceneObject>& objects, const ScanOptions& o,
                                  uint32_t seed) {
  std::mt19937 rng(seed);
  struct Sample {
    Eigen::Vector3d p, n;
  };
  std::vector<Sample> samples;
  for (const SceneObject& obj : objects) {
    const vision::OrientedCloud c = SampleShape(obj.shape, o.density, rng());
    for (size_t i = 0; i < c.points.size(); ++i) {
      samples.push_back({obj.pose.rotation * c.points[i].cast<double>() + obj.pose.translation,
                         obj.pose.rotation * c.normals[i].cast<double>()});
    }
  }
  if (o.table) {
    const Eigen::Vector3d n = o.table_normal.normalized();
    const Eigen::Vector3d a = n.unitOrthogonal(), b = n.cross(a);
    std::uniform_real_distribution<double> u(-0.2, 0.2);
    const int count = static_cast<int>(0.16 * o.density);
    for (int i = 0; i < count; ++i) samples.push_back({o.table_point + u(rng) * a + u(rng) * b, n});
  }
  // z-buffer: the nearest facing sample per angular cell.
  std::unordered_map<int64_t, int> best;
  for (size_t i = 0; i < samples.size(); ++i) {
    const Eigen::Vector3d& p = samples[i].p;
    if (p.z() <= 0 || samples[i].n.dot(p) >= 0) continue;
    const int64_t u = static_cast<int64_t>(std::floor(p.x() / p.z() / o.cell)) + (1 << 20);
    const int64_t v = static_cast<int64_t>(std::floor(p.y() / p.z() / o.cell)) + (1 << 20);
    const int64_t key = (u << 21) | v;
    auto [it, inserted] = best.emplace(key, static_cast<int>(i));
    if (!inserted && p.norm() < samples[it->second].p.norm()) it->second = static_cast<int>(i);
  }
  std::vector<int> kept;
  for (const auto& [key, i] : best) kept.push_back(i);
  std::sort(kept.begin(), kept.end());  // the map's order is not deterministic across libraries
  std::normal_distribution<double> g(0, 1);
  vision::OrientedCloud out;
  for (int i : kept) {
    Eigen::Vector3d p = samples[i].p, n = samples[i].n;
    if (o.noise > 0) p += o.noise * Eigen::Vector3d(g(rng), g(rng), g(rng));
    if (o.normal_noise > 0) {
      n = (n + o.normal_noise * Eigen::Vector3d(g(rng), g(rng), g(rng))).normalized();
      if (n.dot(p) > 0) n = -n;
    }
    out.points.push_back(p.cast<float>());
    out.normals.push_back(n.cast<float>());
  }
  return out;
}

// Clutter: `count` random boxes and ellipsoids of 2-8 cm near `around`.
inline std::vector<SceneObject> Clutter(int count, const Eigen::Vector3d& around, double spread,
                                        std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1), size(0.01, 0.04);
  std::vector<SceneObject> out;
  for (int i = 0; i < count; ++i) {
    Part part;
    part.kind = (i % 2 == 0) ? Part::kBox : Part::kEllipsoid;
    part.half = Eigen::Vector3d(size(rng), size(rng), size(rng));
    const Eigen::Vector3d t = around + spread * Eigen::Vector3d(u(rng), u(rng), 0.3 * u(rng));
    out.push_back({{part}, RandomPose(rng, t)});
  }
  return out;
}

// Rotation angle (degrees) between two rotations.
inline double AngleDeg(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  const double c = std::clamp(((a.transpose() * b).trace() - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180 / M_PI;
}

}  // namespace ppftest

#endif  // RECOGNITION_TESTS_VISION_SHAPE_PPF_SYNTHETIC_H_

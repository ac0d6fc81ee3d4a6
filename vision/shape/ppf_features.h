// Drost's point pair feature, its quantisation into a hash key and the planar angle alpha,
// shared by model learning and matching (internal to vision/shape/). Inline: these run once per
// point pair.
#ifndef RECOGNITION_VISION_SHAPE_PPF_FEATURES_H_
#define RECOGNITION_VISION_SHAPE_PPF_FEATURES_H_

#include <algorithm>
#include <cmath>
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vision {

// Bins of F = (|d|, angle(n1,d), angle(n2,d), angle(n1,n2)): |d| in steps of
// sampling_distance * diameter, angles in steps of 2 pi / angle_steps over [0, pi].
// key = ((dist * A + a1) * A + a2) * A + a3 with A = angle_bins.
struct PpfQuantizer {
  float dist_step = 1, inv_dist_step = 1;
  float angle_step = 1, inv_angle_step = 1;
  int dist_bins = 1, angle_bins = 1;

  PpfQuantizer() = default;
  PpfQuantizer(double sampling_distance, int angle_steps, double diameter) {
    dist_step = static_cast<float>(sampling_distance * diameter);
    inv_dist_step = 1.0f / dist_step;
    angle_step = static_cast<float>(2 * M_PI / angle_steps);
    inv_angle_step = 1.0f / angle_step;
    dist_bins = DistBins(sampling_distance);
    angle_bins = AngleBins(angle_steps);
  }
  // Pairs are limited to the diameter; one spare bin absorbs the diameter's estimation error.
  static int DistBins(double sampling_distance) {
    return static_cast<int>(std::ceil(1.0 / sampling_distance)) + 1;
  }
  static int AngleBins(int angle_steps) { return (angle_steps + 1) / 2; }
  int KeyCount() const { return dist_bins * angle_bins * angle_bins * angle_bins; }

  // The feature in bin units (bin index = floor). False for coincident points.
  bool Features(const Eigen::Vector3f& p1, const Eigen::Vector3f& n1, const Eigen::Vector3f& p2,
                const Eigen::Vector3f& n2, float f[4]) const {
    const Eigen::Vector3f d = p2 - p1;
    const float len = d.norm();
    if (len < 1e-9f) return false;
    const Eigen::Vector3f u = d / len;
    f[0] = len * inv_dist_step;
    f[1] = std::acos(std::clamp(n1.dot(u), -1.0f, 1.0f)) * inv_angle_step;
    f[2] = std::acos(std::clamp(n2.dot(u), -1.0f, 1.0f)) * inv_angle_step;
    f[3] = std::acos(std::clamp(n1.dot(n2), -1.0f, 1.0f)) * inv_angle_step;
    return true;
  }
  int Bin(float v, int bins) const { return std::clamp(static_cast<int>(v), 0, bins - 1); }
  int Key(int d, int a1, int a2, int a3) const {
    return ((d * angle_bins + a1) * angle_bins + a2) * angle_bins + a3;
  }
  int KeyOf(const float f[4]) const {
    return Key(Bin(f[0], dist_bins), Bin(f[1], angle_bins), Bin(f[2], angle_bins),
               Bin(f[3], angle_bins));
  }
};

// The rotation taking unit normal `n` onto +x (Drost's local frame of a reference point).
inline Eigen::Matrix3f AlignToX(const Eigen::Vector3f& n) {
  return Eigen::Quaternionf::FromTwoVectors(n, Eigen::Vector3f::UnitX()).toRotationMatrix();
}

// The angle of the target about the reference's normal, in (-pi, pi]: with the reference moved to
// the origin and its normal onto +x (`align`), the target's angle in the y-z plane. Model and scene
// pair match up to the rotation R_x(alpha_scene - alpha_model).
inline float PairAlpha(const Eigen::Matrix3f& align, const Eigen::Vector3f& p_ref,
                       const Eigen::Vector3f& p_target) {
  const Eigen::Vector3f q = align * (p_target - p_ref);
  return std::atan2(q.z(), q.y());
}

// Model alpha stored in 16 bits: (alpha + pi) / 2pi * 65536.
inline uint16_t EncodeAlpha(float alpha) {
  const float v = (alpha + static_cast<float>(M_PI)) * static_cast<float>(65536.0 / (2 * M_PI));
  return static_cast<uint16_t>(std::clamp(static_cast<int>(v), 0, 65535));
}
inline float DecodeAlpha(uint16_t code) {
  return (code + 0.5f) * static_cast<float>(2 * M_PI / 65536.0) - static_cast<float>(M_PI);
}

}  // namespace vision

#endif  // RECOGNITION_VISION_SHAPE_PPF_FEATURES_H_

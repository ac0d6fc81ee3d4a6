// Point-cloud primitives for the point-pair-feature pipeline: a uniform neighbour grid, voxel
// subsampling (optionally normal-aware), normal estimation and the cloud diameter. Internal to
// vision/shape/; Eigen only, no PCL, so the hot loops inline.
#ifndef RECOGNITION_VISION_SHAPE_CLOUD_OPS_H_
#define RECOGNITION_VISION_SHAPE_CLOUD_OPS_H_

#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "vision/shape/oriented_cloud.h"

namespace vision {

// A uniform grid over a fixed point set for fixed-radius queries.
// Layout: point indices grouped by cell in `order_` (cells in order of first appearance, points in
// input order inside a cell, so results are deterministic); `sorted_` holds the points in that
// order for cache-friendly scans; an open-addressing table maps a packed cell key to its range.
class CloudGrid {
 public:
  CloudGrid() = default;
  // `cell` > 0. The grid keeps a copy of the points.
  CloudGrid(const std::vector<Eigen::Vector3f>& points, float cell);

  // Calls fn(index, point, squared_distance) for every point within `radius` of `q`; `radius` must
  // be <= cell() (only the cells overlapping the query box are visited: 8 when radius <= cell/2).
  template <typename Fn>
  void ForEachWithin(const Eigen::Vector3f& q, float radius, Fn&& fn) const {
    AnyWithin(q, radius, [&](int index, const Eigen::Vector3f& p, float d2) {
      fn(index, p, d2);
      return false;
    });
  }

  // Whether pred(index, point, squared_distance) holds for a point within `radius` (<= cell())
  // of `q`, visiting in ForEachWithin's order; stops at the first that does.
  template <typename Pred>
  bool AnyWithin(const Eigen::Vector3f& q, float radius, Pred&& pred) const {
    if (table_.empty()) return false;
    const float r2 = radius * radius;
    const int x0 = Coord(q.x() - radius), x1 = Coord(q.x() + radius);
    const int y0 = Coord(q.y() - radius), y1 = Coord(q.y() + radius);
    const int z0 = Coord(q.z() - radius), z1 = Coord(q.z() + radius);
    for (int x = x0; x <= x1; ++x) {
      for (int y = y0; y <= y1; ++y) {
        for (int z = z0; z <= z1; ++z) {
          const Slot* slot = Find(Key(x, y, z));
          if (slot == nullptr) continue;
          for (uint32_t i = slot->begin; i < slot->end; ++i) {
            const float d2 = (sorted_[i] - q).squaredNorm();
            if (d2 <= r2 && pred(order_[i], sorted_[i], d2)) return true;
          }
        }
      }
    }
    return false;
  }

  // Index of the nearest point within `radius` (<= cell()), or -1.
  int Nearest(const Eigen::Vector3f& q, float radius, float* squared_distance = nullptr) const;

  float cell() const { return cell_; }
  // Non-empty cells in order of first appearance, each as a range of CellIndices().
  const std::vector<std::pair<uint32_t, uint32_t>>& cells() const { return cells_; }
  const std::vector<int>& CellIndices() const { return order_; }

 private:
  struct Slot {
    uint64_t key = kEmpty;
    uint32_t begin = 0, end = 0;
  };
  static constexpr uint64_t kEmpty = ~uint64_t{0};

  int Coord(float v) const {
    // Clamped so that absurd coordinates alias cells (distances are still checked) instead of
    // overflowing.
    const float c = std::floor(v * inv_cell_);
    return static_cast<int>(std::fmax(-1.0e6f, std::fmin(1.0e6f, c)));
  }
  static uint64_t Key(int x, int y, int z) {
    constexpr uint64_t kMask = (uint64_t{1} << 21) - 1;
    return ((static_cast<uint64_t>(x + (1 << 20)) & kMask) << 42) |
           ((static_cast<uint64_t>(y + (1 << 20)) & kMask) << 21) |
           (static_cast<uint64_t>(z + (1 << 20)) & kMask);
  }
  static uint64_t Hash(uint64_t key) { return key * 0x9E3779B97F4A7C15ull; }
  // An empty table of `capacity` (a power of two) slots holding `keys`, each slot's begin set to
  // its key's position in `keys` (construction only).
  void Resize(uint64_t capacity, const std::vector<uint64_t>& keys);
  const Slot* Find(uint64_t key) const {
    for (uint64_t h = Hash(key) >> shift_;; h = (h + 1) & mask_) {
      const Slot& s = table_[h];
      if (s.key == key) return &s;
      if (s.key == kEmpty) return nullptr;
    }
  }

  float cell_ = 1, inv_cell_ = 1;
  std::vector<Eigen::Vector3f> sorted_;
  std::vector<int> order_;
  std::vector<Slot> table_;
  uint64_t mask_ = 0;
  int shift_ = 64;
  std::vector<std::pair<uint32_t, uint32_t>> cells_;
};

// Voxel subsampling with voxels of edge `voxel`. Inside a voxel, points are grouped by normal: a
// point joins the first group whose mean normal is within `max_normal_angle` (radians) of its own,
// else opens a new group (Hinterstoisser 2016 / Vidal 2018: keeps both sides of thin parts and
// edges, which plain averaging would blur). Each group gives its mean point and unit mean normal.
// Without normals (or with max_normal_angle >= pi) this is plain voxel averaging.
OrientedCloud SubsampleCloud(const OrientedCloud& cloud, float voxel, float max_normal_angle);

enum class NormalOrientation { kAwayFromCentroid, kTowardOrigin };

// Unit normals by PCA over the neighbours within `radius`, oriented as asked. `valid[i]` is false
// where fewer than 3 neighbours exist or the neighbourhood is degenerate (the normal is then zero).
std::vector<Eigen::Vector3f> EstimateNormals(const std::vector<Eigen::Vector3f>& points,
                                             float radius, NormalOrientation orientation,
                                             std::vector<bool>* valid);

// The largest distance between two points, checked from the extreme points along 31 directions
// (up to 62 points) to all points: a tight lower bound (exact for typical shapes) at O(62 n)
// instead of O(n^2).
double CloudDiameter(const std::vector<Eigen::Vector3f>& points);

}  // namespace vision

#endif  // RECOGNITION_VISION_SHAPE_CLOUD_OPS_H_

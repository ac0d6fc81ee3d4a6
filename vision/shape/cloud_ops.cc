#include "vision/shape/cloud_ops.h"

#include <algorithm>
#include <bit>
#include <limits>

#include <Eigen/Eigenvalues>

namespace vision {

CloudGrid::CloudGrid(const std::vector<Eigen::Vector3f>& points, float cell)
    : cell_(cell), inv_cell_(1.0f / cell) {
  if (points.empty()) return;
  // The table grows with the cells (at most an eighth full: short probes for the queries' many
  // empty cells), not with the points. Sized for a cell per point, Mian rs1's 114k points in 3,500
  // cells took a 4 MB table and 15 ms to build where freed memory goes back to the system.
  std::vector<uint64_t> keys;          // per cell, in order of first appearance
  std::vector<uint32_t> counts;        // points per cell, then where the next one goes
  std::vector<uint32_t> cell_of(points.size());
  Resize(16, keys);
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f& p = points[i];
    const uint64_t key = Key(Coord(p.x()), Coord(p.y()), Coord(p.z()));
    uint64_t h = Hash(key) >> shift_;
    while (table_[h].key != key && table_[h].key != kEmpty) h = (h + 1) & mask_;
    if (table_[h].key == kEmpty) {
      table_[h] = {key, static_cast<uint32_t>(keys.size()), 0};  // begin holds the cell's number
      keys.push_back(key);
      counts.push_back(0);
      if (8 * keys.size() > table_.size()) Resize(2 * table_.size(), keys);
      cell_of[i] = static_cast<uint32_t>(keys.size() - 1);
    } else {
      cell_of[i] = table_[h].begin;
    }
    ++counts[cell_of[i]];
  }
  cells_.reserve(keys.size());
  uint32_t offset = 0;
  for (uint32_t count : counts) {
    cells_.emplace_back(offset, offset + count);
    offset += count;
  }
  for (Slot& s : table_) {
    if (s.key == kEmpty) continue;
    const auto [begin, end] = cells_[s.begin];
    s.begin = begin;
    s.end = end;
  }
  sorted_.resize(points.size());
  order_.resize(points.size());
  for (size_t c = 0; c < cells_.size(); ++c) counts[c] = cells_[c].first;  // now fill cursors
  for (size_t i = 0; i < points.size(); ++i) {
    const uint32_t at = counts[cell_of[i]]++;
    sorted_[at] = points[i];
    order_[at] = static_cast<int>(i);
  }
}

void CloudGrid::Resize(uint64_t capacity, const std::vector<uint64_t>& keys) {
  table_.assign(capacity, Slot{});
  mask_ = capacity - 1;
  shift_ = 64 - std::countr_zero(capacity);
  for (size_t c = 0; c < keys.size(); ++c) {
    uint64_t h = Hash(keys[c]) >> shift_;
    while (table_[h].key != kEmpty) h = (h + 1) & mask_;
    table_[h] = {keys[c], static_cast<uint32_t>(c), 0};
  }
}

int CloudGrid::Nearest(const Eigen::Vector3f& q, float radius, float* squared_distance) const {
  int best = -1;
  float best_d2 = std::numeric_limits<float>::max();
  ForEachWithin(q, radius, [&](int index, const Eigen::Vector3f&, float d2) {
    if (d2 < best_d2) {
      best_d2 = d2;
      best = index;
    }
  });
  if (squared_distance != nullptr) *squared_distance = best_d2;
  return best;
}

OrientedCloud SubsampleCloud(const OrientedCloud& cloud, float voxel, float max_normal_angle) {
  OrientedCloud out;
  const bool has_normals = !cloud.normals.empty();
  const CloudGrid grid(cloud.points, voxel);
  const std::vector<int>& indices = grid.CellIndices();
  const float min_cos = std::cos(max_normal_angle);
  struct Group {
    Eigen::Vector3f point_sum, normal_sum;
    int count;
  };
  std::vector<Group> groups;
  for (const auto& [begin, end] : grid.cells()) {
    groups.clear();
    for (uint32_t k = begin; k < end; ++k) {
      const int i = indices[k];
      const Eigen::Vector3f n = has_normals ? cloud.normals[i] : Eigen::Vector3f::Zero();
      Group* target = nullptr;
      if (has_normals && max_normal_angle < static_cast<float>(M_PI)) {
        for (Group& g : groups) {
          // The group's running mean direction; comparing against it rather than the first member
          // keeps the grouping stable along a gently curved surface.
          if (g.normal_sum.dot(n) >= min_cos * g.normal_sum.norm()) {
            target = &g;
            break;
          }
        }
      } else if (!groups.empty()) {
        target = &groups.front();
      }
      if (target == nullptr) {
        groups.push_back({Eigen::Vector3f::Zero(), Eigen::Vector3f::Zero(), 0});
        target = &groups.back();
      }
      target->point_sum += cloud.points[i];
      target->normal_sum += n;
      ++target->count;
    }
    for (const Group& g : groups) {
      if (has_normals) {
        const float norm = g.normal_sum.norm();
        if (norm < 1e-6f) continue;  // opposing normals cancelled: no usable orientation
        out.normals.push_back(g.normal_sum / norm);
      }
      out.points.push_back(g.point_sum / static_cast<float>(g.count));
    }
  }
  return out;
}

std::vector<Eigen::Vector3f> EstimateNormals(const std::vector<Eigen::Vector3f>& points,
                                             float radius, NormalOrientation orientation,
                                             std::vector<bool>* valid) {
  std::vector<Eigen::Vector3f> normals(points.size(), Eigen::Vector3f::Zero());
  valid->assign(points.size(), false);
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : points) centroid += p.cast<double>();
  if (!points.empty()) centroid /= static_cast<double>(points.size());
  const CloudGrid grid(points, radius);
  for (size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Matrix3d sum_sq = Eigen::Matrix3d::Zero();
    int count = 0;
    grid.ForEachWithin(points[i], radius, [&](int, const Eigen::Vector3f& q, float) {
      const Eigen::Vector3d d = (q - points[i]).cast<double>();  // centred on i for precision
      sum += d;
      sum_sq += d * d.transpose();
      ++count;
    });
    if (count < 3) continue;
    const Eigen::Vector3d mean = sum / count;
    const Eigen::Matrix3d cov = sum_sq / count - mean * mean.transpose();
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
    const Eigen::Vector3d ev = solver.eigenvalues();
    // A line (two zero eigenvalues) has no normal.
    if (!(ev(1) > 1e-12 * std::max(1.0, ev(2)))) continue;
    Eigen::Vector3d n = solver.eigenvectors().col(0);
    const Eigen::Vector3d p = points[i].cast<double>();
    const Eigen::Vector3d toward = orientation == NormalOrientation::kTowardOrigin
                                       ? Eigen::Vector3d(-p)
                                       : Eigen::Vector3d(p - centroid);
    if (n.dot(toward) < 0) n = -n;
    normals[i] = n.normalized().cast<float>();
    (*valid)[i] = true;
  }
  return normals;
}

double CloudDiameter(const std::vector<Eigen::Vector3f>& points) {
  if (points.size() < 2) return 0;
  // 31 directions on a golden spiral over a hemisphere (+d and -d share extremes); each gives a
  // min and a max point.
  constexpr int kDirections = 31;
  std::vector<int> candidates;
  for (int k = 0; k < kDirections; ++k) {
    const double z = 1.0 - (k + 0.5) / kDirections;  // upper hemisphere: +-d share extremes
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = k * 2.399963229728653;
    const Eigen::Vector3f d(static_cast<float>(r * std::cos(phi)),
                            static_cast<float>(r * std::sin(phi)), static_cast<float>(z));
    int lo = 0, hi = 0;
    float lo_v = d.dot(points[0]), hi_v = lo_v;
    for (size_t i = 1; i < points.size(); ++i) {
      const float v = d.dot(points[i]);
      if (v < lo_v) lo_v = v, lo = static_cast<int>(i);
      if (v > hi_v) hi_v = v, hi = static_cast<int>(i);
    }
    candidates.push_back(lo);
    candidates.push_back(hi);
  }
  std::sort(candidates.begin(), candidates.end());
  candidates.erase(std::unique(candidates.begin(), candidates.end()), candidates.end());
  double best = 0;
  for (int c : candidates) {
    const Eigen::Vector3d pc = points[c].cast<double>();
    for (const Eigen::Vector3f& p : points) {
      best = std::max(best, (p.cast<double>() - pc).squaredNorm());
    }
  }
  return std::sqrt(best);
}

}  // namespace vision

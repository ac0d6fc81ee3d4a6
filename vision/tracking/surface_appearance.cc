#include "vision/tracking/surface_appearance.h"

#include <algorithm>
#include <cmath>

namespace vision::tracking_internal {
namespace {

// At most this many patch cells over the faces' bounding boxes (so at most this many patches, and
// as many grid steps however a stored CAD model's faces are shaped): a close-up face would
// otherwise be tiled by thousands; the spacing grows instead.
constexpr double kMaxPatches = 400;
constexpr double kNearM = 1e-3;

// How squarely the camera sees the face at `x` (object frame): cos of the angle between its
// outward normal and the direction to the camera; negative from behind.
double Facing(const View& view, const Face& face, const Eigen::Vector3d& x) {
  const Eigen::Vector3d to_camera = view.centre - x;
  const double d = to_camera.norm();
  return d > 0 ? face.normal.dot(to_camera) / d : -1;
}

// Subtracts the mean from `values`; returns their sum of squares after.
double Centre(std::vector<float>* values) {
  double mean = 0;
  for (float v : *values) mean += v;
  mean /= values->size();
  double ss = 0;
  for (float& v : *values) {
    v = static_cast<float>(v - mean);
    ss += static_cast<double>(v) * v;
  }
  return ss;
}

}  // namespace

void SurfaceAppearance::Clear() {
  patches_.clear();
  laid_out_ = false;
}

bool SurfaceAppearance::Sample(const Patch& patch, const View& view, const cv::Mat& gray,
                               const SurfaceAppearanceOptions& options,
                               std::vector<float>* values) {
  const Face& face = view.geometry->faces[patch.face];
  if (!view.front[patch.face] || Facing(view, face, patch.centre) < options.min_cos) return false;
  const Eigen::Vector3d c = view.pose * patch.centre;
  if (c.z() <= kNearM) return false;
  const int own[] = {patch.face};
  if (Hidden(view, patch.centre, Pinhole(*view.camera, c), own)) return false;
  const int n = options.patch_samples;
  const double hi_x = gray.cols - 1.001, hi_y = gray.rows - 1.001;
  values->resize(static_cast<size_t>(n) * n);
  // The grid in the camera frame: the pose is affine, so its steps are too.
  const Eigen::Matrix3d& r = view.pose.rotation();
  const Eigen::Vector3d du = r * patch.du, dv = r * patch.dv;
  const Eigen::Vector3d first = view.pose * patch.origin + 0.5 * (du + dv);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d p = first + i * du + j * dv;
      if (p.z() <= kNearM) return false;
      const Eigen::Vector2d q = view.camera->Project(p);
      if (!(q.x() >= 0 && q.y() >= 0 && q.x() < hi_x && q.y() < hi_y)) return false;
      (*values)[j * n + i] = Bilinear(gray, static_cast<float>(q.x()), static_cast<float>(q.y()));
    }
  }
  return true;
}

void SurfaceAppearance::Store(std::vector<float>* values, double min_contrast, Patch* patch) {
  patch->recorded = true;
  const double ss = Centre(values);
  patch->textured = std::sqrt(ss / values->size()) >= min_contrast;
  patch->values.clear();
  if (!patch->textured) return;
  const double inv = 1 / std::sqrt(ss);
  for (float v : *values) patch->values.push_back(static_cast<float>(v * inv));
}

void SurfaceAppearance::Record(const View& view, const cv::Mat& gray,
                               const SurfaceAppearanceOptions& options) {
  patches_.clear();
  laid_out_ = true;
  const std::vector<Face>& faces = view.geometry->faces;
  const int n = options.patch_samples;
  // The spacing in metres that gives sample_spacing_px at each face's depth now, and each face's
  // bounding box in its plane.
  std::vector<double> spacing(faces.size(), 0);
  std::vector<Eigen::Vector2d> lo(faces.size()), hi(faces.size());
  double cells = 0;
  for (size_t f = 0; f < faces.size(); ++f) {
    if (faces[f].polygon.size() < 3) continue;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (int v : faces[f].vertices) centroid += view.model->points[v];
    centroid /= static_cast<double>(faces[f].vertices.size());
    const double z = std::max((view.pose * centroid).z(), kNearM);
    spacing[f] = options.sample_spacing_px * z / view.camera->fx();
    lo[f] = hi[f] = faces[f].polygon[0];
    for (const Eigen::Vector2d& q : faces[f].polygon) {
      lo[f] = lo[f].cwiseMin(q);
      hi[f] = hi[f].cwiseMax(q);
    }
    const Eigen::Vector2d extent = (hi[f] - lo[f]) / (n * spacing[f]);
    cells += extent.x() * extent.y();
  }
  if (!std::isfinite(cells)) return;
  const double grow = cells > kMaxPatches ? std::sqrt(cells / kMaxPatches) : 1;
  for (size_t f = 0; f < faces.size(); ++f) {
    const Face& face = faces[f];
    if (face.polygon.size() < 3) continue;
    const double s = spacing[f] * grow, side = n * s;
    // Whole patches only, centred on the face's bounding box. A box far longer than wide has
    // no row (or column), whatever the count along it.
    const double cols_d = (hi[f].x() - lo[f].x()) / side, rows_d = (hi[f].y() - lo[f].y()) / side;
    if (!(cols_d >= 1 && rows_d >= 1 && cols_d * rows_d <= kMaxPatches + 1)) continue;
    const int cols = static_cast<int>(cols_d), rows = static_cast<int>(rows_d);
    const Eigen::Vector2d start =
        lo[f] + 0.5 * (hi[f] - lo[f] - Eigen::Vector2d(cols * side, rows * side));
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        const Eigen::Vector2d a = start + Eigen::Vector2d(c * side, r * side);
        const Eigen::Vector2d corners[] = {a, a + Eigen::Vector2d(side, 0),
                                           a + Eigen::Vector2d(0, side),
                                           a + Eigen::Vector2d(side, side)};
        if (!std::all_of(std::begin(corners), std::end(corners),
                         [&](const Eigen::Vector2d& q) { return InsidePolygon(q, face.polygon); })) {
          continue;
        }
        Patch patch;
        patch.face = static_cast<int>(f);
        patch.origin = face.offset * face.normal + a.x() * face.u + a.y() * face.v;
        patch.du = s * face.u;
        patch.dv = s * face.v;
        patch.centre = patch.origin + 0.5 * n * (patch.du + patch.dv);
        patches_.push_back(std::move(patch));
      }
    }
  }
  RecordNew(view, gray, options);
}

void SurfaceAppearance::RecordNew(const View& view, const cv::Mat& gray,
                                  const SurfaceAppearanceOptions& options) {
  for (Patch& patch : patches_) {
    if (patch.recorded || !Sample(patch, view, gray, options, &scratch_)) continue;
    Store(&scratch_, options.min_patch_contrast, &patch);
  }
}

AppearanceMatch SurfaceAppearance::Compare(const View& view, const cv::Mat& gray,
                                           const SurfaceAppearanceOptions& options) const {
  AppearanceMatch match;
  for (const Patch& patch : patches_) {
    if (!patch.textured || !Sample(patch, view, gray, options, &scratch_)) continue;
    ++match.compared;
    const double ss = Centre(&scratch_);
    double dot = 0;
    for (size_t k = 0; k < scratch_.size(); ++k) dot += scratch_[k] * patch.values[k];
    if (ss > 0 && dot / std::sqrt(ss) >= options.min_ncc) ++match.agreeing;
  }
  return match;
}

}  // namespace vision::tracking_internal

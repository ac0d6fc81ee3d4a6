// The CAD model's geometry as the tracking code uses it (faces with their planes, creased edges),
// the model seen from one pose by one camera, and hidden-surface tests on it. Internal to
// vision/tracking: the edge tracker and the surface appearance share it.
#ifndef RECOGNITION_VISION_TRACKING_MODEL_VIEW_H_
#define RECOGNITION_VISION_TRACKING_MODEL_VIEW_H_

#include <cstdint>
#include <span>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core/mat.hpp>

#include "vision/geometry/pinhole_camera.h"
#include "vision/geometry/se3.h"
#include "vision/tracking/cad_model.h"

namespace vision::tracking_internal {

// ---- Pose-independent geometry of the model.

struct Face {
  Eigen::Vector3d normal;                // unit, outward, object frame
  double offset = 0;                     // normal . x on the plane
  Eigen::Vector3d u, v;                  // orthonormal basis of the plane
  std::vector<Eigen::Vector2d> polygon;  // the vertices in (u, v)
  std::vector<int> vertices;
};

struct Edge {
  int a = 0, b = 0;        // model points, a < b: the normal's orientation follows a -> b
  std::vector<int> faces;  // the faces it borders; empty for a free line
};

struct Geometry {
  std::vector<Face> faces;
  std::vector<Edge> edges;  // creases and free lines; none between coplanar faces
};

// `model`'s indices must be valid (as ParseCao guarantees).
Geometry BuildGeometry(const CadModel& model);

// Even-odd rule; false for fewer than 3 vertices.
bool InsidePolygon(const Eigen::Vector2d& q, const std::vector<Eigen::Vector2d>& polygon);

// Pixel of a camera-frame point without lens distortion: clipping and visibility work on straight
// lines; the distorted pixel is only needed where the image is read.
inline Eigen::Vector2d Pinhole(const PinholeCamera& c, const Eigen::Vector3d& p) {
  return {c.fx() * p.x() / p.z() + c.cx(), c.fy() * p.y() / p.z() + c.cy()};
}

// ---- The model seen at one pose, by one (pyramid level's) camera.

struct View {
  const Geometry* geometry = nullptr;
  const CadModel* model = nullptr;
  const PinholeCamera* camera = nullptr;
  SE3 pose;
  Eigen::Vector3d centre;              // the camera centre in the object frame
  std::vector<uint8_t> front;          // per face: the camera sees its outer side
  std::vector<Eigen::Vector4d> boxes;  // per face: pinhole-pixel bounds (x0, y0, x1, y1)
};

// Fills `view` (reusing its buffers); `g` and `model` must outlive it.
void BuildView(const Geometry& g, const CadModel& model, const PinholeCamera& camera,
               const SE3& pose, View* view);

// Whether a face other than `own_faces` lies strictly between the camera and the object-frame
// point `x` (whose pinhole pixel is `pixel`). Hidden-line removal by ray casting: the models
// tracked here have tens of faces, so testing the ray against every face (after a bounding-box
// reject) costs a few microseconds a frame; a z-buffer would cost a raster pass over the object's
// image area each pose and quantise depth at the very silhouettes the tracker needs.
bool Hidden(const View& view, const Eigen::Vector3d& x, const Eigen::Vector2d& pixel,
            std::span<const int> own_faces);

// Bilinear sample of an 8-bit image; (x, y) must lie in [0, cols - 1) x [0, rows - 1).
inline float Bilinear(const cv::Mat& img, float x, float y) {
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const float fx = x - x0, fy = y - y0;
  const uint8_t* r0 = img.ptr<uint8_t>(y0) + x0;
  const uint8_t* r1 = r0 + img.step[0];
  const float top = r0[0] + fx * (r0[1] - r0[0]);
  const float bottom = r1[0] + fx * (r1[1] - r1[0]);
  return top + fy * (bottom - top);
}

}  // namespace vision::tracking_internal

#endif  // RECOGNITION_VISION_TRACKING_MODEL_VIEW_H_

#include "vision/tracking/model_view.h"

#include <algorithm>
#include <array>
#include <limits>
#include <utility>

#include <Eigen/Geometry>

namespace vision::tracking_internal {

Geometry BuildGeometry(const CadModel& model) {
  Geometry g;
  for (const std::vector<int>& vertices : model.faces) {
    Face f;
    f.vertices = vertices;
    Eigen::Vector3d newell = Eigen::Vector3d::Zero(), centroid = Eigen::Vector3d::Zero();
    for (size_t i = 0; i < vertices.size(); ++i) {
      const Eigen::Vector3d& p = model.points[vertices[i]];
      newell += p.cross(model.points[vertices[(i + 1) % vertices.size()]]);
      centroid += p / static_cast<double>(vertices.size());
    }
    f.normal = newell.normalized();
    f.offset = f.normal.dot(centroid);
    f.u = f.normal.unitOrthogonal();
    f.v = f.normal.cross(f.u);
    for (int i : vertices)
      f.polygon.emplace_back(f.u.dot(model.points[i]), f.v.dot(model.points[i]));
    g.faces.push_back(std::move(f));
  }
  // Faces of each edge, by a sorted list of (edge, face).
  std::vector<std::pair<std::array<int, 2>, int>> borders;
  for (int fi = 0; fi < static_cast<int>(model.faces.size()); ++fi) {
    const std::vector<int>& v = model.faces[fi];
    for (size_t i = 0; i < v.size(); ++i) {
      const int a = v[i], b = v[(i + 1) % v.size()];
      borders.push_back({{std::min(a, b), std::max(a, b)}, fi});
    }
  }
  std::sort(borders.begin(), borders.end());
  for (const std::array<int, 2>& key : CadEdges(model)) {
    Edge e;
    e.a = key[0];
    e.b = key[1];
    auto it = std::lower_bound(borders.begin(), borders.end(), std::make_pair(key, -1));
    for (; it != borders.end() && it->first == key; ++it) e.faces.push_back(it->second);
    // Between two coplanar faces (a triangulated polygon) there is no crease to see.
    if (e.faces.size() == 2 &&
        g.faces[e.faces[0]].normal.dot(g.faces[e.faces[1]].normal) > 1 - 1e-9) {
      continue;
    }
    g.edges.push_back(std::move(e));
  }
  return g;
}

bool InsidePolygon(const Eigen::Vector2d& q, const std::vector<Eigen::Vector2d>& polygon) {
  bool inside = false;
  if (polygon.size() < 3) return false;
  for (size_t i = 0, j = polygon.size() - 1; i < polygon.size(); j = i++) {
    const Eigen::Vector2d& a = polygon[i];
    const Eigen::Vector2d& b = polygon[j];
    if ((a.y() > q.y()) != (b.y() > q.y()) &&
        q.x() < (b.x() - a.x()) * (q.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      inside = !inside;
    }
  }
  return inside;
}

void BuildView(const Geometry& g, const CadModel& model, const PinholeCamera& camera,
               const SE3& pose, View* view) {
  view->geometry = &g;
  view->model = &model;
  view->camera = &camera;
  view->pose = pose;
  view->centre = -(pose.rotation().transpose() * pose.translation());
  view->front.resize(g.faces.size());
  view->boxes.resize(g.faces.size());
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (size_t f = 0; f < g.faces.size(); ++f) {
    const Face& face = g.faces[f];
    view->front[f] = face.normal.dot(view->centre) > face.offset;
    // A face reaching behind the camera has no finite image bounds: it may cover any pixel.
    Eigen::Vector4d box(kInf, kInf, -kInf, -kInf);
    for (int i : face.vertices) {
      const Eigen::Vector3d p = pose * model.points[i];
      if (p.z() <= 1e-9) {
        box = Eigen::Vector4d(-kInf, -kInf, kInf, kInf);
        break;
      }
      const Eigen::Vector2d q = Pinhole(camera, p);
      box = Eigen::Vector4d(std::min(box[0], q.x()), std::min(box[1], q.y()),
                            std::max(box[2], q.x()), std::max(box[3], q.y()));
    }
    view->boxes[f] = box + Eigen::Vector4d(-1, -1, 1, 1);
  }
}

bool Hidden(const View& view, const Eigen::Vector3d& x, const Eigen::Vector2d& pixel,
            std::span<const int> own_faces) {
  const std::vector<Face>& faces = view.geometry->faces;
  const Eigen::Vector3d d = x - view.centre;
  for (int f = 0; f < static_cast<int>(faces.size()); ++f) {
    const Eigen::Vector4d& box = view.boxes[f];
    if (pixel.x() < box[0] || pixel.y() < box[1] || pixel.x() > box[2] || pixel.y() > box[3]) {
      continue;
    }
    if (std::find(own_faces.begin(), own_faces.end(), f) != own_faces.end()) continue;
    const Face& face = faces[f];
    const double denom = face.normal.dot(d);
    if (denom == 0) continue;
    const double s = (face.offset - face.normal.dot(view.centre)) / denom;
    // Only a plane strictly between the camera and the point hides it; a face through the point
    // itself (a corner's neighbour) does not.
    if (!(s > 0 && s < 1 - 1e-7)) continue;
    const Eigen::Vector3d h = view.centre + s * d;
    if (InsidePolygon(Eigen::Vector2d(face.u.dot(h), face.v.dot(h)), face.polygon)) return true;
  }
  return false;
}

}  // namespace vision::tracking_internal

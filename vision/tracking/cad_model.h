// The CAD model an edge tracker follows: vertices, polygonal faces and free-standing lines, read from
// ViSP's .cao format (the format of ../shared/data/tracking and of ViSP's tutorials).
#ifndef RECOGNITION_VISION_TRACKING_CAD_MODEL_H_
#define RECOGNITION_VISION_TRACKING_CAD_MODEL_H_

#include <array>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace vision {

struct CadModel {
  std::vector<Eigen::Vector3d> points;  // object frame, metres
  // Closed polygons as vertex indices, ordered so that the normal (right-hand rule) points out of
  // the object, as ViSP requires; they hide what lies behind them and give their edges.
  std::vector<std::vector<int>> faces;
  // Edges not on any face (a .cao's "3D lines" no face uses): always tracked when in front.
  std::vector<std::array<int, 2>> lines;
};

// Limits on what a .cao may declare; every count in the file is checked against them (and against
// the bytes left) before anything is allocated.
struct CaoLimits {
  int max_points = 100000;
  int max_faces = 100000;
  int max_lines = 100000;
  int max_face_vertices = 1000;
};

// Parses a ViSP .cao (version V1; "# comments"; points, lines, faces from lines, faces from points).
// INVALID_ARGUMENT, naming the line, for anything malformed: a missing or absurd count, an index out of
// range, a non-finite coordinate, a face of fewer than 3 vertices, truncation; and for what the tracker
// does not follow (cylinders, circles, "load" of other files), rather than silently ignoring it.
absl::StatusOr<CadModel> ParseCao(std::string_view text, const CaoLimits& limits = {});

// Unique undirected edges of every face plus the free lines, as vertex index pairs (smaller first).
std::vector<std::array<int, 2>> CadEdges(const CadModel& model);

// Whether a picture tied to `model` by 4 of its pixels (`image_points`, x right and y down) and the
// CAD points they show (`cad_points`, in the same order) shows the outside of a face: a face of the
// model must hold the 4 CAD points (on its plane within 1 % of their extent) with its outward
// normal (right-hand rule) towards whoever sees the picture. The tracker culls a face turned away,
// so a picture of its back would be found by recognition and never tracked. OK for a model without
// faces; INVALID_ARGUMENT, naming the face, otherwise. The points must be finite, 4 coplanar CAD
// points in general position (as PlanarObjectFrame::Create checks).
absl::Status CheckPictureOnFace(const CadModel& model,
                                const std::array<Eigen::Vector2d, 4>& image_points,
                                const std::array<Eigen::Vector3d, 4>& cad_points);

}  // namespace vision

#endif  // RECOGNITION_VISION_TRACKING_CAD_MODEL_H_

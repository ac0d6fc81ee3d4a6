#include "vision/tracking/cad_model.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <string>
#include <utility>

#include <Eigen/Geometry>

#include "absl/strings/str_cat.h"
#include "vision/tracking/model_view.h"

namespace vision {
namespace {

// The .cao grammar is line based (ViSP reads each record and skips the rest of its line): one
// record a line, "#" to the end of the line is a comment, blank lines are ignored. Trailing
// `key=value` tokens (ViSP's name=..., useLod=..., minLineLengthThreshold=...) carry only display
// and level-of-detail settings, so they are accepted and dropped.
class CaoReader {
 public:
  explicit CaoReader(std::string_view text) : text_(text) {}

  // Moves to the next line holding a value; false at the end of the text.
  bool Next() {
    while (pos_ < text_.size()) {
      const size_t end = std::min(text_.find('\n', pos_), text_.size());
      std::string_view line = text_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++line_number_;
      line = line.substr(0, std::min(line.find('#'), line.size()));
      Split(line);
      if (!values_.empty()) return true;
    }
    values_.clear();
    return false;
  }

  const std::vector<std::string_view>& values() const { return values_; }
  int line_number() const { return line_number_; }
  // Bytes after the current line: a bound on how many further records can exist.
  size_t bytes_left() const { return pos_ < text_.size() ? text_.size() - pos_ : 0; }

  absl::Status Error(std::string_view why) const {
    return absl::InvalidArgumentError(
        absl::StrCat(".cao line ", line_number_, ": ", std::string(why)));
  }
  absl::Status EndError(std::string_view expected) const {
    return absl::InvalidArgumentError(absl::StrCat(".cao ends early (after line ", line_number_,
                                                   "): expected ", std::string(expected)));
  }

 private:
  void Split(std::string_view line) {
    values_.clear();
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && IsSpace(line[i])) ++i;
      size_t j = i;
      while (j < line.size() && !IsSpace(line[j])) ++j;
      if (j > i) {
        const std::string_view token = line.substr(i, j - i);
        const size_t eq = token.find('=');
        if (eq == std::string_view::npos || eq == 0) values_.push_back(token);
      }
      i = j;
    }
  }
  static bool IsSpace(char c) {
    return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
  }

  std::string_view text_;
  size_t pos_ = 0;
  int line_number_ = 0;
  std::vector<std::string_view> values_;
};

bool ParseInt(std::string_view token, int64_t* out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), *out);
  return ec == std::errc() && end == token.data() + token.size();
}

bool ParseDouble(std::string_view token, double* out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), *out);
  return ec == std::errc() && end == token.data() + token.size() && std::isfinite(*out);
}

std::string Quote(std::string_view token) {
  constexpr size_t kShown = 32;  // hostile tokens can be long
  return absl::StrCat("'", std::string(token.substr(0, kShown)),
                      token.size() > kShown ? "...'" : "'");
}

// Reads the count line of a section. `min_record_bytes` is the shortest text one record can take
// ("0 0 0\n" for a point), so a count the remaining bytes cannot hold is refused before any
// allocation.
absl::StatusOr<int> ReadCount(CaoReader& reader, std::string_view what, int limit,
                              size_t min_record_bytes) {
  if (!reader.Next()) return reader.EndError(absl::StrCat("the number of ", std::string(what)));
  const auto& v = reader.values();
  int64_t count = 0;
  if (v.size() != 1 || !ParseInt(v[0], &count)) {
    return reader.Error(absl::StrCat("expected the number of ", std::string(what),
                                     " alone on its line, found ", Quote(v[0])));
  }
  if (count < 0) return reader.Error(absl::StrCat("negative number of ", std::string(what)));
  if (count > limit) {
    return reader.Error(
        absl::StrCat(count, " ", std::string(what), " exceed the limit of ", limit));
  }
  if (static_cast<uint64_t>(count) * min_record_bytes > reader.bytes_left() + 1) {
    return reader.Error(absl::StrCat(count, " ", std::string(what), " cannot fit in the ",
                                     reader.bytes_left(), " bytes left"));
  }
  return static_cast<int>(count);
}

absl::StatusOr<int> ParseIndex(const CaoReader& reader, std::string_view token, int size,
                               std::string_view what) {
  int64_t index = 0;
  if (!ParseInt(token, &index)) return reader.Error(absl::StrCat("bad index ", Quote(token)));
  if (index < 0 || index >= size) {
    return reader.Error(
        absl::StrCat(std::string(what), " index ", index, " out of range [0, ", size, ")"));
  }
  return static_cast<int>(index);
}

// The record's leading vertex count n of a face, checked against the tokens on the line.
absl::StatusOr<int> ReadFaceSize(const CaoReader& reader, const CaoLimits& limits) {
  const auto& v = reader.values();
  int64_t n = 0;
  if (!ParseInt(v[0], &n)) return reader.Error(absl::StrCat("bad face size ", Quote(v[0])));
  if (n < 3) return reader.Error(absl::StrCat("a face needs at least 3 sides, this one has ", n));
  if (n > limits.max_face_vertices) {
    return reader.Error(
        absl::StrCat("a face of ", n, " sides exceeds the limit of ", limits.max_face_vertices));
  }
  if (v.size() != static_cast<size_t>(n) + 1) {
    return reader.Error(
        absl::StrCat("a face of ", n, " sides needs ", n, " indices, found ", v.size() - 1));
  }
  return static_cast<int>(n);
}

// A face must be a simple loop of distinct vertices with a non-zero area (its normal decides what
// it hides).
absl::Status CheckFace(const CaoReader& reader, const std::vector<Eigen::Vector3d>& points,
                       const std::vector<int>& face, std::vector<int>& scratch) {
  scratch.assign(face.begin(), face.end());
  std::sort(scratch.begin(), scratch.end());
  if (std::adjacent_find(scratch.begin(), scratch.end()) != scratch.end()) {
    return reader.Error("a face visits a vertex twice");
  }
  // Newell's sum is twice the vector area; relative to the face's extent, since collinear
  // vertices leave only rounding.
  Eigen::Vector3d newell = Eigen::Vector3d::Zero();
  double extent2 = 0;
  for (size_t i = 0; i < face.size(); ++i) {
    const Eigen::Vector3d a = points[face[i]] - points[face[0]];
    const Eigen::Vector3d b = points[face[(i + 1) % face.size()]] - points[face[0]];
    newell += a.cross(b);
    extent2 = std::max(extent2, a.squaredNorm());
  }
  if (!(newell.norm() > 1e-12 * extent2)) return reader.Error("a face has zero area");
  return absl::OkStatus();
}

// Chains a face given as line indices into a vertex loop, starting along the first line as ViSP
// does (so its first line's direction sets the orientation). Each vertex of a simple loop touches
// exactly two of the face's lines; anything else is refused. O(n log n) for n lines.
absl::Status ChainLines(const CaoReader& reader, const std::vector<std::array<int, 2>>& lines,
                        const std::vector<int>& face_lines, std::vector<int>* loop,
                        std::vector<std::pair<int, int>>& ends) {
  const int n = static_cast<int>(face_lines.size());
  ends.clear();
  for (int k = 0; k < n; ++k) {
    ends.emplace_back(lines[face_lines[k]][0], k);
    ends.emplace_back(lines[face_lines[k]][1], k);
  }
  std::sort(ends.begin(), ends.end());
  for (int i = 0; i < 2 * n; i += 2) {
    const bool pair = ends[i].first == ends[i + 1].first;
    const bool third = i + 2 < 2 * n && ends[i + 2].first == ends[i].first;
    if (!pair || third) return reader.Error("the lines of a face do not form one closed loop");
  }
  // The other line at `vertex` than `from`.
  auto next_line = [&](int vertex, int from) {
    const auto it = std::lower_bound(ends.begin(), ends.end(), std::make_pair(vertex, -1));
    return it->second == from ? (it + 1)->second : it->second;
  };
  loop->clear();
  int line = 0;
  int vertex = lines[face_lines[0]][0];
  for (int k = 0; k < n; ++k) {
    loop->push_back(vertex);
    const auto& ab = lines[face_lines[line]];
    vertex = ab[0] == vertex ? ab[1] : ab[0];
    line = next_line(vertex, line);
    // Back at the first line before using them all: the lines make several loops.
    if ((line == 0) != (k == n - 1)) {
      return reader.Error("the lines of a face do not form one closed loop");
    }
  }
  return absl::OkStatus();
}

// Reads an optional trailing section (cylinders, circles) that the tracker cannot follow: absent
// (old files end after the faces) or empty is fine, anything else is refused. True when present.
absl::StatusOr<bool> ReadUnsupported(CaoReader& reader, std::string_view what) {
  if (!reader.Next()) return false;
  const auto& v = reader.values();
  int64_t count = 0;
  if (v.size() != 1 || !ParseInt(v[0], &count) || count < 0) {
    return reader.Error(
        absl::StrCat("expected the number of ", std::string(what), ", found ", Quote(v[0])));
  }
  if (count > 0) {
    return reader.Error(absl::StrCat(count, " ", std::string(what),
                                     ": the edge tracker follows polygons and lines only"));
  }
  return true;
}

}  // namespace

absl::StatusOr<CadModel> ParseCao(std::string_view text, const CaoLimits& limits) {
  CaoReader reader(text);
  if (!reader.Next()) return reader.EndError("the V1 header");
  if (reader.values().size() != 1 || reader.values()[0] != "V1") {
    return reader.Error(absl::StrCat("expected the header V1, found ", Quote(reader.values()[0])));
  }

  CadModel model;
  // Points: "x y z".
  auto count = ReadCount(reader, "points", limits.max_points, 6);
  if (!count.ok()) {
    const std::string_view first = reader.values().empty() ? "" : reader.values()[0];
    if (first.substr(0, 4) == "load" || first.substr(0, 4) == "Load") {
      return reader.Error("load(...) of other .cao files is not followed by this tracker");
    }
    return count.status();
  }
  model.points.reserve(*count);
  for (int k = 0; k < *count; ++k) {
    if (!reader.Next()) return reader.EndError(absl::StrCat("point ", k));
    const auto& v = reader.values();
    Eigen::Vector3d p;
    if (v.size() != 3) return reader.Error(absl::StrCat("a point needs x y z, found ", v.size()));
    for (int i = 0; i < 3; ++i) {
      if (!ParseDouble(v[i], &p[i])) {
        return reader.Error(absl::StrCat("bad or non-finite coordinate ", Quote(v[i])));
      }
    }
    model.points.push_back(p);
  }
  const int num_points = static_cast<int>(model.points.size());

  // 3D lines: "i j".
  count = ReadCount(reader, "lines", limits.max_lines, 4);
  if (!count.ok()) return count.status();
  std::vector<std::array<int, 2>> lines;
  lines.reserve(*count);
  for (int k = 0; k < *count; ++k) {
    if (!reader.Next()) return reader.EndError(absl::StrCat("line ", k));
    const auto& v = reader.values();
    if (v.size() != 2)
      return reader.Error(absl::StrCat("a line needs 2 indices, found ", v.size()));
    std::array<int, 2> line;
    for (int i = 0; i < 2; ++i) {
      const auto index = ParseIndex(reader, v[i], num_points, "point");
      if (!index.ok()) return index.status();
      line[i] = *index;
    }
    if (line[0] == line[1]) return reader.Error("a line joins a point to itself");
    lines.push_back(line);
  }
  const int num_lines = static_cast<int>(lines.size());

  std::vector<int> indices, scratch;
  std::vector<std::pair<int, int>> ends;
  std::vector<bool> line_in_face(num_lines, false);
  // Faces from lines: "n l1 ... ln", each face needing at least "3 0 1 2\n".
  count = ReadCount(reader, "faces from lines", limits.max_faces, 8);
  if (!count.ok()) return count.status();
  model.faces.reserve(*count);
  for (int k = 0; k < *count; ++k) {
    if (!reader.Next()) return reader.EndError(absl::StrCat("face from lines ", k));
    const auto n = ReadFaceSize(reader, limits);
    if (!n.ok()) return n.status();
    indices.clear();
    for (int i = 1; i <= *n; ++i) {
      const auto index = ParseIndex(reader, reader.values()[i], num_lines, "line");
      if (!index.ok()) return index.status();
      indices.push_back(*index);
      line_in_face[*index] = true;
    }
    std::vector<int> face;
    if (absl::Status s = ChainLines(reader, lines, indices, &face, ends); !s.ok()) return s;
    if (absl::Status s = CheckFace(reader, model.points, face, scratch); !s.ok()) return s;
    model.faces.push_back(std::move(face));
  }

  // Faces from points: "n p1 ... pn".
  const int faces_left = limits.max_faces - static_cast<int>(model.faces.size());
  count = ReadCount(reader, "faces from points", faces_left, 8);
  if (!count.ok()) return count.status();
  model.faces.reserve(model.faces.size() + *count);
  for (int k = 0; k < *count; ++k) {
    if (!reader.Next()) return reader.EndError(absl::StrCat("face from points ", k));
    const auto n = ReadFaceSize(reader, limits);
    if (!n.ok()) return n.status();
    std::vector<int> face;
    face.reserve(*n);
    for (int i = 1; i <= *n; ++i) {
      const auto index = ParseIndex(reader, reader.values()[i], num_points, "point");
      if (!index.ok()) return index.status();
      face.push_back(*index);
    }
    if (absl::Status s = CheckFace(reader, model.points, face, scratch); !s.ok()) return s;
    model.faces.push_back(std::move(face));
  }

  auto cylinders = ReadUnsupported(reader, "cylinders");
  if (!cylinders.ok()) return cylinders.status();
  if (*cylinders) {
    auto circles = ReadUnsupported(reader, "circles");
    if (!circles.ok()) return circles.status();
    if (*circles && reader.Next()) {
      return reader.Error(
          absl::StrCat("unexpected ", Quote(reader.values()[0]), " after the circles"));
    }
  }

  // Lines no face uses are tracked on their own; a line that repeats a face's edge adds nothing.
  const std::vector<std::array<int, 2>> face_edges = CadEdges(model);
  for (int k = 0; k < num_lines; ++k) {
    if (line_in_face[k]) continue;
    const std::array<int, 2> key = {std::min(lines[k][0], lines[k][1]),
                                    std::max(lines[k][0], lines[k][1])};
    if (!std::binary_search(face_edges.begin(), face_edges.end(), key)) {
      model.lines.push_back(lines[k]);
    }
  }
  return model;
}

std::vector<std::array<int, 2>> CadEdges(const CadModel& model) {
  std::vector<std::array<int, 2>> edges;
  for (const std::vector<int>& face : model.faces) {
    for (size_t i = 0; i < face.size(); ++i) {
      const int a = face[i], b = face[(i + 1) % face.size()];
      edges.push_back({std::min(a, b), std::max(a, b)});
    }
  }
  for (const auto& line : model.lines) {
    edges.push_back({std::min(line[0], line[1]), std::max(line[0], line[1])});
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  return edges;
}

absl::Status CheckPictureOnFace(const CadModel& model,
                                const std::array<Eigen::Vector2d, 4>& image_points,
                                const std::array<Eigen::Vector3d, 4>& cad_points) {
  if (model.faces.empty()) return absl::OkStatus();
  // Seen from the viewer, the CAD points turn as the image points do. With y down, a positive
  // shoelace sum turns clockwise on the screen, and a polygon turning clockwise to its viewer has
  // its right-hand normal pointing away from them.
  double shoelace = 0;
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d& p = image_points[i];
    const Eigen::Vector2d& q = image_points[(i + 1) % 4];
    shoelace += p.x() * q.y() - q.x() * p.y();
  }
  Eigen::Vector3d newell = Eigen::Vector3d::Zero();  // twice the vector area, right-hand rule
  double extent = 0;
  for (int i = 0; i < 4; ++i) {
    newell += cad_points[i].cross(cad_points[(i + 1) % 4]);
    for (int j = 0; j < i; ++j) extent = std::max(extent, (cad_points[i] - cad_points[j]).norm());
  }
  const Eigen::Vector3d towards_viewer = (shoelace > 0 ? -1.0 : 1.0) * newell.normalized();
  const std::vector<tracking_internal::Face> faces = tracking_internal::BuildGeometry(model).faces;
  int back = -1;
  for (size_t f = 0; f < faces.size(); ++f) {
    bool on_plane = true;
    for (const Eigen::Vector3d& x : cad_points) {
      on_plane = on_plane && std::abs(faces[f].normal.dot(x) - faces[f].offset) <= 0.01 * extent;
    }
    if (!on_plane) continue;
    if (faces[f].normal.dot(towards_viewer) > 0) return absl::OkStatus();
    back = static_cast<int>(f);
  }
  if (back < 0) {
    return absl::InvalidArgumentError(
        "the 4 CAD points of the picture lie on no face of the CAD model (within 1 % of their "
        "extent): the tracker follows the picture's object by the model's faces");
  }
  std::string vertices;
  for (int v : model.faces[back]) absl::StrAppend(&vertices, vertices.empty() ? "" : " ", v);
  return absl::InvalidArgumentError(absl::StrCat(
      "the picture shows the back of CAD face ", back, " (vertices ", vertices,
      "): its outward normal (right-hand rule on its vertex order) points into the picture, so "
      "the tracker would cull it; list that face's vertices the other way round in the model, or "
      "check the order of the image and CAD points"));
}

}  // namespace vision

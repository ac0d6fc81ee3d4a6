#include "vision/io/camera_file.h"

#include <charconv>
#include <cmath>
#include <exception>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <system_error>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace vision {
namespace {

constexpr size_t kMaxFileBytes = 1 << 20;
constexpr int kMaxImageSide = 1 << 16;
// Nothing a camera file holds has more entries; a larger declared matrix is refused before reading.
constexpr int kMaxMatrixEntries = 64;

absl::Status Invalid(absl::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat("camera file: ", what));
}

std::string_view Trim(std::string_view s) {
  const auto space = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
  while (!s.empty() && space(s.front())) s.remove_prefix(1);
  while (!s.empty() && space(s.back())) s.remove_suffix(1);
  return s;
}

// Checks what both formats share, so each reader only has to find the numbers.
absl::StatusOr<CameraFile> Validate(CameraFile camera) {
  if (!std::isfinite(camera.fx) || !std::isfinite(camera.fy) || camera.fx <= 0 || camera.fy <= 0) {
    return Invalid(absl::StrCat("focal lengths must be finite and positive (fx ", camera.fx,
                                ", fy ", camera.fy, ")"));
  }
  if (!std::isfinite(camera.cx) || !std::isfinite(camera.cy)) {
    return Invalid("principal point is not finite");
  }
  for (double d : camera.distortion) {
    if (!std::isfinite(d)) return Invalid("a distortion coefficient is not finite");
  }
  const size_t n = camera.distortion.size();
  if (n == 8 || n == 12 || n == 14) {
    // OpenCV's rational / thin-prism / tilted models: dropping their extra terms would silently
    // move every pixel, so they are refused rather than truncated.
    return Invalid(absl::StrCat(n,
                                " distortion coefficients (OpenCV's rational, thin-prism or "
                                "tilted model) are not supported; only k1 k2 p1 p2 [k3]"));
  }
  if (n != 0 && n != 4 && n != 5) {
    return Invalid(absl::StrCat(n, " distortion coefficients; expected 4 or 5 (k1 k2 p1 p2 [k3])"));
  }
  if (camera.width < 0 || camera.height < 0 || camera.width > kMaxImageSide ||
      camera.height > kMaxImageSide) {
    return Invalid(absl::StrCat("image size ", camera.width, "x", camera.height, " out of range"));
  }
  return camera;
}

// ---- OpenCV FileStorage (YAML, XML, JSON) ----

struct NumberMatrix {
  int rows = 0, cols = 0;
  std::vector<double> values;  // row-major
};

absl::StatusOr<double> ReadNumber(const cv::FileNode& node, absl::string_view what) {
  if (!node.isInt() && !node.isReal()) return Invalid(absl::StrCat(what, " holds a non-number"));
  return static_cast<double>(node);
}

absl::StatusOr<int> ReadSize(const cv::FileNode& node, absl::string_view what, int max) {
  if (!node.isInt()) return Invalid(absl::StrCat(what, " is not an integer"));
  const int value = static_cast<int>(node);
  if (value <= 0 || value > max) return Invalid(absl::StrCat(what, " = ", value, " out of range"));
  return value;
}

// Reads a matrix node as cv::FileStorage writes it ({rows, cols, dt, data}, the same map ROS's
// camera_info YAML has) or a flat sequence (one row). The declared size is checked against the
// data actually present instead of letting cv::Mat allocate what a hostile header claims.
absl::StatusOr<NumberMatrix> ReadMatrix(const cv::FileNode& node, absl::string_view what) {
  NumberMatrix m;
  cv::FileNode data = node;
  if (node.isMap()) {
    auto rows = ReadSize(node["rows"], absl::StrCat(what, ".rows"), kMaxMatrixEntries);
    if (!rows.ok()) return rows.status();
    auto cols = ReadSize(node["cols"], absl::StrCat(what, ".cols"), kMaxMatrixEntries);
    if (!cols.ok()) return cols.status();
    m.rows = *rows;
    m.cols = *cols;
    data = node["data"];
    if (!data.isSeq()) return Invalid(absl::StrCat(what, " has no data sequence"));
    if (static_cast<int64_t>(data.size()) != int64_t{m.rows} * m.cols) {
      return Invalid(absl::StrCat(what, " declares ", m.rows, "x", m.cols, " but holds ",
                                  data.size(), " values"));
    }
  } else if (node.isSeq()) {
    if (data.size() == 0 || data.size() > kMaxMatrixEntries) {
      return Invalid(absl::StrCat(what, " has ", data.size(), " values"));
    }
    m.rows = 1;
    m.cols = static_cast<int>(data.size());
  } else {
    return Invalid(absl::StrCat(what, " is neither a matrix nor a sequence"));
  }
  m.values.reserve(data.size());
  for (cv::FileNodeIterator it = data.begin(); it != data.end(); ++it) {
    auto value = ReadNumber(*it, what);
    if (!value.ok()) return value.status();
    m.values.push_back(*value);
  }
  return m;
}

// The first of `keys` present at the top level (OpenCV's calibration sample writes camera_matrix,
// its calibration tutorial Camera_Matrix).
cv::FileNode FindKey(const cv::FileStorage& fs, std::initializer_list<const char*> keys) {
  for (const char* key : keys) {
    cv::FileNode node = fs[key];
    if (!node.empty()) return node;
  }
  return cv::FileNode();
}

// `text` is trimmed and not empty.
absl::StatusOr<CameraFile> ParseFileStorage(std::string_view text) {
  std::string storage;
  if (text.front() == '<') {
    // OpenCV 4.6's XML reader reads past the end of a buffer that stops inside a tag (after
    // `type_id=`, for one: it crashes). A complete file ends with its root's closing tag, and
    // fuzzing this reader with that check in front found no other crash.
    constexpr std::string_view kRootEnd = "</opencv_storage>";
    if (text.size() < kRootEnd.size() || text.substr(text.size() - kRootEnd.size()) != kRootEnd) {
      return Invalid("OpenCV XML does not end with </opencv_storage> (truncated?)");
    }
  } else if (text.front() != '{' && text.substr(0, 5) != "%YAML") {
    // In memory FileStorage recognises YAML only by its "%YAML" header (FORMAT_YAML does not
    // help), and ROS's camera_info files have none.
    storage = "%YAML:1.0\n";
  }
  storage.append(text);
  cv::FileStorage fs;
  if (!fs.open(storage, cv::FileStorage::READ | cv::FileStorage::MEMORY)) {
    return Invalid("not a readable OpenCV YAML/XML/JSON file");
  }
  CameraFile camera;
  cv::FileNode k_node = FindKey(fs, {"camera_matrix", "Camera_Matrix", "cameraMatrix"});
  if (k_node.empty()) return Invalid("no camera_matrix");
  auto k = ReadMatrix(k_node, "camera_matrix");
  if (!k.ok()) return k.status();
  if (!(k->rows == 3 && k->cols == 3) && !(k->rows == 1 && k->cols == 9)) {
    return Invalid(absl::StrCat("camera_matrix is ", k->rows, "x", k->cols, ", not 3x3"));
  }
  const std::vector<double>& v = k->values;
  // PinholeCamera has no skew term; a non-zero one would be silently lost.
  if (v[1] != 0 || v[3] != 0 || v[6] != 0 || v[7] != 0 || v[8] != 1) {
    return Invalid("camera_matrix is not [fx 0 cx; 0 fy cy; 0 0 1] (skew is not supported)");
  }
  camera.fx = v[0];
  camera.cx = v[2];
  camera.fy = v[4];
  camera.cy = v[5];

  cv::FileNode model = fs["distortion_model"];
  if (model.isString()) {
    // ROS's camera_info: plumb_bob is OpenCV's k1 k2 p1 p2 k3; equidistant (fisheye) has four
    // coefficients of another meaning that would otherwise pass as k1 k2 p1 p2.
    const std::string name = static_cast<std::string>(model);
    if (name != "plumb_bob" && name != "rational_polynomial") {
      return Invalid(absl::StrCat("distortion_model ", name, " is not supported"));
    }
  }
  cv::FileNode d_node =
      FindKey(fs, {"distortion_coefficients", "Distortion_Coefficients", "distCoeffs"});
  if (!d_node.empty()) {
    auto d = ReadMatrix(d_node, "distortion_coefficients");
    if (!d.ok()) return d.status();
    if (d->rows != 1 && d->cols != 1) {
      return Invalid(
          absl::StrCat("distortion_coefficients is ", d->rows, "x", d->cols, ", not 1xN or Nx1"));
    }
    camera.distortion = std::move(d->values);
  }
  // OpenCV's calibration tutorial spells them image_Width and image_Height.
  struct Side {
    const char* name;
    const char* tutorial_name;
    int* out;
  };
  for (const Side& side : {Side{"image_width", "image_Width", &camera.width},
                           Side{"image_height", "image_Height", &camera.height}}) {
    const cv::FileNode node = FindKey(fs, {side.name, side.tutorial_name});
    if (node.empty()) continue;
    auto value = ReadSize(node, side.name, kMaxImageSide);
    if (!value.ok()) return value.status();
    *side.out = *value;
  }
  return Validate(std::move(camera));
}

// ---- ViSP XML: a tag reader for the few elements its camera files hold ----

// `text` without <!-- comments -->, which may hold anything, tags included.
absl::StatusOr<std::string> StripComments(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  size_t at = 0;
  while (at < text.size()) {
    const size_t open = text.find("<!--", at);
    if (open == std::string_view::npos) {
      out.append(text.substr(at));
      break;
    }
    out.append(text.substr(at, open - at));
    const size_t close = text.find("-->", open + 4);
    if (close == std::string_view::npos) return Invalid("unterminated XML comment");
    at = close + 3;
  }
  return out;
}

// Contents of every <name ...>...</name> in `scope`, in order (no nesting of the same name, which
// ViSP's files never have). A <name/> has empty contents.
absl::StatusOr<std::vector<std::string_view>> FindElements(std::string_view scope,
                                                           absl::string_view name) {
  std::vector<std::string_view> found;
  const std::string open = absl::StrCat("<", name);
  const std::string close = absl::StrCat("</", name, ">");
  size_t at = 0;
  while ((at = scope.find(open, at)) != std::string_view::npos) {
    const size_t after = at + open.size();
    if (after >= scope.size()) return Invalid(absl::StrCat("truncated <", name, ">"));
    const char next = scope[after];
    if (next != '>' && next != '/' && next != ' ' && next != '\t' && next != '\n' && next != '\r') {
      at = after;  // a longer tag name that starts with `name`
      continue;
    }
    const size_t tag_end = scope.find('>', after);
    if (tag_end == std::string_view::npos) return Invalid(absl::StrCat("truncated <", name, ">"));
    if (scope[tag_end - 1] == '/') {
      found.push_back(std::string_view());
      at = tag_end + 1;
      continue;
    }
    const size_t end = scope.find(close, tag_end + 1);
    if (end == std::string_view::npos) return Invalid(absl::StrCat("no </", name, ">"));
    found.push_back(scope.substr(tag_end + 1, end - tag_end - 1));
    at = end + close.size();
  }
  return found;
}

absl::StatusOr<std::optional<std::string_view>> FindElement(std::string_view scope,
                                                            absl::string_view name) {
  auto all = FindElements(scope, name);
  if (!all.ok()) return all.status();
  if (all->empty()) return std::optional<std::string_view>();
  return std::optional<std::string_view>(all->front());
}

absl::StatusOr<double> ParseDouble(std::string_view text, absl::string_view what) {
  const std::string_view s = Trim(text);
  double value = 0;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (s.empty() || ec != std::errc() || end != s.data() + s.size() || !std::isfinite(value)) {
    return Invalid(absl::StrCat("<", what, "> is not a finite number"));
  }
  return value;
}

absl::StatusOr<double> RequiredDouble(std::string_view scope, absl::string_view name) {
  auto element = FindElement(scope, name);
  if (!element.ok()) return element.status();
  if (!element->has_value()) return Invalid(absl::StrCat("no <", name, ">"));
  return ParseDouble(**element, name);
}

// Image size from the first of `names` present; 0 when none is.
absl::StatusOr<int> OptionalSide(std::string_view scope,
                                 std::initializer_list<absl::string_view> names) {
  for (absl::string_view name : names) {
    auto element = FindElement(scope, name);
    if (!element.ok()) return element.status();
    if (!element->has_value()) continue;
    const std::string_view s = Trim(**element);
    int value = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
    if (s.empty() || ec != std::errc() || end != s.data() + s.size() || value <= 0 ||
        value > kMaxImageSide) {
      return Invalid(absl::StrCat("<", name, "> is not an image size"));
    }
    return value;
  }
  return 0;
}

absl::Status ReadPinhole(std::string_view scope, CameraFile& camera) {
  const std::pair<absl::string_view, double*> fields[] = {
      {"px", &camera.fx}, {"py", &camera.fy}, {"u0", &camera.cx}, {"v0", &camera.cy}};
  for (const auto& [name, out] : fields) {
    auto value = RequiredDouble(scope, name);
    if (!value.ok()) return value.status();
    *out = *value;
  }
  return absl::OkStatus();
}

// ViSP's camera XML (vpXmlParserCamera: <camera> with <image_width>, <image_height> and one
// <model> per projection model) or its tracker settings (<conf><camera> with px py u0 v0 and
// optionally <width> <height>, as teabox.xml and cube.xml of its tutorials).
absl::StatusOr<CameraFile> ParseVispXml(std::string_view raw) {
  auto stripped = StripComments(raw);
  if (!stripped.ok()) return stripped.status();
  auto camera_scope = FindElement(*stripped, "camera");
  if (!camera_scope.ok()) return camera_scope.status();
  if (!camera_scope->has_value()) return Invalid("no <camera> element (nor OpenCV storage)");
  // A file may describe several cameras; like vpXmlParserCamera without a name, take the first.
  const std::string_view scope = **camera_scope;

  CameraFile camera;
  auto width = OptionalSide(scope, {"image_width", "width"});
  if (!width.ok()) return width.status();
  auto height = OptionalSide(scope, {"image_height", "height"});
  if (!height.ok()) return height.status();
  camera.width = *width;
  camera.height = *height;

  auto models = FindElements(scope, "model");
  if (!models.ok()) return models.status();
  if (models->empty()) {
    if (absl::Status s = ReadPinhole(scope, camera); !s.ok()) return s;
    return Validate(std::move(camera));
  }
  // Calibration writes the model without distortion and the one with it; the latter is the
  // better fit, so it wins when both are present.
  std::optional<std::string_view> without, with;
  for (std::string_view model : *models) {
    auto type = FindElement(model, "type");
    if (!type.ok()) return type.status();
    if (!type->has_value()) return Invalid("a <model> has no <type>");
    const std::string_view name = Trim(**type);
    if (name == "perspectiveProjWithoutDistortion") {
      if (!without) without = model;
    } else if (name == "perspectiveProjWithDistortion") {
      if (!with) with = model;
    } else {
      return Invalid(absl::StrCat("ViSP projection model ",
                                  absl::string_view(name.data(), name.size()),
                                  " is not supported"));
    }
  }
  if (with) {
    if (absl::Status s = ReadPinhole(*with, camera); !s.ok()) return s;
    // ViSP projects u = u0 + px x (1 + kud r^2), r^2 = x^2 + y^2 on the undistorted normalised
    // plane (vpMeterPixelConversion::convertPointWithDistortion): exactly OpenCV's model with
    // k1 = kud and k2 = p1 = p2 = k3 = 0. kdu is ViSP's separately fitted approximate inverse
    // (pixel to metre); PinholeCamera::Unproject inverts kud exactly instead, so it is not read.
    auto kud = RequiredDouble(*with, "kud");
    if (!kud.ok()) return kud.status();
    camera.distortion = {*kud, 0, 0, 0};
  } else {
    if (absl::Status s = ReadPinhole(*without, camera); !s.ok()) return s;
  }
  return Validate(std::move(camera));
}

}  // namespace

absl::StatusOr<CameraFile> ParseCameraFile(std::string_view text) {
  if (text.size() > kMaxFileBytes) {
    return Invalid(absl::StrCat(text.size(), " bytes, over the 1 MB limit"));
  }
  std::string_view body = text;
  if (body.substr(0, 3) == "\xEF\xBB\xBF") body.remove_prefix(3);  // UTF-8 byte order mark
  body = Trim(body);
  if (body.empty()) return Invalid("empty");
  const bool xml = body.front() == '<';
  if (xml && body.find("<opencv_storage") == std::string_view::npos) return ParseVispXml(body);
  try {
    return ParseFileStorage(body);
  } catch (const std::exception& e) {
    // cv::FileStorage reports malformed input by throwing cv::Exception, and some (a key with an
    // empty name) make it throw std::length_error; a hostile file is an input error either way.
    return Invalid(absl::StrCat("malformed OpenCV storage: ", e.what()));
  }
}

}  // namespace vision

#include "bench/track_dataset.h"

#include <Eigen/Dense>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <system_error>
#include <utility>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace bench {
namespace {

namespace fs = std::filesystem;

constexpr size_t kMaxPoseBytes = 4096;
constexpr size_t kMaxCameraBytes = (1 << 20) + 1;  // one past ParseCameraFile's limit: it says why
constexpr size_t kMaxCaoBytes = 64 << 20;
constexpr size_t kMaxInitBytes = 64 << 10;
constexpr size_t kMaxFrames = 1000000;
constexpr int kMaxInitPoints = 1000;

absl::Status InFile(const fs::path& path, const absl::Status& status) {
  return absl::Status(status.code(), absl::StrCat(path.string(), ": ", status.message()));
}

// The file's bytes, at most `max_bytes` of them: a larger file is refused rather than read.
absl::StatusOr<std::string> ReadLimited(const fs::path& path, size_t max_bytes) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) return absl::NotFoundError(path.string());
  const uintmax_t size = fs::file_size(path, ec);
  if (ec) return absl::NotFoundError(absl::StrCat(path.string(), ": ", ec.message()));
  if (size > max_bytes) {
    return absl::InvalidArgumentError(
        absl::StrCat(path.string(), ": ", size, " bytes, over the limit of ", max_bytes));
  }
  std::ifstream in(path, std::ios::binary);
  std::string bytes(static_cast<size_t>(size), '\0');
  if (!in.read(bytes.data(), static_cast<std::streamsize>(bytes.size()))) {
    return absl::NotFoundError(absl::StrCat(path.string(), ": read failed"));
  }
  return bytes;
}

bool IsSpace(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f'; }

// Splits on white space; views into `text`.
std::vector<std::string_view> Tokens(std::string_view text, size_t max_tokens) {
  std::vector<std::string_view> tokens;
  size_t at = 0;
  while (at < text.size() && tokens.size() <= max_tokens) {
    while (at < text.size() && IsSpace(text[at])) ++at;
    const size_t start = at;
    while (at < text.size() && !IsSpace(text[at])) ++at;
    if (at > start) tokens.push_back(text.substr(start, at - start));
  }
  return tokens;
}

bool ParseFinite(std::string_view token, double& value) {
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  return ec == std::errc() && end == token.data() + token.size() && std::isfinite(value);
}

// "<name>.<ext>" files directly in `dir` with extension `ext` (".cao"), sorted.
std::vector<fs::path> FilesWithExtension(const fs::path& dir, std::string_view ext) {
  std::vector<fs::path> found;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(dir, ec)) {
    if (entry.is_regular_file(ec) && entry.path().extension() == ext) found.push_back(entry.path());
  }
  std::sort(found.begin(), found.end());
  return found;
}

// The one file of `ext` in `dir`.
absl::StatusOr<fs::path> OnlyFile(const fs::path& dir, std::string_view ext) {
  const std::vector<fs::path> files = FilesWithExtension(dir, ext);
  if (files.empty()) {
    return absl::NotFoundError(absl::StrCat((dir / "*").string(), std::string(ext)));
  }
  if (files.size() > 1) {
    return absl::InvalidArgumentError(absl::StrCat(dir.string(), ": ", files.size(), " ",
                                                   std::string(ext), " files; expected one"));
  }
  return files.front();
}

struct Frame {
  int number = 0;
  std::string digits;  // as written, padding kept, to name the ground-truth file
  fs::path path;
};

// color/NNNN_L.<ext>, sorted by number.
absl::StatusOr<std::vector<Frame>> ListFrames(const fs::path& color) {
  std::error_code ec;
  if (!fs::is_directory(color, ec)) return absl::NotFoundError(color.string());
  std::vector<Frame> frames;
  for (const auto& entry : fs::directory_iterator(color, ec)) {
    if (!entry.is_regular_file(ec)) continue;
    const std::string name = entry.path().filename().string();
    const size_t marker = name.find("_L.");
    if (marker == 0 || marker == std::string::npos || marker > 9) continue;
    if (!std::all_of(name.begin(), name.begin() + marker,
                     [](char c) { return c >= '0' && c <= '9'; })) {
      continue;
    }
    if (frames.size() == kMaxFrames) {
      return absl::InvalidArgumentError(
          absl::StrCat(color.string(), ": over ", kMaxFrames, " frames"));
    }
    Frame frame;
    frame.digits = name.substr(0, marker);
    std::from_chars(frame.digits.data(), frame.digits.data() + frame.digits.size(), frame.number);
    frame.path = entry.path();
    frames.push_back(std::move(frame));
  }
  if (frames.empty()) return absl::NotFoundError((color / "NNNN_L.*").string());
  std::sort(frames.begin(), frames.end(),
            [](const Frame& a, const Frame& b) { return a.number < b.number; });
  for (size_t i = 1; i < frames.size(); ++i) {
    if (frames[i].number == frames[i - 1].number) {
      return absl::InvalidArgumentError(absl::StrCat("two frames numbered ", frames[i].number, ": ",
                                                     frames[i - 1].path.string(), " and ",
                                                     frames[i].path.string()));
    }
  }
  return frames;
}

}  // namespace

absl::StatusOr<vision::SE3> ParsePoseText(std::string_view text) {
  const std::vector<std::string_view> tokens = Tokens(text, 16);
  if (tokens.size() > 16) return absl::InvalidArgumentError("pose: more than 16 numbers");
  if (tokens.size() < 16) {
    return absl::InvalidArgumentError(
        absl::StrCat("pose: 16 numbers expected, found ", tokens.size()));
  }
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) {
    if (!ParseFinite(tokens[i], m(i / 4, i % 4))) {
      return absl::InvalidArgumentError(
          absl::StrCat("pose: number ", i + 1, " is not a finite number"));
    }
  }
  if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-9) {
    return absl::InvalidArgumentError("pose: the last row is not 0 0 0 1");
  }
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  const Eigen::Matrix3d nearest = vision::NearestRotation(r);
  if ((r - nearest).norm() > 1e-3) {
    return absl::InvalidArgumentError("pose: the 3x3 block is not a rotation");
  }
  return vision::SE3(nearest, m.topRightCorner<3, 1>());
}

absl::StatusOr<std::vector<Eigen::Vector3d>> ParseInitPoints(std::string_view text) {
  // Comments run from '#' to the end of the line; blank them so the rest splits on white space.
  std::string clean(text);
  for (size_t i = 0; i < clean.size(); ++i) {
    if (clean[i] != '#') continue;
    while (i < clean.size() && clean[i] != '\n') clean[i++] = ' ';
  }
  // A point needs at least "0 0 0\n" (6 bytes), which bounds what a count may claim.
  const size_t max_points = std::min<size_t>(kMaxInitPoints, clean.size() / 6);
  const std::vector<std::string_view> tokens = Tokens(clean, 1 + 3 * max_points);
  if (tokens.empty()) return absl::InvalidArgumentError("init: no point count");
  int count = 0;
  const std::string_view first = tokens.front();
  const auto [end, ec] = std::from_chars(first.data(), first.data() + first.size(), count);
  if (ec != std::errc() || end != first.data() + first.size()) {
    return absl::InvalidArgumentError("init: the point count is not an integer");
  }
  if (count < 1 || static_cast<size_t>(count) > max_points) {
    return absl::InvalidArgumentError(
        absl::StrCat("init: point count ", count, " outside [1, ", max_points, "]"));
  }
  if (tokens.size() < 1 + 3 * static_cast<size_t>(count)) {
    return absl::InvalidArgumentError(absl::StrCat("init: ", count, " points need ", 3 * count,
                                                   " coordinates, found ", tokens.size() - 1));
  }
  if (tokens.size() > 1 + 3 * static_cast<size_t>(count)) {
    return absl::InvalidArgumentError(
        absl::StrCat("init: more numbers than ", count, " points hold"));
  }
  std::vector<Eigen::Vector3d> points(count);
  for (int i = 0; i < 3 * count; ++i) {
    if (!ParseFinite(tokens[1 + i], points[i / 3][i % 3])) {
      return absl::InvalidArgumentError(
          absl::StrCat("init: coordinate ", i % 3, " of point ", i / 3, " is not finite"));
    }
  }
  return points;
}

absl::StatusOr<TrackDataset> LoadTrackDataset(const std::string& dir) {
  const fs::path root(dir);
  auto frames = ListFrames(root / "color");
  if (!frames.ok()) return frames.status();

  const fs::path camera_path = root / "Camera_L.xml";
  auto camera_text = ReadLimited(camera_path, kMaxCameraBytes);
  if (!camera_text.ok()) return camera_text.status();
  auto camera_file = vision::ParseCameraFile(*camera_text);
  if (!camera_file.ok()) return InFile(camera_path, camera_file.status());
  if (camera_file->width <= 0 || camera_file->height <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(camera_path.string(), ": no image size"));
  }
  auto camera = vision::PinholeCamera::Create(camera_file->fx, camera_file->fy, camera_file->cx,
                                              camera_file->cy, camera_file->distortion,
                                              camera_file->width, camera_file->height);
  if (!camera.ok()) return InFile(camera_path, camera.status());

  const fs::path model_dir = root / "model";
  auto cao_path = OnlyFile(model_dir, ".cao");
  if (!cao_path.ok()) return cao_path.status();
  auto cao_text = ReadLimited(*cao_path, kMaxCaoBytes);
  if (!cao_text.ok()) return cao_text.status();
  auto model = vision::ParseCao(*cao_text);
  if (!model.ok()) return InFile(*cao_path, model.status());

  auto init_path = OnlyFile(model_dir, ".init");
  if (!init_path.ok()) return init_path.status();
  auto init_text = ReadLimited(*init_path, kMaxInitBytes);
  if (!init_text.ok()) return init_text.status();
  auto init_points = ParseInitPoints(*init_text);
  if (!init_points.ok()) return InFile(*init_path, init_points.status());

  TrackDataset dataset{.dir = dir,
                       .frame_paths = {},
                       .frame_numbers = {},
                       .gt_poses = {},
                       .camera_file = *std::move(camera_file),
                       .camera = *std::move(camera),
                       .model_path = cao_path->string(),
                       .model = *std::move(model),
                       .init_points = *std::move(init_points)};
  const fs::path gt_dir = root / "ground-truth";
  std::error_code ec;
  const bool has_gt = fs::is_directory(gt_dir, ec);
  for (const Frame& frame : *frames) {
    dataset.frame_paths.push_back(frame.path.string());
    dataset.frame_numbers.push_back(frame.number);
    if (!has_gt) continue;
    const fs::path gt_path = gt_dir / absl::StrCat("Camera_L_", frame.digits, ".txt");
    auto text = ReadLimited(gt_path, kMaxPoseBytes);
    if (!text.ok()) return text.status();
    auto pose = ParsePoseText(*text);
    if (!pose.ok()) return InFile(gt_path, pose.status());
    dataset.gt_poses.push_back(*pose);
  }
  return dataset;
}

}  // namespace bench

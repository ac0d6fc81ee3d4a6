#include "vision/calibration/station_files.h"

#include <cctype>
#include <cmath>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <system_error>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"

namespace vision {
namespace {

constexpr size_t kMaxPoseFileBytes = 64 << 10;
constexpr int kMaxStations = 100000;

// N at the end of a file's stem ("franka_image-12" -> 12), if any.
std::optional<int> TrailingNumber(const std::filesystem::path& path) {
  const std::string stem = path.stem().string();
  size_t start = stem.size();
  while (start > 0 && std::isdigit(static_cast<unsigned char>(stem[start - 1])) != 0) --start;
  int n = 0;
  if (start == stem.size() || stem.size() - start > 6 ||
      !absl::SimpleAtoi(stem.substr(start), &n)) {
    return std::nullopt;
  }
  return n;
}

std::string Extension(const std::filesystem::path& path) {
  return absl::AsciiStrToLower(path.extension().string());
}

// N -> file, for the regular files of `dir` with one of `extensions`.
absl::StatusOr<std::map<int, std::filesystem::path>> Numbered(
    const std::filesystem::path& dir, const std::set<std::string>& extensions,
    const char* kind) {
  std::error_code error;
  if (!std::filesystem::is_directory(dir, error)) {
    return absl::NotFoundError(absl::StrCat("no folder ", dir.string()));
  }
  std::map<int, std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(dir, error)) {
    if (!entry.is_regular_file() || !extensions.contains(Extension(entry.path()))) continue;
    const std::optional<int> n = TrailingNumber(entry.path());
    if (!n.has_value()) continue;
    if (files.size() >= kMaxStations) {
      return absl::InvalidArgumentError(absl::StrCat(dir.string(), ": over ", kMaxStations, " ",
                                                     kind, " files"));
    }
    if (auto [it, inserted] = files.emplace(*n, entry.path()); !inserted) {
      return absl::InvalidArgumentError(absl::StrCat("two ", kind, " files for station ", *n,
                                                     ": ", it->second.string(), " and ",
                                                     entry.path().string()));
    }
  }
  if (error) {
    return absl::NotFoundError(absl::StrCat("cannot list ", dir.string(), ": ", error.message()));
  }
  return files;
}

// Appends the comma-separated numbers of "[a, b]" (or a bare "a"); false on anything else.
bool AppendNumbers(absl::string_view list, std::vector<double>* out) {
  if (absl::ConsumePrefix(&list, "[") && !absl::ConsumeSuffix(&list, "]")) return false;
  for (absl::string_view item : absl::StrSplit(list, ',')) {
    double value = 0;
    if (!absl::SimpleAtod(absl::StripAsciiWhitespace(item), &value)) return false;
    out->push_back(value);
  }
  return true;
}

}  // namespace

absl::StatusOr<SE3> ParsePoseVectorFile(std::string_view text) {
  if (text.size() > kMaxPoseFileBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("pose file: over ", kMaxPoseFileBytes, " bytes"));
  }
  int rows = 0, cols = 0;
  std::vector<double> data;
  bool in_data = false;
  for (absl::string_view line : absl::StrSplit(absl::string_view(text.data(), text.size()), '\n')) {
    line = absl::StripAsciiWhitespace(line.substr(0, line.find('#')));
    if (line.empty() || absl::StartsWith(line, "%YAML") || line == "---") continue;
    const bool is_rows = absl::StartsWith(line, "rows:");
    if (is_rows || absl::StartsWith(line, "cols:")) {
      int value = 0;
      if (!absl::SimpleAtoi(absl::StripAsciiWhitespace(line.substr(5)), &value)) {
        return absl::InvalidArgumentError("pose file: rows and cols must be integers");
      }
      (is_rows ? rows : cols) = value;
      in_data = false;
    } else if (absl::ConsumePrefix(&line, "data:")) {
      in_data = true;
      line = absl::StripAsciiWhitespace(line);
      if (!line.empty() && !AppendNumbers(line, &data)) {
        return absl::InvalidArgumentError("pose file: data is not a list of numbers");
      }
    } else if (in_data && absl::ConsumePrefix(&line, "-")) {
      if (!AppendNumbers(absl::StripAsciiWhitespace(line), &data) || data.size() > 6) {
        return absl::InvalidArgumentError("pose file: data must be six numbers");
      }
    } else {
      in_data = false;  // another key: not ours
    }
  }
  if (rows != 6 || cols != 1 || data.size() != 6) {
    return absl::InvalidArgumentError(absl::StrCat(
        "pose file: a 6 x 1 vpPoseVector [tx ty tz tux tuy tuz] is expected, got rows ", rows,
        ", cols ", cols, " and ", data.size(), " values"));
  }
  for (double v : data) {
    if (!std::isfinite(v)) return absl::InvalidArgumentError("pose file: values must be finite");
  }
  return SE3(ExpSO3(Eigen::Vector3d(data[3], data[4], data[5])),
             Eigen::Vector3d(data[0], data[1], data[2]));
}

absl::StatusOr<std::vector<StationFiles>> FindStationFiles(
    const std::filesystem::path& poses_dir, const std::filesystem::path& images_dir) {
  absl::StatusOr<std::map<int, std::filesystem::path>> poses =
      Numbered(poses_dir, {".yaml", ".yml"}, "pose");
  if (!poses.ok()) return poses.status();
  absl::StatusOr<std::map<int, std::filesystem::path>> images = Numbered(
      images_dir, {".png", ".jpg", ".jpeg", ".bmp", ".pgm", ".ppm", ".tif", ".tiff", ".webp"},
      "picture");
  if (!images.ok()) return images.status();
  if (poses->empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "no pose files (*_N.yaml) in ", poses_dir.string()));
  }
  std::vector<StationFiles> stations;
  for (const auto& [n, pose] : *poses) {
    auto image = images->find(n);
    if (image == images->end()) {
      return absl::InvalidArgumentError(absl::StrCat(
          pose.string(), ": no picture numbered ", n, " in ", images_dir.string()));
    }
    stations.push_back({n, pose, image->second});
  }
  for (const auto& [n, image] : *images) {
    if (!poses->contains(n)) {
      return absl::InvalidArgumentError(absl::StrCat(
          image.string(), ": no pose file numbered ", n, " in ", poses_dir.string()));
    }
  }
  return stations;
}

}  // namespace vision

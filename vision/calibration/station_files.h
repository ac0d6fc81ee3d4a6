// Hand-eye stations as robotics teams record them on disk, in ViSP's layout: one robot pose file
// per station (`*_rPe_N.yaml`, vpPoseVector [tx ty tz tux tuy tuz] in metres and theta-u radians)
// next to the camera's picture of the target (`*_image-N.png`), paired by N.
#ifndef RECOGNITION_VISION_CALIBRATION_STATION_FILES_H_
#define RECOGNITION_VISION_CALIBRATION_STATION_FILES_H_

#include <filesystem>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "vision/geometry/se3.h"

namespace vision {

// A vpPoseVector YAML file (`rows: 6`, `cols: 1`, `data:` then six `- [value]` lines): the pose
// with translation (tx, ty, tz) and rotation vector (tux, tuy, tuz). INVALID_ARGUMENT naming the
// problem for other shapes, missing or non-finite values, or text over 64 KiB.
absl::StatusOr<SE3> ParsePoseVectorFile(std::string_view text);

struct StationFiles {
  int number = 0;  // N in the names
  std::filesystem::path pose, image;
};

// Pairs every `*.yaml` / `*.yml` in `poses_dir` whose name ends in a number N (before the
// extension) with the one picture (`.png`, `.jpg`, `.jpeg`, `.bmp`, `.pgm`, `.ppm`, `.tif`,
// `.tiff`, `.webp`) in `images_dir` whose name ends in N; sorted by N. NOT_FOUND for a missing
// folder; INVALID_ARGUMENT naming the file for a pose without a picture, a picture without a
// pose, two files of one kind with one N, or no pose files at all.
absl::StatusOr<std::vector<StationFiles>> FindStationFiles(const std::filesystem::path& poses_dir,
                                                           const std::filesystem::path& images_dir);

}  // namespace vision

#endif  // RECOGNITION_VISION_CALIBRATION_STATION_FILES_H_

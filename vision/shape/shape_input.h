// Shape inputs made safe: mesh and point-cloud files (read with PCL), the wire's packed float
// clouds and depth images, each checked as hostile input and turned into an OrientedCloud in metres.
#ifndef RECOGNITION_VISION_SHAPE_SHAPE_INPUT_H_
#define RECOGNITION_VISION_SHAPE_SHAPE_INPUT_H_

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "absl/status/statusor.h"
#include "vision/shape/oriented_cloud.h"
#include "vision/stop.h"

namespace vision {

enum class ShapeFileFormat { kPly, kObj, kStl, kPcd };

// What reading a file did, for the model's summary.
struct ShapeFileSummary {
  int64_t points_read = 0;       // vertices or points in the file
  int64_t faces = 0;             // 0 for a point cloud
  int64_t dropped_invalid = 0;   // NaN, Inf or exactly (0, 0, 0) points, and degenerate faces
  int64_t normals_normalised = 0;  // file normals that were not unit length
  bool has_normals = false;        // false: the caller must estimate them
};

struct ShapeFile {
  OrientedCloud cloud;
  ShapeFileSummary summary;
};

// Limits on what a file may hold; checked from the header before anything is allocated.
struct ShapeFileLimits {
  int64_t max_points = 5'000'000;
  int64_t max_faces = 10'000'000;
  // A mesh becomes this many points sampled uniformly over its surface (area-weighted, fixed seed,
  // face normals), plus its vertices: enough for any sampling distance down to 1 % of the diameter.
  int64_t mesh_samples = 40'000;
};

// Reads `bytes` as a file of `format` whose coordinates are in units of `metres_per_unit` (1 for
// metres, 0.001 for millimetres). A mesh (faces present) is sampled over its surface; a point cloud
// keeps its points, and its normals if the file has them (normalised; zero normals drop the
// point). INVALID_ARGUMENT saying what is wrong for a truncated or unparsable file, header counts
// beyond the limits or the bytes present, a file with no valid points, or non-finite/positive
// metres_per_unit. Never allocates from an unchecked count. CANCELLED if `stop` asks.
absl::StatusOr<ShapeFile> ReadShapeFile(std::string_view bytes, ShapeFileFormat format,
                                        double metres_per_unit, const ShapeFileLimits& limits = {},
                                        const StopRequested& stop = {});

// The wire's cloud: `xyz` packed little-endian float32 triples in metres, `normals` empty or the
// same layout and count. Points at exactly (0, 0, 0) ("no measurement" for many sensors) are
// dropped; `dropped` (if non-null) receives their count. INVALID_ARGUMENT naming `what` for an
// empty or non-multiple-of-12 xyz, a normals count that differs, NaN/Inf anywhere, a zero normal,
// or more than `max_points` points.
absl::StatusOr<OrientedCloud> CloudFromPacked(std::string_view xyz, std::string_view normals,
                                              std::string_view what, int64_t max_points,
                                              int64_t* dropped = nullptr);

enum class DepthEncoding { kUint16Millimetres, kFloat32Metres };

struct DepthImageView {
  DepthEncoding encoding = DepthEncoding::kUint16Millimetres;
  int width = 0;
  int height = 0;
  size_t stride = 0;      // bytes per row; 0 = packed
  std::string_view data;  // little-endian
  double fx = 0, fy = 0, cx = 0, cy = 0;  // pinhole intrinsics, pixels
};

// Back-projects every measured pixel (non-zero, finite) to camera-frame metres: x = (u - cx) z / fx,
// y = (v - cy) z / fy. No normals. INVALID_ARGUMENT naming `what` for sizes that do not fit the
// data, more than `max_pixels` pixels, intrinsics that are not finite with fx, fy > 0, or no
// measured pixel.
absl::StatusOr<OrientedCloud> CloudFromDepth(const DepthImageView& depth, std::string_view what,
                                             int64_t max_pixels);

// INVALID_ARGUMENT naming `what` when the cloud's bounding box is larger than `max_extent_m` a side
// (default 20 m): coordinates in millimetres sent as metres. The message says to convert.
absl::Status CheckMetricExtent(const OrientedCloud& cloud, std::string_view what,
                               double max_extent_m = 20.0);

}  // namespace vision

#endif  // RECOGNITION_VISION_SHAPE_SHAPE_INPUT_H_

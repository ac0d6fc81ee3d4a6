// Shape inputs made safe: mesh and point-cloud files (read with PCL), the wire's packed float
// clouds and depth images, each checked as hostile input and turned into an OrientedCloud in
// metres.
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
  int64_t points_read = 0;  // vertices or points in the file
  int64_t faces = 0;        // polygons in the file; 0 for a point cloud
  // Point clouds: NaN/Inf or exactly (0, 0, 0) points and points with a zero/NaN normal.
  // Meshes: triangles (after fan triangulation) with zero area, a bad index or a NaN vertex.
  int64_t dropped_invalid = 0;
  int64_t normals_normalised = 0;  // file normals that were not unit length (all are normalised)
  bool has_normals = false;        // cloud.normals filled; false: the caller must estimate them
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
//
// Mesh output: `mesh_samples` surface samples first, then every vertex some valid triangle uses
// (a vertex at (0, 0, 0) is geometry here, not "no measurement"). Sample normals are the face
// normals from the winding, flipped where the file's vertex normals point the other way; vertex
// normals are the file's, else the area-weighted mean of the adjacent faces'. A mesh whose faces
// are all degenerate is read as the point cloud of its vertices.
// Files are read by PCL (PLY, PCD) and by VTK through PCL (OBJ, STL: PCL's own OBJ reader is not
// safe on hostile input). Refused although PCL reads them: PLY range_grid elements and list
// properties on vertices, binary PCD with trailing bytes, files over 512 MiB. PCL's and VTK's
// console output is switched off process-wide on first use.
absl::StatusOr<ShapeFile> ReadShapeFile(std::string_view bytes, ShapeFileFormat format,
                                        double metres_per_unit, const ShapeFileLimits& limits = {},
                                        const StopRequested& stop = {});

// The wire's cloud: `xyz` packed little-endian float32 triples in metres, `normals` empty or the
// same layout and count (normalised on the way in). Points at exactly (0, 0, 0) ("no measurement"
// for many sensors) are dropped with their normal, which may then be zero; `dropped` (if non-null)
// receives their count. INVALID_ARGUMENT naming `what` for an empty or non-multiple-of-12 xyz, a
// normals count that differs, NaN/Inf anywhere, a zero normal on a kept point, no point left, or
// more than `max_points` points.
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

// Back-projects every measured pixel (positive, finite) to camera-frame metres:
// x = (u - cx) z / fx, y = (v - cy) z / fy. No normals. INVALID_ARGUMENT naming `what` for sizes
// that do not fit the data, more than `max_pixels` pixels, intrinsics that are not finite with
// fx, fy > 0, or no measured pixel.
absl::StatusOr<OrientedCloud> CloudFromDepth(const DepthImageView& depth, std::string_view what,
                                             int64_t max_pixels);

// INVALID_ARGUMENT naming `what` when the cloud's bounding box is larger than `max_extent_m` a side
// (default 20 m): coordinates in millimetres sent as metres. The message says to convert.
absl::Status CheckMetricExtent(const OrientedCloud& cloud, std::string_view what,
                               double max_extent_m = 20.0);

}  // namespace vision

#endif  // RECOGNITION_VISION_SHAPE_SHAPE_INPUT_H_

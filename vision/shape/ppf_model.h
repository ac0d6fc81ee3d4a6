// The point-pair-feature shape model (Drost et al. 2010, as evaluated by Rudorfer & Kroischke): a
// sampled, oriented model cloud and a hash table from quantised pair features to (model point,
// alpha), plus the model's own rotational symmetries and a denser sample for verification.
#ifndef RECOGNITION_VISION_SHAPE_PPF_MODEL_H_
#define RECOGNITION_VISION_SHAPE_PPF_MODEL_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "vision/shape/oriented_cloud.h"
#include "vision/stop.h"

namespace vision {

inline constexpr std::string_view kShapeModelMethod = "ppf-shape/1";  // the store's method string

struct PpfOptions {
  double sampling_distance = 0.05;  // ddist, fraction of the model diameter (Drost, the seed)
  int angle_steps = 30;             // nangle: 12-degree bins (Drost)
};

// One hash-table entry: a model reference point and the pair's alpha (EncodeAlpha's 16 bits).
struct PpfEntry {
  uint16_t point = 0;
  uint16_t alpha = 0;
};

struct PpfModel {
  PpfOptions options;
  double diameter = 0;             // metres
  OrientedCloud points;            // the sampled model, object frame, unit normals
  int64_t input_points = 0;        // points given to LearnPpfModel
  bool normals_estimated = false;  // the input had none
  // Rotations S about `centre` (object frame) that map the model onto itself, identity first:
  // p -> S (p - centre) + centre. A continuous symmetry is recorded as `symmetry_axis` (unit,
  // object frame, through centre) with `continuous_symmetry = true`; `symmetries` then holds only
  // the discrete ones that map the axis onto itself (e.g. a cylinder's flip).
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  std::vector<Eigen::Matrix3d> symmetries;
  bool continuous_symmetry = false;
  Eigen::Vector3d symmetry_axis = Eigen::Vector3d::UnitZ();

  // The hash table, for every ordered pair (i, j), i != j, of `points`: the entries of feature
  // key k (PpfQuantizer in ppf_features.h) are entries[offsets[k] .. offsets[k + 1]), sorted by
  // point then j. offsets has KeyCount() + 1 values (about 71k for the defaults), so a look-up is
  // two loads and a contiguous scan; an entry is 4 bytes.
  std::vector<uint32_t> offsets;
  std::vector<PpfEntry> entries;

  // A plain voxel sample at sampling_distance / 2 (object frame, unit normals): even density, so
  // counting its points measures surface area; ICP and verification use it.
  OrientedCloud dense;
};

// Learns the model of `cloud` (object frame, metres). Normals are re-normalised; points whose
// normal is zero are dropped.
// INVALID_ARGUMENT for fewer than 16 points, non-finite points or normals, a degenerate
// (zero-diameter) cloud, normals count != points count, options out of range (sampling_distance
// in [0.01, 0.5], angle_steps in [4, 64]) or a sample over 65,535 points; estimates normals when
// `cloud.normals` is empty (oriented away from the centroid); CANCELLED if stop asks.
absl::StatusOr<PpfModel> LearnPpfModel(const OrientedCloud& cloud, const PpfOptions& options = {},
                                       const StopRequested& stop = {});

// A versioned little-endian blob ("PPFM", version 1; docs in ppf_model.cc).
std::string EncodePpfModel(const PpfModel& model);

// The inverse of EncodePpfModel. INVALID_ARGUMENT for anything malformed (truncated, trailing
// bytes, counts, indices or values out of range), never a crash.
absl::StatusOr<PpfModel> DecodePpfModel(std::string_view bytes);

// Heap plus inline bytes of `model`, for the server's cache accounting.
size_t PpfModelMemoryBytes(const PpfModel& model);

}  // namespace vision

#endif  // RECOGNITION_VISION_SHAPE_PPF_MODEL_H_

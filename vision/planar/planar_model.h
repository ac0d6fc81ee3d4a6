// A learned planar object: local Zernike features of one frontal image, and the encoding that carries it
// through the model store.
#ifndef RECOGNITION_VISION_PLANAR_PLANAR_MODEL_H_
#define RECOGNITION_VISION_PLANAR_PLANAR_MODEL_H_

#include <complex>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"

namespace vision {

// The store's `method` for models encoded by EncodePlanarModel.
inline constexpr std::string_view kPlanarModelMethod = "zernike-planar/1";

// Descriptor lengths of every planar model feature (Zernike moments up to order 8, see zernike.h).
// Models of other lengths are refused at decode: one catalogue index holds one length.
inline constexpr int kMagnitudeDescriptorSize = 24;
inline constexpr int kPhaseDescriptorSize = 43;

struct Point2d {
  double x = 0;
  double y = 0;
};

struct Point3d {
  double x = 0;
  double y = 0;
  double z = 0;
};

// One interest point of the model image with its local Zernike moments.
struct PlanarFeature {
  float x = 0;      // model-image pixels
  float y = 0;
  float scale = 0;  // characteristic scale (Gaussian sigma, pixels)
  // Rotation-invariant Zernike magnitudes normalised by Z00 (the paper's descriptor) and their stability
  // (1 / (1 + std over 5 positions)), Kim and Kweon section III-C.
  std::vector<float> magnitude_descriptor;
  float magnitude_stability = 0;
  // Phase-normalised moments (ours, see docs/architecture.md) and their stability.
  std::vector<float> phase_descriptor;
  float phase_stability = 0;
};

// The frontal image, at most kPlanarPictureLongSide pixels on its long side, row-major 8-bit gray:
// what direct alignment (direct_alignment.h) matches against a scene.
inline constexpr int kPlanarPictureLongSide = 320;
struct PlanarPicture {
  int width = 0;
  int height = 0;
  std::vector<uint8_t> pixels;  // width * height
};

struct PlanarModel {
  int image_width = 0;
  int image_height = 0;
  double width_m = 0;  // physical width of the image, metres
  std::vector<PlanarFeature> features;
  // Learned with blobs beside its corners (an image with few corners): scenes are then searched
  // for blobs too. False in models encoded before format version 4.
  bool has_blobs = false;
  // Empty in models encoded before format version 3: their homographies are not refined directly.
  PlanarPicture picture;
  // Optional: 4 model-image points and the CAD points (metres) they show, and the CAD file.
  std::vector<Point2d> image_points;
  std::vector<Point3d> cad_points;
  std::string cad_model;
  std::string cad_format;  // "ply", "obj", "stl" or "cao"; empty when there is no CAD model
};

// Versioned little-endian binary encoding, documented in docs/model-formats.md.
std::string EncodePlanarModel(const PlanarModel& model);

// INVALID_ARGUMENT (never a crash) if `bytes` is not a complete, consistent encoding of a supported
// version, or its descriptors are not kMagnitudeDescriptorSize and kPhaseDescriptorSize long.
// Version 1 placed coarse-octave features (2^o - 1) / 2 px off; they are moved to where version 2
// puts them, so a model learned before the fix needs no relearning. Versions 1 and 2 carry no
// picture.
absl::StatusOr<PlanarModel> DecodePlanarModel(std::string_view bytes);

}  // namespace vision

#endif  // RECOGNITION_VISION_PLANAR_PLANAR_MODEL_H_

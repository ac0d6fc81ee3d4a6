// Synthetic planar scenes with exact homographies: real textured pictures from Debian's opencv-doc
// warped into cluttered backgrounds built from other real pictures, under one controlled change per
// condition (scale, rotation, out-of-plane tilt, illumination, occlusion, clutter, several objects,
// no object), plus suites of hard catalogues (low-texture objects, look-alike pairs). Everything
// is drawn from std::mt19937 seeded from a constant, so every run sees the same pixels.
#ifndef RECOGNITION_BENCH_SYNTHETIC_SCENES_H_
#define RECOGNITION_BENCH_SYNTHETIC_SCENES_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "bench/planar_dataset.h"

namespace bench {

inline constexpr uint32_t kSyntheticSeed = 20010521;  // ICRA 2001, the paper's conference

struct SyntheticOptions {
  std::filesystem::path opencv_data;  // Debian's opencv-doc examples/data
  bool quick = false;                 // a few scenes per condition family, for a smoke test
  uint32_t seed = kSyntheticSeed;
};

// The opencv-doc pictures used as catalogue objects, and those used only as clutter. They share no
// content: near-duplicates of catalogue pictures (graf3, aero3, leuvenB, aloeR, rubberwhale2,
// basketball2, box_in_scene) are in neither list, so a background never shows a catalogue object.
const std::vector<std::string>& CatalogueImageNames();
// How many of them the synthetic catalogue holds (fewer in quick mode).
int SyntheticCatalogueSize(const SyntheticOptions& options);
const std::vector<std::string>& ClutterImageNames();

// Photos that are neither catalogue nor clutter pictures (nor near-duplicates of one), blurred into
// low-texture objects.
const std::vector<std::string>& BlurredImageNames();

// The synthetic suite: models resized so their longer side is 400 px, scenes about 640x480 (larger
// where an upscaled object would not fit), correctness threshold 5 px. NOT_FOUND if a picture is
// missing. Besides the in-plane conditions, `tilt_<deg>` views each object from a pinhole camera
// turned out of the object's plane.
absl::StatusOr<Suite> MakeSyntheticSuite(const SyntheticOptions& options);

// "low_texture": objects with few corners (star fields, soft blobs, heavily blurred photos; 10,
// 7 of them in the tuning split), each
// shown once at scale 0.8, turned at random, in clutter, against a catalogue of those objects plus
// the synthetic suite's, so false positives against textured objects count too. Threshold 5 px.
absl::StatusOr<Suite> MakeLowTextureSuite(const SyntheticOptions& options);

// "lookalikes": pairs of catalogue objects where B is A with a band of another picture over 25 to
// 75 % of it, like flavour variants of one brand. Each scene shows exactly one object of a pair,
// at scale 0.8, turned at random, in clutter; reporting its twin is a false positive.
// Threshold 5 px.
absl::StatusOr<Suite> MakeLookalikeSuite(const SyntheticOptions& options);

// "catalogue_<size>" (size >= the synthetic catalogue's): each synthetic catalogue object once at
// scale 0.8, turned at random, in clutter, and as many no-object scenes (the same scenes for every
// size), against the synthetic catalogue followed by the first size - 20 `distractors`
// (bench/distractors.h). Only `pipelines` run it. Threshold 5 px. INVALID_ARGUMENT if there are
// too few distractors.
absl::StatusOr<Suite> MakeCatalogueScalingSuite(const SyntheticOptions& options,
                                                const std::vector<ModelImage>& distractors,
                                                int size,
                                                const std::vector<std::string>& pipelines);

}  // namespace bench

#endif  // RECOGNITION_BENCH_SYNTHETIC_SCENES_H_

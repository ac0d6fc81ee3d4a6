// Corner repeatability of our interest points against SIFT's, per synthetic condition: how many of
// the points found in a frontal model image are found again, at the place and scale the exact
// homography predicts, in a scene that shows it. The measurement behind detector choices
// (`recog-bench repeatability`). Detectors, in kRepeatabilityDetectors' order: ours (the
// recogniser's default), ours_doubled (with the input-doubled octave -1,
// PlanarOptions::upsample_max_pixels), sift (OpenCV's, which doubles the input) and
// sift_undoubled (SIFT's points from its octaves 0 and up only).
//
// A model point x with scale sigma is repeated when a scene point of the same detector lies within
// 1.5 max(1, s) px of H(x) with a scale between 1/sqrt(2) and sqrt(2) times s sigma, s the local
// scale of H at x. Repeatability of a scene = repeated / min(model points that land inside the
// scene, scene points inside the object's outline) (Mikolajczyk and Schmid's denominator, so a
// detector gains nothing from points the other image cannot have).
#ifndef RECOGNITION_BENCH_REPEATABILITY_H_
#define RECOGNITION_BENCH_REPEATABILITY_H_

#include <array>
#include <ostream>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "bench/synthetic_scenes.h"

namespace bench {

struct DetectorRepeatability {
  double repeatability = 0;  // mean over the condition's scenes
  double model_points = 0;   // mean per model image
  double scene_points = 0;   // mean inside the object's outline
};

inline constexpr std::array<const char*, 4> kRepeatabilityDetectors = {
    "ours", "ours_doubled", "sift", "sift_undoubled"};

struct RepeatabilityRow {
  std::string condition;
  int scenes = 0;
  // One per detector, in kRepeatabilityDetectors' order.
  std::array<DetectorRepeatability, kRepeatabilityDetectors.size()> detectors;
};

// Every single-object scene of the synthetic suite under scale, rotation, illumination and tilt
// (occlusion and clutter change what is visible, not the detector's repeatability).
absl::StatusOr<std::vector<RepeatabilityRow>> RunRepeatability(const SyntheticOptions& options,
                                                               std::ostream& progress);

void PrintRepeatabilityTable(const std::vector<RepeatabilityRow>& rows, std::ostream& out);
std::string RepeatabilityJson(const std::vector<RepeatabilityRow>& rows,
                              const std::string& command);

}  // namespace bench

#endif  // RECOGNITION_BENCH_REPEATABILITY_H_

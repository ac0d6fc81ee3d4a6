// Distractor objects for catalogue-scaling runs: crops of distinct regions of real pictures and of
// video frames. None of their sources is a catalogue, clutter or low-texture picture, so no scene
// ever shows a distractor: every one reported present is a false positive, and the catalogue's
// size is the only thing that changes between runs.
#ifndef RECOGNITION_BENCH_DISTRACTORS_H_
#define RECOGNITION_BENCH_DISTRACTORS_H_

#include <filesystem>
#include <vector>

#include "absl/status/statusor.h"
#include "bench/planar_dataset.h"

namespace bench {

// `count` distractors, 240x180 px crops on a regular grid (no two overlap), skipping flat crops
// (gray standard deviation below 24) and blurred ones (variance of the Laplacian below 100).
// Sources, in order: opencv-doc's scene-text photos, ximgproc's stanford.png, alphamat's plant,
// fuzzy's input, then every frame of data/Megamind.avi, every second of data/tree.avi and every
// 10th of data/vtest.avi. `opencv_data` is opencv-doc's examples/data; the other folders are its
// siblings. NOT_FOUND if the sources hold fewer crops.
absl::StatusOr<std::vector<ModelImage>> MakeDistractors(const std::filesystem::path& opencv_data,
                                                       int count);

}  // namespace bench

#endif  // RECOGNITION_BENCH_DISTRACTORS_H_

// Evaluation data for planar recognition: catalogues of model images and scenes with the
// homographies that place each model in them. Real sets come from ../shared/data/2d (Oxford layout,
// box); synthetic ones from synthetic_scenes.h.
#ifndef RECOGNITION_BENCH_PLANAR_DATASET_H_
#define RECOGNITION_BENCH_PLANAR_DATASET_H_

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include <opencv2/core/mat.hpp>
#include <opencv2/core/matx.hpp>

#include "absl/status/statusor.h"

namespace bench {

// Which half of the evaluation objects defaults may be chosen on (docs/results.md): tuning objects
// only; figures are reported on both, and the test half is the one that counts.
inline constexpr std::string_view kTuningSplit = "tuning";
inline constexpr std::string_view kTestSplit = "test";

struct ModelImage {
  std::string name;
  cv::Mat gray;  // CV_8UC1, the frontal view a recogniser learns from
  std::string_view split = kTestSplit;
};

// One catalogue object shown in a scene.
struct PlacedObject {
  int model = -1;          // index into the suite's models
  cv::Matx33d homography;  // model pixels -> scene pixels (exact for synthetic, reference for real)
};

struct Scene {
  std::string condition;              // the named entry the scene is reported under
  std::string name;                   // unique within the suite, for logs
  cv::Mat gray;                       // CV_8UC1
  std::vector<PlacedObject> objects;  // empty for a scene that shows no catalogue object
};

// Scenes recognised against one catalogue, judged with one corner-error threshold.
struct Suite {
  std::string name;
  std::vector<ModelImage> models;
  std::vector<Scene> scenes;
  double threshold_px = 5;  // a detection is correct if its mean corner error is below this
  // A catalogue-scaling run: the same scenes against a catalogue grown with distractors, reported
  // apart (not in the overall figures), by the pipelines named here only.
  bool catalogue_scaling = false;
  std::vector<std::string> pipelines;  // empty: every pipeline
};

// A folder in the Oxford VGG layout: img1.<ext> is the model, img2..imgN.<ext> the scenes, H1to<k>p
// the 3x3 text homography img1 -> imgk. Conditions are named "<name>_1to<k>". NOT_FOUND if img1 or
// every H1to<k>p is missing.
absl::StatusOr<Suite> LoadOxfordSuite(const std::filesystem::path& dir, const std::string& name,
                                      double threshold_px);

// 2d/box: box.png in box_in_scene.png with box_in_scene.H_ref.txt (reference, not ground truth).
absl::StatusOr<Suite> LoadBoxSuite(const std::filesystem::path& dir, double threshold_px);

// opencv-doc's graffiti pair (examples/data): graf1.png is the model, graf3.png the scene,
// H1to3p.xml (an OpenCV FileStorage matrix "H13") the reference homography. Suite "graf",
// condition "graf_1to3".
absl::StatusOr<Suite> LoadGrafSuite(const std::filesystem::path& opencv_data, double threshold_px);

// Reads a 3x3 homography written as 9 whitespace-separated numbers, row-major.
absl::StatusOr<cv::Matx33d> ReadHomographyText(const std::filesystem::path& file);

// Reads an image file as CV_8UC1. NOT_FOUND if missing or unreadable.
absl::StatusOr<cv::Mat> ReadGray(const std::filesystem::path& file);

}  // namespace bench

#endif  // RECOGNITION_BENCH_PLANAR_DATASET_H_

#include "bench/distractors.h"

#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "absl/strings/str_cat.h"

namespace bench {
namespace {

namespace fs = std::filesystem;

const cv::Size kCrop(240, 180);
constexpr double kMinStdDev = 24;
// A crop is an object only if it is sharp by a measure neither compared pipeline uses (the
// variance of the Laplacian, the usual focus measure): dark, blurred video frames would shrink the
// catalogue of whichever pipeline cannot learn them, and the catalogues compared would differ.
constexpr double kMinLaplacianVariance = 100;

// Appends the textured grid crops of `gray` until `out` holds `count`.
void AddCrops(const cv::Mat& gray, const std::string& source, int count,
              std::vector<ModelImage>* out) {
  for (int y = 0; y + kCrop.height <= gray.rows; y += kCrop.height) {
    for (int x = 0; x + kCrop.width <= gray.cols; x += kCrop.width) {
      if (static_cast<int>(out->size()) >= count) return;
      const cv::Mat crop = gray(cv::Rect(cv::Point(x, y), kCrop));
      cv::Scalar mean, stddev;
      cv::meanStdDev(crop, mean, stddev);
      if (stddev[0] < kMinStdDev) continue;
      cv::Mat laplacian;
      cv::Laplacian(crop, laplacian, CV_32F);
      cv::meanStdDev(laplacian, mean, stddev);
      if (stddev[0] * stddev[0] < kMinLaplacianVariance) continue;
      out->push_back({absl::StrCat(source, "@", x, ",", y), crop.clone()});
    }
  }
}

void AddVideo(const fs::path& file, int every, int count, std::vector<ModelImage>* out) {
  cv::VideoCapture video(file.string());
  cv::Mat frame, gray;
  for (int i = 0; static_cast<int>(out->size()) < count && video.read(frame); ++i) {
    if (i % every != 0) continue;
    cv::cvtColor(frame, gray, cv::COLOR_BGR2GRAY);
    AddCrops(gray, absl::StrCat(file.filename().string(), "#", i), count, out);
  }
}

}  // namespace

absl::StatusOr<std::vector<ModelImage>> MakeDistractors(const fs::path& opencv_data, int count) {
  const fs::path examples = opencv_data.parent_path();
  std::vector<ModelImage> out;
  for (const char* picture :
       {"text/scenetext01.jpg", "text/scenetext02.jpg", "text/scenetext03.jpg",
        "text/scenetext04.jpg", "text/scenetext05.jpg", "text/scenetext06.jpg",
        "text/scenetext_segmented_word01.jpg", "text/scenetext_segmented_word02.jpg",
        "text/scenetext_segmented_word03.jpg", "text/scenetext_segmented_word04.jpg",
        "text/scenetext_segmented_word05.jpg", "ximgproc/stanford.png",
        "alphamat/input_images/plant.jpg", "fuzzy/input.png"}) {
    absl::StatusOr<cv::Mat> gray = ReadGray(examples / picture);
    if (!gray.ok()) return gray.status();
    AddCrops(*gray, picture, count, &out);
  }
  // Neighbouring frames give near-identical crops. That is harmless here: no scene shows a
  // distractor, so how distractors resemble each other changes no decision about a shown object.
  AddVideo(opencv_data / "Megamind.avi", 1, count, &out);
  AddVideo(opencv_data / "tree.avi", 2, count, &out);
  AddVideo(opencv_data / "vtest.avi", 10, count, &out);
  if (static_cast<int>(out.size()) < count) {
    return absl::NotFoundError(absl::StrCat("only ", out.size(), " distractor crops in ",
                                            examples.string(), ", ", count, " wanted"));
  }
  return out;
}

}  // namespace bench

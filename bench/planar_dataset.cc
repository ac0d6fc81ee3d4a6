#include "bench/planar_dataset.h"

#include <fstream>
#include <optional>

#include <opencv2/core/persistence.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace bench {
namespace fs = std::filesystem;

absl::StatusOr<cv::Mat> ReadGray(const fs::path& file) {
  cv::Mat gray = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
  if (gray.empty()) return absl::NotFoundError(absl::StrCat("cannot read image ", file.string()));
  return gray;
}

absl::StatusOr<cv::Matx33d> ReadHomographyText(const fs::path& file) {
  std::ifstream in(file);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read homography ", file.string()));
  cv::Matx33d h;
  for (int i = 0; i < 9; ++i) {
    if (!(in >> h.val[i])) {
      return absl::InvalidArgumentError(absl::StrCat(file.string(), ": expected 9 numbers"));
    }
  }
  return h;
}

namespace {

// img<k>.<any extension>: the Oxford sets ship .ppm or .pgm, users' folders often .png or .jpg.
std::optional<fs::path> FindImage(const fs::path& dir, int k) {
  const std::string stem = absl::StrCat("img", k);
  std::optional<fs::path> found;
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (entry.is_regular_file() && entry.path().stem() == stem) {
      // Prefer the lexicographically first so the choice does not depend on directory order.
      if (!found || entry.path() < *found) found = entry.path();
    }
  }
  return found;
}

}  // namespace

absl::StatusOr<Suite> LoadOxfordSuite(const fs::path& dir, const std::string& name,
                                      double threshold_px) {
  if (!fs::is_directory(dir))
    return absl::NotFoundError(absl::StrCat("no directory ", dir.string()));
  const std::optional<fs::path> first = FindImage(dir, 1);
  if (!first) return absl::NotFoundError(absl::StrCat(dir.string(), ": no img1.*"));
  absl::StatusOr<cv::Mat> model = ReadGray(*first);
  if (!model.ok()) return model.status();

  Suite suite;
  suite.name = name;
  suite.threshold_px = threshold_px;
  suite.models.push_back({name + "/img1", *std::move(model)});
  for (int k = 2;; ++k) {
    const std::optional<fs::path> image = FindImage(dir, k);
    if (!image) break;
    const fs::path h_file = dir / absl::StrCat("H1to", k, "p");
    if (!fs::exists(h_file)) continue;  // an image without ground truth cannot be scored
    absl::StatusOr<cv::Matx33d> h = ReadHomographyText(h_file);
    if (!h.ok()) return h.status();
    absl::StatusOr<cv::Mat> gray = ReadGray(*image);
    if (!gray.ok()) return gray.status();
    const std::string pair = absl::StrCat(name, "_1to", k);
    suite.scenes.push_back({pair, pair, *std::move(gray), {{0, *h}}});
  }
  if (suite.scenes.empty()) {
    return absl::NotFoundError(absl::StrCat(dir.string(), ": no imgK.* with H1toKp"));
  }
  return suite;
}

absl::StatusOr<Suite> LoadBoxSuite(const fs::path& dir, double threshold_px) {
  absl::StatusOr<cv::Mat> model = ReadGray(dir / "box.png");
  if (!model.ok()) return model.status();
  absl::StatusOr<cv::Mat> scene = ReadGray(dir / "box_in_scene.png");
  if (!scene.ok()) return scene.status();
  absl::StatusOr<cv::Matx33d> h = ReadHomographyText(dir / "box_in_scene.H_ref.txt");
  if (!h.ok()) return h.status();
  Suite suite;
  suite.name = "box";
  suite.threshold_px = threshold_px;
  suite.models.push_back({"box/box.png", *std::move(model)});
  suite.scenes.push_back({"box", "box_in_scene", *std::move(scene), {{0, *h}}});
  return suite;
}

absl::StatusOr<Suite> LoadGrafSuite(const fs::path& opencv_data, double threshold_px) {
  absl::StatusOr<cv::Mat> model = ReadGray(opencv_data / "graf1.png");
  if (!model.ok()) return model.status();
  absl::StatusOr<cv::Mat> scene = ReadGray(opencv_data / "graf3.png");
  if (!scene.ok()) return scene.status();
  const fs::path h_file = opencv_data / "H1to3p.xml";
  if (!fs::exists(h_file)) {
    return absl::NotFoundError(absl::StrCat("cannot read homography ", h_file.string()));
  }
  cv::Mat h;
  try {
    cv::FileStorage fs(h_file.string(), cv::FileStorage::READ);
    fs["H13"] >> h;
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat(h_file.string(), ": ", e.what()));
  }
  if (h.rows != 3 || h.cols != 3 || h.channels() != 1) {
    return absl::InvalidArgumentError(absl::StrCat(h_file.string(), ": no 3x3 matrix H13"));
  }
  h.convertTo(h, CV_64F);
  Suite suite;
  suite.name = "graf";
  suite.threshold_px = threshold_px;
  suite.models.push_back({"graf/graf1.png", *std::move(model), kTuningSplit});
  suite.scenes.push_back({"graf_1to3", "graf_1to3", *std::move(scene), {{0, cv::Matx33d(h)}}});
  return suite;
}

}  // namespace bench

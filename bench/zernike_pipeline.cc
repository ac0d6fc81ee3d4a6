#include "bench/zernike_pipeline.h"

#include <utility>

#include "absl/strings/str_cat.h"

namespace bench {
namespace {

// The models' physical width only matters for pose output, not for recognition.
constexpr double kModelWidthM = 0.2;

class ZernikePipeline : public PlanarPipeline {
 public:
  ZernikePipeline(std::string name, vision::PlanarOptions options)
      : name_(std::move(name)), options_(options) {}

  std::string_view name() const override { return name_; }

  std::vector<std::string> Learn(const std::vector<ModelImage>& models) override {
    std::vector<std::string> failures;
    std::vector<vision::PlanarCatalogueEntry> entries;
    entry_model_.clear();
    for (size_t i = 0; i < models.size(); ++i) {
      absl::StatusOr<vision::PlanarModel> model =
          vision::LearnPlanarModel(models[i].gray, kModelWidthM, options_);
      if (!model.ok()) {
        failures.push_back(absl::StrCat(models[i].name, ": ", model.status().ToString()));
        continue;
      }
      entries.push_back(
          {models[i].name, std::make_shared<const vision::PlanarModel>(*std::move(model))});
      entry_model_.push_back(static_cast<int>(i));
    }
    // Learned models always have the catalogue's descriptor length.
    catalogue_ = vision::PlanarCatalogue::Build(std::move(entries), options_.descriptor).value();
    return failures;
  }

  absl::StatusOr<Recognition> Recognize(const cv::Mat& gray) override {
    absl::StatusOr<vision::PlanarRecognition> result =
        vision::RecognizePlanar(*catalogue_, gray, options_);
    if (!result.ok()) return result.status();
    Recognition out;
    out.stages = {result->timings.features_ms, result->timings.match_ms, result->timings.verify_ms};
    for (const vision::PlanarDetection& d : result->detections) {
      if (!d.present && d.inliers == 0) continue;  // no hypothesis at all
      Detection det;
      det.model = entry_model_.at(d.entry);
      det.homography = cv::Matx33d(d.homography.data());
      det.inliers = d.inliers;
      det.score = d.score;
      (d.present ? out.present : out.rejected).push_back(det);
    }
    return out;
  }

 private:
  std::string name_;
  vision::PlanarOptions options_;
  std::shared_ptr<const vision::PlanarCatalogue> catalogue_;
  std::vector<int> entry_model_;  // catalogue entry -> model index (models that failed are skipped)
};

}  // namespace

std::unique_ptr<PlanarPipeline> MakeZernikePipeline(std::string name,
                                                    vision::PlanarOptions options) {
  return std::make_unique<ZernikePipeline>(std::move(name), options);
}

}  // namespace bench

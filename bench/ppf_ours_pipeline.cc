#include "bench/ppf_ours_pipeline.h"

#include <optional>
#include <vector>

#include "vision/shape/ppf_matcher.h"
#include "vision/shape/ppf_model.h"

namespace bench {
namespace {

// "ours" means the library's defaults: the sweep's knobs start from them.
static_assert(OursPpfOptions{}.sampling_distance == vision::PpfOptions{}.sampling_distance);
static_assert(OursPpfOptions{}.scene_sampling_distance ==
              vision::PpfMatchOptions{}.scene_sampling_distance);
static_assert(OursPpfOptions{}.reference_stride == vision::PpfMatchOptions{}.reference_stride);
static_assert(OursPpfOptions{}.prescored_clusters ==
              vision::PpfMatchOptions{}.prescored_clusters);
static_assert(OursPpfOptions{}.close_occlusion_penalty ==
              vision::PpfMatchOptions{}.close_occlusion_penalty);
static_assert(OursPpfOptions{}.remove_background_planes ==
              vision::PpfMatchOptions{}.remove_background_planes);

class OursPpfPipeline : public PpfPipeline {
 public:
  OursPpfPipeline(std::string name, const OursPpfOptions& o) : name_(std::move(name)) {
    learn_.sampling_distance = o.sampling_distance;
    match_.scene_sampling_distance = o.scene_sampling_distance;
    match_.reference_stride = o.reference_stride;
    match_.remove_background_planes = o.remove_background_planes;
    match_.prescored_clusters = o.prescored_clusters;
    match_.close_occlusion_penalty = o.close_occlusion_penalty;
    match_.threads = 1;
    whole_catalogue_ = o.whole_catalogue;
  }

  std::string_view name() const override { return name_; }
  bool decisive() const override { return true; }

  absl::Status Learn(const vision::OrientedCloud& model) override {
    model_.reset();
    absl::StatusOr<vision::PpfModel> m = vision::LearnPpfModel(model, learn_);
    if (!m.ok()) return m.status();
    bytes_ = static_cast<int64_t>(vision::EncodePpfModel(*m).size());
    model_ = *std::move(m);
    return absl::OkStatus();
  }

  absl::Status LearnOthers(const std::vector<const vision::OrientedCloud*>& others) override {
    others_.clear();
    if (!whole_catalogue_) return absl::OkStatus();
    for (const vision::OrientedCloud* cloud : others) {
      absl::StatusOr<vision::PpfModel> m = vision::LearnPpfModel(*cloud, learn_);
      if (!m.ok()) return m.status();
      others_.push_back(*std::move(m));
    }
    return absl::OkStatus();
  }

  absl::StatusOr<std::vector<Hypothesis>> Recognize(const vision::OrientedCloud& scene) override {
    if (!model_) return absl::FailedPreconditionError("no model learned");
    absl::StatusOr<vision::ShapeRecognition> r = vision::RecognizeShape(*model_, scene, match_);
    if (!r.ok()) return r.status();
    // The service's decision across its catalogue (server/shape_family.cc).
    std::vector<vision::ShapeRecognition> rivals;
    rivals.reserve(others_.size());
    for (const vision::PpfModel& other : others_) {
      absl::StatusOr<vision::ShapeRecognition> o = vision::RecognizeShape(other, scene, match_);
      if (!o.ok()) return o.status();
      rivals.push_back(*std::move(o));
    }
    if (!rivals.empty()) {
      std::vector<vision::ModelDetection> all;
      for (vision::ShapeDetection& d : r->detections) all.push_back({&*model_, &d});
      for (size_t k = 0; k < rivals.size(); ++k) {
        for (vision::ShapeDetection& d : rivals[k].detections) all.push_back({&others_[k], &d});
      }
      vision::SuppressExplained(all);
    }
    std::vector<Hypothesis> out;
    for (const vision::ShapeDetection& d : r->detections) {
      out.push_back({.pose = d.pose,
                     .present = d.present,
                     .score = d.score,
                     .margin = d.margin,
                     .close_occlusion = d.close_occlusion});
    }
    return out;
  }

  std::optional<int64_t> model_bytes() const override {
    return model_ ? std::optional<int64_t>(bytes_) : std::nullopt;
  }

 private:
  std::string name_;
  vision::PpfOptions learn_;
  vision::PpfMatchOptions match_;
  bool whole_catalogue_ = false;
  std::optional<vision::PpfModel> model_;
  std::vector<vision::PpfModel> others_;  // whole_catalogue_ only
  int64_t bytes_ = 0;
};

}  // namespace

std::unique_ptr<PpfPipeline> MakeOursPpfPipeline(std::string name, const OursPpfOptions& options) {
  return std::make_unique<OursPpfPipeline>(std::move(name), options);
}

}  // namespace bench

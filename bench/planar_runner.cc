#include "bench/planar_runner.h"

#include <time.h>

#include <chrono>
#include <functional>
#include <limits>
#include <memory>

#include <opencv2/core.hpp>
#include <opencv2/core/utility.hpp>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "bench/distractors.h"
#include "bench/planar_dataset.h"
#include "bench/sift_pipeline.h"
#include "bench/synthetic_scenes.h"
#include "bench/zernike_pipeline.h"
#include "vision/planar/planar_recognizer.h"

namespace bench {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

// OpenCV's FLANN builds its randomised KD-trees from cv::theRNG(), a process-wide generator.
// Without a reset before each catalogue is learned, a pipeline's index (and so its figures) would
// depend on which suites and pipelines ran before it.
constexpr uint64_t kLearnSeed = 0x1ea2;

// "data/boat/" and "data/boat" are both "boat".
std::string FolderName(const fs::path& dir) {
  fs::path p = fs::absolute(dir).lexically_normal();
  if (!p.has_filename()) p = p.parent_path();
  return p.filename().string();
}

// Suites are loaded one at a time so only one suite's images are in memory.
using SuiteLoader = std::function<absl::StatusOr<Suite>()>;

std::vector<std::pair<std::string, SuiteLoader>> SuiteLoaders(const PlanarBenchOptions& options) {
  std::vector<std::pair<std::string, SuiteLoader>> loaders;
  if (!options.datasets.empty()) {
    for (const fs::path& dir : options.datasets) {
      const std::string name = FolderName(dir);
      loaders.emplace_back(name,
                           [dir, name] { return LoadOxfordSuite(dir, name, kOxfordThresholdPx); });
    }
    return loaders;
  }
  const fs::path two_d = options.shared_data / "2d";
  loaders.emplace_back("box", [two_d] { return LoadBoxSuite(two_d / "box", kBoxThresholdPx); });
  if (!options.quick) {
    loaders.emplace_back("oxford_boat", [two_d] {
      return LoadOxfordSuite(two_d / "oxford_boat", "oxford_boat", kOxfordThresholdPx);
    });
    loaders.emplace_back("iguazu_noise", [two_d] {
      return LoadOxfordSuite(two_d / "iguazu_noise", "iguazu_noise", kIguazuThresholdPx);
    });
  }
  const SyntheticOptions synthetic = {.opencv_data = options.opencv_data, .quick = options.quick};
  loaders.emplace_back("synthetic", [synthetic] { return MakeSyntheticSuite(synthetic); });
  // graf1 -> graf3 is a pair from the Oxford graffiti sequence with its published reference
  // homography, as accurate as the other Oxford pairs', so it gets their threshold. Its own
  // one-model catalogue: graf1 is also a synthetic catalogue object.
  loaders.emplace_back("graf", [opencv_data = options.opencv_data] {
    return LoadGrafSuite(opencv_data, kOxfordThresholdPx);
  });
  loaders.emplace_back("low_texture", [synthetic] { return MakeLowTextureSuite(synthetic); });
  loaders.emplace_back("lookalikes", [synthetic] { return MakeLookalikeSuite(synthetic); });
  // Catalogue scaling, by ours and the fair peer only (the others add nothing to the question and
  // sift_per_model would query every model's descriptors per scene). Distractors are made once.
  const std::vector<int> sizes = options.quick ? std::vector<int>(kQuickCatalogueSizes.begin(),
                                                                  kQuickCatalogueSizes.end())
                                               : std::vector<int>(kCatalogueSizes.begin(),
                                                                  kCatalogueSizes.end());
  auto distractors = std::make_shared<absl::StatusOr<std::vector<ModelImage>>>(
      absl::UnknownError("not made yet"));
  for (int size : sizes) {
    loaders.emplace_back(
        absl::StrCat("catalogue_", size),
        [synthetic, size, largest = sizes.back(), distractors]() -> absl::StatusOr<Suite> {
          if (absl::IsUnknown(distractors->status())) {
            *distractors = MakeDistractors(synthetic.opencv_data,
                                           largest - SyntheticCatalogueSize(synthetic));
          }
          if (!distractors->ok()) return distractors->status();
          return MakeCatalogueScalingSuite(synthetic, **distractors, size, {"ours", "sift"});
        });
  }
  return loaders;
}

double ProcessCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

std::vector<std::unique_ptr<PlanarPipeline>> MakePipelines(bool ablation) {
  std::vector<std::unique_ptr<PlanarPipeline>> pipelines;
  pipelines.push_back(MakeZernikePipeline("ours", vision::PlanarOptions{}));
  pipelines.push_back(MakeZernikePipeline("paper", vision::PaperOptions()));
  if (ablation) {
    const auto ours_with = [](auto change) {
      vision::PlanarOptions o;
      change(o);
      return o;
    };
    pipelines.push_back(MakeZernikePipeline(
        "ours-lmeds", ours_with([](auto& o) { o.homography = vision::HomographyMethod::kLmeds; })));
    pipelines.push_back(MakeZernikePipeline(
        "ours-magsac",
        ours_with([](auto& o) { o.homography = vision::HomographyMethod::kMagsac; })));
    pipelines.push_back(MakeZernikePipeline(
        "ours-magnitude",
        ours_with([](auto& o) { o.descriptor = vision::DescriptorKind::kMagnitude; })));
    pipelines.push_back(MakeZernikePipeline(
        "ours-frontal", ours_with([](auto& o) { o.simulated_directions = 0; })));
    pipelines.push_back(MakeZernikePipeline(
        "ours-unexposed", ours_with([](auto& o) { o.simulated_gains.clear(); })));
    pipelines.push_back(MakeZernikePipeline(
        "ours-corners", ours_with([](auto& o) { o.blob_model_corners = 0; })));
    pipelines.push_back(MakeZernikePipeline("ours-blobs", ours_with([](auto& o) {
      o.blob_model_corners = std::numeric_limits<int>::max();
    })));
    pipelines.push_back(MakeZernikePipeline(
        "ours-unaligned", ours_with([](auto& o) { o.align_directly = false; })));
    pipelines.push_back(MakeZernikePipeline("ours-doubled", ours_with([](auto& o) {
      o.upsample_max_pixels = std::numeric_limits<double>::infinity();
    })));
    vision::PlanarOptions paper_ratio = vision::PaperOptions();
    paper_ratio.ratio_test = vision::PlanarOptions{}.ratio_test;
    pipelines.push_back(MakeZernikePipeline("paper-ratio", paper_ratio));
  }
  // The peer as find_object runs it by default (the one ratios are taken against), then the
  // per-model mode the bench ran before.
  pipelines.push_back(MakeSiftPipeline());
  pipelines.push_back(MakeSiftPipeline(SiftPerModelOptions()));
  return pipelines;
}

std::string OneLine(const ConditionResult& c, const std::vector<std::string>& order) {
  std::string line = absl::StrFormat("%-14s %-22s", c.suite, c.name);
  for (const std::string& p : order) {
    if (!c.by_pipeline.contains(p)) continue;
    const Tally& t = c.by_pipeline.at(p);
    line += absl::StrFormat("  %s %d/%d fp %d %.0f ms", p, t.recognised, t.objects,
                            t.false_positives, t.ms_per_image());
  }
  return line;
}

}  // namespace

absl::StatusOr<PlanarBenchResult> RunPlanarBench(const PlanarBenchOptions& options,
                                                 std::ostream& progress, bool progress_is_tty) {
  // The comparison is per core: every pipeline runs on one thread.
  cv::setNumThreads(1);

  PlanarBenchResult result;
  std::vector<std::unique_ptr<PlanarPipeline>> pipelines = MakePipelines(options.ablation);
  for (const auto& p : pipelines) result.pipelines.emplace_back(p->name());

  const auto loaders = SuiteLoaders(options);
  for (const std::string& name : options.suites) {
    if (std::none_of(loaders.begin(), loaders.end(), [&](const auto& l) { return l.first == name; })) {
      std::vector<std::string> known;
      for (const auto& l : loaders) known.push_back(l.first);
      return absl::InvalidArgumentError(absl::StrCat("unknown suite '", name, "'; the suites are ",
                                                     absl::StrJoin(known, ", ")));
    }
  }
  for (const auto& [suite_name, load] : loaders) {
    if (!options.suites.empty() &&
        std::find(options.suites.begin(), options.suites.end(), suite_name) == options.suites.end()) {
      continue;
    }
    absl::StatusOr<Suite> suite = load();
    if (!suite.ok()) {
      result.notes.push_back(absl::StrCat("skipped ", suite_name, ": ", suite.status().ToString()));
      progress << "[planar] " << result.notes.back() << "\n";
      continue;
    }
    result.suites_run.push_back(suite->name);
    progress << absl::StrFormat("[planar] %s: learning %d models, %d scenes\n", suite->name,
                                suite->models.size(), suite->scenes.size());
    std::vector<PlanarPipeline*> running;
    for (const auto& p : pipelines) {
      if (suite->pipelines.empty() ||
          std::find(suite->pipelines.begin(), suite->pipelines.end(), p->name()) !=
              suite->pipelines.end()) {
        running.push_back(p.get());
      }
    }
    for (PlanarPipeline* p : running) {
      cv::theRNG() = cv::RNG(kLearnSeed);
      for (const std::string& failure : p->Learn(suite->models)) {
        result.notes.push_back(absl::StrCat(std::string(p->name()), " could not learn ", failure));
        progress << "[planar] " << result.notes.back() << "\n";
      }
    }
    // One untimed call per pipeline on the suite's largest scene: the first call to need a larger
    // buffer pays for growing the heap, and without this that would be whichever pipeline runs
    // first (seen as 50-300 ms on sift, none on sift_per_model right after it).
    if (!suite->scenes.empty()) {
      const Scene& largest = *std::max_element(
          suite->scenes.begin(), suite->scenes.end(),
          [](const Scene& a, const Scene& b) { return a.gray.total() < b.gray.total(); });
      for (PlanarPipeline* p : running) p->Recognize(largest.gray).IgnoreError();
    }

    ConditionResult* current = nullptr;
    auto finish_condition = [&] {
      if (current != nullptr)
        progress << "[planar] " << OneLine(*current, result.pipelines) << "\n";
    };
    for (size_t i = 0; i < suite->scenes.size(); ++i) {
      const Scene& scene = suite->scenes[i];
      if (current == nullptr || current->name != scene.condition) {
        if (progress_is_tty) progress << "\r\033[K";
        finish_condition();
        result.conditions.push_back({scene.condition, suite->name, suite->threshold_px,
                                     suite->catalogue_scaling,
                                     static_cast<int>(suite->models.size()), {}});
        current = &result.conditions.back();
      }
      std::string status = absl::StrFormat("[%d/%d] %s", i + 1, suite->scenes.size(), scene.name);
      for (PlanarPipeline* p : running) {
        const std::string pipeline(p->name());
        const double cpu_start = ProcessCpuMs();
        const auto start = Clock::now();
        absl::StatusOr<Recognition> recognition = p->Recognize(scene.gray);
        const double ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
        const double cpu_ms = ProcessCpuMs() - cpu_start;
        if (!recognition.ok()) {
          result.notes.push_back(absl::StrCat(pipeline, " failed on ", scene.name, ": ",
                                              recognition.status().ToString()));
          progress << (progress_is_tty ? "\r\033[K" : "") << "[planar] " << result.notes.back()
                   << "\n";
          recognition = Recognition{};
        }
        const Tally t = ScoreScene(*suite, scene, *recognition, ms, cpu_ms);
        current->by_pipeline[pipeline].Add(t);
        if (!suite->catalogue_scaling) result.overall[pipeline].Add(t);
        status +=
            absl::StrFormat("  %s %d/%d%s", pipeline, t.recognised, t.objects,
                            t.false_positives > 0 ? absl::StrCat(" fp", t.false_positives) : "");
      }
      if (progress_is_tty) progress << "\r\033[K" << status << std::flush;
    }
    if (progress_is_tty) progress << "\r\033[K";
    finish_condition();
  }
  if (result.suites_run.empty()) {
    return absl::NotFoundError("no planar data could be loaded (see the skipped lines above)");
  }
  return result;
}

}  // namespace bench

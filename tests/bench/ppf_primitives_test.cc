// The shape matcher (vision/shape/ppf_matcher.h) on the bench's Primitives scenes
// (bench/ppf_scenes.h): cases the bench found, kept as regressions. Tuning seeds only.
#include <algorithm>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "bench/ppf_runner.h"
#include "bench/ppf_scenes.h"
#include "vision/shape/ppf_matcher.h"
#include "vision/shape/ppf_model.h"

namespace bench {
namespace {

int PresentCount(const vision::ShapeRecognition& r) {
  return static_cast<int>(std::count_if(r.detections.begin(), r.detections.end(),
                                        [](const vision::ShapeDetection& d) { return d.present; }));
}

// Tuning seed 39: a bin holding the other four Primitives and no elliptic prism. The prism model
// fitted inside the cuboid, its flat end on the cuboid's top and its curved side hidden just
// behind the cuboid's sides, was reported present (margin +0.008). The close-occlusion penalty
// makes it absent; without it (penalty 0) it is still reported.
TEST(PrimitivesRegressionTest, AnEllipticPrismInsideTheCuboidIsAbsent) {
  const std::vector<SceneObject> primitives = MakePrimitives();
  const auto prism = std::find_if(primitives.begin(), primitives.end(),
                                  [](const SceneObject& o) { return o.name == "elliptic_prism"; });
  ASSERT_NE(prism, primitives.end());
  const int target = static_cast<int>(prism - primitives.begin());
  const std::vector<SceneSpec> specs = SceneSpecs(target, kTuningSeedBase, kScenesPerCount,
                                                  kMaxAbsentScenes, kPrimitivesNoise, 1);
  const auto spec = std::find_if(specs.begin(), specs.end(),
                                 [](const SceneSpec& s) { return s.seed == 39; });
  ASSERT_NE(spec, specs.end());
  ASSERT_EQ(spec->instances, 0);
  const SyntheticScene scene = RenderScene(primitives, *spec);
  absl::StatusOr<vision::PpfModel> model = vision::LearnPpfModel(prism->model);
  ASSERT_TRUE(model.ok()) << model.status();

  vision::PpfMatchOptions without_penalty;
  without_penalty.close_occlusion_penalty = 0;
  absl::StatusOr<vision::ShapeRecognition> plain =
      vision::RecognizeShape(*model, scene.cloud, without_penalty);
  ASSERT_TRUE(plain.ok()) << plain.status();
  ASSERT_GE(PresentCount(*plain), 1);
  EXPECT_GT(plain->detections[0].close_occlusion, 0.1);

  absl::StatusOr<vision::ShapeRecognition> found = vision::RecognizeShape(*model, scene.cloud);
  ASSERT_TRUE(found.ok()) << found.status();
  EXPECT_EQ(PresentCount(*found), 0);
}

}  // namespace
}  // namespace bench

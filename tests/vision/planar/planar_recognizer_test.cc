#include "vision/planar/planar_recognizer.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <memory>
#include <random>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "tests/test_data.h"
#include "tests/vision/planar/soft_discs.h"

namespace vision {
namespace {

// A textured picture: random rectangles, ellipses and lines of random gray levels.
cv::Mat Texture(int width, int height, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> gray(0, 255), x(0, width - 1), y(0, height - 1), size(4, 40);
  cv::Mat img(height, width, CV_8UC1, cv::Scalar(gray(rng)));
  for (int i = 0; i < 120; ++i) {
    const cv::Point p(x(rng), y(rng));
    switch (i % 3) {
      case 0: cv::rectangle(img, cv::Rect(p, cv::Size(size(rng), size(rng))), gray(rng), -1); break;
      case 1: cv::ellipse(img, p, cv::Size(size(rng), size(rng)), gray(rng) % 180, 0, 360, gray(rng), -1); break;
      default: cv::line(img, p, cv::Point(x(rng), y(rng)), gray(rng), 1 + size(rng) / 10); break;
    }
  }
  cv::GaussianBlur(img, img, cv::Size(), 0.8);
  return img;
}

// The model warped onto `scene` by `h` (model -> scene).
cv::Mat PasteInto(const cv::Mat& background, const cv::Mat& model, const cv::Mat& h,
                  double gain = 1.0) {
  cv::Mat scene = background.clone();
  cv::Mat warped, mask;
  cv::warpPerspective(model, warped, h, scene.size(), cv::INTER_LINEAR);
  cv::warpPerspective(cv::Mat(model.size(), CV_8UC1, cv::Scalar(255)), mask, h, scene.size(),
                      cv::INTER_NEAREST);
  if (gain != 1.0) warped.convertTo(warped, CV_8U, gain);
  warped.copyTo(scene, mask);
  return scene;
}

// The model warped into a cluttered scene by `h`.
cv::Mat Scene(const cv::Mat& model, const cv::Mat& h, uint32_t seed, double gain = 1.0) {
  return PasteInto(Texture(640, 480, seed), model, h, gain);
}

cv::Mat Similarity(double scale, double angle_deg, double tx, double ty) {
  const double a = angle_deg * CV_PI / 180;
  return (cv::Mat_<double>(3, 3) << scale * std::cos(a), -scale * std::sin(a), tx,
          scale * std::sin(a), scale * std::cos(a), ty, 0, 0, 1);
}

double MeanCornerError(const PlanarDetection& d, const cv::Mat& truth, int width, int height) {
  const cv::Point2d corners[4] = {{0, 0}, {double(width), 0}, {double(width), double(height)},
                                  {0, double(height)}};
  double sum = 0;
  for (int i = 0; i < 4; ++i) {
    const cv::Mat p = truth * (cv::Mat_<double>(3, 1) << corners[i].x, corners[i].y, 1);
    const double u = p.at<double>(0) / p.at<double>(2), v = p.at<double>(1) / p.at<double>(2);
    sum += std::hypot(u - d.outline[i].x, v - d.outline[i].y);
  }
  return sum / 4;
}

std::shared_ptr<const PlanarCatalogue> CatalogueOf(const std::vector<cv::Mat>& models,
                                                   const PlanarOptions& options) {
  std::vector<PlanarCatalogueEntry> entries;
  for (size_t i = 0; i < models.size(); ++i) {
    auto learned = LearnPlanarModel(models[i], 0.2, options);
    EXPECT_TRUE(learned.ok()) << learned.status();
    entries.push_back({"object" + std::to_string(i),
                       std::make_shared<const PlanarModel>(std::move(learned).value())});
  }
  return PlanarCatalogue::Build(std::move(entries), options.descriptor).value();
}

int PresentCount(const PlanarRecognition& r, int entry) {
  int n = 0;
  for (const PlanarDetection& d : r.detections) n += d.present && d.entry == entry;
  return n;
}

// A pinhole camera (focal 800 px) looking at the model plane turned by `tilt_deg` about the
// in-plane axis at `axis_deg`, the model spun by `spin_deg` and centred at (cx, cy); at tilt 0 the
// model is shown at `scale`. Model pixels -> scene pixels.
cv::Mat TiltedView(cv::Size model, double tilt_deg, double axis_deg, double spin_deg, double scale,
                   double cx, double cy) {
  const double f = 800, depth = f / scale;
  const double axis = axis_deg * CV_PI / 180, tilt = tilt_deg * CV_PI / 180;
  cv::Mat r;
  cv::Rodrigues(cv::Vec3d(std::cos(axis), std::sin(axis), 0) * tilt, r);
  const cv::Mat plane = (cv::Mat_<double>(3, 3) << r.at<double>(0, 0), r.at<double>(0, 1), 0,
                         r.at<double>(1, 0), r.at<double>(1, 1), 0, r.at<double>(2, 0),
                         r.at<double>(2, 1), depth);
  const cv::Mat k = (cv::Mat_<double>(3, 3) << f, 0, cx, 0, f, cy, 0, 0, 1);
  const cv::Mat centre =
      (cv::Mat_<double>(3, 3) << 1, 0, -model.width / 2.0, 0, 1, -model.height / 2.0, 0, 0, 1);
  cv::Mat h = k * plane * Similarity(1, spin_deg, 0, 0) * centre;
  return h / h.at<double>(2, 2);
}

// `model` seen through `h` over `background`, rendered 4 times finer and area-averaged down as a
// camera integrates over its pixels (a tilted view shrinks the model along one direction).
cv::Mat PasteAntiAliased(const cv::Mat& background, const cv::Mat& model, const cv::Mat& h) {
  constexpr int kFine = 4;
  const cv::Mat fine = (cv::Mat_<double>(3, 3) << kFine, 0, 0.5 * kFine - 0.5, 0, kFine,
                        0.5 * kFine - 0.5, 0, 0, 1) * h;
  const cv::Size size(background.cols * kFine, background.rows * kFine);
  cv::Mat warped, alpha;
  cv::warpPerspective(model, warped, fine, size, cv::INTER_LINEAR);
  cv::warpPerspective(cv::Mat(model.size(), CV_8UC1, cv::Scalar(255)), alpha, fine, size,
                      cv::INTER_LINEAR);
  cv::resize(warped, warped, background.size(), 0, 0, cv::INTER_AREA);
  cv::resize(alpha, alpha, background.size(), 0, 0, cv::INTER_AREA);
  cv::Mat scene, a, w, b;
  alpha.convertTo(a, CV_32F, 1.0 / 255);
  warped.convertTo(w, CV_32F);
  background.convertTo(b, CV_32F);
  cv::Mat(b.mul(1 - a) + w).convertTo(scene, CV_8U);  // warped is premultiplied by alpha
  return scene;
}

TEST(LearnPlanarModel, SimulatedViewsAddFeaturesInModelPixels) {
  const cv::Mat image = Texture(320, 240, 71);
  PlanarOptions tilted;
  tilted.simulated_gains.clear();  // geometric views only
  PlanarOptions frontal = tilted;
  frontal.simulated_directions = 0;
  const auto only_frontal = LearnPlanarModel(image, 0.2, frontal);
  const auto with_views = LearnPlanarModel(image, 0.2, tilted);
  ASSERT_TRUE(only_frontal.ok() && with_views.ok());
  const size_t n = only_frontal->features.size();
  ASSERT_GT(with_views->features.size(), n + 100);
  EXPECT_LE(with_views->features.size(),
            n + PlanarOptions{}.simulated_directions * PlanarOptions{}.max_view_features);
  for (size_t i = 0; i < with_views->features.size(); ++i) {
    const PlanarFeature& f = with_views->features[i];
    if (i < n) {  // the frontal features come first, as learned without views
      EXPECT_EQ(f.x, only_frontal->features[i].x);
      EXPECT_EQ(f.y, only_frontal->features[i].y);
      EXPECT_EQ(f.phase_descriptor, only_frontal->features[i].phase_descriptor);
    }
    EXPECT_GE(f.x, 0);
    EXPECT_GE(f.y, 0);
    EXPECT_LT(f.x, 320);
    EXPECT_LT(f.y, 240);
    EXPECT_GT(f.scale, 0);
  }
  // The paper learns the frontal image only.
  const auto paper = LearnPlanarModel(image, 0.2, PaperOptions());
  ASSERT_TRUE(paper.ok());
  EXPECT_EQ(paper->features.size(), n);
}

// Out of plane: 60 degrees off the plane's normal compresses the object 2:1 along one direction,
// which neither the corners nor the Zernike disk are invariant to; features learned from
// simulated tilted views are.
TEST(RecognizePlanar, FindsAViewTiltedBySixtyDegrees) {
  const cv::Mat model = Texture(320, 240, 81);
  const auto catalogue = CatalogueOf({model}, {});
  for (const double axis : {15.0, 80.0, 130.0}) {
    SCOPED_TRACE(testing::Message() << "tilt axis " << axis);
    const cv::Mat h = TiltedView(model.size(), 60, axis, 40, 1.1, 320, 240);
    const cv::Mat scene = PasteAntiAliased(Texture(640, 480, 82), model, h);
    const auto result = RecognizePlanar(*catalogue, scene, {});
    ASSERT_TRUE(result.ok()) << result.status();
    ASSERT_EQ(PresentCount(*result, 0), 1);
    EXPECT_LT(MeanCornerError(result->detections[0], h, 320, 240), 3.0);
  }
}

// Each over-exposed view that clips some pixel adds at most max_view_features features, after the
// geometric views'.
TEST(LearnPlanarModel, OverExposedViewsAddFeaturesAfterTheGeometricOnes) {
  const cv::Mat image = Texture(320, 240, 73);
  PlanarOptions unexposed;
  unexposed.simulated_gains.clear();
  const auto without = LearnPlanarModel(image, 0.2, unexposed);
  PlanarOptions one_stop;
  one_stop.simulated_gains = {2.0};
  const auto with = LearnPlanarModel(image, 0.2, one_stop);
  ASSERT_TRUE(without.ok() && with.ok());
  const size_t n = without->features.size();
  ASSERT_GT(with->features.size(), n + 100);
  EXPECT_LE(with->features.size(), n + one_stop.max_view_features);
  for (size_t i = 0; i < n; ++i) {
    EXPECT_EQ(with->features[i].phase_descriptor, without->features[i].phase_descriptor);
  }
  // A picture the gain clips nowhere: the view would repeat the frontal features.
  cv::Mat dark;
  image.convertTo(dark, CV_8U, 0.45);  // at most 115: times 2 is still below white
  const auto dark_without = LearnPlanarModel(dark, 0.2, unexposed);
  const auto dark_with = LearnPlanarModel(dark, 0.2, one_stop);
  ASSERT_TRUE(dark_without.ok() && dark_with.ok());
  EXPECT_EQ(dark_with->features.size(), dark_without->features.size());
  // The paper learns no exposed view.
  EXPECT_TRUE(PaperOptions().simulated_gains.empty());
}

// One stop over-exposed, clipped at white: the corners of the picture's bright half are gone or
// moved, and those the over-exposed views learned are found instead.
TEST(RecognizePlanar, FindsAnOverExposedView) {
  PlanarOptions unexposed;
  unexposed.simulated_gains.clear();
  const cv::Mat centre = (cv::Mat_<double>(3, 3) << 1, 0, -160, 0, 1, -120, 0, 0, 1);
  const cv::Mat h = Similarity(1.0, 30, 320, 240) * centre;
  // Without the views the four objects keep less than half the inliers (a third when written).
  int inliers_with = 0, inliers_without = 0;
  for (uint32_t seed : {91u, 93u, 95u, 97u}) {
    SCOPED_TRACE(testing::Message() << "seed " << seed);
    const cv::Mat model = Texture(320, 240, seed);
    const cv::Mat scene = Scene(model, h, seed + 1, 2.0);
    const auto with = RecognizePlanar(*CatalogueOf({model}, {}), scene, {});
    ASSERT_TRUE(with.ok()) << with.status();
    ASSERT_EQ(PresentCount(*with, 0), 1);
    EXPECT_LT(MeanCornerError(with->detections[0], h, 320, 240), 3.0);
    inliers_with += with->detections[0].inliers;
    const auto without = RecognizePlanar(*CatalogueOf({model}, unexposed), scene, unexposed);
    ASSERT_TRUE(without.ok()) << without.status();
    inliers_without += without->detections[0].inliers;
  }
  EXPECT_GT(inliers_with, 2 * inliers_without);
}

TEST(LearnPlanarModel, RejectsBadInput) {
  EXPECT_EQ(LearnPlanarModel(cv::Mat(), 0.1).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_FALSE(LearnPlanarModel(Texture(20, 20, 1), 0.1).ok());
  EXPECT_FALSE(LearnPlanarModel(Texture(200, 200, 1), 0).ok());
  EXPECT_FALSE(LearnPlanarModel(Texture(200, 200, 1), std::nan("")).ok());
  const auto flat = LearnPlanarModel(cv::Mat(200, 200, CV_8UC1, cv::Scalar(128)), 0.1);
  ASSERT_FALSE(flat.ok());
  EXPECT_NE(flat.status().message().find("texture"), std::string::npos);
}

TEST(LearnPlanarModel, FeaturesHaveDescriptorsAndStability) {
  const auto model = LearnPlanarModel(Texture(320, 240, 7), 0.2);
  ASSERT_TRUE(model.ok()) << model.status();
  EXPECT_GT(model->features.size(), 50u);
  for (const PlanarFeature& f : model->features) {
    EXPECT_FALSE(f.magnitude_descriptor.empty());
    EXPECT_FALSE(f.phase_descriptor.empty());
    EXPECT_GT(f.phase_stability, 0);
    EXPECT_LE(f.phase_stability, 1);
  }
}

void ExpectFoundPrecisely(const PlanarOptions& options, const cv::Mat& background) {
  const cv::Mat model = Texture(320, 240, 11);
  const auto catalogue = CatalogueOf({model}, options);
  const cv::Mat h = Similarity(0.9, 25, 200, 60);
  const cv::Mat scene = PasteInto(background, model, h);
  const auto result = RecognizePlanar(*catalogue, scene, options);
  ASSERT_TRUE(result.ok()) << result.status();
  ASSERT_FALSE(result->detections.empty());
  const PlanarDetection& d = result->detections[0];
  EXPECT_TRUE(d.present);
  EXPECT_GT(d.score, 0.99);
  EXPECT_LT(MeanCornerError(d, h, 320, 240), 3.0) << d.inliers << " of " << d.matches;
}

// A smooth picture found from 11 blobs: their fit is pixels off at the corners, and direct
// alignment of the model's picture makes it exact.
TEST(RecognizePlanar, DirectAlignmentMakesAFitOnAFewBlobsExact) {
  const PlanarOptions options;
  PlanarOptions unaligned = options;
  unaligned.align_directly = false;
  const cv::Mat model = SoftDiscs(256, 192, 10);
  const auto catalogue = CatalogueOf({model}, options);
  ASSERT_TRUE(catalogue->has_blobs());
  ASSERT_FALSE(catalogue->entries()[0].model->picture.pixels.empty());
  const cv::Mat h = Similarity(0.9, 25, 200, 60);
  const cv::Mat scene = Scene(model, h, 110);
  const auto aligned = RecognizePlanar(*catalogue, scene, options);
  const auto by_points = RecognizePlanar(*catalogue, scene, unaligned);
  ASSERT_TRUE(aligned.ok() && by_points.ok());
  const PlanarDetection& a = aligned->detections[0];
  const PlanarDetection& p = by_points->detections[0];
  ASSERT_TRUE(a.present && p.present);
  EXPECT_GT(MeanCornerError(p, h, 256, 192), 3.0);
  EXPECT_LT(MeanCornerError(a, h, 256, 192), 0.2);
  EXPECT_EQ(a.inliers, p.inliers);  // alignment refines the pose, not the evidence
}

TEST(LearnPlanarModel, KeepsAPictureAtMost320PixelsLong) {
  const auto small = LearnPlanarModel(Texture(320, 240, 7), 0.2);
  ASSERT_TRUE(small.ok()) << small.status();
  EXPECT_EQ(small->picture.width, 320);
  EXPECT_EQ(small->picture.height, 240);
  const auto large = LearnPlanarModel(Texture(800, 500, 7), 0.2);
  ASSERT_TRUE(large.ok()) << large.status();
  EXPECT_EQ(large->picture.width, 320);
  EXPECT_EQ(large->picture.height, 200);
  EXPECT_EQ(large->picture.pixels.size(), 320u * 200u);
}

// Blobs are learned for a picture with few corners only, and a catalogue searches scenes for them
// only when it holds such a model.
TEST(LearnPlanarModel, LearnsBlobsOnlyFromAPictureWithFewCorners) {
  const PlanarOptions options;
  const cv::Mat soft = SoftDiscs(256, 192, 10);
  const cv::Mat textured = Texture(320, 240, 7);
  ASSERT_LT(DetectPlanarKeypoints(soft, options.max_model_features, PaperOptions()).size(),
            static_cast<size_t>(options.blob_model_corners));
  ASSERT_GE(DetectPlanarKeypoints(textured, options.max_model_features, PaperOptions()).size(),
            static_cast<size_t>(options.blob_model_corners));
  const auto soft_model = LearnPlanarModel(soft, 0.2, options);
  const auto textured_model = LearnPlanarModel(textured, 0.2, options);
  ASSERT_TRUE(soft_model.ok() && textured_model.ok());
  EXPECT_TRUE(soft_model->has_blobs);
  EXPECT_FALSE(textured_model->has_blobs);
  PlanarOptions never = options;
  never.blob_model_corners = 0;
  const auto soft_without = LearnPlanarModel(soft, 0.2, never);
  ASSERT_TRUE(soft_without.ok()) << soft_without.status();
  EXPECT_FALSE(soft_without->has_blobs);
  EXPECT_GT(soft_model->features.size(), soft_without->features.size());

  const auto entry = [](const absl::StatusOr<PlanarModel>& m) {
    return PlanarCatalogueEntry{"m", std::make_shared<PlanarModel>(*m)};
  };
  const auto textured_only = PlanarCatalogue::Build({entry(textured_model)}, options.descriptor);
  const auto mixed =
      PlanarCatalogue::Build({entry(textured_model), entry(soft_model)}, options.descriptor);
  ASSERT_TRUE(textured_only.ok() && mixed.ok());
  EXPECT_FALSE((*textured_only)->has_blobs());
  EXPECT_TRUE((*mixed)->has_blobs());
  // Blobs in the scene only against the catalogue that needs them.
  const cv::Mat scene = Scene(textured, Similarity(0.9, 25, 160, 40), 5);
  const auto corners_only = RecognizePlanar(**textured_only, scene, options);
  const auto with_blobs = RecognizePlanar(**mixed, scene, options);
  ASSERT_TRUE(corners_only.ok() && with_blobs.ok());
  EXPECT_GT(with_blobs->scene_features, corners_only->scene_features);
}

TEST(RecognizePlanar, FindsAWarpedObjectInClutterPrecisely) {
  ExpectFoundPrecisely({}, Texture(640, 480, 12));
}

// Every match lands where the homography puts it, but at a scale the homography does not predict:
// such matches are chance, as when a steep perspective fit crowds the model's points together and
// unrelated matches fall within the inlier distance (the bench's false positives before the scale
// check). Made by scaling the learned features' scales: three times is refused, 1.5 times (within
// the detector's sampling of scale) is not.
TEST(RecognizePlanar, MatchesAtAScaleTheFitDoesNotPredictAreNoInliers) {
  const cv::Mat model = Texture(320, 240, 7);
  const cv::Mat scene = Scene(model, Similarity(1.2, 20, 150, 60), 8);
  for (const auto& [factor, present] : {std::pair{1.0f, 1}, {1.5f, 1}, {3.0f, 0}}) {
    PlanarModel learned = LearnPlanarModel(model, 0.2).value();
    for (PlanarFeature& f : learned.features) f.scale *= factor;
    std::vector<PlanarCatalogueEntry> entries;
    entries.push_back({"object", std::make_shared<const PlanarModel>(std::move(learned))});
    const auto catalogue = PlanarCatalogue::Build(std::move(entries), DescriptorKind::kPhase).value();
    const auto result = RecognizePlanar(*catalogue, scene, {});
    ASSERT_TRUE(result.ok());
    EXPECT_EQ(PresentCount(*result, 0), present) << "scales times " << factor;
  }
}

// The paper's LMedS needs most matches right, as in Kim and Kweon's scenes of objects on a plain
// table; in clutter it breaks (the bench measures how often).
TEST(PaperOptions, FindsAWarpedObjectOnAPlainBackgroundPrecisely) {
  ExpectFoundPrecisely(PaperOptions(), cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)));
}

TEST(RecognizePlanar, InvariantToRotationScaleAndGain) {
  const cv::Mat model = Texture(320, 240, 21);
  const auto catalogue = CatalogueOf({model}, {});
  struct Case {
    double scale, angle, gain;
  };
  for (const Case c : {Case{1.0, 90, 1.0}, Case{0.6, 200, 1.0}, Case{1.4, -40, 1.0},
                       Case{1.0, 10, 0.5}, Case{1.0, 10, 1.8}}) {
    SCOPED_TRACE(testing::Message() << "scale " << c.scale << " angle " << c.angle << " gain " << c.gain);
    // Rotate about the model centre, then put that centre in the middle of the scene.
    const cv::Mat centre = (cv::Mat_<double>(3, 3) << 1, 0, -160, 0, 1, -120, 0, 0, 1);
    const cv::Mat h = Similarity(c.scale, c.angle, 320, 240) * centre;
    const auto result = RecognizePlanar(*catalogue, Scene(model, h, 22, c.gain), {});
    ASSERT_TRUE(result.ok()) << result.status();
    ASSERT_EQ(PresentCount(*result, 0), 1);
    EXPECT_LT(MeanCornerError(result->detections[0], h, 320, 240), 3.0);
  }
}

TEST(RecognizePlanar, SaysNotPresentForSceneWithoutTheObject) {
  const auto catalogue = CatalogueOf({Texture(320, 240, 31), Texture(320, 240, 32)}, {});
  for (uint32_t seed : {33u, 34u, 35u}) {
    const auto result = RecognizePlanar(*catalogue, Texture(640, 480, seed), {});
    ASSERT_TRUE(result.ok());
    ASSERT_EQ(result->detections.size(), 2u);  // one absent entry per object
    for (const PlanarDetection& d : result->detections) {
      EXPECT_FALSE(d.present);
      EXPECT_LT(d.score, 0.5) << "inliers " << d.inliers << " of " << d.matches << " seed " << seed
                              << " outline " << d.outline[0].x << "," << d.outline[0].y << " "
                              << d.outline[1].x << "," << d.outline[1].y << " " << d.outline[2].x
                              << "," << d.outline[2].y;
    }
  }
}

TEST(RecognizePlanar, CountsSeveralObjectsAndInstances) {
  const cv::Mat a = Texture(200, 150, 41), b = Texture(200, 150, 42);
  const auto catalogue = CatalogueOf({a, b}, {});
  cv::Mat scene = Scene(a, Similarity(1.0, 0, 20, 20), 43);
  cv::Mat h2 = Similarity(0.9, 30, 420, 40), hb = Similarity(1.0, -20, 150, 280);
  cv::Mat warped, mask;
  for (const auto& [img, h] : {std::pair{a, h2}, std::pair{b, hb}}) {
    cv::warpPerspective(img, warped, h, scene.size());
    cv::warpPerspective(cv::Mat(img.size(), CV_8UC1, cv::Scalar(255)), mask, h, scene.size(),
                        cv::INTER_NEAREST);
    warped.copyTo(scene, mask);
  }
  const auto result = RecognizePlanar(*catalogue, scene, {});
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(PresentCount(*result, 0), 2);
  EXPECT_EQ(PresentCount(*result, 1), 1);
}

// A large view of one object: after the first instance, its leftover matches (features of other
// simulated views of the same points) fit the same place again; that is no second instance.
TEST(RecognizePlanar, ALargeViewIsOneInstance) {
  for (const auto& [seed, scale, angle] :
       std::vector<std::tuple<uint32_t, double, double>>{{3, 2.5, 0}, {5, 2.0, 25}}) {
    const cv::Mat a = Texture(200, 150, 100 + seed);
    const auto catalogue = CatalogueOf({a}, {});
    const cv::Mat h = Similarity(scale, angle, 320 - scale * 100, 240 - scale * 75);
    const auto result = RecognizePlanar(*catalogue, Scene(a, h, 200 + seed), {});
    ASSERT_TRUE(result.ok()) << result.status();
    ASSERT_EQ(PresentCount(*result, 0), 1) << "seed " << seed;
    // And it is the view: before the scale check, seed 5's one instance was a chance fit 777 px
    // off, found first, which hid the right one as its repeat.
    EXPECT_LE(MeanCornerError(result->detections[0], h, a.cols, a.rows), 2.0) << "seed " << seed;
  }
}

// Two copies of one object, the second lying over a third of the first: both are reported.
TEST(RecognizePlanar, OverlappingCopiesAreTwoInstances) {
  const cv::Mat a = Texture(200, 150, 41);
  const auto catalogue = CatalogueOf({a}, {});
  const cv::Mat below = Similarity(1.0, 0, 100, 100), above = Similarity(1.0, 0, 233, 100);
  const cv::Mat scene = PasteInto(Scene(a, below, 43), a, above);
  const auto result = RecognizePlanar(*catalogue, scene, {});
  ASSERT_TRUE(result.ok()) << result.status();
  EXPECT_EQ(PresentCount(*result, 0), 2);
}

TEST(LearnPlanarModel, StopsWhenAsked) {
  const auto model = LearnPlanarModel(Texture(640, 480, 53), 0.2, {}, [] { return true; });
  EXPECT_EQ(model.status().code(), absl::StatusCode::kCancelled);
}

TEST(RecognizePlanar, StopsWhenAsked) {
  const auto catalogue = CatalogueOf({Texture(320, 240, 51)}, {});
  const auto result = RecognizePlanar(*catalogue, Texture(640, 480, 52), {}, [] { return true; });
  EXPECT_EQ(result.status().code(), absl::StatusCode::kCancelled);
}

TEST(RecognizePlanar, RejectsDescriptorMismatchAndEmptyScene) {
  const auto catalogue = CatalogueOf({Texture(320, 240, 61)}, {});
  EXPECT_EQ(RecognizePlanar(*catalogue, Texture(64, 64, 1), PaperOptions()).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(RecognizePlanar(*catalogue, cv::Mat(), {}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

TEST(PlanarCatalogue, SameCatalogueSameResultWhateverTheCallersRandomState) {
  const cv::Mat model = Texture(320, 240, 81);
  const cv::Mat scene = Scene(model, Similarity(0.8, 40, 250, 50), 82);
  auto learned = LearnPlanarModel(model, 0.2);
  ASSERT_TRUE(learned.ok());
  const auto shared = std::make_shared<const PlanarModel>(std::move(learned).value());
  std::vector<PlanarRecognition> results;
  for (uint64_t state : {1u, 999u}) {
    cv::theRNG() = cv::RNG(state);
    const auto catalogue = PlanarCatalogue::Build({{"m", shared}}, DescriptorKind::kPhase).value();
    // Build leaves the caller's generator where it was.
    EXPECT_EQ(cv::theRNG().state, cv::RNG(state).state);
    auto r = RecognizePlanar(*catalogue, scene, {});
    ASSERT_TRUE(r.ok());
    results.push_back(std::move(r).value());
  }
  ASSERT_FALSE(results[0].detections.empty());
  EXPECT_EQ(results[0].detections[0].inliers, results[1].detections[0].inliers);
  EXPECT_EQ(results[0].detections[0].matches, results[1].detections[0].matches);
  EXPECT_EQ(results[0].detections[0].homography, results[1].detections[0].homography);
}

// Regression: a catalogue mixing descriptor lengths indexed truncated or uninitialised rows.
TEST(PlanarCatalogue, RefusesAModelOfAnotherDescriptorLength) {
  auto learned = LearnPlanarModel(Texture(320, 240, 91), 0.2);
  ASSERT_TRUE(learned.ok());
  PlanarModel shorter = *learned;
  for (PlanarFeature& f : shorter.features) f.phase_descriptor.pop_back();
  const auto catalogue = PlanarCatalogue::Build(
      {{"good", std::make_shared<const PlanarModel>(*learned)},
       {"short", std::make_shared<const PlanarModel>(std::move(shorter))}},
      DescriptorKind::kPhase);
  ASSERT_FALSE(catalogue.ok());
  EXPECT_EQ(catalogue.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(catalogue.status().message().find("'short'"), std::string::npos);
  // The magnitude index does not read phase descriptors: the same models build.
  EXPECT_TRUE(PlanarCatalogue::Build({{"good", std::make_shared<const PlanarModel>(*learned)}},
                                     DescriptorKind::kMagnitude)
                  .ok());
}

TEST(RecognizePlanar, EmptyCatalogueFindsNothing) {
  const auto catalogue = PlanarCatalogue::Build({}, DescriptorKind::kPhase).value();
  const auto result = RecognizePlanar(*catalogue, Texture(640, 480, 71), {});
  ASSERT_TRUE(result.ok());
  EXPECT_TRUE(result->detections.empty());
}

TEST(RecognizePlanar, BoxInSceneMatchesReference) {
  RECOG_REQUIRE_FILE(model_path, testdata::OpencvDoc("box.png"));
  RECOG_REQUIRE_FILE(scene_path, testdata::OpencvDoc("box_in_scene.png"));
  RECOG_REQUIRE_FILE(reference_path, testdata::Shared("2d/box/box_in_scene.H_ref.txt"));
  const cv::Mat model = cv::imread(model_path, cv::IMREAD_GRAYSCALE);
  const cv::Mat scene = cv::imread(scene_path, cv::IMREAD_GRAYSCALE);
  cv::Mat reference(3, 3, CV_64F);
  std::ifstream in(reference_path);
  for (int i = 0; i < 9; ++i) in >> reference.at<double>(i / 3, i % 3);
  const auto catalogue = CatalogueOf({model}, {});
  const auto result = RecognizePlanar(*catalogue, scene, {});
  ASSERT_TRUE(result.ok());
  ASSERT_EQ(PresentCount(*result, 0), 1);
  EXPECT_LE(MeanCornerError(result->detections[0], reference, model.cols, model.rows), 5.0);
}

// Regression: with the same picture learned twice, the catalogue-wide ratio test compared each
// match with its own copy and kept neither, so neither object was found.
TEST(RecognizePlanar, IdenticalModelsAreBothPresentWithEqualScores) {
  RECOG_REQUIRE_FILE(model_path, testdata::OpencvDoc("box.png"));
  RECOG_REQUIRE_FILE(scene_path, testdata::OpencvDoc("box_in_scene.png"));
  const cv::Mat model = cv::imread(model_path, cv::IMREAD_GRAYSCALE);
  const cv::Mat scene = cv::imread(scene_path, cv::IMREAD_GRAYSCALE);
  const auto catalogue = CatalogueOf({model, model}, {});
  const auto result = RecognizePlanar(*catalogue, scene, {});
  ASSERT_TRUE(result.ok());
  ASSERT_EQ(PresentCount(*result, 0), 1);
  ASSERT_EQ(PresentCount(*result, 1), 1);
  const PlanarDetection& a = result->detections[0];
  const PlanarDetection& b = result->detections[1];
  EXPECT_EQ(a.score, b.score);
  EXPECT_EQ(a.inliers, b.inliers);
  for (int c = 0; c < 4; ++c) {
    EXPECT_NEAR(a.outline[c].x, b.outline[c].x, 1e-9);
    EXPECT_NEAR(a.outline[c].y, b.outline[c].y, 1e-9);
  }
}

// Two look-alikes sharing half their picture (a brand's flavour variants): the one in view is
// found and the other, which matches the shared half as well, is reported absent.
TEST(RecognizePlanar, LookalikeSharingHalfThePictureIsNotReported) {
  const cv::Mat first = Texture(320, 240, 101);
  cv::Mat second = first.clone();
  Texture(160, 240, 102).copyTo(second(cv::Rect(160, 0, 160, 240)));
  const auto catalogue = CatalogueOf({first, second}, {});
  for (int shown = 0; shown < 2; ++shown) {
    const cv::Mat scene = Scene(shown == 0 ? first : second, Similarity(0.9, 25, 220, 60), 103);
    const auto result = RecognizePlanar(*catalogue, scene, {});
    ASSERT_TRUE(result.ok());
    EXPECT_EQ(PresentCount(*result, shown), 1) << "shown " << shown;
    EXPECT_EQ(PresentCount(*result, 1 - shown), 0) << "shown " << shown;
  }
}

// Look-alikes from photos, learned with blobs beside the corners: each model keeps its strongest
// points, and the two keep different ones of the half they share, so their matches there are
// distinct scene features a few pixels apart on the same content. Counting only the very same
// features as shared, the absent one kept a dozen matches of its own and was reported present
// (recog-bench planar's lookalikes with ours-blobs).
TEST(RecognizePlanar, LookalikeThatLearnedOtherPointsOfTheSharedHalfIsNotReported) {
  RECOG_REQUIRE_FILE(first_path, testdata::OpencvDoc("baboon.jpg"));
  RECOG_REQUIRE_FILE(other_path, testdata::OpencvDoc("fruits.jpg"));
  cv::Mat first, other;
  cv::resize(cv::imread(first_path, cv::IMREAD_GRAYSCALE), first, cv::Size(400, 400), 0, 0,
             cv::INTER_AREA);
  cv::resize(cv::imread(other_path, cv::IMREAD_GRAYSCALE), other, first.size(), 0, 0,
             cv::INTER_AREA);
  cv::Mat second = first.clone();
  other(cv::Rect(200, 0, 200, 400)).copyTo(second(cv::Rect(200, 0, 200, 400)));
  PlanarOptions options;
  options.blob_model_corners = std::numeric_limits<int>::max();  // blobs for textured models too
  const auto catalogue = CatalogueOf({first, second}, options);
  for (int shown = 0; shown < 2; ++shown) {
    const cv::Mat scene = Scene(shown == 0 ? first : second, Similarity(0.9, 25, 160, 40), 103);
    const auto result = RecognizePlanar(*catalogue, scene, options);
    ASSERT_TRUE(result.ok());
    EXPECT_EQ(PresentCount(*result, shown), 1) << "shown " << shown;
    EXPECT_EQ(PresentCount(*result, 1 - shown), 0) << "shown " << shown;
  }
}

// Two unrelated textures, learned and searched with blobs: the best fit had 10 inliers, but they
// were 4 points, each the same corner found at 2 or 3 neighbouring scales on the model and in the
// scene. Four correspondences fit a homography exactly, so that is no evidence; counted as 10, it
// reported the texture present with score 1 (docs/results.md, run 23).
TEST(RecognizePlanar, APointFoundAtSeveralScalesIsOneInlier) {
  PlanarOptions options;
  options.blob_model_corners = std::numeric_limits<int>::max();  // blobs for a textured model too
  const auto catalogue = CatalogueOf({Texture(256, 256, 71)}, options);
  const auto result = RecognizePlanar(*catalogue, Texture(320, 240, 72), options);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(PresentCount(*result, 0), 0);
  ASSERT_EQ(result->detections.size(), 1u);
  EXPECT_LT(result->detections[0].inliers, options.min_inliers);
}

// The right half of the object is one tile repeated: each of its corners has twins in the model,
// so the ratio test keeps none of their matches and the homography is found from the left half
// alone. Guided matching tells the twins apart by where the homography puts them, so the inliers
// the fit ends on span the whole object.
TEST(RecognizePlanar, InliersSpanAnObjectHalfMadeOfRepeatedTiles) {
  cv::Mat model = Texture(320, 240, 31);
  const cv::Mat tile = Texture(40, 40, 32);
  for (int y = 0; y < 240; y += 40) {
    for (int x = 160; x < 320; x += 40) tile.copyTo(model(cv::Rect(x, y, 40, 40)));
  }
  const auto catalogue = CatalogueOf({model}, {});
  const cv::Mat h = Similarity(1.1, 20, 220, 40);
  const auto result = RecognizePlanar(*catalogue, Scene(model, h, 33), {});
  ASSERT_TRUE(result.ok());
  ASSERT_EQ(PresentCount(*result, 0), 1);
  const PlanarDetection& d = result->detections[0];
  int on_tiles = 0;
  for (const Point2d& p : d.inlier_model) on_tiles += p.x > 170;
  EXPECT_GE(on_tiles, 8) << d.inlier_model.size() << " inliers, " << d.inliers << " unguided";
  EXPECT_LT(MeanCornerError(d, h, 320, 240), 1.0);
}

}  // namespace
}  // namespace vision

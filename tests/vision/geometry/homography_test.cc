#include "vision/geometry/homography.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include <gtest/gtest.h>

namespace vision {
namespace {

const Homography kTruth = {0.8, -0.25, 120, 0.2, 0.9, 60, 2e-4, -1e-4, 1};

struct Correspondences {
  std::vector<Point2d> model, scene;
  std::vector<bool> inlier;
};

// `count` model points in a 400x300 image mapped by kTruth with 0.3 px noise; a fraction of them
// replaced by random scene points.
Correspondences Make(int count, double outlier_fraction, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(0, 400), uy(0, 300), sx(0, 640), sy(0, 480);
  std::normal_distribution<double> noise(0, 0.3);
  Correspondences c;
  for (int i = 0; i < count; ++i) {
    const Point2d m{ux(rng), uy(rng)};
    Point2d s;
    const bool inlier = i >= outlier_fraction * count;
    if (inlier) {
      Apply(kTruth, m, &s);
      s.x += noise(rng);
      s.y += noise(rng);
    } else {
      s = {sx(rng), sy(rng)};
    }
    c.model.push_back(m);
    c.scene.push_back(s);
    c.inlier.push_back(inlier);
  }
  return c;
}

double MaxCornerError(const Homography& h) {
  double worst = 0;
  for (const Point2d& p : {Point2d{0, 0}, Point2d{400, 0}, Point2d{400, 300}, Point2d{0, 300}}) {
    Point2d a, b;
    EXPECT_TRUE(Apply(h, p, &a));
    Apply(kTruth, p, &b);
    worst = std::max(worst, std::hypot(a.x - b.x, a.y - b.y));
  }
  return worst;
}

TEST(EstimateHomography, ExactFromFourPoints) {
  const Correspondences c = Make(4, 0, 1);
  Correspondences exact = c;
  for (size_t i = 0; i < 4; ++i) Apply(kTruth, c.model[i], &exact.scene[i]);
  HomographyOptions options;
  options.method = HomographyMethod::kRansac;
  const auto fit = EstimateHomography(exact.model, exact.scene, options);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_LT(MaxCornerError(fit->h), 1e-6);
  EXPECT_EQ(fit->inliers, 4);
}

// Exact correspondences and more of them off by 1 px (inside the 4 px inlier distance):
// unweighted, the off ones are the majority the fit follows; weighted down, they no longer pull
// it away from the truth.
TEST(RefineHomography, WeightsScaleEachCorrespondence) {
  Correspondences c = Make(100, 0, 5);
  for (size_t i = 0; i < c.model.size(); ++i) Apply(kTruth, c.model[i], &c.scene[i]);
  std::vector<double> weights(c.model.size(), 1.0);
  for (size_t i = 0; i < 60; ++i) {
    c.scene[i].x += 1;
    weights[i] = 1e-4;
  }
  const HomographyFit plain = RefineHomography(c.model, c.scene, kTruth, 4);
  const HomographyFit weighted = RefineHomography(c.model, c.scene, kTruth, 4, weights);
  EXPECT_EQ(plain.inliers, 100);
  EXPECT_EQ(weighted.inliers, 100);
  EXPECT_GT(MaxCornerError(plain.h), 0.5);
  EXPECT_LT(MaxCornerError(weighted.h), 1e-3);
}

// Matches within the inlier distance can still be wrong (a repeated pattern, a neighbouring
// corner): a tenth of them 3 px off, all the same way, pull a least-squares fit 0.8 px off at
// the worst corner (0.23 px without them); the refit's robust loss all but ignores them.
TEST(RefineHomography, InliersFarFromTheRestDoNotPullTheFit) {
  Correspondences c = Make(100, 0, 7);
  for (size_t i = 0; i < 10; ++i) c.scene[i].x += 3;
  const HomographyFit fit = RefineHomography(c.model, c.scene, kTruth, 4);
  EXPECT_EQ(fit.inliers, 100);
  EXPECT_LT(MaxCornerError(fit.h), 0.45);
}

TEST(EstimateHomography, TooFewPointsIsNotFound) {
  const Correspondences c = Make(3, 0, 2);
  EXPECT_EQ(EstimateHomography(c.model, c.scene, {}).status().code(), absl::StatusCode::kNotFound);
}

class EveryMethod : public testing::TestWithParam<HomographyMethod> {};

TEST_P(EveryMethod, RecoversFromThirtyPercentOutliers) {
  const Correspondences c = Make(200, 0.3, 3);
  HomographyOptions options;
  options.method = GetParam();
  const auto fit = EstimateHomography(c.model, c.scene, options);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_LT(MaxCornerError(fit->h), 1.5);
  int agree = 0;
  for (size_t i = 0; i < c.inlier.size(); ++i) agree += (fit->inlier_mask[i] != 0) == c.inlier[i];
  EXPECT_GE(agree, 195);
}

INSTANTIATE_TEST_SUITE_P(Methods, EveryMethod,
                         testing::Values(HomographyMethod::kLmeds, HomographyMethod::kRansac,
                                         HomographyMethod::kMagsac));

TEST(EstimateHomography, RansacFamilySurvivesSeventyPercentOutliersWhereLmedsCannot) {
  const Correspondences c = Make(300, 0.7, 4);
  HomographyOptions options;
  for (HomographyMethod m : {HomographyMethod::kRansac, HomographyMethod::kMagsac}) {
    options.method = m;
    const auto fit = EstimateHomography(c.model, c.scene, options);
    ASSERT_TRUE(fit.ok()) << fit.status();
    EXPECT_LT(MaxCornerError(fit->h), 2.0);
  }
  options.method = HomographyMethod::kLmeds;
  const auto lmeds = EstimateHomography(c.model, c.scene, options);
  // The median residual is an outlier's when most matches are outliers: LMedS cannot tell.
  if (lmeds.ok()) EXPECT_GT(MaxCornerError(lmeds->h), 2.0);
}

// Regression: with many matches and a poor first sample the adaptive sample count exceeded INT_MAX
// and wrapped negative, ending the search after one sample (14 of 50 right fits at n = 1500).
TEST(EstimateHomography, MsacKeepsSearchingWithThousandsOfMatches) {
  HomographyOptions options;
  options.method = HomographyMethod::kRansac;
  int right = 0;
  constexpr int kTrials = 20;
  for (int seed = 0; seed < kTrials; ++seed) {
    const Correspondences c = Make(2000, 0.7, 100 + seed);
    options.seed = 0x5eed + seed;
    const auto fit = EstimateHomography(c.model, c.scene, options);
    if (fit.ok() && MaxCornerError(fit->h) < 2.0) ++right;
  }
  EXPECT_EQ(right, kTrials);
}

// Whether `h` puts the model's corners within 2 px of the truth's (false where one maps behind
// the camera, which MaxCornerError reports as a failure).
bool NearTruth(const Homography& h) {
  for (const Point2d& p : {Point2d{0, 0}, Point2d{400, 0}, Point2d{400, 300}, Point2d{0, 300}}) {
    Point2d a, b;
    if (!Apply(h, p, &a)) return false;
    Apply(kTruth, p, &b);
    if (std::hypot(a.x - b.x, a.y - b.y) >= 2.0) return false;
  }
  return true;
}

// 6 % inliers: a uniform sample is all inliers once in 80,000, beyond the 2,000 samples allowed;
// when the matches come best first, the ordered search tries the likely ones first. Here the
// order is right for most of them: the inliers in the first third, mixed with outliers.
TEST(EstimateHomography, OrderedSamplingFindsAFewGoodMatchesFirst) {
  HomographyOptions options;
  options.method = HomographyMethod::kRansac;
  int right_ordered = 0, right_uniform = 0;
  constexpr int kTrials = 10;
  for (int seed = 0; seed < kTrials; ++seed) {
    Correspondences c = Make(1500, 0.94, 300 + seed);
    // Outliers come first in Make's lists; interleave each inlier among the first 270 matches.
    std::vector<size_t> order;
    for (size_t i = 0; i < c.model.size(); ++i) order.push_back(i);
    std::mt19937 rng(seed);
    std::shuffle(order.begin(), order.end(), rng);
    std::stable_partition(order.begin(), order.end(), [&](size_t i) { return c.inlier[i]; });
    std::shuffle(order.begin(), order.begin() + 270, rng);
    Correspondences sorted;
    for (size_t i : order) {
      sorted.model.push_back(c.model[i]);
      sorted.scene.push_back(c.scene[i]);
    }
    options.seed = 0x5eed + seed;
    options.ordered = false;
    const auto uniform = EstimateHomography(sorted.model, sorted.scene, options);
    if (uniform.ok() && NearTruth(uniform->h)) ++right_uniform;
    options.ordered = true;
    const auto ordered = EstimateHomography(sorted.model, sorted.scene, options);
    if (ordered.ok() && NearTruth(ordered->h)) ++right_ordered;
  }
  EXPECT_EQ(right_ordered, kTrials);
  EXPECT_LE(right_uniform, kTrials / 2);
}

// A similarity scales every neighbourhood by its scale; a perspective map shrinks what it pushes
// away (w grows along x here).
TEST(LocalScale, IsTheSimilaritysScaleAndShrinksWithDistance) {
  const double a = 0.7;
  const Homography similarity{1.5 * std::cos(a), -1.5 * std::sin(a), 30,
                              1.5 * std::sin(a), 1.5 * std::cos(a), -20, 0, 0, 1};
  EXPECT_NEAR(LocalScale(similarity, {0, 0}), 1.5, 1e-12);
  EXPECT_NEAR(LocalScale(similarity, {400, -250}), 1.5, 1e-12);
  const Homography perspective{1, 0, 0, 0, 1, 0, 0.001, 0, 1};
  EXPECT_NEAR(LocalScale(perspective, {0, 0}), 1.0, 1e-12);
  EXPECT_NEAR(LocalScale(perspective, {1000, 0}), std::sqrt(1.0 / 8), 1e-12);  // area 1 / w^3, w = 2
}

TEST(AreaRatio, AffineMapsAreConsistent) {
  const std::array<Point2d, 4> m{Point2d{0, 0}, Point2d{10, 0}, Point2d{3, 8}, Point2d{9, 9}};
  std::array<Point2d, 4> s;
  for (int i = 0; i < 4; ++i) s[i] = {2 * m[i].x - 0.5 * m[i].y + 7, 0.3 * m[i].x + 1.5 * m[i].y};
  EXPECT_TRUE(AreaRatioConsistent(m, s, 1.1));
}

TEST(AreaRatio, ReflectionIsRejected) {
  const std::array<Point2d, 4> m{Point2d{0, 0}, Point2d{10, 0}, Point2d{3, 8}, Point2d{9, 9}};
  std::array<Point2d, 4> s;
  for (int i = 0; i < 4; ++i) s[i] = {-m[i].x, m[i].y};
  EXPECT_FALSE(AreaRatioConsistent(m, s, 10));
}

TEST(AreaRatio, ChangedRatioIsRejected) {
  const std::array<Point2d, 4> m{Point2d{0, 0}, Point2d{10, 0}, Point2d{3, 8}, Point2d{9, 9}};
  std::array<Point2d, 4> s = m;
  s[3] = {12, 30};  // the fourth point moved: A(p1 p2 p4) / A(p1 p2 p3) grows 3.3x
  EXPECT_FALSE(AreaRatioConsistent(m, s, 2.0));
  EXPECT_TRUE(AreaRatioConsistent(m, s, 10.0));
}

TEST(AreaRatio, CollinearIsRejected) {
  const std::array<Point2d, 4> m{Point2d{0, 0}, Point2d{1, 1}, Point2d{2, 2}, Point2d{9, 0}};
  EXPECT_FALSE(AreaRatioConsistent(m, m, 10));
}

TEST(PlausibleOutline, AcceptsRealViewsAndRejectsImpossibleOnes) {
  const Homography identity = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  EXPECT_TRUE(PlausibleOutline(identity, 400, 300, 8, 8));
  EXPECT_TRUE(PlausibleOutline(kTruth, 400, 300, 8, 8));
  const Homography mirrored = {-1, 0, 400, 0, 1, 0, 0, 0, 1};
  EXPECT_FALSE(PlausibleOutline(mirrored, 400, 300, 8, 8));
  const Homography tiny = {0.01, 0, 5, 0, 0.01, 5, 0, 0, 1};
  EXPECT_FALSE(PlausibleOutline(tiny, 400, 300, 8, 8));
  const Homography squashed = {1, 0, 0, 0, 0.05, 0, 0, 0, 1};
  EXPECT_FALSE(PlausibleOutline(squashed, 400, 300, 2, 8));
  // The horizon crosses the model: part of it would be behind the camera.
  const Homography horizon = {1, 0, 0, 0, 1, 0, 0.01, 0, 1 - 2.0};
  EXPECT_FALSE(PlausibleOutline(horizon, 400, 300, 8, 8));
}

}  // namespace
}  // namespace vision

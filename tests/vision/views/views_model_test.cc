#include "vision/views/views_model.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

namespace vision {
namespace {

ViewsModel Sample() {
  ViewsModel m;
  for (int i = 0; i < 3; ++i) {
    ViewsFeature f;
    f.mean = Eigen::Vector3d(0.01 * i, -0.02, 0.03 * i);
    f.covariance = Eigen::Matrix3d::Identity() * 1e-6 * (i + 1);
    f.covariance(0, 1) = f.covariance(1, 0) = 2e-7;
    f.weight = 0.2;
    m.features.push_back(f);
  }
  m.background_weight = 0.4;
  m.pixel_sigma = 1.25;
  m.size = 0.2;
  m.min_depth = 0.5;
  m.max_depth = 0.7;
  m.training_views = 40;
  return m;
}

// magic(4) version(4) five f64 (40) training views(4): the feature count is at byte 52.
constexpr size_t kCountOffset = 52;

TEST(ViewsModelCodec, RoundTripIsExact) {
  const ViewsModel m = Sample();
  const auto decoded = DecodeViewsModel(EncodeViewsModel(m));
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  ASSERT_EQ(decoded->features.size(), 3u);
  EXPECT_EQ(decoded->features[2].mean, m.features[2].mean);
  EXPECT_EQ(decoded->features[1].covariance, m.features[1].covariance);
  EXPECT_EQ(decoded->features[0].weight, 0.2);
  EXPECT_EQ(decoded->background_weight, 0.4);
  EXPECT_EQ(decoded->pixel_sigma, 1.25);
  EXPECT_EQ(decoded->size, 0.2);
  EXPECT_EQ(decoded->min_depth, 0.5);
  EXPECT_EQ(decoded->max_depth, 0.7);
  EXPECT_EQ(decoded->training_views, 40);
}

TEST(ViewsModelCodec, EveryTruncationIsAnErrorNotACrash) {
  const std::string bytes = EncodeViewsModel(Sample());
  for (size_t n = 0; n < bytes.size(); ++n) {
    const auto decoded = DecodeViewsModel(std::string_view(bytes).substr(0, n));
    ASSERT_FALSE(decoded.ok()) << "prefix of " << n << " bytes decoded";
    EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
  }
}

TEST(ViewsModelCodec, RejectsForeignFutureAndTrailingData) {
  const std::string bytes = EncodeViewsModel(Sample());
  EXPECT_FALSE(DecodeViewsModel("ZPLM\x02\0\0\0 a planar model").ok());
  std::string future = bytes;
  future[4] = 2;
  const auto decoded = DecodeViewsModel(future);
  ASSERT_FALSE(decoded.ok());
  EXPECT_NE(decoded.status().message().find("version 2"), std::string::npos);
  EXPECT_FALSE(DecodeViewsModel(bytes + "x").ok());
}

TEST(ViewsModelCodec, RejectsHostileCounts) {
  for (uint32_t count : {0u, 4u, 0xffffffffu}) {
    std::string bytes = EncodeViewsModel(Sample());
    std::memcpy(&bytes[kCountOffset], &count, sizeof(count));
    const auto decoded = DecodeViewsModel(bytes);
    ASSERT_FALSE(decoded.ok()) << count;
    EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
  }
}

TEST(ViewsModelCodec, RejectsNonFiniteAndInconsistentValues) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  auto refused = [](const ViewsModel& m, const char* why) {
    const auto decoded = DecodeViewsModel(EncodeViewsModel(m));
    if (decoded.ok()) return false;
    return decoded.status().message().find(why) != std::string::npos;
  };
  ViewsModel m = Sample();
  m.features[1].mean.x() = nan;
  EXPECT_TRUE(refused(m, "non-finite"));
  m = Sample();
  m.features[0].covariance(2, 2) = inf;
  EXPECT_TRUE(refused(m, "non-finite"));
  m = Sample();
  m.features[2].covariance(1, 1) = -1e-6;  // indefinite
  EXPECT_TRUE(refused(m, "positive definite"));
  m = Sample();
  m.features[0].weight = 0.3;  // sums to 1.1
  EXPECT_TRUE(refused(m, "sum"));
  m = Sample();
  m.pixel_sigma = nan;
  EXPECT_TRUE(refused(m, "sigma"));
  m = Sample();
  m.min_depth = 0.8;  // beyond max_depth
  EXPECT_TRUE(refused(m, "depth"));
}

}  // namespace
}  // namespace vision

#include "vision/planar/planar_model.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace vision {
namespace {

PlanarModel Sample() {
  PlanarModel m;
  m.image_width = 320;
  m.image_height = 240;
  m.width_m = 0.21;
  for (int i = 0; i < 3; ++i) {
    PlanarFeature f;
    f.x = 10.5f * i;
    f.y = 20.25f;
    f.scale = 2.0f + i;
    f.magnitude_descriptor.assign(kMagnitudeDescriptorSize, 0.2f);
    f.magnitude_descriptor[0] = 0.1f * i;
    f.magnitude_stability = 0.5f;
    f.phase_descriptor.assign(kPhaseDescriptorSize, -0.5f);
    f.phase_descriptor[1] = static_cast<float>(i);
    f.phase_stability = 0.75f;
    m.features.push_back(f);
  }
  m.image_points = {{0, 0}, {320, 0}, {320, 240}, {0, 240}};
  m.cad_points = {{0, 0, 0}, {0.21, 0, 0}, {0.21, 0.15, 0}, {0, 0.15, 0}};
  m.cad_model = "CAD bytes";
  m.cad_format = "ply";
  m.picture.width = 4;
  m.picture.height = 3;
  for (int i = 0; i < 12; ++i) m.picture.pixels.push_back(static_cast<uint8_t>(20 * i));
  m.has_blobs = true;
  return m;
}

// The bytes of `m` as format version `version` (1, 2 or 3) wrote them: no blob flag, and before
// version 3 no picture.
std::string EncodeAsVersion(PlanarModel m, char version) {
  if (version < 3) m.picture = {};
  std::string bytes = EncodePlanarModel(m);
  bytes.resize(bytes.size() - 1);                  // the blob flag
  if (version < 3) bytes.resize(bytes.size() - 8);  // the empty picture's width and height
  bytes[4] = version;
  return bytes;
}

TEST(PlanarModelCodec, RoundTripIsExact) {
  const PlanarModel m = Sample();
  const auto decoded = DecodePlanarModel(EncodePlanarModel(m));
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->image_width, 320);
  EXPECT_EQ(decoded->image_height, 240);
  EXPECT_EQ(decoded->width_m, 0.21);
  ASSERT_EQ(decoded->features.size(), 3u);
  EXPECT_EQ(decoded->features[2].x, 21.0f);
  EXPECT_EQ(decoded->features[2].magnitude_descriptor, m.features[2].magnitude_descriptor);
  EXPECT_EQ(decoded->features[1].phase_descriptor, m.features[1].phase_descriptor);
  EXPECT_EQ(decoded->features[0].phase_stability, 0.75f);
  EXPECT_EQ(decoded->image_points[2].x, 320);
  EXPECT_EQ(decoded->cad_points[1].x, 0.21);
  EXPECT_EQ(decoded->cad_model, "CAD bytes");
  EXPECT_EQ(decoded->cad_format, "ply");
  EXPECT_EQ(decoded->picture.width, 4);
  EXPECT_EQ(decoded->picture.height, 3);
  EXPECT_EQ(decoded->picture.pixels, m.picture.pixels);
  EXPECT_TRUE(decoded->has_blobs);
  PlanarModel none = m;
  none.picture = {};
  const auto without = DecodePlanarModel(EncodePlanarModel(none));
  ASSERT_TRUE(without.ok()) << without.status();
  EXPECT_TRUE(without->picture.pixels.empty());
}

TEST(PlanarModelCodec, RejectsAPictureOfAbsurdSize) {
  std::string bytes = EncodePlanarModel(Sample());
  // The picture's width is the u32 just before its 4 bytes of height, 12 pixels and the blob flag.
  const size_t width_at = bytes.size() - 1 - 12 - 8;
  bytes[width_at + 2] = '\x01';  // 65540 wide
  const auto decoded = DecodePlanarModel(bytes);
  ASSERT_FALSE(decoded.ok());
  EXPECT_NE(decoded.status().message().find("picture size"), std::string::npos);
}

TEST(PlanarModelCodec, ReadsVersionTwoWithoutAPicture) {
  PlanarModel m = Sample();
  const auto decoded = DecodePlanarModel(EncodeAsVersion(m, 2));
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->features.size(), 3u);
  EXPECT_TRUE(decoded->picture.pixels.empty());
  EXPECT_EQ(decoded->cad_format, "ply");
}

TEST(PlanarModelCodec, ReadsVersionThreeWithoutTheBlobFlag) {
  const PlanarModel m = Sample();
  const auto decoded = DecodePlanarModel(EncodeAsVersion(m, 3));
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_FALSE(decoded->has_blobs);
  EXPECT_EQ(decoded->picture.pixels, m.picture.pixels);
}

TEST(PlanarModelCodec, RejectsABlobFlagOtherThanZeroOrOne) {
  std::string bytes = EncodePlanarModel(Sample());
  bytes.back() = '\x02';
  const auto decoded = DecodePlanarModel(bytes);
  ASSERT_FALSE(decoded.ok());
  EXPECT_NE(decoded.status().message().find("blob flag"), std::string::npos);
}

TEST(PlanarModelCodec, EveryTruncationIsAnErrorNotACrash) {
  const std::string bytes = EncodePlanarModel(Sample());
  for (size_t n = 0; n < bytes.size(); ++n) {
    const auto decoded = DecodePlanarModel(std::string_view(bytes).substr(0, n));
    ASSERT_FALSE(decoded.ok()) << "prefix of " << n << " bytes decoded";
    EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
  }
}

TEST(PlanarModelCodec, RejectsForeignAndFutureData) {
  std::string bytes = EncodePlanarModel(Sample());
  EXPECT_FALSE(DecodePlanarModel("PNG\x0d\x0a not a model").ok());
  std::string future = bytes;
  future[4] = 5;  // format version
  const auto decoded = DecodePlanarModel(future);
  EXPECT_FALSE(decoded.ok());
  EXPECT_NE(decoded.status().message().find("version 5"), std::string::npos);
  EXPECT_FALSE(DecodePlanarModel(bytes + "x").ok());
}

TEST(PlanarModelCodec, RejectsNonFiniteValuesAndAbsurdCounts) {
  PlanarModel m = Sample();
  m.features[1].magnitude_descriptor[0] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(DecodePlanarModel(EncodePlanarModel(m)).ok());
  std::string bytes = EncodePlanarModel(Sample());
  // Feature count lives after magic(4) version(4) width(4) height(4) width_m(8) dims(4+4).
  bytes[32] = '\xff';
  bytes[33] = '\xff';
  bytes[34] = '\xff';
  EXPECT_FALSE(DecodePlanarModel(bytes).ok());
}

// Regression: descriptor lengths were never checked, so a model of another length (a future codec,
// a damaged blob) truncated rows or left floats uninitialised in the shared index.
TEST(PlanarModelCodec, RejectsDescriptorsOfAnotherLength) {
  for (int change : {-1, 1}) {
    PlanarModel m = Sample();
    for (PlanarFeature& f : m.features) f.phase_descriptor.resize(kPhaseDescriptorSize + change);
    const auto decoded = DecodePlanarModel(EncodePlanarModel(m));
    ASSERT_FALSE(decoded.ok());
    EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(decoded.status().message().find("descriptor lengths"), std::string::npos);
  }
  PlanarModel m = Sample();
  for (PlanarFeature& f : m.features) f.magnitude_descriptor.resize(kMagnitudeDescriptorSize + 1);
  EXPECT_FALSE(DecodePlanarModel(EncodePlanarModel(m)).ok());
}

// Version 1 put octave-o features (2^o - 1) / 2 px right of and below where the octave grid puts
// them; decoding moves them back (the octave follows from the scale: 2^o times [2, 3.17)).
TEST(PlanarModelCodec, ReadsVersionOneAndMovesCoarseOctaveFeatures) {
  PlanarModel m = Sample();
  m.features[0].scale = 2.5f;   // octave 0: no shift
  m.features[1].scale = 5.0f;   // octave 1: 0.5 px
  m.features[2].scale = 20.0f;  // octave 3: 3.5 px
  const auto decoded = DecodePlanarModel(EncodeAsVersion(m, 1));
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_FLOAT_EQ(decoded->features[0].x, m.features[0].x);
  EXPECT_FLOAT_EQ(decoded->features[1].x, m.features[1].x - 0.5f);
  EXPECT_FLOAT_EQ(decoded->features[1].y, m.features[1].y - 0.5f);
  EXPECT_FLOAT_EQ(decoded->features[2].x, m.features[2].x - 3.5f);
  // A scale from a hostile file cannot push a position to infinity.
  m.features[2].scale = 1e30f;
  const auto bounded = DecodePlanarModel(EncodeAsVersion(m, 1));
  ASSERT_TRUE(bounded.ok()) << bounded.status();
  EXPECT_TRUE(std::isfinite(bounded->features[2].x));
  m.features[2].scale = 20.0f;
  // The current version is read as written.
  const auto current = DecodePlanarModel(EncodePlanarModel(m));
  ASSERT_TRUE(current.ok());
  EXPECT_FLOAT_EQ(current->features[2].x, m.features[2].x);
}

}  // namespace
}  // namespace vision

#include "vision/planar/planar_model.h"

#include <algorithm>
#include <cmath>

#include "absl/strings/str_cat.h"
#include "vision/io/binary_codec.h"

namespace vision {
namespace {

constexpr std::string_view kMagic = "ZPLM";
// 2: coarse-octave feature positions on the octave grid's true origin (1 placed them off).
// 3: the frontal picture after the CAD format.
// 4: whether the model was learned with blobs, one byte after the picture.
constexpr uint32_t kFormatVersion = 4;
constexpr uint32_t kFirstVersionWithPicture = 3;
constexpr uint32_t kFirstVersionWithBlobFlag = 4;
constexpr uint32_t kFirstReadableVersion = 1;
constexpr uint32_t kMaxImageSide = 1 << 16;

absl::Status Malformed(std::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat("malformed planar model: ", std::string(what)));
}

bool Finite(float v) { return std::isfinite(v); }

// Version 1 mapped octave pixel j to input (j + 0.5) 2^o - 0.5 instead of 2^o j. The octave is
// recovered from the scale (2^o times an integration scale in [2, 2 * 2^(2/3)), the scale space's
// defaults when version 1 was written), bounded by the octaves an image of kMaxImageSide has: the
// scale comes from the file.
void MoveVersion1Position(PlanarFeature* f) {
  constexpr int kMaxOctave = 16;  // log2(kMaxImageSide)
  static_assert(kMaxImageSide == 1u << kMaxOctave);
  const int octave = std::clamp(
      static_cast<int>(std::floor(std::log2(f->scale / 2.0) + 1e-4)), 0, kMaxOctave);
  const float shift = 0.5f * (std::ldexp(1.0f, octave) - 1);
  f->x -= shift;
  f->y -= shift;
}

}  // namespace

std::string EncodePlanarModel(const PlanarModel& model) {
  ByteWriter w;
  w.PutRaw(kMagic);
  w.Put(kFormatVersion);
  w.Put(static_cast<uint32_t>(model.image_width));
  w.Put(static_cast<uint32_t>(model.image_height));
  w.Put(model.width_m);
  const uint32_t magnitude_dims =
      model.features.empty() ? 0 : static_cast<uint32_t>(model.features[0].magnitude_descriptor.size());
  const uint32_t phase_dims =
      model.features.empty() ? 0 : static_cast<uint32_t>(model.features[0].phase_descriptor.size());
  w.Put(magnitude_dims);
  w.Put(phase_dims);
  w.Put(static_cast<uint32_t>(model.features.size()));
  for (const PlanarFeature& f : model.features) {
    w.Put(f.x);
    w.Put(f.y);
    w.Put(f.scale);
    w.Put(f.magnitude_stability);
    w.Put(f.phase_stability);
    for (float v : f.magnitude_descriptor) w.Put(v);
    for (float v : f.phase_descriptor) w.Put(v);
  }
  w.Put(static_cast<uint32_t>(model.image_points.size()));
  for (const Point2d& p : model.image_points) {
    w.Put(p.x);
    w.Put(p.y);
  }
  w.Put(static_cast<uint32_t>(model.cad_points.size()));
  for (const Point3d& p : model.cad_points) {
    w.Put(p.x);
    w.Put(p.y);
    w.Put(p.z);
  }
  w.PutBytes(model.cad_model);
  w.PutBytes(model.cad_format);
  w.Put(static_cast<uint32_t>(model.picture.width));
  w.Put(static_cast<uint32_t>(model.picture.height));
  w.PutRaw(std::string_view(reinterpret_cast<const char*>(model.picture.pixels.data()),
                            model.picture.pixels.size()));
  w.Put(static_cast<uint8_t>(model.has_blobs ? 1 : 0));
  return std::move(w).Finish();
}

absl::StatusOr<PlanarModel> DecodePlanarModel(std::string_view bytes) {
  ByteReader r(bytes);
  if (!r.Expect(kMagic)) return Malformed("not a planar model (bad magic)");
  uint32_t version = 0;
  if (!r.Get(&version)) return Malformed("truncated header");
  if (version < kFirstReadableVersion || version > kFormatVersion) {
    return absl::InvalidArgumentError(
        absl::StrCat("planar model format version ", version, " is not supported (this build reads ",
                     kFirstReadableVersion, " to ", kFormatVersion, ")"));
  }
  PlanarModel model;
  uint32_t width = 0, height = 0, magnitude_dims = 0, phase_dims = 0, count = 0;
  if (!r.Get(&width) || !r.Get(&height) || !r.Get(&model.width_m) || !r.Get(&magnitude_dims) ||
      !r.Get(&phase_dims) || !r.Get(&count)) {
    return Malformed("truncated header");
  }
  if (width == 0 || height == 0 || width > kMaxImageSide || height > kMaxImageSide) {
    return Malformed(absl::StrCat("image size ", width, "x", height));
  }
  if (!std::isfinite(model.width_m) || model.width_m <= 0) return Malformed("width_m");
  if (count > 0 &&
      (magnitude_dims != kMagnitudeDescriptorSize || phase_dims != kPhaseDescriptorSize)) {
    return Malformed(absl::StrCat("descriptor lengths ", magnitude_dims, " and ", phase_dims,
                                  "; this build's planar models have ", kMagnitudeDescriptorSize,
                                  " and ", kPhaseDescriptorSize));
  }
  const size_t feature_bytes = sizeof(float) * (5 + magnitude_dims + phase_dims);
  if (count > r.remaining() / feature_bytes) return Malformed("feature count exceeds the data");
  model.image_width = static_cast<int>(width);
  model.image_height = static_cast<int>(height);
  model.features.resize(count);
  for (PlanarFeature& f : model.features) {
    f.magnitude_descriptor.resize(magnitude_dims);
    f.phase_descriptor.resize(phase_dims);
    bool ok = r.Get(&f.x) && r.Get(&f.y) && r.Get(&f.scale) && r.Get(&f.magnitude_stability) &&
              r.Get(&f.phase_stability);
    bool finite = Finite(f.x) && Finite(f.y) && Finite(f.scale) && Finite(f.magnitude_stability) &&
                  Finite(f.phase_stability);
    for (float& v : f.magnitude_descriptor) ok = ok && r.Get(&v), finite = finite && Finite(v);
    for (float& v : f.phase_descriptor) ok = ok && r.Get(&v), finite = finite && Finite(v);
    if (!ok) return Malformed("truncated features");
    if (!finite) return Malformed("non-finite feature value");
    if (f.scale <= 0) return Malformed("feature scale <= 0");
    if (version == 1) MoveVersion1Position(&f);
  }
  uint32_t points = 0;
  if (!r.Get(&points) || points > r.remaining() / (2 * sizeof(double))) {
    return Malformed("image point count");
  }
  model.image_points.resize(points);
  for (Point2d& p : model.image_points)
    if (!r.Get(&p.x) || !r.Get(&p.y)) return Malformed("truncated image points");
  if (!r.Get(&points) || points > r.remaining() / (3 * sizeof(double))) {
    return Malformed("CAD point count");
  }
  model.cad_points.resize(points);
  for (Point3d& p : model.cad_points)
    if (!r.Get(&p.x) || !r.Get(&p.y) || !r.Get(&p.z)) return Malformed("truncated CAD points");
  if (!r.GetBytes(&model.cad_model) || !r.GetBytes(&model.cad_format)) {
    return Malformed("truncated CAD model");
  }
  if (version >= kFirstVersionWithPicture) {
    uint32_t picture_width = 0, picture_height = 0;
    if (!r.Get(&picture_width) || !r.Get(&picture_height)) return Malformed("truncated picture");
    const bool none = picture_width == 0 && picture_height == 0;
    if (!none && (picture_width == 0 || picture_height == 0 ||
                  picture_width > static_cast<uint32_t>(kPlanarPictureLongSide) ||
                  picture_height > static_cast<uint32_t>(kPlanarPictureLongSide))) {
      return Malformed(absl::StrCat("picture size ", picture_width, "x", picture_height));
    }
    const size_t pixels = static_cast<size_t>(picture_width) * picture_height;
    if (pixels > r.remaining()) return Malformed("truncated picture");
    model.picture.width = static_cast<int>(picture_width);
    model.picture.height = static_cast<int>(picture_height);
    model.picture.pixels.resize(pixels);
    for (uint8_t& v : model.picture.pixels) {
      if (!r.Get(&v)) return Malformed("truncated picture");
    }
  }
  if (version >= kFirstVersionWithBlobFlag) {
    uint8_t has_blobs = 0;
    if (!r.Get(&has_blobs)) return Malformed("truncated blob flag");
    if (has_blobs > 1) return Malformed(absl::StrCat("blob flag ", has_blobs));
    model.has_blobs = has_blobs == 1;
  }
  if (r.remaining() != 0) return Malformed(absl::StrCat(r.remaining(), " trailing bytes"));
  return model;
}

}  // namespace vision

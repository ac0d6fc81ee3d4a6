#include "vision/views/views_model.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "vision/io/binary_codec.h"

namespace vision {
namespace {

constexpr std::string_view kMagic = "VGMM";
constexpr uint32_t kFormatVersion = 1;
// Mean (3), covariance upper triangle (6), weight (1).
constexpr size_t kFeatureBytes = sizeof(double) * 10;
// Weights are written as doubles, so a sum off by more than rounding means damage.
constexpr double kWeightSumTolerance = 1e-6;

absl::Status Malformed(std::string_view what) {
  return absl::InvalidArgumentError(absl::StrCat("malformed views model: ", std::string(what)));
}

bool Positive(double v) { return std::isfinite(v) && v > 0; }

}  // namespace

std::string EncodeViewsModel(const ViewsModel& model) {
  ByteWriter w;
  w.PutRaw(kMagic);
  w.Put(kFormatVersion);
  w.Put(model.background_weight);
  w.Put(model.pixel_sigma);
  w.Put(model.size);
  w.Put(model.min_depth);
  w.Put(model.max_depth);
  w.Put(static_cast<uint32_t>(model.training_views));
  w.Put(static_cast<uint32_t>(model.features.size()));
  for (const ViewsFeature& f : model.features) {
    for (int i = 0; i < 3; ++i) w.Put(f.mean[i]);
    for (int r = 0; r < 3; ++r)
      for (int c = r; c < 3; ++c) w.Put(f.covariance(r, c));
    w.Put(f.weight);
  }
  return std::move(w).Finish();
}

absl::StatusOr<ViewsModel> DecodeViewsModel(std::string_view bytes) {
  ByteReader r(bytes);
  if (!r.Expect(kMagic)) return Malformed("not a views model (bad magic)");
  uint32_t version = 0;
  if (!r.Get(&version)) return Malformed("truncated header");
  if (version != kFormatVersion) {
    return absl::InvalidArgumentError(absl::StrCat("views model format version ", version,
                                                   " is not supported (this build reads ",
                                                   kFormatVersion, ")"));
  }
  ViewsModel model;
  uint32_t views = 0, count = 0;
  if (!r.Get(&model.background_weight) || !r.Get(&model.pixel_sigma) || !r.Get(&model.size) ||
      !r.Get(&model.min_depth) || !r.Get(&model.max_depth) || !r.Get(&views) || !r.Get(&count)) {
    return Malformed("truncated header");
  }
  if (!std::isfinite(model.background_weight) || model.background_weight < 0 ||
      model.background_weight > 1) {
    return Malformed("background weight outside [0, 1]");
  }
  if (!Positive(model.pixel_sigma)) return Malformed("pixel sigma not finite and > 0");
  if (!Positive(model.size)) return Malformed("size not finite and > 0");
  if (!Positive(model.min_depth) || !Positive(model.max_depth) ||
      model.min_depth > model.max_depth) {
    return Malformed("depth range not finite, > 0 and ordered");
  }
  if (count == 0) return Malformed("no features");
  if (count > r.remaining() / kFeatureBytes) return Malformed("feature count exceeds the data");
  model.training_views = static_cast<int>(std::min<uint32_t>(views, 1u << 30));
  model.features.resize(count);
  double weight_sum = model.background_weight;
  for (ViewsFeature& f : model.features) {
    bool ok = true;
    for (int i = 0; i < 3; ++i) ok = ok && r.Get(&f.mean[i]);
    for (int row = 0; row < 3; ++row) {
      for (int c = row; c < 3; ++c) {
        ok = ok && r.Get(&f.covariance(row, c));
        f.covariance(c, row) = f.covariance(row, c);
      }
    }
    ok = ok && r.Get(&f.weight);
    if (!ok) return Malformed("truncated features");
    if (!f.mean.allFinite() || !f.covariance.allFinite() || !std::isfinite(f.weight)) {
      return Malformed("non-finite feature value");
    }
    if (f.weight < 0 || f.weight > 1) return Malformed("feature weight outside [0, 1]");
    // LLT fails on any matrix that is not positive definite (the stored triangle is symmetric).
    if (Eigen::LLT<Eigen::Matrix3d>(f.covariance).info() != Eigen::Success) {
      return Malformed("feature covariance not positive definite");
    }
    weight_sum += f.weight;
  }
  if (std::abs(weight_sum - 1) > kWeightSumTolerance) {
    return Malformed(absl::StrCat("weights sum to ", weight_sum, ", not 1"));
  }
  if (r.remaining() != 0) return Malformed(absl::StrCat(r.remaining(), " trailing bytes"));
  return model;
}

}  // namespace vision

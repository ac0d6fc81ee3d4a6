#include "vision/shape/ppf_model.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <utility>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "absl/status/status.h"
#include "vision/io/binary_codec.h"
#include "vision/shape/cloud_ops.h"
#include "vision/shape/ppf_features.h"

namespace vision {
namespace {

constexpr int kMinPoints = 16;
constexpr size_t kMaxSampledPoints = 65535;  // PpfEntry::point is 16 bits
constexpr float kNormalGroupAngle = static_cast<float>(30 * M_PI / 180);  // Vidal 2018
constexpr char kMagic[] = "PPFM";
constexpr uint32_t kVersion = 1;
constexpr int kMaxSymmetries = 64;  // the largest finite rotation group of a solid is 60
// How far SelfOverlap's refinement may turn a candidate symmetry (an axis off by a degree or so).
constexpr double kMaxSymmetryRefinement = 5 * M_PI / 180;
// The smallest rotation a found symmetry group can hold: 2 pi / 8, less the refinement.
constexpr double kMinSymmetryAngle = 2 * M_PI / 8 - kMaxSymmetryRefinement;

bool Finite(const Eigen::Vector3f& v) { return v.allFinite(); }

absl::Status ValidateOptions(const PpfOptions& o) {
  if (!(o.sampling_distance >= 0.01 && o.sampling_distance <= 0.5)) {
    return absl::InvalidArgumentError("sampling_distance must be in [0.01, 0.5]");
  }
  if (o.angle_steps < 4 || o.angle_steps > 64) {
    return absl::InvalidArgumentError("angle_steps must be in [4, 64]");
  }
  return absl::OkStatus();
}

// Builds offsets/entries in two passes over all ordered pairs (count, then fill) so no per-pair
// temporary is stored: the table is the only O(n^2) allocation.
absl::Status BuildTable(PpfModel& model, const StopRequested& stop) {
  const PpfQuantizer quant(model.options.sampling_distance, model.options.angle_steps,
                           model.diameter);
  const auto& pts = model.points.points;
  const auto& nrm = model.points.normals;
  const int n = static_cast<int>(pts.size());
  std::vector<int> keys(static_cast<size_t>(n));
  std::vector<uint16_t> alphas(static_cast<size_t>(n));
  std::vector<uint32_t> counts(static_cast<size_t>(quant.KeyCount()) + 1, 0);
  for (int pass = 0; pass < 2; ++pass) {
    for (int i = 0; i < n; ++i) {
      if (stop && stop()) return absl::CancelledError("model learning cancelled");
      const Eigen::Matrix3f align = AlignToX(nrm[i]);
      for (int j = 0; j < n; ++j) {
        float f[4];
        if (j == i || !quant.Features(pts[i], nrm[i], pts[j], nrm[j], f)) continue;
        const int key = quant.KeyOf(f);
        if (pass == 0) {
          ++counts[key + 1];
        } else {
          model.entries[model.offsets[key] + counts[key]++] = {
              static_cast<uint16_t>(i), EncodeAlpha(PairAlpha(align, pts[i], pts[j]))};
        }
      }
    }
    if (pass == 0) {
      model.offsets.assign(counts.size(), 0);
      for (size_t k = 1; k < counts.size(); ++k) {
        model.offsets[k] = model.offsets[k - 1] + counts[k];
      }
      model.entries.resize(model.offsets.back());
      std::fill(counts.begin(), counts.end(), 0);  // reused as fill cursors
    }
  }
  return absl::OkStatus();
}

double RotationAngle(const Eigen::Matrix3d& r) {
  return std::acos(std::clamp((r.trace() - 1) / 2, -1.0, 1.0));
}

// Fraction of the sampled model points that, rotated by `s` about the centre, lie on the input
// surface: within `tol` of the tangent plane of an input point at most 2 tol away whose normal
// agrees within 30 degrees. The input, not a voxel sample, is the target (voxel averages blur the
// normals at edges), and the plane distance makes the test independent of the input's density.
//
// Before testing, `s` is refined by a few point-to-plane ICP steps of the rotated sample onto the
// input: candidate axes from a noisy sample are off by a degree or so, which moves points far from
// the axis by more than the tolerance. On return `s` holds the refined rotation.
//
// A refinement that turns `s` by more than kMaxSymmetryRefinement is no symmetry (overlap 0): the
// identity overlaps best of all, and an object slender about an axis (the happy Buddha, r <= 0.2
// of its diameter) overlaps itself within the tolerance under a rotation of 7 degrees about it, so
// a 45-degree candidate slid down to 7 degrees, and its closure made 51 "symmetries" that merged
// every spin of the statue into one pose cluster (docs/results.md).
double SelfOverlap(const PpfModel& model, const OrientedCloud& input, const CloudGrid& input_grid,
                   Eigen::Matrix3d& s, float tol) {
  const Eigen::Matrix3d candidate = s;
  const Eigen::Vector3d c = model.centre;
  Eigen::Matrix3d rot = s;
  Eigen::Vector3d trans = c - s * c;
  const float min_cos = std::cos(static_cast<float>(30 * M_PI / 180));
  const auto& pts = model.points.points;
  int hits = 0;
  for (int it = 0; it <= 8; ++it) {
    const Eigen::Matrix3f rf = rot.cast<float>();
    const Eigen::Vector3f tf = trans.cast<float>();
    Eigen::Matrix<double, 6, 6> ata = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> atb = Eigen::Matrix<double, 6, 1>::Zero();
    hits = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      const Eigen::Vector3f q = rf * pts[i] + tf;
      const Eigen::Vector3f nq = rf * model.points.normals[i];
      int best = -1;
      float best_d2 = 4 * tol * tol;
      input_grid.ForEachWithin(q, 2 * tol, [&](int j, const Eigen::Vector3f&, float d2) {
        if (d2 < best_d2 && input.normals[j].dot(nq) >= min_cos) best_d2 = d2, best = j;
      });
      if (best < 0) continue;
      const Eigen::Vector3d nj = input.normals[best].cast<double>();
      const double residual = (q - input.points[best]).cast<double>().dot(nj);
      if (std::abs(residual) <= tol) ++hits;
      if (it == 8) continue;  // the last pass only counts
      Eigen::Matrix<double, 6, 1> j;
      j << q.cast<double>().cross(nj), nj;
      ata += j * j.transpose();
      atb -= j * residual;
    }
    if (it == 8) break;
    // Too little overlap to refine: not a symmetry, and a fit would wander.
    if (hits * 2 < static_cast<int>(pts.size())) break;
    const Eigen::Matrix<double, 6, 1> x = ata.ldlt().solve(atb);
    if (!x.allFinite()) break;
    const double angle = x.head<3>().norm();
    Eigen::Matrix3d dr = Eigen::Matrix3d::Identity();
    if (angle > 0) dr = Eigen::AngleAxisd(angle, x.head<3>() / angle).toRotationMatrix();
    rot = Eigen::Quaterniond(dr * rot).normalized().toRotationMatrix();
    trans = dr * trans + x.tail<3>();
  }
  s = rot;
  if (pts.empty() || RotationAngle(candidate.transpose() * rot) > kMaxSymmetryRefinement) return 0;
  return static_cast<double>(hits) / static_cast<double>(pts.size());
}

// Finds the model's rotational symmetries (see PpfModel). Candidate axes through the centre: the
// principal axes and the three most frequent normal directions (the face normals of boxy parts,
// which the principal axes miss when two eigenvalues coincide). A rotation is a symmetry when 90 %
// of the sampled model lands on the model within ddist / 2 with agreeing normals. Continuous: four
// incommensurate angles all pass.
void FindSymmetries(PpfModel& model, const OrientedCloud& input) {
  model.symmetries.assign(1, Eigen::Matrix3d::Identity());
  model.continuous_symmetry = false;
  const float tol = static_cast<float>(0.5 * model.options.sampling_distance * model.diameter);
  const CloudGrid input_grid(input.points, 2 * tol);
  constexpr double kAccept = 0.9;

  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3f& p : model.dense.points) {
    const Eigen::Vector3d d = p.cast<double>() - model.centre;
    cov += d * d.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(cov);
  std::vector<Eigen::Vector3d> axes;
  auto add_axis = [&](const Eigen::Vector3d& a) {
    for (const Eigen::Vector3d& b : axes) {
      if (std::abs(a.dot(b)) > std::cos(1 * M_PI / 180)) return;  // near-equal axes: keep both
    }
    axes.push_back(a.normalized());
  };
  for (int k = 2; k >= 0; --k) add_axis(solver.eigenvectors().col(k));
  {
    // Greedy normal clusters (10 degrees, sign-agnostic); a cluster's mean direction is far more
    // precise than any one normal or a principal axis of a noisy sample.
    struct Mode {
      Eigen::Vector3d first, sum;
      int count;
    };
    std::vector<Mode> modes;
    for (const Eigen::Vector3f& nf : model.dense.normals) {
      const Eigen::Vector3d n = nf.cast<double>();
      bool placed = false;
      for (Mode& m : modes) {
        const double c = m.first.dot(n);
        if (std::abs(c) > std::cos(10 * M_PI / 180)) {
          m.sum += c > 0 ? n : Eigen::Vector3d(-n);
          ++m.count;
          placed = true;
          break;
        }
      }
      if (!placed && modes.size() < 200) modes.push_back({n, n, 1});
    }
    std::sort(modes.begin(), modes.end(),
              [](const Mode& a, const Mode& b) { return a.count > b.count; });
    // Only modes that hold a real share of the surface (a face, not noise).
    for (size_t i = 0; i < modes.size() && i < 3; ++i) {
      if (modes[i].count * 20 >= static_cast<int>(model.dense.normals.size())) {
        add_axis(modes[i].sum);
      }
    }
  }
  std::vector<Eigen::Matrix3d> generators;
  for (const Eigen::Vector3d& axis : axes) {
    bool continuous = !model.continuous_symmetry;
    Eigen::Vector3d refined_axis = axis;
    for (double f : {0.137, 0.291, 0.443, 0.719}) {
      if (!continuous) break;
      Eigen::Matrix3d s = Eigen::AngleAxisd(2 * M_PI * f, axis).toRotationMatrix();
      continuous = SelfOverlap(model, input, input_grid, s, tol) >= kAccept;
      const Eigen::AngleAxisd aa(s);
      if (f == 0.291) {
        refined_axis = aa.axis().dot(axis) < 0 ? Eigen::Vector3d(-aa.axis()) :
                                                   aa.axis();
      }
    }
    if (continuous) {
      model.continuous_symmetry = true;
      model.symmetry_axis = refined_axis.normalized();
      continue;
    }
    for (int k = 2; k <= 8; ++k) {
      Eigen::Matrix3d s = Eigen::AngleAxisd(2 * M_PI / k, axis).toRotationMatrix();
      if (SelfOverlap(model, input, input_grid, s, tol) >= kAccept) generators.push_back(s);
    }
  }
  if (model.continuous_symmetry) {
    // Only symmetries mapping the axis onto +-itself are consistent with it.
    std::erase_if(generators, [&](const Eigen::Matrix3d& s) {
      return std::abs((s * model.symmetry_axis).dot(model.symmetry_axis)) < 0.99;
    });
  }
  // Closure under composition, deduplicated at 2 degrees.
  auto known = [&](const Eigen::Matrix3d& r) {
    for (const Eigen::Matrix3d& s : model.symmetries) {
      if (RotationAngle(s.transpose() * r) < 2 * M_PI / 180) return true;
    }
    return false;
  };
  for (const Eigen::Matrix3d& g : generators) {
    if (!known(g)) model.symmetries.push_back(g);
  }
  for (size_t i = 0; i < model.symmetries.size() && model.symmetries.size() < kMaxSymmetries;
       ++i) {
    for (size_t j = 0; j < model.symmetries.size() && model.symmetries.size() < kMaxSymmetries;
         ++j) {
      Eigen::Matrix3d r = model.symmetries[i] * model.symmetries[j];
      const Eigen::Quaterniond q(r);  // re-orthonormalise against drift
      r = q.normalized().toRotationMatrix();
      if (!known(r)) model.symmetries.push_back(r);
    }
  }
}

// --- codec helpers -----------------------------------------------------------------------------

void PutCloud(ByteWriter& w, const OrientedCloud& c) {
  w.Put(static_cast<uint32_t>(c.points.size()));
  for (size_t i = 0; i < c.points.size(); ++i) {
    for (int k = 0; k < 3; ++k) w.Put(c.points[i][k]);
    for (int k = 0; k < 3; ++k) w.Put(c.normals[i][k]);
  }
}

bool GetCloud(ByteReader& r, OrientedCloud* c) {
  uint32_t n = 0;
  if (!r.Get(&n) || r.remaining() / 24 < n) return false;  // check before allocating
  c->points.resize(n);
  c->normals.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) {
      if (!r.Get(&c->points[i][k])) return false;
    }
    for (int k = 0; k < 3; ++k) {
      if (!r.Get(&c->normals[i][k])) return false;
    }
    if (!Finite(c->points[i]) || !Finite(c->normals[i]) ||
        std::abs(c->normals[i].norm() - 1.0f) > 1e-3f) {
      return false;
    }
  }
  return true;
}

void PutVector3d(ByteWriter& w, const Eigen::Vector3d& v) {
  for (int k = 0; k < 3; ++k) w.Put(v[k]);
}

bool GetVector3d(ByteReader& r, Eigen::Vector3d* v) {
  for (int k = 0; k < 3; ++k) {
    if (!r.Get(&(*v)[k])) return false;
  }
  return v->allFinite();
}

}  // namespace

absl::StatusOr<PpfModel> LearnPpfModel(const OrientedCloud& cloud, const PpfOptions& options,
                                       const StopRequested& stop) {
  if (absl::Status s = ValidateOptions(options); !s.ok()) return s;
  if (cloud.points.size() < kMinPoints) {
    return absl::InvalidArgumentError("a shape model needs at least 16 points");
  }
  if (!cloud.normals.empty() && cloud.normals.size() != cloud.points.size()) {
    return absl::InvalidArgumentError("normals count differs from points count");
  }
  for (const Eigen::Vector3f& p : cloud.points) {
    if (!Finite(p)) return absl::InvalidArgumentError("non-finite model point");
  }
  PpfModel model;
  model.options = options;
  model.input_points = static_cast<int64_t>(cloud.points.size());
  OrientedCloud input;
  const double diameter = CloudDiameter(cloud.points);
  if (!(diameter > 1e-6)) return absl::InvalidArgumentError("degenerate (zero-diameter) cloud");
  if (cloud.normals.empty()) {
    model.normals_estimated = true;
    std::vector<bool> valid;
    // A radius of ddist smooths at the scale the model is sampled at anyway.
    const std::vector<Eigen::Vector3f> normals =
        EstimateNormals(cloud.points, static_cast<float>(options.sampling_distance * diameter),
                        NormalOrientation::kAwayFromCentroid, &valid);
    for (size_t i = 0; i < cloud.points.size(); ++i) {
      if (!valid[i]) continue;
      input.points.push_back(cloud.points[i]);
      input.normals.push_back(normals[i]);
    }
  } else {
    for (size_t i = 0; i < cloud.points.size(); ++i) {
      const Eigen::Vector3f& n = cloud.normals[i];
      if (!Finite(n)) return absl::InvalidArgumentError("non-finite model normal");
      const float len = n.norm();
      if (len < 1e-6f) continue;  // e.g. the Mian models' zero normals
      input.points.push_back(cloud.points[i]);
      input.normals.push_back(n / len);
    }
  }
  if (stop && stop()) return absl::CancelledError("model learning cancelled");
  if (input.points.size() < kMinPoints) {
    return absl::InvalidArgumentError("fewer than 16 points with a usable normal");
  }
  model.diameter = CloudDiameter(input.points);
  if (!(model.diameter > 1e-6)) return absl::InvalidArgumentError("degenerate cloud");
  const float voxel = static_cast<float>(options.sampling_distance * model.diameter);
  model.points = SubsampleCloud(input, voxel, kNormalGroupAngle);
  if (model.points.points.size() > kMaxSampledPoints) {
    return absl::InvalidArgumentError(
        "sampled model exceeds 65,535 points: raise sampling_distance");
  }
  if (model.points.points.size() < 4) return absl::InvalidArgumentError("degenerate cloud");
  model.dense = SubsampleCloud(input, voxel / 2, static_cast<float>(M_PI));
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : model.dense.points) centre += p.cast<double>();
  model.centre = centre / static_cast<double>(model.dense.points.size());
  if (stop && stop()) return absl::CancelledError("model learning cancelled");
  if (absl::Status s = BuildTable(model, stop); !s.ok()) return s;
  FindSymmetries(model, input);
  return model;
}

// Layout (little-endian): "PPFM", u32 version = 1, f64 sampling_distance, i32 angle_steps,
// f64 diameter, i64 input_points, u8 normals_estimated, 3 f64 centre, u8 continuous_symmetry,
// 3 f64 symmetry_axis, u32 S + S * 9 f64 row-major symmetries, cloud points, cloud dense,
// u32 K + K u32 offsets, u32 E + E * (u16 point, u16 alpha) entries. A cloud is u32 n + n * 6 f32
// (x y z nx ny nz). Nothing may follow.
std::string EncodePpfModel(const PpfModel& model) {
  ByteWriter w;
  w.PutRaw(std::string_view(kMagic, 4));
  w.Put(kVersion);
  w.Put(model.options.sampling_distance);
  w.Put(static_cast<int32_t>(model.options.angle_steps));
  w.Put(model.diameter);
  w.Put(model.input_points);
  w.Put(static_cast<uint8_t>(model.normals_estimated));
  PutVector3d(w, model.centre);
  w.Put(static_cast<uint8_t>(model.continuous_symmetry));
  PutVector3d(w, model.symmetry_axis);
  w.Put(static_cast<uint32_t>(model.symmetries.size()));
  for (const Eigen::Matrix3d& s : model.symmetries) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) w.Put(s(r, c));
    }
  }
  PutCloud(w, model.points);
  PutCloud(w, model.dense);
  w.Put(static_cast<uint32_t>(model.offsets.size()));
  w.PutRaw(std::string_view(reinterpret_cast<const char*>(model.offsets.data()),
                            model.offsets.size() * sizeof(uint32_t)));
  w.Put(static_cast<uint32_t>(model.entries.size()));
  w.PutRaw(std::string_view(reinterpret_cast<const char*>(model.entries.data()),
                            model.entries.size() * sizeof(PpfEntry)));
  return std::move(w).Finish();
}

absl::StatusOr<PpfModel> DecodePpfModel(std::string_view bytes) {
  const auto bad = [](std::string_view what) {
    return absl::InvalidArgumentError("malformed ppf model: " + std::string(what));
  };
  ByteReader r(bytes);
  if (!r.Expect(std::string_view(kMagic, 4))) return bad("magic");
  uint32_t version = 0;
  if (!r.Get(&version)) return bad("truncated header");
  if (version != kVersion) return bad("unsupported version");
  PpfModel m;
  int32_t angle_steps = 0;
  uint8_t estimated = 0, continuous = 0;
  if (!r.Get(&m.options.sampling_distance) || !r.Get(&angle_steps) || !r.Get(&m.diameter) ||
      !r.Get(&m.input_points) || !r.Get(&estimated) || !GetVector3d(r, &m.centre) ||
      !r.Get(&continuous) || !GetVector3d(r, &m.symmetry_axis)) {
    return bad("header");
  }
  m.options.angle_steps = angle_steps;
  if (!ValidateOptions(m.options).ok()) return bad("options");
  if (!std::isfinite(m.diameter) || m.diameter <= 0 || m.input_points < 0 || estimated > 1 ||
      continuous > 1 || std::abs(m.symmetry_axis.norm() - 1) > 1e-6) {
    return bad("header values");
  }
  m.normals_estimated = estimated != 0;
  m.continuous_symmetry = continuous != 0;
  uint32_t symmetry_count = 0;
  if (!r.Get(&symmetry_count) || symmetry_count < 1 || symmetry_count > kMaxSymmetries) {
    return bad("symmetry count");
  }
  m.symmetries.resize(symmetry_count);
  for (Eigen::Matrix3d& s : m.symmetries) {
    for (int row = 0; row < 3; ++row) {
      for (int c = 0; c < 3; ++c) {
        if (!r.Get(&s(row, c))) return bad("symmetries");
      }
    }
    if (!s.allFinite() || (s.transpose() * s - Eigen::Matrix3d::Identity()).norm() > 1e-6 ||
        s.determinant() < 0) {
      return bad("symmetry is not a rotation");
    }
  }
  if (!m.symmetries[0].isIdentity(1e-9)) return bad("first symmetry is not the identity");
  // FindSymmetries builds groups from rotations of order 2 to 8: none holds a rotation under 45
  // degrees. Models learned before its refinement was bounded (kMaxSymmetryRefinement) may hold a
  // spurious group of small turns about a slender object's axis; it is dropped (no symmetry, what
  // relearning gives such an object) rather than refusing a stored model.
  if (std::any_of(m.symmetries.begin() + 1, m.symmetries.end(), [](const Eigen::Matrix3d& s) {
        return RotationAngle(s) < kMinSymmetryAngle;
      })) {
    m.symmetries.resize(1);
  }
  if (!GetCloud(r, &m.points) || m.points.points.empty() ||
      m.points.points.size() > kMaxSampledPoints) {
    return bad("sampled points");
  }
  if (!GetCloud(r, &m.dense) || m.dense.points.empty()) return bad("dense points");
  const PpfQuantizer quant(m.options.sampling_distance, m.options.angle_steps, m.diameter);
  uint32_t offset_count = 0;
  if (!r.Get(&offset_count) || offset_count != static_cast<uint32_t>(quant.KeyCount()) + 1 ||
      r.remaining() / sizeof(uint32_t) < offset_count) {
    return bad("offsets");
  }
  m.offsets.resize(offset_count);
  // Bulk copies: per-value reads cost more than the rest of decoding for large tables. Expect() on
  // the reader's own next bytes is how ByteReader skips.
  const auto take = [&](void* out, size_t size) {
    const std::string_view chunk = bytes.substr(bytes.size() - r.remaining(), size);
    std::memcpy(out, chunk.data(), size);
    r.Expect(chunk);
  };
  take(m.offsets.data(), offset_count * sizeof(uint32_t));
  uint32_t entry_count = 0;
  if (!r.Get(&entry_count) || r.remaining() / 4 < entry_count || m.offsets[0] != 0 ||
      m.offsets.back() != entry_count) {
    return bad("entries");
  }
  for (size_t k = 1; k < m.offsets.size(); ++k) {
    if (m.offsets[k] < m.offsets[k - 1]) return bad("offsets not monotonic");
  }
  m.entries.resize(entry_count);
  const uint16_t n = static_cast<uint16_t>(m.points.points.size());
  static_assert(sizeof(PpfEntry) == 4);
  take(m.entries.data(), entry_count * sizeof(PpfEntry));
  for (const PpfEntry& e : m.entries) {
    if (e.point >= n) return bad("entry point index");
  }
  if (r.remaining() != 0) return bad("trailing bytes");
  return m;
}

size_t PpfModelMemoryBytes(const PpfModel& model) {
  const auto cloud_bytes = [](const OrientedCloud& c) {
    return (c.points.capacity() + c.normals.capacity()) * sizeof(Eigen::Vector3f);
  };
  return sizeof(PpfModel) + cloud_bytes(model.points) + cloud_bytes(model.dense) +
         model.symmetries.capacity() * sizeof(Eigen::Matrix3d) +
         model.offsets.capacity() * sizeof(uint32_t) + model.entries.capacity() * sizeof(PpfEntry);
}

}  // namespace vision

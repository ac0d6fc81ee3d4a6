#include "vision/shape/ppf_matcher.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <thread>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "absl/status/status.h"
#include "vision/shape/cloud_ops.h"
#include "vision/shape/ppf_features.h"

namespace vision {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

absl::Status Cancelled() { return absl::CancelledError("shape recognition cancelled"); }

bool Stopped(const StopRequested& stop) { return stop && stop(); }

// A pose candidate from one accumulator peak, or a cluster of them.
struct Candidate {
  Eigen::Matrix3f rotation;
  Eigen::Vector3f translation;
  float votes = 0;
  int order = 0;  // reference point * peaks + rank: a thread-independent tie break
};

struct Hypothesis {
  RigidPose pose;
  double votes = 0;
  double rough_fit = 0;  // SupportedFacingFraction of the unrefined pose (prescored clusters only)
  double score = 0, free_space_violation = 0, outline_continuation = 0, close_occlusion = 0;
  int visible = 0, supported = 0;
  std::vector<int> support;  // fine-scene indices that support it, sorted
};

// Runs fn(worker, item) for items [0, n) over `threads` workers. Only the calling thread (worker 0)
// polls `stop`, before each of its items, because a caller's callable need not be thread-safe; the
// others see the shared flag.
template <typename Fn>
absl::Status ParallelFor(int n, int threads, const StopRequested& stop, Fn&& fn) {
  if (threads <= 1) {
    for (int i = 0; i < n; ++i) {
      if (Stopped(stop)) return Cancelled();
      fn(0, i);
    }
    return absl::OkStatus();
  }
  std::atomic<int> next{0};
  std::atomic<bool> cancelled{false};
  auto work = [&](int worker) {
    while (!cancelled.load(std::memory_order_relaxed)) {
      if (worker == 0 && Stopped(stop)) {
        cancelled = true;
        break;
      }
      const int i = next.fetch_add(1);
      if (i >= n) break;
      fn(worker, i);
    }
  };
  std::vector<std::thread> pool;
  for (int w = 1; w < threads; ++w) pool.emplace_back(work, w);
  work(0);
  for (std::thread& t : pool) t.join();
  return cancelled ? Cancelled() : absl::OkStatus();
}

// Rotation distance (radians) between two poses of `model`, minimised over its symmetries: for a
// continuous symmetry only the axis directions are compared.
double SymmetricAngle(const PpfModel& model, const Eigen::Matrix3d& a, const Eigen::Matrix3d& b,
                      int* best_symmetry = nullptr) {
  double best = std::numeric_limits<double>::max();
  for (size_t k = 0; k < model.symmetries.size(); ++k) {
    const Eigen::Matrix3d as = a * model.symmetries[k];
    double angle;
    if (model.continuous_symmetry) {
      const double c = (as * model.symmetry_axis).dot(b * model.symmetry_axis);
      angle = std::acos(std::clamp(c, -1.0, 1.0));
    } else {
      angle = std::acos(std::clamp(((as.transpose() * b).trace() - 1) / 2, -1.0, 1.0));
    }
    if (angle < best) {
      best = angle;
      if (best_symmetry != nullptr) *best_symmetry = static_cast<int>(k);
    }
  }
  return best;
}

Eigen::Vector3d PosedCentre(const PpfModel& model, const RigidPose& pose) {
  return pose.rotation * model.centre + pose.translation;
}

// --- voting ------------------------------------------------------------------------------------

struct VoteContext {
  const PpfModel* model;
  const OrientedCloud* scene;  // the coarse scene
  const CloudGrid* grid;       // over scene->points, cell = diameter
  PpfQuantizer quant;
  std::vector<Eigen::Matrix3f> model_align;  // AlignToX of every model normal
  int angle_steps;
  bool spread;
  bool vote_once;
  int peaks;
};

struct VoteScratch {
  std::vector<uint32_t> accumulator;  // model point * angle_steps + alpha bin
  std::vector<uint64_t> voted;        // per key: bit b = alpha_scene bin b already voted
  std::vector<int> touched;           // keys whose `voted` word is non-zero
  std::vector<Candidate> out;
};

void VoteReference(const VoteContext& ctx, int ref_index, int ref, VoteScratch& s) {
  const PpfModel& model = *ctx.model;
  const auto& pts = ctx.scene->points;
  const auto& nrm = ctx.scene->normals;
  const int na = ctx.angle_steps;
  const PpfQuantizer& q = ctx.quant;
  const Eigen::Vector3f pr = pts[ref], nr = nrm[ref];
  const Eigen::Matrix3f align = AlignToX(nr);
  const float radius = static_cast<float>(model.diameter);
  ctx.grid->ForEachWithin(pr, radius, [&](int t, const Eigen::Vector3f& pt, float) {
    if (t == ref) return;
    float f[4];
    if (!q.Features(pr, nr, pt, nrm[t], f)) return;
    const uint16_t alpha_code = EncodeAlpha(PairAlpha(align, pr, pt));
    const uint64_t alpha_bit = uint64_t{1} << ((static_cast<uint32_t>(alpha_code) * na) >> 16);
    int lo[4], hi[4];
    const int bins[4] = {q.dist_bins, q.angle_bins, q.angle_bins, q.angle_bins};
    for (int k = 0; k < 4; ++k) {
      const int b = q.Bin(f[k], bins[k]);
      lo[k] = hi[k] = b;
      if (ctx.spread) {
        // The neighbour on the side the value is nearest to: noise moves it there first.
        const int nb = (f[k] - b < 0.5f) ? b - 1 : b + 1;
        if (nb >= 0 && nb < bins[k]) (nb < b ? lo[k] : hi[k]) = nb;
      }
    }
    for (int d = lo[0]; d <= hi[0]; ++d) {
      for (int a1 = lo[1]; a1 <= hi[1]; ++a1) {
        for (int a2 = lo[2]; a2 <= hi[2]; ++a2) {
          for (int a3 = lo[3]; a3 <= hi[3]; ++a3) {
            const int key = q.Key(d, a1, a2, a3);
            if (ctx.vote_once) {
              uint64_t& word = s.voted[key];
              if (word & alpha_bit) continue;
              if (word == 0) s.touched.push_back(key);
              word |= alpha_bit;
            }
            const uint32_t begin = model.offsets[key], end = model.offsets[key + 1];
            for (uint32_t e = begin; e < end; ++e) {
              const PpfEntry entry = model.entries[e];
              // alpha = alpha_scene - alpha_model, wrapped to [0, 2pi) by 16-bit arithmetic.
              const uint32_t diff = static_cast<uint16_t>(alpha_code - entry.alpha);
              ++s.accumulator[entry.point * na + ((diff * na) >> 16)];
            }
          }
        }
      }
    }
  });
  for (int key : s.touched) s.voted[key] = 0;
  s.touched.clear();

  // The best `peaks` cells (Drost takes one; more keep a second pose of a symmetric or
  // ambiguous reference point alive until verification).
  constexpr int kMaxPeaks = 8;
  uint32_t best_votes[kMaxPeaks] = {};
  int best_cell[kMaxPeaks];
  const int peaks = std::min(ctx.peaks, kMaxPeaks);
  for (size_t c = 0; c < s.accumulator.size(); ++c) {
    const uint32_t v = s.accumulator[c];
    if (v <= best_votes[peaks - 1]) continue;
    int k = peaks - 1;
    while (k > 0 && best_votes[k - 1] < v) {
      best_votes[k] = best_votes[k - 1];
      best_cell[k] = best_cell[k - 1];
      --k;
    }
    best_votes[k] = v;
    best_cell[k] = static_cast<int>(c);
  }
  std::fill(s.accumulator.begin(), s.accumulator.end(), 0);
  const Eigen::Matrix3f align_t = align.transpose();
  for (int k = 0; k < peaks; ++k) {
    // Too few votes to be more than coincidence, and far below this point's best.
    if (best_votes[k] < 3 || best_votes[k] * 2 < best_votes[0]) break;
    const int point = best_cell[k] / na, bin = best_cell[k] % na;
    const float theta = (bin + 0.5f) * static_cast<float>(2 * M_PI) / na;
    const Eigen::Matrix3f rotation =
        align_t * Eigen::AngleAxisf(theta, Eigen::Vector3f::UnitX()).toRotationMatrix() *
        ctx.model_align[point];
    const Eigen::Vector3f translation = pr - rotation * model.points.points[point];
    s.out.push_back({rotation, translation, static_cast<float>(best_votes[k]),
                     ref_index * kMaxPeaks + k});
  }
}

// Greedy clustering in descending votes (Drost): a candidate joins the first cluster whose
// representative is within the centre distance and the symmetry-aware rotation angle. A cluster's
// pose averages its members, each first mapped by its best symmetry onto the representative.
std::vector<Hypothesis> ClusterPoses(const PpfModel& model, std::vector<Candidate>& cands,
                                     const PpfMatchOptions& o, const StopRequested& stop,
                                     absl::Status* status) {
  std::sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) {
    return a.votes != b.votes ? a.votes > b.votes : a.order < b.order;
  });
  struct Cluster {
    RigidPose rep;
    Eigen::Vector3d rep_centre;
    Eigen::Vector4d quat_sum = Eigen::Vector4d::Zero();
    Eigen::Vector3d centre_sum = Eigen::Vector3d::Zero();
    double votes = 0;
  };
  std::vector<Cluster> clusters;
  const double max_dist = o.cluster_distance * model.diameter;
  const double max_angle = o.cluster_angle_deg * M_PI / 180;
  for (size_t i = 0; i < cands.size(); ++i) {
    if ((i & 63) == 0 && Stopped(stop)) {
      *status = Cancelled();
      return {};
    }
    RigidPose pose;
    pose.rotation = cands[i].rotation.cast<double>();
    pose.translation = cands[i].translation.cast<double>();
    const Eigen::Vector3d centre = PosedCentre(model, pose);
    Cluster* target = nullptr;
    int symmetry = 0;
    for (Cluster& c : clusters) {
      if ((c.rep_centre - centre).norm() > max_dist) continue;
      if (SymmetricAngle(model, pose.rotation, c.rep.rotation, &symmetry) > max_angle) continue;
      target = &c;
      break;
    }
    if (target == nullptr) {
      clusters.push_back({pose, centre});
      target = &clusters.back();
      symmetry = 0;
    }
    const Eigen::Matrix3d aligned = pose.rotation * model.symmetries[symmetry];
    Eigen::Vector4d q = Eigen::Quaterniond(aligned).coeffs();
    if (q.dot(Eigen::Quaterniond(target->rep.rotation).coeffs()) < 0) q = -q;
    target->quat_sum += cands[i].votes * q;
    target->centre_sum += cands[i].votes * centre;
    target->votes += cands[i].votes;
  }
  std::vector<Hypothesis> out;
  out.reserve(clusters.size());
  for (const Cluster& c : clusters) {
    Hypothesis h;
    h.votes = c.votes;
    // A continuous symmetry leaves the spin about the axis undetermined: averaging it is noise.
    h.pose.rotation = model.continuous_symmetry
                          ? c.rep.rotation
                          : Eigen::Quaterniond(Eigen::Vector4d(c.quat_sum.normalized()))
                                .toRotationMatrix();
    h.pose.translation = c.centre_sum / c.votes - h.pose.rotation * model.centre;
    out.push_back(std::move(h));
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const Hypothesis& a, const Hypothesis& b) { return a.votes > b.votes; });
  return out;
}

// --- refinement --------------------------------------------------------------------------------

// Point-to-plane ICP (linearised, Gauss-Newton) of the model points that face the sensor onto the
// scene, with a fixed correspondence radius and normal agreement of 60 degrees.
void Icp(const OrientedCloud& model_pts, const OrientedCloud& scene, const CloudGrid& grid,
         float radius, int iterations, RigidPose& pose) {
  const float min_cos = 0.5f;
  for (int it = 0; it < iterations; ++it) {
    const Eigen::Matrix3f r = pose.rotation.cast<float>();
    const Eigen::Vector3f t = pose.translation.cast<float>();
    Eigen::Matrix<double, 6, 6> ata = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> atb = Eigen::Matrix<double, 6, 1>::Zero();
    int count = 0;
    for (size_t i = 0; i < model_pts.points.size(); ++i) {
      const Eigen::Vector3f p = r * model_pts.points[i] + t;
      const Eigen::Vector3f n = r * model_pts.normals[i];
      if (n.dot(p) >= 0) continue;  // faces away from the sensor: the scene cannot hold it
      int best = -1;
      float best_d2 = radius * radius;
      grid.ForEachWithin(p, radius, [&](int j, const Eigen::Vector3f&, float d2) {
        if (d2 < best_d2 && scene.normals[j].dot(n) >= min_cos) {
          best_d2 = d2;
          best = j;
        }
      });
      if (best < 0) continue;
      const Eigen::Vector3d ns = scene.normals[best].cast<double>();
      const Eigen::Vector3d pd = p.cast<double>();
      const double residual = (pd - scene.points[best].cast<double>()).dot(ns);
      Eigen::Matrix<double, 6, 1> j;
      j << pd.cross(ns), ns;
      ata += j * j.transpose();
      atb -= j * residual;
      ++count;
    }
    if (count < 6) return;
    const Eigen::Matrix<double, 6, 1> x = ata.ldlt().solve(atb);
    if (!x.allFinite()) return;
    const Eigen::Vector3d w = x.head<3>();
    const double angle = w.norm();
    const Eigen::Matrix3d dr =
        angle > 0 ? Eigen::AngleAxisd(angle, w / angle).toRotationMatrix()
                  : Eigen::Matrix3d::Identity();
    pose.rotation = dr * pose.rotation;
    pose.translation = dr * pose.translation + x.tail<3>();
    // Re-orthonormalise: many small updates drift.
    pose.rotation = Eigen::Quaterniond(pose.rotation).normalized().toRotationMatrix();
    if (angle < 1e-5 && x.tail<3>().norm() < 1e-6) return;
  }
}

// Fraction of the model points facing the sensor at `pose` that have a scene point within
// `radius` whose normal agrees within 60 degrees: how well an unrefined pose fits, without
// visibility (PpfMatchOptions::prescored_clusters).
double SupportedFacingFraction(const OrientedCloud& model_pts, const OrientedCloud& scene,
                               const CloudGrid& grid, float radius, const RigidPose& pose) {
  const Eigen::Matrix3f r = pose.rotation.cast<float>();
  const Eigen::Vector3f t = pose.translation.cast<float>();
  int facing = 0, supported = 0;
  for (size_t i = 0; i < model_pts.points.size(); ++i) {
    const Eigen::Vector3f p = r * model_pts.points[i] + t;
    const Eigen::Vector3f n = r * model_pts.normals[i];
    if (n.dot(p) >= 0) continue;
    ++facing;
    if (grid.AnyWithin(p, radius, [&](int j, const Eigen::Vector3f&, float) {
          return scene.normals[j].dot(n) >= 0.5f;
        })) {
      ++supported;
    }
  }
  return facing > 0 ? static_cast<double>(supported) / facing : 0;
}

// --- verification ------------------------------------------------------------------------------

// Minimum range per angular cell (u = x/z, v = y/z) over a bounded window; empty cells are +inf.
class RangeImage {
 public:
  RangeImage(const std::vector<Eigen::Vector3f>& points, float cell) : cell_(cell) {
    float u0 = std::numeric_limits<float>::max(), v0 = u0, u1 = -u0, v1 = -u0;
    for (const Eigen::Vector3f& p : points) {
      if (p.z() <= 0) continue;
      u0 = std::min(u0, p.x() / p.z()), u1 = std::max(u1, p.x() / p.z());
      v0 = std::min(v0, p.y() / p.z()), v1 = std::max(v1, p.y() / p.z());
    }
    if (u0 > u1) return;
    // Bounded memory whatever the field of view: coarser cells beyond 2048 a side.
    cell_ = std::max({cell_, (u1 - u0) / 2048, (v1 - v0) / 2048});
    u0_ = u0, v0_ = v0;
    width_ = static_cast<int>((u1 - u0) / cell_) + 1;
    height_ = static_cast<int>((v1 - v0) / cell_) + 1;
    range_.assign(static_cast<size_t>(width_) * height_, std::numeric_limits<float>::infinity());
    for (const Eigen::Vector3f& p : points) {
      const int c = Cell(p);
      if (c >= 0) range_[c] = std::min(range_[c], p.norm());
    }
  }
  // The cell of p, or -1 outside the window or behind the sensor.
  int Cell(const Eigen::Vector3f& p) const {
    int x, y;
    if (!CellXY(p, &x, &y) || x < 0 || y < 0 || x >= width_ || y >= height_) return -1;
    return y * width_ + x;
  }
  float Range(int c) const { return c < 0 ? std::numeric_limits<float>::infinity() : range_[c]; }
  // The cell column and row of p, which may lie outside the window; false behind the sensor or
  // when the window is empty.
  bool CellXY(const Eigen::Vector3f& p, int* x, int* y) const {
    if (p.z() <= 0 || width_ == 0) return false;
    const float u = std::floor((p.x() / p.z() - u0_) / cell_);
    const float v = std::floor((p.y() / p.z() - v0_) / cell_);
    // A point grazing the sensor's plane maps beyond any int: no cell.
    constexpr float kFar = 1e6f;
    if (!(std::abs(u) < kFar && std::abs(v) < kFar)) return false;
    *x = static_cast<int>(u);
    *y = static_cast<int>(v);
    return true;
  }
  float RangeAt(int x, int y) const {
    if (x < 0 || y < 0 || x >= width_ || y >= height_) return std::numeric_limits<float>::infinity();
    return range_[static_cast<size_t>(y) * width_ + x];
  }

 private:
  float cell_;
  float u0_ = 0, v0_ = 0;
  int width_ = 0, height_ = 0;
  std::vector<float> range_;
};

struct VerifyContext {
  const PpfModel* model;
  const OrientedCloud* scene;  // fine scene
  const CloudGrid* grid;       // over it, cell = inlier distance
  const RangeImage* scene_range;
  const RangeImage* object_range;  // of the fine scene: the measured surface without background
  float angular_cell;
  float inlier, min_cos, free_space, self_tolerance, continuation, close_occlusion;
};

// The fraction of the outline of the posed model, seen from the sensor, across which the measured
// surface (background planes left out) carries on at the model's depth: of the cells one or two
// beyond the silhouette, those whose scene range is within `ctx.continuation` of the nearest
// silhouette range around them. The silhouette is the cells of the posed model and of the scene
// points `near` it (a scan denser than the model's sample leaves cells among and beside the
// model's points that the object's own surface fills). A real object's outline is a depth edge:
// past it the sensor sees farther surfaces, a removed table, or nearer occluders. A model fitted
// onto part of a larger surface (a cylinder on a prism's face) has that surface carry on around it.
double OutlineContinuation(const VerifyContext& ctx, const std::vector<Eigen::Vector3f>& posed,
                           const std::vector<int>& near) {
  constexpr int kRing = 2;
  std::vector<Eigen::Vector3f> silhouette = posed;
  for (int j : near) silhouette.push_back(ctx.scene->points[j]);
  int x0 = std::numeric_limits<int>::max(), y0 = x0, x1 = std::numeric_limits<int>::min(), y1 = x1;
  std::vector<std::array<int, 2>> cells(silhouette.size(), {0, 0});
  std::vector<char> valid(silhouette.size(), 0);
  for (size_t i = 0; i < silhouette.size(); ++i) {
    if (!ctx.object_range->CellXY(silhouette[i], &cells[i][0], &cells[i][1])) continue;
    valid[i] = 1;
    x0 = std::min(x0, cells[i][0]), x1 = std::max(x1, cells[i][0]);
    y0 = std::min(y0, cells[i][1]), y1 = std::max(y1, cells[i][1]);
  }
  if (x0 > x1) return 0;
  // The silhouette's cells in a window with a margin of kRing, each with its nearest range. A
  // window beyond 1024 cells a side is a model seen from nearer than any real sensor: no test.
  const int w = x1 - x0 + 1 + 2 * kRing, h = y1 - y0 + 1 + 2 * kRing;
  if (w > 1024 || h > 1024) return 0;
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> model_range(static_cast<size_t>(w) * h, inf);
  for (size_t i = 0; i < silhouette.size(); ++i) {
    if (!valid[i]) continue;
    float& r = model_range[(cells[i][1] - y0 + kRing) * w + (cells[i][0] - x0 + kRing)];
    r = std::min(r, silhouette[i].norm());
  }
  // Cells enclosed by the silhouette are holes in it, not outside it: only the cells the window's
  // border reaches without crossing the silhouette are outside.
  std::vector<char> outside(model_range.size(), 0);
  std::vector<int> stack;
  for (int x = 0; x < w; ++x) stack.push_back(x), stack.push_back((h - 1) * w + x);
  for (int y = 0; y < h; ++y) stack.push_back(y * w), stack.push_back(y * w + w - 1);
  while (!stack.empty()) {
    const int c = stack.back();
    stack.pop_back();
    if (outside[c] || std::isfinite(model_range[c])) continue;
    outside[c] = 1;
    const int x = c % w, y = c / w;
    if (x > 0) stack.push_back(c - 1);
    if (x + 1 < w) stack.push_back(c + 1);
    if (y > 0) stack.push_back(c - w);
    if (y + 1 < h) stack.push_back(c + w);
  }
  int ring = 0, continued = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (!outside[y * w + x]) continue;
      float nearest = inf;
      for (int yy = std::max(0, y - kRing); yy <= std::min(h - 1, y + kRing); ++yy) {
        for (int xx = std::max(0, x - kRing); xx <= std::min(w - 1, x + kRing); ++xx) {
          nearest = std::min(nearest, model_range[yy * w + xx]);
        }
      }
      if (!std::isfinite(nearest)) continue;  // not beside the silhouette
      ++ring;
      const float scene = ctx.object_range->RangeAt(x + x0 - kRing, y + y0 - kRing);
      if (std::abs(scene - nearest) <= ctx.continuation) ++continued;
    }
  }
  return ring > 0 ? static_cast<double>(continued) / ring : 0;
}

void Verify(const VerifyContext& ctx, Hypothesis& h) {
  const PpfModel& model = *ctx.model;
  const Eigen::Matrix3f r = h.pose.rotation.cast<float>();
  const Eigen::Vector3f t = h.pose.translation.cast<float>();
  const size_t n = model.dense.points.size();
  std::vector<Eigen::Vector3f> posed(n);
  std::vector<char> facing(n);
  // Grazing points are unreliable in both the model and the scan (cos 80 degrees).
  constexpr float kMinFacing = 0.17f;
  for (size_t i = 0; i < n; ++i) {
    posed[i] = r * model.dense.points[i] + t;
    const Eigen::Vector3f nn = r * model.dense.normals[i];
    facing[i] = posed[i].z() > 0 && -nn.dot(posed[i]) > kMinFacing * posed[i].norm();
  }
  // Self-occlusion: z-buffer the facing posed points in the same angular cells.
  std::vector<Eigen::Vector3f> front;
  for (size_t i = 0; i < n; ++i) {
    if (facing[i]) front.push_back(posed[i]);
  }
  const RangeImage self(front, ctx.angular_cell);
  h.visible = h.supported = 0;
  h.support.clear();
  std::vector<int> near;  // scene points within the inlier distance of a visible or edge-on point
  int violations = 0, closely_hidden = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!facing[i]) {
      // A face seen edge-on is part of the outline: the scan's points on it are the object's.
      const Eigen::Vector3f nn = r * model.dense.normals[i];
      if (posed[i].z() > 0 && std::abs(nn.dot(posed[i])) <= kMinFacing * posed[i].norm()) {
        ctx.grid->ForEachWithin(posed[i], ctx.inlier,
                                [&](int j, const Eigen::Vector3f&, float) { near.push_back(j); });
      }
      continue;
    }
    const Eigen::Vector3f& p = posed[i];
    const float range = p.norm();
    if (range > self.Range(self.Cell(p)) + ctx.self_tolerance) continue;  // hidden by itself
    ++h.visible;
    const Eigen::Vector3f nn = r * model.dense.normals[i];
    int hit = -1;
    float best = ctx.inlier * ctx.inlier;
    ctx.grid->ForEachWithin(p, ctx.inlier, [&](int j, const Eigen::Vector3f&, float d2) {
      near.push_back(j);
      if (d2 <= best && ctx.scene->normals[j].dot(nn) >= ctx.min_cos) best = d2, hit = j;
    });
    if (hit >= 0) {
      ++h.supported;
      h.support.push_back(hit);
      continue;
    }
    // The sensor saw a surface behind where this point should be, in its cell and in each cell
    // around it: free space it would occupy. One cell alone is no evidence: a scan sparser than
    // the cells on a steep face, or the object's own outline, leaves cells in which only the
    // background was measured (a lone cuboid's true pose: 8 % of its visible points so).
    int x = 0, y = 0;
    if (ctx.scene_range->CellXY(p, &x, &y)) {
      float nearest = std::numeric_limits<float>::infinity();
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          nearest = std::min(nearest, ctx.scene_range->RangeAt(x + dx, y + dy));
        }
      }
      if (std::isfinite(nearest) && nearest > range + ctx.free_space) ++violations;
      // Hidden, by a surface just in front (PpfMatchOptions::close_occlusion_distance).
      const float front = ctx.scene_range->RangeAt(x, y);
      if (front < range - ctx.inlier && front > range - ctx.close_occlusion) ++closely_hidden;
    }
  }
  std::sort(h.support.begin(), h.support.end());
  h.support.erase(std::unique(h.support.begin(), h.support.end()), h.support.end());
  h.score = h.visible > 0 ? static_cast<double>(h.supported) / h.visible : 0;
  h.free_space_violation = h.visible > 0 ? static_cast<double>(violations) / h.visible : 0;
  h.close_occlusion = h.visible > 0 ? static_cast<double>(closely_hidden) / h.visible : 0;
  std::sort(near.begin(), near.end());
  near.erase(std::unique(near.begin(), near.end()), near.end());
  h.outline_continuation = OutlineContinuation(ctx, posed, near);
}

size_t Overlap(const std::vector<int>& a, const std::vector<int>& b) {
  size_t i = 0, j = 0, common = 0;
  while (i < a.size() && j < b.size()) {
    if (a[i] < b[j]) {
      ++i;
    } else if (b[j] < a[i]) {
      ++j;
    } else {
      ++common, ++i, ++j;
    }
  }
  return common;
}

absl::Status ValidateMatchOptions(const PpfMatchOptions& o) {
  const bool ok = o.scene_sampling_distance >= 0.01 && o.scene_sampling_distance <= 0.5 &&
                  o.reference_stride >= 1 && o.peaks_per_reference >= 1 &&
                  o.peaks_per_reference <= 8 && o.cluster_distance > 0 &&
                  o.cluster_angle_deg > 0 && o.hypotheses >= 1 &&
                  o.prescored_clusters >= 0 && o.prescored_clusters <= 4096 &&
                  o.refine_sampling_distance >= 0.005 && o.refine_sampling_distance <= 0.5 &&
                  o.icp_iterations >= 0 && o.inlier_distance > 0 && o.inlier_distance <= 0.5 &&
                  o.inlier_angle_deg > 0 && o.inlier_angle_deg <= 180 &&
                  o.free_space_distance > 0 && o.continuation_distance > 0 &&
                  o.continuation_distance <= 0.5 && o.continuation_penalty >= 0 &&
                  std::isfinite(o.continuation_penalty) && o.free_space_penalty >= 0 &&
                  std::isfinite(o.free_space_penalty) && o.close_occlusion_distance > 0 &&
                  o.close_occlusion_distance <= 0.5 && o.close_occlusion_penalty >= 0 &&
                  std::isfinite(o.close_occlusion_penalty) && o.max_instances >= 1 &&
                  o.threads >= 0 &&
                  o.background_plane_extent > 0 && o.background_plane_fraction > 0 &&
                  o.background_plane_fraction <= 1 && o.background_plane_distance > 0 &&
                  std::isfinite(o.decision_threshold) && std::isfinite(o.max_free_space_violation);
  return ok ? absl::OkStatus() : absl::InvalidArgumentError("match options out of range");
}

// `scene` without its background planes (see PpfMatchOptions::remove_background_planes): up to
// four times, the plane through three sample points with the most points within the distance and
// 45 degrees of its normal (200 deterministic draws), refitted to those points, goes when it is
// large and wide enough. Three points, not a point and its normal: one noisy normal tilts a
// 40 cm table by more than the distance at its edges. CANCELLED if `stop` asks.
absl::StatusOr<OrientedCloud> WithoutBackgroundPlanes(const OrientedCloud& scene, double diameter,
                                                      const PpfMatchOptions& options,
                                                      const StopRequested& stop) {
  constexpr int kMaxPlanes = 4;
  constexpr int kDraws = 200;
  const float cos_angle = std::cos(static_cast<float>(45 * M_PI / 180));
  const float distance = static_cast<float>(options.background_plane_distance * diameter);
  const size_t n = scene.points.size();
  std::vector<bool> removed(n, false);
  std::mt19937 rng(12345);
  const auto inliers_of = [&](const Eigen::Vector3f& normal, float offset,
                              std::vector<int>* out) {
    int count = 0;
    for (size_t i = 0; i < n; ++i) {
      if (removed[i] || std::abs(normal.dot(scene.points[i]) - offset) > distance ||
          std::abs(normal.dot(scene.normals[i])) < cos_angle) {
        continue;
      }
      ++count;
      if (out != nullptr) out->push_back(static_cast<int>(i));
    }
    return count;
  };
  for (int plane = 0; plane < kMaxPlanes; ++plane) {
    std::vector<int> candidates;
    for (size_t i = 0; i < n; ++i) {
      if (!removed[i]) candidates.push_back(static_cast<int>(i));
    }
    if (candidates.size() < 3) break;
    int best_count = 0;
    Eigen::Vector3f best_normal = Eigen::Vector3f::UnitZ();
    float best_offset = 0;
    std::uniform_int_distribution<size_t> pick(0, candidates.size() - 1);
    for (int draw = 0; draw < kDraws; ++draw) {
      if (Stopped(stop)) return Cancelled();
      const Eigen::Vector3f& a = scene.points[candidates[pick(rng)]];
      const Eigen::Vector3f& b = scene.points[candidates[pick(rng)]];
      const Eigen::Vector3f& c = scene.points[candidates[pick(rng)]];
      Eigen::Vector3f normal = (b - a).cross(c - a);
      if (!(normal.norm() > 1e-12f)) continue;
      normal.normalize();
      const float offset = normal.dot(a);
      const int count = inliers_of(normal, offset, nullptr);
      if (count > best_count) {
        best_count = count;
        best_normal = normal;
        best_offset = offset;
      }
    }
    if (static_cast<double>(best_count) < options.background_plane_fraction * n) break;
    std::vector<int> inliers;
    inliers_of(best_normal, best_offset, &inliers);
    // Least-squares refit (the draw's normal is one noisy point's), then the final inliers.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int i : inliers) mean += scene.points[i].cast<double>();
    mean /= static_cast<double>(inliers.size());
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (int i : inliers) {
      const Eigen::Vector3d d = scene.points[i].cast<double>() - mean;
      scatter += d * d.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
    Eigen::Vector3f normal = eig.eigenvectors().col(0).cast<float>();
    if (normal.dot(best_normal) < 0) normal = -normal;
    inliers.clear();
    inliers_of(normal, normal.dot(mean.cast<float>()), &inliers);
    // Wide: its narrower in-plane extent, from the spread (a uniform strip W wide: W^2 / 12).
    const double width = std::sqrt(12 * eig.eigenvalues()(1) / static_cast<double>(best_count));
    if (width < options.background_plane_extent * diameter) break;
    for (int i : inliers) removed[i] = true;
  }
  OrientedCloud out;
  for (size_t i = 0; i < n; ++i) {
    if (removed[i]) continue;
    out.points.push_back(scene.points[i]);
    out.normals.push_back(scene.normals[i]);
  }
  return out;
}

// RecognizeShape for a scene whose sensor looks along +z.
absl::StatusOr<ShapeRecognition> RecognizeInViewFrame(const PpfModel& model,
                                                      const OrientedCloud& scene,
                                                      const PpfMatchOptions& options,
                                                      const StopRequested& stop) {
  if (scene.points.empty()) return absl::InvalidArgumentError("empty scene");
  if (!scene.normals.empty() && scene.normals.size() != scene.points.size()) {
    return absl::InvalidArgumentError("scene normals count differs from points count");
  }
  const PpfQuantizer quant(model.options.sampling_distance, model.options.angle_steps,
                           model.diameter);
  if (model.points.points.empty() || model.dense.points.empty() || !(model.diameter > 0) ||
      model.offsets.size() != static_cast<size_t>(quant.KeyCount()) + 1 ||
      model.symmetries.empty()) {
    return absl::InvalidArgumentError("empty or inconsistent shape model");
  }
  const Clock::time_point start = Clock::now();
  ShapeRecognition result;
  const double diameter = model.diameter;

  // --- prepare: oriented scene, fine (ICP, verification) and coarse (voting) samples.
  OrientedCloud oriented;
  for (const Eigen::Vector3f& p : scene.points) {
    if (!p.allFinite()) return absl::InvalidArgumentError("non-finite scene point");
  }
  const float fine_voxel = static_cast<float>(options.refine_sampling_distance * diameter);
  const float group_angle = static_cast<float>(30 * M_PI / 180);
  if (scene.normals.empty()) {
    // Normals from a half-voxel plain sample: estimating on every raw point costs more than
    // matching and the fine sample averages them anyway.
    const OrientedCloud plain = SubsampleCloud({scene.points, {}}, fine_voxel / 2, M_PI);
    std::vector<bool> valid;
    const auto normals = EstimateNormals(plain.points, 1.5f * fine_voxel,
                                         NormalOrientation::kTowardOrigin, &valid);
    for (size_t i = 0; i < plain.points.size(); ++i) {
      if (!valid[i]) continue;
      oriented.points.push_back(plain.points[i]);
      oriented.normals.push_back(normals[i]);
    }
  } else {
    oriented.points.reserve(scene.points.size());
    oriented.normals.reserve(scene.points.size());
    for (size_t i = 0; i < scene.points.size(); ++i) {
      const Eigen::Vector3f& n = scene.normals[i];
      if (!n.allFinite()) return absl::InvalidArgumentError("non-finite scene normal");
      const float len = n.norm();
      if (len < 1e-6f) continue;
      oriented.points.push_back(scene.points[i]);
      oriented.normals.push_back(n / len);
    }
  }
  if (Stopped(stop)) return Cancelled();
  // The whole measured surface bounds free space; the objects' part of it is matched.
  const OrientedCloud measured = SubsampleCloud(oriented, fine_voxel, group_angle);
  OrientedCloud fine;
  if (options.remove_background_planes) {
    absl::StatusOr<OrientedCloud> objects =
        WithoutBackgroundPlanes(measured, diameter, options, stop);
    if (!objects.ok()) return objects.status();
    fine = *std::move(objects);
  } else {
    fine = measured;
  }
  // The voting sample is plain voxel averaging: normal-aware grouping (kept for the model and the
  // fine sample) gave 2.5x the points on Mian rs1 (1401 vs 554; the scan's normals are noisy) and
  // 5-7x the voting time, with the same poses.
  const OrientedCloud coarse = SubsampleCloud(
      fine, static_cast<float>(options.scene_sampling_distance * diameter),
      static_cast<float>(M_PI));
  result.scene_points = static_cast<int>(coarse.points.size());
  if (coarse.points.size() < 2) {
    result.timings.prepare_ms = MsSince(start);
    return result;  // nothing to pair: no hypothesis
  }
  const CloudGrid pair_grid(coarse.points, static_cast<float>(diameter));
  if (Stopped(stop)) return Cancelled();
  result.timings.prepare_ms = MsSince(start);

  // --- vote
  Clock::time_point phase = Clock::now();
  VoteContext ctx{&model, &coarse, &pair_grid, quant, {}, model.options.angle_steps,
                  options.spread_votes, options.vote_once, options.peaks_per_reference};
  ctx.model_align.reserve(model.points.points.size());
  for (const Eigen::Vector3f& n : model.points.normals) ctx.model_align.push_back(AlignToX(n));
  std::vector<int> refs;
  for (size_t i = 0; i < coarse.points.size(); i += options.reference_stride) {
    refs.push_back(static_cast<int>(i));
  }
  result.reference_points = static_cast<int>(refs.size());
  int threads = options.threads == 0 ? static_cast<int>(std::thread::hardware_concurrency())
                                     : options.threads;
  threads = std::clamp(threads, 1, std::max(1, static_cast<int>(refs.size())));
  std::vector<VoteScratch> scratch(threads);
  for (VoteScratch& s : scratch) {
    s.accumulator.assign(model.points.points.size() * ctx.angle_steps, 0);
    if (ctx.vote_once) s.voted.assign(quant.KeyCount(), 0);
  }
  if (absl::Status s = ParallelFor(static_cast<int>(refs.size()), threads, stop,
                                   [&](int worker, int i) {
                                     VoteReference(ctx, i, refs[i], scratch[worker]);
                                   });
      !s.ok()) {
    return s;
  }
  std::vector<Candidate> candidates;
  for (VoteScratch& s : scratch) {
    candidates.insert(candidates.end(), s.out.begin(), s.out.end());
  }
  scratch.clear();
  result.timings.vote_ms = MsSince(phase);

  // --- cluster and refine
  phase = Clock::now();
  absl::Status status;
  std::vector<Hypothesis> hyps = ClusterPoses(model, candidates, options, stop, &status);
  if (!status.ok()) return status;
  const float icp_cell = static_cast<float>(0.05 * diameter);
  const CloudGrid icp_grid(fine.points, icp_cell);
  if (options.prescored_clusters > options.hypotheses &&
      hyps.size() > static_cast<size_t>(options.hypotheses)) {
    if (hyps.size() > static_cast<size_t>(options.prescored_clusters)) {
      hyps.resize(options.prescored_clusters);
    }
    for (Hypothesis& h : hyps) {
      if (Stopped(stop)) return Cancelled();
      h.rough_fit = SupportedFacingFraction(model.points, fine, icp_grid, 0.5f * icp_cell, h.pose);
    }
    std::stable_sort(hyps.begin(), hyps.end(), [](const Hypothesis& a, const Hypothesis& b) {
      return a.rough_fit > b.rough_fit;
    });
  }
  if (hyps.size() > static_cast<size_t>(options.hypotheses)) hyps.resize(options.hypotheses);
  // Coarse-to-fine radii of ddist / 2 then 0.3 ddist: the clusters' averaged poses are within
  // about half a voting voxel, and small radii visit 8 grid cells instead of 27.
  const int coarse_its = std::max(1, options.icp_iterations / 2);
  for (Hypothesis& h : hyps) {
    if (Stopped(stop)) return Cancelled();
    Icp(model.points, fine, icp_grid, 0.5f * icp_cell, coarse_its / 2, h.pose);
    Icp(model.points, fine, icp_grid, 0.3f * icp_cell, coarse_its - coarse_its / 2, h.pose);
  }
  result.timings.refine_ms = MsSince(phase);

  // --- verify, refine the promising ones finely, verify again
  phase = Clock::now();
  const float inlier = static_cast<float>(options.inlier_distance * diameter);
  const CloudGrid verify_grid(fine.points, inlier);
  float median_z = 1;
  {
    std::vector<float> z;
    for (const Eigen::Vector3f& p : measured.points) {
      if (p.z() > 0) z.push_back(p.z());
    }
    if (!z.empty()) {
      std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
      median_z = z[z.size() / 2];
    }
  }
  // 1.5 fine voxels per cell: few holes in the scene's range image, and the dense model (half a
  // ddist apart) fills the self-occlusion one.
  const float angular_cell =
      1.5f * std::max(fine_voxel, static_cast<float>(0.5 * model.options.sampling_distance *
                                                     diameter)) / median_z;
  const RangeImage scene_range(measured.points, angular_cell);
  const RangeImage object_range(fine.points, angular_cell);
  const VerifyContext vctx{&model,
                           &fine,
                           &verify_grid,
                           &scene_range,
                           &object_range,
                           angular_cell,
                           inlier,
                           static_cast<float>(std::cos(options.inlier_angle_deg * M_PI / 180)),
                           static_cast<float>(options.free_space_distance * diameter),
                           inlier,
                           static_cast<float>(options.continuation_distance * diameter),
                           static_cast<float>(options.close_occlusion_distance * diameter)};
  for (Hypothesis& h : hyps) {
    if (Stopped(stop)) return Cancelled();
    Verify(vctx, h);
  }
  std::stable_sort(hyps.begin(), hyps.end(),
                   [](const Hypothesis& a, const Hypothesis& b) { return a.score > b.score; });
  const size_t fine_count =
      std::min(hyps.size(), static_cast<size_t>(options.max_instances + 2));
  double refine_extra = 0;
  for (size_t i = 0; i < fine_count; ++i) {
    if (Stopped(stop)) return Cancelled();
    if (hyps[i].score < 0.6 * options.decision_threshold) break;  // ICP will not lift it over
    const Clock::time_point icp_start = Clock::now();
    Icp(model.dense, fine, icp_grid, 1.5f * inlier, options.icp_iterations - coarse_its,
        hyps[i].pose);
    refine_extra += MsSince(icp_start);
    Verify(vctx, hyps[i]);
  }
  std::stable_sort(hyps.begin(), hyps.end(),
                   [](const Hypothesis& a, const Hypothesis& b) { return a.score > b.score; });

  // --- decide and drop duplicates: the same centre, or sharing much of the scene support.
  auto margin = [&options](const Hypothesis& h) {
    return h.score - options.continuation_penalty * h.outline_continuation -
           options.free_space_penalty * h.free_space_violation -
           options.close_occlusion_penalty * h.close_occlusion - options.decision_threshold;
  };
  std::vector<const Hypothesis*> kept;
  for (const Hypothesis& h : hyps) {
    if (static_cast<int>(kept.size()) >= options.max_instances) break;
    const bool present = margin(h) >= 0 &&
                         h.free_space_violation <= options.max_free_space_violation &&
                         h.visible >= options.min_visible_points;
    if (!present) continue;
    bool duplicate = false;
    for (const Hypothesis* k : kept) {
      const double d = (PosedCentre(model, h.pose) - PosedCentre(model, k->pose)).norm();
      const size_t common = Overlap(h.support, k->support);
      if (d < options.cluster_distance * diameter ||
          common * 3 > std::min(h.support.size(), k->support.size())) {
        duplicate = true;
        break;
      }
    }
    if (!duplicate) kept.push_back(&h);
  }
  auto to_detection = [&fine, &margin](const Hypothesis& h, bool present, int instance) {
    ShapeDetection d;
    d.support.reserve(h.support.size());
    for (int i : h.support) d.support.push_back(fine.points[i]);
    d.pose = h.pose;
    d.score = h.score;
    d.present = present;
    d.margin = margin(h);
    d.instance = instance;
    d.votes = h.votes;
    d.free_space_violation = h.free_space_violation;
    d.close_occlusion = h.close_occlusion;
    d.outline_continuation = h.outline_continuation;
    d.visible_points = h.visible;
    d.supported_points = h.supported;
    return d;
  };
  for (size_t i = 0; i < kept.size(); ++i) {
    result.detections.push_back(to_detection(*kept[i], true, static_cast<int>(i)));
  }
  if (kept.empty() && !hyps.empty()) result.detections.push_back(to_detection(hyps[0], false, 0));
  result.timings.verify_ms = MsSince(phase) - refine_extra;
  result.timings.refine_ms += refine_extra;
  return result;
}

// The rotation taking the scene's mean viewing direction (the mean unit direction from the sensor
// to its points) onto +z; identity when there is none.
Eigen::Matrix3d ToViewFrame(const OrientedCloud& scene) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& p : scene.points) {
    const double norm = p.cast<double>().norm();
    if (norm > 0 && std::isfinite(norm)) sum += p.cast<double>() / norm;
  }
  if (!(sum.norm() > 0)) return Eigen::Matrix3d::Identity();
  return Eigen::Quaterniond::FromTwoVectors(sum.normalized(), Eigen::Vector3d::UnitZ())
      .toRotationMatrix();
}

}  // namespace

absl::StatusOr<ShapeRecognition> RecognizeShape(const PpfModel& model, const OrientedCloud& scene,
                                                const PpfMatchOptions& options,
                                                const StopRequested& stop) {
  if (absl::Status s = ValidateMatchOptions(options); !s.ok()) return s;
  // Visibility and free space need the sensor's rays, and only its position is a convention (the
  // origin): scanners look along -z as often as cameras along +z (the Mian scans do). The scene is
  // turned so that its mean viewing direction is +z, and the poses are turned back.
  const Eigen::Matrix3d to_view = ToViewFrame(scene);
  if (to_view.isIdentity(1e-9)) return RecognizeInViewFrame(model, scene, options, stop);
  const Eigen::Matrix3f q = to_view.cast<float>();
  OrientedCloud turned;
  turned.points.reserve(scene.points.size());
  for (const Eigen::Vector3f& p : scene.points) turned.points.push_back(q * p);
  turned.normals.reserve(scene.normals.size());
  for (const Eigen::Vector3f& n : scene.normals) turned.normals.push_back(q * n);
  absl::StatusOr<ShapeRecognition> result = RecognizeInViewFrame(model, turned, options, stop);
  if (!result.ok()) return result;
  const Eigen::Matrix3f back = q.transpose();
  for (ShapeDetection& d : result->detections) {
    d.pose.rotation = to_view.transpose() * d.pose.rotation;
    d.pose.translation = to_view.transpose() * d.pose.translation;
    for (Eigen::Vector3f& p : d.support) p = back * p;
  }
  return result;
}

void SuppressExplained(const std::vector<ModelDetection>& detections, double max_shared) {
  std::vector<size_t> order;
  for (size_t i = 0; i < detections.size(); ++i) {
    if (detections[i].detection->present) order.push_back(i);
  }
  std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
    return detections[a].detection->score > detections[b].detection->score;
  });
  std::vector<size_t> kept;
  for (size_t i : order) {
    ShapeDetection& weak = *detections[i].detection;
    for (size_t k : kept) {
      const PpfModel& model = *detections[k].model;
      if (detections[k].model == detections[i].model) continue;  // instances: the matcher's job
      const RigidPose& pose = detections[k].detection->pose;
      const Eigen::Matrix3f r = pose.rotation.cast<float>();
      const Eigen::Vector3f t = pose.translation.cast<float>();
      // The strong detection's surface, posed; a weak support point on it is explained already.
      const float reach = static_cast<float>(0.02 * model.diameter);
      std::vector<Eigen::Vector3f> surface;
      surface.reserve(model.dense.points.size());
      for (const Eigen::Vector3f& p : model.dense.points) surface.push_back(r * p + t);
      const CloudGrid grid(surface, reach);
      size_t shared = 0;
      for (const Eigen::Vector3f& p : weak.support) shared += grid.Nearest(p, reach) >= 0 ? 1 : 0;
      if (!weak.support.empty() &&
          static_cast<double>(shared) > max_shared * static_cast<double>(weak.support.size())) {
        weak.present = false;
        break;
      }
    }
    if (weak.present) kept.push_back(i);
  }
}

}  // namespace vision

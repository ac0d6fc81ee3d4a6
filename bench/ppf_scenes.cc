#include "bench/ppf_scenes.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "absl/status/status.h"
#include "bench/ppf_datasets.h"

namespace bench {
namespace {

namespace fs = std::filesystem;
using Eigen::Vector3d;

constexpr double kPi = std::numbers::pi;

// Uniform and Gaussian draws written out on std::mt19937_64 (whose output the standard fixes), so
// a seed gives the same scene with any standard library; the <random> distributions do not.
class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  double Uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  int Index(int n) { return std::min(n - 1, static_cast<int>(Uniform() * n)); }
  double Gaussian() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u = 1 - Uniform(), v = Uniform();  // u in (0, 1]
    const double r = std::sqrt(-2 * std::log(u));
    spare_ = r * std::sin(2 * kPi * v);
    has_spare_ = true;
    return r * std::cos(2 * kPi * v);
  }
  // Uniform on SO(3) (Shoemake's subgroup algorithm).
  Eigen::Matrix3d Rotation() {
    const double u1 = Uniform(), u2 = Uniform(), u3 = Uniform();
    const Eigen::Quaterniond q(
        std::sqrt(u1) * std::cos(2 * kPi * u3), std::sqrt(1 - u1) * std::sin(2 * kPi * u2),
        std::sqrt(1 - u1) * std::cos(2 * kPi * u2), std::sqrt(u1) * std::sin(2 * kPi * u3));
    return q.normalized().toRotationMatrix();
  }

 private:
  std::mt19937_64 engine_;
  bool has_spare_ = false;
  double spare_ = 0;
};

uint64_t MixSeed(uint64_t seed, int tag, int target) {
  // splitmix64 finaliser over the three inputs: nearby seeds give unrelated streams.
  uint64_t z = seed * 0x9E3779B97F4A7C15ull + static_cast<uint64_t>(tag) * 0xBF58476D1CE4E5B9ull +
               static_cast<uint64_t>(target) * 0x94D049BB133111EBull + 0x1234567ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

Vector3d FaceCross(const Mesh& m, const Eigen::Vector3i& f) {
  return (m.vertices[f[1]] - m.vertices[f[0]]).cross(m.vertices[f[2]] - m.vertices[f[0]]);
}

// A polygon (counter-clockwise in xy, seen from +z) at z = z0, extruded to z1 with the top scaled
// by `top_scale` about the axis (0: an apex). Outward winding.
Mesh Extrude(const std::vector<Eigen::Vector2d>& polygon, double z0, double z1, double top_scale) {
  Mesh m;
  const int n = static_cast<int>(polygon.size());
  for (const Eigen::Vector2d& p : polygon) m.vertices.emplace_back(p.x(), p.y(), z0);
  for (const Eigen::Vector2d& p : polygon) {
    m.vertices.emplace_back(top_scale * p.x(), top_scale * p.y(), z1);
  }
  const int bottom_centre = static_cast<int>(m.vertices.size());
  m.vertices.emplace_back(0, 0, z0);
  const int top_centre = static_cast<int>(m.vertices.size());
  m.vertices.emplace_back(0, 0, z1);
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    m.faces.emplace_back(bottom_centre, j, i);
    m.faces.emplace_back(i, j, n + j);
    if (top_scale > 0) {
      m.faces.emplace_back(i, n + j, n + i);
      m.faces.emplace_back(top_centre, n + i, n + j);
    }
  }
  return m;
}

std::vector<Eigen::Vector2d> Ellipse(double a, double b, int n, double phase = 0) {
  std::vector<Eigen::Vector2d> p;
  for (int i = 0; i < n; ++i) {
    const double t = phase + 2 * kPi * i / n;
    p.emplace_back(a * std::cos(t), b * std::sin(t));
  }
  return p;
}

// Area-weighted samples on the faces, with face normals.
vision::OrientedCloud SampleSurface(const Mesh& mesh, int count, uint64_t seed) {
  std::vector<double> cumulative;
  double total = 0;
  for (const Eigen::Vector3i& f : mesh.faces) {
    total += FaceCross(mesh, f).norm() / 2;
    cumulative.push_back(total);
  }
  Rng rng(seed);
  vision::OrientedCloud cloud;
  for (int k = 0; k < count; ++k) {
    const double r = rng.Uniform() * total;
    const size_t i = std::min<size_t>(
        std::lower_bound(cumulative.begin(), cumulative.end(), r) - cumulative.begin(),
        mesh.faces.size() - 1);
    const Eigen::Vector3i& f = mesh.faces[i];
    double a = rng.Uniform(), b = rng.Uniform();
    if (a + b > 1) {
      a = 1 - a;
      b = 1 - b;
    }
    const Vector3d p = mesh.vertices[f[0]] + a * (mesh.vertices[f[1]] - mesh.vertices[f[0]]) +
                       b * (mesh.vertices[f[2]] - mesh.vertices[f[0]]);
    cloud.points.push_back(p.cast<float>());
    cloud.normals.push_back(FaceCross(mesh, f).normalized().cast<float>());
  }
  return cloud;
}

SceneObject Primitive(std::string name, Mesh mesh, Symmetry symmetry, uint64_t seed) {
  SceneObject o;
  o.name = std::move(name);
  o.mesh = std::move(mesh);
  o.symmetry = std::move(symmetry);
  ComputeObjectFacts(o);
  // Re-centre on the surface centroid (on the axis by symmetry) so every symmetry, defined about
  // the origin, is exact.
  for (Vector3d& v : o.mesh.vertices) v -= o.centroid;
  ComputeObjectFacts(o);
  o.model = SampleSurface(o.mesh, 12000, seed);
  return o;
}

Eigen::Matrix3d HalfTurn(const Vector3d& axis) {
  return Eigen::AngleAxisd(kPi, axis).toRotationMatrix();
}

// Object `o` in the world at rotation `r`, its centroid over (x, y), resting on z = 0.
struct Footprint {
  double radius = 0;  // of the vertices around the centroid, in xy
  double lift = 0;    // -min z of the rotated, centred vertices
};

Footprint FootprintOf(const SceneObject& o, const Eigen::Matrix3d& r) {
  Footprint fp;
  double min_z = INFINITY;
  for (const Vector3d& v : o.mesh.vertices) {
    const Vector3d p = r * (v - o.centroid);
    fp.radius = std::max(fp.radius, p.head<2>().norm());
    min_z = std::min(min_z, p.z());
  }
  fp.lift = -min_z;
  return fp;
}

Mesh Quad(const Vector3d& a, const Vector3d& b, const Vector3d& c, const Vector3d& d) {
  Mesh m;
  m.vertices = {a, b, c, d};
  m.faces = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

constexpr double kFloorHalfX = 0.25, kFloorHalfY = 0.20, kWallHeight = 0.12;

}  // namespace

double SurfaceArea(const Mesh& mesh) {
  double area = 0;
  for (const Eigen::Vector3i& f : mesh.faces) area += FaceCross(mesh, f).norm() / 2;
  return area;
}

Vector3d SurfaceCentroid(const Mesh& mesh) {
  Vector3d sum = Vector3d::Zero();
  double area = 0;
  for (const Eigen::Vector3i& f : mesh.faces) {
    const double a = FaceCross(mesh, f).norm() / 2;
    sum += a * (mesh.vertices[f[0]] + mesh.vertices[f[1]] + mesh.vertices[f[2]]) / 3;
    area += a;
  }
  return area > 0 ? Vector3d(sum / area) : Vector3d::Zero();
}

double MeshDiameter(const Mesh& mesh) { return PointSetDiameter(mesh.vertices); }

void ComputeObjectFacts(SceneObject& o) {
  o.area = SurfaceArea(o.mesh);
  o.centroid = SurfaceCentroid(o.mesh);
  o.diameter = MeshDiameter(o.mesh);
}

std::vector<SceneObject> MakePrimitives() {
  const Vector3d x = Vector3d::UnitX(), y = Vector3d::UnitY(), z = Vector3d::UnitZ();
  std::vector<SceneObject> objects;
  const std::vector<Eigen::Vector2d> rectangle = {
      {0.06, -0.04}, {0.06, 0.04}, {-0.06, 0.04}, {-0.06, -0.04}};
  objects.push_back(
      Primitive("cuboid", Extrude(rectangle, -0.025, 0.025, 1), {.rotations = KleinGroup()}, 101));
  Symmetry cylinder{
      .rotations = {Eigen::Matrix3d::Identity(), HalfTurn(x)}, .continuous = true, .axis = z};
  objects.push_back(
      Primitive("cylinder", Extrude(Ellipse(0.035, 0.035, 72), -0.05, 0.05, 1), cylinder, 102));
  objects.push_back(Primitive("elliptic_prism", Extrude(Ellipse(0.05, 0.03, 72), -0.03, 0.03, 1),
                              {.rotations = KleinGroup()}, 103));
  objects.push_back(Primitive("hexagonal_frustum",
                              Extrude(Ellipse(0.05, 0.05, 6), -0.035, 0.035, 0.6),
                              {.rotations = CyclicGroup(z, 6)}, 104));
  objects.push_back(Primitive(
      "pyramid",
      Extrude(Ellipse(0.05 * std::sqrt(2.0), 0.05 * std::sqrt(2.0), 4, kPi / 4), -0.03, 0.05, 0),
      {.rotations = CyclicGroup(z, 4)}, 105));
  (void)y;
  return objects;
}

absl::StatusOr<std::vector<SceneObject>> MakeHousehold(const fs::path& shared_data) {
  struct Source {
    std::string name;
    fs::path file;
    double diameter;
  };
  const fs::path root = shared_data / "3d";
  const std::vector<Source> sources = {
      {"bunny", root / "stanford_retrieval/models/bun_zipper_0.ply", 0.15},
      {"armadillo", root / "stanford_retrieval/models/Armadillo_vres2_small_scaled_0.ply", 0.20},
      {"happy_buddha", root / "stanford_retrieval/models/happy_vrip_res3_0.ply", 0.25},
      {"dragon", root / "stanford_retrieval/models/xyzrgb_dragon_vr3_small_scaled_0.ply", 0.22},
      {"t_rex", root / "uwa_mian/models/trex_small.ply", 0.20},
  };
  std::vector<SceneObject> objects;
  for (const Source& s : sources) {
    absl::StatusOr<PlyMesh> ply = ReadPlyMesh(s.file);
    if (!ply.ok()) return ply.status();
    SceneObject o;
    o.name = s.name;
    for (const Eigen::Vector3f& v : ply->vertices) o.mesh.vertices.push_back(v.cast<double>());
    o.mesh.faces = ply->faces;
    if (o.mesh.faces.empty()) return absl::InvalidArgumentError(s.file.string() + ": no faces");
    ComputeObjectFacts(o);
    const double scale = s.diameter / o.diameter;
    for (Vector3d& v : o.mesh.vertices) v = (v - o.centroid) * scale;
    // Scans are not always wound outward: a negative enclosed volume means they are not.
    double volume = 0;
    for (const Eigen::Vector3i& f : o.mesh.faces) {
      volume += o.mesh.vertices[f[0]].dot(o.mesh.vertices[f[1]].cross(o.mesh.vertices[f[2]]));
    }
    if (volume < 0) {
      for (Eigen::Vector3i& f : o.mesh.faces) std::swap(f[1], f[2]);
    }
    ComputeObjectFacts(o);
    std::vector<Eigen::Vector3f> vertices;
    for (const Vector3d& v : o.mesh.vertices) vertices.push_back(v.cast<float>());
    const std::vector<Eigen::Vector3f> normals = MeshVertexNormals(vertices, o.mesh.faces);
    for (size_t i = 0; i < vertices.size(); ++i) {
      if (normals[i].norm() < 0.5f) continue;  // in no face
      o.model.points.push_back(vertices[i]);
      o.model.normals.push_back(normals[i]);
    }
    objects.push_back(std::move(o));
  }
  return objects;
}

DepthRender RenderDepth(const std::vector<RenderItem>& items, const Camera& cam) {
  DepthRender r;
  r.width = cam.width;
  r.height = cam.height;
  const size_t n = static_cast<size_t>(cam.width) * cam.height;
  r.depth.assign(n, 0);
  r.label.assign(n, DepthRender::kNoLabel);
  r.cosine.assign(n, 0);
  constexpr double kNear = 0.01;
  for (const RenderItem& item : items) {
    const Mesh& mesh = *item.mesh;
    std::vector<Vector3d> v(mesh.vertices.size());
    std::vector<Eigen::Vector2d> uv(mesh.vertices.size());
    for (size_t i = 0; i < v.size(); ++i) {
      v[i] =
          item.camera_from_object.rotation * mesh.vertices[i] + item.camera_from_object.translation;
      uv[i] = {cam.fx * v[i].x() / v[i].z() + cam.cx, cam.fy * v[i].y() / v[i].z() + cam.cy};
    }
    for (const Eigen::Vector3i& f : mesh.faces) {
      const Vector3d &a = v[f[0]], &b = v[f[1]], &c = v[f[2]];
      if (a.z() < kNear || b.z() < kNear || c.z() < kNear) continue;  // never in these scenes
      const Eigen::Vector2d &pa = uv[f[0]], &pb = uv[f[1]], &pc = uv[f[2]];
      const double area = (pb - pa).x() * (pc - pa).y() - (pb - pa).y() * (pc - pa).x();
      if (std::abs(area) < 1e-12) continue;  // edge-on
      const int u0 = std::max(0, static_cast<int>(std::ceil(std::min({pa.x(), pb.x(), pc.x()}))));
      const int u1 =
          std::min(cam.width - 1, static_cast<int>(std::floor(std::max({pa.x(), pb.x(), pc.x()}))));
      const int v0 = std::max(0, static_cast<int>(std::ceil(std::min({pa.y(), pb.y(), pc.y()}))));
      const int v1 = std::min(cam.height - 1,
                              static_cast<int>(std::floor(std::max({pa.y(), pb.y(), pc.y()}))));
      if (u0 > u1 || v0 > v1) continue;
      const Vector3d normal = (b - a).cross(c - a);
      const double plane = normal.dot(a);
      // Pixel centres sit at integer coordinates (cx = 319.5 puts the axis between two).
      constexpr double kEdge = -1e-9;  // shared edges: a pixel on one is drawn by either face
      for (int y = v0; y <= v1; ++y) {
        for (int x = u0; x <= u1; ++x) {
          const Eigen::Vector2d p(x, y);
          const double w0 = ((pb - p).x() * (pc - p).y() - (pb - p).y() * (pc - p).x()) / area;
          const double w1 = ((pc - p).x() * (pa - p).y() - (pc - p).y() * (pa - p).x()) / area;
          const double w2 = 1 - w0 - w1;
          if (w0 < kEdge || w1 < kEdge || w2 < kEdge) continue;
          const Vector3d ray((x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy, 1);
          const double denom = normal.dot(ray);
          if (denom == 0) continue;
          const double z = plane / denom;  // the ray's exact hit on the triangle's plane
          const size_t i = static_cast<size_t>(y) * cam.width + x;
          if (z <= kNear || (r.depth[i] > 0 && z >= r.depth[i])) continue;
          r.depth[i] = z;
          r.label[i] = item.label;
          r.cosine[i] = std::abs(denom) / (normal.norm() * ray.norm());
        }
      }
    }
  }
  return r;
}

double VisibleArea(const DepthRender& r, int label, const Camera& cam) {
  double area = 0;
  for (int y = 0; y < r.height; ++y) {
    for (int x = 0; x < r.width; ++x) {
      const size_t i = static_cast<size_t>(y) * r.width + x;
      if (r.label[i] != label || r.cosine[i] <= 0) continue;
      // A pixel subtends 1 / (fx fy |d|^3) sr along ray d = ((x - cx) / fx, (y - cy) / fy, 1); at
      // range z |d| on a surface inclined by acos(cosine) that is z^2 / (fx fy |d| cosine).
      const double d = Vector3d((x - cam.cx) / cam.fx, (y - cam.cy) / cam.fy, 1).norm();
      area += r.depth[i] * r.depth[i] / (cam.fx * cam.fy * d * r.cosine[i]);
    }
  }
  return area;
}

SyntheticScene RenderScene(const std::vector<SceneObject>& catalogue, const SceneSpec& spec,
                           const Camera& camera) {
  Rng rng(MixSeed(spec.seed, spec.tag, spec.target));
  SyntheticScene scene;
  scene.spec = spec;
  scene.camera = camera;
  const int n = static_cast<int>(catalogue.size());

  std::vector<int> order;  // targets first, then distinct distractors in random order
  for (int k = 0; k < spec.instances; ++k) order.push_back(spec.target);
  std::vector<int> others;
  for (int k = 0; k < n; ++k) {
    if (k != spec.target) others.push_back(k);
  }
  for (int k = static_cast<int>(others.size()) - 1; k > 0; --k) {
    std::swap(others[k], others[rng.Index(k + 1)]);
  }
  for (int k = 0; k < std::min<int>(spec.distractors, others.size()); ++k) {
    order.push_back(others[k]);
  }

  // Layout on the floor: random orientation, footprints apart; targets near the middle so the
  // camera sees them. A distractor that does not fit in 300 tries is left out.
  struct Placed {
    int object;
    Eigen::Matrix3d rotation;
    Vector3d position;  // of the centroid
    double radius;
  };
  std::vector<Placed> placed;
  for (size_t k = 0; k < order.size(); ++k) {
    const SceneObject& o = catalogue[order[k]];
    const bool target = static_cast<int>(k) < spec.instances;
    for (int attempt = 0; attempt < 300; ++attempt) {
      const Eigen::Matrix3d r = rng.Rotation();
      const Footprint fp = FootprintOf(o, r);
      const double hx = std::max(0.0, (target && k == 0 ? 0.08 : kFloorHalfX - fp.radius));
      const double hy = std::max(0.0, (target && k == 0 ? 0.06 : kFloorHalfY - fp.radius));
      const Vector3d p(rng.Uniform(-hx, hx), rng.Uniform(-hy, hy), fp.lift);
      bool free = true;
      for (const Placed& q : placed) {
        free = free && (q.position - p).head<2>().norm() > q.radius + fp.radius + 0.005;
      }
      if (!free) continue;
      placed.push_back({order[k], r, p, fp.radius});
      break;
    }
  }

  // Camera: distance, elevation and azimuth at random, looking at the floor centre (jittered).
  const double distance = rng.Uniform(0.65, 0.85);
  const double elevation = (spec.bin ? rng.Uniform(55, 80) : rng.Uniform(40, 75)) * kPi / 180;
  const double azimuth = rng.Uniform(0, 2 * kPi);
  const Vector3d look(rng.Uniform(-0.03, 0.03), rng.Uniform(-0.03, 0.03), 0.03);
  const Vector3d eye =
      look + distance * Vector3d(std::cos(elevation) * std::cos(azimuth),
                                 std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  const Vector3d forward = (look - eye).normalized();
  const Vector3d right = forward.cross(Vector3d::UnitZ()).normalized();
  const Vector3d down = forward.cross(right);
  Eigen::Matrix3d world_from_camera;
  world_from_camera << right, down, forward;
  const Eigen::Matrix3d camera_from_world = world_from_camera.transpose();
  const auto to_camera = [&](const Eigen::Matrix3d& r, const Vector3d& t) {
    return vision::RigidPose{camera_from_world * r, camera_from_world * (t - eye)};
  };

  std::vector<Mesh> support;
  const double X = kFloorHalfX, Y = kFloorHalfY, H = kWallHeight;
  support.push_back(Quad({-X, -Y, 0}, {X, -Y, 0}, {X, Y, 0}, {-X, Y, 0}));
  if (spec.bin) {
    support.push_back(Quad({-X, -Y, 0}, {-X, -Y, H}, {X, -Y, H}, {X, -Y, 0}));
    support.push_back(Quad({X, -Y, 0}, {X, -Y, H}, {X, Y, H}, {X, Y, 0}));
    support.push_back(Quad({X, Y, 0}, {X, Y, H}, {-X, Y, H}, {-X, Y, 0}));
    support.push_back(Quad({-X, Y, 0}, {-X, Y, H}, {-X, -Y, H}, {-X, -Y, 0}));
  }
  std::vector<RenderItem> items;
  for (const Mesh& m : support) {
    items.push_back({&m, to_camera(Eigen::Matrix3d::Identity(), Vector3d::Zero()), -1});
  }
  for (size_t k = 0; k < placed.size(); ++k) {
    const Placed& p = placed[k];
    const SceneObject& o = catalogue[p.object];
    // p_world = R (p_object - centroid) + position.
    const vision::RigidPose pose = to_camera(p.rotation, p.position - p.rotation * o.centroid);
    scene.objects.push_back(
        {.object = p.object, .is_target = p.object == spec.target, .pose = pose});
    items.push_back({&o.mesh, pose, static_cast<int>(k)});
  }
  const DepthRender render = RenderDepth(items, camera);
  for (size_t k = 0; k < scene.objects.size(); ++k) {
    PlacedObject& o = scene.objects[k];
    o.occlusion = std::clamp(
        1 - VisibleArea(render, static_cast<int>(k), camera) / catalogue[o.object].area, 0.0, 1.0);
    o.pixels =
        static_cast<int>(std::count(render.label.begin(), render.label.end(), static_cast<int>(k)));
  }

  // Back-projection with Kinect-like noise along the ray.
  scene.noise_sigma = spec.noise_fraction * catalogue[spec.target].diameter;
  constexpr double kMinCosine = 0.1045;  // sin(6 deg): grazing rays return nothing
  for (int y = 0; y < camera.height; ++y) {
    for (int x = 0; x < camera.width; ++x) {
      const size_t i = static_cast<size_t>(y) * camera.width + x;
      if (render.depth[i] <= 0 || render.cosine[i] < kMinCosine) continue;
      const double z = render.depth[i] + scene.noise_sigma * rng.Gaussian();
      if (z <= 0) continue;
      const Vector3d ray((x - camera.cx) / camera.fx, (y - camera.cy) / camera.fy, 1);
      scene.cloud.points.push_back((z * ray).cast<float>());
      scene.point_labels.push_back(render.label[i] >= 0 ? render.label[i] : -1);
    }
  }
  return scene;
}

std::vector<SceneSpec> SceneSpecs(int target, uint64_t seed_base, int per_count, int absent,
                                  double noise_fraction, int tag) {
  std::vector<SceneSpec> specs;
  const int total = 2 * per_count + absent;
  for (int i = 0; i < total; ++i) {
    SceneSpec s;
    s.seed = seed_base + i;
    s.target = target;
    s.instances = i < per_count ? 1 : i < 2 * per_count ? 2 : 0;
    s.distractors = s.instances == 0 ? 4 : 3;
    s.bin = s.seed % 2 == 1;
    s.noise_fraction = noise_fraction;
    s.tag = tag;
    specs.push_back(s);
  }
  return specs;
}

}  // namespace bench

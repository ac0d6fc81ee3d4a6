// Synthetic depth scenes for the 3D (point-pair-feature) bench, after Rudorfer & Kroischke's
// Household and Primitives sets: triangle meshes resting on a table (or inside a four-walled bin),
// rendered by z-buffer from a Kinect-like pinhole camera, Gaussian depth noise as a fraction of the
// target's diameter, occluded by the other objects, and back-projected to a camera-frame cloud
// without normals (a recogniser estimates them, as it must with a real sensor). The truth (poses,
// occlusion) is exact: every noise-free point is the ray's intersection with a posed triangle.
#ifndef RECOGNITION_BENCH_PPF_SCENES_H_
#define RECOGNITION_BENCH_PPF_SCENES_H_

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "bench/ppf_eval.h"
#include "vision/shape/oriented_cloud.h"

namespace bench {

struct Mesh {
  std::vector<Eigen::Vector3d> vertices;  // metres
  std::vector<Eigen::Vector3i> faces;     // counter-clockwise seen from outside
};

double SurfaceArea(const Mesh& mesh);
// Area-weighted centroid of the surface: on every symmetry axis of a symmetric mesh, so the
// translation error measured there does not depend on which symmetric pose was found.
Eigen::Vector3d SurfaceCentroid(const Mesh& mesh);
// Largest distance between two vertices (every vertex up to 6000, else an even subsample of 6000:
// under 1 % short for the scanned models used here).
double MeshDiameter(const Mesh& mesh);

// A catalogue object: its mesh in the object frame, the cloud the recognisers learn from, and the
// truth the evaluation needs.
struct SceneObject {
  std::string name;
  Mesh mesh;
  vision::OrientedCloud model;  // object frame, unit normals
  Symmetry symmetry;            // defined here, by construction, not by any recogniser
  double diameter = 0;
  double area = 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
};

// Fills diameter, area and centroid from the mesh.
void ComputeObjectFacts(SceneObject& object);

// The seed's Primitives, built procedurally with the symmetry axis on z through the origin:
// cuboid 12x8x5 cm (unequal sides: the 4 rotations of D2), cylinder r 3.5 h 10 cm (continuous
// about z plus the flip), elliptic prism semi-axes 5x3 h 6 cm (D2: 4), hexagonal frustum
// circumradius 5 -> 3 h 7 cm (6 about z), square pyramid base 10 h 8 cm (4 about z). Model clouds:
// 12000 area-weighted surface samples with face normals (fixed seed).
std::vector<SceneObject> MakePrimitives();

// Household-like objects from the real scanned meshes in `shared_data`/3d, re-centred on their
// surface centroid and scaled to a diameter of 10-30 cm: Stanford bunny (15 cm), armadillo
// (20 cm), happy Buddha (25 cm), xyzrgb dragon (22 cm), Mian T-rex (20 cm; its Mian ground truth
// is in another frame, so it serves here). No symmetry. Model clouds: the mesh vertices with
// area-weighted vertex normals. NOT_FOUND if a file is missing.
absl::StatusOr<std::vector<SceneObject>> MakeHousehold(const std::filesystem::path& shared_data);

struct Camera {
  int width = 640;
  int height = 480;
  double fx = 525, fy = 525, cx = 319.5, cy = 239.5;  // Kinect-like
};

// One mesh in the camera frame, for RenderDepth.
struct RenderItem {
  const Mesh* mesh = nullptr;
  vision::RigidPose camera_from_object;
  int label = 0;  // written to the label image; >= 0 for objects, < 0 for the support
};

// A z-buffer: per pixel the depth (0 = nothing hit), what was hit and the cosine between the view
// ray and the hit triangle's normal.
struct DepthRender {
  int width = 0, height = 0;
  std::vector<double> depth;   // metres along the optical axis
  std::vector<int> label;      // RenderItem::label, or kNoLabel
  std::vector<double> cosine;  // |ray . normal|, 1 = facing the camera
  static constexpr int kNoLabel = -1000;
};

// Depth of every pixel centre's ray at its nearest triangle (exact ray-plane intersection, so the
// points lie on the meshes), double precision.
DepthRender RenderDepth(const std::vector<RenderItem>& items, const Camera& camera);

// Surface area (m^2) seen in `render` with `label`: each pixel's footprint on the hit triangle.
double VisibleArea(const DepthRender& render, int label, const Camera& camera);

// What a scene asks for.
struct SceneSpec {
  uint64_t seed = 0;
  int target = 0;                 // index into the catalogue
  int instances = 1;              // 0, 1 or 2 copies of the target
  int distractors = 3;            // other catalogue objects (distinct, never the target)
  bool bin = false;               // four 12 cm walls around the 50x40 cm floor
  double noise_fraction = 0.007;  // depth noise sigma as a fraction of the target's diameter
  int tag = 0;                    // mixed into the seed so that sets do not share layouts
};

struct PlacedObject {
  int object = 0;  // catalogue index
  bool is_target = false;
  vision::RigidPose pose;  // camera from object
  // 1 - visible area / total area, as Mian defines it (self-occlusion included).
  double occlusion = 1;
  int pixels = 0;
};

struct SyntheticScene {
  SceneSpec spec;
  Camera camera;
  vision::OrientedCloud cloud;        // camera frame, metres, no normals
  std::vector<int> point_labels;      // per cloud point: index into `objects`, or -1 for support
  std::vector<PlacedObject> objects;  // targets first
  double noise_sigma = 0;             // metres
};

// Renders one scene; the same spec always gives the same scene (own Gaussian and uniform draws on
// std::mt19937_64, whose sequence the standard fixes). Objects rest on the floor at uniformly
// random orientations, footprints apart; the camera looks at the floor centre from 0.65-0.85 m,
// 40-75 degrees above the table (55-80 into a bin). Depth beyond the floor and walls: no
// measurement, as if out of range; rays within 6 degrees of grazing return nothing (a Kinect
// loses them too).
SyntheticScene RenderScene(const std::vector<SceneObject>& catalogue, const SceneSpec& spec,
                           const Camera& camera = {});

// Seeds. The tuning seeds are for choosing options; results are reported on the test seeds only.
inline constexpr uint64_t kTuningSeedBase = 0;   // seeds 0..49
inline constexpr uint64_t kTestSeedBase = 1000;  // seeds 1000..1099

// The scene list of one catalogue object: `per_count` scenes with one target instance, then
// `per_count` with two, then `absent` with none, seeds consecutive from the base. Odd seeds are
// bins; 3 distractors (4 when the target is absent).
std::vector<SceneSpec> SceneSpecs(int target, uint64_t seed_base, int per_count, int absent,
                                  double noise_fraction, int tag);

}  // namespace bench

#endif  // RECOGNITION_BENCH_PPF_SCENES_H_

// The real 3D data of the bench: Mian/UWA scene rs1 with its ground truth, the Stanford
// "Retrieval" scenes, object-absent pairings (Mian models against a Stanford scene and a real
// Kinect cloud), and one user-given case in Mian's format. Layout and conventions:
// ../shared/data/3d/PROVENANCE.md.
#ifndef RECOGNITION_BENCH_PPF_DATASETS_H_
#define RECOGNITION_BENCH_PPF_DATASETS_H_

#include <Eigen/Core>
#include <filesystem>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "bench/ppf_eval.h"
#include "vision/shape/oriented_cloud.h"

namespace bench {

// A PLY file's vertices (with normals when it has nx, ny, nz) and faces (polygons fanned into
// triangles), in the file's units.
struct PlyMesh {
  std::vector<Eigen::Vector3f> vertices;
  std::vector<Eigen::Vector3f> normals;  // as stored (not normalised); empty when absent
  std::vector<Eigen::Vector3i> faces;
};

// Read with PCL. Not through vision::ReadShapeFile: the bench needs the faces (to render meshes)
// and, for Mian, the file's own per-vertex normals, where ReadShapeFile resamples a mesh with face
// normals. Bench data is trusted; the service's files go through ReadShapeFile's checks.
absl::StatusOr<PlyMesh> ReadPlyMesh(const std::filesystem::path& path);

// A 4x4 row-major matrix as text (Mian's and the Retrieval set's .xf): p_scene = T p_model.
absl::StatusOr<Eigen::Matrix4d> ReadXf(const std::filesystem::path& path);
vision::RigidPose PoseFromMatrix(const Eigen::Matrix4d& t, double metres_per_unit);

// Area-weighted vertex normals of a mesh (unit; zero for a vertex in no face), oriented by the
// faces' winding.
std::vector<Eigen::Vector3f> MeshVertexNormals(const std::vector<Eigen::Vector3f>& vertices,
                                               const std::vector<Eigen::Vector3i>& faces);

struct RealModel {
  std::string name;
  vision::OrientedCloud cloud;  // object frame, metres, unit normals
  double diameter = 0;          // largest point distance (subsampled), metres
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
};

struct RealScene {
  std::string name;
  vision::OrientedCloud cloud;  // metres; normals when the data has them (given to every pipeline)
};

struct RealCase {
  int model = 0;
  int scene = 0;
  std::vector<TruthInstance> truth;  // empty: absent
};

struct RealSet {
  std::string name;
  std::vector<RealModel> models;
  std::vector<RealScene> scenes;
  std::vector<RealCase> cases;
  std::vector<std::string> notes;  // what was substituted or skipped, for the report
};

// Mian rs1: the full 114k-point scene from opencv-doc (`opencv_surface_data`/rs1_normals.ply) when
// present (else the shared 12k decimation, or always it when `decimated`), models chef
// (cheff2_simple), chicken (chicken3) and parasaurolophus (parasaurolophus_6700), GT
// ground_truth/<name>-rs1.xf, occlusion from occlusion.txt. File normals, normalised. T-rex is not
// a target: trex_small.ply is re-centred, so T-rex-rs1.xf does not apply to it. `only` non-empty:
// just that model.
absl::StatusOr<RealSet> LoadMianRs1(const std::filesystem::path& shared_data,
                                    const std::filesystem::path& opencv_surface_data,
                                    bool decimated, const std::string& only = "");

// Mian scene 22 as opencv-doc ships it (`opencv_surface_data`/rs22_proc2.ply, full resolution, mm,
// with normals), the same targets and conventions as LoadMianRs1 (GT <name>-rs22.xf).
absl::StatusOr<RealSet> LoadMianRs22(const std::filesystem::path& shared_data,
                                     const std::filesystem::path& opencv_surface_data);

// The Stanford Retrieval scenes present in the data (each one complete model moved by its GT and
// jittered; ConfigSceneN.ini names the model, SceneN-rs0.xf the pose, metres), each against its
// model. Normals for models and scenes from their own faces, as no file carries any. No clutter,
// no occlusion.
absl::StatusOr<RealSet> LoadStanford(const std::filesystem::path& shared_data);

// Object-absent real cases: the Mian models of `mian` against the Retrieval dragon scene
// (Scene1_0.3) and the PCL Kinect table scene (milk_cartoon_all_small_clorox.pcd, no normals).
absl::StatusOr<RealSet> LoadRealAbsent(const std::filesystem::path& shared_data,
                                       const RealSet& mian);

// One case in Mian's format: a PLY model and scene with normals (estimated from faces when the
// files have none), a .xf ground truth, coordinates in `metres_per_unit`.
absl::StatusOr<RealSet> LoadSingleCase(const std::filesystem::path& model,
                                       const std::filesystem::path& scene,
                                       const std::filesystem::path& gt, double metres_per_unit);

}  // namespace bench

#endif  // RECOGNITION_BENCH_PPF_DATASETS_H_

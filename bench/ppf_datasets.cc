#include "bench/ppf_datasets.h"

#include <pcl/PolygonMesh.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/point_types.h>

#include <cmath>
#include <fstream>
#include <map>
#include <sstream>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"

namespace bench {
namespace {

namespace fs = std::filesystem;

absl::StatusOr<std::string> ReadBytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read ", path.string()));
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void AddFan(const std::vector<int>& polygon, int64_t vertex_count,
            std::vector<Eigen::Vector3i>* faces) {
  for (size_t k = 1; k + 1 < polygon.size(); ++k) {
    const Eigen::Vector3i f(polygon[0], polygon[k], polygon[k + 1]);
    if ((f.array() >= 0).all() && (f.array() < vertex_count).all()) faces->push_back(f);
  }
}

double Diameter(const std::vector<Eigen::Vector3f>& points) {
  std::vector<Eigen::Vector3d> p;
  p.reserve(points.size());
  for (const Eigen::Vector3f& v : points) p.push_back(v.cast<double>());
  return PointSetDiameter(p);
}

Eigen::Vector3d Mean(const std::vector<Eigen::Vector3f>& points) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3f& v : points) sum += v.cast<double>();
  return points.empty() ? sum : Eigen::Vector3d(sum / points.size());
}

// Points scaled to metres with unit normals (the file's when it has them, else from the faces);
// points without a usable normal are dropped.
vision::OrientedCloud ToCloud(const PlyMesh& mesh, double metres_per_unit) {
  const std::vector<Eigen::Vector3f> normals =
      mesh.normals.empty() ? MeshVertexNormals(mesh.vertices, mesh.faces) : mesh.normals;
  vision::OrientedCloud cloud;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const float n = normals[i].norm();
    if (!(n > 1e-12f) || !mesh.vertices[i].allFinite()) continue;
    cloud.points.push_back(mesh.vertices[i] * static_cast<float>(metres_per_unit));
    cloud.normals.push_back(normals[i] / n);
  }
  return cloud;
}

RealModel MakeModel(const std::string& name, vision::OrientedCloud cloud) {
  RealModel m;
  m.name = name;
  m.diameter = Diameter(cloud.points);
  m.centroid = Mean(cloud.points);
  m.cloud = std::move(cloud);
  return m;
}

absl::StatusOr<vision::OrientedCloud> LoadPlyCloud(const fs::path& path, double metres_per_unit) {
  absl::StatusOr<PlyMesh> mesh = ReadPlyMesh(path);
  if (!mesh.ok()) return mesh.status();
  vision::OrientedCloud cloud = ToCloud(*mesh, metres_per_unit);
  if (cloud.points.empty()) return absl::InvalidArgumentError(path.string() + ": no points");
  return cloud;
}

// "ConfigScene3.ini" -> the file name of MODEL_0 without its extension.
absl::StatusOr<std::string> IniModel(const fs::path& ini) {
  absl::StatusOr<std::string> text = ReadBytes(ini);
  if (!text.ok()) return text.status();
  std::istringstream in(*text);
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("MODEL_0 =", 0) != 0) continue;
    const size_t a = line.find('"'), b = line.rfind('"');
    if (a == std::string::npos || b <= a) break;
    return fs::path(line.substr(a + 1, b - a - 1)).stem().string();
  }
  return absl::InvalidArgumentError(ini.string() + ": no MODEL_0");
}

}  // namespace

absl::StatusOr<PlyMesh> ReadPlyMesh(const fs::path& path) {
  pcl::PolygonMesh file;
  if (!fs::exists(path)) return absl::NotFoundError(absl::StrCat("cannot read ", path.string()));
  if (pcl::io::loadPLYFile(path.string(), file) < 0) {
    return absl::InvalidArgumentError(path.string() + ": not a PLY file PCL can read");
  }
  const auto has = [&](const char* field) {
    return std::any_of(file.cloud.fields.begin(), file.cloud.fields.end(),
                       [&](const pcl::PCLPointField& f) { return f.name == field; });
  };
  if (!has("x") || !has("y") || !has("z")) {
    return absl::InvalidArgumentError(path.string() + ": vertices without x, y, z");
  }
  const bool normals = has("normal_x") && has("normal_y") && has("normal_z");
  pcl::PointCloud<pcl::PointNormal> points;
  pcl::fromPCLPointCloud2(file.cloud, points);
  PlyMesh mesh;
  for (const pcl::PointNormal& p : points.points) {
    mesh.vertices.emplace_back(p.x, p.y, p.z);
    if (normals) mesh.normals.emplace_back(p.normal_x, p.normal_y, p.normal_z);
  }
  for (const pcl::Vertices& polygon : file.polygons) {
    const std::vector<int> indices(polygon.vertices.begin(), polygon.vertices.end());
    AddFan(indices, static_cast<int64_t>(mesh.vertices.size()), &mesh.faces);
  }
  return mesh;
}

absl::StatusOr<Eigen::Matrix4d> ReadXf(const fs::path& path) {
  absl::StatusOr<std::string> text = ReadBytes(path);
  if (!text.ok()) return text.status();
  std::istringstream in(*text);
  Eigen::Matrix4d t;
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      if (!(in >> t(r, c))) return absl::InvalidArgumentError(path.string() + ": not a 4x4 matrix");
    }
  }
  return t;
}

vision::RigidPose PoseFromMatrix(const Eigen::Matrix4d& t, double metres_per_unit) {
  vision::RigidPose pose;
  pose.rotation = t.topLeftCorner<3, 3>();
  pose.translation = t.topRightCorner<3, 1>() * metres_per_unit;
  return pose;
}

std::vector<Eigen::Vector3f> MeshVertexNormals(const std::vector<Eigen::Vector3f>& vertices,
                                               const std::vector<Eigen::Vector3i>& faces) {
  std::vector<Eigen::Vector3f> normals(vertices.size(), Eigen::Vector3f::Zero());
  for (const Eigen::Vector3i& f : faces) {
    // The cross product's length is twice the area: area weighting for free.
    const Eigen::Vector3f n =
        (vertices[f[1]] - vertices[f[0]]).cross(vertices[f[2]] - vertices[f[0]]);
    for (int k = 0; k < 3; ++k) normals[f[k]] += n;
  }
  for (Eigen::Vector3f& n : normals) {
    if (n.norm() > 0) n.normalize();
  }
  return normals;
}

namespace {

// Mian scene `number` from `scene_path` with its targets (see LoadMianRs1), as set `set`.
absl::Status LoadMianScene(const fs::path& shared_data, const fs::path& scene_path, int number,
                           const std::string& only, RealSet& set) {
  const fs::path mian = shared_data / "3d" / "uwa_mian";
  absl::StatusOr<vision::OrientedCloud> scene = LoadPlyCloud(scene_path, 0.001);
  if (!scene.ok()) return scene.status();
  set.scenes.push_back({scene_path.stem().string(), *std::move(scene)});

  std::map<std::string, double> occlusion;  // Mian's short names
  if (absl::StatusOr<std::string> text = ReadBytes(mian / "ground_truth" / "occlusion.txt");
      text.ok()) {
    std::istringstream in(*text);
    std::string line;
    std::getline(in, line);  // header
    for (int s; in >> s;) {
      std::string name;
      double pct;
      in >> name >> pct;
      if (s == number) occlusion[name] = pct / 100;
    }
  } else {
    set.notes.push_back(absl::StrCat("occlusion.txt missing: rs", number,
                                     " cases count as < 84 % occluded"));
  }
  struct Target {
    std::string name, file, gt, short_name;
  };
  const std::vector<Target> targets = {
      {"chef", "cheff2_simple.ply", "chef", "chef"},
      {"chicken", "chicken3.ply", "chicken", "chicken"},
      {"parasaurolophus", "parasaurolophus_6700.ply", "parasaurolophus", "para"},
  };
  for (const Target& t : targets) {
    if (!only.empty() && t.name != only) continue;
    absl::StatusOr<vision::OrientedCloud> cloud = LoadPlyCloud(mian / "models" / t.file, 0.001);
    if (!cloud.ok()) return cloud.status();
    absl::StatusOr<Eigen::Matrix4d> gt =
        ReadXf(mian / "ground_truth" / absl::StrCat(t.gt, "-rs", number, ".xf"));
    if (!gt.ok()) return gt.status();
    set.models.push_back(MakeModel(t.name, *std::move(cloud)));
    const auto occ = occlusion.find(t.short_name);
    set.cases.push_back(
        {static_cast<int>(set.models.size()) - 1,
         0,
         {{PoseFromMatrix(*gt, 0.001), occ == occlusion.end() ? NAN : occ->second}}});
  }
  set.notes.push_back(absl::StrCat(set.name,
                                   ": T-rex is not a target (trex_small.ply is re-centred, so its "
                                   "GT T-rex-rs", number, ".xf does not apply)"));
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<RealSet> LoadMianRs1(const fs::path& shared_data,
                                    const fs::path& opencv_surface_data, bool decimated,
                                    const std::string& only) {
  RealSet set;
  set.name = "mian_rs1";
  fs::path scene_path = opencv_surface_data / "rs1_normals.ply";
  if (decimated || !fs::exists(scene_path)) {
    if (!decimated) set.notes.push_back(scene_path.string() + " missing: using the 12k decimation");
    scene_path = shared_data / "3d" / "uwa_mian" / "scenes" / "rs1_normals2.ply";
  }
  if (absl::Status s = LoadMianScene(shared_data, scene_path, 1, only, set); !s.ok()) return s;
  return set;
}

absl::StatusOr<RealSet> LoadMianRs22(const fs::path& shared_data,
                                     const fs::path& opencv_surface_data) {
  RealSet set;
  set.name = "mian_rs22";
  const fs::path scene_path = opencv_surface_data / "rs22_proc2.ply";
  if (absl::Status s = LoadMianScene(shared_data, scene_path, 22, "", set); !s.ok()) return s;
  return set;
}

absl::StatusOr<RealSet> LoadStanford(const fs::path& shared_data) {
  const fs::path root = shared_data / "3d" / "stanford_retrieval";
  RealSet set;
  set.name = "stanford";
  std::map<std::string, int> model_index;
  int missing = 0;
  for (int n = 0; n < 18; ++n) {
    for (const char* noise : {"0.1", "0.3", "0.5"}) {
      const fs::path scene_path = root / "scenes" / absl::StrCat("Scene", n, "_", noise, ".ply");
      if (!fs::exists(scene_path)) {
        if (std::string(noise) == "0.3") ++missing;
        continue;
      }
      absl::StatusOr<std::string> model_name =
          IniModel(root / "ground_truth" / absl::StrCat("ConfigScene", n, ".ini"));
      if (!model_name.ok()) return model_name.status();
      absl::StatusOr<Eigen::Matrix4d> gt =
          ReadXf(root / "ground_truth" / absl::StrCat("Scene", n, "-rs0.xf"));
      if (!gt.ok()) return gt.status();
      if (!model_index.count(*model_name)) {
        // The model files carry a "_0" suffix ("bun_zipper_0.ply" for "bun_zipper").
        absl::StatusOr<vision::OrientedCloud> cloud =
            LoadPlyCloud(root / "models" / (*model_name + "_0.ply"), 1.0);
        if (!cloud.ok()) return cloud.status();
        model_index[*model_name] = static_cast<int>(set.models.size());
        set.models.push_back(MakeModel(*model_name, *std::move(cloud)));
      }
      absl::StatusOr<vision::OrientedCloud> scene = LoadPlyCloud(scene_path, 1.0);
      if (!scene.ok()) return scene.status();
      set.scenes.push_back({scene_path.stem().string(), *std::move(scene)});
      set.cases.push_back({model_index[*model_name],
                           static_cast<int>(set.scenes.size()) - 1,
                           {{PoseFromMatrix(*gt, 1.0), 0.0}}});
    }
  }
  if (set.cases.empty())
    return absl::NotFoundError("no Stanford Retrieval scene in " + root.string());
  if (missing > 0) {
    set.notes.push_back(absl::StrCat("stanford: ", missing,
                                     " of 18 scenes have GT but no scene "
                                     "file in the shared data (only Scene0-5 are included)"));
  }
  return set;
}

absl::StatusOr<RealSet> LoadRealAbsent(const fs::path& shared_data, const RealSet& mian) {
  RealSet set;
  set.name = "real_absent";
  set.models = mian.models;
  const fs::path dragon = shared_data / "3d" / "stanford_retrieval" / "scenes" / "Scene1_0.3.ply";
  absl::StatusOr<vision::OrientedCloud> scene = LoadPlyCloud(dragon, 1.0);
  if (!scene.ok()) return scene.status();
  set.scenes.push_back({"stanford_Scene1_0.3", *std::move(scene)});

  const fs::path kinect = shared_data / "3d" / "pcl_kinect" / "milk_cartoon_all_small_clorox.pcd";
  pcl::PointCloud<pcl::PointXYZ> pcd;
  if (!fs::exists(kinect) || pcl::io::loadPCDFile(kinect.string(), pcd) != 0) {
    set.notes.push_back("real_absent: cannot read " + kinect.string());
  } else {
    RealScene s{"kinect_milk_cartoon_clorox", {}};
    for (const pcl::PointXYZ& p : pcd.points) {
      const Eigen::Vector3f v(p.x, p.y, p.z);
      if (v.allFinite() && v.norm() > 0) s.cloud.points.push_back(v);
    }
    set.scenes.push_back(std::move(s));
  }
  for (size_t m = 0; m < set.models.size(); ++m) {
    for (size_t s = 0; s < set.scenes.size(); ++s) {
      set.cases.push_back({static_cast<int>(m), static_cast<int>(s), {}});
    }
  }
  return set;
}

absl::StatusOr<RealSet> LoadSingleCase(const fs::path& model, const fs::path& scene,
                                       const fs::path& gt, double metres_per_unit) {
  RealSet set;
  set.name = "case";
  absl::StatusOr<vision::OrientedCloud> model_cloud = LoadPlyCloud(model, metres_per_unit);
  if (!model_cloud.ok()) return model_cloud.status();
  absl::StatusOr<vision::OrientedCloud> scene_cloud = LoadPlyCloud(scene, metres_per_unit);
  if (!scene_cloud.ok()) return scene_cloud.status();
  absl::StatusOr<Eigen::Matrix4d> t = ReadXf(gt);
  if (!t.ok()) return t.status();
  set.models.push_back(MakeModel(model.stem().string(), *std::move(model_cloud)));
  set.scenes.push_back({scene.stem().string(), *std::move(scene_cloud)});
  set.cases.push_back({0, 0, {{PoseFromMatrix(*t, metres_per_unit), NAN}}});
  return set;
}

}  // namespace bench

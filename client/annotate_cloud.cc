#include "client/annotate_cloud.h"

#include <array>
#include <cstdio>
#include <cstring>
#include <fstream>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace cli {

absl::Status WriteAnnotatedCloud(const vision::OrientedCloud& scene,
                                 const std::vector<recognition::v1::Detection>& detections,
                                 const std::string& path) {
  // Distinct, saturated colours; instances past the last reuse them.
  constexpr std::array<std::array<int, 3>, 6> kColours = {{{230, 25, 75},
                                                           {60, 180, 75},
                                                           {0, 130, 200},
                                                           {245, 130, 48},
                                                           {145, 30, 180},
                                                           {70, 240, 240}}};
  size_t placed = 0;
  for (const recognition::v1::Detection& d : detections) {
    if (!d.present()) continue;
    if (d.model_points().xyz().size() % 12 != 0) {
      return absl::InvalidArgumentError("a detection's model_points are not float triples");
    }
    placed += d.model_points().xyz().size() / 12;
  }
  std::ofstream out(path);
  if (!out) return absl::UnavailableError(absl::StrCat("cannot write ", path));
  out << "ply\nformat ascii 1.0\nelement vertex " << scene.points.size() + placed
      << "\nproperty float x\nproperty float y\nproperty float z\n"
         "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n";
  for (const Eigen::Vector3f& p : scene.points) {
    out << absl::StrFormat("%.6g %.6g %.6g 160 160 160\n", p.x(), p.y(), p.z());
  }
  size_t colour = 0;
  for (const recognition::v1::Detection& d : detections) {
    if (!d.present()) continue;
    const std::array<int, 3>& c = kColours[colour++ % kColours.size()];
    const std::string& xyz = d.model_points().xyz();
    for (size_t i = 0; i + 12 <= xyz.size(); i += 12) {
      float p[3];
      std::memcpy(p, xyz.data() + i, sizeof(p));
      out << absl::StrFormat("%.6g %.6g %.6g %d %d %d\n", p[0], p[1], p[2], c[0], c[1], c[2]);
    }
  }
  out.flush();
  if (!out) return absl::UnavailableError(absl::StrCat("cannot write ", path));
  return absl::OkStatus();
}

}  // namespace cli

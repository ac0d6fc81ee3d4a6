// A point cloud with optional normals: what every shape routine takes and gives. Eigen only, so
// this header stays cheap to include (PCL stays in the .cc files).
#ifndef RECOGNITION_VISION_SHAPE_ORIENTED_CLOUD_H_
#define RECOGNITION_VISION_SHAPE_ORIENTED_CLOUD_H_

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace vision {

struct OrientedCloud {
  std::vector<Eigen::Vector3f> points;   // metres, all finite
  std::vector<Eigen::Vector3f> normals;  // unit length, one per point; empty when unknown
};

// A rigid transform p_to = rotation * p_from + translation. For detections: camera from object.
struct RigidPose {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
};

}  // namespace vision

#endif  // RECOGNITION_VISION_SHAPE_ORIENTED_CLOUD_H_

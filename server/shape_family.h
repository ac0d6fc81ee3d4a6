// The shape family: point-pair-feature models learned from a mesh or a point cloud, found with
// their 6D pose in clouds, depth images and 3D files (vision/shape/).
#ifndef RECOGNITION_SERVER_SHAPE_FAMILY_H_
#define RECOGNITION_SERVER_SHAPE_FAMILY_H_

#include <memory>

#include "server/model_family.h"

namespace server {

std::unique_ptr<ModelFamily> MakeShapeFamily();

}  // namespace server

#endif  // RECOGNITION_SERVER_SHAPE_FAMILY_H_

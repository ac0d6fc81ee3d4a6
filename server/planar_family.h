// The planar family: local-Zernike models learned from one frontal image (vision/planar/).
#ifndef RECOGNITION_SERVER_PLANAR_FAMILY_H_
#define RECOGNITION_SERVER_PLANAR_FAMILY_H_

#include <memory>

#include "server/model_family.h"

namespace server {

std::unique_ptr<ModelFamily> MakePlanarFamily();

}  // namespace server

#endif  // RECOGNITION_SERVER_PLANAR_FAMILY_H_

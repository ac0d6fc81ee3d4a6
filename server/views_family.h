// The views family: Denzler et al.'s statistical 3D object models, learned by EM from 2D views with
// known poses, found with their pose in images (vision/views/).
#ifndef RECOGNITION_SERVER_VIEWS_FAMILY_H_
#define RECOGNITION_SERVER_VIEWS_FAMILY_H_

#include <memory>

#include "server/model_family.h"

namespace server {

std::unique_ptr<ModelFamily> MakeViewsFamily();

}  // namespace server

#endif  // RECOGNITION_SERVER_VIEWS_FAMILY_H_

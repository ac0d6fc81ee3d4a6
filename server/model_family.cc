#include "server/model_family.h"

namespace server {

void SetObjectRef(const store::CatalogueEntry& entry, recognition::v1::Detection& detection) {
  recognition::v1::ObjectRef& ref = *detection.mutable_object();
  ref.set_id(entry.object.id);
  ref.set_name(entry.object.name);
  ref.set_version(entry.model.version);
}

void PoseToProto(const Eigen::Matrix3d& rotation, const Eigen::Vector3d& translation,
                 recognition::v1::Pose& out) {
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.add_rotation(rotation(r, c));
  }
  for (int i = 0; i < 3; ++i) out.add_translation(translation(i));
}

}  // namespace server

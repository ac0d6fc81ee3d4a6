#include "server/model_family.h"

namespace server {

void SetObjectRef(const store::CatalogueEntry& entry, recognition::v1::Detection& detection) {
  recognition::v1::ObjectRef& ref = *detection.mutable_object();
  ref.set_id(entry.object.id);
  ref.set_name(entry.object.name);
  ref.set_version(entry.model.version);
}

}  // namespace server

// The model store: every piece of state the service has. Objects (a name and a kind) own numbered model
// versions; a model version is an opaque blob that vision/ encoded, plus a little metadata. The store
// never looks inside a blob.
//
// Thread-safety: a ModelStore may be called from many threads at once. Several processes may open the
// same store (one database file on one host, or one PostgreSQL database) and see each other's writes.
#ifndef RECOGNITION_STORE_MODEL_STORE_H_
#define RECOGNITION_STORE_MODEL_STORE_H_

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace store {

struct ObjectRecord {
  std::string id;  // decimal, assigned by the store, never reused
  std::string name;
  std::string kind;  // e.g. "planar_zernike"; fixed at creation
  int64_t created_unix_ms = 0;
  uint32_t latest_version = 0;  // highest version that still exists
};

struct ModelRecord {
  std::string object_id;
  uint32_t version = 0;  // 1, 2, ... in learning order, never reused
  std::string method;      // encoder and format, e.g. "zernike/1"
  std::string parameters;  // learning parameters, free text
  std::string summary;     // human-readable, e.g. "features=812"
  int64_t created_unix_ms = 0;
  uint64_t blob_bytes = 0;
};

// A model about to be stored.
struct NewModel {
  std::string method;
  std::string parameters;
  std::string summary;
  std::string blob;
};

// The latest version of one object: what recognition runs against.
struct CatalogueEntry {
  ObjectRecord object;
  ModelRecord model;
};

class ModelStore {
 public:
  virtual ~ModelStore() = default;

  // Creates object `name` of `kind` holding `model` as version 1, atomically: either both are visible
  // to every reader or neither is. ALREADY_EXISTS if an object of that name exists.
  virtual absl::StatusOr<ModelRecord> CreateObject(std::string_view name, std::string_view kind,
                                                   const NewModel& model) = 0;

  // Adds `model` as the next version of `object_id`, atomically. NOT_FOUND if there is no such object.
  virtual absl::StatusOr<ModelRecord> AddVersion(std::string_view object_id,
                                                 const NewModel& model) = 0;

  // NOT_FOUND if absent.
  virtual absl::StatusOr<ObjectRecord> GetObject(std::string_view object_id) = 0;
  virtual absl::StatusOr<ObjectRecord> FindObjectByName(std::string_view name) = 0;

  // Up to `limit` objects with id greater than `after_id` (empty: from the start), in id order.
  virtual absl::StatusOr<std::vector<ObjectRecord>> ListObjects(std::string_view after_id,
                                                                size_t limit) = 0;

  // Every version of `object_id`, oldest first. NOT_FOUND if there is no such object.
  virtual absl::StatusOr<std::vector<ModelRecord>> ListVersions(std::string_view object_id) = 0;

  // The latest version of every object, in object id order. Cheap: reads no blob.
  virtual absl::StatusOr<std::vector<CatalogueEntry>> Catalogue() = 0;

  // The blob of one version. NOT_FOUND if absent; DATA_LOSS if a stored checksum does not match.
  virtual absl::StatusOr<std::string> ReadBlob(std::string_view object_id, uint32_t version) = 0;

  // Deletes one version (version > 0) or the object with all versions (version == 0). Deleting an
  // object's last version deletes the object. Returns how many versions went. NOT_FOUND if absent.
  virtual absl::StatusOr<uint32_t> Delete(std::string_view object_id, uint32_t version) = 0;
};

}  // namespace store

#endif  // RECOGNITION_STORE_MODEL_STORE_H_

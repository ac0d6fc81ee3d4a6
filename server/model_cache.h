// Decoded planar models and the catalogues indexed from them, shared by every RPC of a server.
//
// Keys are (object id, version): a stored version never changes, so a cached entry is never stale,
// even when another process re-learns an object (that is a new version, a new key). A catalogue is
// keyed by the exact set of (id, version) it indexes plus its descriptor kind. Deleted versions age
// out. Internal to the service: it brings vision's (and OpenCV's) headers with it.
#ifndef RECOGNITION_SERVER_MODEL_CACHE_H_
#define RECOGNITION_SERVER_MODEL_CACHE_H_

#include <cstddef>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <unordered_map>
#include <variant>
#include <vector>

#include "absl/status/statusor.h"
#include "store/model_store.h"
#include "vision/planar/planar_model.h"
#include "vision/planar/planar_recognizer.h"

namespace server {

class ModelCache {
 public:
  // Holds up to about `capacity_bytes` of models and indexes, least recently used out first. An
  // item larger than that is built and returned but not kept.
  explicit ModelCache(size_t capacity_bytes);

  ModelCache(const ModelCache&) = delete;
  ModelCache& operator=(const ModelCache&) = delete;

  // The catalogue of `entries` (planar models, in id order) for `descriptor`, its entry keys the
  // object ids. Missing models are read from `store` and decoded. A version deleted since `entries`
  // was read is left out. DATA_LOSS and decoding errors name the object and version. Thread-safe.
  absl::StatusOr<std::shared_ptr<const vision::PlanarCatalogue>> Catalogue(
      store::ModelStore& store, const std::vector<store::CatalogueEntry>& entries,
      vision::DescriptorKind descriptor);

 private:
  using Value = std::variant<std::shared_ptr<const vision::PlanarModel>,
                             std::shared_ptr<const vision::PlanarCatalogue>>;
  struct Item {
    std::string key;
    Value value;
    size_t bytes;
  };

  // nullptr result: a version deleted meanwhile.
  absl::StatusOr<std::shared_ptr<const vision::PlanarModel>> Model(
      store::ModelStore& store, const store::CatalogueEntry& entry);
  const Value* Find(const std::string& key);  // marks it most recently used; mu_ held
  void Insert(std::string key, Value value, size_t bytes);

  const size_t capacity_bytes_;
  std::mutex mu_;
  std::list<Item> lru_;  // most recently used first; guarded by mu_
  std::unordered_map<std::string, std::list<Item>::iterator> index_;  // guarded by mu_
  size_t bytes_ = 0;                                                  // guarded by mu_
};

}  // namespace server

#endif  // RECOGNITION_SERVER_MODEL_CACHE_H_

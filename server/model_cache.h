// Decoded models and the indexes built from them, shared by every RPC of a server and every model
// family.
//
// Keys name an (object id, version) or a set of them: a stored version never changes, so a cached
// entry is never stale, even when another process re-learns an object (that is a new version, a
// new key). Deleted versions age out. Each family prefixes its keys with its own name and keeps
// one type under a key; Find checks the type anyway.
#ifndef RECOGNITION_SERVER_MODEL_CACHE_H_
#define RECOGNITION_SERVER_MODEL_CACHE_H_

#include <cstddef>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <typeinfo>
#include <unordered_map>
#include <utility>

#include "absl/status/statusor.h"
#include "absl/strings/str_cat.h"
#include "store/model_store.h"

namespace server {

class ModelCache {
 public:
  // Holds up to about `capacity_bytes`, least recently used out first. An item larger than that is
  // not kept.
  explicit ModelCache(size_t capacity_bytes);

  ModelCache(const ModelCache&) = delete;
  ModelCache& operator=(const ModelCache&) = delete;

  // The value kept under `key` if it is a T (and marks it most recently used), else nullptr.
  // Thread-safe.
  template <typename T>
  std::shared_ptr<const T> Find(const std::string& key) {
    std::lock_guard lock(mu_);
    const Item* item = FindLocked(key);
    if (item == nullptr || *item->type != typeid(T)) return nullptr;
    return std::static_pointer_cast<const T>(item->value);
  }

  // Keeps `value` under `key`, charged `bytes`. A key already present keeps its value (a concurrent
  // miss got there first). Thread-safe.
  template <typename T>
  void Insert(std::string key, std::shared_ptr<const T> value, size_t bytes) {
    InsertErased(std::move(key), std::move(value), typeid(T), bytes);
  }

 private:
  struct Item {
    std::string key;
    std::shared_ptr<const void> value;
    const std::type_info* type;
    size_t bytes;
  };

  const Item* FindLocked(const std::string& key);  // mu_ held
  void InsertErased(std::string key, std::shared_ptr<const void> value, const std::type_info& type,
                    size_t bytes);

  const size_t capacity_bytes_;
  std::mutex mu_;
  std::list<Item> lru_;  // most recently used first; guarded by mu_
  std::unordered_map<std::string, std::list<Item>::iterator> index_;  // guarded by mu_
  size_t bytes_ = 0;                                                  // guarded by mu_
};

// The decoded model of `entry`: from `cache`, or read from `store` and decoded by `decode` (a
// callable std::string_view -> absl::StatusOr<T>), then kept under "<family>/<id>:<version>",
// charged `memory_bytes(model)`. nullptr if the version was deleted meanwhile. DATA_LOSS naming the
// object and version if the blob is damaged or does not decode: stored data, not a bad request.
template <typename T, typename Decode, typename MemoryBytes>
absl::StatusOr<std::shared_ptr<const T>> CachedModel(ModelCache& cache, store::ModelStore& store,
                                                     const store::CatalogueEntry& entry,
                                                     std::string_view family, Decode&& decode,
                                                     MemoryBytes&& memory_bytes) {
  std::string key = absl::StrCat(std::string(family), "/", entry.object.id, ":",
                                 entry.model.version);
  if (std::shared_ptr<const T> hit = cache.Find<T>(key)) return hit;
  // Concurrent misses of one key both decode it; the work is wasted but the result is the same.
  absl::StatusOr<std::string> blob = store.ReadBlob(entry.object.id, entry.model.version);
  if (absl::IsNotFound(blob.status())) return std::shared_ptr<const T>();
  const std::string what =
      absl::StrCat("object ", entry.object.id, " version ", entry.model.version, ": ");
  if (!blob.ok()) {
    return absl::Status(blob.status().code(), what + std::string(blob.status().message()));
  }
  absl::StatusOr<T> model = decode(std::string_view(*blob));
  if (!model.ok()) return absl::DataLossError(what + std::string(model.status().message()));
  auto shared = std::make_shared<const T>(*std::move(model));
  cache.Insert(std::move(key), shared, memory_bytes(*shared));
  return shared;
}

}  // namespace server

#endif  // RECOGNITION_SERVER_MODEL_CACHE_H_

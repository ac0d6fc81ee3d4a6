#include "server/model_cache.h"

#include <utility>

#include "absl/strings/str_cat.h"

namespace server {

ModelCache::ModelCache(size_t capacity_bytes) : capacity_bytes_(capacity_bytes) {}

absl::StatusOr<std::shared_ptr<const vision::PlanarCatalogue>> ModelCache::Catalogue(
    store::ModelStore& store, const std::vector<store::CatalogueEntry>& entries,
    vision::DescriptorKind descriptor) {
  std::string key = absl::StrCat("catalogue/", static_cast<int>(descriptor));
  size_t bytes = 0;
  for (const store::CatalogueEntry& e : entries) {
    absl::StrAppend(&key, "/", e.object.id, ":", e.model.version);
    // The index holds about as many descriptor bytes as the models it is built from.
    bytes += e.model.blob_bytes;
  }
  {
    std::lock_guard lock(mu_);
    if (const Value* hit = Find(key)) {
      return std::get<std::shared_ptr<const vision::PlanarCatalogue>>(*hit);
    }
  }
  std::vector<vision::PlanarCatalogueEntry> models;
  models.reserve(entries.size());
  for (const store::CatalogueEntry& e : entries) {
    absl::StatusOr<std::shared_ptr<const vision::PlanarModel>> model = Model(store, e);
    if (!model.ok()) return model.status();
    if (*model != nullptr) models.push_back({e.object.id, *std::move(model)});
  }
  const bool complete = models.size() == entries.size();
  absl::StatusOr<std::shared_ptr<const vision::PlanarCatalogue>> catalogue =
      vision::PlanarCatalogue::Build(std::move(models), descriptor);
  if (!catalogue.ok()) return catalogue.status();
  // An incomplete catalogue does not match its key.
  if (complete) Insert(std::move(key), *catalogue, bytes);
  return catalogue;
}

absl::StatusOr<std::shared_ptr<const vision::PlanarModel>> ModelCache::Model(
    store::ModelStore& store, const store::CatalogueEntry& entry) {
  std::string key = absl::StrCat("model/", entry.object.id, ":", entry.model.version);
  {
    std::lock_guard lock(mu_);
    if (const Value* hit = Find(key)) {
      return std::get<std::shared_ptr<const vision::PlanarModel>>(*hit);
    }
  }
  // Concurrent misses of one key both decode it; the work is wasted but the result is the same.
  absl::StatusOr<std::string> blob = store.ReadBlob(entry.object.id, entry.model.version);
  if (absl::IsNotFound(blob.status())) return nullptr;
  const std::string what =
      absl::StrCat("object ", entry.object.id, " version ", entry.model.version, ": ");
  if (!blob.ok()) {
    return absl::Status(blob.status().code(), what + std::string(blob.status().message()));
  }
  absl::StatusOr<vision::PlanarModel> model = vision::DecodePlanarModel(*blob);
  if (!model.ok()) {
    // A stored model that does not decode is damaged data, not a bad request.
    return absl::DataLossError(what + std::string(model.status().message()));
  }
  auto shared = std::make_shared<const vision::PlanarModel>(*std::move(model));
  Insert(std::move(key), shared, blob->size());
  return shared;
}

const ModelCache::Value* ModelCache::Find(const std::string& key) {
  auto it = index_.find(key);
  if (it == index_.end()) return nullptr;
  lru_.splice(lru_.begin(), lru_, it->second);
  return &it->second->value;
}

void ModelCache::Insert(std::string key, Value value, size_t bytes) {
  if (bytes > capacity_bytes_) return;
  std::lock_guard lock(mu_);
  if (index_.contains(key)) return;  // a concurrent miss got here first
  lru_.push_front(Item{std::move(key), std::move(value), bytes});
  index_.emplace(lru_.front().key, lru_.begin());
  bytes_ += bytes;
  while (bytes_ > capacity_bytes_) {
    bytes_ -= lru_.back().bytes;
    index_.erase(lru_.back().key);
    lru_.pop_back();
  }
}

}  // namespace server

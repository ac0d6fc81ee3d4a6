#include "server/model_cache.h"

namespace server {

ModelCache::ModelCache(size_t capacity_bytes) : capacity_bytes_(capacity_bytes) {}

const ModelCache::Item* ModelCache::FindLocked(const std::string& key) {
  auto it = index_.find(key);
  if (it == index_.end()) return nullptr;
  lru_.splice(lru_.begin(), lru_, it->second);
  return &*it->second;
}

void ModelCache::InsertErased(std::string key, std::shared_ptr<const void> value,
                              const std::type_info& type, size_t bytes) {
  if (bytes > capacity_bytes_) return;
  std::lock_guard lock(mu_);
  if (index_.contains(key)) return;
  lru_.push_front(Item{std::move(key), std::move(value), &type, bytes});
  index_.emplace(lru_.front().key, lru_.begin());
  bytes_ += bytes;
  while (bytes_ > capacity_bytes_) {
    bytes_ -= lru_.back().bytes;
    index_.erase(lru_.back().key);
    lru_.pop_back();
  }
}

}  // namespace server

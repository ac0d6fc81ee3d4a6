#include "server/heap.h"

#include <malloc.h>

#include <algorithm>
#include <cstdlib>
#include <thread>

namespace server {

void ConfigureHeapForServing() {
  mallopt(M_MMAP_THRESHOLD, 64 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  if (std::getenv("MALLOC_ARENA_MAX") == nullptr) {
    mallopt(M_ARENA_MAX, static_cast<int>(std::max(1u, std::thread::hardware_concurrency())));
  }
}

}  // namespace server

#include "server/heap.h"

#include <malloc.h>

#include <cstdio>
#include <cstdlib>
#include <latch>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

namespace {

// The heaps glibc's malloc_info reports: the main arena and one for each arena made since.
int MallocArenas() {
  char* text = nullptr;
  size_t size = 0;
  FILE* out = open_memstream(&text, &size);
  if (out == nullptr) return -1;
  malloc_info(0, out);
  std::fclose(out);
  const std::string info(text, size);
  std::free(text);
  int heaps = 0;
  for (size_t at = info.find("<heap nr="); at != std::string::npos;
       at = info.find("<heap nr=", at + 1)) {
    ++heaps;
  }
  return heaps;
}

// A buffer of a 640x480 RGB frame (900 KiB) comes from the heap, not from a mapping of its own
// that would be handed back to the kernel when freed (glibc's default above 128 KiB).
TEST(ConfigureHeapForServing, KeepsImageBuffersInTheHeap) {
  server::ConfigureHeapForServing();
  const size_t mapped = mallinfo2().hblks;
  void* frame = std::malloc(640 * 480 * 3);
  ASSERT_NE(frame, nullptr);
  EXPECT_EQ(mallinfo2().hblks, mapped);
  std::free(frame);
}

// glibc gives each new thread that allocates an arena of its own, up to 8 a core; with the
// serving settings the threads alive at once share at most one a core.
TEST(ConfigureHeapForServing, CapsMallocArenasAtOneACore) {
  if (std::getenv("MALLOC_ARENA_MAX") != nullptr) {
    GTEST_SKIP() << "MALLOC_ARENA_MAX is set, and the settings leave the choice to it";
  }
  server::ConfigureHeapForServing();
  constexpr int kThreads = 8;
  std::latch allocated(kThreads);
  std::latch counted(1);
  std::vector<std::thread> threads;
  for (int i = 0; i < kThreads; ++i) {
    threads.emplace_back([&] {
      std::vector<char> block(1 << 20, 1);
      allocated.count_down();
      counted.wait();  // alive, and holding its block, until the arenas are counted
    });
  }
  allocated.wait();
  const int arenas = MallocArenas();
  counted.count_down();
  for (std::thread& t : threads) t.join();
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  EXPECT_GE(arenas, 1);
  EXPECT_LE(arenas, cores);
}

}  // namespace

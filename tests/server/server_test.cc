#include "server/server.h"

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

// glibc gives each new thread that allocates an arena of its own, up to 8 a core; after Start
// the threads alive at once share at most one a core.
TEST(RecognitionServerTest, StartCapsMallocArenasAtOneACore) {
  if (std::getenv("MALLOC_ARENA_MAX") != nullptr) {
    GTEST_SKIP() << "MALLOC_ARENA_MAX is set, and Start leaves the choice to it";
  }
  server::ServerOptions options;
  options.address = "127.0.0.1:0";
  options.service.log_rpcs = false;
  absl::StatusOr<std::unique_ptr<server::RecognitionServer>> started =
      server::RecognitionServer::Start(options);
  ASSERT_TRUE(started.ok()) << started.status();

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

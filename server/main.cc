// recognition-server: serves recognition.v1.Recognition over one SQLite model store.
#include <pthread.h>
#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "server/heap.h"
#include "server/server.h"
#include "store/sqlite_model_store.h"

ABSL_FLAG(std::string, address, "0.0.0.0:50051", "host:port to listen on");
ABSL_FLAG(std::string, store, "./recognition.db", "SQLite model store path (created if absent)");
ABSL_FLAG(int, threads, 0,
          "most gRPC worker threads; 0: max-concurrent + max-queue + 4, so light calls never wait "
          "behind heavy ones");
ABSL_FLAG(int64_t, cache_bytes, int64_t{256} << 20,
          "memory for decoded models and catalogue indexes");
ABSL_FLAG(int, max_concurrent, 0,
          "heavy calls (LearnObject, Recognize) running at once; 0: one per hardware thread");
ABSL_FLAG(int, max_queue, 16, "heavy calls waiting for a slot; more are RESOURCE_EXHAUSTED");
ABSL_FLAG(int, max_message_bytes, 64 << 20, "largest request or response message");
ABSL_FLAG(int64_t, max_image_pixels, 40'000'000,
          "largest decoded input image; more is INVALID_ARGUMENT");
ABSL_FLAG(int64_t, max_cloud_points, 5'000'000,
          "most points in an input cloud or 3D file; more is INVALID_ARGUMENT");
ABSL_FLAG(int, shutdown_grace_seconds, 10,
          "on SIGTERM/SIGINT, how long running calls may finish before they are cancelled");
ABSL_FLAG(bool, log_rpcs, true, "log one line per call (method, status, ms) to stderr");

namespace {

// absl flag names are identifiers; the documented spelling uses dashes (--max-concurrent).
void UnderscoreFlagNames(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    char* arg = argv[i];
    if (arg[0] != '-' || arg[1] != '-') continue;
    if (arg[2] == '\0') break;  // "--" ends the flags
    for (char* c = arg + 2; *c != '\0' && *c != '='; ++c) {
      if (*c == '-') *c = '_';
    }
  }
}

int Fail(const char* what, const std::string& message) {
  std::fprintf(stderr, "recognition-server: %s: %s\n", what, message.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  server::ConfigureHeapForServing();
  absl::SetProgramUsageMessage("Serves recognition.v1.Recognition. Flags accept --a-b and --a_b.");
  UnderscoreFlagNames(argc, argv);
  const std::vector<char*> rest = absl::ParseCommandLine(argc, argv);
  if (rest.size() > 1) return Fail("usage", std::string("unexpected argument ") + rest[1]);
  if (absl::GetFlag(FLAGS_max_message_bytes) <= 0 || absl::GetFlag(FLAGS_max_image_pixels) <= 0 ||
      absl::GetFlag(FLAGS_max_cloud_points) <= 0 ||
      absl::GetFlag(FLAGS_cache_bytes) < 0 || absl::GetFlag(FLAGS_max_queue) < 0 ||
      absl::GetFlag(FLAGS_max_concurrent) < 0 || absl::GetFlag(FLAGS_threads) < 0) {
    return Fail("usage",
                "sizes and counts must not be negative, message, pixel and point limits > 0");
  }

  // Block the shutdown signals in every thread (gRPC's too, so it inherits the mask) and take them
  // synchronously below.
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGTERM);
  sigaddset(&signals, SIGINT);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);

  server::ServerOptions options;
  options.address = absl::GetFlag(FLAGS_address);
  options.max_message_bytes = absl::GetFlag(FLAGS_max_message_bytes);
  options.threads = absl::GetFlag(FLAGS_threads);
  options.service.limits.max_image_pixels = absl::GetFlag(FLAGS_max_image_pixels);
  options.service.limits.max_cloud_points = absl::GetFlag(FLAGS_max_cloud_points);
  options.service.cache_bytes = static_cast<size_t>(absl::GetFlag(FLAGS_cache_bytes));
  options.service.max_concurrent = absl::GetFlag(FLAGS_max_concurrent);
  options.service.max_queue = absl::GetFlag(FLAGS_max_queue);
  options.service.log_rpcs = absl::GetFlag(FLAGS_log_rpcs);

  absl::StatusOr<std::unique_ptr<server::RecognitionServer>> server =
      server::RecognitionServer::Start(options);
  if (!server.ok()) return Fail("start", server.status().ToString());
  std::fprintf(stderr, "recognition-server: listening on %s (port %d), opening %s\n",
               options.address.c_str(), (*server)->port(), absl::GetFlag(FLAGS_store).c_str());

  absl::StatusOr<std::unique_ptr<store::ModelStore>> store =
      store::OpenSqliteModelStore(absl::GetFlag(FLAGS_store));
  if (!store.ok()) return Fail("store", store.status().ToString());
  (*server)->AttachStore(std::move(*store));
  std::fprintf(stderr, "recognition-server: serving\n");

  int signal = 0;
  sigwait(&signals, &signal);
  const int grace = std::max(0, absl::GetFlag(FLAGS_shutdown_grace_seconds));
  std::fprintf(stderr, "recognition-server: %s, shutting down (grace %d s)\n", strsignal(signal),
               grace);
  (*server)->Shutdown(std::chrono::system_clock::now() + std::chrono::seconds(grace));
  std::fprintf(stderr, "recognition-server: stopped\n");
  return 0;
}

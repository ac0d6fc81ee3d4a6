// The embedded default model store: one SQLite database file, shared by every server process on the host.
#ifndef RECOGNITION_STORE_SQLITE_MODEL_STORE_H_
#define RECOGNITION_STORE_SQLITE_MODEL_STORE_H_

#include <cstddef>
#include <memory>
#include <string>

#include "absl/status/statusor.h"
#include "store/model_store.h"

namespace store {

struct SqliteOptions {
  // How long a writer waits for another process's write transaction before giving up (UNAVAILABLE).
  int busy_timeout_ms = 10000;
  // Model blobs are split into chunks of this many bytes, each with its own CRC-32.
  size_t chunk_bytes = 1 << 20;
};

// Opens (creating if absent) the database at `path`, runs pending schema migrations in one transaction,
// switches to WAL and runs `PRAGMA quick_check`. FAILED_PRECONDITION if the file is not a database of
// ours, was written by a newer schema, or fails the check; UNAVAILABLE if it cannot be opened.
absl::StatusOr<std::unique_ptr<ModelStore>> OpenSqliteModelStore(const std::string& path,
                                                                 const SqliteOptions& options = {});

}  // namespace store

#endif  // RECOGNITION_STORE_SQLITE_MODEL_STORE_H_

// ModelStore on one SQLite database file in WAL mode.
//
// Schema (version 1, see kMigrations):
//   objects(id, name, kind, created_unix_ms, next_version)
//   models(object_id, version, method, parameters, summary, created_unix_ms, blob_bytes, chunk_count)
//   model_chunks(object_id, version, chunk_index, crc32, data)
// Every object has at least one model: writes that would leave an object without one delete it in the
// same transaction, so "object exists" and "object has a version" mean the same thing.
//
// Threads and processes: one connection per ModelStore, behind a mutex. SQLite admits one writer per
// database at a time whatever the number of connections, so a pool would only let reads overlap, and
// reads here are a few indexed lookups or one blob. One connection keeps the connection-wide state
// (open transaction, last_insert_rowid, errmsg) owned by whoever holds the lock.
// Other processes are other connections: writers serialise on BEGIN IMMEDIATE and wait up to the busy
// timeout; readers see a consistent snapshot through WAL.
#include "store/sqlite_model_store.h"

#include <sqlite3.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <iterator>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"

namespace store {
namespace {

// kMigrations[i] takes a database from user_version i to i + 1.
constexpr const char* kMigrations[] = {
    R"sql(
CREATE TABLE objects (
  id INTEGER PRIMARY KEY AUTOINCREMENT,  -- AUTOINCREMENT: ids of deleted objects are never handed out again
  name TEXT NOT NULL UNIQUE,
  kind TEXT NOT NULL,
  created_unix_ms INTEGER NOT NULL,
  next_version INTEGER NOT NULL  -- survives deletes, so versions are never reused
);
CREATE TABLE models (
  object_id INTEGER NOT NULL REFERENCES objects(id) ON DELETE CASCADE,
  version INTEGER NOT NULL,
  method TEXT NOT NULL,
  parameters TEXT NOT NULL,
  summary TEXT NOT NULL,
  created_unix_ms INTEGER NOT NULL,
  blob_bytes INTEGER NOT NULL,
  chunk_count INTEGER NOT NULL,
  PRIMARY KEY (object_id, version)
) WITHOUT ROWID;
-- A rowid table: SQLite advises against WITHOUT ROWID for rows as large as these.
CREATE TABLE model_chunks (
  object_id INTEGER NOT NULL,
  version INTEGER NOT NULL,
  chunk_index INTEGER NOT NULL,
  crc32 INTEGER NOT NULL,
  data BLOB NOT NULL,
  PRIMARY KEY (object_id, version, chunk_index),
  FOREIGN KEY (object_id, version) REFERENCES models(object_id, version) ON DELETE CASCADE
);
)sql",
};
constexpr int kSchemaVersion = static_cast<int>(std::size(kMigrations));

// Marks the file as ours ('RCGN'), so another application's SQLite file is refused, not migrated.
constexpr int64_t kApplicationId = 0x5243474E;

// Chunks are up to a MiB; bigger pages mean fewer overflow pages per chunk. Applies to new files only,
// and only if set before the switch to WAL.
constexpr int kPageSize = 16384;

constexpr std::array<uint32_t, 256> MakeCrc32Table() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int bit = 0; bit < 8; ++bit) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}
constexpr std::array<uint32_t, 256> kCrc32Table = MakeCrc32Table();

// The CRC-32 of zlib, gzip and PNG, so stored checksums can be checked with any tool.
uint32_t Crc32(std::string_view data) {
  uint32_t c = 0xFFFFFFFFu;
  for (unsigned char byte : data) c = kCrc32Table[(c ^ byte) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

// Debian builds Abseil with its own string_view, to which std::string_view does not convert.
absl::string_view ToAbsl(std::string_view s) { return absl::string_view(s.data(), s.size()); }

int64_t NowUnixMs() {
  using namespace std::chrono;
  return duration_cast<milliseconds>(system_clock::now().time_since_epoch()).count();
}

// Object ids are the decimal INTEGER primary key, written canonically; any other string names no
// object, so it is NOT_FOUND rather than a parse error.
std::optional<int64_t> ParseObjectId(std::string_view id) {
  if (id.empty() || id.size() > 19 || id[0] == '0') return std::nullopt;
  for (char c : id) {
    if (!absl::ascii_isdigit(static_cast<unsigned char>(c))) return std::nullopt;
  }
  int64_t value;
  if (!absl::SimpleAtoi(ToAbsl(id), &value)) return std::nullopt;
  return value;
}

absl::StatusCode CodeFor(int rc) {
  switch (rc & 0xFF) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
    case SQLITE_CANTOPEN:
    case SQLITE_IOERR:
      return absl::StatusCode::kUnavailable;
    case SQLITE_NOTADB:
      return absl::StatusCode::kFailedPrecondition;
    case SQLITE_CORRUPT:
      return absl::StatusCode::kDataLoss;
    case SQLITE_FULL:
    case SQLITE_TOOBIG:
    case SQLITE_NOMEM:
      return absl::StatusCode::kResourceExhausted;
    case SQLITE_READONLY:
    case SQLITE_PERM:
      return absl::StatusCode::kPermissionDenied;
    case SQLITE_CONSTRAINT:
      return rc == SQLITE_CONSTRAINT_UNIQUE || rc == SQLITE_CONSTRAINT_PRIMARYKEY
                 ? absl::StatusCode::kAlreadyExists
                 : absl::StatusCode::kInternal;
    default:
      return absl::StatusCode::kInternal;
  }
}

// A prepared statement, finalized on destruction.
class Statement {
 public:
  explicit Statement(sqlite3_stmt* stmt) : stmt_(stmt) {}
  Statement(Statement&& other) noexcept
      : stmt_(std::exchange(other.stmt_, nullptr)), bind_rc_(other.bind_rc_) {}
  Statement& operator=(Statement&&) = delete;
  ~Statement() { sqlite3_finalize(stmt_); }

  // A failed bind (SQLITE_TOOBIG, in practice) is reported by the next Step().
  Statement& Bind(int index, int64_t value) {
    Note(sqlite3_bind_int64(stmt_, index, value));
    return *this;
  }
  Statement& BindText(int index, std::string_view text) {
    Note(sqlite3_bind_text64(stmt_, index, text.data(), text.size(), SQLITE_STATIC, SQLITE_UTF8));
    return *this;
  }
  Statement& BindBlob(int index, std::string_view bytes) {
    Note(sqlite3_bind_blob64(stmt_, index, bytes.data(), bytes.size(), SQLITE_STATIC));
    return *this;
  }

  // SQLITE_ROW, SQLITE_DONE or an error code.
  int Step() { return bind_rc_ != SQLITE_OK ? bind_rc_ : sqlite3_step(stmt_); }
  // Makes the statement runnable again; bindings stay.
  void Reset() { sqlite3_reset(stmt_); }

  int64_t Int(int column) const { return sqlite3_column_int64(stmt_, column); }
  std::string Text(int column) const { return std::string(Blob(column)); }
  std::string_view Blob(int column) const {
    const void* data = sqlite3_column_blob(stmt_, column);
    return data == nullptr
               ? std::string_view()
               : std::string_view(static_cast<const char*>(data), sqlite3_column_bytes(stmt_, column));
  }

 private:
  void Note(int rc) {
    if (bind_rc_ == SQLITE_OK) bind_rc_ = rc;
  }

  sqlite3_stmt* stmt_;
  int bind_rc_ = SQLITE_OK;
};

// One sqlite3 handle and the path it was opened with, for messages. Not thread-safe.
class Connection {
 public:
  Connection(sqlite3* db, std::string path) : db_(db), path_(std::move(path)) {}
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;
  ~Connection() { sqlite3_close_v2(db_); }

  sqlite3* db() const { return db_; }
  const std::string& path() const { return path_; }

  // `doing` says what failed, e.g. "creating object 'mug'".
  absl::Status Error(int rc, absl::string_view doing) const {
    std::string message = absl::StrCat(path_, ": ", doing, ": ", sqlite3_errmsg(db_));
    if ((rc & 0xFF) == SQLITE_BUSY) absl::StrAppend(&message, " (another writer held the lock too long)");
    return absl::Status(CodeFor(rc), message);
  }

  absl::StatusOr<Statement> Prepare(absl::string_view sql) const {
    sqlite3_stmt* stmt = nullptr;
    int rc = sqlite3_prepare_v2(db_, sql.data(), static_cast<int>(sql.size()), &stmt, nullptr);
    if (rc != SQLITE_OK) return Error(rc, absl::StrCat("preparing \"", sql, "\""));
    return Statement(stmt);
  }

  // Runs `sql`, which may hold several statements and returns no rows.
  absl::Status Exec(const std::string& sql, absl::string_view doing) const {
    int rc = sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, nullptr);
    return rc == SQLITE_OK ? absl::OkStatus() : Error(rc, doing);
  }

  // The first column of the first row of `sql`.
  absl::StatusOr<std::string> QueryText(absl::string_view sql) const {
    absl::StatusOr<Statement> stmt = Prepare(sql);
    if (!stmt.ok()) return stmt.status();
    int rc = stmt->Step();
    if (rc != SQLITE_ROW) return Error(rc, absl::StrCat("running \"", sql, "\""));
    return stmt->Text(0);
  }

  // Number of rows the last INSERT, UPDATE or DELETE changed.
  int Changes() const { return sqlite3_changes(db_); }

 private:
  sqlite3* const db_;
  const std::string path_;
};

// Rolls back unless committed, so an early return leaves the database as it was.
class Transaction {
 public:
  explicit Transaction(const Connection& conn) : conn_(conn) {}
  Transaction(const Transaction&) = delete;
  Transaction& operator=(const Transaction&) = delete;
  ~Transaction() {
    // Some errors (SQLITE_FULL, SQLITE_IOERR) roll back by themselves; autocommit then says so.
    if (open_ && !sqlite3_get_autocommit(conn_.db())) {
      sqlite3_exec(conn_.db(), "ROLLBACK", nullptr, nullptr, nullptr);
    }
  }

  // Takes the write lock at once: a deferred transaction that reads and then writes fails with
  // SQLITE_BUSY, without waiting, if another connection committed in between.
  absl::Status BeginWrite() { return Begin("BEGIN IMMEDIATE"); }
  // Gives several statements one snapshot.
  absl::Status BeginRead() { return Begin("BEGIN"); }

  absl::Status Commit() {
    absl::Status status = conn_.Exec("COMMIT", "committing");
    if (status.ok()) open_ = false;
    return status;
  }

 private:
  absl::Status Begin(const char* sql) {
    absl::Status status = conn_.Exec(sql, "starting a transaction");
    open_ = status.ok();
    return status;
  }

  const Connection& conn_;
  bool open_ = false;
};

constexpr char kObjectColumns[] =
    "o.id, o.name, o.kind, o.created_unix_ms, "
    "(SELECT MAX(version) FROM models WHERE object_id = o.id)";
constexpr char kModelColumns[] =
    "m.object_id, m.version, m.method, m.parameters, m.summary, m.created_unix_ms, m.blob_bytes";
constexpr int kObjectColumnCount = 5;

// Reads kObjectColumns starting at column `first`.
ObjectRecord ReadObject(const Statement& stmt, int first) {
  ObjectRecord object;
  object.id = absl::StrCat(stmt.Int(first));
  object.name = stmt.Text(first + 1);
  object.kind = stmt.Text(first + 2);
  object.created_unix_ms = stmt.Int(first + 3);
  object.latest_version = static_cast<uint32_t>(stmt.Int(first + 4));
  return object;
}

// Reads kModelColumns starting at column `first`.
ModelRecord ReadModel(const Statement& stmt, int first) {
  ModelRecord model;
  model.object_id = absl::StrCat(stmt.Int(first));
  model.version = static_cast<uint32_t>(stmt.Int(first + 1));
  model.method = stmt.Text(first + 2);
  model.parameters = stmt.Text(first + 3);
  model.summary = stmt.Text(first + 4);
  model.created_unix_ms = stmt.Int(first + 5);
  model.blob_bytes = static_cast<uint64_t>(stmt.Int(first + 6));
  return model;
}

class SqliteModelStore final : public ModelStore {
 public:
  SqliteModelStore(sqlite3* db, const std::string& path, const SqliteOptions& options)
      : options_(options), conn_(db, path) {}

  // Configures the connection, migrates the schema and checks the file. Called once, before sharing.
  absl::Status Init();

  absl::StatusOr<ModelRecord> CreateObject(std::string_view name, std::string_view kind,
                                           const NewModel& model) override;
  absl::StatusOr<ModelRecord> AddVersion(std::string_view object_id, const NewModel& model) override;
  absl::StatusOr<ObjectRecord> GetObject(std::string_view object_id) override;
  absl::StatusOr<ObjectRecord> FindObjectByName(std::string_view name) override;
  absl::StatusOr<std::vector<ObjectRecord>> ListObjects(std::string_view after_id, size_t limit) override;
  absl::StatusOr<std::vector<ModelRecord>> ListVersions(std::string_view object_id) override;
  absl::StatusOr<std::vector<CatalogueEntry>> Catalogue() override;
  absl::StatusOr<std::string> ReadBlob(std::string_view object_id, uint32_t version) override;
  absl::StatusOr<uint32_t> Delete(std::string_view object_id, uint32_t version) override;

 private:
  absl::Status NoObject(std::string_view object_id) const {
    return absl::NotFoundError(absl::StrCat(conn_.path(), ": no object with id '", ToAbsl(object_id), "'"));
  }
  absl::Status NoVersion(int64_t object_id, uint32_t version) const {
    return absl::NotFoundError(
        absl::StrCat(conn_.path(), ": object ", object_id, " has no version ", version));
  }
  absl::Status BlobLost(int64_t object_id, uint32_t version, absl::string_view what) const {
    return absl::DataLossError(
        absl::StrCat(conn_.path(), ": blob of object ", object_id, " version ", version, ": ", what));
  }

  // The schema version of the file; FAILED_PRECONDITION if the file is not ours or is newer.
  absl::StatusOr<int> SchemaVersion() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // The switch needs a moment's exclusive lock, for which SQLite does not call the busy handler; two
  // processes opening a new file at once meet here, so this retries until the busy timeout.
  absl::Status SwitchToWal() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status Migrate() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  absl::Status QuickCheck() ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  // Inside a write transaction: stores `model` as `version` of `object_id`, chunked.
  absl::StatusOr<ModelRecord> InsertModel(int64_t object_id, uint32_t version, const NewModel& model,
                                          int64_t now_ms) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Runs `stmt`, which selects kObjectColumns of at most one object found by `key`.
  absl::StatusOr<ObjectRecord> OneObject(Statement& stmt, absl::string_view key)
      ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);
  // Number of versions `object_id` has; 0 if there is no such object.
  absl::StatusOr<int64_t> CountVersions(int64_t object_id) ABSL_EXCLUSIVE_LOCKS_REQUIRED(mu_);

  const SqliteOptions options_;
  absl::Mutex mu_;
  const Connection conn_ ABSL_GUARDED_BY(mu_);
};

absl::Status SqliteModelStore::Init() {
  absl::MutexLock lock(&mu_);
  sqlite3_extended_result_codes(conn_.db(), 1);
  sqlite3_busy_timeout(conn_.db(), options_.busy_timeout_ms);
  absl::Status status = conn_.Exec("PRAGMA foreign_keys = ON", "enabling foreign keys");
  if (!status.ok()) return status;
  // Before anything writes, so a foreign or newer file is refused untouched.
  absl::StatusOr<int> version = SchemaVersion();
  if (!version.ok()) return version.status();

  status = conn_.Exec(absl::StrCat("PRAGMA page_size = ", kPageSize), "setting the page size");
  if (!status.ok()) return status;
  status = SwitchToWal();
  if (!status.ok()) return status;
  if (*version < kSchemaVersion) {
    status = Migrate();
    if (!status.ok()) return status;
  }
  return QuickCheck();
}

absl::StatusOr<int> SqliteModelStore::SchemaVersion() {
  // One statement, so one snapshot: another process may be migrating the file right now.
  absl::StatusOr<Statement> stmt = conn_.Prepare(
      "SELECT (SELECT application_id FROM pragma_application_id), "
      "(SELECT user_version FROM pragma_user_version), (SELECT COUNT(*) FROM sqlite_schema)");
  const int rc = stmt.ok() ? stmt->Step() : sqlite3_errcode(conn_.db());
  // The first read of the file, so where a file that is not a database shows.
  if ((rc & 0xFF) == SQLITE_NOTADB) {
    return absl::FailedPreconditionError(absl::StrCat(conn_.path(), " is not a SQLite database"));
  }
  if (!stmt.ok()) return stmt.status();
  if (rc != SQLITE_ROW) return conn_.Error(rc, "reading the schema version");
  const int64_t application_id = stmt->Int(0);
  const int64_t version = stmt->Int(1);
  const int64_t schema_entries = stmt->Int(2);
  if (application_id != kApplicationId) {
    if (application_id == 0 && version == 0 && schema_entries == 0) return 0;  // a new file
    return absl::FailedPreconditionError(
        absl::StrCat(conn_.path(), " is a SQLite database but not a model store (application_id ",
                     application_id, ", user_version ", version, ")"));
  }
  if (version > kSchemaVersion) {
    return absl::FailedPreconditionError(absl::StrCat(conn_.path(), " has schema version ", version,
                                                      ", newer than this build knows (", kSchemaVersion,
                                                      "); upgrade the server"));
  }
  return static_cast<int>(version);
}

absl::Status SqliteModelStore::SwitchToWal() {
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::milliseconds(options_.busy_timeout_ms);
  for (;;) {
    absl::StatusOr<Statement> stmt = conn_.Prepare("PRAGMA journal_mode = WAL");
    if (!stmt.ok()) return stmt.status();
    const int rc = stmt->Step();
    if (rc == SQLITE_ROW) {
      const std::string mode = stmt->Text(0);
      if (mode == "wal") return absl::OkStatus();
      return absl::FailedPreconditionError(
          absl::StrCat(conn_.path(), ": cannot switch to WAL, journal_mode stays '", mode, "'"));
    }
    if ((rc & 0xFF) != SQLITE_BUSY || std::chrono::steady_clock::now() >= deadline) {
      return conn_.Error(rc, "switching to WAL");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

absl::Status SqliteModelStore::Migrate() {
  Transaction txn(conn_);
  absl::Status status = txn.BeginWrite();
  if (!status.ok()) return status;
  // Another process may have migrated while this one waited for the lock.
  absl::StatusOr<int> version = SchemaVersion();
  if (!version.ok()) return version.status();
  for (int v = *version; v < kSchemaVersion; ++v) {
    status = conn_.Exec(kMigrations[v], absl::StrCat("migrating schema to version ", v + 1));
    if (!status.ok()) return status;
  }
  status = conn_.Exec(
      absl::StrCat("PRAGMA application_id = ", kApplicationId, "; PRAGMA user_version = ", kSchemaVersion),
      "recording the schema version");
  if (!status.ok()) return status;
  return txn.Commit();
}

absl::Status SqliteModelStore::QuickCheck() {
  absl::StatusOr<std::string> result = conn_.QueryText("PRAGMA quick_check");
  if (!result.ok()) return result.status();
  if (*result != "ok") {
    return absl::FailedPreconditionError(absl::StrCat(conn_.path(), " fails PRAGMA quick_check: ", *result));
  }
  return absl::OkStatus();
}

absl::StatusOr<ModelRecord> SqliteModelStore::InsertModel(int64_t object_id, uint32_t version,
                                                          const NewModel& model, int64_t now_ms) {
  const std::string_view blob = model.blob;
  const size_t chunk_bytes = options_.chunk_bytes;
  const size_t chunk_count = blob.size() / chunk_bytes + (blob.size() % chunk_bytes != 0);
  const std::string doing = absl::StrCat("storing version ", version, " of object ", object_id);

  absl::StatusOr<Statement> insert_model = conn_.Prepare(
      "INSERT INTO models (object_id, version, method, parameters, summary, created_unix_ms, "
      "blob_bytes, chunk_count) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)");
  if (!insert_model.ok()) return insert_model.status();
  insert_model->Bind(1, object_id)
      .Bind(2, version)
      .BindText(3, model.method)
      .BindText(4, model.parameters)
      .BindText(5, model.summary)
      .Bind(6, now_ms)
      .Bind(7, static_cast<int64_t>(blob.size()))
      .Bind(8, static_cast<int64_t>(chunk_count));
  int rc = insert_model->Step();
  if (rc != SQLITE_DONE) return conn_.Error(rc, doing);

  absl::StatusOr<Statement> insert_chunk = conn_.Prepare(
      "INSERT INTO model_chunks (object_id, version, chunk_index, crc32, data) "
      "VALUES (?1, ?2, ?3, ?4, ?5)");
  if (!insert_chunk.ok()) return insert_chunk.status();
  insert_chunk->Bind(1, object_id).Bind(2, version);
  for (size_t i = 0; i < chunk_count; ++i) {
    std::string_view chunk = blob.substr(i * chunk_bytes, chunk_bytes);
    insert_chunk->Reset();
    insert_chunk->Bind(3, static_cast<int64_t>(i)).Bind(4, Crc32(chunk)).BindBlob(5, chunk);
    rc = insert_chunk->Step();
    if (rc != SQLITE_DONE) return conn_.Error(rc, absl::StrCat(doing, ", chunk ", i));
  }

  ModelRecord record;
  record.object_id = absl::StrCat(object_id);
  record.version = version;
  record.method = model.method;
  record.parameters = model.parameters;
  record.summary = model.summary;
  record.created_unix_ms = now_ms;
  record.blob_bytes = blob.size();
  return record;
}

absl::StatusOr<ModelRecord> SqliteModelStore::CreateObject(std::string_view name, std::string_view kind,
                                                           const NewModel& model) {
  absl::MutexLock lock(&mu_);
  Transaction txn(conn_);
  absl::Status status = txn.BeginWrite();
  if (!status.ok()) return status;

  absl::StatusOr<Statement> find = conn_.Prepare("SELECT id FROM objects WHERE name = ?1");
  if (!find.ok()) return find.status();
  find->BindText(1, name);
  int rc = find->Step();
  if (rc == SQLITE_ROW) {
    return absl::AlreadyExistsError(absl::StrCat(conn_.path(), ": an object named '", ToAbsl(name),
                                                 "' already exists (id ", find->Int(0), ")"));
  }
  if (rc != SQLITE_DONE) return conn_.Error(rc, absl::StrCat("looking up object '", ToAbsl(name), "'"));

  const int64_t now_ms = NowUnixMs();
  absl::StatusOr<Statement> insert =
      conn_.Prepare("INSERT INTO objects (name, kind, created_unix_ms, next_version) VALUES (?1, ?2, ?3, 2)");
  if (!insert.ok()) return insert.status();
  insert->BindText(1, name).BindText(2, kind).Bind(3, now_ms);
  rc = insert->Step();
  if (rc != SQLITE_DONE) return conn_.Error(rc, absl::StrCat("creating object '", ToAbsl(name), "'"));
  const int64_t object_id = sqlite3_last_insert_rowid(conn_.db());

  absl::StatusOr<ModelRecord> record = InsertModel(object_id, 1, model, now_ms);
  if (!record.ok()) return record.status();
  status = txn.Commit();
  if (!status.ok()) return status;
  return record;
}

absl::StatusOr<ModelRecord> SqliteModelStore::AddVersion(std::string_view object_id, const NewModel& model) {
  std::optional<int64_t> id = ParseObjectId(object_id);
  if (!id) return NoObject(object_id);
  absl::MutexLock lock(&mu_);
  Transaction txn(conn_);
  absl::Status status = txn.BeginWrite();
  if (!status.ok()) return status;

  const std::string doing = absl::StrCat("numbering a new version of object ", *id);
  absl::StatusOr<Statement> next = conn_.Prepare("SELECT next_version FROM objects WHERE id = ?1");
  if (!next.ok()) return next.status();
  next->Bind(1, *id);
  int rc = next->Step();
  if (rc == SQLITE_DONE) return NoObject(object_id);
  if (rc != SQLITE_ROW) return conn_.Error(rc, doing);
  const auto version = static_cast<uint32_t>(next->Int(0));

  absl::StatusOr<Statement> bump =
      conn_.Prepare("UPDATE objects SET next_version = next_version + 1 WHERE id = ?1");
  if (!bump.ok()) return bump.status();
  bump->Bind(1, *id);
  rc = bump->Step();
  if (rc != SQLITE_DONE) return conn_.Error(rc, doing);

  absl::StatusOr<ModelRecord> record = InsertModel(*id, version, model, NowUnixMs());
  if (!record.ok()) return record.status();
  status = txn.Commit();
  if (!status.ok()) return status;
  return record;
}

absl::StatusOr<ObjectRecord> SqliteModelStore::OneObject(Statement& stmt, absl::string_view key) {
  int rc = stmt.Step();
  if (rc == SQLITE_ROW) return ReadObject(stmt, 0);
  if (rc == SQLITE_DONE) return absl::NotFoundError(absl::StrCat(conn_.path(), ": no object with ", key));
  return conn_.Error(rc, absl::StrCat("looking up the object with ", key));
}

absl::StatusOr<ObjectRecord> SqliteModelStore::GetObject(std::string_view object_id) {
  std::optional<int64_t> id = ParseObjectId(object_id);
  if (!id) return NoObject(object_id);
  absl::MutexLock lock(&mu_);
  absl::StatusOr<Statement> stmt =
      conn_.Prepare(absl::StrCat("SELECT ", kObjectColumns, " FROM objects o WHERE o.id = ?1"));
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, *id);
  return OneObject(*stmt, absl::StrCat("id '", *id, "'"));
}

absl::StatusOr<ObjectRecord> SqliteModelStore::FindObjectByName(std::string_view name) {
  absl::MutexLock lock(&mu_);
  absl::StatusOr<Statement> stmt =
      conn_.Prepare(absl::StrCat("SELECT ", kObjectColumns, " FROM objects o WHERE o.name = ?1"));
  if (!stmt.ok()) return stmt.status();
  stmt->BindText(1, name);
  return OneObject(*stmt, absl::StrCat("name '", ToAbsl(name), "'"));
}

absl::StatusOr<std::vector<ObjectRecord>> SqliteModelStore::ListObjects(std::string_view after_id,
                                                                        size_t limit) {
  int64_t after = 0;
  if (!after_id.empty()) {
    std::optional<int64_t> id = ParseObjectId(after_id);
    if (!id) return NoObject(after_id);
    after = *id;
  }
  absl::MutexLock lock(&mu_);
  absl::StatusOr<Statement> stmt = conn_.Prepare(
      absl::StrCat("SELECT ", kObjectColumns, " FROM objects o WHERE o.id > ?1 ORDER BY o.id LIMIT ?2"));
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, after).Bind(
      2, static_cast<int64_t>(std::min<size_t>(limit, std::numeric_limits<int64_t>::max())));
  std::vector<ObjectRecord> objects;
  int rc;
  while ((rc = stmt->Step()) == SQLITE_ROW) objects.push_back(ReadObject(*stmt, 0));
  if (rc != SQLITE_DONE) return conn_.Error(rc, "listing objects");
  return objects;
}

absl::StatusOr<int64_t> SqliteModelStore::CountVersions(int64_t object_id) {
  absl::StatusOr<Statement> stmt = conn_.Prepare("SELECT COUNT(*) FROM models WHERE object_id = ?1");
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, object_id);
  int rc = stmt->Step();
  if (rc != SQLITE_ROW) return conn_.Error(rc, absl::StrCat("counting versions of object ", object_id));
  return stmt->Int(0);
}

absl::StatusOr<std::vector<ModelRecord>> SqliteModelStore::ListVersions(std::string_view object_id) {
  std::optional<int64_t> id = ParseObjectId(object_id);
  if (!id) return NoObject(object_id);
  absl::MutexLock lock(&mu_);
  absl::StatusOr<Statement> stmt = conn_.Prepare(
      absl::StrCat("SELECT ", kModelColumns, " FROM models m WHERE m.object_id = ?1 ORDER BY m.version"));
  if (!stmt.ok()) return stmt.status();
  stmt->Bind(1, *id);
  std::vector<ModelRecord> models;
  int rc;
  while ((rc = stmt->Step()) == SQLITE_ROW) models.push_back(ReadModel(*stmt, 0));
  if (rc != SQLITE_DONE) return conn_.Error(rc, absl::StrCat("listing versions of object ", *id));
  // Every object has a version, so none means no object.
  if (models.empty()) return NoObject(object_id);
  return models;
}

absl::StatusOr<std::vector<CatalogueEntry>> SqliteModelStore::Catalogue() {
  absl::MutexLock lock(&mu_);
  absl::StatusOr<Statement> stmt =
      conn_.Prepare(absl::StrCat("SELECT o.id, o.name, o.kind, o.created_unix_ms, m.version, ", kModelColumns,
                                 " FROM objects o JOIN models m ON m.object_id = o.id"
                                 " WHERE m.version = (SELECT MAX(version) FROM models WHERE object_id = o.id)"
                                 " ORDER BY o.id"));
  if (!stmt.ok()) return stmt.status();
  std::vector<CatalogueEntry> entries;
  int rc;
  while ((rc = stmt->Step()) == SQLITE_ROW) {
    entries.push_back({ReadObject(*stmt, 0), ReadModel(*stmt, kObjectColumnCount)});
  }
  if (rc != SQLITE_DONE) return conn_.Error(rc, "reading the catalogue");
  return entries;
}

absl::StatusOr<std::string> SqliteModelStore::ReadBlob(std::string_view object_id, uint32_t version) {
  std::optional<int64_t> id = ParseObjectId(object_id);
  if (!id) return NoObject(object_id);
  absl::MutexLock lock(&mu_);
  // One snapshot: a concurrent delete must not look like missing chunks.
  Transaction txn(conn_);
  absl::Status status = txn.BeginRead();
  if (!status.ok()) return status;
  const std::string doing = absl::StrCat("reading version ", version, " of object ", *id);

  absl::StatusOr<Statement> model =
      conn_.Prepare("SELECT blob_bytes, chunk_count FROM models WHERE object_id = ?1 AND version = ?2");
  if (!model.ok()) return model.status();
  model->Bind(1, *id).Bind(2, version);
  int rc = model->Step();
  if (rc == SQLITE_DONE) return NoVersion(*id, version);
  if (rc != SQLITE_ROW) return conn_.Error(rc, doing);
  const int64_t blob_bytes = model->Int(0);
  const int64_t chunk_count = model->Int(1);

  absl::StatusOr<Statement> chunks = conn_.Prepare(
      "SELECT chunk_index, crc32, data FROM model_chunks WHERE object_id = ?1 AND version = ?2 "
      "ORDER BY chunk_index");
  if (!chunks.ok()) return chunks.status();
  chunks->Bind(1, *id).Bind(2, version);
  std::string blob;
  int64_t expected_index = 0;
  while ((rc = chunks->Step()) == SQLITE_ROW) {
    const int64_t index = chunks->Int(0);
    if (index != expected_index) {
      return BlobLost(*id, version, absl::StrCat("chunk ", expected_index, " is missing"));
    }
    std::string_view data = chunks->Blob(2);
    const uint32_t computed = Crc32(data);
    const auto stored = static_cast<uint32_t>(chunks->Int(1));
    if (computed != stored) {
      return BlobLost(*id, version,
                      absl::StrCat("chunk ", index, " fails its CRC-32 (stored ", absl::Hex(stored),
                                   ", computed ", absl::Hex(computed), ")"));
    }
    blob.append(data);
    ++expected_index;
  }
  if (rc != SQLITE_DONE) return conn_.Error(rc, doing);
  if (expected_index != chunk_count) {
    return BlobLost(*id, version, absl::StrCat(expected_index, " chunks stored, ", chunk_count, " expected"));
  }
  if (static_cast<int64_t>(blob.size()) != blob_bytes) {
    return BlobLost(*id, version, absl::StrCat(blob.size(), " bytes stored, ", blob_bytes, " expected"));
  }
  status = txn.Commit();
  if (!status.ok()) return status;
  return blob;
}

absl::StatusOr<uint32_t> SqliteModelStore::Delete(std::string_view object_id, uint32_t version) {
  std::optional<int64_t> id = ParseObjectId(object_id);
  if (!id) return NoObject(object_id);
  absl::MutexLock lock(&mu_);
  Transaction txn(conn_);
  absl::Status status = txn.BeginWrite();
  if (!status.ok()) return status;
  const std::string doing = absl::StrCat("deleting from object ", *id);

  absl::StatusOr<int64_t> versions = CountVersions(*id);
  if (!versions.ok()) return versions.status();
  if (*versions == 0) return NoObject(object_id);

  uint32_t deleted;
  bool delete_object;
  if (version == 0) {
    deleted = static_cast<uint32_t>(*versions);
    delete_object = true;
  } else {
    absl::StatusOr<Statement> stmt =
        conn_.Prepare("DELETE FROM models WHERE object_id = ?1 AND version = ?2");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, *id).Bind(2, version);
    int rc = stmt->Step();
    if (rc != SQLITE_DONE) return conn_.Error(rc, doing);
    if (conn_.Changes() == 0) return NoVersion(*id, version);
    deleted = 1;
    delete_object = *versions == 1;
  }
  if (delete_object) {
    // Cascades to models and model_chunks.
    absl::StatusOr<Statement> stmt = conn_.Prepare("DELETE FROM objects WHERE id = ?1");
    if (!stmt.ok()) return stmt.status();
    stmt->Bind(1, *id);
    int rc = stmt->Step();
    if (rc != SQLITE_DONE) return conn_.Error(rc, doing);
  }
  status = txn.Commit();
  if (!status.ok()) return status;
  return deleted;
}

}  // namespace

absl::StatusOr<std::unique_ptr<ModelStore>> OpenSqliteModelStore(const std::string& path,
                                                                 const SqliteOptions& options) {
  if (options.chunk_bytes == 0) {
    return absl::InvalidArgumentError(absl::StrCat(path, ": chunk_bytes must be positive"));
  }
  sqlite3* db = nullptr;
  const int rc = sqlite3_open_v2(path.c_str(), &db,
                                 SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, nullptr);
  // The store owns the handle from here on, even a failed one: sqlite3_open_v2 wants it closed.
  auto store = std::make_unique<SqliteModelStore>(db, path, options);
  if (rc != SQLITE_OK) {
    return absl::UnavailableError(
        absl::StrCat("cannot open ", path, ": ", db != nullptr ? sqlite3_errmsg(db) : sqlite3_errstr(rc)));
  }
  absl::Status status = store->Init();
  // A corrupt file at open is the file's fault, not one call's lost data.
  if (status.code() == absl::StatusCode::kDataLoss) {
    return absl::FailedPreconditionError(status.message());
  }
  if (!status.ok()) return status;
  return store;
}

}  // namespace store

#include "store/sqlite_model_store.h"

#include <signal.h>
#include <sqlite3.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "gmock/gmock.h"
#include "gtest/gtest.h"

namespace store {
namespace {

using ::testing::ElementsAre;
using ::testing::HasSubstr;

std::string RandomBytes(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::string bytes(n, '\0');
  for (char& c : bytes) c = static_cast<char>(rng());
  return bytes;
}

NewModel Model(std::string blob, std::string summary = "features=3") {
  return NewModel{"zernike/1", "order=8", std::move(summary), std::move(blob)};
}

// Statements run on the file directly, beside the store, to inspect or damage what it wrote.
class RawDb {
 public:
  explicit RawDb(const std::string& path) {
    EXPECT_EQ(sqlite3_open(path.c_str(), &db_), SQLITE_OK);
    sqlite3_busy_timeout(db_, 10000);
  }
  ~RawDb() { sqlite3_close(db_); }

  void Exec(const std::string& sql) {
    char* error = nullptr;
    EXPECT_EQ(sqlite3_exec(db_, sql.c_str(), nullptr, nullptr, &error), SQLITE_OK) << sql << ": " << error;
    sqlite3_free(error);
  }
  std::string QueryText(const std::string& sql) {
    sqlite3_stmt* stmt = nullptr;
    EXPECT_EQ(sqlite3_prepare_v2(db_, sql.c_str(), -1, &stmt, nullptr), SQLITE_OK) << sql;
    std::string text;
    if (sqlite3_step(stmt) == SQLITE_ROW) {
      text.assign(static_cast<const char*>(sqlite3_column_blob(stmt, 0)), sqlite3_column_bytes(stmt, 0));
    }
    sqlite3_finalize(stmt);
    return text;
  }
  int64_t QueryInt(const std::string& sql) { return std::stoll(QueryText(sql)); }
  // Replaces the data of one chunk with `data`.
  void SetChunk(const std::string& object_id, uint32_t version, int chunk, const std::string& data) {
    sqlite3_stmt* stmt = nullptr;
    ASSERT_EQ(sqlite3_prepare_v2(db_,
                                 "UPDATE model_chunks SET data = ?1 WHERE object_id = ?2 AND version = ?3 "
                                 "AND chunk_index = ?4",
                                 -1, &stmt, nullptr),
              SQLITE_OK);
    sqlite3_bind_blob(stmt, 1, data.data(), static_cast<int>(data.size()), SQLITE_TRANSIENT);
    sqlite3_bind_int64(stmt, 2, std::stoll(object_id));
    sqlite3_bind_int(stmt, 3, version);
    sqlite3_bind_int(stmt, 4, chunk);
    EXPECT_EQ(sqlite3_step(stmt), SQLITE_DONE);
    EXPECT_EQ(sqlite3_changes(db_), 1);
    sqlite3_finalize(stmt);
  }

 private:
  sqlite3* db_ = nullptr;
};

class SqliteModelStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string dir_template = testing::TempDir() + "/sqlite_store_XXXXXX";
    ASSERT_NE(mkdtemp(dir_template.data()), nullptr);
    dir_ = dir_template;
    path_ = dir_ + "/models.db";
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::unique_ptr<ModelStore> Open(const SqliteOptions& options = {}) {
    absl::StatusOr<std::unique_ptr<ModelStore>> store = OpenSqliteModelStore(path_, options);
    EXPECT_TRUE(store.ok()) << store.status();
    return store.ok() ? std::move(*store) : nullptr;
  }

  std::string dir_;
  std::string path_;
};

TEST_F(SqliteModelStoreTest, RoundTrip) {
  auto store = Open();
  ASSERT_NE(store, nullptr);
  absl::StatusOr<ModelRecord> mug = store->CreateObject("mug", "planar_zernike", Model("mug-blob"));
  ASSERT_TRUE(mug.ok()) << mug.status();
  EXPECT_EQ(mug->version, 1u);
  EXPECT_EQ(mug->method, "zernike/1");
  EXPECT_EQ(mug->parameters, "order=8");
  EXPECT_EQ(mug->summary, "features=3");
  EXPECT_EQ(mug->blob_bytes, 8u);
  EXPECT_GT(mug->created_unix_ms, 1'600'000'000'000);
  absl::StatusOr<ModelRecord> box = store->CreateObject("box", "ppf", Model("box-blob-longer"));
  ASSERT_TRUE(box.ok()) << box.status();
  EXPECT_NE(mug->object_id, box->object_id);

  absl::StatusOr<ObjectRecord> got = store->GetObject(mug->object_id);
  ASSERT_TRUE(got.ok()) << got.status();
  EXPECT_EQ(got->id, mug->object_id);
  EXPECT_EQ(got->name, "mug");
  EXPECT_EQ(got->kind, "planar_zernike");
  EXPECT_EQ(got->created_unix_ms, mug->created_unix_ms);
  EXPECT_EQ(got->latest_version, 1u);

  absl::StatusOr<ObjectRecord> found = store->FindObjectByName("box");
  ASSERT_TRUE(found.ok()) << found.status();
  EXPECT_EQ(found->id, box->object_id);
  EXPECT_EQ(found->kind, "ppf");

  absl::StatusOr<std::vector<ObjectRecord>> all = store->ListObjects("", 10);
  ASSERT_TRUE(all.ok()) << all.status();
  ASSERT_EQ(all->size(), 2u);
  EXPECT_EQ((*all)[0].name, "mug");
  EXPECT_EQ((*all)[1].name, "box");
  absl::StatusOr<std::vector<ObjectRecord>> page1 = store->ListObjects("", 1);
  ASSERT_TRUE(page1.ok()) << page1.status();
  ASSERT_EQ(page1->size(), 1u);
  EXPECT_EQ((*page1)[0].name, "mug");
  absl::StatusOr<std::vector<ObjectRecord>> page2 = store->ListObjects((*page1)[0].id, 1);
  ASSERT_TRUE(page2.ok()) << page2.status();
  ASSERT_EQ(page2->size(), 1u);
  EXPECT_EQ((*page2)[0].name, "box");
  absl::StatusOr<std::vector<ObjectRecord>> page3 = store->ListObjects((*page2)[0].id, 1);
  ASSERT_TRUE(page3.ok()) << page3.status();
  EXPECT_TRUE(page3->empty());

  absl::StatusOr<std::vector<ModelRecord>> versions = store->ListVersions(box->object_id);
  ASSERT_TRUE(versions.ok()) << versions.status();
  ASSERT_EQ(versions->size(), 1u);
  EXPECT_EQ((*versions)[0].version, 1u);
  EXPECT_EQ((*versions)[0].blob_bytes, 15u);
  EXPECT_EQ((*versions)[0].created_unix_ms, box->created_unix_ms);

  absl::StatusOr<std::vector<CatalogueEntry>> catalogue = store->Catalogue();
  ASSERT_TRUE(catalogue.ok()) << catalogue.status();
  ASSERT_EQ(catalogue->size(), 2u);
  EXPECT_EQ((*catalogue)[0].object.name, "mug");
  EXPECT_EQ((*catalogue)[0].model.object_id, mug->object_id);
  EXPECT_EQ((*catalogue)[0].model.summary, "features=3");
  EXPECT_EQ((*catalogue)[1].object.name, "box");
  EXPECT_EQ((*catalogue)[1].model.blob_bytes, 15u);

  absl::StatusOr<std::string> blob = store->ReadBlob(box->object_id, 1);
  ASSERT_TRUE(blob.ok()) << blob.status();
  EXPECT_EQ(*blob, "box-blob-longer");
}

TEST_F(SqliteModelStoreTest, MultiChunkAndEmptyBlobsAreByteExact) {
  SqliteOptions options;
  options.chunk_bytes = 7;
  auto store = Open(options);
  ASSERT_NE(store, nullptr);
  const std::string odd = RandomBytes(1000, 1);  // 143 chunks, the last one short
  const std::string exact = RandomBytes(70, 2);  // exactly 10 chunks
  std::string zeros(20, '\0');
  const std::pair<std::string, std::string> cases[] = {
      {"odd", odd}, {"exact", exact}, {"zeros", zeros}, {"empty", ""}};
  for (const auto& [name, bytes] : cases) {
    absl::StatusOr<ModelRecord> record = store->CreateObject(name, "k", Model(bytes));
    ASSERT_TRUE(record.ok()) << record.status();
    EXPECT_EQ(record->blob_bytes, bytes.size());
    absl::StatusOr<std::string> blob = store->ReadBlob(record->object_id, 1);
    ASSERT_TRUE(blob.ok()) << name << ": " << blob.status();
    EXPECT_EQ(*blob, bytes) << name;
    RawDb raw(path_);
    EXPECT_EQ(raw.QueryInt("SELECT COUNT(*) FROM model_chunks WHERE object_id = " + record->object_id),
              static_cast<int64_t>((bytes.size() + 6) / 7))
        << name;
  }
}

TEST_F(SqliteModelStoreTest, ChunkChecksumIsStandardCrc32) {
  auto store = Open();
  ASSERT_NE(store, nullptr);
  absl::StatusOr<ModelRecord> record = store->CreateObject("check", "k", Model("123456789"));
  ASSERT_TRUE(record.ok()) << record.status();
  RawDb raw(path_);
  EXPECT_EQ(raw.QueryInt("SELECT crc32 FROM model_chunks"), 0xCBF43926);
}

TEST_F(SqliteModelStoreTest, RelearnMakesVersionTwo) {
  auto store = Open();
  ASSERT_NE(store, nullptr);
  absl::StatusOr<ModelRecord> v1 = store->CreateObject("mug", "k", Model("first"));
  ASSERT_TRUE(v1.ok()) << v1.status();
  absl::StatusOr<ModelRecord> v2 = store->AddVersion(v1->object_id, Model("second", "features=9"));
  ASSERT_TRUE(v2.ok()) << v2.status();
  EXPECT_EQ(v2->version, 2u);
  EXPECT_EQ(v2->object_id, v1->object_id);

  absl::StatusOr<ObjectRecord> object = store->GetObject(v1->object_id);
  ASSERT_TRUE(object.ok()) << object.status();
  EXPECT_EQ(object->latest_version, 2u);
  absl::StatusOr<std::vector<ModelRecord>> versions = store->ListVersions(v1->object_id);
  ASSERT_TRUE(versions.ok()) << versions.status();
  ASSERT_EQ(versions->size(), 2u);
  EXPECT_EQ((*versions)[0].version, 1u);
  EXPECT_EQ((*versions)[1].version, 2u);
  EXPECT_EQ((*versions)[1].summary, "features=9");

  absl::StatusOr<std::vector<CatalogueEntry>> catalogue = store->Catalogue();
  ASSERT_TRUE(catalogue.ok()) << catalogue.status();
  ASSERT_EQ(catalogue->size(), 1u);
  EXPECT_EQ((*catalogue)[0].object.latest_version, 2u);
  EXPECT_EQ((*catalogue)[0].model.version, 2u);
  EXPECT_EQ((*catalogue)[0].model.summary, "features=9");

  EXPECT_EQ(*store->ReadBlob(v1->object_id, 1), "first");
  EXPECT_EQ(*store->ReadBlob(v1->object_id, 2), "second");
}

TEST_F(SqliteModelStoreTest, VersionsAndIdsAreNeverReused) {
  auto store = Open();
  ASSERT_NE(store, nullptr);
  absl::StatusOr<ModelRecord> v1 = store->CreateObject("mug", "k", Model("1"));
  ASSERT_TRUE(v1.ok()) << v1.status();
  const std::string id = v1->object_id;
  ASSERT_TRUE(store->AddVersion(id, Model("2")).ok());
  ASSERT_EQ(*store->Delete(id, 2), 1u);
  EXPECT_EQ(store->GetObject(id)->latest_version, 1u);
  absl::StatusOr<ModelRecord> v3 = store->AddVersion(id, Model("3"));
  ASSERT_TRUE(v3.ok()) << v3.status();
  EXPECT_EQ(v3->version, 3u);
  EXPECT_EQ(absl::IsNotFound(store->ReadBlob(id, 2).status()), true);

  // A deleted object's id is not handed out again, even to the newest object.
  ASSERT_EQ(*store->Delete(id, 0), 2u);
  absl::StatusOr<ModelRecord> again = store->CreateObject("mug", "k", Model("new"));
  ASSERT_TRUE(again.ok()) << again.status();
  EXPECT_NE(again->object_id, id);
  EXPECT_EQ(again->version, 1u);
}

TEST_F(SqliteModelStoreTest, DeleteOneVersion) {
  SqliteOptions options;
  options.chunk_bytes = 2;
  auto store = Open(options);
  ASSERT_NE(store, nullptr);
  absl::StatusOr<ModelRecord> v1 = store->CreateObject("mug", "k", Model("one"));
  ASSERT_TRUE(v1.ok()) << v1.status();
  const std::string id = v1->object_id;
  ASSERT_TRUE(store->AddVersion(id, Model("two")).ok());
  ASSERT_TRUE(store->AddVersion(id, Model("three")).ok());

  absl::StatusOr<uint32_t> deleted = store->Delete(id, 2);
  ASSERT_TRUE(deleted.ok()) << deleted.status();
  EXPECT_EQ(*deleted, 1u);
  absl::StatusOr<std::vector<ModelRecord>> versions = store->ListVersions(id);
  ASSERT_TRUE(versions.ok()) << versions.status();
  std::vector<uint32_t> numbers;
  for (const ModelRecord& m : *versions) numbers.push_back(m.version);
  EXPECT_THAT(numbers, ElementsAre(1u, 3u));
  EXPECT_TRUE(absl::IsNotFound(store->ReadBlob(id, 2).status()));
  EXPECT_TRUE(absl::IsNotFound(store->Delete(id, 2).status()));
  EXPECT_EQ(store->GetObject(id)->latest_version, 3u);
  EXPECT_EQ(*store->ReadBlob(id, 3), "three");
  RawDb raw(path_);
  EXPECT_EQ(raw.QueryInt("SELECT COUNT(*) FROM model_chunks WHERE version = 2"), 0);
  EXPECT_EQ(raw.QueryInt("SELECT COUNT(*) FROM model_chunks"), 2 + 3);
}

TEST_F(SqliteModelStoreTest, DeleteWholeObject) {
  auto store = Open();
  ASSERT_NE(store, nullptr);
  absl::StatusOr<ModelRecord> keep = store->CreateObject("keep", "k", Model("kept"));
  absl::StatusOr<ModelRecord> v1 = store->CreateObject("mug", "k", Model("one"));
  ASSERT_TRUE(keep.ok() && v1.ok());
  const std::string id = v1->object_id;
  ASSERT_TRUE(store->AddVersion(id, Model("two")).ok());
  ASSERT_TRUE(store->AddVersion(id, Model("three")).ok());

  absl::StatusOr<uint32_t> deleted = store->Delete(id, 0);
  ASSERT_TRUE(deleted.ok()) << deleted.status();
  EXPECT_EQ(*deleted, 3u);
  EXPECT_TRUE(absl::IsNotFound(store->GetObject(id).status()));
  EXPECT_TRUE(absl::IsNotFound(store->FindObjectByName("mug").status()));
  EXPECT_TRUE(absl::IsNotFound(store->ListVersions(id).status()));
  EXPECT_TRUE(absl::IsNotFound(store->Delete(id, 0).status()));
  absl::StatusOr<std::vector<CatalogueEntry>> catalogue = store->Catalogue();
  ASSERT_TRUE(catalogue.ok()) << catalogue.status();
  ASSERT_EQ(catalogue->size(), 1u);
  EXPECT_EQ((*catalogue)[0].object.name, "keep");
  RawDb raw(path_);
  EXPECT_EQ(raw.QueryInt("SELECT COUNT(*) FROM models WHERE object_id = " + id), 0);
  EXPECT_EQ(raw.QueryInt("SELECT COUNT(*) FROM model_chunks WHERE object_id = " + id), 0);
  EXPECT_EQ(raw.QueryInt("SELECT COUNT(*) FROM model_chunks"), 1);
}

TEST_F(SqliteModelStoreTest, DeletingLastVersionDeletesObject) {
  auto store = Open();
  ASSERT_NE(store, nullptr);
  absl::StatusOr<ModelRecord> v1 = store->CreateObject("mug", "k", Model("one"));
  ASSERT_TRUE(v1.ok()) << v1.status();
  ASSERT_TRUE(store->AddVersion(v1->object_id, Model("two")).ok());
  ASSERT_EQ(*store->Delete(v1->object_id, 1), 1u);
  ASSERT_TRUE(store->GetObject(v1->object_id).ok());
  absl::StatusOr<uint32_t> deleted = store->Delete(v1->object_id, 2);
  ASSERT_TRUE(deleted.ok()) << deleted.status();
  EXPECT_EQ(*deleted, 1u);
  EXPECT_TRUE(absl::IsNotFound(store->GetObject(v1->object_id).status()));
  EXPECT_TRUE(absl::IsNotFound(store->FindObjectByName("mug").status()));
  EXPECT_TRUE(store->Catalogue()->empty());
  EXPECT_TRUE(store->CreateObject("mug", "k", Model("again")).ok());
}

TEST_F(SqliteModelStoreTest, NotFoundAndAlreadyExists) {
  auto store = Open();
  ASSERT_NE(store, nullptr);
  absl::StatusOr<ModelRecord> mug = store->CreateObject("mug", "k", Model("one"));
  ASSERT_TRUE(mug.ok()) << mug.status();
  const std::string id = mug->object_id;

  absl::Status taken = store->CreateObject("mug", "other", Model("two")).status();
  EXPECT_TRUE(absl::IsAlreadyExists(taken)) << taken;
  EXPECT_THAT(taken.message(), HasSubstr("mug"));
  EXPECT_EQ(store->ListObjects("", 10)->size(), 1u);
  EXPECT_EQ(store->ListVersions(id)->size(), 1u);

  for (const std::string bad : {"999", "abc", "", "-1", "0", "01", " 1", "1x", "99999999999999999999"}) {
    SCOPED_TRACE("id '" + bad + "'");
    EXPECT_TRUE(absl::IsNotFound(store->GetObject(bad).status()));
    EXPECT_TRUE(absl::IsNotFound(store->AddVersion(bad, Model("x")).status()));
    EXPECT_TRUE(absl::IsNotFound(store->ListVersions(bad).status()));
    EXPECT_TRUE(absl::IsNotFound(store->ReadBlob(bad, 1).status()));
    EXPECT_TRUE(absl::IsNotFound(store->Delete(bad, 0).status()));
    EXPECT_TRUE(absl::IsNotFound(store->Delete(bad, 1).status()));
  }
  EXPECT_TRUE(absl::IsNotFound(store->ListObjects("abc", 10).status()));
  EXPECT_TRUE(absl::IsNotFound(store->FindObjectByName("cup").status()));
  EXPECT_TRUE(absl::IsNotFound(store->ReadBlob(id, 0).status()));
  EXPECT_TRUE(absl::IsNotFound(store->ReadBlob(id, 2).status()));
  absl::Status no_version = store->Delete(id, 5).status();
  EXPECT_TRUE(absl::IsNotFound(no_version)) << no_version;
  EXPECT_THAT(no_version.message(), HasSubstr(id));
  EXPECT_TRUE(store->GetObject(id).ok());
  EXPECT_THAT(store->GetObject("999").status().message(), HasSubstr(path_));
}

TEST_F(SqliteModelStoreTest, FreshFileIsMigratedAndReopens) {
  {
    auto store = Open();
    ASSERT_NE(store, nullptr);
    ASSERT_TRUE(store->CreateObject("mug", "k", Model("kept")).ok());
  }
  {
    RawDb raw(path_);
    EXPECT_EQ(raw.QueryInt("PRAGMA user_version"), 1);
    EXPECT_EQ(raw.QueryText("PRAGMA journal_mode"), "wal");
    EXPECT_EQ(raw.QueryInt("PRAGMA page_size"), 16384);
    EXPECT_EQ(raw.QueryInt("PRAGMA application_id"), 0x5243474E);
  }
  auto store = Open();
  ASSERT_NE(store, nullptr);
  absl::StatusOr<ObjectRecord> mug = store->FindObjectByName("mug");
  ASSERT_TRUE(mug.ok()) << mug.status();
  EXPECT_EQ(*store->ReadBlob(mug->id, 1), "kept");
  RawDb raw(path_);
  EXPECT_EQ(raw.QueryInt("PRAGMA user_version"), 1);
}

TEST_F(SqliteModelStoreTest, NewerSchemaIsRefused) {
  ASSERT_NE(Open(), nullptr);
  RawDb(path_).Exec("PRAGMA user_version = 99");
  absl::Status status = OpenSqliteModelStore(path_).status();
  EXPECT_TRUE(absl::IsFailedPrecondition(status)) << status;
  EXPECT_THAT(status.message(), HasSubstr("99"));
  EXPECT_THAT(status.message(), HasSubstr(path_));
  EXPECT_EQ(RawDb(path_).QueryInt("PRAGMA user_version"), 99);
}

TEST_F(SqliteModelStoreTest, GarbageFileIsRefused) {
  {
    std::ofstream file(path_, std::ios::binary);
    file << std::string(8192, 'x');
  }
  absl::Status status = OpenSqliteModelStore(path_).status();
  EXPECT_TRUE(absl::IsFailedPrecondition(status)) << status;
  EXPECT_THAT(status.message(), HasSubstr(path_));
  EXPECT_THAT(status.message(), HasSubstr("is not a SQLite database"));
}

TEST_F(SqliteModelStoreTest, ForeignDatabaseIsRefused) {
  RawDb(path_).Exec("CREATE TABLE photos (id INTEGER PRIMARY KEY)");
  absl::Status status = OpenSqliteModelStore(path_).status();
  EXPECT_TRUE(absl::IsFailedPrecondition(status)) << status;
  EXPECT_THAT(status.message(), HasSubstr("not a model store"));
}

TEST_F(SqliteModelStoreTest, DamagedFileFailsQuickCheck) {
  {
    auto store = Open();
    ASSERT_NE(store, nullptr);
    ASSERT_TRUE(store->CreateObject("mug", "k", Model("one")).ok());
  }  // the last connection to close checkpoints the WAL into the file
  ASSERT_FALSE(std::filesystem::exists(path_ + "-wal"));
  {
    // Page 2 is the root of the first table created; a zero page-type byte makes it unreadable.
    std::fstream file(path_, std::ios::binary | std::ios::in | std::ios::out);
    file.seekp(16384);
    file.put('\0');
  }
  absl::Status status = OpenSqliteModelStore(path_).status();
  EXPECT_TRUE(absl::IsFailedPrecondition(status)) << status;
  EXPECT_THAT(status.message(), HasSubstr(path_));
}

TEST_F(SqliteModelStoreTest, CorruptedChunkIsDataLoss) {
  SqliteOptions options;
  options.chunk_bytes = 16;
  auto store = Open(options);
  ASSERT_NE(store, nullptr);
  const std::string bytes = RandomBytes(100, 3);
  absl::StatusOr<ModelRecord> v1 = store->CreateObject("mug", "k", Model(bytes));
  ASSERT_TRUE(v1.ok()) << v1.status();
  const std::string id = v1->object_id;
  ASSERT_TRUE(store->AddVersion(id, Model(bytes)).ok());

  std::string chunk = bytes.substr(3 * 16, 16);
  chunk[5] ^= 0x01;
  RawDb(path_).SetChunk(id, 1, 3, chunk);
  absl::Status status = store->ReadBlob(id, 1).status();
  EXPECT_TRUE(absl::IsDataLoss(status)) << status;
  EXPECT_THAT(status.message(), HasSubstr("object " + id));
  EXPECT_THAT(status.message(), HasSubstr("version 1"));
  EXPECT_THAT(status.message(), HasSubstr("chunk 3"));
  EXPECT_EQ(*store->ReadBlob(id, 2), bytes);
}

TEST_F(SqliteModelStoreTest, MissingOrShortChunksAreDataLoss) {
  SqliteOptions options;
  options.chunk_bytes = 10;
  auto store = Open(options);
  ASSERT_NE(store, nullptr);
  const std::string bytes = RandomBytes(50, 4);
  std::vector<std::string> ids;
  for (const char* name : {"middle", "last", "length"}) {
    absl::StatusOr<ModelRecord> record = store->CreateObject(name, "k", Model(bytes));
    ASSERT_TRUE(record.ok()) << record.status();
    ids.push_back(record->object_id);
  }
  RawDb raw(path_);
  raw.Exec("DELETE FROM model_chunks WHERE object_id = " + ids[0] + " AND chunk_index = 2");
  raw.Exec("DELETE FROM model_chunks WHERE object_id = " + ids[1] + " AND chunk_index = 4");
  raw.Exec("UPDATE models SET blob_bytes = 49 WHERE object_id = " + ids[2]);

  absl::Status middle = store->ReadBlob(ids[0], 1).status();
  EXPECT_TRUE(absl::IsDataLoss(middle)) << middle;
  EXPECT_THAT(middle.message(), HasSubstr("chunk 2"));
  absl::Status last = store->ReadBlob(ids[1], 1).status();
  EXPECT_TRUE(absl::IsDataLoss(last)) << last;
  EXPECT_THAT(last.message(), HasSubstr("4 chunks stored, 5 expected"));
  absl::Status length = store->ReadBlob(ids[2], 1).status();
  EXPECT_TRUE(absl::IsDataLoss(length)) << length;
}

TEST_F(SqliteModelStoreTest, BusyWriterGivesUnavailable) {
  SqliteOptions options;
  options.busy_timeout_ms = 100;
  auto store = Open(options);
  ASSERT_NE(store, nullptr);
  RawDb other(path_);
  other.Exec("BEGIN IMMEDIATE");
  absl::Status status = store->CreateObject("mug", "k", Model("x")).status();
  EXPECT_TRUE(absl::IsUnavailable(status)) << status;
  EXPECT_THAT(status.message(), HasSubstr(path_));
  // Readers are not blocked by a writer in WAL mode.
  EXPECT_TRUE(store->Catalogue().ok());
  other.Exec("ROLLBACK");
  EXPECT_TRUE(store->CreateObject("mug", "k", Model("x")).ok());
}

// Content of version `version` of the object called `name`, so readers can check what they read.
std::string BlobFor(const std::string& name, uint32_t version) {
  return absl::StrCat(name, "/v", version, "/", std::string(100 + name.size() * 7 % 300, 'b'));
}

TEST_F(SqliteModelStoreTest, TwoProcessesWriteAtOnce) {
  constexpr int kPerProcess = 50;
  int start[2];
  ASSERT_EQ(pipe(start), 0);
  std::vector<pid_t> children;
  for (int p = 0; p < 2; ++p) {
    pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      // Child: no GoogleTest here, only an exit code. Both open the new file at the same moment.
      close(start[1]);
      char byte;
      (void)!read(start[0], &byte, 1);
      SqliteOptions options;
      options.chunk_bytes = 64;
      absl::StatusOr<std::unique_ptr<ModelStore>> store = OpenSqliteModelStore(path_, options);
      if (!store.ok()) {
        fprintf(stderr, "child %d: %s\n", p, store.status().ToString().c_str());
        _exit(10);
      }
      for (int i = 0; i < kPerProcess; ++i) {
        const std::string name = absl::StrCat("p", p, "-", i);
        absl::StatusOr<ModelRecord> v1 = (*store)->CreateObject(name, "k", Model(BlobFor(name, 1)));
        if (!v1.ok()) _exit(11);
        if (!(*store)->AddVersion(v1->object_id, Model(BlobFor(name, 2))).ok()) _exit(12);
        if (!(*store)->Catalogue().ok()) _exit(13);
      }
      store->reset();
      _exit(0);
    }
    children.push_back(pid);
  }
  close(start[0]);
  close(start[1]);  // releases both children
  for (pid_t pid : children) {
    int status = 0;
    ASSERT_EQ(waitpid(pid, &status, 0), pid);
    EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child exit status " << status;
  }

  auto store = Open();
  ASSERT_NE(store, nullptr);
  std::set<std::string> names;
  std::string after;
  for (;;) {
    absl::StatusOr<std::vector<ObjectRecord>> page = store->ListObjects(after, 30);
    ASSERT_TRUE(page.ok()) << page.status();
    if (page->empty()) break;
    for (const ObjectRecord& object : *page) {
      names.insert(object.name);
      EXPECT_EQ(object.latest_version, 2u) << object.name;
      for (uint32_t v : {1u, 2u}) {
        absl::StatusOr<std::string> blob = store->ReadBlob(object.id, v);
        ASSERT_TRUE(blob.ok()) << blob.status();
        EXPECT_EQ(*blob, BlobFor(object.name, v));
      }
    }
    after = page->back().id;
  }
  EXPECT_EQ(names.size(), 2u * kPerProcess);
  EXPECT_EQ(store->Catalogue()->size(), 2u * kPerProcess);
}

TEST_F(SqliteModelStoreTest, KilledWriterLeavesNothingPartial) {
  SqliteOptions options;
  options.chunk_bytes = 4096;
  const std::string big = RandomBytes(32 << 20, 5);
  pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    absl::StatusOr<std::unique_ptr<ModelStore>> store = OpenSqliteModelStore(path_, options);
    if (!store.ok()) _exit(10);
    (void)(*store)->CreateObject("big", "k", Model(big));
    _exit(0);
  }
  // Kill the child once its transaction has spilled a few MiB into the WAL: well into the write,
  // far from its end.
  const std::string wal = path_ + "-wal";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  std::error_code error;
  while (std::filesystem::file_size(wal, error) < (4u << 20) || error) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "the child never wrote to " << wal;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  kill(pid, SIGKILL);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status)) << "the child finished before it was killed";

  auto store = Open(options);
  ASSERT_NE(store, nullptr);
  absl::Status found = store->FindObjectByName("big").status();
  EXPECT_TRUE(absl::IsNotFound(found)) << found;
  RawDb raw(path_);
  EXPECT_EQ(raw.QueryInt("SELECT COUNT(*) FROM objects"), 0);
  EXPECT_EQ(raw.QueryInt("SELECT COUNT(*) FROM models"), 0);
  EXPECT_EQ(raw.QueryInt("SELECT COUNT(*) FROM model_chunks"), 0);
}

TEST_F(SqliteModelStoreTest, ConcurrentThreadsWriteAndRead) {
  constexpr int kWriters = 4;
  constexpr int kPerWriter = 25;
  SqliteOptions options;
  options.chunk_bytes = 50;
  // Two stores on one file: threads share a connection, and the connections contend for the lock.
  auto first = Open(options);
  auto second = Open(options);
  ASSERT_NE(first, nullptr);
  ASSERT_NE(second, nullptr);
  ModelStore* stores[] = {first.get(), second.get()};
  std::atomic<int> failures{0};
  std::atomic<bool> writing{true};
  auto fail = [&](const std::string& what) {
    ADD_FAILURE() << what;
    ++failures;
  };

  std::vector<std::thread> writers;
  for (int w = 0; w < kWriters; ++w) {
    writers.emplace_back([&, w] {
      ModelStore* store = stores[w % 2];
      for (int i = 0; i < kPerWriter; ++i) {
        const std::string name = absl::StrCat("w", w, "-", i);
        absl::StatusOr<ModelRecord> v1 = store->CreateObject(name, "k", Model(BlobFor(name, 1)));
        if (!v1.ok()) return fail(v1.status().ToString());
        absl::StatusOr<ModelRecord> v2 = store->AddVersion(v1->object_id, Model(BlobFor(name, 2)));
        if (!v2.ok()) return fail(v2.status().ToString());
        if (v2->version != 2) return fail(absl::StrCat(name, " got version ", v2->version));
      }
    });
  }
  std::vector<std::thread> readers;
  for (int r = 0; r < 2; ++r) {
    readers.emplace_back([&, r] {
      ModelStore* store = stores[r];
      while (writing) {
        absl::StatusOr<std::vector<CatalogueEntry>> catalogue = store->Catalogue();
        if (!catalogue.ok()) return fail(catalogue.status().ToString());
        for (const CatalogueEntry& entry : *catalogue) {
          if (entry.object.latest_version != entry.model.version) return fail("catalogue out of step");
          absl::StatusOr<std::string> blob = store->ReadBlob(entry.object.id, entry.model.version);
          if (!blob.ok()) return fail(blob.status().ToString());
          if (*blob != BlobFor(entry.object.name, entry.model.version)) return fail("wrong blob");
        }
      }
    });
  }
  for (std::thread& t : writers) t.join();
  writing = false;
  for (std::thread& t : readers) t.join();
  EXPECT_EQ(failures, 0);
  absl::StatusOr<std::vector<CatalogueEntry>> catalogue = first->Catalogue();
  ASSERT_TRUE(catalogue.ok()) << catalogue.status();
  ASSERT_EQ(catalogue->size(), static_cast<size_t>(kWriters * kPerWriter));
  for (const CatalogueEntry& entry : *catalogue) EXPECT_EQ(entry.model.version, 2u);
}

}  // namespace
}  // namespace store

// A minimal streaming JSON writer: enough for the bench's result files without a new dependency.
#ifndef RECOGNITION_BENCH_JSON_WRITER_H_
#define RECOGNITION_BENCH_JSON_WRITER_H_

#include <string>
#include <string_view>
#include <vector>

namespace bench {

// Builds one JSON document in memory. Callers nest BeginObject/EndObject and BeginArray/EndArray;
// inside an object every value is preceded by Key(). Non-finite numbers are written as null because
// JSON has no NaN or infinity.
class JsonWriter {
 public:
  JsonWriter& BeginObject();
  JsonWriter& EndObject();
  JsonWriter& BeginArray();
  JsonWriter& EndArray();
  JsonWriter& Key(std::string_view key);
  JsonWriter& String(std::string_view value);
  JsonWriter& Number(double value);
  JsonWriter& Int(long long value);
  JsonWriter& Bool(bool value);
  JsonWriter& Null();

  // Key(key) followed by the value or container, for the common one-line member.
  JsonWriter& BeginObject(std::string_view key) { return Key(key).BeginObject(); }
  JsonWriter& BeginArray(std::string_view key) { return Key(key).BeginArray(); }
  JsonWriter& NumberField(std::string_view key, double value) { return Key(key).Number(value); }
  JsonWriter& IntField(std::string_view key, long long value) { return Key(key).Int(value); }
  JsonWriter& StringField(std::string_view key, std::string_view value) {
    return Key(key).String(value);
  }
  JsonWriter& BoolField(std::string_view key, bool value) { return Key(key).Bool(value); }

  // The document, indented two spaces per level.
  const std::string& str() const { return out_; }

 private:
  void BeforeValue();
  void Newline();
  void WriteQuoted(std::string_view value);

  std::string out_;
  // One entry per open container: true once it holds a member.
  std::vector<bool> has_member_;
  bool after_key_ = false;
};

}  // namespace bench

#endif  // RECOGNITION_BENCH_JSON_WRITER_H_

// Little-endian writer and bounds-checked reader for the model encodings (docs/model-formats.md).
// The reader never reads past its input: every Read returns false instead, and the caller turns that
// into an error.
#ifndef RECOGNITION_VISION_IO_BINARY_CODEC_H_
#define RECOGNITION_VISION_IO_BINARY_CODEC_H_

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>

namespace vision {

static_assert(std::endian::native == std::endian::little, "encodings assume a little-endian host");

class ByteWriter {
 public:
  template <typename T>
    requires std::is_arithmetic_v<T>
  void Put(T value) {
    out_.append(reinterpret_cast<const char*>(&value), sizeof(T));
  }
  void PutBytes(std::string_view bytes) {
    Put(static_cast<uint32_t>(bytes.size()));
    out_.append(bytes);
  }
  void PutRaw(std::string_view bytes) { out_.append(bytes); }
  std::string Finish() && { return std::move(out_); }

 private:
  std::string out_;
};

class ByteReader {
 public:
  explicit ByteReader(std::string_view in) : in_(in) {}

  template <typename T>
    requires std::is_arithmetic_v<T>
  bool Get(T* value) {
    if (in_.size() < sizeof(T)) return false;
    std::memcpy(value, in_.data(), sizeof(T));
    in_.remove_prefix(sizeof(T));
    return true;
  }
  bool GetBytes(std::string* bytes) {
    uint32_t size = 0;
    if (!Get(&size) || in_.size() < size) return false;
    bytes->assign(in_.data(), size);
    in_.remove_prefix(size);
    return true;
  }
  bool Expect(std::string_view literal) {
    if (in_.substr(0, literal.size()) != literal) return false;
    in_.remove_prefix(literal.size());
    return true;
  }
  size_t remaining() const { return in_.size(); }

 private:
  std::string_view in_;
};

}  // namespace vision

#endif  // RECOGNITION_VISION_IO_BINARY_CODEC_H_

#include "vision/io/image_header.h"

#include <algorithm>
#include <cstddef>
#include <limits>
#include <optional>
#include <string>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"

namespace vision {
namespace {

// Every number below comes from the file, so every one is treated as hostile: a read that would go
// past the end yields nullopt or an error, and sizes are bounded before any arithmetic on them.

constexpr char kPng[] = "PNG";
constexpr char kJpeg[] = "JPEG";
constexpr char kWebp[] = "WebP";
constexpr char kTiff[] = "TIFF";
constexpr char kBmp[] = "BMP";
constexpr char kPnm[] = "PNM";

// cv::Mat holds its sides in an int; a larger side is a lie or an attack.
constexpr int64_t kMaxSide = std::numeric_limits<int32_t>::max();

enum class Order { kLittle, kBig };

// The unsigned `size`-byte integer at `at`, or nullopt if it does not lie wholly inside `bytes`.
std::optional<uint32_t> Uint(std::string_view bytes, size_t at, size_t size, Order order) {
  if (at > bytes.size() || size > bytes.size() - at) return std::nullopt;
  uint32_t value = 0;
  for (size_t i = 0; i < size; ++i) {
    const size_t index = order == Order::kBig ? at + i : at + size - 1 - i;
    value = value << 8 | static_cast<uint8_t>(bytes[index]);
  }
  return value;
}

std::optional<uint32_t> Be16(std::string_view b, size_t at) { return Uint(b, at, 2, Order::kBig); }
std::optional<uint32_t> Be32(std::string_view b, size_t at) { return Uint(b, at, 4, Order::kBig); }
std::optional<uint32_t> Le16(std::string_view b, size_t at) {
  return Uint(b, at, 2, Order::kLittle);
}
std::optional<uint32_t> Le24(std::string_view b, size_t at) {
  return Uint(b, at, 3, Order::kLittle);
}
std::optional<uint32_t> Le32(std::string_view b, size_t at) {
  return Uint(b, at, 4, Order::kLittle);
}

// `bytes` from `at` for `size` bytes, shorter (possibly empty) where the input ends.
std::string_view Slice(std::string_view bytes, size_t at, size_t size) {
  return at > bytes.size() ? std::string_view() : bytes.substr(at, size);
}

std::string Hex(uint32_t byte) { return absl::StrCat("0x", absl::Hex(byte, absl::kZeroPad2)); }

absl::Status Truncated(const char* format, std::string_view bytes) {
  return absl::InvalidArgumentError(
      absl::StrCat(format, " header is truncated (the image has ", bytes.size(), " bytes)"));
}

absl::Status Invalid(const char* format, std::string_view why) {
  return absl::InvalidArgumentError(
      absl::StrCat(format, " header is invalid: ", absl::string_view(why.data(), why.size())));
}

// libpng insists that the first chunk is a 13-byte IHDR, so the sizes sit at fixed offsets.
absl::StatusOr<ImageHeader> ReadPng(std::string_view b) {
  const auto length = Be32(b, 8), width = Be32(b, 16), height = Be32(b, 20);
  if (!length || !width || !height) return Truncated(kPng, b);
  if (*length != 13 || Slice(b, 12, 4) != "IHDR") {
    return Invalid(kPng, "the first chunk is not a 13-byte IHDR");
  }
  return ImageHeader{kPng, *width, *height};
}

bool IsFrameHeader(uint32_t marker) {
  return marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
}

// Walks the segments after SOI the way libjpeg does, by their lengths, up to the first frame header
// (SOFn, which libjpeg does not allow twice). Stricter than libjpeg, which skips stray bytes
// between segments with a warning: those are refused here.
absl::StatusOr<ImageHeader> ReadJpeg(std::string_view b) {
  size_t at = 2;
  while (true) {
    if (at >= b.size()) return Truncated(kJpeg, b);
    if (static_cast<uint8_t>(b[at]) != 0xFF) {
      return Invalid(kJpeg, absl::StrCat("no marker at byte ", at));
    }
    while (at < b.size() && static_cast<uint8_t>(b[at]) == 0xFF) ++at;  // Fill bytes.
    if (at >= b.size()) return Truncated(kJpeg, b);
    const uint32_t marker = static_cast<uint8_t>(b[at++]);
    if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue;  // TEM, RSTn: no length.
    // Data, SOI, EOI or a scan before any frame header: not a picture libjpeg would decode.
    if (marker < 0xC0 || marker == 0xD8 || marker == 0xD9 || marker == 0xDA) {
      return Invalid(kJpeg, absl::StrCat("marker ", Hex(marker), " before the frame header"));
    }
    const std::optional<uint32_t> length = Be16(b, at);  // Counts itself, not the marker.
    if (!length) return Truncated(kJpeg, b);
    if (IsFrameHeader(marker)) {
      // Length, sample precision, then height before width.
      const auto height = Be16(b, at + 3), width = Be16(b, at + 5);
      if (*length < 8) return Invalid(kJpeg, absl::StrCat("frame header of ", *length, " bytes"));
      if (!height || !width) return Truncated(kJpeg, b);
      return ImageHeader{kJpeg, *width, *height};
    }
    if (*length < 2) {
      return Invalid(kJpeg, absl::StrCat("segment ", Hex(marker), " has length ", *length));
    }
    if (*length > b.size() - at) {
      return Invalid(kJpeg,
                     absl::StrCat("segment ", Hex(marker), " of ", *length, " bytes at byte ", at,
                                  " runs past the end (", b.size(), " bytes)"));
    }
    at += *length;
  }
}

// "RIFF", size, "WEBP", then the first chunk, which libwebp takes the size from: the bitstream's
// own for a simple file, the canvas for an extended one (whose bitstream must match it).
absl::StatusOr<ImageHeader> ReadWebp(std::string_view b) {
  const std::string_view fourcc = Slice(b, 12, 4);
  if (fourcc.size() < 4) return Truncated(kWebp, b);
  if (fourcc == "VP8 ") {
    // A 3-byte frame tag, the start code 9d 01 2a, then 14-bit width and height (2 bits of scale
    // above each, a display hint the decoder ignores).
    const auto tag = Le24(b, 20), width = Le16(b, 26), height = Le16(b, 28);
    if (!tag || !width || !height) return Truncated(kWebp, b);
    if ((*tag & 1) != 0) return Invalid(kWebp, "VP8 data does not start with a key frame");
    if (Slice(b, 23, 3) != "\x9d\x01\x2a") return Invalid(kWebp, "VP8 start code is missing");
    return ImageHeader{kWebp, *width & 0x3FFF, *height & 0x3FFF};
  }
  if (fourcc == "VP8L") {
    // Signature byte 0x2f, then 14 bits of width - 1, 14 of height - 1, 1 of alpha, 3 of version.
    const auto bits = Le32(b, 21);
    if (!bits) return Truncated(kWebp, b);
    if (static_cast<uint8_t>(b[20]) != 0x2F) return Invalid(kWebp, "VP8L signature is missing");
    if ((*bits >> 29) != 0) return Invalid(kWebp, absl::StrCat("VP8L version ", *bits >> 29));
    return ImageHeader{kWebp, (*bits & 0x3FFF) + 1, ((*bits >> 14) & 0x3FFF) + 1};
  }
  if (fourcc == "VP8X") {
    // Flags and 3 reserved bytes, then 24-bit canvas width - 1 and height - 1.
    const auto size = Le32(b, 16), width = Le24(b, 24), height = Le24(b, 27);
    if (!size || !width || !height) return Truncated(kWebp, b);
    if (*size < 10) return Invalid(kWebp, absl::StrCat("VP8X chunk of ", *size, " bytes"));
    return ImageHeader{kWebp, int64_t{*width} + 1, int64_t{*height} + 1};
  }
  return Invalid(kWebp, absl::StrCat("first chunk \"",
                                     absl::CHexEscape(absl::string_view(fourcc.data(), 4)),
                                     "\" is not VP8, VP8L or VP8X"));
}

// The first IFD, the one libtiff and so OpenCV decode. Only SHORT or LONG single values are taken
// (libtiff accepts more types; refusing them is safe), and a tag given twice is refused rather than
// guessing which one the decoder believes.
absl::StatusOr<ImageHeader> ReadTiff(std::string_view b) {
  constexpr uint32_t kImageWidth = 256, kImageLength = 257, kSamplesPerPixel = 277;
  constexpr uint32_t kTileWidth = 322, kTileLength = 323, kImageDepth = 32997, kTileDepth = 32998;
  constexpr uint32_t kShort = 3, kLong = 4;
  constexpr size_t kEntryBytes = 12;
  const Order order = b[0] == 'M' ? Order::kBig : Order::kLittle;
  const std::optional<uint32_t> ifd = Uint(b, 4, 4, order);
  if (!ifd) return Truncated(kTiff, b);
  const std::optional<uint32_t> count = Uint(b, *ifd, 2, order);
  if (!count) {
    return Invalid(kTiff, absl::StrCat("first IFD at byte ", *ifd, " is past the end (", b.size(),
                                       " bytes)"));
  }
  const size_t first_entry = size_t{*ifd} + 2;  // Within b: the count was readable.
  if (*count * kEntryBytes > b.size() - first_entry) {
    return Invalid(kTiff, absl::StrCat("first IFD's ", *count, " entries run past the end (",
                                       b.size(), " bytes)"));
  }
  std::optional<uint32_t> width, height, samples, tile_width, tile_height;
  for (size_t i = 0; i < *count; ++i) {
    const size_t entry = first_entry + i * kEntryBytes;
    const auto tag = Uint(b, entry, 2, order), type = Uint(b, entry + 2, 2, order);
    const auto values = Uint(b, entry + 4, 4, order);
    if (!tag || !type || !values) return Truncated(kTiff, b);  // Unreachable: bounded above.
    if (*tag == kImageDepth || *tag == kTileDepth) {
      return Invalid(kTiff, "volumetric pictures (ImageDepth, TileDepth) are not accepted");
    }
    std::optional<uint32_t>* slot = nullptr;
    switch (*tag) {
      case kImageWidth: slot = &width; break;
      case kImageLength: slot = &height; break;
      case kSamplesPerPixel: slot = &samples; break;
      case kTileWidth: slot = &tile_width; break;
      case kTileLength: slot = &tile_height; break;
      default: continue;
    }
    if (slot->has_value()) return Invalid(kTiff, absl::StrCat("tag ", *tag, " appears twice"));
    if (*values != 1) {
      return Invalid(kTiff, absl::StrCat("tag ", *tag, " has ", *values, " values, not 1"));
    }
    if (*type != kShort && *type != kLong) {
      return Invalid(kTiff, absl::StrCat("tag ", *tag, " has type ", *type, ", not SHORT or LONG"));
    }
    // A value that fits in 4 bytes is stored in the entry itself, left-justified.
    *slot = Uint(b, entry + 8, *type == kShort ? 2 : 4, order);
  }
  if (!width || !height) return Invalid(kTiff, "the first IFD has no ImageWidth or ImageLength");
  // Decoding work and buffers grow with the samples per pixel; gray, RGB and RGBA need at most 4.
  if (samples && (*samples == 0 || *samples > 4)) {
    return Invalid(kTiff, absl::StrCat(*samples, " samples per pixel (at most 4 are accepted)"));
  }
  if (tile_width.has_value() != tile_height.has_value()) {
    return Invalid(kTiff, "a tile width without a tile length, or the reverse");
  }
  if (tile_width && (*tile_width == 0 || *tile_height == 0)) {
    return Invalid(kTiff, absl::StrCat("tiles of ", *tile_width, "x", *tile_height));
  }
  return ImageHeader{kTiff, *width, *height, tile_width.value_or(0), tile_height.value_or(0)};
}

// OpenCV reads a BITMAPINFOHEADER or a later one (36 bytes or more: signed 32-bit sizes, a negative
// height meaning rows stored top-down) or the old 12-byte BITMAPCOREHEADER (unsigned 16-bit sizes).
absl::StatusOr<ImageHeader> ReadBmp(std::string_view b) {
  const std::optional<uint32_t> info_bytes = Le32(b, 14);
  if (!info_bytes) return Truncated(kBmp, b);
  const int32_t info_size = static_cast<int32_t>(*info_bytes);  // Signed, as OpenCV reads it.
  if (info_size >= 36) {
    const auto width = Le32(b, 18), height = Le32(b, 22);
    if (!width || !height) return Truncated(kBmp, b);
    const int64_t rows = static_cast<int32_t>(*height);
    return ImageHeader{kBmp, static_cast<int32_t>(*width), rows < 0 ? -rows : rows};
  }
  if (info_size == 12) {
    const auto width = Le16(b, 18), height = Le16(b, 20);
    if (!width || !height) return Truncated(kBmp, b);
    return ImageHeader{kBmp, *width, *height};
  }
  return Invalid(kBmp,
                 absl::StrCat("info header of ", info_size, " bytes (OpenCV reads 12, or 36 up)"));
}

bool IsPnmSpace(char c) {  // isspace() in the "C" locale, which OpenCV's reader uses.
  return c == ' ' || c == '\t' || c == '\n' || c == '\v' || c == '\f' || c == '\r';
}

bool IsDigit(char c) { return c >= '0' && c <= '9'; }

// One decimal number the way OpenCV's PNM reader takes it: whitespace and '#' comments (to the end
// of the line) before it, and exactly one byte after it, whatever that byte is. Advances `*at`.
absl::StatusOr<int64_t> ReadPnmNumber(std::string_view b, size_t* at) {
  while (true) {
    if (*at >= b.size()) return Truncated(kPnm, b);
    const char c = b[*at];
    if (IsDigit(c)) break;
    if (c == '#') {
      while (*at < b.size() && b[*at] != '\n' && b[*at] != '\r') ++*at;
      if (*at >= b.size()) return Truncated(kPnm, b);
    } else if (!IsPnmSpace(c)) {
      return Invalid(kPnm, absl::StrCat("byte ", Hex(static_cast<uint8_t>(c)), " at byte ", *at,
                                        " where a number should start"));
    }
    ++*at;
  }
  int64_t value = 0;
  for (; *at < b.size() && IsDigit(b[*at]); ++*at) {
    value = value * 10 + (b[*at] - '0');
    // Bounds the value before it can overflow, and so the digits that matter.
    if (value > kMaxSide) return Invalid(kPnm, absl::StrCat("a size above ", kMaxSide));
  }
  if (*at >= b.size()) return Truncated(kPnm, b);
  ++*at;
  return value;
}

// "P1" to "P6", whitespace, then width and height in ASCII.
absl::StatusOr<ImageHeader> ReadPnm(std::string_view b) {
  size_t at = 2;
  const absl::StatusOr<int64_t> width = ReadPnmNumber(b, &at);
  if (!width.ok()) return width.status();
  const absl::StatusOr<int64_t> height = ReadPnmNumber(b, &at);
  if (!height.ok()) return height.status();
  return ImageHeader{kPnm, *width, *height};
}

absl::StatusOr<ImageHeader> ReadAnyHeader(std::string_view b) {
  // The signatures OpenCV's decoders check, in its own order; none of them is a prefix of another.
  if (b.substr(0, 2) == "BM") return ReadBmp(b);
  if (b.substr(0, 3) == "\xFF\xD8\xFF") return ReadJpeg(b);
  if (b.substr(0, 4) == "RIFF" && Slice(b, 8, 4) == "WEBP") return ReadWebp(b);
  if (b.size() >= 3 && b[0] == 'P' && b[1] >= '1' && b[1] <= '6' && IsPnmSpace(b[2])) {
    return ReadPnm(b);
  }
  if (b.substr(0, 4) == std::string_view("II*\0", 4) ||
      b.substr(0, 4) == std::string_view("MM\0*", 4)) {
    return ReadTiff(b);
  }
  if (b.substr(0, 8) == "\x89PNG\r\n\x1A\n") return ReadPng(b);
  // Anything else OpenCV might decode (OpenEXR, JPEG 2000, Sun raster, HDR, PAM, PFM, DICOM, ...)
  // would be decoded without a bound on its size, so it is refused.
  const std::string_view start = b.substr(0, 8);
  const std::string shown =
      start.empty() ? "nothing"
                    : "0x" + absl::BytesToHexString(absl::string_view(start.data(), start.size()));
  return absl::InvalidArgumentError(
      absl::StrCat("image format is not accepted: send PNG, JPEG, WebP, TIFF, BMP or PNM (the "
                   "image starts with ", shown, ")"));
}

}  // namespace

absl::StatusOr<ImageHeader> ReadImageHeader(std::string_view bytes) {
  absl::StatusOr<ImageHeader> header = ReadAnyHeader(bytes);
  if (!header.ok()) return header;
  const char* format = header->format.data();  // One of the literals above.
  if (header->width <= 0 || header->height <= 0) {
    return absl::InvalidArgumentError(absl::StrCat(
        format, " header declares a zero or negative size (", header->width, "x", header->height,
        ")"));
  }
  const int64_t largest =
      std::max({header->width, header->height, header->tile_width, header->tile_height});
  if (largest > kMaxSide) {
    return absl::InvalidArgumentError(absl::StrCat(
        format, " header declares an absurd size (", header->width, "x", header->height,
        header->tile_width > 0
            ? absl::StrCat(", tiles of ", header->tile_width, "x", header->tile_height)
            : "",
        "): a side above ", kMaxSide));
  }
  return header;
}

}  // namespace vision

#include "vision/io/image_header.h"

#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace vision {
namespace {

constexpr int kWidth = 37;  // Not square, so a swapped width and height shows.
constexpr int kHeight = 23;
constexpr char kAccepted[] = "PNG, JPEG, WebP, TIFF, BMP or PNM";

cv::Mat Picture(int channels) {
  cv::Mat img(kHeight, kWidth, CV_8UC(channels));
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols * channels; ++x) img.ptr(y)[x] = static_cast<uchar>(x * 7 + y * 3);
  }
  return img;
}

std::string Encode(const std::string& ext, const cv::Mat& img,
                   const std::vector<int>& params = {}) {
  std::vector<uchar> buffer;
  EXPECT_TRUE(cv::imencode(ext, img, buffer, params)) << ext;
  return std::string(buffer.begin(), buffer.end());
}

void Put(std::string* out, uint32_t value, int bytes, bool big_endian = false) {
  for (int i = 0; i < bytes; ++i) {
    const int shift = 8 * (big_endian ? bytes - 1 - i : i);
    out->push_back(static_cast<char>((value >> shift) & 0xFF));
  }
}

struct TiffEntry {
  uint32_t tag;
  uint32_t type;  // 3 SHORT, 4 LONG
  uint32_t value;
};

// A TIFF header and one IFD of single-valued entries; no pixel data.
std::string Tiff(const std::vector<TiffEntry>& entries, bool big_endian = false) {
  std::string out = big_endian ? std::string("MM\0*", 4) : std::string("II*\0", 4);
  Put(&out, 8, 4, big_endian);
  Put(&out, static_cast<uint32_t>(entries.size()), 2, big_endian);
  for (const TiffEntry& e : entries) {
    Put(&out, e.tag, 2, big_endian);
    Put(&out, e.type, 2, big_endian);
    Put(&out, 1, 4, big_endian);
    if (e.type == 3) {
      Put(&out, e.value, 2, big_endian);
      Put(&out, 0, 2, big_endian);
    } else {
      Put(&out, e.value, 4, big_endian);
    }
  }
  Put(&out, 0, 4, big_endian);  // No next IFD.
  return out;
}

std::string Png(uint32_t width, uint32_t height) {
  std::string out("\x89PNG\r\n\x1A\n", 8);
  Put(&out, 13, 4, true);
  out += "IHDR";
  Put(&out, width, 4, true);
  Put(&out, height, 4, true);
  out += std::string("\x08\x00\x00\x00\x00", 5);  // 8-bit gray.
  Put(&out, 0, 4, true);                          // CRC, which the reader does not check.
  return out;
}

std::string Bmp(uint32_t info_size, uint32_t width, uint32_t height) {
  std::string out = "BM";
  Put(&out, 0, 4);   // File size.
  Put(&out, 0, 4);   // Reserved.
  Put(&out, 54, 4);  // Pixel offset.
  Put(&out, info_size, 4);
  Put(&out, width, 4);
  Put(&out, height, 4);
  Put(&out, 1, 2);
  Put(&out, 24, 2);
  out.append(24, '\0');
  return out;
}

struct Sample {
  std::string name;
  std::string bytes;
  std::string_view format;
};

std::vector<Sample> EncodedSamples() {
  const std::string jpeg = Encode(".jpg", Picture(3));
  const std::string bmp = Encode(".bmp", Picture(3));
  std::vector<Sample> samples = {
      {"png gray", Encode(".png", Picture(1)), "PNG"},
      {"png colour", Encode(".png", Picture(3)), "PNG"},
      {"jpeg", jpeg, "JPEG"},
      {"jpeg progressive", Encode(".jpg", Picture(1), {cv::IMWRITE_JPEG_PROGRESSIVE, 1}), "JPEG"},
      {"webp lossless", Encode(".webp", Picture(3)), "WebP"},
      {"webp lossy", Encode(".webp", Picture(3), {cv::IMWRITE_WEBP_QUALITY, 80}), "WebP"},
      {"webp lossy alpha", Encode(".webp", Picture(4), {cv::IMWRITE_WEBP_QUALITY, 80}), "WebP"},
      {"tiff gray", Encode(".tiff", Picture(1)), "TIFF"},
      {"tiff colour", Encode(".tiff", Picture(3)), "TIFF"},
      {"bmp gray", Encode(".bmp", Picture(1)), "BMP"},
      {"bmp colour", bmp, "BMP"},
      {"pgm", Encode(".pgm", Picture(1)), "PNM"},
      {"ppm", Encode(".ppm", Picture(3)), "PNM"},
      {"pgm ascii", Encode(".pgm", Picture(1), {cv::IMWRITE_PXM_BINARY, 0}), "PNM"},
      {"pbm", Encode(".pbm", Picture(1)), "PNM"},
  };
  // Variants OpenCV's encoders do not write but its decoders read.
  samples.push_back(
      {"jpeg with fill bytes, TEM and RST before the frame",
       jpeg.substr(0, 2) + std::string("\xFF\xFF\xFF\x01\xFF\xD3", 6) + jpeg.substr(2), "JPEG"});
  std::string top_down = bmp;
  const uint32_t negative_height = static_cast<uint32_t>(-kHeight);
  for (int i = 0; i < 4; ++i) top_down[22 + i] = static_cast<char>(negative_height >> (8 * i));
  samples.push_back({"bmp top-down", top_down, "BMP"});
  std::string core = "BM";  // BITMAPCOREHEADER, 24-bit, rows padded to 4 bytes.
  const uint32_t row_bytes = (kWidth * 3 + 3) / 4 * 4;
  Put(&core, 26 + row_bytes * kHeight, 4);
  Put(&core, 0, 4);
  Put(&core, 26, 4);
  Put(&core, 12, 4);
  Put(&core, kWidth, 2);
  Put(&core, kHeight, 2);
  Put(&core, 1, 2);
  Put(&core, 24, 2);
  core.append(row_bytes * kHeight, '\x40');
  samples.push_back({"bmp core header", core, "BMP"});
  std::string pgm = "P5 # a comment\n#another\r\t" + std::to_string(kWidth) + "\n# and\n " +
                    std::to_string(kHeight) + " 255\n";
  pgm.append(kWidth * kHeight, '\x80');
  samples.push_back({"pgm with comments", pgm, "PNM"});
  return samples;
}

TEST(ReadImageHeader, ReadsTheSizeOfEveryAcceptedFormat) {
  for (const Sample& sample : EncodedSamples()) {
    SCOPED_TRACE(sample.name);
    const absl::StatusOr<ImageHeader> header = ReadImageHeader(sample.bytes);
    ASSERT_TRUE(header.ok()) << header.status();
    EXPECT_EQ(header->format, sample.format);
    EXPECT_EQ(header->width, kWidth);
    EXPECT_EQ(header->height, kHeight);
    EXPECT_EQ(header->tile_width, 0);
    // The decoders must read the same size, or the header's bound would mean nothing.
    const std::vector<uchar> buffer(sample.bytes.begin(), sample.bytes.end());
    const cv::Mat decoded = cv::imdecode(buffer, cv::IMREAD_UNCHANGED);
    EXPECT_EQ(decoded.cols, kWidth);
    EXPECT_EQ(decoded.rows, kHeight);
  }
}

TEST(ReadImageHeader, SamplesCoverEveryWebpChunkKind) {
  const std::vector<Sample> samples = EncodedSamples();
  std::vector<std::string> chunks;
  for (const Sample& sample : samples) {
    if (sample.format == "WebP") chunks.push_back(sample.bytes.substr(12, 4));
  }
  EXPECT_EQ(chunks, (std::vector<std::string>{"VP8L", "VP8 ", "VP8X"}));
}

TEST(ReadImageHeader, EveryPrefixIsAnErrorOrTheRightSize) {
  for (const Sample& sample : EncodedSamples()) {
    SCOPED_TRACE(sample.name);
    for (size_t size = 0; size <= sample.bytes.size(); ++size) {
      // A copy of exactly `size` bytes, so that the address sanitizer sees any read past the end.
      const std::vector<char> prefix(sample.bytes.begin(), sample.bytes.begin() + size);
      const absl::StatusOr<ImageHeader> header =
          ReadImageHeader(std::string_view(prefix.data(), prefix.size()));
      if (header.ok()) {
        EXPECT_EQ(header->format, sample.format) << size;
        EXPECT_EQ(header->width, kWidth) << size;
        EXPECT_EQ(header->height, kHeight) << size;
      } else {
        EXPECT_EQ(header.status().code(), absl::StatusCode::kInvalidArgument) << size;
      }
    }
  }
}

TEST(ReadImageHeader, SurvivesCorruptedHeaderBytes) {
  for (const Sample& sample : EncodedSamples()) {
    SCOPED_TRACE(sample.name);
    for (size_t at = 0; at < std::min<size_t>(sample.bytes.size(), 80); ++at) {
      for (const char value : {'\x00', '\x01', '\x7F', '\x80', '\xFF'}) {
        std::string corrupt = sample.bytes;
        corrupt[at] = value;
        const absl::StatusOr<ImageHeader> header = ReadImageHeader(corrupt);
        if (header.ok()) {
          EXPECT_GE(header->width, 1);
          EXPECT_GE(header->height, 1);
          EXPECT_LE(header->width, std::numeric_limits<int32_t>::max());
          EXPECT_LE(header->height, std::numeric_limits<int32_t>::max());
        } else {
          EXPECT_EQ(header.status().code(), absl::StatusCode::kInvalidArgument);
        }
      }
    }
  }
}

void ExpectRefused(std::string_view bytes, const std::string& why) {
  const absl::StatusOr<ImageHeader> header = ReadImageHeader(bytes);
  ASSERT_FALSE(header.ok()) << header->format << " " << header->width << "x" << header->height;
  EXPECT_EQ(header.status().code(), absl::StatusCode::kInvalidArgument) << header.status();
  EXPECT_NE(header.status().message().find(why), std::string::npos) << header.status();
}

TEST(ReadImageHeader, RefusesHostileJpeg) {
  // APP0 claims 0x100 bytes in a 10-byte file.
  ExpectRefused(std::string("\xFF\xD8\xFF\xE0\x01\x00JFIF", 10), "runs past the end");
  ExpectRefused(std::string("\xFF\xD8\xFF\xE0\x00\x01", 6), "length 1");
  ExpectRefused(std::string("\xFF\xD8\xFF\xFF\xFF", 5), "truncated");
  ExpectRefused(std::string("\xFF\xD8\xFF\xDA\x00\x08", 6), "before the frame header");  // SOS
  ExpectRefused(std::string("\xFF\xD8\xFF\xD9", 4), "before the frame header");          // EOI
  ExpectRefused(std::string("\xFF\xD8\xFF\xE0\x00\x02\x00\xFF\xC0", 9), "no marker at byte 6");
  // SOF0 of 17 bytes: precision 8, height 0 (a DNL height, which libjpeg does not support).
  ExpectRefused(std::string("\xFF\xD8\xFF\xC0\x00\x11\x08\x00\x00\x00\x10\x01", 12),
                "zero or negative size (16x0)");
  ExpectRefused(std::string("\xFF\xD8\xFF\xC0\x00\x11\x08\x00", 8), "truncated");
  // DHT (C4) is not a frame header, whatever its length: skipped, then the file ends.
  ExpectRefused(std::string("\xFF\xD8\xFF\xC4\x00\x04\x00\x10", 8), "truncated");
}

TEST(ReadImageHeader, ReadsAFrameHeaderAfterOtherSegments) {
  // COM, DHT, then SOF2 (progressive) for 640x480.
  const std::string jpeg("\xFF\xD8\xFF\xFE\x00\x04hi\xFF\xC4\x00\x02\xFF\xC2\x00\x11\x08\x01\xE0"
                         "\x02\x80\x03", 22);
  const absl::StatusOr<ImageHeader> header = ReadImageHeader(jpeg);
  ASSERT_TRUE(header.ok()) << header.status();
  EXPECT_EQ(header->width, 640);
  EXPECT_EQ(header->height, 480);
}

TEST(ReadImageHeader, RefusesHostileTiff) {
  std::string many_entries = std::string("II*\0", 4) + std::string("\x08\0\0\0\xFF\xFF", 6);
  many_entries.resize(30, '\0');  // 65535 entries declared, room for 1.
  ExpectRefused(many_entries, "65535 entries run past the end (30 bytes)");
  ExpectRefused(std::string("II*\0\x00\x10\x00\x00", 8) + std::string(8, '\0'),
                "first IFD at byte 4096 is past the end");
  ExpectRefused(std::string("MM\0*\xFF\xFF\xFF\xFF", 8), "past the end");
  ExpectRefused(std::string("II*\0\x08\0\0", 7), "truncated");
  ExpectRefused(Tiff({{256, 3, 16}}), "no ImageWidth or ImageLength");
  ExpectRefused(Tiff({{256, 3, 16}, {257, 3, 16}, {256, 4, 100000}}), "tag 256 appears twice");
  ExpectRefused(Tiff({{256, 1, 16}, {257, 3, 16}}), "type 1, not SHORT or LONG");
  ExpectRefused(Tiff({{256, 3, 16}, {257, 3, 16}, {277, 3, 65535}}), "65535 samples per pixel");
  ExpectRefused(Tiff({{256, 3, 16}, {257, 3, 16}, {322, 3, 16}}), "tile width without");
  ExpectRefused(Tiff({{256, 3, 16}, {257, 3, 16}, {322, 3, 0}, {323, 3, 16}}), "tiles of 0x16");
  ExpectRefused(Tiff({{256, 3, 16}, {257, 3, 16}, {32997, 3, 4}}), "volumetric");
  ExpectRefused(Tiff({{256, 4, 0xFFFFFFFF}, {257, 3, 16}}), "absurd size (4294967295x16)");
  ExpectRefused(Tiff({{256, 3, 0}, {257, 3, 16}}), "zero or negative size");
  std::string two_values = Tiff({{256, 3, 16}, {257, 3, 16}});
  two_values[10 + 4] = 2;  // ImageWidth's value count.
  ExpectRefused(two_values, "tag 256 has 2 values");
}

TEST(ReadImageHeader, ReadsTiffEitherWayRoundWithTiles) {
  const std::vector<TiffEntry> entries = {
      {256, 4, 70000}, {257, 3, 300}, {277, 3, 3}, {322, 3, 256}, {323, 4, 512}};
  for (const bool big_endian : {false, true}) {
    const absl::StatusOr<ImageHeader> header = ReadImageHeader(Tiff(entries, big_endian));
    ASSERT_TRUE(header.ok()) << header.status();
    EXPECT_EQ(header->format, "TIFF");
    EXPECT_EQ(header->width, 70000);
    EXPECT_EQ(header->height, 300);
    EXPECT_EQ(header->tile_width, 256);
    EXPECT_EQ(header->tile_height, 512);
  }
}

TEST(ReadImageHeader, RefusesHostileBmp) {
  ExpectRefused(Bmp(40, 16, 0x80000000), "absurd size (16x2147483648)");  // height INT32_MIN
  ExpectRefused(Bmp(40, static_cast<uint32_t>(-16), 16), "zero or negative size (-16x16)");
  ExpectRefused(Bmp(40, 16, 0), "zero or negative size");
  ExpectRefused(Bmp(20, 16, 16), "info header of 20 bytes");
  ExpectRefused(Bmp(0xFFFFFFF0, 16, 16), "info header of -16 bytes");
  ExpectRefused(Bmp(40, 16, 16).substr(0, 25), "truncated");
  const absl::StatusOr<ImageHeader> top_down =
      ReadImageHeader(Bmp(124, 16, static_cast<uint32_t>(-9)));
  ASSERT_TRUE(top_down.ok()) << top_down.status();
  EXPECT_EQ(top_down->height, 9);
}

TEST(ReadImageHeader, RefusesHostilePnm) {
  ExpectRefused("P5 123456789012345678901234567890 10 255\n", "a size above 2147483647");
  ExpectRefused("P6\n2147483648 1 255\n", "a size above 2147483647");
  ExpectRefused("P5 10 x 255\n", "where a number should start");
  ExpectRefused("P5 10 2", "truncated");  // The height could go on: OpenCV needs the byte after.
  ExpectRefused("P5 # a comment to the end", "truncated");
  ExpectRefused("P2 0 10 255\n", "zero or negative size (0x10)");
  // OpenCV takes the byte after a number whatever it is, so "10#" does not start a comment.
  const std::string pgm = "P5\n10#4 255\n" + std::string(40, '\x10');
  const absl::StatusOr<ImageHeader> header = ReadImageHeader(pgm);
  ASSERT_TRUE(header.ok()) << header.status();
  EXPECT_EQ(header->width, 10);
  EXPECT_EQ(header->height, 4);
  const cv::Mat decoded = cv::imdecode(std::vector<uchar>(pgm.begin(), pgm.end()),
                                       cv::IMREAD_UNCHANGED);
  EXPECT_EQ(decoded.size(), cv::Size(10, 4));
}

TEST(ReadImageHeader, RefusesHostilePngAndWebp) {
  ExpectRefused(Png(0, 16), "zero or negative size (0x16)");
  ExpectRefused(Png(0x80000000, 16), "absurd size (2147483648x16)");
  std::string not_ihdr = Png(16, 16);
  not_ihdr[12] = 'i';
  ExpectRefused(not_ihdr, "not a 13-byte IHDR");
  ExpectRefused(Png(16, 16).substr(0, 23), "truncated");
  const std::string riff("RIFF\x40\0\0\0WEBP", 12);
  ExpectRefused(riff + "ALPH" + std::string(20, '\0'), "is not VP8, VP8L or VP8X");
  ExpectRefused(riff + std::string("VP8L\x10\0\0\0\x2F\0\0\0\x20", 13), "VP8L version 1");
  ExpectRefused(riff + std::string("VP8L\x10\0\0\0\x2E\0\0\0\0", 13), "VP8L signature");
  ExpectRefused(riff + std::string("VP8 \x10\0\0\0\x01\0\0\x9D\x01\x2A\x10\0\x10\0", 18),
                "key frame");
  ExpectRefused(riff + std::string("VP8 \x10\0\0\0\x00\0\0\x9D\x01\x2B\x10\0\x10\0", 18),
                "start code");
  ExpectRefused(riff + std::string("VP8 \x10\0\0\0\x00\0\0\x9D\x01\x2A\x00\xC0\x10\0", 18),
                "zero or negative size (0x16)");  // Only scale bits set.
  ExpectRefused(riff + std::string("VP8X\x04\0\0\0", 8) + std::string(10, '\0'), "VP8X chunk of 4");
}

TEST(ReadImageHeader, RefusesFormatsItDoesNotKnow) {
  const std::vector<std::string> others = {
      std::string("\x76\x2F\x31\x01\x02\0\0\0", 8),          // OpenEXR
      std::string("\0\0\0\x0CjP  \r\n\x87\n", 12),           // JPEG 2000 (JP2)
      std::string("\xFF\x4F\xFF\x51\0\x2F", 6),              // JPEG 2000 codestream
      std::string("\x59\xA6\x6A\x95\0\0\0\x10", 8),          // Sun raster
      "#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n",                // Radiance HDR
      "P7\nWIDTH 4\nHEIGHT 4\nDEPTH 1\nMAXVAL 255\nENDHDR\n",  // PAM
      "PF\n4 4\n-1\n",                                       // PFM
      "GIF89a\x10\0\x10\0",                                  // GIF
      "P5",                                                  // PNM cut before the whitespace
      std::string("II+\0\x08\0\0\0", 8),                     // BigTIFF
      "",
  };
  for (const std::string& bytes : others) {
    SCOPED_TRACE(bytes);
    ExpectRefused(bytes, kAccepted);
  }
  ExpectRefused(std::string("\x76\x2F\x31\x01", 4), "starts with 0x762f3101");
}

}  // namespace
}  // namespace vision

#include "vision/io/image_io.h"

#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace vision {
namespace {

std::string Encode(const std::string& ext, const cv::Mat& img,
                   const std::vector<int>& params = {}) {
  std::vector<uchar> buffer;
  EXPECT_TRUE(cv::imencode(ext, img, buffer, params)) << ext;
  return std::string(buffer.begin(), buffer.end());
}

std::string EncodePng(const cv::Mat& img) { return Encode(".png", img); }

void Put(std::string* out, uint32_t value, int bytes, bool big_endian) {
  for (int i = 0; i < bytes; ++i) {
    const int shift = 8 * (big_endian ? bytes - 1 - i : i);
    out->push_back(static_cast<char>((value >> shift) & 0xFF));
  }
}

void ExpectRefusedFromHeader(std::string_view bytes, const std::string& size) {
  const absl::StatusOr<cv::Mat> gray = DecodeGray(bytes, 1 << 20);
  ASSERT_FALSE(gray.ok()) << gray->cols << "x" << gray->rows;
  EXPECT_EQ(gray.status().code(), absl::StatusCode::kInvalidArgument);
  // The size the header declares, not one a decode (or a reduced decode) measured.
  EXPECT_NE(gray.status().message().find(size), std::string::npos) << gray.status();
  EXPECT_NE(gray.status().message().find("limit"), std::string::npos) << gray.status();
}

TEST(DecodeGray, DecodesColourToGray) {
  cv::Mat bgr(30, 40, CV_8UC3, cv::Scalar(10, 200, 30));
  const auto gray = DecodeGray(EncodePng(bgr), 1 << 20);
  ASSERT_TRUE(gray.ok()) << gray.status();
  EXPECT_EQ(gray->type(), CV_8UC1);
  EXPECT_EQ(gray->cols, 40);
  EXPECT_EQ(gray->rows, 30);
}

TEST(DecodeGray, RejectsEmptyCorruptAndOversized) {
  EXPECT_EQ(DecodeGray("", 100).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodeGray("definitely not a picture", 100).status().code(),
            absl::StatusCode::kInvalidArgument);
  std::string png = EncodePng(cv::Mat(100, 100, CV_8UC1, cv::Scalar(7)));
  EXPECT_EQ(DecodeGray(png.substr(0, png.size() / 2), 1 << 20).status().code(),
            absl::StatusCode::kInvalidArgument);
  const auto big = DecodeGray(png, 5000);
  EXPECT_EQ(big.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(big.status().message().find("limit"), std::string::npos);
}

TEST(DecodeGray, DecodesEveryAcceptedFormat) {
  cv::Mat bgr(23, 37, CV_8UC3);
  cv::randu(bgr, 0, 256);
  cv::Mat bgra(23, 37, CV_8UC4, cv::Scalar(10, 200, 30, 255));
  const std::vector<std::string> encoded = {
      Encode(".png", bgr),  Encode(".jpg", bgr),  Encode(".webp", bgr),
      Encode(".webp", bgr, {cv::IMWRITE_WEBP_QUALITY, 80}),
      Encode(".webp", bgra, {cv::IMWRITE_WEBP_QUALITY, 80}),
      Encode(".tiff", bgr), Encode(".bmp", bgr),  Encode(".pgm", cv::Mat(23, 37, CV_8UC1)),
      Encode(".ppm", bgr),  Encode(".pbm", cv::Mat(23, 37, CV_8UC1, cv::Scalar(0)))};
  for (const std::string& bytes : encoded) {
    SCOPED_TRACE(bytes.substr(0, 4));
    const absl::StatusOr<cv::Mat> gray = DecodeGray(bytes, 1 << 20);
    ASSERT_TRUE(gray.ok()) << gray.status();
    EXPECT_EQ(gray->type(), CV_8UC1);
    EXPECT_EQ(gray->size(), cv::Size(37, 23));
  }
}

TEST(DecodeGray, DecodesPicturesSmallerThanEightPixels) {
  // A 1/8 reduced decode of these is empty: no size can be read from it.
  const absl::StatusOr<cv::Mat> gray = DecodeGray(EncodePng(cv::Mat(2, 3, CV_8UC1)), 100);
  ASSERT_TRUE(gray.ok()) << gray.status();
  EXPECT_EQ(gray->size(), cv::Size(3, 2));
}

TEST(DecodeGray, RefusesFormatsWithoutASizeCheck) {
  // OpenCV decodes these, but the header reader does not know them, so their size is unbounded.
  const cv::Mat gray(64, 64, CV_8UC1, cv::Scalar(100));  // Not smaller: OpenJPEG refuses it.
  const cv::Mat real(64, 64, CV_32FC1, cv::Scalar(0.5));
  const std::vector<std::pair<std::string, cv::Mat>> others = {
      {".ras", gray}, {".pam", gray}, {".jp2", gray},
      {".hdr", real}, {".pfm", real}, {".exr", real}};
  int refused = 0;
  for (const auto& [ext, img] : others) {
    SCOPED_TRACE(ext);
    std::vector<uchar> buffer;
    try {
      if (!cv::imencode(ext, img, buffer)) continue;
    } catch (const cv::Exception&) {
      continue;  // An encoder this OpenCV build does not have (or has disabled).
    }
    if (cv::imdecode(buffer, cv::IMREAD_GRAYSCALE).empty()) continue;
    const absl::StatusOr<cv::Mat> decoded =
        DecodeGray(std::string_view(reinterpret_cast<const char*>(buffer.data()), buffer.size()),
                   1 << 20);
    EXPECT_EQ(decoded.status().code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(decoded.status().message().find("PNG, JPEG, WebP, TIFF, BMP or PNM"),
              std::string::npos)
        << decoded.status();
    ++refused;
  }
  EXPECT_GE(refused, 4);  // Sun raster, PAM, HDR and PFM are built into OpenCV itself.
}

TEST(DecodeGray, RefusesAPngBombFromItsHeader) {
  const std::string png = EncodePng(cv::Mat(4000, 4000, CV_8UC1, cv::Scalar(0)));
  ASSERT_EQ(png.substr(12, 4), "IHDR");
  // Signature (8) and IHDR (4 + 4 + 13 + 4): what is left cannot be decoded, only its header read.
  ExpectRefusedFromHeader(png.substr(0, 33), "4000x4000");
  std::string corrupt = png;
  for (size_t i = 45; i < corrupt.size() - 12; i += 97) corrupt[i] ^= 0x5A;  // IDAT data and CRC.
  ExpectRefusedFromHeader(corrupt, "4000x4000");
  ExpectRefusedFromHeader(png, "4000x4000");
}

TEST(DecodeGray, RefusesJpegAndWebpBombsFromTheirHeaders) {
  const cv::Mat small(48, 64, CV_8UC3, cv::Scalar(40, 80, 120));
  const std::string jpeg = Encode(".jpg", small);
  const size_t sof = jpeg.find("\xFF\xC0");
  ASSERT_NE(sof, std::string::npos);
  ASSERT_LT(sof, jpeg.find("\xFF\xDA"));
  std::string big_jpeg = jpeg.substr(0, sof + 2 + 17);  // Up to the end of the frame header.
  big_jpeg.replace(sof + 5, 4, std::string("\x0F\xA0\x0F\xA0", 4));  // Height, width 4000.
  ExpectRefusedFromHeader(big_jpeg, "4000x4000");

  // Lossless (VP8L), lossy (VP8 ) and lossy with alpha (VP8X), cut after their size fields.
  std::string vp8l = Encode(".webp", small).substr(0, 25);
  ASSERT_EQ(vp8l.substr(12, 4), "VP8L");
  const uint32_t sizes = (4000 - 1) | (4000 - 1) << 14;
  for (int i = 0; i < 4; ++i) {
    const uint32_t keep = i == 3 ? 0xF0 : 0;  // Alpha and version bits.
    vp8l[21 + i] = static_cast<char>((vp8l[21 + i] & keep) | ((sizes >> (8 * i)) & ~keep & 0xFF));
  }
  ExpectRefusedFromHeader(vp8l, "4000x4000");
  std::string vp8 = Encode(".webp", small, {cv::IMWRITE_WEBP_QUALITY, 80}).substr(0, 30);
  ASSERT_EQ(vp8.substr(12, 4), "VP8 ");
  vp8.replace(26, 4, std::string("\xA0\x0F\xA0\x0F", 4));
  ExpectRefusedFromHeader(vp8, "4000x4000");
  cv::Mat bgra(48, 64, CV_8UC4, cv::Scalar(40, 80, 120, 128));
  std::string vp8x = Encode(".webp", bgra, {cv::IMWRITE_WEBP_QUALITY, 80}).substr(0, 30);
  ASSERT_EQ(vp8x.substr(12, 4), "VP8X");
  vp8x.replace(24, 6, std::string("\x9F\x0F\x00\x9F\x0F\x00", 6));  // 3999 = 0x0F9F, minus one.
  ExpectRefusedFromHeader(vp8x, "4000x4000");
}

TEST(DecodeGray, RefusesTiffTilesAboveTheLimit) {
  // 16x16 pixels in one 4096x4096 tile: the decoder would buffer and fill the whole tile.
  std::string tiff("II*\0\x08\0\0\0", 8);
  const std::vector<std::pair<uint32_t, uint32_t>> entries = {
      {256, 16}, {257, 16}, {258, 8}, {259, 8}, {262, 1}, {277, 1}, {322, 4096}, {323, 4096},
      {324, 200}, {325, 10}};
  Put(&tiff, static_cast<uint32_t>(entries.size()), 2, false);
  for (const auto& [tag, value] : entries) {
    Put(&tiff, tag, 2, false);
    Put(&tiff, 4, 2, false);  // LONG
    Put(&tiff, 1, 4, false);
    Put(&tiff, value, 4, false);
  }
  Put(&tiff, 0, 4, false);
  tiff.resize(210, '\0');
  const absl::StatusOr<cv::Mat> gray = DecodeGray(tiff, 1 << 20);
  EXPECT_EQ(gray.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(gray.status().message().find("tiles are 4096x4096"), std::string::npos)
      << gray.status();
  EXPECT_NE(gray.status().message().find("limit"), std::string::npos) << gray.status();
}

TEST(DecodeGray, AcceptsAJpegTurnedByItsExifOrientation) {
  const std::string jpeg = Encode(".jpg", cv::Mat(30, 40, CV_8UC1, cv::Scalar(90)));
  // APP1 "Exif": a little-endian TIFF whose IFD holds Orientation (0x0112) = 6, rotate 90 degrees.
  std::string exif("\xFF\xE1\x00\x22" "Exif\0\0II*\0\x08\0\0\0\x01\0", 20);
  exif += std::string("\x12\x01\x03\0\x01\0\0\0\x06\0\0\0\0\0\0\0", 16);
  const absl::StatusOr<cv::Mat> gray =
      DecodeGray(jpeg.substr(0, 2) + exif + jpeg.substr(2), 1 << 20);
  ASSERT_TRUE(gray.ok()) << gray.status();
  EXPECT_EQ(gray->size(), cv::Size(30, 40));  // Header 40x30, pixels turned upright.
}

TEST(GrayFromRaw, HonoursStrideAndLayout) {
  // 2x2 BGR with 2 padding bytes per row.
  const std::string bytes = std::string("\x00\x00\xff" "\xff\x00\x00" "PP"
                                        "\x00\xff\x00" "\xff\xff\xff" "PP", 16);
  const auto gray = GrayFromRaw(bytes, PixelLayout::kBgr8, 2, 2, 8, 100);
  ASSERT_TRUE(gray.ok()) << gray.status();
  EXPECT_EQ(gray->at<uchar>(0, 0), 76);   // red
  EXPECT_EQ(gray->at<uchar>(0, 1), 29);   // blue
  EXPECT_EQ(gray->at<uchar>(1, 0), 150);  // green
  EXPECT_EQ(gray->at<uchar>(1, 1), 255);
  const auto rgb = GrayFromRaw(bytes, PixelLayout::kRgb8, 2, 2, 8, 100);
  ASSERT_TRUE(rgb.ok());
  EXPECT_EQ(rgb->at<uchar>(0, 0), 29);  // the same bytes read as RGB: blue
}

TEST(GrayFromRaw, RejectsInconsistentFrames) {
  const std::string bytes(12, '\x10');
  EXPECT_FALSE(GrayFromRaw(bytes, PixelLayout::kGray8, 0, 3, 0, 100).ok());
  EXPECT_FALSE(GrayFromRaw(bytes, PixelLayout::kGray8, 4, 4, 0, 100).ok());  // needs 16 bytes
  EXPECT_FALSE(GrayFromRaw(bytes, PixelLayout::kGray8, 4, 3, 3, 100).ok());  // stride < row
  EXPECT_FALSE(GrayFromRaw(bytes, PixelLayout::kGray8, 4, 3, 0, 10).ok());   // pixel limit
  EXPECT_TRUE(GrayFromRaw(bytes, PixelLayout::kGray8, 4, 3, 0, 100).ok());
}

}  // namespace
}  // namespace vision

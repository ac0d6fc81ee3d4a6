#include "vision/image_io.h"

#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

namespace vision {
namespace {

std::string EncodePng(const cv::Mat& img) {
  std::vector<uchar> buffer;
  cv::imencode(".png", img, buffer);
  return std::string(buffer.begin(), buffer.end());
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

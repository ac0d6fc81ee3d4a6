#include "bench/hard_objects.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace bench {
namespace {

constexpr float kNightLevel = 12;   // gray level of the star field's sky
constexpr float kBlobGround = 128;  // gray level behind the blobs
constexpr double kBlobSigma = 4;    // px: enough to turn every disc edge into a ramp

double Uniform(std::mt19937& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

}  // namespace

cv::Mat StarField(cv::Size size, int stars, std::mt19937& rng) {
  cv::Mat sky(size, CV_32F, cv::Scalar(kNightLevel));
  for (int i = 0; i < stars; ++i) {
    const double x = Uniform(rng, 0, size.width - 1);
    const double y = Uniform(rng, 0, size.height - 1);
    const double sigma = Uniform(rng, 0.8, 2.5);
    const double peak = Uniform(rng, 40, 240);
    const int r = static_cast<int>(std::ceil(3 * sigma));
    const int x0 = std::max(0, static_cast<int>(x) - r);
    const int x1 = std::min(size.width - 1, static_cast<int>(x) + r);
    const int y0 = std::max(0, static_cast<int>(y) - r);
    const int y1 = std::min(size.height - 1, static_cast<int>(y) + r);
    for (int v = y0; v <= y1; ++v) {
      float* row = sky.ptr<float>(v);
      for (int u = x0; u <= x1; ++u) {
        const double d2 = (u - x) * (u - x) + (v - y) * (v - y);
        row[u] += static_cast<float>(peak * std::exp(-d2 / (2 * sigma * sigma)));
      }
    }
  }
  cv::Mat gray;
  sky.convertTo(gray, CV_8U);  // saturates where stars overlap
  return gray;
}

cv::Mat SoftBlobs(cv::Size size, int blobs, std::mt19937& rng) {
  cv::Mat canvas(size, CV_8U, cv::Scalar(kBlobGround));
  const double max_radius = 0.15 * std::min(size.width, size.height);
  for (int i = 0; i < blobs; ++i) {
    const cv::Point centre(static_cast<int>(Uniform(rng, 0, size.width)),
                           static_cast<int>(Uniform(rng, 0, size.height)));
    const int radius = static_cast<int>(Uniform(rng, 0.3 * max_radius, max_radius));
    const int level = static_cast<int>(Uniform(rng, 30, 225));
    cv::circle(canvas, centre, radius, cv::Scalar(level), cv::FILLED, cv::LINE_AA);
  }
  cv::GaussianBlur(canvas, canvas, cv::Size(), kBlobSigma);
  return canvas;
}

cv::Mat LookalikeVariant(const cv::Mat& p, const cv::Mat& q, double shared, Side side) {
  const double f =
      std::max(static_cast<double>(p.cols) / q.cols, static_cast<double>(p.rows) / q.rows);
  const cv::Size cover(std::max(p.cols, static_cast<int>(std::ceil(q.cols * f))),
                       std::max(p.rows, static_cast<int>(std::ceil(q.rows * f))));
  cv::Mat q_cover;
  cv::resize(q, q_cover, cover, 0, 0, f < 1 ? cv::INTER_AREA : cv::INTER_CUBIC);
  const cv::Mat q_fit =
      q_cover(cv::Rect((cover.width - p.cols) / 2, (cover.height - p.rows) / 2, p.cols, p.rows));
  const int w = static_cast<int>(std::lround((1 - shared) * p.cols));
  const int h = static_cast<int>(std::lround((1 - shared) * p.rows));
  cv::Rect band;
  switch (side) {
    case Side::kLeft:
      band = cv::Rect(0, 0, w, p.rows);
      break;
    case Side::kRight:
      band = cv::Rect(p.cols - w, 0, w, p.rows);
      break;
    case Side::kTop:
      band = cv::Rect(0, 0, p.cols, h);
      break;
    case Side::kBottom:
      band = cv::Rect(0, p.rows - h, p.cols, h);
      break;
  }
  cv::Mat variant = p.clone();
  q_fit(band).copyTo(variant(band));
  return variant;
}

}  // namespace bench

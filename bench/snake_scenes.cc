#include "bench/snake_scenes.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"

namespace bench {

namespace {

constexpr double kPi = std::numbers::pi;
constexpr int kOutlineVertices = 360;

// Smooth noise of standard deviation `sigma`: white noise on a grid `cell` pixels apart,
// interpolated bicubically.
cv::Mat SmoothNoise(cv::RNG& rng, cv::Size size, int cell, double sigma) {
  cv::Mat coarse(size.height / cell + 2, size.width / cell + 2, CV_32F);
  rng.fill(coarse, cv::RNG::NORMAL, 0, 1);
  cv::Mat fine;
  cv::resize(coarse, fine, cv::Size(coarse.cols * cell, coarse.rows * cell), 0, 0,
             cv::INTER_CUBIC);
  fine = fine(cv::Rect(0, 0, size.width, size.height)).clone();
  cv::Scalar mean, stddev;
  cv::meanStdDev(fine, mean, stddev);
  fine = (fine - mean[0]) * (sigma / std::max(stddev[0], 1e-9));
  return fine;
}

}  // namespace

cv::Mat PolygonMask(const std::vector<cv::Point2d>& polygon, cv::Size size) {
  cv::Mat mask = cv::Mat::zeros(size, CV_8UC1);
  const size_t n = polygon.size();
  if (n < 3) return mask;
  double y_min = polygon[0].y, y_max = polygon[0].y;
  for (const cv::Point2d& p : polygon) y_min = std::min(y_min, p.y), y_max = std::max(y_max, p.y);
  std::vector<double> crossings;
  // Even-odd scan lines through the pixel centres; an edge counts on [y0, y1) so a vertex on a
  // scan line is crossed once.
  for (int y = std::max(0, static_cast<int>(std::ceil(y_min)));
       y <= std::min(size.height - 1, static_cast<int>(std::floor(y_max))); ++y) {
    crossings.clear();
    for (size_t i = 0, j = n - 1; i < n; j = i++) {
      const cv::Point2d a = polygon[j], b = polygon[i];
      if ((a.y <= y && b.y > y) || (b.y <= y && a.y > y)) {
        crossings.push_back(a.x + (y - a.y) * (b.x - a.x) / (b.y - a.y));
      }
    }
    std::sort(crossings.begin(), crossings.end());
    uint8_t* row = mask.ptr<uint8_t>(y);
    for (size_t k = 0; k + 1 < crossings.size(); k += 2) {
      const int x0 = std::max(0, static_cast<int>(std::ceil(crossings[k])));
      const int x1 = std::min(size.width - 1, static_cast<int>(std::ceil(crossings[k + 1])) - 1);
      for (int x = x0; x <= x1; ++x) row[x] = 255;
    }
  }
  return mask;
}

double MaskIou(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat both, either;
  cv::bitwise_and(a != 0, b != 0, both);
  cv::bitwise_or(a != 0, b != 0, either);
  const int u = cv::countNonZero(either);
  return u == 0 ? 1.0 : cv::countNonZero(both) / static_cast<double>(u);
}

absl::StatusOr<SnakeSequence> RenderSnakeSequence(const SnakeSceneOptions& o) {
  if (o.frames < 2 || o.frames > 10000) return absl::InvalidArgumentError("frames in [2, 10000]");
  if (o.width < 64 || o.width > 4096 || o.height < 64 || o.height > 4096) {
    return absl::InvalidArgumentError("image sides in [64, 4096]");
  }
  if (!(o.radius_px > 4 && o.radius_px <= std::min(o.width, o.height) / 3.0)) {
    return absl::InvalidArgumentError("radius_px in (4, a third of the smaller side]");
  }
  if (!(o.lobe_depth >= 0 && o.lobe_depth <= 0.4) || !(o.speed_px >= 0) ||
      !std::isfinite(o.rotation_deg) || !(o.contrast >= -255 && o.contrast <= 255) ||
      !(o.background_texture >= 0) || !(o.object_texture >= 0) || !(o.noise_sigma >= 0) ||
      o.supersample < 1 || o.supersample > 8) {
    return absl::InvalidArgumentError("snake scene options out of range");
  }
  cv::RNG rng(o.seed);
  const cv::Size size(o.width, o.height);
  cv::Mat background = SmoothNoise(rng, size, 16, o.background_texture) + 90.0;
  const int side = static_cast<int>(std::ceil(3 * o.radius_px));
  const cv::Mat texture = SmoothNoise(rng, cv::Size(side, side), 6, o.object_texture);
  const double phase5 = rng.uniform(0.0, 2 * kPi);
  double heading = rng.uniform(0.0, 2 * kPi);
  double angle = rng.uniform(0.0, 2 * kPi);
  const double reach = o.radius_px * (1 + 1.25 * o.lobe_depth);
  const double margin = reach + 8;
  cv::Point2d centre(rng.uniform(margin, std::max(margin, o.width - margin)),
                     rng.uniform(margin, std::max(margin, o.height - margin)));

  SnakeSequence sequence;
  const int ss = o.supersample;
  for (int t = 0; t < o.frames; ++t) {
    const double depth = o.lobe_depth * (1 + 0.25 * std::sin(2 * kPi * t / 40.0));
    std::vector<cv::Point2d> outline(kOutlineVertices);
    for (int k = 0; k < kOutlineVertices; ++k) {
      const double phi = 2 * kPi * k / kOutlineVertices;
      const double r = o.radius_px *
                       (1 + depth * std::cos(3 * phi) + 0.3 * depth * std::cos(5 * phi + phase5));
      outline[k] = centre + r * cv::Point2d(std::cos(phi + angle), std::sin(phi + angle));
    }
    // Coverage of each pixel by the blob, from a supersampled mask of its bounding box.
    const cv::Rect box = cv::Rect(static_cast<int>(centre.x - reach) - 2,
                                  static_cast<int>(centre.y - reach) - 2,
                                  static_cast<int>(2 * reach) + 5,
                                  static_cast<int>(2 * reach) + 5) &
                         cv::Rect(0, 0, o.width, o.height);
    std::vector<cv::Point2d> fine(outline.size());
    for (size_t k = 0; k < outline.size(); ++k) {
      fine[k] = cv::Point2d((outline[k].x - box.x + 0.5) * ss - 0.5,
                            (outline[k].y - box.y + 0.5) * ss - 0.5);
    }
    cv::Mat coverage_box;
    PolygonMask(fine, box.size() * ss).convertTo(coverage_box, CV_32F, 1.0 / 255);
    cv::resize(coverage_box, coverage_box, box.size(), 0, 0, cv::INTER_AREA);
    cv::Mat coverage = cv::Mat::zeros(size, CV_32F);
    coverage_box.copyTo(coverage(box));

    // The blob's texture turns and moves with it.
    const cv::Mat to_image = cv::getRotationMatrix2D(cv::Point2f(side / 2.0f, side / 2.0f),
                                                     -angle * 180 / kPi, 1.0);
    cv::Mat affine = to_image.clone();
    affine.at<double>(0, 2) += centre.x - side / 2.0;
    affine.at<double>(1, 2) += centre.y - side / 2.0;
    cv::Mat object_texture;
    cv::warpAffine(texture, object_texture, affine, size, cv::INTER_LINEAR, cv::BORDER_REFLECT);

    cv::Mat noise(size, CV_32F);
    rng.fill(noise, cv::RNG::NORMAL, 0, o.noise_sigma);
    cv::Mat frame = background + coverage.mul(object_texture + o.contrast) + noise;
    cv::Mat frame8;
    frame.convertTo(frame8, CV_8U);
    sequence.frames.push_back(frame8);
    sequence.masks.push_back(PolygonMask(outline, size));
    sequence.outlines.push_back(std::move(outline));

    // A path that wanders (the heading drifts) and bounces off the margins.
    heading += rng.gaussian(0.15);
    centre += o.speed_px * cv::Point2d(std::cos(heading), std::sin(heading));
    if (centre.x < margin || centre.x > o.width - margin) {
      heading = kPi - heading;
      centre.x = std::clamp(centre.x, margin, o.width - margin);
    }
    if (centre.y < margin || centre.y > o.height - margin) {
      heading = -heading;
      centre.y = std::clamp(centre.y, margin, o.height - margin);
    }
    angle += o.rotation_deg * kPi / 180;
  }
  return sequence;
}

}  // namespace bench

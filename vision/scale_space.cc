#include "vision/scale_space.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace vision {
namespace {

// Blur that takes an image smoothed at `from` to `to` (both sigmas, same pixel grid).
void BlurTo(const cv::Mat& src, cv::Mat& dst, double from, double to) {
  const double extra = std::sqrt(std::max(0.0, to * to - from * from));
  if (extra < 0.05) {
    dst = src.clone();
  } else {
    cv::GaussianBlur(src, dst, cv::Size(), extra, extra, cv::BORDER_REFLECT_101);
  }
}

}  // namespace

ScaleSpace::ScaleSpace(const cv::Mat& gray, const ScaleSpaceOptions& options)
    : options_(options), width_(gray.cols), height_(gray.rows) {
  // Octave images carry blur 1.0 in their own pixels; the camera is assumed to give 0.5.
  constexpr double kOctaveBlur = 1.0;
  cv::Mat base;
  gray.convertTo(base, CV_32F, 1.0 / 255);
  BlurTo(base, base, 0.5, kOctaveBlur);

  const int levels = options_.levels_per_octave;
  while (std::min(base.cols, base.rows) >= options_.min_octave_size) {
    std::vector<cv::Mat> smoothed, harris, laplacian;
    for (int l = -1; l <= levels; ++l) {
      const double integration = sigma(l);
      const double derivation = std::max(kOctaveBlur, options_.derivation_ratio * integration);
      cv::Mat ld;
      BlurTo(base, ld, kOctaveBlur, derivation);
      cv::Mat dx, dy;
      cv::Sobel(ld, dx, CV_32F, 1, 0, 3, 1.0 / 8);
      cv::Sobel(ld, dy, CV_32F, 0, 1, 3, 1.0 / 8);
      cv::Mat xx = dx.mul(dx), yy = dy.mul(dy), xy = dx.mul(dy);
      cv::GaussianBlur(xx, xx, cv::Size(), integration, integration, cv::BORDER_REFLECT_101);
      cv::GaussianBlur(yy, yy, cv::Size(), integration, integration, cv::BORDER_REFLECT_101);
      cv::GaussianBlur(xy, xy, cv::Size(), integration, integration, cv::BORDER_REFLECT_101);
      // det - k trace^2, scale-normalised by derivation^4 so responses compare across levels.
      cv::Mat response = xx.mul(yy) - xy.mul(xy);
      cv::Mat trace = xx + yy;
      response -= options_.harris_k * trace.mul(trace);
      response *= std::pow(derivation, 4);
      // Normalised Laplacian at the integration scale: sigma^2 |Lxx + Lyy|.
      cv::Mat li, lap;
      BlurTo(base, li, kOctaveBlur, integration);
      cv::Laplacian(li, lap, CV_32F, 1, integration * integration, 0, cv::BORDER_REFLECT_101);
      lap = cv::abs(lap);
      smoothed.push_back(std::move(ld));
      harris.push_back(std::move(response));
      laplacian.push_back(std::move(lap));
    }
    // Next octave: smooth to twice the blur, then take every second pixel.
    cv::Mat next;
    BlurTo(base, next, kOctaveBlur, 2 * kOctaveBlur);
    cv::resize(next, base, cv::Size(next.cols / 2, next.rows / 2), 0, 0, cv::INTER_NEAREST);
    levels_.push_back(std::move(smoothed));
    harris_.push_back(std::move(harris));
    laplacian_.push_back(std::move(laplacian));
  }
}

double ScaleSpace::sigma(int level) const {
  return options_.first_sigma * std::pow(2.0, static_cast<double>(level) / options_.levels_per_octave);
}

std::vector<ScaleKeypoint> ScaleSpace::DetectCorners(int max_keypoints, double border) const {
  std::vector<ScaleKeypoint> corners;
  for (int o = 0; o < octaves(); ++o) {
    const double to_input = std::pow(2.0, o);
    for (int l = 0; l < options_.levels_per_octave; ++l) {
      const cv::Mat& r = harris_[o][l + 1];
      const cv::Mat& lap = laplacian_[o][l + 1];
      const cv::Mat& lap_below = laplacian_[o][l];
      const cv::Mat& lap_above = laplacian_[o][l + 2];
      const int margin = std::max(1, static_cast<int>(std::ceil(border * sigma(l))));
      for (int y = margin; y < r.rows - margin; ++y) {
        const float* row = r.ptr<float>(y);
        const float* up = r.ptr<float>(y - 1);
        const float* down = r.ptr<float>(y + 1);
        for (int x = margin; x < r.cols - margin; ++x) {
          const float v = row[x];
          if (v < options_.min_response) continue;
          if (v <= row[x - 1] || v < row[x + 1] || v <= up[x - 1] || v <= up[x] || v <= up[x + 1] ||
              v < down[x - 1] || v < down[x] || v < down[x + 1]) {
            continue;
          }
          const float s = lap.at<float>(y, x);
          if (s <= lap_below.at<float>(y, x) || s <= lap_above.at<float>(y, x)) continue;
          // Sub-pixel position from a parabola through the response on each axis.
          const float dxx = row[x - 1] - 2 * v + row[x + 1];
          const float dyy = up[x] - 2 * v + down[x];
          const float ox = dxx < 0 ? std::clamp(0.5f * (row[x - 1] - row[x + 1]) / dxx, -0.5f, 0.5f) : 0;
          const float oy = dyy < 0 ? std::clamp(0.5f * (up[x] - down[x]) / dyy, -0.5f, 0.5f) : 0;
          ScaleKeypoint k;
          k.x = static_cast<float>((x + ox + 0.5) * to_input - 0.5);
          k.y = static_cast<float>((y + oy + 0.5) * to_input - 0.5);
          k.sigma = static_cast<float>(sigma(l) * to_input);
          k.response = v;
          k.octave = o;
          k.level = l;
          corners.push_back(k);
        }
      }
    }
  }
  std::sort(corners.begin(), corners.end(),
            [](const ScaleKeypoint& a, const ScaleKeypoint& b) { return a.response > b.response; });
  if (static_cast<int>(corners.size()) > max_keypoints) corners.resize(max_keypoints);
  return corners;
}

}  // namespace vision

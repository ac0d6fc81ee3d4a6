#include "vision/planar/scale_space.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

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

// Sorts strongest first and keeps at most `max_keypoints`.
void KeepStrongest(int max_keypoints, std::vector<ScaleKeypoint>* keypoints) {
  std::sort(keypoints->begin(), keypoints->end(),
            [](const ScaleKeypoint& a, const ScaleKeypoint& b) { return a.response > b.response; });
  if (static_cast<int>(keypoints->size()) > max_keypoints) keypoints->resize(max_keypoints);
}

// The threshold a float compares with as a double would with `d`: v >= it exactly when
// double(v) >= d, so that the scans compare floats only.
float SmallestFloatAtLeast(double d) {
  const float f = static_cast<float>(d);
  return f < d ? std::nextafter(f, std::numeric_limits<float>::infinity()) : f;
}

// Octave images carry blur 1.0 in their own pixels; the camera is assumed to give 0.5.
constexpr double kOctaveBlur = 1.0;

}  // namespace

ScaleSpace::ScaleSpace(const cv::Mat& gray, const ScaleSpaceOptions& options)
    : options_(options) {
  cv::Mat input;
  gray.convertTo(input, CV_32F, 1.0 / 255);
  const int levels = options_.levels_per_octave;
  // The levels of one octave from its base image (blur kOctaveBlur in its own pixels), each
  // smoothed from the one below: small incremental kernels.
  const auto octave_levels = [&](const cv::Mat& base) {
    std::vector<cv::Mat> smoothed;
    double blur = kOctaveBlur;
    const cv::Mat* previous = &base;
    for (int l = -1; l <= levels; ++l) {
      cv::Mat ld;
      BlurTo(*previous, ld, blur, derivation(l));
      blur = derivation(l);
      smoothed.push_back(std::move(ld));
      previous = &smoothed.back();
    }
    return smoothed;
  };
  if (options_.upsample_max_pixels > 0 &&
      static_cast<double>(gray.cols) * gray.rows <= options_.upsample_max_pixels) {
    // Octave -1: the input doubled so that its pixel j is input pixel j / 2 (the grids share
    // their origin). The camera's 0.5 input pixels are kOctaveBlur doubled pixels.
    cv::Mat doubled;
    const cv::Matx23d twice(2, 0, 0, 0, 2, 0);
    cv::warpAffine(input, doubled, twice, cv::Size(2 * gray.cols, 2 * gray.rows), cv::INTER_LINEAR,
                   cv::BORDER_REPLICATE);
    levels_.push_back(octave_levels(doubled));
    first_octave_ = -1;
  }
  cv::Mat base;
  BlurTo(input, base, 0.5, kOctaveBlur);
  while (std::min(base.cols, base.rows) >= options_.min_octave_size) {
    levels_.push_back(octave_levels(base));
    // Next octave: smooth to twice the blur, then take every second pixel.
    cv::Mat next;
    BlurTo(base, next, kOctaveBlur, 2 * kOctaveBlur);
    cv::resize(next, base, cv::Size(next.cols / 2, next.rows / 2), 0, 0, cv::INTER_NEAREST);
  }
}

double ScaleSpace::ToInput(double octave_coordinate, int octave) {
  return std::ldexp(octave_coordinate, octave);
}

double ScaleSpace::ToOctave(double input_coordinate, int octave) {
  return std::ldexp(input_coordinate, -octave);
}

double ScaleSpace::sigma(int level) const {
  return options_.first_sigma * std::pow(2.0, static_cast<double>(level) / options_.levels_per_octave);
}

double ScaleSpace::derivation(int level) const {
  return std::max(kOctaveBlur, options_.derivation_ratio * sigma(level));
}

std::vector<ScaleKeypoint> ScaleSpace::DetectCorners(int max_keypoints, double border) const {
  std::vector<ScaleKeypoint> corners;
  // Scale-normalised Laplacian sigma_D^2 |Lxx + Lyy| at one pixel of a level, for scale selection.
  auto laplacian = [&](int o, int l, int x, int y) {
    const cv::Mat& img = image(o, l);
    const float* row = img.ptr<float>(y);
    const float v = row[x - 1] + row[x + 1] + img.ptr<float>(y - 1)[x] + img.ptr<float>(y + 1)[x] -
                    4 * row[x];
    const double d = derivation(l);
    return std::abs(v) * d * d;
  };
  cv::Mat dx, dy, xx, yy, xy, response;  // reused across levels: fresh buffers cost page faults
  const float min_response = SmallestFloatAtLeast(options_.min_response);
  std::vector<uint8_t> candidate(image(first_octave(), 0).cols);
  for (int o = first_octave(); o < end_octave(); ++o) {
    for (int l = 0; l < options_.levels_per_octave; ++l) {
      const cv::Mat& ld = image(o, l);
      const double integration = sigma(l);
      cv::Sobel(ld, dx, CV_32F, 1, 0, 3, 1.0 / 8);
      cv::Sobel(ld, dy, CV_32F, 0, 1, 3, 1.0 / 8);
      cv::multiply(dx, dx, xx);
      cv::multiply(dy, dy, yy);
      cv::multiply(dx, dy, xy);
      const int ksize = 2 * static_cast<int>(std::ceil(3 * integration)) + 1;
      const cv::Size window(ksize, ksize);
      cv::GaussianBlur(xx, xx, window, integration, integration, cv::BORDER_REFLECT_101);
      cv::GaussianBlur(yy, yy, window, integration, integration, cv::BORDER_REFLECT_101);
      cv::GaussianBlur(xy, xy, window, integration, integration, cv::BORDER_REFLECT_101);
      // det - k trace^2, scale-normalised by derivation^4 so responses compare across levels.
      const float k = static_cast<float>(options_.harris_k);
      const float norm = static_cast<float>(std::pow(derivation(l), 4));
      response.create(xx.size(), CV_32F);
      for (int y = 0; y < response.rows; ++y) {
        const float* a = xx.ptr<float>(y);
        const float* b = yy.ptr<float>(y);
        const float* c = xy.ptr<float>(y);
        float* r = response.ptr<float>(y);
        for (int x = 0; x < response.cols; ++x) {
          const float trace = a[x] + b[x];
          r[x] = norm * (a[x] * b[x] - c[x] * c[x] - k * trace * trace);
        }
      }
      const int margin = std::max(1, static_cast<int>(std::ceil(border * integration)));
      for (int y = margin; y < response.rows - margin; ++y) {
        const float* row = response.ptr<float>(y);
        const float* up = response.ptr<float>(y - 1);
        const float* down = response.ptr<float>(y + 1);
        // Spatial maxima (ties go to the first in raster order) strong enough: found in a loop
        // without branches, which the compiler vectorises, then checked one by one.
        for (int x = margin; x < response.cols - margin; ++x) {
          const float v = row[x];
          candidate[x] = (v >= min_response) & (v > row[x - 1]) & (v >= row[x + 1]) &
                         (v > up[x - 1]) & (v > up[x]) & (v > up[x + 1]) & (v >= down[x - 1]) &
                         (v >= down[x]) & (v >= down[x + 1]);
        }
        for (int x = margin; x < response.cols - margin; ++x) {
          if (!candidate[x]) continue;
          const float v = row[x];
          const double s = laplacian(o, l, x, y);
          if (s <= laplacian(o, l - 1, x, y) || s <= laplacian(o, l + 1, x, y)) continue;
          // Sub-pixel position from a parabola through the response on each axis.
          const float dxx = row[x - 1] - 2 * v + row[x + 1];
          const float dyy = up[x] - 2 * v + down[x];
          const float ox = dxx < 0 ? std::clamp(0.5f * (row[x - 1] - row[x + 1]) / dxx, -0.5f, 0.5f) : 0;
          const float oy = dyy < 0 ? std::clamp(0.5f * (up[x] - down[x]) / dyy, -0.5f, 0.5f) : 0;
          ScaleKeypoint c;
          c.x = static_cast<float>(ToInput(x + ox, o));
          c.y = static_cast<float>(ToInput(y + oy, o));
          c.sigma = static_cast<float>(ToInput(integration, o));
          c.response = v;
          c.octave = o;
          c.level = l;
          corners.push_back(c);
        }
      }
    }
  }
  KeepStrongest(max_keypoints, &corners);
  return corners;
}

std::vector<ScaleKeypoint> ScaleSpace::DetectBlobs(const BlobBudget& budget, double border,
                                                   const std::vector<ScaleKeypoint>& taken) const {
  std::vector<ScaleKeypoint> blobs;
  const int levels = options_.levels_per_octave;
  const double r = options_.max_blob_edge_ratio;
  const double max_edge = (r + 1) * (r + 1) / r;
  std::vector<cv::Mat> normalised(levels + 2);  // levels -1 .. levels_per_octave
  const float threshold = SmallestFloatAtLeast(options_.min_blob_response);
  std::vector<uint8_t> candidate(image(first_octave(), 0).cols);
  for (int o = first_octave(); o < end_octave(); ++o) {
    for (int l = -1; l <= levels; ++l) {
      const double d = derivation(l);
      cv::Laplacian(image(o, l), normalised[l + 1], CV_32F, 1, d * d, 0, cv::BORDER_REFLECT_101);
    }
    for (int l = 0; l < levels; ++l) {
      const cv::Mat& below = normalised[l];
      const cv::Mat& here = normalised[l + 1];
      const cv::Mat& above = normalised[l + 2];
      const cv::Mat& img = image(o, l);
      const double integration = sigma(l);
      const int margin = std::max(1, static_cast<int>(std::ceil(border * integration)));
      for (int y = margin; y < here.rows - margin; ++y) {
        const float* row = here.ptr<float>(y);
        const float* upper = here.ptr<float>(y - 1);
        const float* lower = here.ptr<float>(y + 1);
        // A blob is a strict extremum of the same sign among its 26 neighbours (ties are not
        // extrema). Candidates first: strong enough and beyond its four nearest neighbours, which
        // most pixels are not; a loop without branches, which the compiler vectorises.
        for (int x = margin; x < here.cols - margin; ++x) {
          const float v = row[x];
          const bool maximum = (v >= threshold) & (v > row[x - 1]) & (v > row[x + 1]) &
                               (v > upper[x]) & (v > lower[x]);
          const bool minimum = (v <= -threshold) & (v < row[x - 1]) & (v < row[x + 1]) &
                               (v < upper[x]) & (v < lower[x]);
          candidate[x] = maximum | minimum;
        }
        for (int x = margin; x < here.cols - margin; ++x) {
          if (!candidate[x]) continue;
          const float v = row[x];
          const float sign = v > 0 ? 1.f : -1.f;
          bool extremum = true;
          for (const cv::Mat* m : {&below, &here, &above}) {
            for (int dy = -1; dy <= 1 && extremum; ++dy) {
              const float* n = m->ptr<float>(y + dy);
              for (int dx = -1; dx <= 1; ++dx) {
                if (m == &here && dx == 0 && dy == 0) continue;
                if (sign * n[x + dx] >= sign * v) {
                  extremum = false;
                  break;
                }
              }
            }
            if (!extremum) break;
          }
          if (!extremum) continue;
          // Reject edges: the ratio of the image's principal curvatures at the blob's scale.
          const float* i0 = img.ptr<float>(y);
          const float* iu = img.ptr<float>(y - 1);
          const float* id = img.ptr<float>(y + 1);
          const double hxx = i0[x - 1] - 2.0 * i0[x] + i0[x + 1];
          const double hyy = iu[x] - 2.0 * i0[x] + id[x];
          const double hxy = 0.25 * (id[x + 1] - id[x - 1] - iu[x + 1] + iu[x - 1]);
          const double det = hxx * hyy - hxy * hxy;
          if (det <= 0 || (hxx + hyy) * (hxx + hyy) >= max_edge * det) continue;
          // Sub-pixel position from a parabola through the response on each axis.
          const float cxx = sign * (row[x - 1] - 2 * v + row[x + 1]);
          const float cyy = sign * (upper[x] - 2 * v + lower[x]);
          const float ox =
              cxx < 0 ? std::clamp(0.5f * sign * (row[x - 1] - row[x + 1]) / cxx, -0.5f, 0.5f) : 0;
          const float oy =
              cyy < 0 ? std::clamp(0.5f * sign * (upper[x] - lower[x]) / cyy, -0.5f, 0.5f) : 0;
          ScaleKeypoint b;
          b.x = static_cast<float>(ToInput(x + ox, o));
          b.y = static_cast<float>(ToInput(y + oy, o));
          b.sigma = static_cast<float>(ToInput(integration, o));
          b.response = std::abs(v);
          b.octave = o;
          b.level = l;
          blobs.push_back(b);
        }
      }
    }
  }
  // One blob is often an extremum at the last level of an octave and the first of the next, and a
  // small dot is a corner too: a scene's point and a model's would then pair twice and count as
  // two inliers. A blob is dropped when a stronger one or a taken point lies at a neighbouring
  // scale within half the smaller scale. Kept and taken points are filed by budget cell, so that
  // a blob is compared with the points within its reach only (a scene has thousands of each).
  KeepStrongest(std::numeric_limits<int>::max(), &blobs);
  const double neighbouring_scales = std::pow(2.0, 1.0 / levels) * 1.05;
  const double cell = std::max(1, budget.cell_size);
  const cv::Mat& base = image(first_octave(), 0);
  const int cols = static_cast<int>(std::ceil(ToInput(base.cols, first_octave()) / cell));
  const int rows = static_cast<int>(std::ceil(ToInput(base.rows, first_octave()) / cell));
  const auto column = [&](double x) { return std::clamp(static_cast<int>(x / cell), 0, cols - 1); };
  const auto row = [&](double y) { return std::clamp(static_cast<int>(y / cell), 0, rows - 1); };
  std::vector<std::vector<const ScaleKeypoint*>> filed(static_cast<size_t>(cols) * rows);
  std::vector<int> kept_in_cell(filed.size(), 0);
  for (const ScaleKeypoint& k : taken) filed[row(k.y) * cols + column(k.x)].push_back(&k);
  const auto repeats = [&](const ScaleKeypoint& b) {
    const double reach = 0.5 * b.sigma;  // the larger of the two distances a repeat may be at
    for (int cy = row(b.y - reach); cy <= row(b.y + reach); ++cy) {
      for (int cx = column(b.x - reach); cx <= column(b.x + reach); ++cx) {
        for (const ScaleKeypoint* k : filed[cy * cols + cx]) {
          const double ratio = std::max(b.sigma, k->sigma) / std::min(b.sigma, k->sigma);
          if (ratio <= neighbouring_scales &&
              std::hypot(b.x - k->x, b.y - k->y) <= 0.5 * std::min(b.sigma, k->sigma)) {
            return true;
          }
        }
      }
    }
    return false;
  };
  std::vector<ScaleKeypoint> distinct;
  distinct.reserve(std::min<size_t>(blobs.size(), std::max(0, budget.max_blobs)));  // `filed` points into it
  for (const ScaleKeypoint& b : blobs) {
    if (static_cast<int>(distinct.size()) >= budget.max_blobs) break;
    const int c = row(b.y) * cols + column(b.x);
    if (kept_in_cell[c] >= budget.max_per_cell || repeats(b)) continue;
    distinct.push_back(b);
    filed[c].push_back(&distinct.back());
    ++kept_in_cell[c];
  }
  return distinct;
}

}  // namespace vision

#include "vision/contour/attention.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>

#include <opencv2/imgproc.hpp>

#include "absl/status/status.h"

namespace vision {

namespace {

absl::Status CheckOptions(const AttentionOptions& o) {
  if (o.resolution < 16 || o.resolution > 1024) {
    return absl::InvalidArgumentError("attention resolution must be in [16, 1024]");
  }
  if (o.mean_filter_px < 1 || o.mean_filter_px > 31 || o.mean_filter_px % 2 == 0) {
    return absl::InvalidArgumentError("mean_filter_px must be odd, in [1, 31]");
  }
  if (!(o.threshold_sigmas >= 0) || !(o.min_threshold >= 0)) {
    return absl::InvalidArgumentError("thresholds must be >= 0");
  }
  if (!(o.min_region_fraction >= 0 && o.min_region_fraction < 1)) {
    return absl::InvalidArgumentError("min_region_fraction must be in [0, 1)");
  }
  if (o.merge_gap_px < 0) return absl::InvalidArgumentError("merge_gap_px must be >= 0");
  if (!(o.line_tolerance_px > 0)) {
    return absl::InvalidArgumentError("line_tolerance_px must be > 0");
  }
  return absl::OkStatus();
}

absl::Status CheckFrame(const cv::Mat& m, const char* name) {
  if (m.empty()) return absl::InvalidArgumentError(std::string(name) + " frame is empty");
  if (m.type() != CV_8UC1) {
    return absl::InvalidArgumentError(std::string(name) + " frame must be CV_8UC1");
  }
  return absl::OkStatus();
}

// Median of an 8-bit image from its histogram.
double Median(const cv::Mat& m) {
  std::array<int, 256> histogram{};
  for (int y = 0; y < m.rows; ++y) {
    const uint8_t* row = m.ptr<uint8_t>(y);
    for (int x = 0; x < m.cols; ++x) ++histogram[row[x]];
  }
  const int half = static_cast<int>(m.total() / 2);
  int seen = 0;
  for (int v = 0; v < 256; ++v) {
    seen += histogram[v];
    if (seen > half) return v;
  }
  return 255;
}

// Freeman code of the step from a to b, 8-neighbours (y down, so +y is code 6).
uint8_t FreemanCode(cv::Point a, cv::Point b) {
  static constexpr uint8_t kCode[3][3] = {{3, 2, 1}, {4, 0, 0}, {5, 6, 7}};  // [dy + 1][dx + 1]
  return kCode[b.y - a.y + 1][b.x - a.x + 1];
}

}  // namespace

cv::Mat ResampleToWorking(const cv::Mat& gray, int resolution) {
  cv::Mat small;
  cv::resize(gray, small, cv::Size(resolution, resolution), 0, 0, cv::INTER_AREA);
  return small;
}

absl::StatusOr<AttentionResult> FindMovingRegion(const cv::Mat& previous, const cv::Mat& current,
                                                 const AttentionOptions& options) {
  if (absl::Status s = CheckOptions(options); !s.ok()) return s;
  if (absl::Status s = CheckFrame(previous, "previous"); !s.ok()) return s;
  if (absl::Status s = CheckFrame(current, "current"); !s.ok()) return s;
  if (previous.size() != current.size()) {
    return absl::InvalidArgumentError("previous and current frames differ in size");
  }
  if (current.cols < 16 || current.rows < 16) {
    return absl::InvalidArgumentError("frames must be at least 16x16");
  }
  return FindMovingRegionInWorking(ResampleToWorking(previous, options.resolution),
                                   ResampleToWorking(current, options.resolution),
                                   current.size(), options);
}

absl::StatusOr<AttentionResult> FindMovingRegionInWorking(const cv::Mat& previous_working,
                                                          const cv::Mat& current_working,
                                                          cv::Size input_size,
                                                          const AttentionOptions& options) {
  if (absl::Status s = CheckOptions(options); !s.ok()) return s;
  if (absl::Status s = CheckFrame(previous_working, "previous"); !s.ok()) return s;
  if (absl::Status s = CheckFrame(current_working, "current"); !s.ok()) return s;
  const cv::Size working(options.resolution, options.resolution);
  if (previous_working.size() != working || current_working.size() != working) {
    return absl::InvalidArgumentError("working frames must be resolution x resolution");
  }
  if (input_size.width < 16 || input_size.height < 16) {
    return absl::InvalidArgumentError("input frames must be at least 16x16");
  }

  AttentionResult result;
  cv::Mat difference, filtered, moving;
  cv::absdiff(previous_working, current_working, difference);
  const double sigma = Median(difference) / 0.6745;
  cv::blur(difference, filtered, cv::Size(options.mean_filter_px, options.mean_filter_px));
  result.threshold = std::max(options.min_threshold, options.threshold_sigmas * sigma);
  cv::threshold(filtered, moving, result.threshold, 255, cv::THRESH_BINARY);

  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(moving, labels, stats, centroids, 8, CV_32S);
  const double min_area = std::max(1.0, options.min_region_fraction * working.area());
  std::vector<int> significant;
  for (int i = 1; i < n; ++i) {
    if (stats.at<int>(i, cv::CC_STAT_AREA) >= min_area) significant.push_back(i);
  }
  result.regions = static_cast<int>(significant.size());
  if (significant.empty()) return result;
  std::sort(significant.begin(), significant.end(), [&](int a, int b) {
    return stats.at<int>(a, cv::CC_STAT_AREA) > stats.at<int>(b, cv::CC_STAT_AREA);
  });
  auto box_of = [&](int i) {
    return cv::Rect(stats.at<int>(i, cv::CC_STAT_LEFT), stats.at<int>(i, cv::CC_STAT_TOP),
                    stats.at<int>(i, cv::CC_STAT_WIDTH), stats.at<int>(i, cv::CC_STAT_HEIGHT));
  };
  // The largest region and those within merge_gap_px of it, transitively.
  std::vector<bool> in_group(n, false);
  in_group[significant.front()] = true;
  cv::Rect group = box_of(significant.front());
  const int gap = options.merge_gap_px;
  for (bool grown = true; grown;) {
    grown = false;
    const cv::Rect reach(group.x - gap, group.y - gap, group.width + 2 * gap,
                         group.height + 2 * gap);
    for (int i : significant) {
      if (in_group[i] || (box_of(i) & reach).empty()) continue;
      in_group[i] = true;
      group |= box_of(i);
      grown = true;
    }
  }
  std::vector<cv::Point> pixels;
  for (int y = group.y; y < group.br().y; ++y) {
    const int* row = labels.ptr<int>(y);
    for (int x = group.x; x < group.br().x; ++x) {
      if (in_group[row[x]]) pixels.emplace_back(x, y);
    }
  }
  std::vector<cv::Point> hull;
  cv::convexHull(pixels, hull);
  result.mask = cv::Mat::zeros(working, CV_8UC1);
  cv::fillConvexPoly(result.mask, hull, 255);
  result.found = true;
  result.area_fraction = cv::countNonZero(result.mask) / static_cast<double>(working.area());

  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(result.mask, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  const auto outer = std::max_element(
      contours.begin(), contours.end(),
      [](const auto& a, const auto& b) { return a.size() < b.size(); });
  const std::vector<cv::Point>& chain = *outer;
  result.chain_start = chain.front();
  if (chain.size() > 1) {
    result.chain_code.reserve(chain.size());
    for (size_t i = 0; i < chain.size(); ++i) {
      result.chain_code.push_back(FreemanCode(chain[i], chain[(i + 1) % chain.size()]));
    }
  }

  const double sx = input_size.width / static_cast<double>(working.width);
  const double sy = input_size.height / static_cast<double>(working.height);
  std::vector<cv::Point> lines;
  cv::approxPolyDP(chain, lines, options.line_tolerance_px, /*closed=*/true);
  result.polygon.reserve(lines.size());
  for (const cv::Point& p : lines) {
    result.polygon.emplace_back((p.x + 0.5) * sx - 0.5, (p.y + 0.5) * sy - 0.5);
  }
  const cv::Rect b = cv::boundingRect(chain);
  const int x0 = static_cast<int>(std::floor(b.x * sx));
  const int y0 = static_cast<int>(std::floor(b.y * sy));
  const int x1 = std::min(input_size.width, static_cast<int>(std::ceil(b.br().x * sx)));
  const int y1 = std::min(input_size.height, static_cast<int>(std::ceil(b.br().y * sy)));
  result.box = cv::Rect(x0, y0, x1 - x0, y1 - y0);
  return result;
}

}  // namespace vision

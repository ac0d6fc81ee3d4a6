#include "client/annotate.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace cli {

absl::Status WriteAnnotated(std::string_view image,
                            const recognition::v1::RecognizeResponse& response,
                            const std::string& path) {
  const cv::Mat bytes(1, static_cast<int>(image.size()), CV_8UC1,
                      const_cast<char*>(image.data()));  // imdecode only reads it
  cv::Mat canvas = cv::imdecode(bytes, cv::IMREAD_COLOR);
  if (canvas.empty()) return absl::InvalidArgumentError("the input image does not decode");
  // Lines and text scale with the picture so they stay legible on large frames.
  const int thickness = std::max(2, std::min(canvas.cols, canvas.rows) / 300);
  const double font_scale = std::max(0.5, std::min(canvas.cols, canvas.rows) / 800.0);
  const cv::Scalar green(0, 220, 0);
  for (const recognition::v1::Detection& d : response.detections()) {
    if (!d.present() || d.outline_size() == 0) continue;
    std::vector<cv::Point> outline;
    for (const recognition::v1::Point2& p : d.outline()) {
      outline.emplace_back(static_cast<int>(std::lround(p.x())),
                           static_cast<int>(std::lround(p.y())));
    }
    cv::polylines(canvas, outline, /*isClosed=*/true, green, thickness, cv::LINE_AA);
    const std::string label = absl::StrFormat("%s %.2f", d.object().name(), d.score());
    // Above the top-left corner, kept inside the picture.
    cv::Point at = outline.front() + cv::Point(0, -2 * thickness);
    at.x = std::clamp(at.x, 0, std::max(0, canvas.cols - 1));
    at.y = std::clamp(at.y, static_cast<int>(20 * font_scale), std::max(0, canvas.rows - 1));
    cv::putText(canvas, label, at, cv::FONT_HERSHEY_SIMPLEX, font_scale, cv::Scalar(0, 0, 0),
                thickness + 2, cv::LINE_AA);
    cv::putText(canvas, label, at, cv::FONT_HERSHEY_SIMPLEX, font_scale, green, thickness,
                cv::LINE_AA);
  }
  bool written = false;
  try {
    written = cv::imwrite(path, canvas);
  } catch (const cv::Exception& e) {  // an extension OpenCV has no encoder for
    return absl::InvalidArgumentError(absl::StrCat("cannot write ", path, ": ", e.what()));
  }
  if (!written) return absl::UnavailableError(absl::StrCat("cannot write ", path));
  return absl::OkStatus();
}

}  // namespace cli

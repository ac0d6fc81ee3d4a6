#include "client/track_video.h"

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace cli {

namespace rv1 = recognition::v1;

struct FrameSource::Impl {
  cv::VideoCapture video;
  std::vector<std::filesystem::path> pictures;  // empty for a video
  size_t next_picture = 0;
  double fps = 30;
  cv::Mat last;  // BGR
  cv::VideoWriter writer;
};

FrameSource::FrameSource(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
FrameSource::~FrameSource() = default;

absl::StatusOr<std::unique_ptr<FrameSource>> FrameSource::Open(const std::string& path) {
  std::error_code error;
  if (!std::filesystem::exists(path, error)) return absl::NotFoundError(absl::StrCat("no ", path));
  auto impl = std::make_unique<Impl>();
  if (std::filesystem::is_directory(path, error)) {
    for (const auto& entry : std::filesystem::directory_iterator(path, error)) {
      const std::string ext = absl::AsciiStrToLower(entry.path().extension().string());
      for (const char* known : {".png", ".jpg", ".jpeg", ".bmp", ".pgm", ".ppm", ".tif", ".tiff"}) {
        if (ext == known && entry.is_regular_file()) impl->pictures.push_back(entry.path());
      }
    }
    if (impl->pictures.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": no pictures in the folder"));
    }
    std::sort(impl->pictures.begin(), impl->pictures.end());
  } else {
    if (!impl->video.open(path) || !impl->video.isOpened()) {
      return absl::InvalidArgumentError(absl::StrCat(path, ": not a video OpenCV can read"));
    }
    const double fps = impl->video.get(cv::CAP_PROP_FPS);
    if (fps > 0 && fps < 1000) impl->fps = fps;
  }
  return std::unique_ptr<FrameSource>(new FrameSource(std::move(impl)));
}

absl::StatusOr<std::optional<rv1::Image>> FrameSource::Next() {
  Impl& m = *impl_;
  if (m.pictures.empty()) {
    if (!m.video.read(m.last) || m.last.empty()) return std::nullopt;
  } else {
    if (m.next_picture >= m.pictures.size()) return std::nullopt;
    const std::filesystem::path& file = m.pictures[m.next_picture++];
    m.last = cv::imread(file.string(), cv::IMREAD_COLOR);
    if (m.last.empty()) {
      return absl::InvalidArgumentError(absl::StrCat(file.string(), ": not a picture"));
    }
  }
  cv::Mat gray;
  cv::cvtColor(m.last, gray, cv::COLOR_BGR2GRAY);
  rv1::Image image;
  rv1::RawImage& raw = *image.mutable_raw();
  raw.set_format(rv1::PIXEL_FORMAT_GRAY8);
  raw.set_width(static_cast<uint32_t>(gray.cols));
  raw.set_height(static_cast<uint32_t>(gray.rows));
  raw.set_data(gray.data, gray.total());
  return image;
}

absl::Status FrameSource::Annotate(const rv1::TrackResponse& answer, const std::string& path) {
  Impl& m = *impl_;
  if (!m.writer.isOpened() &&
      !m.writer.open(path, cv::VideoWriter::fourcc('m', 'p', '4', 'v'), m.fps, m.last.size())) {
    return absl::UnavailableError(absl::StrCat("cannot write the video ", path));
  }
  cv::Mat drawn = m.last.clone();
  const bool tracking = answer.state() == rv1::TRACK_STATE_TRACKING;
  const cv::Scalar colour = tracking ? cv::Scalar(60, 220, 60) : cv::Scalar(40, 40, 230);
  for (int i = 0; i + 1 < answer.contour_size(); i += 2) {
    const rv1::Point2& a = answer.contour(i);
    const rv1::Point2& b = answer.contour(i + 1);
    cv::line(drawn, cv::Point2d(a.x(), a.y()), cv::Point2d(b.x(), b.y()), colour, 2, cv::LINE_AA);
  }
  // Contour mode: the closed polygon and its region.
  for (int i = 0; i < answer.polygon_size(); ++i) {
    const rv1::Point2& a = answer.polygon(i);
    const rv1::Point2& b = answer.polygon((i + 1) % answer.polygon_size());
    cv::line(drawn, cv::Point2d(a.x(), a.y()), cv::Point2d(b.x(), b.y()), colour, 2, cv::LINE_AA);
  }
  if (answer.has_region()) {
    const rv1::Region& r = answer.region();
    cv::rectangle(drawn, cv::Rect2d(r.x(), r.y(), r.width(), r.height()), cv::Scalar(230, 160, 40),
                  1, cv::LINE_AA);
  }
  const std::string state = absl::AsciiStrToLower(
      rv1::TrackState_Name(answer.state()).substr(std::string("TRACK_STATE_").size()));
  const std::string label = absl::StrFormat(
      "%llu %s %.2f", static_cast<unsigned long long>(answer.frame_id()), state, answer.quality());
  cv::putText(drawn, label, cv::Point(8, 24), cv::FONT_HERSHEY_SIMPLEX, 0.7, colour, 2,
              cv::LINE_AA);
  m.writer.write(drawn);
  return absl::OkStatus();
}

}  // namespace cli

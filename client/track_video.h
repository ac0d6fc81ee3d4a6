// `recog track`: the frames of a video or a folder of pictures, and the annotated video written
// from the answers. Keeps OpenCV's video I/O out of recog_main.cc.
#ifndef RECOGNITION_CLIENT_TRACK_VIDEO_H_
#define RECOGNITION_CLIENT_TRACK_VIDEO_H_

#include <memory>
#include <optional>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "recognition/v1/recognition.pb.h"

namespace cli {

// Frames in order: a video file (anything OpenCV's FFmpeg backend reads) or a folder of pictures
// (.png, .jpg, .jpeg, .bmp, .pgm, .ppm, .tif, .tiff), sorted by name.
class FrameSource {
 public:
  // NOT_FOUND when `path` does not exist; INVALID_ARGUMENT when it is neither a readable video
  // nor a folder holding a picture.
  static absl::StatusOr<std::unique_ptr<FrameSource>> Open(const std::string& path);
  ~FrameSource();

  // The next frame as a raw GRAY8 image message; nullopt at the end. INVALID_ARGUMENT, naming
  // the file, for a picture of the folder that does not decode (the next call goes on with the
  // picture after it).
  absl::StatusOr<std::optional<recognition::v1::Image>> Next();

  // Writes the frame Next returned last, with `answer`'s contour, state and quality drawn, to
  // the video `path` (MPEG-4, opened on first use at the frames' size; 30 fps for a folder, the
  // video's own otherwise). UNAVAILABLE if it cannot be written.
  absl::Status Annotate(const recognition::v1::TrackResponse& answer, const std::string& path);

 private:
  struct Impl;  // OpenCV's capture, the file list, the last frame, the writer
  explicit FrameSource(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace cli

#endif  // RECOGNITION_CLIENT_TRACK_VIDEO_H_

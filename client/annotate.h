// `recog recognize --annotate`: the input image with what was found drawn on it.
#ifndef RECOGNITION_CLIENT_ANNOTATE_H_
#define RECOGNITION_CLIENT_ANNOTATE_H_

#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "recognition/v1/recognition.pb.h"

namespace cli {

// Draws each present detection's outline, name and score on the encoded picture `image` and writes
// it to `path`, in the format its extension names. INVALID_ARGUMENT if `image` does not decode or
// OpenCV has no encoder for the extension, UNAVAILABLE if `path` cannot be written.
absl::Status WriteAnnotated(std::string_view image,
                            const recognition::v1::RecognizeResponse& response,
                            const std::string& path);

}  // namespace cli

#endif  // RECOGNITION_CLIENT_ANNOTATE_H_

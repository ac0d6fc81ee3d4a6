// `recog recognize --cloud ... --annotate OUT.ply`: the scene with every detected model placed in
// it, one colour per instance.
#ifndef RECOGNITION_CLIENT_ANNOTATE_CLOUD_H_
#define RECOGNITION_CLIENT_ANNOTATE_CLOUD_H_

#include <string>
#include <vector>

#include "absl/status/status.h"
#include "recognition/v1/recognition.pb.h"
#include "vision/shape/oriented_cloud.h"

namespace cli {

// Writes an ASCII PLY (x y z red green blue) to `path`: the scene's points in grey, then each
// present detection's model_points in its own colour. INVALID_ARGUMENT if a detection's
// model_points is not packed float triples; UNAVAILABLE if `path` cannot be written.
absl::Status WriteAnnotatedCloud(const vision::OrientedCloud& scene,
                                 const std::vector<recognition::v1::Detection>& detections,
                                 const std::string& path);

}  // namespace cli

#endif  // RECOGNITION_CLIENT_ANNOTATE_CLOUD_H_

// What the 3D bench needs from a shape recogniser: learn one model, then give pose hypotheses for
// it in a scene cloud, best first.
#ifndef RECOGNITION_BENCH_PPF_PIPELINE_H_
#define RECOGNITION_BENCH_PPF_PIPELINE_H_

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "bench/ppf_eval.h"
#include "vision/shape/oriented_cloud.h"

namespace bench {

class PpfPipeline {
 public:
  virtual ~PpfPipeline() = default;
  virtual std::string_view name() const = 0;
  // Whether the pipeline says which hypotheses are present; if not, each returned one counts.
  virtual bool decisive() const = 0;
  // Learns `model` (object frame, metres, unit normals), replacing the previous one. The caller
  // times it.
  virtual absl::Status Learn(const vision::OrientedCloud& model) = 0;
  // The set's other objects, given before each Learn (untimed). A pipeline that searches a whole
  // catalogue, as the service's Recognize does, learns them too and weighs its target against
  // them; the others ignore them.
  virtual absl::Status LearnOthers(const std::vector<const vision::OrientedCloud*>& others) {
    return absl::OkStatus();
  }
  // `scene`: camera frame, metres; normals when the data has them, else empty (the pipeline
  // estimates them its own way).
  virtual absl::StatusOr<std::vector<Hypothesis>> Recognize(const vision::OrientedCloud& scene) = 0;
  // Size of the learned model as the pipeline would store it, when it has a format.
  virtual std::optional<int64_t> model_bytes() const { return std::nullopt; }
};

}  // namespace bench

#endif  // RECOGNITION_BENCH_PPF_PIPELINE_H_

// Cancellation shared by every long-running vision call.
#ifndef RECOGNITION_VISION_STOP_H_
#define RECOGNITION_VISION_STOP_H_

#include <functional>

namespace vision {

// Polled inside long loops; returning true aborts the call with CANCELLED. Empty: never stops.
using StopRequested = std::function<bool()>;

}  // namespace vision

#endif  // RECOGNITION_VISION_STOP_H_

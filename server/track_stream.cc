#include "server/track_stream.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>

namespace server {

namespace rv1 = recognition::v1;

namespace {

using Clock = std::chrono::steady_clock;

// Counts of dropped frames saturate here (a flood of years would overflow an int).
constexpr int kMaxCounted = 1 << 30;

struct Arrival {
  rv1::TrackRequest request;
  Clock::time_point at;
  int dropped_before = 0;  // frames replaced in the slot since the last one taken
};

// One slot: the latest frame not yet taken.
class LatestFrame {
 public:
  void Put(rv1::TrackRequest request) {
    std::lock_guard<std::mutex> lock(mu_);
    int dropped_before = 0;
    if (slot_.has_value()) {
      ++dropped_;
      dropped_before = std::min(slot_->dropped_before + 1, kMaxCounted);
    }
    slot_ = Arrival{std::move(request), Clock::now(), dropped_before};
    ready_.notify_one();
  }

  // No more frames will come.
  void Close() {
    std::lock_guard<std::mutex> lock(mu_);
    closed_ = true;
    ready_.notify_one();
  }

  // The latest frame; nullopt once closed and empty, or when `stop` asks (polled every 20 ms).
  std::optional<Arrival> Take(const vision::StopRequested& stop) {
    std::unique_lock<std::mutex> lock(mu_);
    while (!slot_.has_value() && !closed_) {
      if (stop && stop()) return std::nullopt;
      ready_.wait_for(lock, std::chrono::milliseconds(20));
    }
    std::optional<Arrival> taken = std::move(slot_);
    slot_.reset();
    return taken;
  }

  uint64_t dropped() const {
    std::lock_guard<std::mutex> lock(mu_);
    return dropped_;
  }

 private:
  mutable std::mutex mu_;
  std::condition_variable ready_;
  std::optional<Arrival> slot_;  // guarded by mu_
  bool closed_ = false;          // guarded by mu_
  uint64_t dropped_ = 0;         // guarded by mu_
};

void FrameError(rv1::TrackResponse& response, absl::string_view message) {
  response.set_state(rv1::TRACK_STATE_FRAME_ERROR);
  response.set_tracked(false);
  response.set_error(std::string(message));
}

// Tracks frames until the mailbox closes, `stop` asks or something fails.
absl::Status Loop(grpc::ServerContext& context, TrackServerStream& stream, LatestFrame& frames,
                  FrameTracker& tracker, AdmissionGate& gate, const vision::StopRequested& stop) {
  // Frames since the last one the tracker used: dropped, or answered with a frame error.
  int untracked = 0;
  while (true) {
    std::optional<Arrival> next = frames.Take(stop);
    if (stop && stop()) return absl::CancelledError("stream stopped");
    if (!next.has_value()) return absl::OkStatus();
    untracked = static_cast<int>(
        std::min<int64_t>(int64_t{untracked} + next->dropped_before, kMaxCounted));
    bool used = false;
    const rv1::TrackRequest& request = next->request;
    rv1::TrackResponse response;
    response.set_frame_id(request.frame_id());
    if (request.has_capture_time()) *response.mutable_capture_time() = request.capture_time();
    if (!request.has_frame()) {
      FrameError(response, "frame is required in every message after the first");
    } else {
      absl::StatusOr<AdmissionGate::Ticket> ticket = gate.Enter(context.deadline(), stop);
      if (!ticket.ok()) {
        if (stop && stop()) return absl::CancelledError("stream stopped");
        FrameError(response, ticket.status().message());
      } else {
        const absl::Status status = tracker.Track(request.frame(), untracked, stop, response);
        if (absl::IsInvalidArgument(status)) {
          FrameError(response, status.message());
        } else if (!status.ok()) {
          return status;
        } else {
          used = true;
        }
      }
    }
    untracked = used ? 0 : std::min(untracked + 1, kMaxCounted);
    response.set_dropped_frames(frames.dropped());
    response.set_latency_ms(
        std::chrono::duration<double, std::milli>(Clock::now() - next->at).count());
    if (!stream.Write(response)) return absl::CancelledError("the client went away");
  }
}

}  // namespace

absl::Status ServeTrackStream(grpc::ServerContext& context, TrackServerStream& stream,
                              rv1::TrackRequest first, FrameTracker& tracker, AdmissionGate& gate,
                              const vision::StopRequested& stop) {
  LatestFrame frames;
  if (first.has_frame()) frames.Put(std::move(first));
  std::thread reader([&] {
    rv1::TrackRequest request;
    while (stream.Read(&request)) {
      frames.Put(std::move(request));
      request = rv1::TrackRequest();
    }
    frames.Close();
  });
  const absl::Status status = Loop(context, stream, frames, tracker, gate, stop);
  // A reader still waiting for the client's next message wakes when the call is cancelled.
  if (!status.ok()) context.TryCancel();
  reader.join();
  return status;
}

}  // namespace server

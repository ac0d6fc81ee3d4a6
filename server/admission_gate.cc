#include "server/admission_gate.h"

#include <algorithm>
#include <string>

#include "absl/strings/str_cat.h"

namespace server {

namespace {
// Cancellation arrives without a notification, so waiters look at it this often.
constexpr std::chrono::milliseconds kCancelPoll(20);
}  // namespace

AdmissionGate::AdmissionGate(int max_concurrent, int max_queue)
    : max_concurrent_(std::max(1, max_concurrent)), max_queue_(std::max(0, max_queue)) {}

AdmissionGate::Ticket& AdmissionGate::Ticket::operator=(Ticket&& other) noexcept {
  if (this != &other) {
    if (gate_ != nullptr) gate_->Leave();
    gate_ = std::exchange(other.gate_, nullptr);
  }
  return *this;
}

AdmissionGate::Ticket::~Ticket() {
  if (gate_ != nullptr) gate_->Leave();
}

absl::StatusOr<AdmissionGate::Ticket> AdmissionGate::Enter(
    std::chrono::system_clock::time_point deadline, const std::function<bool()>& cancelled) {
  std::unique_lock lock(mu_);
  // Newcomers do not overtake the line.
  if (running_ < max_concurrent_ && waiting_ == 0) {
    ++running_;
    return Ticket(this);
  }
  if (waiting_ >= max_queue_) {
    return absl::ResourceExhaustedError(
        absl::StrCat("server busy: ", running_, " heavy calls running and ", waiting_,
                     " waiting (limits --max-concurrent=", max_concurrent_,
                     " --max-queue=", max_queue_, "); retry with back-off"));
  }
  ++waiting_;
  absl::Status status;
  while (running_ >= max_concurrent_) {
    const auto now = std::chrono::system_clock::now();
    if (now >= deadline) {
      status = absl::DeadlineExceededError("deadline passed while waiting for a worker slot");
      break;
    }
    if (cancelled && cancelled()) {
      status = absl::CancelledError("call cancelled while waiting for a worker slot");
      break;
    }
    slot_freed_.wait_until(lock, std::min(deadline, now + kCancelPoll));
  }
  --waiting_;
  if (!status.ok()) {
    // This waiter may have swallowed a notification meant for the line.
    slot_freed_.notify_one();
    return status;
  }
  ++running_;
  return Ticket(this);
}

void AdmissionGate::Leave() {
  {
    std::lock_guard lock(mu_);
    --running_;
  }
  slot_freed_.notify_one();
}

}  // namespace server

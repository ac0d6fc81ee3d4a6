// Bounds the heavy RPCs (learning, recognition) a server runs at once, so a burst queues briefly or
// is turned away instead of thrashing the CPU and memory of the robot's computer.
#ifndef RECOGNITION_SERVER_ADMISSION_GATE_H_
#define RECOGNITION_SERVER_ADMISSION_GATE_H_

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <utility>

#include "absl/status/statusor.h"

namespace server {

class AdmissionGate {
 public:
  // At most `max_concurrent` (>= 1) holders at once and `max_queue` (>= 0) callers waiting for a
  // slot.
  AdmissionGate(int max_concurrent, int max_queue);

  AdmissionGate(const AdmissionGate&) = delete;
  AdmissionGate& operator=(const AdmissionGate&) = delete;

  // Proof of admission; leaving the gate is destroying it. Move-only.
  class Ticket {
   public:
    Ticket(Ticket&& other) noexcept : gate_(std::exchange(other.gate_, nullptr)) {}
    Ticket& operator=(Ticket&& other) noexcept;
    ~Ticket();

   private:
    friend class AdmissionGate;
    explicit Ticket(AdmissionGate* gate) : gate_(gate) {}
    AdmissionGate* gate_;
  };

  // Admits the caller at once when a slot is free and nobody waits; otherwise waits in line for a
  // slot. RESOURCE_EXHAUSTED if the line is full, DEADLINE_EXCEEDED once `deadline` passes in line,
  // CANCELLED once `cancelled` (polled while waiting) returns true.
  absl::StatusOr<Ticket> Enter(std::chrono::system_clock::time_point deadline,
                               const std::function<bool()>& cancelled);

  int max_concurrent() const { return max_concurrent_; }
  int max_queue() const { return max_queue_; }

 private:
  void Leave();

  const int max_concurrent_;
  const int max_queue_;
  std::mutex mu_;
  std::condition_variable slot_freed_;
  int running_ = 0;  // guarded by mu_
  int waiting_ = 0;  // guarded by mu_
};

}  // namespace server

#endif  // RECOGNITION_SERVER_ADMISSION_GATE_H_

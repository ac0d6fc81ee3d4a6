#include "server/admission_gate.h"

#include <atomic>
#include <chrono>
#include <future>
#include <optional>
#include <thread>

#include <gtest/gtest.h>

#include "absl/strings/match.h"

namespace {

using server::AdmissionGate;
using Clock = std::chrono::system_clock;

Clock::time_point In(std::chrono::milliseconds ms) { return Clock::now() + ms; }

TEST(AdmissionGateTest, AdmitsUpToMaxConcurrentThenRefusesWithoutQueue) {
  AdmissionGate gate(2, 0);
  auto a = gate.Enter(In(std::chrono::seconds(1)), nullptr);
  auto b = gate.Enter(In(std::chrono::seconds(1)), nullptr);
  ASSERT_TRUE(a.ok());
  ASSERT_TRUE(b.ok());
  auto c = gate.Enter(In(std::chrono::seconds(1)), nullptr);
  EXPECT_EQ(c.status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_TRUE(absl::StartsWith(c.status().message(), "server busy: ")) << c.status();
}

TEST(AdmissionGateTest, LeavingFreesTheSlot) {
  AdmissionGate gate(1, 0);
  {
    auto a = gate.Enter(In(std::chrono::seconds(1)), nullptr);
    ASSERT_TRUE(a.ok());
    AdmissionGate::Ticket moved = *std::move(a);  // the moved-from ticket must not leave twice
    EXPECT_FALSE(gate.Enter(In(std::chrono::seconds(1)), nullptr).ok());
  }
  auto b = gate.Enter(In(std::chrono::seconds(1)), nullptr);
  EXPECT_TRUE(b.ok());
  EXPECT_FALSE(gate.Enter(In(std::chrono::seconds(1)), nullptr).ok());
}

TEST(AdmissionGateTest, WaiterGetsTheSlotWhenItFrees) {
  AdmissionGate gate(1, 1);
  std::optional<AdmissionGate::Ticket> holder;
  holder.emplace(*gate.Enter(In(std::chrono::seconds(1)), nullptr));
  auto waiter = std::async(std::launch::async,
                           [&] { return gate.Enter(In(std::chrono::seconds(10)), nullptr).ok(); });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  // The line (one place) is taken by the waiter.
  EXPECT_EQ(gate.Enter(In(std::chrono::seconds(1)), nullptr).status().code(),
            absl::StatusCode::kResourceExhausted);
  holder.reset();
  EXPECT_TRUE(waiter.get());
}

TEST(AdmissionGateTest, WaiterGivesUpAtDeadline) {
  AdmissionGate gate(1, 1);
  auto holder = gate.Enter(In(std::chrono::seconds(1)), nullptr);
  ASSERT_TRUE(holder.ok());
  const auto start = std::chrono::steady_clock::now();
  auto late = gate.Enter(In(std::chrono::milliseconds(100)), nullptr);
  EXPECT_EQ(late.status().code(), absl::StatusCode::kDeadlineExceeded);
  EXPECT_GE(std::chrono::steady_clock::now() - start, std::chrono::milliseconds(90));
  // It left the line: the next caller may wait again.
  EXPECT_EQ(gate.Enter(In(std::chrono::milliseconds(10)), nullptr).status().code(),
            absl::StatusCode::kDeadlineExceeded);
}

TEST(AdmissionGateTest, WaiterGivesUpWhenCancelled) {
  AdmissionGate gate(1, 1);
  auto holder = gate.Enter(In(std::chrono::seconds(1)), nullptr);
  ASSERT_TRUE(holder.ok());
  std::atomic<bool> cancelled{false};
  auto waiter = std::async(std::launch::async, [&] {
    return gate.Enter(In(std::chrono::seconds(30)), [&] { return cancelled.load(); })
        .status()
        .code();
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  cancelled = true;
  ASSERT_EQ(waiter.wait_for(std::chrono::seconds(5)), std::future_status::ready);
  EXPECT_EQ(waiter.get(), absl::StatusCode::kCancelled);
}

}  // namespace

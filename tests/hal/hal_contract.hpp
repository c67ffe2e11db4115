// SPDX-License-Identifier: MIT
// The contract every HAL backend keeps (TYPED_TEST over backends). A backend trait provides
//   static constexpr const char* kName; static constexpr bool kReactsToCommands;
//   std::unique_ptr<Instance> Make();   Instance has sensors(), commands(), timeout_us().
#pragma once

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <memory>

#include "hal/interfaces.hpp"

namespace glossy::testing {

template <class Backend>
class HalContract : public ::testing::Test {};
TYPED_TEST_SUITE_P(HalContract);

// Collects `n` samples (or stops at the end of the stream / repeated timeouts).
inline std::vector<hal::SensorSample> Collect(hal::SensorSource& src, std::size_t n,
                                              std::int64_t timeout_us) {
  std::vector<hal::SensorSample> out;
  hal::SensorSample s;
  int timeouts = 0;
  while (out.size() < n && timeouts < 3) {
    const hal::NextResult r = src.Next(s, timeout_us);
    if (r.outcome == hal::NextOutcome::kSample) {
      out.push_back(s);
    } else if (r.outcome == hal::NextOutcome::kTimeout) {
      ++timeouts;
    } else {
      EXPECT_NE(r.outcome, hal::NextOutcome::kError) << r.status.c_str();
      break;
    }
  }
  return out;
}

TYPED_TEST_P(HalContract, DeliversEveryStreamWithValidMonotonicSamples) {
  TypeParam backend;
  auto inst = backend.Make();
  ASSERT_NE(inst, nullptr);
  hal::SensorSource& src = inst->sensors();
  const auto samples = Collect(src, 300, inst->timeout_us());
  ASSERT_GE(samples.size(), 300U) << TypeParam::kName;
  std::array<std::int64_t, hal::kStreamCount> last{};
  std::array<std::uint64_t, hal::kStreamCount> seen{};
  for (const hal::SensorSample& s : samples) {
    const int k = static_cast<int>(hal::StreamOf(s));
    hal::RejectReason why{};
    EXPECT_TRUE(hal::CheckSample(s, src.Options(), why)) << hal::RejectReasonName(why);
    if (seen[static_cast<std::size_t>(k)] > 0) {
      EXPECT_GT(hal::StampOf(s), last[static_cast<std::size_t>(k)])
          << hal::StreamName(hal::StreamOf(s));
    }
    last[static_cast<std::size_t>(k)] = hal::StampOf(s);
    ++seen[static_cast<std::size_t>(k)];
    if (const auto* d = std::get_if<hal::DepthSample>(&s)) {
      EXPECT_NEAR(d->depth_m, hal::DepthFromPressure(d->pressure_pa, src.Options()), 1e-9);
    }
    if (const auto* scan = std::get_if<hal::SonarScan>(&s)) {
      EXPECT_EQ(scan->fan.beam_count, src.Options().beams_per_scan);
    }
  }
  for (int k = 0; k < hal::kStreamCount; ++k) {
    EXPECT_GT(seen[static_cast<std::size_t>(k)], 0U)
        << hal::StreamName(static_cast<hal::Stream>(k));
    const hal::StreamStats& st = src.Stats(static_cast<hal::Stream>(k));
    EXPECT_EQ(st.received, st.delivered + st.TotalRejected());
    EXPECT_GE(st.delivered, seen[static_cast<std::size_t>(k)]);
    EXPECT_EQ(st.TotalRejected(), 0U) << "a backend's own samples are valid";
  }
}

TYPED_TEST_P(HalContract, CommandSinkValidatesAndTheVehicleReacts) {
  TypeParam backend;
  auto inst = backend.Make();
  ASSERT_NE(inst, nullptr);
  hal::CommandSink& sink = inst->commands();
  hal::Trajectory bad;
  EXPECT_FALSE(sink.Send(bad).ok());
  EXPECT_EQ(sink.Stats().rejected, 1U);
  hal::Trajectory t;
  t.id = 4242;
  t.count = 1;
  t.waypoints[0] = {0.5, 0.2, 1.0, 0.1, 0.2};
  ASSERT_TRUE(sink.Send(t).ok());
  EXPECT_EQ(sink.Stats().sent, 1U);
  if (!TypeParam::kReactsToCommands) return;
  hal::SensorSample s;
  bool reacted = false;
  int quiet = 0;  // timeouts in a row: a silent vehicle ends the wait with a failure, not a hang
  for (int i = 0; i < 2000 && !reacted && quiet < 3; ++i) {
    const hal::NextResult r = inst->sensors().Next(s, inst->timeout_us());
    if (r.outcome == hal::NextOutcome::kEndOfStream) break;
    if (r.outcome == hal::NextOutcome::kTimeout) {
      ++quiet;
      continue;
    }
    quiet = 0;
    if (r.outcome != hal::NextOutcome::kSample) continue;
    if (const auto* st = std::get_if<hal::VehicleStatus>(&s)) reacted = st->trajectory_id == 4242;
  }
  EXPECT_TRUE(reacted) << TypeParam::kName << ": no status with the new trajectory id";
}

REGISTER_TYPED_TEST_SUITE_P(HalContract, DeliversEveryStreamWithValidMonotonicSamples,
                            CommandSinkValidatesAndTheVehicleReacts);

}  // namespace glossy::testing

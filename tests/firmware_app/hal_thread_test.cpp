// SPDX-License-Identifier: MIT
// The HAL thread against the simulator driven inline: the same samples in the same order, the
// commands applied at the same steps, ground truth matched to its scans, drops counted when the
// mission thread falls behind, and a clean stop however it is waiting. (Built under
// ThreadSanitizer in CI.)
#include "firmware_app/hal_thread.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <thread>
#include <vector>

#include "alloc/memory_plan.hpp"
#include "hal/sim/sim_hal.hpp"
#include "sim_support.hpp"

namespace glossy::firmware_app {
namespace {

// A sample as the bytes it would have in a log: equal samples, equal bytes.
using Seen = std::vector<std::byte>;

// A simulator, a plan with the HAL thread's queues and the thread itself.
struct Rig {
  explicit Rig(HalPace pace, double time_scale = 0, std::int64_t duration_us = 8000000,
               std::size_t command_depth = 8, std::size_t sensor_depth = 0) {
    const config::Config c = glossy::testing::DefaultConfig();
    hal::sim::SimOptions so = hal::sim::SimOptionsFromConfig(c);
    so.duration_us = duration_us;
    sim = std::make_unique<hal::sim::SimHal>(glossy::testing::TankWorld(), so);
    options = HalThreadOptionsFromConfig(c, pace, time_scale);
    options.command_depth = command_depth;
    if (sensor_depth > 0) {
      options.dvl_depth = options.attitude_depth = options.depth_depth = options.sonar_depth =
          options.status_depth = sensor_depth;
    }
    EXPECT_TRUE(HalThread::AddToPlan(options, plan).ok());
    EXPECT_TRUE(plan.Reserve(plan.BudgetedBytes(), false).ok());
    EXPECT_TRUE(hal.Init(options, plan, *sim, *sim, nullptr).ok());
    sim->SetTruthSink(&hal);
    EXPECT_TRUE(hal.Start().ok());
  }
  HalThreadOptions options;
  alloc::MemoryPlan plan;
  std::unique_ptr<hal::sim::SimHal> sim;
  HalThread hal;
};

hal::Trajectory Command(std::uint32_t id, double x) {
  hal::Trajectory t;
  t.id = id;
  t.count = 1;
  t.waypoints[0] = {x, 0.5, 1.0, 0.2, 0.0};
  return t;
}

// Takes every sample to the end, sending a command after samples 40 and 200; returns what was
// seen, counts the scans whose truth came with them and keeps the last true vehicle pose.
std::vector<Seen> Drain(HalThread& hal, std::size_t& scans, std::size_t& with_truth,
                        hal::PoseXyzRpy& last_true) {
  std::vector<Seen> seen;
  hal::SensorSample s;
  hal::TrueScan truth;
  scans = with_truth = 0;
  for (;;) {
    const hal::NextResult r = hal.Next(s, 1000000);
    if (r.outcome == hal::NextOutcome::kTimeout) continue;
    if (r.outcome != hal::NextOutcome::kSample) break;
    seen.push_back(glossy::testing::SampleBytes(s));
    if (const auto* scan = std::get_if<hal::SonarScan>(&s)) {
      ++scans;
      if (hal.TrueScanOf(*scan, truth)) {
        EXPECT_EQ(truth.stamp_us, scan->stamp_us);
        ++with_truth;
        last_true = truth.vehicle;
      }
    }
    if (seen.size() == 40) {
      EXPECT_TRUE(hal.Send(Command(1, 1.5)));
    }
    if (seen.size() == 200) {
      EXPECT_TRUE(hal.Send(Command(2, -1.0)));
    }
  }
  return seen;
}

TEST(HalThread, LockstepGivesTheInlineSamplesInTheSameOrder) {
  Rig inline_rig(HalPace::kInline);
  Rig lockstep_rig(HalPace::kLockstep);
  std::size_t scans_a = 0, truth_a = 0, scans_b = 0, truth_b = 0;
  hal::PoseXyzRpy end_a, end_b;
  const std::vector<Seen> a = Drain(inline_rig.hal, scans_a, truth_a, end_a);
  const std::vector<Seen> b = Drain(lockstep_rig.hal, scans_b, truth_b, end_b);
  ASSERT_GT(a.size(), 300U);
  EXPECT_TRUE(a == b);      // every sample, byte for byte, in the same order
  EXPECT_EQ(scans_a, 80U);  // 8 s at 10 Hz
  EXPECT_EQ(truth_a, scans_a);
  EXPECT_EQ(truth_b, scans_b);
  // The commands reached the simulator at the same steps: the vehicles end at the same place,
  // which the second command moved away from where the first one led.
  EXPECT_EQ(end_a.x_m, end_b.x_m);
  EXPECT_EQ(end_a.y_m, end_b.y_m);
  EXPECT_EQ(end_a.yaw_rad, end_b.yaw_rad);
  inline_rig.hal.Stop();
  lockstep_rig.hal.Stop();
  EXPECT_EQ(inline_rig.sim->CurrentStatus().trajectory_id, 2U);
  EXPECT_EQ(lockstep_rig.sim->CurrentStatus().trajectory_id, 2U);
  for (std::size_t q = 0; q < kHalQueueCount; ++q) {
    EXPECT_EQ(lockstep_rig.hal.QueueStats(q).overflows, 0U) << HalThread::QueueName(q);
  }
  // In lockstep no more than one sample waits at a time.
  EXPECT_LE(lockstep_rig.hal.QueueStats(1).high_water, 1U);
  EXPECT_EQ(lockstep_rig.hal.Allocations(), 0U);
}

TEST(HalThread, ASlowConsumerLosesTheOldestSamplesCountedAndTheRestInOrder) {
  // 40 s of simulator at 200x: 0.2 s of wall clock, while the consumer sleeps 0.5 s first.
  // Queues of 8: even a slow build simulates 0.8 s of sonar (8 scans) within the sleep.
  Rig rig(HalPace::kPaced, 200.0, 40000000, 8, 8);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  hal::SensorSample s;
  std::array<std::int64_t, hal::kStreamCount> last{};
  std::array<std::uint64_t, hal::kStreamCount> taken{};
  for (;;) {
    const hal::NextResult r = rig.hal.Next(s, 1000000);
    if (r.outcome == hal::NextOutcome::kTimeout) continue;
    if (r.outcome != hal::NextOutcome::kSample) {
      EXPECT_EQ(r.outcome, hal::NextOutcome::kEndOfStream);
      break;
    }
    const auto k = static_cast<std::size_t>(hal::StreamOf(s));
    EXPECT_GT(hal::StampOf(s), last[k]);
    last[k] = hal::StampOf(s);
    ++taken[k];
  }
  const std::array<hal::StreamStats, hal::kStreamCount> streams = rig.hal.StreamStats();
  std::uint64_t dropped = 0;
  for (std::size_t k = 0; k < hal::kStreamCount; ++k) {
    const alloc::ResourceStats q = rig.hal.QueueStats(k);
    EXPECT_EQ(taken[k] + q.overflows, streams[k].delivered) << HalThread::QueueName(k);
    dropped += q.overflows;
  }
  // 400 scans, and more than the sonar queue's 8 came while the consumer slept: the oldest were
  // dropped, each one counted.
  EXPECT_EQ(streams[3].delivered, 400U);
  EXPECT_LT(taken[3], 400U);
  EXPECT_EQ(rig.hal.QueueStats(3).high_water, rig.hal.QueueStats(3).capacity);
  EXPECT_GT(dropped, 0U);
}

TEST(HalThread, AFullCommandQueueRefusesTheNewest) {
  Rig rig(HalPace::kLockstep, 0, 4000000, 2);
  EXPECT_TRUE(rig.hal.Send(Command(1, 1.0)));
  EXPECT_TRUE(rig.hal.Send(Command(2, 2.0)));
  EXPECT_FALSE(rig.hal.Send(Command(3, 3.0)));
  EXPECT_EQ(rig.hal.QueueStats(5).overflows, 1U);
  hal::SensorSample s;
  while (rig.hal.Next(s, 1000000).outcome != hal::NextOutcome::kSample) {
  }
  rig.hal.Stop();
  // Both queued commands went to the simulator, in order, before its next step.
  EXPECT_EQ(rig.sim->CurrentStatus().trajectory_id, 2U);
  EXPECT_EQ(rig.hal.CommandsRefused(), 0U);
}

TEST(HalThread, StopsWhileEitherSideWaits) {
  // Lockstep: the thread waits for a request; paced: it sleeps before a sample.
  for (const HalPace pace : {HalPace::kLockstep, HalPace::kPaced}) {
    Rig rig(pace, pace == HalPace::kPaced ? 0.01 : 0, 4000000);
    hal::SensorSample s;
    (void)rig.hal.Next(s, 1000);
    const auto t0 = std::chrono::steady_clock::now();
    rig.hal.Stop();
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1)) << HalPaceName(pace);
    // After Stop, Next gives what was queued and then times out at once: nothing produces.
    const auto t1 = std::chrono::steady_clock::now();
    while (rig.hal.Next(s, 200000).outcome == hal::NextOutcome::kSample) {
    }
    EXPECT_LT(std::chrono::steady_clock::now() - t1, std::chrono::milliseconds(150))
        << HalPaceName(pace);
  }
}

TEST(HalThread, CommandsQueuedAtTheEndAreSentByStop) {
  Rig rig(HalPace::kLockstep);
  hal::SensorSample s;
  while (rig.hal.Next(s, 1000000).outcome != hal::NextOutcome::kSample) {
  }
  EXPECT_TRUE(rig.hal.Send(Command(5, 0.5)));
  rig.hal.Stop();
  EXPECT_EQ(static_cast<hal::CommandSink&>(*rig.sim).Stats().sent, 1U);
}

TEST(HalThread, APacedHalNeedsATimeScale) {
  const config::Config c = glossy::testing::DefaultConfig();
  hal::sim::SimHal sim(glossy::testing::TankWorld(), hal::sim::SimOptionsFromConfig(c));
  const HalThreadOptions o = HalThreadOptionsFromConfig(c, HalPace::kPaced, 0);
  alloc::MemoryPlan plan;
  ASSERT_TRUE(HalThread::AddToPlan(o, plan).ok());
  ASSERT_TRUE(plan.Reserve(plan.BudgetedBytes(), false).ok());
  HalThread hal;
  const Status s = hal.Init(o, plan, sim, sim, nullptr);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(std::string(s.c_str()).find("time scale"), std::string::npos) << s.c_str();
}

TEST(HalThread, RefusesAPlanWithoutItsQueues) {
  const config::Config c = glossy::testing::DefaultConfig();
  hal::sim::SimHal sim(glossy::testing::TankWorld(), hal::sim::SimOptionsFromConfig(c));
  alloc::MemoryPlan plan;
  ASSERT_TRUE(plan.Add("other", 64, "test").ok());
  ASSERT_TRUE(plan.Reserve(1 << 20, false).ok());
  HalThread hal;
  const Status s =
      hal.Init(HalThreadOptionsFromConfig(c, HalPace::kLockstep, 0), plan, sim, sim, nullptr);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(std::string(s.c_str()).find("queue.dvl"), std::string::npos) << s.c_str();
}

}  // namespace
}  // namespace glossy::firmware_app

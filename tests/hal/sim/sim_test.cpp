// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "geometry/se3.hpp"
#include "hal/replay/recorder.hpp"
#include "hal/replay/replay_hal.hpp"
#include "hal/sim/surveys.hpp"
#include "no_allocation.hpp"
#include "sim_support.hpp"
#include "temp_path.hpp"

namespace glossy::hal::sim {
namespace {

using glossy::testing::DefaultConfig;
using glossy::testing::TankWorld;
using glossy::testing::TempPath;

using TruthTap = hal::LatestTruth;

void RunFor(SimHal& sim, std::int64_t us) {
  hal::SensorSample s;
  const std::int64_t end = sim.SimTimeUs() + us;
  while (sim.SimTimeUs() < end) ASSERT_EQ(sim.Next(s, 0).outcome, hal::NextOutcome::kSample);
}

hal::Trajectory OneWaypoint(double x, double y, double z, double yaw) {
  hal::Trajectory t;
  t.id = 1;
  t.count = 1;
  t.waypoints[0] = {x, y, z, yaw, 0.0};
  return t;
}

TEST(SimHal, FollowsWaypointsWithinLimits) {
  SimOptions o = SimOptionsFromConfig(DefaultConfig());
  SimHal sim(TankWorld(), o);
  TruthTap truth;
  sim.SetTruthSink(&truth);
  ASSERT_TRUE(static_cast<hal::CommandSink&>(sim).Send(OneWaypoint(1.5, -1.0, 1.2, 1.0)).ok());
  double max_speed = 0;
  hal::SensorSample s;
  while (sim.SimTimeUs() < 40000000) {
    ASSERT_EQ(sim.Next(s, 0).outcome, hal::NextOutcome::kSample);
    max_speed = std::max(max_speed, std::fabs(truth.Pose().u_mps));
  }
  EXPECT_NEAR(truth.Pose().pose.x_m, 1.5, 0.05);
  EXPECT_NEAR(truth.Pose().pose.y_m, -1.0, 0.05);
  EXPECT_NEAR(truth.Pose().pose.z_m, 1.2, 0.05);
  EXPECT_NEAR(truth.Pose().pose.yaw_rad, 1.0, 0.04);
  EXPECT_LE(max_speed, o.max_velocity_mps.x() + 1e-9);
  EXPECT_TRUE(sim.CurrentStatus().idle);
  EXPECT_EQ(sim.CurrentStatus().collisions, 0U);
}

TEST(SimHal, StopsAtTheWallAndReportsTheCollision) {
  SimOptions o = SimOptionsFromConfig(DefaultConfig());
  SimHal sim(TankWorld(), o);
  TruthTap truth;
  sim.SetTruthSink(&truth);
  ASSERT_TRUE(static_cast<hal::CommandSink&>(sim).Send(OneWaypoint(0, -4.8, 0.8, 0)).ok());
  RunFor(sim, 60000000);
  // The wall is at y = −3.5; the vehicle keeps its collision radius from it.
  EXPECT_GT(truth.Pose().pose.y_m, -3.5 + o.collision_radius_m - 0.05);
  EXPECT_LT(truth.Pose().pose.y_m, -3.5 + o.collision_radius_m + 0.05);
  EXPECT_TRUE(sim.CurrentStatus().collision);
  EXPECT_EQ(sim.CurrentStatus().collisions, 1U);
  // The unreachable waypoint was given up: the trajectory is over, and the status says why.
  EXPECT_TRUE(sim.CurrentStatus().idle);
  EXPECT_EQ(sim.CurrentStatus().waypoints_abandoned, 1U);
}

// Over a flat floor the sonar ranges scatter around the analytic range with σ_r.
TEST(SimHal, SonarRangesMatchTheGeometryWithSigmaR) {
  World w;
  ASSERT_TRUE(ParseWorld(R"({"bounds": {"min": [-50,-50,-1], "max": [50,50,10]},
      "start": {"position": [0,0,1]}, "objects": [{"type":"plane","point":[0,0,5],"normal":[0,0,-1]}]})",
                         "floor", ".", w)
                  .ok());
  config::Config c =
      DefaultConfig({"hal.sonar.mount_rpy_deg=[0,-60,0]", "hal.sim.dropout_probability=0"});
  SimOptions o = SimOptionsFromConfig(c);
  SimHal sim(w, o);
  TruthTap truth;
  sim.SetTruthSink(&truth);
  double sum = 0, sum2 = 0;
  int n = 0;
  hal::SensorSample s;
  while (n < 96 * 200) {
    ASSERT_EQ(sim.Next(s, 0).outcome, hal::NextOutcome::kSample);
    const auto* scan = std::get_if<hal::SonarScan>(&s);
    if (scan == nullptr) continue;
    const Mat3 Rv =
        geometry::FromEulerZYX(truth.Scan().vehicle.roll_rad, truth.Scan().vehicle.pitch_rad,
                               truth.Scan().vehicle.yaw_rad);
    const Mat3 Rs = Rv * geometry::FromEulerZYX(0, -60 * M_PI / 180, 0);
    const Vec3 origin =
        Vec3(truth.Scan().vehicle.x_m, truth.Scan().vehicle.y_m, truth.Scan().vehicle.z_m) +
        Rv * Vec3(0.5, 0, 0.2);
    for (int i = 0; i < 96; ++i) {
      const double a = -0.5 * o.fan.fov_rad + o.fan.fov_rad * i / 95.0;
      const Vec3 d = Rs * Vec3(std::cos(a), 0, std::sin(a));
      const double expected = (5.0 - origin.z()) / d.z();
      ASSERT_NE(scan->range_m[static_cast<std::size_t>(i)], 0.0F);
      const double e = static_cast<double>(scan->range_m[static_cast<std::size_t>(i)]) - expected;
      sum += e;
      sum2 += e * e;
      ++n;
    }
  }
  const double mean = sum / n, sigma = std::sqrt(sum2 / n - mean * mean);
  EXPECT_LT(std::fabs(mean), 5e-4);
  EXPECT_NEAR(sigma, 0.01, 0.0005);
}

TEST(SimHal, BeyondMaxRangeIsNoReturn) {
  World w;
  ASSERT_TRUE(ParseWorld(R"({"bounds": {"min": [-50,-50,-1], "max": [50,50,100]},
      "start": {"position": [0,0,1]}, "objects": [{"type":"plane","point":[0,0,50],"normal":[0,0,-1]}]})",
                         "deep", ".", w)
                  .ok());
  SimHal sim(w, SimOptionsFromConfig(DefaultConfig()));
  hal::SensorSample s;
  int scans = 0;
  while (scans < 20) {
    ASSERT_EQ(sim.Next(s, 0).outcome, hal::NextOutcome::kSample);
    if (const auto* scan = std::get_if<hal::SonarScan>(&s)) {
      ++scans;
      for (int i = 0; i < 96; ++i) EXPECT_EQ(scan->range_m[static_cast<std::size_t>(i)], 0.0F);
    }
  }
  EXPECT_EQ(static_cast<hal::SensorSource&>(sim).Stats(hal::Stream::kSonar).TotalRejected(), 0U);
}

// Random dropouts (off by default) turn a hit into a no-return beam, and every one is counted:
// the beams reported as no return where the truth has a hit are exactly the dropouts, about
// the configured fraction of the hits.
TEST(SimHal, DropoutsAreCountedAndReportedAsNoReturn) {
  SimOptions o = SimOptionsFromConfig(DefaultConfig());
  o.noise.dropout_probability = 0.2;
  SimHal sim(TankWorld(), o);
  hal::LatestTruth truth;
  sim.SetTruthSink(&truth);
  hal::SensorSample s;
  std::uint64_t hits = 0, silent_hits = 0;
  for (int scans = 0; scans < 200;) {
    ASSERT_EQ(sim.Next(s, 0).outcome, hal::NextOutcome::kSample);
    const auto* scan = std::get_if<hal::SonarScan>(&s);
    if (scan == nullptr) continue;
    ++scans;
    ASSERT_TRUE(truth.Matches(*scan));
    for (std::size_t i = 0; i < scan->fan.beam_count; ++i) {
      if (truth.Scan().hit[i] == 0) continue;
      ++hits;
      if (scan->range_m[i] == hal::SonarScan::kNoReturn) ++silent_hits;
    }
  }
  EXPECT_EQ(silent_hits, sim.Dropouts());
  ASSERT_GT(hits, 1000U);
  const double fraction = static_cast<double>(sim.Dropouts()) / static_cast<double>(hits);
  EXPECT_NEAR(fraction, 0.2, 0.03) << sim.Dropouts() << " of " << hits << " hits";
}

std::vector<std::byte> RecordSurvey(const std::string& path, std::uint64_t seed) {
  const config::Config c = DefaultConfig();
  SimOptions o = SimOptionsFromConfig(c);
  o.seed = seed;
  o.duration_us = 20000000;
  SimHal sim(TankWorld(), o);
  hal::replay::Recorder rec;
  EXPECT_TRUE(
      rec.Open(path, {hal::replay::kVersion, config::ConfigHash(c), hal::replay::LogSource::kSim})
          .ok());
  static_cast<hal::SensorSource&>(sim).SetObserver(&rec);
  static_cast<hal::CommandSink&>(sim).SetObserver(&rec);
  sim.SetTruthSink(&rec);
  hal::Trajectory t;
  EXPECT_TRUE(MakeSurvey("lawnmower", TankWorld(), 0.3, t).ok());
  EXPECT_TRUE(static_cast<hal::CommandSink&>(sim).Send(t).ok());
  hal::SensorSample s;
  while (sim.Next(s, 0).outcome == hal::NextOutcome::kSample) {
  }
  EXPECT_TRUE(rec.Close().ok());
  std::ifstream in(path, std::ios::binary);
  std::vector<char> c2((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<std::byte> b(c2.size());
  std::memcpy(b.data(), c2.data(), c2.size());
  return b;
}

TEST(SimHal, SameSeedGivesByteIdenticalLogs) {
  const auto a = RecordSurvey(TempPath("det_a.log").string(), 5);
  const auto b = RecordSurvey(TempPath("det_b.log").string(), 5);
  const auto c = RecordSurvey(TempPath("det_c.log").string(), 6);
  EXPECT_GT(a.size(), 100000U);
  EXPECT_TRUE(a == b);
  EXPECT_FALSE(a == c);
}

TEST(Surveys, BuildInsideTheTankAndReadFiles) {
  hal::Trajectory t;
  ASSERT_TRUE(MakeSurvey("perimeter", TankWorld(), 0.3, t).ok());
  EXPECT_EQ(t.count, 25);
  for (int i = 0; i < t.count; ++i) {
    const auto& w = t.waypoints[static_cast<std::size_t>(i)];
    EXPECT_LT(std::hypot(w.x_m, w.y_m), 3.5 - 1.0);
  }
  ASSERT_TRUE(MakeSurvey("lawnmower", TankWorld(), 0.3, t).ok());
  EXPECT_GE(t.count, 4);
  const auto path = TempPath("survey.json");
  std::ofstream(path) << R"({"speed_mps": 0.2, "waypoints": [[1, 0, 1, 90], [0, 1, 1, "x"]]})";
  Status s = MakeSurvey(path.string(), TankWorld(), 0.3, t);
  EXPECT_NE(s.message().find("waypoints[1]: must be [x, y, z, yaw_deg]"), std::string_view::npos)
      << s.c_str();
  EXPECT_FALSE(MakeSurvey("/nonexistent.json", TankWorld(), 0.3, t).ok());
}

// Issue 17: survey files a hostile user may write are refused, naming the field.
TEST(Surveys, RefusesUnknownKeysFarWaypointsAndAbsurdSpeeds) {
  hal::Trajectory t;
  const auto path = TempPath("bad_survey.json");
  const auto error = [&](const std::string& text) {
    std::ofstream(path) << text;
    return std::string(MakeSurvey(path.string(), TankWorld(), 0.3, t).message());
  };
  EXPECT_EQ(error(R"({"waypoints": [[1, 0, 1, 90]]})"), "");
  EXPECT_NE(error(R"({"speed": 0.2, "waypoints": [[1, 0, 1, 90]]})")
                .find("speed: unknown key (a survey has speed_mps and waypoints)"),
            std::string::npos);
  EXPECT_NE(error(R"({"waypoints": [[1e300, 0, 1, 90]]})")
                .find("waypoints[0]: [1e+300, 0, 1] lies outside the world's bounds"),
            std::string::npos);
  EXPECT_NE(error(R"({"speed_mps": 1e300, "waypoints": [[1, 0, 1, 90]]})")
                .find("speed_mps: must be a number in (0, 5]"),
            std::string::npos);
  EXPECT_NE(error(R"({"speed_mps": 1e999, "waypoints": []})").find("number overflow"),
            std::string::npos);
  EXPECT_NE(error(R"({"waypoints": [[1, 0, 1, 90]], "waypoints": []})").find("duplicate key"),
            std::string::npos);
  EXPECT_NE(std::string(MakeSurvey("/dev/zero", TankWorld(), 0.3, t).message())
                .find("/dev/zero: is a character device, not a survey file"),
            std::string::npos);
}

}  // namespace
}  // namespace glossy::hal::sim

namespace glossy::hal::sim {
namespace {

// After start-up the per-sample path (simulate, record, replay, dead reckoning) never touches
// the heap.
TEST(HalMemory, SimRecordAndReplayDoNotAllocatePerSample) {
  const config::Config c = DefaultConfig();
  SimOptions o = SimOptionsFromConfig(c);
  o.duration_us = 20000000;
  SimHal sim(TankWorld(), o);
  const std::string path = TempPath("noalloc.log").string();
  hal::replay::Recorder rec;
  ASSERT_TRUE(rec.Open(path, {hal::replay::kVersion, 0, hal::replay::LogSource::kSim}).ok());
  static_cast<hal::SensorSource&>(sim).SetObserver(&rec);
  static_cast<hal::CommandSink&>(sim).SetObserver(&rec);
  sim.SetTruthSink(&rec);
  hal::Trajectory t;
  ASSERT_TRUE(MakeSurvey("perimeter", TankWorld(), 0.3, t).ok());
  hal::SensorSample s;
  std::size_t n = 0;
  {
    glossy::testing::ScopedNoAllocation guard("sim + recorder");
    EXPECT_TRUE(static_cast<hal::CommandSink&>(sim).Send(t).ok());
    while (sim.Next(s, 0).outcome == hal::NextOutcome::kSample) ++n;
  }
  ASSERT_TRUE(rec.Close().ok());
  EXPECT_EQ(n, 940U);  // 20 s × (5 + 20 + 10 + 10 + 2) samples per second
  hal::replay::ReplayHal replay({});
  ASSERT_TRUE(replay.Open(path).ok());
  std::size_t m = 0;
  {
    glossy::testing::ScopedNoAllocation guard("replay");
    while (replay.Next(s, 0).outcome == hal::NextOutcome::kSample) ++m;
  }
  EXPECT_EQ(m, n);
}

}  // namespace
}  // namespace glossy::hal::sim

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

// Each injected fault (hal.sim.faults) does what it says in its window and nothing outside it,
// and what the HAL boundary refuses of it is counted by reason.
struct FaultRun {
  std::uint64_t dvl = 0, dvl_unlocked = 0, scans = 0, blank_scans = 0, spikes = 0;
  std::uint64_t depth = 0, depth_repeats = 0;
  std::int64_t first_stamp = 0, largest_step_us = 0;
  // Outside the window: samples delivered and a sum of their values (DVL vx, yaw, depth, the
  // middle beam's range), which must be the clean run's.
  std::uint64_t outside = 0;
  double outside_sum = 0;
  std::array<std::uint64_t, hal::kRejectReasonCount> rejected{};
};

// 12 s of the simulator with `faults` (a window from 4 to 8 s), counting what falls in it.
FaultRun RunFaults(const std::string& faults) {
  config::Config c = DefaultConfig({"hal.sim.faults=\"" + faults + "\""});
  SimOptions o = SimOptionsFromConfig(c);
  o.duration_us = 12000000;
  SimHal sim(TankWorld(), o);
  hal::SensorSample s;
  FaultRun r;
  double last_depth = -1, last_yaw = 0;
  std::int64_t last_stamp = 0;
  bool first = true;
  while (sim.Next(s, 0).outcome == hal::NextOutcome::kSample) {
    const std::int64_t stamp = hal::StampOf(s);
    if (first) r.first_stamp = stamp;
    if (!first) r.largest_step_us = std::max(r.largest_step_us, stamp - last_stamp);
    first = false;
    last_stamp = std::max(last_stamp, stamp);
    const double t = static_cast<double>(sim.SimTimeUs()) * 1e-6;
    const bool in = t >= 4.0 && t < 8.0;  // the fault's window, [start, start + duration)
    if (const auto* d = std::get_if<hal::DvlSample>(&s); d && in) {
      ++r.dvl;
      if (!d->bottom_lock) ++r.dvl_unlocked;
    } else if (const auto* a = std::get_if<hal::AttitudeSample>(&s); a && in) {
      if (std::fabs(geometry::WrapAngle(a->yaw_rad - last_yaw)) > 0.3) ++r.spikes;
      last_yaw = a->yaw_rad;
    } else if (const auto* p = std::get_if<hal::DepthSample>(&s); p && in) {
      ++r.depth;
      if (p->depth_m == last_depth) ++r.depth_repeats;
      last_depth = p->depth_m;
    } else if (const auto* sc = std::get_if<hal::SonarScan>(&s); sc && in) {
      ++r.scans;
      bool any = false;
      for (std::size_t i = 0; i < sc->fan.beam_count; ++i)
        any = any || sc->range_m[i] != hal::SonarScan::kNoReturn;
      if (!any) ++r.blank_scans;
    }
    if (const auto* a = std::get_if<hal::AttitudeSample>(&s); a && !in) last_yaw = a->yaw_rad;
    if (const auto* p = std::get_if<hal::DepthSample>(&s); p && !in) last_depth = p->depth_m;
    if (!in) {
      ++r.outside;
      if (const auto* d = std::get_if<hal::DvlSample>(&s)) r.outside_sum += d->vx_mps;
      if (const auto* a = std::get_if<hal::AttitudeSample>(&s)) r.outside_sum += a->yaw_rad;
      if (const auto* p = std::get_if<hal::DepthSample>(&s)) r.outside_sum += p->depth_m;
      if (const auto* sc = std::get_if<hal::SonarScan>(&s))
        r.outside_sum += static_cast<double>(sc->range_m[48]);
    }
  }
  for (std::size_t k = 0; k < hal::kStreamCount; ++k)
    for (int i = 0; i < hal::kRejectReasonCount; ++i)
      r.rejected[static_cast<std::size_t>(i)] += static_cast<const hal::SensorSource&>(sim)
                                                     .Stats(static_cast<hal::Stream>(k))
                                                     .rejected[static_cast<std::size_t>(i)];
  return r;
}

TEST(SimFaults, EachFaultActsInItsWindowOnly) {
  const FaultRun clean = RunFaults("");
  EXPECT_EQ(clean.dvl, 20u);  // 4 s at 5 Hz
  EXPECT_EQ(clean.dvl_unlocked, 0u);
  EXPECT_EQ(clean.blank_scans, 0u);
  EXPECT_EQ(clean.depth_repeats, 0u);
  EXPECT_EQ(clean.spikes, 0u);
  for (std::size_t i = 0; i < clean.rejected.size(); ++i)
    EXPECT_EQ(clean.rejected[i], 0u) << hal::RejectReasonName(static_cast<hal::RejectReason>(i));

  EXPECT_EQ(RunFaults("dvl_dropout:4:4").dvl, 0u);
  const FaultRun lost = RunFaults("dvl_lost_lock:4:4");
  EXPECT_EQ(lost.dvl, 20u);
  EXPECT_EQ(lost.dvl_unlocked, 20u);
  const FaultRun frozen = RunFaults("depth_frozen:4:4");
  // Every reading in the window repeats the last one before it.
  EXPECT_EQ(frozen.depth, 40u);
  EXPECT_EQ(frozen.depth_repeats, frozen.depth);
  const FaultRun blind = RunFaults("sonar_blackout:4:4");
  EXPECT_EQ(blind.blank_scans, blind.scans);
  EXPECT_EQ(blind.scans, 40u);
  // Spikes on every 10th of the 80 attitude samples, each there and back.
  const FaultRun spiky = RunFaults("ahrs_spike:4:4:30");
  EXPECT_EQ(spiky.spikes, 16u);
  // Out of order and duplicated samples are refused at the HAL boundary as time_backwards.
  const auto backwards = static_cast<std::size_t>(hal::RejectReason::kTimeBackwards);
  const FaultRun shuffled = RunFaults("out_of_order:4:4");
  EXPECT_GE(shuffled.rejected[backwards], 80u);  // about half of the 188 samples of 4 s
  const FaultRun twice = RunFaults("duplicate:4:4");
  EXPECT_EQ(twice.rejected[backwards], 188u);  // every sample of the 4 s once more
  // Malformed: every 5th sample of each stream in the window, each refused for its reason: of
  // 20 DVL, 80 attitude, 40 depth samples and 40 scans, 4, 16, 8 and 8 are spoiled, half of the
  // first three NaN and half out of range, the scans in turn with half the beams, an absurd
  // range and a NaN intensity; 1 or 2 of the 8 vehicle status samples count a collision 0 times.
  const FaultRun bad = RunFaults("malformed:4:4");
  EXPECT_EQ(bad.rejected[static_cast<std::size_t>(hal::RejectReason::kNonFinite)], 2u + 8 + 4 + 2);
  EXPECT_EQ(bad.rejected[static_cast<std::size_t>(hal::RejectReason::kBadBeamCount)], 3u);
  const std::uint64_t out_of_range =
      bad.rejected[static_cast<std::size_t>(hal::RejectReason::kOutOfRange)];
  EXPECT_GE(out_of_range, 2u + 8 + 4 + 3 + 1);
  EXPECT_LE(out_of_range, 2u + 8 + 4 + 3 + 2);
  EXPECT_EQ(bad.rejected[backwards], 0u);
  // Outside their window the faults change nothing (the same noise is drawn with or without).
  for (const char* f :
       {"dvl_dropout:4:4", "dvl_lost_lock:4:4", "depth_frozen:4:4", "sonar_blackout:4:4",
        "ahrs_spike:4:4", "out_of_order:4:4", "duplicate:4:4", "malformed:4:4"}) {
    const FaultRun r = RunFaults(f);
    EXPECT_EQ(r.outside, clean.outside) << f;
    EXPECT_EQ(r.outside_sum, clean.outside_sum) << f;
  }
  // A time jump moves every later stamp ahead: the largest step between samples is the jump.
  const FaultRun jumped = RunFaults("time_jump:4:0:3");
  EXPECT_GE(jumped.largest_step_us, 3000000);
  EXPECT_LT(clean.largest_step_us, 200001);
}

TEST(SimFaults, BadFaultListsNameTheEntry) {
  config::SimFaults f;
  std::string error;
  EXPECT_TRUE(config::ParseSimFaults(" dvl_dropout:60:20 , ahrs_spike:100:10:45", f, error));
  ASSERT_EQ(f.count, 2u);
  EXPECT_EQ(f.items[1].kind, config::SimFaultKind::kAhrsSpike);
  EXPECT_EQ(f.items[1].magnitude, 45.0);
  EXPECT_EQ(f.items[0].start_s, 60.0);
  EXPECT_FALSE(config::ParseSimFaults("dvl_dropout:60", f, error));
  EXPECT_NE(error.find("entry 1 \"dvl_dropout:60\": expected kind:start_s:duration_s"),
            std::string::npos)
      << error;
  EXPECT_FALSE(config::ParseSimFaults("dvl_dropout:1:2,gremlins:1:2", f, error));
  EXPECT_NE(error.find("entry 2 \"gremlins:1:2\": unknown kind"), std::string::npos) << error;
  EXPECT_FALSE(config::ParseSimFaults("depth_frozen:-1:2", f, error));
  EXPECT_NE(error.find("start_s must be"), std::string::npos) << error;
  EXPECT_FALSE(config::ParseSimFaults("depth_frozen:1:nan", f, error));
  EXPECT_NE(error.find("duration_s must be"), std::string::npos) << error;
  EXPECT_FALSE(config::ParseSimFaults("ahrs_spike:1:2:400", f, error));
  EXPECT_NE(error.find("at most 180"), std::string::npos) << error;
  // In a configuration, the error names the field.
  const config::LoadResult c = config::LoadConfig({"", {"hal.sim.faults=\"sonar_blackout:5\""}});
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.Message().find("hal.sim.faults"), std::string::npos) << c.Message();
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

// SPDX-License-Identifier: MIT
#include "submap/submap_builder.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hal/sim/surveys.hpp"
#include "hal/sonar_geometry.hpp"
#include "no_allocation.hpp"
#include "sim_support.hpp"

namespace glossy::submap {
namespace {

// With true vehicle poses, every submap point lies within a few σ_r of the simulator's true
// return, and submaps close every scans_per_submap scans.
TEST(SubmapBuilder, PointsMatchTheSimulatorsTrueReturns) {
  const config::Config c = glossy::testing::DefaultConfig({"hal.sim.dropout_probability=0"});
  hal::sim::SimOptions o = hal::sim::SimOptionsFromConfig(c);
  hal::sim::SimHal simhal(glossy::testing::TankWorld(), o);
  hal::LatestTruth truth;
  simhal.SetTruthSink(&truth);
  hal::Trajectory t;
  ASSERT_TRUE(hal::sim::MakeSurvey("perimeter", glossy::testing::TankWorld(), 0.3, t).ok());
  ASSERT_TRUE(static_cast<hal::CommandSink&>(simhal).Send(t).ok());
  std::vector<std::byte> memory(SubmapBuilder::RequiredBytes(100, 96));
  alloc::Arena arena(memory);
  SubmapBuilder builder;
  ASSERT_TRUE(builder.Init(arena, 100, 96).ok());
  hal::SensorSample s;
  int closed = 0;
  double worst = 0;
  std::size_t checked = 0;
  glossy::testing::ScopedNoAllocation guard("submap builder");
  while (closed < 3) {
    ASSERT_EQ(simhal.Next(s, 0).outcome, hal::NextOutcome::kSample);
    const auto* scan = std::get_if<hal::SonarScan>(&s);
    if (scan == nullptr) continue;
    const std::size_t before = builder.Current().scans == 100 ? 0 : builder.Current().points.size();
    const bool done = builder.AddScan(*scan, hal::ToPose3(truth.Scan().vehicle));
    const Submap& m = builder.Current();
    std::size_t k = before;
    for (int i = 0; i < 96; ++i) {
      if (scan->range_m[static_cast<std::size_t>(i)] == 0.0F) continue;
      ASSERT_EQ(truth.Scan().hit[static_cast<std::size_t>(i)], 1);
      const Eigen::Vector3d world = m.base_pose.Transform(m.points[k++].cast<double>());
      const Eigen::Vector3d expected(truth.Scan().point_m[3 * static_cast<std::size_t>(i)],
                                     truth.Scan().point_m[3 * static_cast<std::size_t>(i) + 1],
                                     truth.Scan().point_m[3 * static_cast<std::size_t>(i) + 2]);
      worst = std::max(worst, (world - expected).norm());
      ++checked;
    }
    if (done) {
      ++closed;
      EXPECT_EQ(m.scans, 100U);
      EXPECT_EQ(m.origins.size(), 100U);
      EXPECT_EQ(m.index, static_cast<std::uint32_t>(closed - 1));
    }
  }
  EXPECT_GT(checked, 20000U);
  EXPECT_LT(worst, 0.06);  // σ_r = 0.01 m, float storage
  EXPECT_EQ(builder.DroppedReturns(), 0U);
}

// A closed submap is re-based at its anchor scan: the base is the vehicle pose and stamp of
// scan 50 of 100 (or scan 0 for Anchor::kFirst), every point keeps its world position, the
// first scan's frame is recorded for the submap map, and scan_ends splits the points by scan.
TEST(SubmapBuilder, ClosedSubmapIsAnchoredAtItsMiddleScan) {
  for (const Anchor anchor : {Anchor::kMiddle, Anchor::kFirst}) {
    std::vector<std::byte> memory(SubmapBuilder::RequiredBytes(100, 8));
    alloc::Arena arena(memory);
    SubmapBuilder builder;
    ASSERT_TRUE(builder.Init(arena, 100, 8, anchor).ok());
    EXPECT_EQ(builder.AnchorScan(), anchor == Anchor::kMiddle ? 50U : 0U);
    hal::SonarScan scan;
    scan.fan.beam_count = 8;
    scan.fan.fov_rad = 0.5;
    scan.fan.mount = {0.5, 0.0, 0.2, 0.0, -0.26, 0.0};
    scan.fan.max_range_m = 10.0;
    std::vector<geometry::Pose3> vehicles;
    std::vector<Eigen::Vector3d> world;  // every return, in order
    bool closed = false;
    for (int i = 0; i < 100; ++i) {
      // A curved path with heading and a little pitch, so that re-basing is not a translation.
      const double s = 0.1 * i;
      const geometry::Pose3 v{
          geometry::FromEulerZYX(0.01 * s, -0.02 * s, 0.3 * s),
          Eigen::Vector3d(2.0 * std::cos(0.2 * s), 2.0 * std::sin(0.2 * s), 1.0 + 0.05 * s)};
      vehicles.push_back(v);
      scan.stamp_us = 1000000 + 100000 * i;
      for (int b = 0; b < 8; ++b) {
        scan.range_m[static_cast<std::size_t>(b)] =
            (i + b) % 3 == 0 ? hal::SonarScan::kNoReturn : static_cast<float>(1.0 + 0.1 * b);
        if (scan.range_m[static_cast<std::size_t>(b)] == hal::SonarScan::kNoReturn) continue;
        world.push_back(
            (v * hal::MountPose(scan.fan))
                .Transform(static_cast<double>(scan.range_m[static_cast<std::size_t>(b)]) *
                           hal::BeamDirection(scan.fan, b)));
      }
      closed = builder.AddScan(scan, v);
      EXPECT_EQ(closed, i == 99);
    }
    ASSERT_TRUE(closed);
    const Submap& m = builder.Current();
    const std::size_t a = builder.AnchorScan();
    EXPECT_EQ(m.base_stamp_us, 1000000 + 100000 * static_cast<std::int64_t>(a));
    EXPECT_LT((m.base_pose.t - vehicles[a].t).norm(), 1e-12);
    EXPECT_LT((m.base_pose.R - vehicles[a].R).norm(), 1e-12);
    const geometry::Pose3 expected_first = vehicles[a].Inverse() * vehicles[0];
    EXPECT_LT((m.first_in_base.t - expected_first.t).norm(), 1e-9);
    EXPECT_LT((m.first_in_base.R - expected_first.R).norm(), 1e-9);
    ASSERT_EQ(m.points.size(), world.size());
    double worst = 0;
    for (std::size_t i = 0; i < world.size(); ++i)
      worst =
          std::max(worst, (m.base_pose.Transform(m.points[i].cast<double>()) - world[i]).norm());
    EXPECT_LT(worst, 1e-5);  // float storage
    // Each scan's sonar origin, and the scan boundaries: 8 beams, every third return missing.
    ASSERT_EQ(m.scan_ends.size(), 100U);
    std::uint32_t previous = 0;
    for (std::size_t i = 0; i < 100; ++i) {
      const Eigen::Vector3d origin =
          (vehicles[a].Inverse() * vehicles[i] * hal::MountPose(scan.fan)).t;
      EXPECT_LT((m.origins[i].cast<double>() - origin).norm(), 1e-5) << i;
      std::uint32_t returns = 0;
      for (int b = 0; b < 8; ++b) returns += (static_cast<int>(i) + b) % 3 != 0 ? 1 : 0;
      EXPECT_EQ(m.scan_ends[i] - previous, returns) << i;
      previous = m.scan_ends[i];
    }
    EXPECT_EQ(previous, m.points.size());
  }
}

}  // namespace
}  // namespace glossy::submap

// SPDX-License-Identifier: MIT
#include "submap/submap_builder.hpp"

#include <gtest/gtest.h>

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

}  // namespace
}  // namespace glossy::submap

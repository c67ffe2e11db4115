// SPDX-License-Identifier: MIT
#include "firmware_app/memory_layout.hpp"

#include <gtest/gtest.h>

#include <array>
#include <vector>

#include "alloc/checked_size.hpp"
#include "alloc/spsc_queue.hpp"
#include "firmware_app/hal_thread.hpp"
#include "hal/messages.hpp"
#include "mapping/from_config.hpp"
#include "mapping/global_map.hpp"
#include "planning/from_config.hpp"
#include "slam/pose_graph.hpp"
#include "slam/solver.hpp"
#include "web/status_server.hpp"

namespace glossy::firmware_app {
namespace {

config::Config Default(std::vector<std::string> sets = {}) {
  config::LoadResult r = config::LoadConfig({"", std::move(sets)});
  EXPECT_TRUE(r.ok()) << r.Message();
  return *r.config;
}

std::size_t Bytes(const alloc::MemoryPlan& plan, const std::string& name) {
  for (const auto& line : plan.Report()) {
    if (line.name == name) return line.bytes;
  }
  ADD_FAILURE() << "no sub-arena " << name;
  return 0;
}

TEST(MemoryLayout, DefaultPlanFitsItsBudgetAndReserves) {
  const config::Config c = Default();
  alloc::MemoryPlan plan;
  ASSERT_TRUE(PlanMemory(c, plan).ok());
  EXPECT_LE(plan.BudgetedBytes(), c.memory.budget_bytes);
  ASSERT_TRUE(plan.Reserve(c.memory.budget_bytes, false).ok());
  // OctoMap's heap is budgeted from the map volume (global_map.hpp; the bound is checked against
  // a full-volume mirror in mapping_tests), not carved.
  const mapping::GlobalMapOptions map = mapping::MapOptionsFromConfig(c, Eigen::Vector3d::Zero());
  EXPECT_EQ(Bytes(plan, "map.octree"), 2 * mapping::GlobalMap::OctreeBoundBytes(map));
  EXPECT_EQ(plan.Get("map.octree"), nullptr);
  EXPECT_EQ(Bytes(plan, "saliency.vocabulary"), 50u * 352u * 4u);
  // Civetweb's own heap, when the status server is on (web.enabled, the default).
  EXPECT_EQ(Bytes(plan, "web.civetweb"),
            web::StatusServer::HeapBoundBytes(web::ServerOptionsFromConfig(c)));
  EXPECT_EQ(plan.HeapBoundBytes(),
            Bytes(plan, "map.octree") + mapping::GlobalMap::FixedHeapBytes() +
                Bytes(plan, "saliency.vocabulary") + Bytes(plan, "web.civetweb"));
  EXPECT_NE(plan.Get("queue.sonar"), nullptr);
  // The pose graph and its solver fit the lines sized by their RequiredBytes.
  slam::PoseGraph graph;
  slam::PoseGraphSolver solver;
  ASSERT_NE(plan.Get("slam.graph"), nullptr);
  EXPECT_TRUE(
      graph.Init(*plan.Get("slam.graph"), c.capacities.max_submaps, c.capacities.max_factors).ok());
  EXPECT_TRUE(
      solver
          .Init(*plan.Get("slam.solver"), {c.capacities.max_submaps, c.capacities.max_factors,
                                           c.capacities.max_factor_blocks})
          .ok());
}

TEST(MemoryLayout, SizesFollowTheCapacities) {
  alloc::MemoryPlan small, large;
  ASSERT_TRUE(PlanMemory(Default({"capacities.max_submaps=10", "mission.submaps=5"}), small).ok());
  ASSERT_TRUE(PlanMemory(Default({"capacities.max_submaps=20", "mission.submaps=5"}), large).ok());
  // The mission's store holds every submap's returns (12 B a point) and a few records each.
  const std::size_t grown = Bytes(large, "mission.store") - Bytes(small, "mission.store");
  EXPECT_GE(grown, 10u * 100u * 96u * 12u);
  EXPECT_LT(grown, 10u * (100u * 96u * 12u + 2048u));
  EXPECT_GT(Bytes(large, "map.submaps"), Bytes(small, "map.submaps"));
  alloc::MemoryPlan deep;
  ASSERT_TRUE(PlanMemory(Default({"queues.sonar_depth=64"}), deep).ok());
  alloc::MemoryPlan shallow;
  ASSERT_TRUE(PlanMemory(Default({"queues.sonar_depth=32"}), shallow).ok());
  EXPECT_GT(Bytes(deep, "queue.sonar"), Bytes(shallow, "queue.sonar"));
}

// A queue line is SpscQueue's own RequiredBytes; a queue must fit in exactly that, for small and
// large items (so the line is enough, not merely equal to a second formula).
template <class T>
void ExpectQueueFits(std::size_t depth) {
  std::vector<std::byte> region(alloc::SpscQueue<T>::RequiredBytes(depth));
  alloc::Arena arena(region);
  alloc::SpscQueue<T> q;
  EXPECT_TRUE(q.Init(arena, depth).ok()) << sizeof(T) << "-byte items, depth " << depth;
}

TEST(MemoryLayout, QueueLinesAreEnoughForTheQueues) {
  for (std::size_t depth : {1u, 2u, 15u, 64u, 1000u}) {
    ExpectQueueFits<std::uint32_t>(depth);
    ExpectQueueFits<std::uint64_t>(depth);
    ExpectQueueFits<std::array<double, 8>>(depth);
    ExpectQueueFits<std::array<char, 900>>(depth);
    ExpectQueueFits<hal::SonarScan>(depth);
  }
  alloc::MemoryPlan plan;
  ASSERT_TRUE(PlanMemory(Default(), plan).ok());
  EXPECT_EQ(Bytes(plan, "queue.sonar"), alloc::SpscQueue<Sequenced<hal::SonarScan>>::RequiredBytes(
                                            Default().queues.sonar_depth));
  EXPECT_EQ(Bytes(plan, "queue.status"),
            alloc::SpscQueue<Sequenced<hal::VehicleStatus>>::RequiredBytes(
                Default().queues.status_depth));
  // The simulator's ground truth has a queue of the sonar's depth; a vehicle link has none.
  EXPECT_EQ(Bytes(plan, "queue.truth"),
            alloc::SpscQueue<hal::TrueScan>::RequiredBytes(Default().queues.sonar_depth + 1));
  alloc::MemoryPlan dds;
  ASSERT_TRUE(PlanMemory(Default({"hal.backend=\"dds\""}), dds).ok());
  for (const alloc::MemoryPlanLine& line : dds.Report()) EXPECT_NE(line.name, "queue.truth");
}

// Sizes are computed with checked arithmetic: a volume whose grid needs more than 2^64 bytes
// gives map.global (and what follows the voxel count) as an overflow, and the plan refuses it
// naming the line; a huge volume that fits in 64 bits gives its true size, never one wrapped
// modulo 2^64 (issue 17: "map.global asks for 5959535557742717696"). The configurations are
// made in code, past the schema's key-range check, as a caller of PlanMemory could.
TEST(MemoryLayout, HugeVolumesGiveTheTrueSizeOrAnOverflowNamingTheLine) {
  config::Config c = Default();
  c.map.voxel_resolution_m = 0.01;
  for (int a = 0; a < 3; ++a) {
    c.map.volume_min_m[static_cast<std::size_t>(a)] = -1e4;
    c.map.volume_max_m[static_cast<std::size_t>(a)] = 1e4;
  }
  {
    alloc::MemoryPlan plan;
    ASSERT_TRUE(PlanMemory(c, plan).ok());
    EXPECT_EQ(Bytes(plan, "map.global"), alloc::kSizeOverflow);  // 8e18 voxels x 20 B
    EXPECT_EQ(Bytes(plan, "map.octree"), alloc::kSizeOverflow);
    EXPECT_EQ(Bytes(plan, "planner.rrt"), alloc::kSizeOverflow);
    const Status s = plan.Reserve(c.memory.budget_bytes, false);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(std::string(s.message()).find("overflows 64 bits"), std::string::npos) << s.c_str();
    EXPECT_NE(std::string(s.message()).find("map.global overflows"), std::string::npos)
        << s.c_str();
  }
  // ±10 km horizontally, 3.75 m deep: 2e6 x 2e6 x 375 voxels, 3e16 bytes, which fits.
  c.map.volume_min_m[2] = -0.5;
  c.map.volume_max_m[2] = 3.25;
  {
    alloc::MemoryPlan plan;
    ASSERT_TRUE(PlanMemory(c, plan).ok());
    const mapping::GlobalMapOptions map = mapping::MapOptionsFromConfig(c, Eigen::Vector3d::Zero());
    const std::size_t cells = mapping::GlobalMap::CellCount(map);
    EXPECT_EQ(cells, 2000000ull * 2000000ull * 375ull);
    EXPECT_GT(Bytes(plan, "map.global"), cells * 20);
    EXPECT_LT(Bytes(plan, "map.global"), cells * 20 + 1000000);
    EXPECT_NE(Bytes(plan, "map.octree"), alloc::kSizeOverflow);
    EXPECT_GT(Bytes(plan, "map.octree"), cells * 64);  // a 32-byte node and more per voxel, x 2
    const Status s = plan.Reserve(c.memory.budget_bytes, false);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(std::string(s.message())
                  .find("memory plan needs " + std::to_string(plan.BudgetedBytes()) + " bytes"),
              std::string::npos)
        << s.c_str();
  }
}

}  // namespace
}  // namespace glossy::firmware_app

// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <numbers>
#include <vector>

#include "config/config.hpp"
#include "hal/sim/world.hpp"
#include "hal/sonar_geometry.hpp"
#include "mapping/global_map.hpp"
#include "planning/collision.hpp"
#include "planning/from_config.hpp"
#include "planning/nbv.hpp"
#include "room.hpp"

namespace glossy::planning {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

using testing::Room;
using testing::RoomMap;
hal::SonarFan Fan(double pitch_deg = -10) { return testing::RoomFan(pitch_deg); }

// The map, the checker and a line scanner that observes the room from given poses.
struct Scene {
  std::vector<std::byte> memory;
  alloc::Arena arena;
  mapping::GlobalMap map;
  CollisionChecker cc{Eigen::Vector3d(0.9, 0.6, 0.5)};
  std::vector<std::unique_ptr<mapping::OwnedSubmapMap>> submaps;
  Scene() : memory(mapping::GlobalMap::RequiredBytes(RoomMap()) + (8 << 20)), arena(memory) {
    EXPECT_TRUE(map.Init(arena, RoomMap()).ok());
    cc.Update(map);
  }
  // Ray-casts the room with `fan` from each pose into one new submap (base = world) and fuses it.
  void Observe(const std::vector<PlanPose>& poses, const hal::SonarFan& fan) {
    auto m = testing::CastSubmap(Room(), poses, fan);
    map.Fuse(static_cast<std::uint32_t>(submaps.size()), *m, geometry::Pose3::Identity());
    submaps.push_back(std::move(m));
    cc.Update(map);
  }
  // A full turn on the spot with fans pitched from −40° to 40°.
  void LookAround(const Eigen::Vector3d& at) {
    for (double pitch : {-40.0, -20.0, 0.0, 20.0, 40.0}) {
      std::vector<PlanPose> poses;
      for (int k = 0; k < 180; ++k) poses.push_back({at, k * 2 * kDeg});
      Observe(poses, Fan(pitch));
    }
  }
  double RoomObserved() const {
    std::size_t known = 0, total = 0;
    for (std::size_t i = 0; i < map.Size(); ++i) {
      const Eigen::Vector3d c = map.Center(i);
      if ((c.cwiseAbs().head<2>().array() > 3.0).any() || c.z() < 0 || c.z() > 3) continue;
      ++total;
      known += map.Observed(i) != mapping::Occupancy::kUnknown ? 1 : 0;
    }
    return static_cast<double>(known) / static_cast<double>(total);
  }
};

// A planner with its own arena, initialised on `map`; `ok` says whether Init succeeded.
struct TestPlanner {
  std::vector<std::byte> memory;
  alloc::Arena arena;
  NbvPlanner planner;
  bool ok = false;
  TestPlanner(const NbvOptions& o, const mapping::GlobalMap& map)
      : memory(NbvPlanner::RequiredBytes(o, map.Size())), arena(memory) {
    ok = planner.Init(arena, o, map).ok();
  }
};

// The scene after a look around from (0, 0, 1.5), and a default planner on its map.
std::unique_ptr<TestPlanner> LookedAround(Scene& s) {
  s.LookAround({0, 0, 1.5});
  NbvOptions o;
  o.fan = Fan();
  return std::make_unique<TestPlanner>(o, s.map);
}

// Fuses a new submap of occupied voxels into the scene's map: a box of half extents `half`
// around each of `centres` (sampled every 0.075 m, five hits each).
void Occupy(Scene& s, const std::vector<Eigen::Vector3d>& centres, const Eigen::Vector3d& half) {
  mapping::OwnedSubmapMap m(0.15, {20000, 0});
  for (const Eigen::Vector3d& c : centres)
    for (double x = -half.x(); x <= half.x() + 1e-9; x += 0.075)
      for (double y = -half.y(); y <= half.y() + 1e-9; y += 0.075)
        for (double z = -half.z(); z <= half.z() + 1e-9; z += 0.075)
          for (int k = 0; k < 5; ++k)
            ASSERT_TRUE(m.InsertVoxel(c + Eigen::Vector3d(x, y, z), true));
  s.map.Fuse(static_cast<std::uint32_t>(s.submaps.size()), m, geometry::Pose3::Identity());
  s.cc.Update(s.map);
}

TEST(Collision, WallsRejectUnknownRejectsKnownFreeAccepts) {
  Scene s;
  const PlanPose start{{0, 0, 1.5}, 0};
  // Nothing observed: only the initial free space (3 × 3 × 2.5 m around the start) is free.
  EXPECT_EQ(s.cc.CheckEdge(start, {{0.3, 0.2, 1.5}, 0.5}), Blocked::kNo);
  EXPECT_EQ(s.cc.CheckEdge(start, {{2.0, 0, 1.5}, 0}), Blocked::kUnknown);
  s.LookAround(start.position);
  // Observed free space in front of the wall is accepted; through the wall (x = 3) is rejected
  // by FCL on the occupied voxels.
  EXPECT_EQ(s.cc.CheckEdge(start, {{2.0, 0, 1.5}, 0}), Blocked::kNo);
  const std::uint64_t fcl_before = s.cc.Stats().fcl_queries;
  EXPECT_EQ(s.cc.CheckEdge({{2.0, 0, 1.5}, 0}, {{3.2, 0, 1.5}, 0}), Blocked::kOccupied);
  EXPECT_GT(s.cc.Stats().fcl_queries, fcl_before);
  EXPECT_GT(s.cc.Stats().occupied_hits, 0U);
  // Leaving the volume is rejected too.
  EXPECT_EQ(s.cc.CheckPose({{5.0, 0, 1.5}, 0}), Blocked::kOutOfVolume);
}

TEST(Gain, EdgeIntoFullyKnownSpaceIsZeroAndIntoUnknownIsNot) {
  Scene s;
  NbvOptions o;
  o.fan = Fan();
  o.max_nodes = 100;
  TestPlanner tp(o, s.map);
  ASSERT_TRUE(tp.ok);
  NbvPlanner& planner = tp.planner;
  const PlanPose a{{0, 0, 1.5}, 0}, b{{1.0, 0.5, 1.5}, 0.4};
  const std::uint32_t before = planner.EdgeGain(a, b);
  EXPECT_GT(before, 100U);
  // Make every voxel of the volume known: free inside the room, occupied at its walls.
  mapping::OwnedSubmapMap all(0.15, {s.map.Size(), 0});
  for (std::size_t i = 0; i < s.map.Size(); ++i) {
    const Eigen::Vector3d c = s.map.Center(i);
    const bool wall = (c.cwiseAbs().head<2>().array() > 2.95).any() || c.z() < 0.05 || c.z() > 2.95;
    ASSERT_TRUE(all.InsertVoxel(c, wall));
  }
  s.map.Fuse(0, all, geometry::Pose3::Identity());
  EXPECT_EQ(s.map.Counts().known, s.map.Counts().voxels);
  EXPECT_EQ(planner.EdgeGain(a, b), 0U);
  // Gains count distinct voxels: a path back and forth gains no more than the path once.
  Scene fresh;
  TestPlanner tp2(o, fresh.map);
  ASSERT_TRUE(tp2.ok);
  NbvPlanner& p2 = tp2.planner;
  const PlanPose there[2] = {a, b};
  const PlanPose back[3] = {a, b, a};
  EXPECT_EQ(p2.PathGain(there), p2.EdgeGain(a, b));
  EXPECT_LE(p2.PathGain(back), p2.PathGain(there) + p2.EdgeGain(b, a));
  EXPECT_GE(p2.PathGain(back), p2.PathGain(there));
}

TEST(Nbv, ExplorationObservesMostOfTheRoomAndTerminates) {
  Scene s;
  NbvOptions o;
  o.fan = Fan();
  o.max_nodes = 2000;
  o.iterations = 30;
  o.min_gain = 30;
  TestPlanner tp(o, s.map);
  ASSERT_TRUE(tp.ok);
  NbvPlanner& planner = tp.planner;
  PlanPose current{{0, 0, 1.5}, 0};
  double observed = s.RoomObserved();
  EXPECT_EQ(observed, 0.0);
  bool complete = false;
  int steps = 0, idle_steps = 0;
  for (; steps < 300 && !complete; ++steps) {
    const NbvStep step = planner.Plan(current, s.cc);
    complete = step.complete;
    if (complete) break;
    ASSERT_EQ(s.cc.CheckEdge(current, step.next), Blocked::kNo) << "step " << steps;
    // The vehicle's box stays in the water (the room is 6 × 6 m, 3 m deep).
    EXPECT_TRUE((step.next.position.head<2>().cwiseAbs().array() < 3.0 - 0.3).all() &&
                step.next.position.z() > 0.25 && step.next.position.z() < 2.75)
        << "step " << steps << " to " << step.next.position.transpose();
    // Fly the edge, scanning at the planner's scan spacing.
    std::vector<PlanPose> poses;
    const double length = (step.next.position - current.position).norm();
    const int scans = std::max(1, static_cast<int>(std::ceil(length / 0.05)));
    for (int k = 1; k <= scans; ++k)
      poses.push_back(Interpolate(current, step.next, static_cast<double>(k) / scans));
    s.Observe(poses, o.fan);
    current = step.next;
    // Every executed step had a gain of at least min_gain unknown voxels. The gain counts
    // voxels the fan sweeps, not those it can see past the walls, so a step may add nothing to
    // the room (the old check here, observed >= before, could not fail: known stays known).
    const double now = s.RoomObserved();
    if (!(now > observed)) ++idle_steps;
    observed = now;
  }
  std::printf(
      "NBV: %d steps (%d observed nothing new), room observed %.3f, tree %zu nodes, "
      "%llu blocked samples\n",
      steps, idle_steps, observed, planner.Nodes().size(),
      static_cast<unsigned long long>(planner.Stats().blocked_edges));
  // 58 of 121 steps observed nothing new in the room when this check was written.
  EXPECT_LT(idle_steps, steps * 6 / 10);
  EXPECT_TRUE(complete) << "exploration did not terminate in 300 steps";
  // The fan is 29° tall and looks forward, 10° down; unknown space is an obstacle outside the
  // initial free space (a 3 × 3 m column around the start, the water depth less the vehicle's
  // half height: Table III's 3 × 3 × 4 m, cut to this 3 m room), so what stays unknown is what
  // the fan cannot reach from known free space (corners, the top and floor far from the start).
  EXPECT_GT(observed, 0.6);
}

TEST(Nbv, KeptEdgesThatTheMapNowBlocksAreNotExecuted) {
  Scene s;
  const std::unique_ptr<TestPlanner> tp = LookedAround(s);
  ASSERT_TRUE(tp->ok);
  NbvPlanner& planner = tp->planner;
  const PlanPose current{{0, 0, 1.5}, 0};
  const NbvStep first = planner.Plan(current, s.cc);
  ASSERT_FALSE(first.complete);
  // An obstacle appears near the far end of the edge the planner chose.
  ASSERT_GT((first.next.position - current.position).norm(), 0.7);
  const Eigen::Vector3d mid = current.position + 0.95 * (first.next.position - current.position);
  Occupy(s, {mid}, Eigen::Vector3d(0.15, 0.15, 0));
  ASSERT_NE(s.cc.CheckEdge(current, first.next), Blocked::kNo);
  ASSERT_EQ(s.cc.CheckPose(current), Blocked::kNo);
  const NbvStep second = planner.Plan(current, s.cc);
  ASSERT_FALSE(second.start_blocked);
  if (!second.complete) {
    EXPECT_EQ(s.cc.CheckEdge(current, second.next), Blocked::kNo);
  }
  EXPECT_GT(planner.Stats().dead_edges, 0U);
}

// Every kept branch becomes blocked (an obstacle on each, away from the vehicle): new nodes
// that hang off the kept subtrees die with them. The planner must not call that
// "exploration complete" while free edges leave the vehicle: it regrows from the vehicle alone.
TEST(Nbv, ATreeWhoseEveryBranchDiedIsRegrownFromTheVehicle) {
  Scene s;
  const std::unique_ptr<TestPlanner> tp = LookedAround(s);
  ASSERT_TRUE(tp->ok);
  NbvPlanner& planner = tp->planner;
  const PlanPose current{{0, 0, 1.5}, 0};
  // A dense tree: the vehicle stays at the root, so each call keeps the tree and adds to it, and
  // a new node's nearest is then almost never the root itself.
  for (int call = 0; call < 10; ++call) ASSERT_FALSE(planner.Plan(current, s.cc).complete);
  // Block every branch where it first reaches 0.7 m from the vehicle: a 0.3 m cube of occupied
  // voxels on each node at 0.7 m or more whose parent is nearer (the vehicle's box stays free).
  const std::span<const TreeNode> nodes = planner.Nodes();
  const auto from_root = [&](const TreeNode& n) {
    return (n.pose.position - current.position).norm();
  };
  std::vector<Eigen::Vector3d> frontier;
  for (const TreeNode& n : nodes) {
    if (n.parent >= 0 && from_root(n) >= 0.7 &&
        from_root(nodes[static_cast<std::size_t>(n.parent)]) < 0.7)
      frontier.push_back(n.pose.position);
  }
  ASSERT_FALSE(frontier.empty());
  Occupy(s, frontier, Eigen::Vector3d(0.15, 0.15, 0.15));
  ASSERT_EQ(s.cc.CheckPose(current), Blocked::kNo);
  const NbvStep second = planner.Plan(current, s.cc);
  ASSERT_FALSE(second.start_blocked);
  ASSERT_FALSE(second.complete) << "free edges leave the vehicle; regrown "
                                << planner.Stats().regrown;
  EXPECT_EQ(s.cc.CheckEdge(current, second.next), Blocked::kNo);
  EXPECT_GT(planner.Stats().regrown, 0U);
}

TEST(Collision, TheVehiclesOwnBoxIsFreeAtAnyHeading) {
  for (double yaw : {0.0, 0.3, 0.785, 2.0}) {
    Scene s;
    mapping::OwnedSubmapMap body(0.15, {1, 0});
    const geometry::Pose3 at{geometry::FromEulerZYX(0, 0, yaw), Eigen::Vector3d(2.2, -1.9, 0.97)};
    body.InsertVehicle(at, Eigen::Vector3d(0.9, 0.6, 0.5));
    s.map.Fuse(0, body, geometry::Pose3::Identity());
    s.cc.Update(s.map);
    EXPECT_EQ(s.cc.CheckPose({at.t, yaw}), Blocked::kNo) << yaw;
    EXPECT_NE(s.cc.CheckPose({at.t + Eigen::Vector3d(0, 0, 0.3), yaw}), Blocked::kNo) << yaw;
  }
}

TEST(Revisit, PathFromTheCachedTreeReachesTheCandidateCollisionFree) {
  Scene s;
  s.LookAround({0, 0, 1.5});
  s.LookAround({1.5, 1.0, 1.5});
  s.LookAround({-1.5, -1.0, 1.5});
  NbvOptions o;
  o.fan = Fan();
  o.iterations = 200;
  TestPlanner tp(o, s.map);
  ASSERT_TRUE(tp.ok);
  NbvPlanner& planner = tp.planner;
  const PlanPose current{{0, 0, 1.5}, 0};
  (void)planner.Plan(current, s.cc);
  ASSERT_GT(planner.Nodes().size(), 20U);
  // A candidate near the tree node farthest (by path) from the root.
  std::size_t far = 0;
  for (std::size_t i = 0; i < planner.Nodes().size(); ++i) {
    if (planner.Nodes()[i].cost > planner.Nodes()[far].cost) far = i;
  }
  PlanPose candidate = planner.Nodes()[far].pose;
  candidate.position += Eigen::Vector3d(0.1, -0.1, 0.05);
  candidate.yaw_rad += 0.3;
  ASSERT_EQ(s.cc.CheckPose(candidate), Blocked::kNo);
  std::vector<std::byte> path_memory(128 * sizeof(PlanPose) + 64);
  alloc::Arena path_arena(path_memory);
  alloc::FixedVector<PlanPose> path;
  ASSERT_TRUE(path.Init(path_arena, 128).ok());
  int tree_edges = 0;
  const Status st = planner.RevisitPath(candidate, s.cc, path, &tree_edges);
  ASSERT_TRUE(st.ok()) << st.c_str();
  EXPECT_GE(tree_edges, 2);
  EXPECT_TRUE((path[0].position - current.position).norm() < 1e-9);
  EXPECT_TRUE((path[path.size() - 1].position - candidate.position).norm() < 1e-9);
  for (std::size_t e = 0; e + 1 < path.size(); ++e) {
    EXPECT_EQ(s.cc.CheckEdge(path[e], path[e + 1]), Blocked::kNo) << e;
  }
  // Every waypoint but the candidate is a tree node.
  for (std::size_t k = 0; k + 1 < path.size(); ++k) {
    bool in_tree = false;
    for (const TreeNode& n : planner.Nodes())
      in_tree = in_tree || (n.pose.position - path[k].position).norm() < 1e-12;
    EXPECT_TRUE(in_tree) << k;
  }
  // GETSENSORINFOGAIN along the path counts each voxel once: at least the last edge's gain, at
  // most the sum over its edges.
  const std::uint32_t whole = planner.PathGain(std::span<const PlanPose>(path.data(), path.size()));
  std::uint32_t sum = 0;
  for (std::size_t e = 0; e + 1 < path.size(); ++e) sum += planner.EdgeGain(path[e], path[e + 1]);
  EXPECT_GE(whole, planner.EdgeGain(path[path.size() - 2], path[path.size() - 1]));
  EXPECT_LE(whole, sum);
}

TEST(NbvDepth, LimitsFromTheConfigurationAndTheWorldsWaterColumn) {
  // The defaults: depths 0 … 1000 m, margin 0.4 m, box 0.5 m tall, volume z −0.5 … 3.25 m.
  config::LoadResult r = config::LoadConfig({});
  ASSERT_TRUE(r.ok()) << r.Message();
  NbvOptions o = NbvOptionsFromConfig(*r.config);
  EXPECT_DOUBLE_EQ(o.min_z_m, 0.0 + 0.4 + 0.25);
  EXPECT_DOUBLE_EQ(o.max_z_m, 3.25 - 0.4 - 0.25);
  // The world's water column narrows them: the room's floor is at 3 m.
  const hal::sim::WaterColumnExtent water = hal::sim::WaterColumn(Room());
  EXPECT_EQ(water.surface_z_m, 0.0);
  EXPECT_NEAR(water.floor_z_m, 3.0, 1e-12);
  ASSERT_TRUE(ClampDepth(o, water.surface_z_m, water.floor_z_m, 0.4, 0.5).ok());
  EXPECT_DOUBLE_EQ(o.min_z_m, 0.65);
  EXPECT_DOUBLE_EQ(o.max_z_m, 3.0 - 0.65);
  // Configured depths within the water are kept.
  r = config::LoadConfig({"", {"planner.min_depth_m=1.0", "planner.max_depth_m=2.0"}});
  ASSERT_TRUE(r.ok()) << r.Message();
  o = NbvOptionsFromConfig(*r.config);
  EXPECT_DOUBLE_EQ(o.min_z_m, 1.65);
  EXPECT_DOUBLE_EQ(o.max_z_m, 1.35);  // empty: 1 m of allowed depth is less than the box + margins
  NbvOptions wide;
  wide.min_z_m = 1.0;
  wide.max_z_m = 2.5;
  ASSERT_TRUE(ClampDepth(wide, 0.0, 3.0, 0.4, 0.5).ok());
  EXPECT_DOUBLE_EQ(wide.min_z_m, 1.0);
  EXPECT_DOUBLE_EQ(wide.max_z_m, 2.35);
  // A water column too shallow for the vehicle: an error, the options untouched.
  NbvOptions shallow;
  const Status s = ClampDepth(shallow, 0.0, 1.0, 0.4, 0.5);
  EXPECT_FALSE(s.ok());
  EXPECT_NE(s.message().find("leave no depth to plan at"), std::string_view::npos) << s.c_str();
  EXPECT_TRUE(std::isinf(shallow.min_z_m) && std::isinf(shallow.max_z_m));
  // Limits outside the map volume, or empty ones, are refused by the planner.
  Scene scene;
  NbvOptions outside;
  outside.fan = Fan();
  outside.max_nodes = 10;
  outside.min_z_m = 3.5;  // the room's volume ends at 3.3 m
  EXPECT_FALSE(TestPlanner(outside, scene.map).ok);
  outside.min_z_m = o.min_z_m;
  outside.max_z_m = o.max_z_m;  // 1.65 > 1.35
  EXPECT_FALSE(TestPlanner(outside, scene.map).ok);
  outside.max_z_m = 2.0;
  EXPECT_TRUE(TestPlanner(outside, scene.map).ok);
}

TEST(NbvDepth, EveryNodeOfTheTreeStaysWithinTheDepthLimits) {
  NbvOptions o;
  o.fan = Fan();
  o.max_nodes = 2000;
  o.iterations = 60;
  o.min_z_m = 0.9;  // configured: deeper than the surface side of the water column needs
  const hal::sim::WaterColumnExtent water = hal::sim::WaterColumn(Room());
  ASSERT_TRUE(ClampDepth(o, water.surface_z_m, water.floor_z_m, 0.4, 0.5).ok());
  ASSERT_DOUBLE_EQ(o.min_z_m, 0.9);
  ASSERT_DOUBLE_EQ(o.max_z_m, 2.35);
  Scene s;
  TestPlanner tp(o, s.map);
  ASSERT_TRUE(tp.ok);
  NbvPlanner& planner = tp.planner;
  // The vehicle starts above the shallowest allowed depth (inside the initial free space): the
  // first edge takes it into the limits, and the start is never gone back to.
  const PlanPose start{{0, 0, 0.55}, 0};
  PlanPose current = start;
  double lowest = INFINITY, highest = -INFINITY;
  int steps = 0;
  bool start_killed = false;
  for (; steps < 15; ++steps) {
    const NbvStep step = planner.Plan(current, s.cc);
    ASSERT_FALSE(step.start_blocked) << steps;
    std::size_t outside = 0;
    for (std::size_t i = 0; i < planner.Nodes().size(); ++i) {
      if (static_cast<std::int32_t>(i) == planner.Root()) continue;
      const TreeNode& n = planner.Nodes()[i];
      const double z = n.pose.position.z();
      if (z >= o.min_z_m && z <= o.max_z_m) {
        lowest = std::min(lowest, z);
        highest = std::max(highest, z);
        continue;
      }
      // Only the start, once the vehicle has left it, and dead.
      ++outside;
      EXPECT_TRUE(n.dead) << steps << " node " << i << " z " << z;
      EXPECT_LT((n.pose.position - start.position).norm(), 1e-12) << steps << " node " << i;
    }
    EXPECT_LE(outside, 1U) << steps;
    start_killed = start_killed || outside == 1;
    if (step.complete) break;
    EXPECT_GE(step.next.position.z(), o.min_z_m) << steps;
    EXPECT_LE(step.next.position.z(), o.max_z_m) << steps;
    ASSERT_EQ(s.cc.CheckEdge(current, step.next), Blocked::kNo) << steps;
    std::vector<PlanPose> poses;
    const double length = (step.next.position - current.position).norm();
    const int scans = std::max(1, static_cast<int>(std::ceil(length / 0.05)));
    for (int k = 1; k <= scans; ++k)
      poses.push_back(Interpolate(current, step.next, static_cast<double>(k) / scans));
    s.Observe(poses, o.fan);
    current = step.next;
  }
  std::printf("depth limits [%.2f, %.2f] m: %d steps, tree %zu nodes at z %.2f ... %.2f m\n",
              o.min_z_m, o.max_z_m, steps, planner.Nodes().size(), lowest, highest);
  EXPECT_GT(steps, 3);
  EXPECT_TRUE(start_killed);  // the start was kept in the tree after the first step, and dead
  // The tree uses the water column: its nodes spread over most of the allowed depths.
  EXPECT_GT(highest - lowest, 0.6 * (o.max_z_m - o.min_z_m)) << lowest << " " << highest;
}

}  // namespace
}  // namespace glossy::planning

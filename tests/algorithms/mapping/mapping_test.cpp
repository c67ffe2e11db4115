// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <vector>

#include "../../hal/sim_support.hpp"
#include "mapping/global_map.hpp"
#include "mapping/submap_map.hpp"
#include "sim/surveys.hpp"
#include "submap/submap_builder.hpp"

namespace glossy::mapping {
namespace {

hal::SonarScan OneBeamScan(float range) {
  hal::SonarScan s;
  s.fan.beam_count = 1;
  s.fan.fov_rad = 0.5;
  s.fan.beam_width_rad = 0.017;
  s.fan.min_range_m = 0.3;
  s.fan.max_range_m = 6.0;
  s.range_m[0] = range;
  return s;
}

TEST(SubmapMap, RayInsertionMarksTheHitOccupiedAndTheRayFree) {
  SubmapMap m(0.15);
  geometry::Pose3 sonar;  // at the origin, beam along +x
  sonar.t = Eigen::Vector3d(0.07, 0.07, 0.07);
  m.InsertScan(OneBeamScan(3.0F), sonar);
  EXPECT_EQ(m.State({0.07 + 3.0, 0.07, 0.07}), Occupancy::kOccupied);
  for (double x = 0.1; x < 2.8; x += 0.15) EXPECT_EQ(m.State({x, 0.07, 0.07}), Occupancy::kFree) << x;
  EXPECT_EQ(m.State({3.5, 0.07, 0.07}), Occupancy::kUnknown);   // behind the hit
  EXPECT_EQ(m.State({1.0, 0.5, 0.07}), Occupancy::kUnknown);    // off the ray

  SubmapMap clear(0.15);
  clear.InsertScan(OneBeamScan(hal::SonarScan::kNoReturn), sonar);
  int occupied = 0;
  for (auto it = clear.Tree().begin_leafs(); it != clear.Tree().end_leafs(); ++it) {
    occupied += clear.Tree().isNodeOccupied(*it) ? 1 : 0;
  }
  EXPECT_EQ(occupied, 0) << "a max-range beam only clears";
  for (double x = 0.1; x < 5.9; x += 0.15) EXPECT_EQ(clear.State({x, 0.07, 0.07}), Occupancy::kFree) << x;
  EXPECT_EQ(clear.State({6.4, 0.07, 0.07}), Occupancy::kUnknown);
}

// Three submaps of the tank from the simulator (true poses), with the scans kept to rebuild a
// single world map for comparison.
struct Recorded {
  std::vector<std::unique_ptr<SubmapMap>> maps;
  std::vector<geometry::Pose3> bases;
  std::vector<std::vector<std::pair<hal::SonarScan, geometry::Pose3>>> scans;  // sonar in base
};

constexpr std::size_t kSubmaps = 10;

const Recorded& TankSubmaps() {
  static const Recorded rec = [] {
    Recorded r;
    const config::Config c = glossy::testing::DefaultConfig();
    sim::SimHal simhal(glossy::testing::TankWorld(), sim::SimOptionsFromConfig(c));
    hal::LatestTruth truth;
    simhal.SetTruthSink(&truth);
    hal::Trajectory t;
    (void)sim::MakeSurvey("lawnmower", glossy::testing::TankWorld(), 0.3, t);
    (void)static_cast<hal::CommandSink&>(simhal).Send(t);
    hal::SensorSample s;
    geometry::Pose3 base;
    while (r.maps.size() < kSubmaps || r.scans.back().size() < 100) {
      (void)simhal.Next(s, 0);
      const auto* scan = std::get_if<hal::SonarScan>(&s);
      if (scan == nullptr) continue;
      const geometry::Pose3 vehicle = submap::ToPose3(truth.Scan().vehicle);
      if (r.scans.empty() || r.scans.back().size() == 100) {
        r.maps.push_back(std::make_unique<SubmapMap>(0.15));
        r.bases.push_back(vehicle);
        r.scans.emplace_back();
        base = vehicle;
      }
      const geometry::Pose3 sonar = base.Inverse() * vehicle * submap::MountPose(scan->fan);
      r.maps.back()->InsertScan(*scan, sonar);
      r.scans.back().emplace_back(*scan, sonar);
    }
    return r;
  }();
  return rec;
}

GlobalMapOptions TankOptions() {
  const config::Config c = glossy::testing::DefaultConfig();
  GlobalMapOptions o;
  o.volume_min_m = Eigen::Vector3d(c.map.volume_min_m[0], c.map.volume_min_m[1], c.map.volume_min_m[2]);
  o.volume_max_m = Eigen::Vector3d(c.map.volume_max_m[0], c.map.volume_max_m[1], c.map.volume_max_m[2]);
  o.resolution_m = c.map.voxel_resolution_m;
  o.initial_free_size_m = Eigen::Vector3d(c.map.initial_free_space_m[0], c.map.initial_free_space_m[1],
                                          c.map.initial_free_space_m[2]);
  o.initial_free_center_m = glossy::testing::TankWorld().start_position;
  o.max_submaps = 16;
  return o;
}

struct Grid {
  std::vector<std::byte> memory;
  alloc::Arena arena;
  GlobalMap map;
  Grid() : memory(GlobalMap::RequiredBytes(TankOptions())), arena(memory) {
    EXPECT_TRUE(map.Init(arena, TankOptions()).ok());
  }
};

// Voxel-wise agreement of the fused map with one world map built from every scan at the same
// poses: over voxels known in either, the share with the same state.
double Agreement(const GlobalMap& fused, const std::vector<geometry::Pose3>& bases) {
  const Recorded& rec = TankSubmaps();
  SubmapMap world(0.15);  // base frame = world here
  for (std::size_t m = 0; m < rec.scans.size(); ++m) {
    for (const auto& [scan, sonar] : rec.scans[m]) world.InsertScan(scan, bases[m] * sonar);
  }
  std::size_t same = 0, total = 0, either = 0;
  for (std::size_t i = 0; i < fused.Size(); ++i) {
    const Occupancy a = fused.Observed(i), b = world.State(fused.Center(i));
    if (a == Occupancy::kUnknown && b == Occupancy::kUnknown) continue;
    ++either;
    if (a == Occupancy::kUnknown || b == Occupancy::kUnknown) continue;
    ++total;
    same += a == b ? 1 : 0;
  }
  std::printf("known in either %zu, in both %zu, same state %zu\n", either, total, same);
  return total == 0 ? 0.0 : static_cast<double>(same) / static_cast<double>(total);
}

std::vector<geometry::Pose3> Moved(const std::vector<geometry::Pose3>& bases) {
  std::vector<geometry::Pose3> out;
  for (std::size_t m = 0; m < bases.size(); ++m) {
    geometry::Pose3 delta{geometry::FromEulerZYX(0, 0, 0.03 * static_cast<double>(m + 1)),
                          geometry::Vec3(0.21 * static_cast<double>(m), -0.13, 0.05)};
    out.push_back(delta * bases[m]);
  }
  return out;
}

// Base poses on the grid: translation a whole number of voxels, yaw a multiple of 90°.
std::vector<geometry::Pose3> GridAligned(const std::vector<geometry::Pose3>& bases) {
  std::vector<geometry::Pose3> out;
  for (std::size_t m = 0; m < bases.size(); ++m) {
    geometry::Pose3 p;
    p.R = geometry::FromEulerZYX(0, 0, 1.5707963267948966 * static_cast<double>(m % 4));
    p.t = ((bases[m].t / 0.15).array().round() * 0.15).matrix() + Eigen::Vector3d(0.45, -0.3, 0.15);
    out.push_back(p);
  }
  return out;
}

TEST(GlobalMap, FusionAgreesWithAWorldMapOfAllScans) {
  const Recorded& rec = TankSubmaps();
  // On the grid (whole voxels, multiples of 90°) fusing the submap maps is building the map
  // from every scan: only voxel-boundary rounding of the ray keys differs.
  {
    Grid g;
    const auto poses = GridAligned(rec.bases);
    for (std::uint32_t m = 0; m < rec.maps.size(); ++m) g.map.Fuse(m, *rec.maps[m], poses[m]);
    const double a = Agreement(g.map, poses);
    std::printf("agreement at grid-aligned poses: %.5f\n", a);
    EXPECT_GE(a, 0.999);
    EXPECT_GT(g.map.Counts().occupied, 1000U);
    EXPECT_GT(g.map.Counts().free, 10000U);
    EXPECT_EQ(g.map.Counts().known, g.map.Counts().occupied + g.map.Counts().free);
  }
  // Off the grid (the true poses, and poses moved by a loop-closure-like correction) the submap
  // grids are shifted and rotated against the world grid, and surface voxels quantise
  // differently: 97–98 % of the voxels known in both agree (docs/maps.md).
  Grid g;
  for (std::uint32_t m = 0; m < rec.maps.size(); ++m) g.map.Fuse(m, *rec.maps[m], rec.bases[m]);
  const double a = Agreement(g.map, rec.bases);
  std::printf("agreement at true poses: %.4f\n", a);
  EXPECT_GE(a, 0.96);
  const std::vector<geometry::Pose3> moved = Moved(rec.bases);
  for (std::uint32_t m = 0; m < rec.maps.size(); ++m) g.map.Fuse(m, *rec.maps[m], moved[m]);
  const double b = Agreement(g.map, moved);
  std::printf("agreement at moved poses: %.4f\n", b);
  EXPECT_GE(b, 0.95);
}

TEST(GlobalMap, RefusionEqualsFusionFromScratchAndSkipsWhatDidNotMove) {
  const Recorded& rec = TankSubmaps();
  Grid incremental, scratch;
  for (std::uint32_t m = 0; m < rec.maps.size(); ++m) incremental.map.Fuse(m, *rec.maps[m], rec.bases[m]);
  std::vector<geometry::Pose3> used = Moved(rec.bases);
  used[1] = rec.bases[1];  // submap 1 did not move
  int refused = 0;
  for (std::uint32_t m = 0; m < rec.maps.size(); ++m) {
    refused += incremental.map.Fuse(m, *rec.maps[m], used[m], 0.01, 0.005) ? 1 : 0;
  }
  EXPECT_EQ(refused, static_cast<int>(kSubmaps) - 1);  // all but submap 1
  // A move within the tolerance is not re-fused.
  geometry::Pose3 nudged = used[2];
  nudged.t += Eigen::Vector3d(0.001, 0, 0);
  EXPECT_FALSE(incremental.map.Fuse(2, *rec.maps[2], nudged, 0.01, 0.005));
  for (std::uint32_t m = 0; m < rec.maps.size(); ++m) scratch.map.Fuse(m, *rec.maps[m], used[m]);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < scratch.map.Size(); ++i) {
    differ += incremental.map.Observed(i) != scratch.map.Observed(i) ? 1 : 0;
  }
  EXPECT_EQ(differ, 0U);
  EXPECT_EQ(incremental.map.Counts().known, scratch.map.Counts().known);
  EXPECT_EQ(incremental.map.Counts().occupied, scratch.map.Counts().occupied);
  EXPECT_EQ(incremental.map.Stats().refusions, kSubmaps - 1);
  // Removing every submap leaves nothing known.
  for (std::uint32_t m = 0; m < rec.maps.size(); ++m) incremental.map.Remove(m, *rec.maps[m]);
  EXPECT_EQ(incremental.map.Counts().known, 0U);
}

TEST(GlobalMap, VoxelsOutsideTheVolumeAreRejectedAndCounted) {
  const Recorded& rec = TankSubmaps();
  Grid inside, outside;
  inside.map.Fuse(0, *rec.maps[0], rec.bases[0]);
  geometry::Pose3 far = rec.bases[0];
  far.t += Eigen::Vector3d(4.0, 0, 0);  // much of the submap now lies beyond x = 5 m
  outside.map.Fuse(0, *rec.maps[0], far);
  EXPECT_GT(outside.map.Stats().out_of_volume, inside.map.Stats().out_of_volume + 100);
  EXPECT_LT(outside.map.Counts().known, inside.map.Counts().known);
}

TEST(GlobalMap, QueriesExportAndInitialFreeSpace) {
  const Recorded& rec = TankSubmaps();
  Grid g;
  EXPECT_EQ(g.map.State(glossy::testing::TankWorld().start_position), Occupancy::kFree);
  EXPECT_EQ(g.map.State({4.0, 4.0, 1.0}), Occupancy::kUnknown);
  EXPECT_EQ(g.map.State({40.0, 0, 0}), Occupancy::kUnknown);
  for (std::uint32_t m = 0; m < rec.maps.size(); ++m) g.map.Fuse(m, *rec.maps[m], rec.bases[m]);
  // A ray from a scan origin towards an occupied voxel stops there or at an earlier occupied
  // voxel, never passes it.
  std::size_t target = 0;
  while (g.map.Observed(target) != Occupancy::kOccupied) ++target;
  const Eigen::Vector3d from = rec.bases[0].Transform(rec.scans[0][0].second.t);
  const Eigen::Vector3d to = g.map.Center(target);
  Eigen::Vector3d hit;
  ASSERT_TRUE(g.map.CastRay(from, (to - from).normalized(), (to - from).norm() + 0.2, &hit));
  EXPECT_EQ(g.map.State(hit), Occupancy::kOccupied);
  EXPECT_LE((hit - from).norm(), (to - from).norm() + 0.15);
  EXPECT_FALSE(g.map.CastRay(from, (to - from).normalized(), 0.01, &hit) &&
               g.map.State(from) != Occupancy::kOccupied);
  const auto dir = std::filesystem::temp_directory_path();
  ASSERT_TRUE(g.map.WriteBt((dir / "glossy_map_test.bt").string()).ok());
  octomap::OcTree back(0.1);
  ASSERT_TRUE(back.readBinary((dir / "glossy_map_test.bt").string()));
  EXPECT_DOUBLE_EQ(back.getResolution(), 0.15);
  std::size_t occupied = 0;
  for (auto it = back.begin_leafs(); it != back.end_leafs(); ++it) {
    if (back.isNodeOccupied(*it)) occupied += static_cast<std::size_t>(std::pow(8, back.getTreeDepth() - it.getDepth()));
  }
  EXPECT_EQ(occupied, g.map.Counts().occupied);
  ASSERT_TRUE(g.map.WriteOccupiedPly((dir / "glossy_map_test.ply").string()).ok());
  EXPECT_GT(g.map.OctreeNodes(), 0U);
}

}  // namespace
}  // namespace glossy::mapping

// SPDX-License-Identifier: MIT
#include <gtest/gtest.h>
#include <malloc.h>

// glibc's own malloc is in use (mallinfo2 from 2.33 on), not a sanitizer's.
#if defined(__GLIBC__) && __GLIBC_PREREQ(2, 33) && !defined(__SANITIZE_ADDRESS__) && \
    !defined(__SANITIZE_THREAD__)
#define GLOSSY_GLIBC_MALLOC 1
#else
#define GLOSSY_GLIBC_MALLOC 0
#endif
#if defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#undef GLOSSY_GLIBC_MALLOC
#define GLOSSY_GLIBC_MALLOC 0
#endif
#endif

#include <cstdio>
#include <filesystem>
#include <memory>
#include <vector>

#include "alloc/allocation_counter.hpp"
#include "hal/sim/surveys.hpp"
#include "hal/sonar_geometry.hpp"
#include "mapping/global_map.hpp"
#include "mapping/internal/octomap_mirror.hpp"
#include "mapping/submap_map.hpp"
#include "sim_support.hpp"
#include "temp_path.hpp"

namespace glossy::mapping {
namespace {

using glossy::testing::TempPath;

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

SubmapMapCapacity ForScans(std::size_t scans) { return {2 * scans, scans * hal::kMaxBeams}; }

// Onboard, max_submaps maps live for the mission: none may hold heap beyond its arena share
// (OctoMap's tree and key rays, 1.2 MB a map, are made only when Tree() is asked for).
TEST(SubmapMap, HoldsNoHeapUntilItsOctomapIsAskedFor) {
  std::vector<std::byte> memory(SubmapMap::RequiredBytes(ForScans(2)));
  alloc::Arena arena(memory);
  alloc::ScopedAllocationCounter counter;
  {
    SubmapMap m(0.15);
    ASSERT_TRUE(m.Init(arena, ForScans(2)).ok());
    EXPECT_TRUE(m.InsertScan(OneBeamScan(3.0F), geometry::Pose3::Identity()));
    EXPECT_TRUE(m.InsertVehicle(geometry::Pose3::Identity(), Eigen::Vector3d(0.9, 0.6, 0.5)));
    m.Clear();
    EXPECT_EQ(counter.allocations(), 0U);
    EXPECT_TRUE(m.InsertScan(OneBeamScan(3.0F), geometry::Pose3::Identity()));
    EXPECT_EQ(m.State({3.07, 0.07, 0.07}), Occupancy::kOccupied);
    EXPECT_GT(counter.allocations(), 0U) << "the OctoMap is made on demand";
  }
}

TEST(SubmapMap, RayInsertionMarksTheHitOccupiedAndTheRayFree) {
  OwnedSubmapMap m(0.15, ForScans(1));
  geometry::Pose3 sonar;  // at the origin, beam along +x
  sonar.t = Eigen::Vector3d(0.07, 0.07, 0.07);
  m.InsertScan(OneBeamScan(3.0F), sonar);
  EXPECT_EQ(m.State({0.07 + 3.0, 0.07, 0.07}), Occupancy::kOccupied);
  for (double x = 0.1; x < 2.8; x += 0.15)
    EXPECT_EQ(m.State({x, 0.07, 0.07}), Occupancy::kFree) << x;
  EXPECT_EQ(m.State({3.5, 0.07, 0.07}), Occupancy::kUnknown);  // behind the hit
  EXPECT_EQ(m.State({1.0, 0.5, 0.07}), Occupancy::kUnknown);   // off the ray

  OwnedSubmapMap clear(0.15, ForScans(1));
  clear.InsertScan(OneBeamScan(hal::SonarScan::kNoReturn), sonar);
  int occupied = 0;
  for (auto it = clear.Tree().begin_leafs(); it != clear.Tree().end_leafs(); ++it) {
    occupied += clear.Tree().isNodeOccupied(*it) ? 1 : 0;
  }
  EXPECT_EQ(occupied, 0) << "a max-range beam only clears";
  for (double x = 0.1; x < 5.9; x += 0.15)
    EXPECT_EQ(clear.State({x, 0.07, 0.07}), Occupancy::kFree) << x;
  EXPECT_EQ(clear.State({6.4, 0.07, 0.07}), Occupancy::kUnknown);
}

// kSubmaps submaps of the tank from the simulator (true poses), with the scans kept to rebuild a
// single world map for comparison.
struct Recorded {
  std::vector<std::unique_ptr<OwnedSubmapMap>> maps;
  std::vector<geometry::Pose3> bases;
  std::vector<std::vector<std::pair<hal::SonarScan, geometry::Pose3>>> scans;  // sonar in base
};

constexpr std::size_t kSubmaps = 10;

const Recorded& TankSubmaps() {
  static const Recorded rec = [] {
    Recorded r;
    const config::Config c = glossy::testing::DefaultConfig();
    hal::sim::SimHal simhal(glossy::testing::TankWorld(), hal::sim::SimOptionsFromConfig(c));
    hal::LatestTruth truth;
    simhal.SetTruthSink(&truth);
    hal::Trajectory t;
    (void)hal::sim::MakeSurvey("lawnmower", glossy::testing::TankWorld(), 0.3, t);
    (void)static_cast<hal::CommandSink&>(simhal).Send(t);
    hal::SensorSample s;
    geometry::Pose3 base;
    while (r.maps.size() < kSubmaps || r.scans.back().size() < 100) {
      (void)simhal.Next(s, 0);
      const auto* scan = std::get_if<hal::SonarScan>(&s);
      if (scan == nullptr) continue;
      const geometry::Pose3 vehicle = hal::ToPose3(truth.Scan().vehicle);
      if (r.scans.empty() || r.scans.back().size() == 100) {
        r.maps.push_back(std::make_unique<OwnedSubmapMap>(0.15, ForScans(100)));
        r.bases.push_back(vehicle);
        r.scans.emplace_back();
        base = vehicle;
      }
      const geometry::Pose3 sonar = base.Inverse() * vehicle * hal::MountPose(scan->fan);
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
  o.volume_min_m =
      Eigen::Vector3d(c.map.volume_min_m[0], c.map.volume_min_m[1], c.map.volume_min_m[2]);
  o.volume_max_m =
      Eigen::Vector3d(c.map.volume_max_m[0], c.map.volume_max_m[1], c.map.volume_max_m[2]);
  o.resolution_m = c.map.voxel_resolution_m;
  o.initial_free_size_m = Eigen::Vector3d(
      c.map.initial_free_space_m[0], c.map.initial_free_space_m[1], c.map.initial_free_space_m[2]);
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

// Voxels whose summed log-odds or observation count differ between two grids (exact compare).
std::size_t Differing(const GlobalMap& a, const GlobalMap& b) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.Size(); ++i) {
    n += a.LogOdds(i) != b.LogOdds(i) || a.Observations(i) != b.Observations(i) ? 1 : 0;
  }
  return n;
}

// Voxels that hold anything (a log-odds or an observation).
std::size_t Holding(const GlobalMap& g) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < g.Size(); ++i)
    n += g.LogOdds(i) != 0.0 || g.Observations(i) != 0 ? 1 : 0;
  return n;
}

// Voxel-wise agreement of the fused map with one world map built by OctoMap from every scan at
// the same poses: over the voxels known in either, the share with the same state (a voxel known
// in one map only counts as a disagreement).
double Agreement(const GlobalMap& fused, const std::vector<geometry::Pose3>& bases) {
  const Recorded& rec = TankSubmaps();
  OwnedSubmapMap world(0.15, ForScans(kSubmaps * 100));  // base frame = world here
  for (std::size_t m = 0; m < rec.scans.size(); ++m) {
    for (const auto& [scan, sonar] : rec.scans[m]) (void)world.InsertScan(scan, bases[m] * sonar);
  }
  std::size_t same = 0, either = 0, both = 0;
  for (std::size_t i = 0; i < fused.Size(); ++i) {
    const Occupancy a = fused.Observed(i), b = world.State(fused.Center(i));
    if (a == Occupancy::kUnknown && b == Occupancy::kUnknown) continue;
    ++either;
    both += a != Occupancy::kUnknown && b != Occupancy::kUnknown ? 1 : 0;
    same += a == b ? 1 : 0;
  }
  std::printf("known in either %zu, in both %zu, same state %zu\n", either, both, same);
  return either == 0 ? 0.0 : static_cast<double>(same) / static_cast<double>(either);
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

// Base poses on the grid: translation a whole number of voxels, yaw a multiple of 90° (rays run
// in voxel boundary planes: the rounding of every coordinate matters).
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

// Base poses turned by a large yaw (0.7–2.5 rad) about the tank's centre axis.
std::vector<geometry::Pose3> Turned(const std::vector<geometry::Pose3>& bases) {
  std::vector<geometry::Pose3> out;
  for (std::size_t m = 0; m < bases.size(); ++m) {
    const geometry::Pose3 turn{geometry::FromEulerZYX(0, 0, 0.7 + 0.2 * static_cast<double>(m)),
                               geometry::Vec3(0.05, -0.08, 0.02)};
    out.push_back(turn * bases[m]);
  }
  return out;
}

TEST(GlobalMap, FusionAgreesWithAWorldMapOfAllScans) {
  const Recorded& rec = TankSubmaps();
  // The submaps' scans re-cast in the world grid at their poses give the map OctoMap builds from
  // all scans; OctoMap's clamping of the reference at ±13.8 log-odds is the only difference
  // found (a voxel hit in more than 16 scans and then crossed by many more stays occupied in the
  // unclamped sums, turns free in the reference).
  for (const auto& poses : {GridAligned(rec.bases), Turned(rec.bases)}) {
    Grid g;
    for (std::uint32_t m = 0; m < rec.maps.size(); ++m) g.map.Fuse(m, *rec.maps[m], poses[m]);
    const double a = Agreement(g.map, poses);
    std::printf("agreement at grid-aligned / turned poses: %.5f\n", a);
    EXPECT_GE(a, 0.99);
    EXPECT_GT(g.map.Counts().occupied, 1000U);
    EXPECT_GT(g.map.Counts().free, 10000U);
    EXPECT_EQ(g.map.Counts().known, g.map.Counts().occupied + g.map.Counts().free);
  }
  Grid g;
  for (std::uint32_t m = 0; m < rec.maps.size(); ++m) g.map.Fuse(m, *rec.maps[m], rec.bases[m]);
  const double a = Agreement(g.map, rec.bases);
  std::printf("agreement at true poses: %.5f\n", a);
  EXPECT_GE(a, 0.999);
  // Re-fused at poses moved by a loop-closure-like correction (0.03–0.3 rad, 0.1–2 m).
  const std::vector<geometry::Pose3> moved = Moved(rec.bases);
  for (std::uint32_t m = 0; m < rec.maps.size(); ++m) g.map.Fuse(m, *rec.maps[m], moved[m]);
  EXPECT_EQ(g.map.Stats().refusions, kSubmaps);
  const double b = Agreement(g.map, moved);
  std::printf("agreement at moved poses: %.5f\n", b);
  EXPECT_GE(b, 0.99);
}

TEST(GlobalMap, ScanRaysAreCastInTheWorldGridAtTheSubmapsPose) {
  // OctoMap's sensor model, exactly.
  const octomap::OcTree tree(0.15);
  EXPECT_EQ(kHitLogOdds, tree.getProbHitLog());
  EXPECT_EQ(kMissLogOdds, tree.getProbMissLog());
  OwnedSubmapMap m(0.15, ForScans(4));
  geometry::Pose3 sonar;  // beam along the base's +x
  ASSERT_TRUE(m.InsertScan(OneBeamScan(2.0F), sonar));
  ASSERT_TRUE(m.InsertScan(OneBeamScan(hal::SonarScan::kNoReturn), sonar));
  // The base turned by 90° about z and placed at (1.07, −2.93, 1.07): the beams run along +y.
  const geometry::Pose3 base{geometry::FromEulerZYX(0, 0, 1.5707963267948966),
                             Eigen::Vector3d(1.07, -2.93, 1.07)};
  Grid g;
  ASSERT_TRUE(g.map.Fuse(0, m, base));
  const auto at = [&](double y) {
    std::size_t i = 0;
    EXPECT_TRUE(g.map.Index({1.07, y, 1.07}, i));
    return g.map.Observed(i);
  };
  EXPECT_EQ(at(-0.93), Occupancy::kOccupied);  // hit once, crossed once by the max-range beam
  for (double y = -2.9; y < -1.0; y += 0.15) EXPECT_EQ(at(y), Occupancy::kFree) << y;
  for (double y = -0.75; y < 2.95; y += 0.15)
    EXPECT_EQ(at(y), Occupancy::kFree) << y;  // max range clears
  EXPECT_EQ(at(3.5), Occupancy::kUnknown);    // beyond max range
  std::size_t off = 0;
  ASSERT_TRUE(g.map.Index({1.5, -1.0, 1.07}, off));
  EXPECT_EQ(g.map.Observed(off), Occupancy::kUnknown);  // off the rays
  // The hit voxel holds +0.847 − 0.405: occupied. Two more scans crossing it make it free, as in
  // OctoMap (the submap's own tree says the same).
  EXPECT_EQ(m.State({2.07, 0.0, 0.0}), Occupancy::kOccupied);
  ASSERT_TRUE(m.InsertScan(OneBeamScan(hal::SonarScan::kNoReturn), sonar));
  ASSERT_TRUE(m.InsertScan(OneBeamScan(hal::SonarScan::kNoReturn), sonar));
  ASSERT_TRUE(g.map.Fuse(0, m, base));
  EXPECT_EQ(at(-0.93), Occupancy::kFree);
  EXPECT_EQ(m.State({2.07, 0.0, 0.0}), Occupancy::kFree);
}

TEST(GlobalMap, FusingScanByScanEqualsFusingTheWholeSubmap) {
  const Recorded& rec = TankSubmaps();
  Grid whole, growing;
  whole.map.Fuse(0, *rec.maps[0], rec.bases[0]);
  OwnedSubmapMap m(0.15, ForScans(100));
  {
    // The per-scan path (record, fuse into the grid) allocates nothing.
    alloc::ScopedAllocationCounter allocations;
    for (const auto& [scan, sonar] : rec.scans[0]) {
      ASSERT_TRUE(m.InsertScan(scan, sonar));
      EXPECT_TRUE(growing.map.Fuse(0, m, rec.bases[0], 0.05, 0.01));
    }
    EXPECT_TRUE(alloc::AllocationHookInstalled());
    EXPECT_EQ(allocations.allocations(), 0U);
  }
  EXPECT_FALSE(growing.map.Fuse(0, m, rec.bases[0], 0.05, 0.01));  // nothing new, not moved
  EXPECT_EQ(Differing(whole.map, growing.map), 0U);
  EXPECT_EQ(growing.map.Counts().known, whole.map.Counts().known);
  EXPECT_EQ(growing.map.Stats().refusions, 0U);
  // A full map refuses more, and says so.
  OwnedSubmapMap small(0.15, ForScans(1));
  ASSERT_TRUE(small.InsertScan(rec.scans[0][0].first, rec.scans[0][0].second));
  EXPECT_FALSE(small.InsertScan(rec.scans[0][1].first, rec.scans[0][1].second));
  EXPECT_EQ(small.Dropped(), 1U);
  EXPECT_EQ(small.Stats().capacity, 2U);
  EXPECT_EQ(small.Stats().used, 1U);
  EXPECT_EQ(small.Stats().overflows, 1U);
  EXPECT_EQ(small.Scans(), 1U);
}

TEST(GlobalMap, RefusionEqualsFusionFromScratchAndSkipsWhatDidNotMove) {
  const Recorded& rec = TankSubmaps();
  Grid incremental, scratch;
  for (std::uint32_t m = 0; m < rec.maps.size(); ++m)
    incremental.map.Fuse(m, *rec.maps[m], rec.bases[m]);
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
  EXPECT_GT(Holding(scratch.map), 10000U);
  EXPECT_EQ(Differing(incremental.map, scratch.map), 0U);  // the sums, bit for bit
  EXPECT_EQ(incremental.map.Counts().known, scratch.map.Counts().known);
  EXPECT_EQ(incremental.map.Counts().occupied, scratch.map.Counts().occupied);
  EXPECT_EQ(incremental.map.Stats().refusions, kSubmaps - 1);
  // Removing every submap leaves every sum at exactly zero.
  for (std::uint32_t m = 0; m < rec.maps.size(); ++m) incremental.map.Remove(m, *rec.maps[m]);
  EXPECT_EQ(incremental.map.Counts().known, 0U);
  EXPECT_EQ(Holding(incremental.map), 0U);
}

TEST(GlobalMap, BatchRefusionEqualsFusionFromScratchWhetherItRebuildsOrNot) {
  const Recorded& rec = TankSubmaps();
  const std::vector<geometry::Pose3> moved = Moved(rec.bases);
  // Submaps 0–8 fused; each batch moves the first `moving` of them and brings submap 9, new.
  for (const std::size_t moving :
       {std::size_t{2}, std::size_t{7}}) {  // 2 of 9: in place; 7: rebuilt
    Grid batch, scratch;
    for (std::uint32_t m = 0; m + 1 < kSubmaps; ++m) batch.map.Fuse(m, *rec.maps[m], rec.bases[m]);
    std::vector<SubmapAt> at;
    std::vector<geometry::Pose3> used = rec.bases;
    for (std::uint32_t m = 0; m < moving; ++m) {
      at.push_back({m, rec.maps[m].get(), moved[m]});
      used[m] = moved[m];
    }
    at.push_back({kSubmaps - 1, rec.maps[kSubmaps - 1].get(), rec.bases[kSubmaps - 1]});
    EXPECT_EQ(batch.map.FuseAll(at, 0.01, 0.005), moving + 1);
    EXPECT_EQ(batch.map.Stats().rebuilds, moving == 7 ? 1U : 0U);
    EXPECT_EQ(batch.map.Stats().refusions, moving);
    EXPECT_EQ(batch.map.Stats().submaps_fused, kSubmaps);
    for (std::uint32_t m = 0; m < kSubmaps; ++m) scratch.map.Fuse(m, *rec.maps[m], used[m]);
    EXPECT_EQ(Differing(batch.map, scratch.map), 0U) << moving << " moved";
    EXPECT_EQ(batch.map.Counts().known, scratch.map.Counts().known);
    EXPECT_EQ(batch.map.Counts().occupied, scratch.map.Counts().occupied);
    // And back: every submap taken out leaves every sum at zero.
    for (std::uint32_t m = 0; m < kSubmaps; ++m) batch.map.Remove(m, *rec.maps[m]);
    EXPECT_EQ(Holding(batch.map), 0U);
    EXPECT_EQ(batch.map.Counts().known, 0U);
  }
}

TEST(GlobalMap, RaysLeavingTheVolumeCountTheVoxelsTheyWouldHaveCrossed) {
  // One max-range beam (6 m) along +x from x = 2.07: the volume ends at x = 5 (voxel 33 is its
  // last), the ray's voxels run from 13 (2.07 / 0.15) to 53 (8.07 / 0.15), the last included.
  OwnedSubmapMap m(0.15, ForScans(1));
  geometry::Pose3 sonar;
  sonar.t = Eigen::Vector3d(2.07, 0.07, 1.07);
  ASSERT_TRUE(m.InsertScan(OneBeamScan(hal::SonarScan::kNoReturn), sonar));
  Grid g;
  ASSERT_TRUE(g.map.Fuse(0, m, geometry::Pose3::Identity()));
  EXPECT_EQ(g.map.Stats().out_of_volume, 53U - 34U + 1U);
  EXPECT_EQ(g.map.Counts().known, 34U - 13U);
  EXPECT_EQ(g.map.Counts().free, 34U - 13U);
  // A vehicle box partly out of the volume: 0.9 × 0.6 × 0.45 m at (4.98, 0.07, 1.1) spans
  // 4.53–5.43 m in x (voxels 30–36, the last three beyond), 5 voxels in y, 4 in z.
  OwnedSubmapMap box(0.15, {1, 0});
  ASSERT_TRUE(box.InsertVehicle({Eigen::Matrix3d::Identity(), Eigen::Vector3d(4.98, 0.07, 1.1)},
                                Eigen::Vector3d(0.9, 0.6, 0.45)));
  Grid h;
  ASSERT_TRUE(h.map.Fuse(0, box, geometry::Pose3::Identity()));
  EXPECT_EQ(h.map.Counts().known, 4U * 5U * 4U);
  EXPECT_EQ(h.map.Stats().out_of_volume, 3U * 5U * 4U);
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
  ASSERT_TRUE(g.map.WriteBt(TempPath("map_test.bt").string()).ok());
  octomap::OcTree back(0.1);
  ASSERT_TRUE(back.readBinary(TempPath("map_test.bt").string()));
  EXPECT_DOUBLE_EQ(back.getResolution(), 0.15);
  std::size_t occupied = 0;
  for (auto it = back.begin_leafs(); it != back.end_leafs(); ++it) {
    if (back.isNodeOccupied(*it))
      occupied += static_cast<std::size_t>(std::pow(8, back.getTreeDepth() - it.getDepth()));
  }
  EXPECT_EQ(occupied, g.map.Counts().occupied);
  ASSERT_TRUE(g.map.WriteOccupiedPly(TempPath("map_test.ply").string()).ok());
  EXPECT_GT(g.map.OctreeNodes(), 0U);
}

// The mirror's worst case (every voxel of the volume known and none pruned: a checkerboard) meets
// the bound the memory plan budgets for it: the node count exactly, the heap within it.
TEST(GlobalMap, OctreeMirrorOfAFullVolumeMeetsItsMemoryBound) {
  GlobalMapOptions o;
  o.volume_min_m = Eigen::Vector3d(-1.07, 0.4, -0.31);  // not on a coarser level's grid
  o.volume_max_m = Eigen::Vector3d(5.9, 5.2, 2.6);      // the nodes outweigh the fixed key ray
  o.max_submaps = 1;
  std::vector<std::byte> memory(GlobalMap::RequiredBytes(o));
  alloc::Arena arena(memory);
  GlobalMap map;
  ASSERT_TRUE(map.Init(arena, o).ok());
  OwnedSubmapMap checker(0.15, {map.Size(), 0});
  for (std::size_t i = 0; i < map.Size(); ++i) {
    const Eigen::Vector3d c = map.Center(i);
    const Eigen::Vector3i k = (c / 0.15).array().floor().cast<int>();
    ASSERT_TRUE(checker.InsertVoxel(c, ((k.x() + k.y() + k.z()) & 1) != 0));
  }
  map.Fuse(0, checker, geometry::Pose3::Identity());
  ASSERT_EQ(map.Counts().known, map.Size());

#if GLOSSY_GLIBC_MALLOC
  // What glibc holds (in use from its heaps plus mmapped blocks).
  auto glibc_held = [] {
    const struct mallinfo2 m = mallinfo2();
    return m.uordblks + m.hblkhd;
  };
  const std::size_t before = glibc_held();
#endif
  alloc::ScopedAllocationCounter counter;
  const auto tree = map.Octree();
  const std::size_t requested = counter.bytes();
#if GLOSSY_GLIBC_MALLOC
  const std::size_t after = glibc_held();
#endif
  EXPECT_EQ(tree->getNumLeafNodes(), map.Size());
  EXPECT_EQ(tree->size(), GlobalMap::OctreeBoundNodes(o));
  const std::size_t bound = GlobalMap::OctreeBoundBytes(o);
  EXPECT_EQ(map.OctreeBytes(), bound);
  EXPECT_EQ(map.OctreeHighWaterBytes(), bound);
  EXPECT_LE(tree->memoryUsage(), bound);
  EXPECT_LE(requested, bound);
  EXPECT_GT(requested, bound / 2) << "the bound is loose";
#if GLOSSY_GLIBC_MALLOC
  const std::size_t held = after - before;
  EXPECT_LE(held, bound);
  EXPECT_GT(held, bound * 9 / 10) << "the bound is loose";
  std::printf(
      "full-volume mirror: %zu voxels, %zu nodes, bound %zu B, glibc holds %zu B (%.1f %%)\n",
      map.Size(), tree->size(), bound, held,
      100.0 * static_cast<double>(held) / static_cast<double>(bound));
#endif
  // A partly known volume holds less, by the same measure.
  map.Remove(0, checker);
  OwnedSubmapMap half(0.15, {map.Size() / 2, 0});
  for (std::size_t i = 0; i < map.Size() / 2; ++i)
    ASSERT_TRUE(half.InsertVoxel(map.Center(i), (i & 1) != 0));
  map.Fuse(0, half, geometry::Pose3::Identity());
  // Measured, not recomputed: what the smaller mirror's build asked of malloc lies within what
  // the map reports for it (the report models glibc's chunks, so it is the larger).
  alloc::ScopedAllocationCounter small_counter;
  const auto smaller = map.Octree();
  const std::size_t small_requested = small_counter.bytes();
  EXPECT_LE(small_requested, map.OctreeBytes());
  EXPECT_GT(small_requested, map.OctreeBytes() / 2) << "the report is loose";
  EXPECT_LT(smaller->size(), tree->size());
  EXPECT_LT(map.OctreeBytes(), bound);
  EXPECT_EQ(map.OctreeHighWaterBytes(), bound);
}

TEST(GlobalMap, FixedHeapIsWhatConstructionAllocates) {
  EXPECT_EQ(octomap::KeyRay().sizeMax(), internal::kOctomapKeyRayKeys);
  alloc::ScopedAllocationCounter counter;
  {
    const GlobalMap map;
    EXPECT_LE(counter.bytes(), GlobalMap::FixedHeapBytes());
    EXPECT_GT(counter.bytes(), 2 * internal::kOctomapKeyRayKeys * sizeof(octomap::OcTreeKey));
  }
}

}  // namespace
}  // namespace glossy::mapping

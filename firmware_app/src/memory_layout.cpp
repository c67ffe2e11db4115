// SPDX-License-Identifier: MIT
#include "app/memory_layout.hpp"

#include <cstdint>
#include <string>

#include "alloc/checked_size.hpp"
#include "dds_hal/dds_hal.hpp"
#include "mapping/from_config.hpp"
#include "planning/from_config.hpp"
#include "hal/messages.hpp"
#include "slam/pose_graph.hpp"
#include "slam/solver.hpp"
#include "submap/submap_builder.hpp"

namespace glossy::app {
namespace {

// Per-item sizes of state whose owning component is not yet in the tree. Each is an upper
// bound for the record it names; the component, when it lands, replaces its line here with
// its own RequiredBytes(capacity).
constexpr std::size_t kPointBytes = 12;           // float x, y, z
constexpr std::size_t kScanPoseBytes = 56;        // stamp + 6 doubles
constexpr std::size_t kNormalBytes = 16;          // float nx, ny, nz, curvature
constexpr std::size_t kKdNodeBytes = 20;          // per point: index plus node share
constexpr std::size_t kShotBytes = 352 * 4;       // SHOT352 as float

// "count x N B": the basis column of the report.
std::string Per(const std::string& count, std::size_t item_bytes) {
  return count + " x " + std::to_string(item_bytes) + " B";
}

}  // namespace

std::size_t QueueBytes(std::uint64_t depth, std::size_t item_bytes) {
  // SpscQueue's slot: an 8-byte sequence number, then the item, padded to 8 bytes.
  const alloc::CheckedSize slot =
      (alloc::CheckedSize(sizeof(std::uint64_t)) + item_bytes).RoundUp(8);
  return (alloc::CheckedSize(depth) * slot + 64).value();
}

Status PlanMemory(const config::Config& c, alloc::MemoryPlan& plan) {
  // Every size is computed with alloc::CheckedSize (C below): a configuration whose sizes do not
  // fit in 64 bits gives lines of alloc::kSizeOverflow, which Reserve refuses as an overflow
  // naming them, instead of sizes wrapped modulo 2^64.
  using C = alloc::CheckedSize;
  const auto& cap = c.capacities;
  const auto& q = c.queues;
  // The HAL's own sample types (issue 3) size the sensor queues.
  constexpr std::size_t kDvlSampleBytes = sizeof(hal::DvlSample);
  constexpr std::size_t kAttitudeSampleBytes = sizeof(hal::AttitudeSample);
  constexpr std::size_t kDepthSampleBytes = sizeof(hal::DepthSample);
  constexpr std::size_t kTrajectoryBytes = sizeof(hal::Trajectory);
  constexpr std::size_t scan_bytes = sizeof(hal::SonarScan);
  const C points = C(cap.scans_per_submap) * cap.beams_per_scan;              // per submap
  const std::size_t word_bytes = (c.saliency.dictionary_size + 63) / 64 * 8;  // <= 4096 words
  auto slot_of = [](std::size_t item) { return QueueBytes(1, item) - 64; };
  const std::size_t feature_point_bytes = kNormalBytes + kKdNodeBytes;
  const std::size_t icp_point_bytes = 2 * kPointBytes + 4;  // point, normal-less match, weight
  const mapping::GlobalMapOptions map_options = mapping::MapOptionsFromConfig(c, Eigen::Vector3d::Zero());
  const planning::NbvOptions nbv_options = planning::NbvOptionsFromConfig(c);
  const slam::PoseGraphSolver::Capacities solver{cap.max_submaps, cap.max_factors,
                                                 cap.max_factor_blocks};
  // The planner's RequiredBytes is linear in the voxels (4 B each) plus its node capacity
  // (bounded by the schema): with fewer than 2^61 voxels it cannot wrap.
  const std::size_t cells = mapping::GlobalMap::CellCount(map_options);
  const C planner_bytes = cells > alloc::kSizeOverflow / 8
                              ? C::Overflow()
                              : C(planning::NbvPlanner::RequiredBytes(nbv_options, cells));
  // The builder's, the pose graph's and the solver's sizes are products of capacities the
  // schema bounds (scans_per_submap <= 10^4, beams <= 96, max_submaps <= 10^5, max_factors <=
  // 10^6, max_factor_blocks <= 10^7), far below 2^64.

  struct Line {
    const char* name;
    C bytes;
    std::string basis;
  };
  const Line lines[] = {
      {"queue.dvl", QueueBytes(q.dvl_depth, kDvlSampleBytes),
       Per("queues.dvl_depth", slot_of(kDvlSampleBytes))},
      {"queue.attitude", QueueBytes(q.attitude_depth, kAttitudeSampleBytes),
       Per("queues.attitude_depth", slot_of(kAttitudeSampleBytes))},
      {"queue.depth", QueueBytes(q.depth_depth, kDepthSampleBytes),
       Per("queues.depth_depth", slot_of(kDepthSampleBytes))},
      {"queue.sonar", QueueBytes(q.sonar_depth, scan_bytes),
       Per("queues.sonar_depth", slot_of(scan_bytes))},
      {"queue.commands", QueueBytes(q.command_depth, kTrajectoryBytes),
       Per("queues.command_depth", slot_of(kTrajectoryBytes))},
      {"queue.submaps", QueueBytes(q.submap_depth, sizeof(std::uint32_t)),
       Per("queues.submap_depth", slot_of(sizeof(std::uint32_t)))},
      {"submap.builder",
       submap::SubmapBuilder::RequiredBytes(cap.scans_per_submap, cap.beams_per_scan),
       "SubmapBuilder::RequiredBytes(scans_per_submap, beams_per_scan)"},
      {"submap.points", C(cap.max_submaps) * points * kPointBytes,
       Per("max_submaps x scans_per_submap x beams_per_scan", kPointBytes)},
      {"submap.scan_poses", C(cap.max_submaps) * cap.scans_per_submap * kScanPoseBytes,
       Per("max_submaps x scans_per_submap", kScanPoseBytes)},
      {"submap.words", C(cap.max_submaps) * word_bytes, Per("max_submaps", word_bytes)},
      {"features.scratch",
       points * feature_point_bytes + C(cap.max_keypoints_per_submap) * kShotBytes,
       Per("scans_per_submap x beams_per_scan", feature_point_bytes) + " + " +
           Per("max_keypoints_per_submap", kShotBytes)},
      {"saliency.index",
       C(c.saliency.dictionary_size) * cap.max_submaps * sizeof(std::uint32_t) +
           C(cap.max_submaps) * 16,
       Per("dictionary_size x max_submaps", sizeof(std::uint32_t)) + " + " +
           Per("max_submaps", 16)},
      {"registration.scratch", C(2) * points * icp_point_bytes,
       Per("2 x scans_per_submap x beams_per_scan", icp_point_bytes)},
      {"slam.graph", slam::PoseGraph::RequiredBytes(cap.max_submaps, cap.max_factors),
       "PoseGraph::RequiredBytes(max_submaps, max_factors)"},
      {"slam.solver", slam::PoseGraphSolver::RequiredBytes(solver),
       "PoseGraphSolver::RequiredBytes(max_submaps, max_factors, max_factor_blocks)"},
      {"map.submaps",
       C(cap.max_submaps) * mapping::SubmapMap::RequiredBytes(mapping::SubmapMapCapacityFromConfig(c)),
       "max_submaps x SubmapMap::RequiredBytes(2 x scans_per_submap observations, "
       "scans_per_submap x beams_per_scan ranges)"},
      {"map.global", mapping::GlobalMap::RequiredBytes(map_options),
       "GlobalMap::RequiredBytes(map volume / voxel_resolution_m, max_submaps)"},
      {"planner.rrt", planner_bytes, "NbvPlanner::RequiredBytes(rrt_max_nodes, map voxels)"},
  };
  for (const Line& line : lines) {
    GLOSSY_RETURN_IF_ERROR(plan.Add(line.name, line.bytes.value(), line.basis));
  }
  // The DDS link's per-stream buffers (DdsHal::Open takes them from this line), when the HAL is
  // DDS. Its depth is 32 bits, so the size cannot overflow.
  if (c.hal.backend == config::HalBackend::kDds) {
    GLOSSY_RETURN_IF_ERROR(
        plan.Add("hal.dds", dds_hal::DdsHal::RequiredBytes(dds_hal::DdsOptionsFromConfig(c)),
                 "DdsHal::RequiredBytes(5 streams x buffer_depth SensorSamples)"));
  }
  // Heap that OctoMap allocates itself, bounded by the map volume: the global map's mirror (the
  // previous one lives on in the collision checker while the next is built) and the key-space
  // tree and key ray the global map holds from construction.
  GLOSSY_RETURN_IF_ERROR(plan.AddHeapBound(
      "map.octree", (C(2) * mapping::GlobalMap::OctreeBoundBytes(map_options)).value(),
      "2 x GlobalMap::OctreeBoundBytes(map volume): OctoMap mirror, every voxel known, unpruned"));
  GLOSSY_RETURN_IF_ERROR(plan.AddHeapBound("map.octomap_keys", mapping::GlobalMap::FixedHeapBytes(),
                                           "GlobalMap::FixedHeapBytes(): OctoMap key ray x 2"));
  return Status::Ok();
}

}  // namespace glossy::app

// SPDX-License-Identifier: MIT
#include "firmware_app/memory_layout.hpp"

#include <cstdint>
#include <string>

#include "alloc/checked_size.hpp"
#include "alloc/spsc_queue.hpp"
#include "features/cloud_bundle.hpp"
#include "hal/dds/dds_hal.hpp"
#include "hal/messages.hpp"
#include "mapping/from_config.hpp"
#include "planning/from_config.hpp"
#include "saliency/glossy.hpp"
#include "slam/pose_graph.hpp"
#include "slam/solver.hpp"
#include "submap/submap_builder.hpp"

namespace glossy::firmware_app {
namespace {

// Per-item sizes of the submap store (each submap's returns and scan poses), whose owner, the
// mission pipeline, is not yet in the tree; it will replace these lines with its RequiredBytes.
constexpr std::size_t kPointBytes = 12;     // float x, y, z
constexpr std::size_t kScanPoseBytes = 56;  // stamp + 6 doubles

// "count x N B": the basis column of the report.
std::string Per(const std::string& count, std::size_t item_bytes) {
  return count + " x " + std::to_string(item_bytes) + " B";
}

}  // namespace

// The basis of a queue line: SpscQueue's own size for the configured depth.
template <class T>
std::string QueueBasis(const char* depth_key) {
  return std::string("SpscQueue::RequiredBytes(") + depth_key + "), " + std::to_string(sizeof(T)) +
         " B items";
}

Status PlanMemory(const config::Config& c, alloc::MemoryPlan& plan) {
  // Every size is computed with alloc::CheckedSize (C below): a configuration whose sizes do not
  // fit in 64 bits gives lines of alloc::kSizeOverflow, which Reserve refuses as an overflow
  // naming them, instead of sizes wrapped modulo 2^64.
  using C = alloc::CheckedSize;
  const auto& cap = c.capacities;
  const auto& q = c.queues;
  const C points = C(cap.scans_per_submap) * cap.beams_per_scan;  // per submap
  const mapping::GlobalMapOptions map_options =
      mapping::MapOptionsFromConfig(c, Eigen::Vector3d::Zero());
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
      {"queue.dvl", alloc::SpscQueue<hal::DvlSample>::RequiredBytes(q.dvl_depth),
       QueueBasis<hal::DvlSample>("queues.dvl_depth")},
      {"queue.attitude", alloc::SpscQueue<hal::AttitudeSample>::RequiredBytes(q.attitude_depth),
       QueueBasis<hal::AttitudeSample>("queues.attitude_depth")},
      {"queue.depth", alloc::SpscQueue<hal::DepthSample>::RequiredBytes(q.depth_depth),
       QueueBasis<hal::DepthSample>("queues.depth_depth")},
      {"queue.sonar", alloc::SpscQueue<hal::SonarScan>::RequiredBytes(q.sonar_depth),
       QueueBasis<hal::SonarScan>("queues.sonar_depth")},
      {"queue.commands", alloc::SpscQueue<hal::Trajectory>::RequiredBytes(q.command_depth),
       QueueBasis<hal::Trajectory>("queues.command_depth")},
      {"queue.submaps", alloc::SpscQueue<std::uint32_t>::RequiredBytes(q.submap_depth),
       QueueBasis<std::uint32_t>("queues.submap_depth")},
      {"submap.builder",
       submap::SubmapBuilder::RequiredBytes(cap.scans_per_submap, cap.beams_per_scan),
       "SubmapBuilder::RequiredBytes(scans_per_submap, beams_per_scan)"},
      {"submap.points", C(cap.max_submaps) * points * kPointBytes,
       Per("max_submaps x scans_per_submap x beams_per_scan", kPointBytes)},
      {"submap.scan_poses", C(cap.max_submaps) * cap.scans_per_submap * kScanPoseBytes,
       Per("max_submaps x scans_per_submap", kScanPoseBytes)},
      {"features.bundle",
       features::CloudBundle::RequiredBytes(points.value(), cap.max_keypoints_per_submap),
       "CloudBundle::RequiredBytes(scans_per_submap x beams_per_scan, "
       "max_keypoints_per_submap)"},
      {"saliency.index",
       saliency::GlossyIndex::RequiredBytes(cap.max_submaps, c.saliency.dictionary_size),
       "GlossyIndex::RequiredBytes(max_submaps, dictionary_size): W_s, counts, postings"},
      {"registration.target", features::CloudBundle::RequiredBytes(points.value(), 0),
       "CloudBundle::RequiredBytes(scans_per_submap x beams_per_scan, 0): a loop-closure "
       "target's tree and normals"},
      {"slam.graph", slam::PoseGraph::RequiredBytes(cap.max_submaps, cap.max_factors),
       "PoseGraph::RequiredBytes(max_submaps, max_factors)"},
      {"slam.solver", slam::PoseGraphSolver::RequiredBytes(solver),
       "PoseGraphSolver::RequiredBytes(max_submaps, max_factors, max_factor_blocks)"},
      {"map.submaps",
       C(cap.max_submaps) *
           mapping::SubmapMap::RequiredBytes(mapping::SubmapMapCapacityFromConfig(c)),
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
        plan.Add("hal.dds", hal::dds::DdsHal::RequiredBytes(hal::dds::DdsOptionsFromConfig(c)),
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

}  // namespace glossy::firmware_app

// SPDX-License-Identifier: MIT
#include "mapping/from_config.hpp"

namespace glossy::mapping {
namespace {
Eigen::Vector3d V(const config::Vec3& v) { return {v[0], v[1], v[2]}; }
}  // namespace

GlobalMapOptions MapOptionsFromConfig(const config::Config& c, const Eigen::Vector3d& start) {
  GlobalMapOptions o;
  o.volume_min_m = V(c.map.volume_min_m);
  o.volume_max_m = V(c.map.volume_max_m);
  o.resolution_m = c.map.voxel_resolution_m;
  o.initial_free_center_m = start;
  o.initial_free_size_m = V(c.map.initial_free_space_m);
  o.max_submaps = static_cast<std::uint32_t>(c.capacities.max_submaps);
  return o;
}

SubmapMapCapacity SubmapMapCapacityFromConfig(const config::Config& c) {
  return {2 * c.capacities.scans_per_submap,
          c.capacities.scans_per_submap * c.capacities.beams_per_scan};
}

}  // namespace glossy::mapping

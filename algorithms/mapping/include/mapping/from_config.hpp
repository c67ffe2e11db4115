// SPDX-License-Identifier: MIT
#pragma once

#include <Eigen/Core>

#include "config/config.hpp"
#include "mapping/global_map.hpp"
#include "mapping/submap_map.hpp"

namespace glossy::mapping {

/// The global map's volume, resolution and initial free space (map.*, Table III) around
/// `start` (the vehicle's start position, world frame), for capacities.max_submaps submaps.
[[nodiscard]] GlobalMapOptions MapOptionsFromConfig(const config::Config& c,
                                                    const Eigen::Vector3d& start);

/// One submap map's storage: a scan and a vehicle box for each of capacities.scans_per_submap
/// scans, capacities.beams_per_scan ranges each.
[[nodiscard]] SubmapMapCapacity SubmapMapCapacityFromConfig(const config::Config& c);

}  // namespace glossy::mapping
